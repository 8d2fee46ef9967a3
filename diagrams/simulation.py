"""The simulated balance experiment: a station (simulated robot) and the
controller diagram, wired from a scenario description.

Structure (see DESIGN.md):

    station (Diagram)                                   controller (Diagram)
      MultibodyPlant (discrete) + SceneGraph + ground     HierarchicalInverse-
      PushDisturbance -> applied_spatial_force            DynamicsController
      FootWrenchSensor (foot F/T, CoPs)                     (its own plant model)
      inputs:  joint_torque_command  <-------------------- joint_torque_command
      outputs: robot_state ------------------------------> estimated_state
               foot_wrenches, centers_of_pressure,          com_reference <- source
               foot_normal_forces, push_force,
               contact_results, query_object

Swap points kept for the next issues: the station's actuation path (ideal
torque now; the hydraulic actuator model and the Eq. 15 torque loop go
between ``joint_torque_command`` and the plant) and the state estimator
(ground-truth ``robot_state`` now; the estimator goes between the station's
sensor outputs and the controller's ``estimated_state``). The hardware
diagram will expose the same station port names over LCM.
"""


from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from hid_drake.hierarchy import load_hierarchy
from hid_drake.robots import (
    add_ground,
    add_robot,
    load_robot_description,
    standing_state,
)
from hid_drake.diagrams.scenes import SCENES, add_scene, scene_robot_description
from hid_drake.systems.com_trajectory import SinusoidalComTrajectory
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor
from hid_drake.systems.hid_controller import HierarchicalInverseDynamicsController
from hid_drake.systems.push_disturbance import PushDisturbance, push_from_direction

CONTROLLER_HIERARCHIES = {"hid": "table2_balance", "baseline": "baseline_righetti2012"}


@dataclass
class PushScenario:
    """A horizontal push on a body: direction 0 = forward (+x), 90 = left (+y)."""
    start_time: float = 1.0
    duration: float = 0.1
    force: float = 100.0
    direction_deg: float = 0.0
    body: str = "pelvis"
    height: float = 0.0


@dataclass
class ComTrajectoryScenario:
    """A sinusoidal CoM reference about the initial CoM (Sect. IV-C; see
    `hid_drake.systems.com_trajectory.SinusoidalComTrajectory`): per-axis
    amplitude (m; x forward, y left, z up) and frequency (Hz), faded in over
    ramp_duration from start_time so that it starts at rest."""
    amplitude: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.03])
    frequency_hz: float = 0.3
    start_time: float = 0.5
    ramp_duration: float = 1.0


@dataclass
class BalanceScenario:
    """Everything that defines one simulated balance run (YAML-loadable).

    controller: "hid" (Table II hierarchy) or "baseline" (one weighted QP,
        Righetti & Schaal 2012).
    hierarchy: a preset name or YAML path; empty = the controller's default.
    formulation: "decomposed" (Eq. 14) or "full".
    model_mass_scale: the controller's model has every link mass scaled by
        this (1 = perfect model); the simulated robot is unchanged.
    robot: a shipped robot's name or a robot YAML path (hid_drake/robots.py).
    packages: package name -> folder, for the robot URDF's package:// URIs.
    com_trajectory: a moving CoM reference (the tracking experiment); None =
        constant at the initial CoM + com_offset.
    scene: what the robot stands on (diagrams/scenes.py: "" or "flat" = the
        ground, "block", "rolling_platform", "balance_board_lateral",
        "balance_board_sagittal").
    crouch: the robot starts (and the posture task holds it) with its CoM this
        much (m) below the standing pose's, soles in place (solved by inverse
        kinematics; the tracking experiment needs the room to rise).
    """
    robot: str = "sarcos_lower_body"
    controller: str = "hid"
    hierarchy: str = ""
    formulation: str = "decomposed"
    control_period: float = 1e-3
    time_step: float = 1e-3
    duration: float = 4.0
    friction: float = 1.0
    pushes: list[PushScenario] = field(default_factory=list)
    com_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    model_mass_scale: float = 1.0
    log_period: float = 2e-3
    meshcat: bool = True
    packages: dict[str, str] = field(default_factory=dict)
    com_trajectory: Optional[ComTrajectoryScenario] = None
    scene: str = ""
    crouch: float = 0.0

    def validate(self) -> None:
        if self.controller not in CONTROLLER_HIERARCHIES:
            raise ValueError(f"controller must be one of {sorted(CONTROLLER_HIERARCHIES)}, "
                             f"got {self.controller!r}")
        for name in ("control_period", "time_step", "duration", "log_period", "model_mass_scale"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"scenario.{name} must be a positive number, got {value}")
        if len(self.com_offset) != 3:
            raise ValueError("scenario.com_offset needs 3 values")
        if self.com_trajectory is not None:
            traj = self.com_trajectory
            if len(traj.amplitude) != 3 or not all(np.isfinite(a) and a >= 0 for a in traj.amplitude):
                raise ValueError(f"scenario.com_trajectory.amplitude needs 3 numbers >= 0 (m), "
                                 f"got {traj.amplitude}")
            if not (np.isfinite(traj.frequency_hz) and traj.frequency_hz > 0):
                raise ValueError(f"scenario.com_trajectory.frequency_hz must be > 0, "
                                 f"got {traj.frequency_hz}")
            for name in ("start_time", "ramp_duration"):
                value = getattr(traj, name)
                if not (np.isfinite(value) and value >= 0):
                    raise ValueError(f"scenario.com_trajectory.{name} must be >= 0, got {value}")
        if not (np.isfinite(self.crouch) and self.crouch >= 0):
            raise ValueError(f"scenario.crouch must be a number >= 0 (m), got {self.crouch}")
        if self.scene not in ("",) + SCENES:
            raise ValueError(f"scenario.scene must be one of {list(SCENES)}, got {self.scene!r}")
        if not (np.isfinite(self.friction) and self.friction > 0):
            raise ValueError(f"scenario.friction must be a positive number, got {self.friction}")
        for i, p in enumerate(self.pushes):
            where = f"scenario.pushes[{i}]"
            for name in ("start_time", "duration", "force", "direction_deg", "height"):
                if not np.isfinite(getattr(p, name)):
                    raise ValueError(f"{where}.{name} must be a finite number, got {getattr(p, name)}")
            if p.force < 0:
                raise ValueError(f"{where}.force must be >= 0 (N; direction_deg sets the "
                                 f"direction), got {p.force}")
            if p.start_time < 0 or p.duration <= 0:
                raise ValueError(f"{where}: start_time must be >= 0 and duration > 0, "
                                 f"got {p.start_time} and {p.duration}")
            if p.start_time >= self.duration:
                raise ValueError(f"{where}.start_time ({p.start_time} s): the push starts after "
                                 f"the run ends (duration {self.duration} s)")

    @property
    def hierarchy_name(self) -> str:
        return self.hierarchy or CONTROLLER_HIERARCHIES[self.controller]


