"""The simulated balance experiment: the station (simulated robot) and the
controller diagram, wired from a scenario description.

Structure (`hid_drake.diagrams.station`, `hid_drake.diagrams.controller`):

    top level "balance_<controller>"
      station (Diagram)  --joint_position, joint_velocity, load_cell_force,-->  controller (Diagram)
                            imu, foot_wrenches (by name)                        estimator -> HID
                         <--valve_command (ideal: joint_torque_command)-------  -> torque loop
      com_reference source -> controller (constant, or with ``com_trajectory`` a
        `SinusoidalComTrajectory`)
      loggers on the station's true_* outputs, the controller's monitoring outputs and
      the com_reference (+ with a Meshcat: the CoM/CoP markers of `BalanceVisualizer`)

The scenario (`Scenario`, `load_scenario`: ``hid_drake.diagrams.scenario``)
chooses ``actuation`` (`HydraulicActuation` | `IdealActuation`), ``estimator``
(`LegKinematicsEstimator` | `PaperEstimator` | `GroundTruthEstimator`) and ``sensors``
(`RealisticSensors` | `IdealSensors`), each variant with its parameters.
`IDEAL_LOOP` (ideal, ground truth, ideal) is the loop of the controller alone:
its torques straight into the plant, the true state as its feedback.

The experiments' scenario fields are applied here and in the station: ``scene``
(`hid_drake.diagrams.scenes`: the scene's bodies in the station's plant, the robot's
standing pose on it from `scene_robot_description`), ``crouch`` (the standing pose
with a lower CoM, the same function) and ``com_trajectory`` (the com_reference source).
"""


import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from hid_drake.diagrams.controller import (
    STEP_PLAN_INPUTS,
    ControllerStack,
    make_controller_stack,
    make_hid_controller,
    standing_torque,
)
from hid_drake.diagrams.interface import connect_station_and_controller
from hid_drake.diagrams.scenario import Scenario
from hid_drake.diagrams.station import SimulatedStation, make_station, scenario_robot_description
from hid_drake.robots import make_robot_plant, standing_state
from hid_drake.systems.balance_visualizer import BalanceVisualizer
from hid_drake.systems.com_trajectory import SinusoidalComTrajectory
from hid_drake.systems.hid_controller import HierarchicalInverseDynamicsController
from hid_drake.systems.step_sequencer import StepSequencer

__all__ = ["Simulation", "build_simulation", "make_step_sequencer"]