def load_scenario(path) -> BalanceScenario:
    """A `BalanceScenario` from a YAML file (unknown keys are errors).

    Every problem is a ValueError naming the file (and line and key where
    there is one); see `hid_drake.yaml_config`.
    """
    from hid_drake.yaml_config import ConfigError, load_yaml_config
    scenario = load_yaml_config(path, BalanceScenario, "scenario")
    try:
        scenario.validate()
    except ValueError as e:
        raise ConfigError(str(e), path) from None
    return scenario


def scenario_file(name: str) -> Path:
    """A scenario shipped in ``hid_drake/diagrams`` (e.g. "balance_push")."""
    from hid_drake.resources import diagrams_dir
    return diagrams_dir() / f"{name}.yaml"


@dataclass
class Simulation:
    """A built diagram and the handles an experiment needs."""
    diagram: object
    scenario: BalanceScenario
    description: object
    plant: object              # the simulated robot
    controller: HierarchicalInverseDynamicsController
    initial_state: np.ndarray
    com_reference: np.ndarray  # (9,)
    loggers: dict              # name -> VectorLogSink
    visualizer: object = None  # MeshcatVisualizer or None
    meshcat: object = None


def build_station(builder: DiagramBuilder, scenario: BalanceScenario, description):
    """Add the simulated robot; returns (plant, scene_graph, station port map).

    The returned dict maps station port names to the (system, port) that
    provides or consumes them.
    """
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=scenario.time_step, discrete_contact_approximation="sap"),
        builder)
    plant.set_name("simulated_robot")
    instance = add_robot(plant, description)
    add_ground(plant, static_friction=scenario.friction, dynamic_friction=scenario.friction)
    scene = add_scene(plant, scenario.scene, description)  # diagrams/scenes.py
    plant.Finalize()

    pushes = [push_from_direction(p.start_time, p.duration, p.force, p.direction_deg, p.height)
              for p in scenario.pushes]
    body = scenario.pushes[0].body if scenario.pushes else description.floating_base_body
    if any(p.body != body for p in scenario.pushes):
        raise ValueError("all pushes of a scenario must act on the same body")
    push = builder.AddSystem(PushDisturbance(plant, body, pushes))
    push.set_name("push_disturbance")
    builder.Connect(push.GetOutputPort("applied_spatial_force"),
                    plant.get_applied_spatial_force_input_port())

    sensor = builder.AddSystem(FootWrenchSensor(plant, description.contacts))
    sensor.set_name("foot_wrench_sensor")
    builder.Connect(plant.get_contact_results_output_port(), sensor.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("plant_state"))

    ports = {
        "joint_torque_command": plant.get_actuation_input_port(instance),
        "robot_state": plant.get_state_output_port(instance),
        "foot_wrenches": sensor.GetOutputPort("foot_wrenches"),
        "centers_of_pressure": sensor.GetOutputPort("centers_of_pressure"),
        "foot_normal_forces": sensor.GetOutputPort("foot_normal_forces"),
        "push_force": push.GetOutputPort("push_force"),
    }
    ports.update(scene.connect(builder, plant))  # prescribed scene motion: true_scene_state
    return plant, scene_graph, instance, ports