@dataclass
class Simulation:
    """A built diagram and the handles an experiment needs.

    ``loggers`` (name -> VectorLogSink): robot_state (the true state), centers_of_pressure,
    foot_normal_forces (true), push_force, joint_torque_command (the HID's τ),
    diagnostics (every tick), true_joint_torque (the torque driving the plant),
    com_reference (what the controller was asked), with an estimator estimated_state,
    contact_state, and on a moving scene scene_state (the station's true_scene_state).

    ``initial_state`` is the whole simulated plant's [q; v] (a moving scene's joints
    too); the robot_state logger holds the robot's model instance only.
    """
    diagram: object
    scenario: Scenario
    description: object
    plant: object              # the simulated robot
    controller: HierarchicalInverseDynamicsController
    initial_state: np.ndarray
    com_reference: np.ndarray  # (9,)
    loggers: dict              # name -> VectorLogSink
    visualizer: object = None  # BalanceVisualizer or None
    meshcat: object = None
    station: SimulatedStation | None = None
    controller_stack: ControllerStack | None = None
    standing_torque: np.ndarray | None = None   # the controller's first τ (actuator order)
    step_sequencer: StepSequencer | None = None  # with scenario.references.stepping
    shadow_controller: HierarchicalInverseDynamicsController | None = None  # build_simulation

    @property
    def actuator(self):
        """The HydraulicActuator (None with ideal actuation)."""
        return None if self.station is None else self.station.actuator

    @property
    def estimator(self):
        """The StateEstimator (None with the ground-truth estimator)."""
        return None if self.controller_stack is None else self.controller_stack.estimator

    def set_initial_conditions(self, root_context) -> None:
        """The robot standing at ``initial_state``; with hydraulics (and
        ``start_with_standing_torques``) the chambers already holding ``standing_torque``."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        self.plant.SetPositionsAndVelocities(plant_context, self.initial_state)
        if self.actuator is not None and self.standing_torque is not None:
            self.actuator.set_joint_torque(self.actuator.GetMyMutableContextFromRoot(root_context),
                                           self.standing_torque)


def build_simulation(scenario: Scenario, meshcat=None,
                     solver_options: dict | None = None, wrap_station=None,
                     shadow_formulation: str | None = None) -> Simulation:
    """The whole closed loop of one scenario, with loggers on every signal the
    experiment's metrics and figures need.

    ``shadow_formulation`` ("full" or "decomposed"): a second HID controller with that
    formulation, fed exactly the inputs of the one in the loop (estimate, CoM and step
    references), whose torques drive nothing: the two formulations timed on the same run,
    tick by tick (the stepping experiment, Fig. 3); ``Simulation.shadow_controller``, its
    torques logged as ``shadow_joint_torque_command``.

    ``wrap_station``: optional function from the station Diagram to the Diagram put in
    its place, with the same ports (``hid-drake lcm-loopback``: the station behind LCM,
    `hid_drake.experiments.lcm_loopback`)."""
    scenario.validate()
    description = scenario_robot_description(scenario)
    builder = DiagramBuilder()
    station = make_station(scenario, meshcat, hardware=False, description=description)
    station_diagram = station if wrap_station is None else wrap_station(station)
    builder.AddSystem(station_diagram)
    stack = make_controller_stack(scenario, description, solver_options)
    builder.AddSystem(stack.diagram)
    plant, instance, controller = station.plant, station.instance, stack.hid

    initial_state = standing_state(plant, description)
    scratch = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(scratch, initial_state)  # the whole plant (scene too)
    com0 = plant.CalcCenterOfMassPositionInWorld(scratch, [instance])
    com_reference = np.concatenate([com0 + np.asarray(scenario.references.com_offset), np.zeros(6)])
    step_sequencer = None
    if scenario.references.stepping is not None:
        com_source = step_sequencer = builder.AddSystem(
            make_step_sequencer(scenario.references.stepping, plant, scratch, instance, description))
        first_com_reference = step_sequencer.evaluate(0.0)["com_reference"]
    elif scenario.references.com_trajectory is None:
        com_source = builder.AddSystem(ConstantVectorSource(com_reference))
        first_com_reference = com_reference
    else:
        traj = scenario.references.com_trajectory
        com_source = builder.AddSystem(SinusoidalComTrajectory(
            com_reference[:3], traj.amplitude, traj.frequency_hz, traj.start_time,
            traj.ramp_duration))
        first_com_reference = com_source.evaluate(0.0)
    com_source.set_name("com_reference" if step_sequencer is None else "step_sequencer")
    com_port = com_source.GetOutputPort("com_reference") if step_sequencer is not None else com_source.get_output_port()
    references = {"com_reference": com_port}
    if step_sequencer is not None:
        references.update({name: step_sequencer.GetOutputPort(name) for name in STEP_PLAN_INPUTS})
    unconnected = connect_station_and_controller(builder, station_diagram, stack.diagram, references)
    if unconnected:
        raise ValueError(f"the controller reads inputs the station does not export: {unconnected}")

    standing = None
    if station.actuator is not None and scenario.actuation.start_with_standing_torques:
        standing = standing_torque(controller, description, first_com_reference)

    loggers = {}

    def log(name, port, period=scenario.experiment.log_period):
        sink = builder.AddSystem(VectorLogSink(port.size(), period))
        sink.set_name(f"log_{name}")
        builder.Connect(port, sink.get_input_port())
        loggers[name] = sink

    station_out, control_out = station_diagram.GetOutputPort, stack.diagram.GetOutputPort
    log("robot_state", station_out("true_state"))
    log("centers_of_pressure", station_out("true_centers_of_pressure"))
    log("foot_normal_forces", station_out("true_foot_normal_forces"))
    log("push_force", station_out("true_push_force"))
    log("true_joint_torque", station_out("true_joint_torque"))
    log("joint_torque_command", control_out("joint_torque_command"))
    log("com_reference", com_port)
    if step_sequencer is not None:
        log("planned_contact_state", step_sequencer.GetOutputPort("contact_state"))
        log("normal_force_limit", step_sequencer.GetOutputPort("normal_force_limit"))
        log("swing_foot_reference", step_sequencer.GetOutputPort("swing_foot_reference"))
    if station_diagram.HasOutputPort("true_scene_state"):
        log("scene_state", station_out("true_scene_state"))
    if stack.estimator is not None:
        log("estimated_state", control_out("estimated_state"))
        log("contact_state", control_out("contact_state"))
    # Every tick's diagnostics (its wall-clock time is one of them).
    log("diagnostics", control_out("diagnostics"), scenario.controller.period)

    shadow = None
    if shadow_formulation is not None:
        shadow = builder.AddSystem(make_hid_controller(
            dataclasses.replace(scenario, controller=dataclasses.replace(
                scenario.controller, formulation=shadow_formulation)), description, solver_options))
        shadow.set_name(f"shadow_hid_controller_{shadow_formulation}")
        estimate = station_out("true_state") if stack.estimator is None else control_out("estimated_state")
        builder.Connect(estimate, shadow.GetInputPort("estimated_state"))
        builder.Connect(com_port, shadow.GetInputPort("com_reference"))
        if step_sequencer is not None:
            for name in STEP_PLAN_INPUTS:
                builder.Connect(step_sequencer.GetOutputPort(name), shadow.GetInputPort(name))
        elif scenario.controller.contact_state == "estimated":
            builder.Connect(control_out("contact_state"), shadow.GetInputPort("contact_state"))
        log("shadow_joint_torque_command", shadow.GetOutputPort("joint_torque_command"))

    visualizer = None
    if meshcat is not None:
        # its plant holds the robot alone: true_state is the robot's model instance
        # (a moving scene adds states to the simulated plant) and its CoM the robot's
        visualizer = builder.AddSystem(BalanceVisualizer(
            meshcat, make_robot_plant(description)[0], description.contacts,
            publish_period=scenario.experiment.visualization.publish_period))
        visualizer.set_name("balance_visualizer")
        builder.Connect(station_out("true_state"), visualizer.GetInputPort("plant_state"))
        builder.Connect(station_out("true_centers_of_pressure"), visualizer.GetInputPort("centers_of_pressure"))
        builder.Connect(control_out("predicted_centers_of_pressure"),
                        visualizer.GetInputPort("predicted_centers_of_pressure"))
        builder.Connect(com_port, visualizer.GetInputPort("com_reference"))

    diagram = builder.Build()
    diagram.set_name(f"balance_{scenario.controller.name}")
    return Simulation(diagram, scenario, description, plant, controller, initial_state,
                      com_reference, loggers, visualizer, meshcat, station, stack, standing,
                      step_sequencer, shadow)


def make_step_sequencer(stepping, plant, plant_context, instance, description) -> StepSequencer:
    """The `StepSequencer` of ``scenario.references.stepping`` from the robot's pose in
    ``plant_context`` (its soles, CoM and weight)."""
    poses = {}
    for contact in description.contacts:
        X = plant.GetFrameByName(contact.frame, instance).CalcPoseInWorld(plant_context)
        poses[contact.name] = (X.translation(), X.rotation().matrix())
    com = plant.CalcCenterOfMassPositionInWorld(plant_context, [instance])
    weight = plant.CalcTotalMass(plant_context, [instance]) * abs(plant.gravity_field().gravity_vector()[2])
    return StepSequencer([c.name for c in description.contacts], poses, com, weight,
                         stepping.steps, stepping.timing)