def make_controller(scenario: BalanceScenario, description) -> HierarchicalInverseDynamicsController:
    """The HID controller on its own model of the robot (masses scaled as asked)."""
    from pydrake.multibody.plant import MultibodyPlant
    plant = MultibodyPlant(0.0)
    add_robot(plant, description, mass_scale=scenario.model_mass_scale)
    plant.Finalize()
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    nominal = np.array([description.standing_joint_positions.get(n, 0.0) for n in names])
    controller = HierarchicalInverseDynamicsController(
        plant, description.contacts, load_hierarchy(scenario.hierarchy_name),
        formulation=scenario.formulation, control_period=scenario.control_period,
        nominal_joint_positions=nominal, nominal_base_rpy=description.standing_base_rpy,
        nominal_base_position=description.standing_base_position)
    controller.set_name("hid_controller")
    return controller


def build_simulation(scenario: BalanceScenario, meshcat=None) -> Simulation:
    """The whole closed loop of one scenario, with loggers on every signal the
    experiment's metrics and figures need."""
    scenario.validate()
    description = load_robot_description(scenario.robot, packages=scenario.packages)
    # the standing pose on the scene (e.g. one foot raised onto the block), crouched if asked
    description = scene_robot_description(description, scenario.scene, scenario.crouch)
    builder = DiagramBuilder()
    plant, scene_graph, instance, station = build_station(builder, scenario, description)

    controller = builder.AddSystem(make_controller(scenario, description))
    builder.Connect(station["robot_state"], controller.GetInputPort("estimated_state"))
    builder.Connect(controller.GetOutputPort("joint_torque_command"), station["joint_torque_command"])

    initial_state = standing_state(plant, description)
    scratch = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(scratch, initial_state)  # the whole plant (scene too)
    com0 = plant.CalcCenterOfMassPositionInWorld(scratch, [instance])
    com_reference = np.concatenate([com0 + np.asarray(scenario.com_offset), np.zeros(6)])
    if scenario.com_trajectory is None:
        com_source = builder.AddSystem(ConstantVectorSource(com_reference))
    else:
        traj = scenario.com_trajectory
        com_source = builder.AddSystem(SinusoidalComTrajectory(
            com_reference[:3], traj.amplitude, traj.frequency_hz, traj.start_time,
            traj.ramp_duration))
    com_source.set_name("com_reference")
    builder.Connect(com_source.get_output_port(), controller.GetInputPort("com_reference"))

    loggers = {}

    def log(name, port):
        sink = builder.AddSystem(VectorLogSink(port.size(), scenario.log_period))
        sink.set_name(f"log_{name}")
        builder.Connect(port, sink.get_input_port())
        loggers[name] = sink

    log("robot_state", station["robot_state"])
    log("centers_of_pressure", station["centers_of_pressure"])
    log("foot_normal_forces", station["foot_normal_forces"])
    log("push_force", station["push_force"])
    log("joint_torque_command", controller.GetOutputPort("joint_torque_command"))
    log("com_reference", com_source.get_output_port())
    if "true_scene_state" in station:
        log("scene_state", station["true_scene_state"])
    # Every tick's diagnostics (its wall-clock time is one of them).
    sink = builder.AddSystem(VectorLogSink(controller.diagnostics_layout.size, scenario.control_period))
    sink.set_name("log_diagnostics")
    builder.Connect(controller.GetOutputPort("diagnostics"), sink.get_input_port())
    loggers["diagnostics"] = sink

    visualizer = None
    if meshcat is not None:
        from hid_drake.systems.balance_visualizer import add_balance_visualization
        visualizer = add_balance_visualization(builder, plant, meshcat, description.contacts,
                                               scene_graph=scene_graph)
        builder.Connect(station["centers_of_pressure"], visualizer.GetInputPort("centers_of_pressure"))
        builder.Connect(controller.GetOutputPort("predicted_centers_of_pressure"),
                        visualizer.GetInputPort("predicted_centers_of_pressure"))
        builder.Connect(com_source.get_output_port(), visualizer.GetInputPort("com_reference"))

    diagram = builder.Build()
    diagram.set_name(f"balance_{scenario.controller}")
    return Simulation(diagram, scenario, description, plant, controller, initial_state,
                      com_reference, loggers, visualizer, meshcat)
