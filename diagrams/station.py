"""The simulated robot ("station") and the controller as two Drake Diagrams.

The station is the simulated robot behind exactly the interface the real one has
(the common brief, DESIGN.md; the LCM hardware station exposes the same names):

    station (Diagram "station")
      input   valve_command (n) [mA]            servo-valve currents, actuator order
              (actuation ideal: joint_torque_command (n) [N m] instead)
      outputs joint_position (n) [rad], joint_velocity (n) [rad/s]   joint encoders
              load_cell_force (n) [N]           piston load cells (hydraulic only)
              imu (10)                          [quaternion wxyz (4); ω (3) rad/s;
                                                 specific force (3) m/s²], IMU frame
              foot_wrenches (6 c)               foot F/T [f; m] per contact, sole frame
      ground truth (evaluation and plots, never the controller), only on true_*:
              true_state (nq + nv)              the robot's [q; v], plant layout
              true_foot_wrenches (6 c), true_centers_of_pressure (2 c),
              true_foot_normal_forces (c)       from the contact results
              true_joint_torque (n) [N m]       the torque driving the plant
              true_push_force (3) [N]           the push (world frame)
              true_piston_force (n) [N], true_chamber_pressures (2 n) [Pa]
                                                (hydraulic only)
              true_scene_state (nq_s + nv_s)    a moving scene's [q; v] (its model
                                                instance; scene rolling_platform or
                                                balance_board_*, `hid_drake.diagrams.scenes`)

    inside: MultibodyPlant (``plant_config``) + SceneGraph + ground + the scenario's scene
    (`add_scene` before ``Finalize``; a moving scene's set-point source drives its
    joints through the plant's desired-state input), PushDisturbance,
    FootWrenchSensor (true contact wrenches), HydraulicActuator (valve -> torque, on
    the true joint positions and velocities), the sensors of `add_robot_sensors`
    (encoders, IMU from Drake's Accelerometer/Gyroscope, load cells on the piston
    force, foot F/T), and with a Meshcat the visualization of ``ApplyVisualizationConfig``.

    controller (Diagram "controller")
      inputs  the station outputs it reads, by the same names (+ com_reference (9))
      StateEstimator -> HierarchicalInverseDynamicsController -> JointTorqueController
      (the HID's contact_state: every contact, "planned", unless the scenario's
      controller_contact_state is "estimated": then the estimator's; with a stepping
      plan the inputs contact_state, swing_foot_reference and normal_force_limit)
      output  valve_command (n) (actuation ideal: joint_torque_command, no torque loop)
      monitoring outputs: joint_torque_command (the HID's τ), diagnostics,
      predicted_centers_of_pressure, estimated_state, contact_state, estimator_status
      (estimator ground_truth: input true_state goes to the HID, no estimator).

`connect_station_and_controller` wires every controller input to the station
output of the same name (the references excepted: com_reference, a step plan's) and every station input to the
controller output of the same name: nothing else is connected between the two.

Event order at t_k (all periodic at the plant step / control period, offset 0):
the plant steps first (an unrestricted update: sampled output ports), beside it the
sensors advance their sample and the HID controller (also unrestricted) computes τ_k
from the estimate of the readings of x_k; then the discrete updates read x_{k+1}:
the estimator its new readings, the torque loop τ_k and the load cells, the actuator
the valve command of t_{k−1} (one tick of transport, as the 1 kHz valve link).

Visualization: Meshcat through Drake's ``ApplyVisualizationConfig`` inside the
station, only when a Meshcat is passed (headless runs and tests add nothing); its
LCM publishers go to an in-process ``memq://`` bus (no network).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, PassThrough

from hid_drake.diagrams.scenario import BalanceScenario
from hid_drake.diagrams.scenes import add_scene
from hid_drake.robots import add_ground, add_robot, standing_state
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor
from hid_drake.systems.hydraulic_actuator import (
    HydraulicActuator,
    HydraulicsConfig,
    load_hydraulics_config,
)
from hid_drake.systems.joint_torque_controller import JointTorqueController
from hid_drake.systems.push_disturbance import PushDisturbance, push_from_direction
from hid_drake.systems.sensors import add_robot_sensors
from hid_drake.systems.state_estimator import StateEstimator

__all__ = [
    "ROBOT_OUTPUTS",
    "STEP_PLAN_INPUTS",
    "STATION_INPUTS",
    "Station",
    "ControllerStack",
    "hydraulics_config_for",
    "add_simulated_robot",
    "make_station",
    "make_hid_controller",
    "make_controller_stack",
    "connect_station_and_controller",
]

#: The station's robot outputs (the hardware interface), in documentation order.
ROBOT_OUTPUTS = ("joint_position", "joint_velocity", "load_cell_force", "imu", "foot_wrenches")
#: The controller's inputs from a stepping plan (`StepSequencer`), with ``scenario.stepping``.
STEP_PLAN_INPUTS = ("contact_state", "swing_foot_reference", "normal_force_limit")
#: The station's one input per actuation.
STATION_INPUTS = {"hydraulic": "valve_command", "ideal": "joint_torque_command"}


@dataclass
class Station:
    """The station Diagram and handles into it (contexts: ``GetMyContextFromRoot``)."""
    diagram: object                 # the Diagram "station"
    plant: object                   # the simulated robot's MultibodyPlant
    scene_graph: object
    instance: object                # the robot's ModelInstanceIndex
    actuator: HydraulicActuator | None
    sensor_config: object           # the RobotSensorsConfig simulated


@dataclass
class ControllerStack:
    """The controller Diagram and its parts."""
    diagram: object                 # the Diagram "controller"
    hid: object                     # HierarchicalInverseDynamicsController
    estimator: StateEstimator | None
    torque_controller: JointTorqueController | None
    plant: object                   # the controller's own MultibodyPlant (model)


def hydraulics_config_for(scenario: BalanceScenario, description) -> HydraulicsConfig:
    """The hydraulics of the scenario's robot (`HydraulicActuationConfig.hydraulics`, or
    ``<robot YAML stem>_hydraulics.yaml`` beside the robot's YAML); ValueError naming
    the file when there is none."""
    name = scenario.actuator_config.hydraulics
    if not name:
        robot_yaml = Path(description.yaml_path)
        path = robot_yaml.with_name(f"{robot_yaml.stem}_hydraulics.yaml")
        if not path.is_file():
            raise ValueError(f"actuation 'hydraulic' needs the hydraulics of robot {description.name!r}: "
                             f"{path} does not exist; write one (models/README.md, 'Hydraulics'), set "
                             f"actuator_config.hydraulics, or use actuation 'ideal'")
        name = str(path)
    return load_hydraulics_config(name)


# ------------------------------------------------------------------------- station

def add_simulated_robot(builder: DiagramBuilder, scenario: BalanceScenario, description):
    """Add the physics of the simulated robot to ``builder``: the plant (``plant_config``)
    with the robot, the ground and the scenario's scene (`add_scene`), the push and the
    true foot wrenches.

    Returns (plant, scene_graph, instance, ports) with ports:
    ``joint_torque_command`` (the plant's actuation input of the robot), ``robot_state``
    (true [q; v] of the robot's model instance), ``foot_wrenches``,
    ``centers_of_pressure``, ``foot_normal_forces`` (true, from the contact results),
    ``push_force``, and for a moving scene ``true_scene_state`` (the scene's [q; v]).
    (`build_station` is this function.)
    """
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    plant.set_name("plant")
    instance = add_robot(plant, description)
    add_ground(plant, static_friction=scenario.friction, dynamic_friction=scenario.friction)
    scene = add_scene(plant, scenario.scene, description)  # before Finalize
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
    if scenario.model_error.has_friction:   # unmodelled joint friction (hid_drake.model_error)
        from hid_drake.model_error import JointFriction
        friction = builder.AddSystem(JointFriction(plant, scenario.model_error, instance))
        friction.set_name("joint_friction")
        builder.Connect(plant.get_state_output_port(), friction.GetInputPort("plant_state"))
        builder.Connect(friction.GetOutputPort("generalized_force"),
                        plant.get_applied_generalized_force_input_port())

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


def make_station(scenario: BalanceScenario, description, meshcat=None) -> Station:
    """The Diagram "station" of ``scenario`` (ports in the module docstring)."""
    builder = DiagramBuilder()
    plant, scene_graph, instance, physics = add_simulated_robot(builder, scenario, description)
    n = plant.num_actuated_dofs(instance)
    sensor_config = scenario.effective_sensor_config()
    imu_body = sensor_config.imu.body or description.floating_base_body
    if imu_body != description.floating_base_body:
        raise ValueError(f"sensor_config.imu.body {imu_body!r}: the state estimator needs the IMU on "
                         f"the floating base {description.floating_base_body!r}")

    actuator = None
    if scenario.actuation == "hydraulic":
        actuator = builder.AddSystem(HydraulicActuator.for_plant(
            plant, hydraulics_config_for(scenario, description), model_instance=instance,
            substeps=scenario.actuator_config.substeps))
        actuator.set_name("hydraulic_actuator")
        # The pistons move with the true joints (actuator order).
        joints = [plant.get_joint_actuator(a).joint().index() for a in plant.GetJointActuatorIndices(instance)]
        selector = plant.MakeStateSelectorMatrix(joints)         # [q_joints; v_joints] from the plant state
        for name, rows in (("joint_position", selector[:n]), ("joint_velocity", selector[n:])):
            select = builder.AddSystem(MatrixGain(rows))
            select.set_name(f"true_{name}_selector")
            builder.Connect(plant.get_state_output_port(), select.get_input_port())
            builder.Connect(select.get_output_port(), actuator.GetInputPort(name))
        builder.Connect(actuator.GetOutputPort("joint_torque"), physics["joint_torque_command"])
        builder.ExportInput(actuator.GetInputPort("valve_command"), "valve_command")
        true_torque = actuator.GetOutputPort("joint_torque")
        piston_force = actuator.GetOutputPort("piston_force")
    else:
        torque = builder.AddSystem(PassThrough(n))
        torque.set_name("ideal_actuation")
        builder.Connect(torque.get_output_port(), physics["joint_torque_command"])
        builder.ExportInput(torque.get_input_port(), "joint_torque_command")
        true_torque = torque.get_output_port()
        piston_force = None

    readings = add_robot_sensors(builder, plant, description, sensor_config,
                                 foot_wrenches=physics["foot_wrenches"], piston_force=piston_force,
                                 model_instance=instance)
    for name in ROBOT_OUTPUTS:
        if name in readings:
            builder.ExportOutput(readings[name], name)
    builder.ExportOutput(physics["robot_state"], "true_state")
    builder.ExportOutput(physics["foot_wrenches"], "true_foot_wrenches")
    builder.ExportOutput(physics["centers_of_pressure"], "true_centers_of_pressure")
    builder.ExportOutput(physics["foot_normal_forces"], "true_foot_normal_forces")
    builder.ExportOutput(true_torque, "true_joint_torque")
    builder.ExportOutput(physics["push_force"], "true_push_force")
    if "true_scene_state" in physics:
        builder.ExportOutput(physics["true_scene_state"], "true_scene_state")
    if actuator is not None:
        builder.ExportOutput(actuator.GetOutputPort("piston_force"), "true_piston_force")
        builder.ExportOutput(actuator.GetOutputPort("chamber_pressures"), "true_chamber_pressures")

    if meshcat is not None:
        from pydrake.visualization import ApplyVisualizationConfig
        ApplyVisualizationConfig(scenario.visualization, builder, plant=plant, scene_graph=scene_graph,
                                 meshcat=meshcat, lcm=DrakeLcm("memq://null"))

    diagram = builder.Build()
    diagram.set_name("station")
    return Station(diagram, plant, scene_graph, instance, actuator, sensor_config)


# ---------------------------------------------------------------------- controller

def make_hid_controller(scenario: BalanceScenario, description, solver_options: dict | None = None):
    """The HID controller on its own model of the robot (masses scaled as asked, with the
    inertial errors of ``scenario.model_error``);
    ``solver_options``: keyword arguments of `hid_drake.hqp.HierarchicalQpSolver`."""
    from pydrake.multibody.plant import MultibodyPlant

    from hid_drake.hierarchy import load_hierarchy
    from hid_drake.systems.hid_controller import HierarchicalInverseDynamicsController
    plant = MultibodyPlant(0.0)
    add_robot(plant, description, mass_scale=scenario.model_mass_scale, model_error=scenario.model_error)
    plant.Finalize()
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    nominal = np.array([description.standing_joint_positions.get(n, 0.0) for n in names])
    controller = HierarchicalInverseDynamicsController(
        plant, description.contacts, load_hierarchy(scenario.hierarchy_name),
        formulation=scenario.formulation, control_period=scenario.control_period,
        nominal_joint_positions=nominal, nominal_base_rpy=description.standing_base_rpy,
        nominal_base_position=description.standing_base_position, solver_options=solver_options)
    controller.set_name("hid_controller")
    return controller


def make_controller_stack(scenario: BalanceScenario, description,
                          solver_options: dict | None = None) -> ControllerStack:
    """The Diagram "controller": estimator -> HID -> torque loop (module docstring)."""
    builder = DiagramBuilder()
    hid = builder.AddSystem(make_hid_controller(scenario, description, solver_options))
    model = hid.whole_body_model.plant
    builder.ExportInput(hid.GetInputPort("com_reference"), "com_reference")

    estimator = None
    if scenario.estimator == "ground_truth":
        builder.ExportInput(hid.GetInputPort("estimated_state"), "true_state")
    else:
        sensors = scenario.effective_sensor_config()
        estimator = builder.AddSystem(StateEstimator(
            model, description.contacts, scenario.effective_estimator_config(),
            imu_pose_in_base=sensors.imu.pose_in_body(), initial_state=standing_state(model, description),
            initial_contact_state=np.ones(len(description.contacts))))
        estimator.set_name("state_estimator")
        for name in ("joint_position", "joint_velocity", "imu", "foot_wrenches"):
            builder.ExportInput(estimator.GetInputPort(name), name)
        builder.Connect(estimator.GetOutputPort("estimated_state"), hid.GetInputPort("estimated_state"))
        if scenario.controller_contact_state == "estimated":
            builder.Connect(estimator.GetOutputPort("contact_state"), hid.GetInputPort("contact_state"))
        for name in ("estimated_state", "contact_state", "estimator_status"):
            builder.ExportOutput(estimator.GetOutputPort(name), name)

    if scenario.stepping is not None:   # the plan's contacts, swing feet and load ramps
        for name in STEP_PLAN_INPUTS:
            builder.ExportInput(hid.GetInputPort(name), name)
    elif scenario.controller_contact_state == "planned":
        planned = builder.AddSystem(ConstantVectorSource(np.ones(len(description.contacts))))
        planned.set_name("planned_contact_state")
        builder.Connect(planned.get_output_port(), hid.GetInputPort("contact_state"))

    torque_controller = None
    if scenario.actuation == "hydraulic":
        torque_controller = builder.AddSystem(JointTorqueController.for_plant(
            model, hydraulics_config_for(scenario, description), period=scenario.control_period,
            anti_windup=scenario.actuator_config.anti_windup))
        torque_controller.set_name("joint_torque_controller")
        builder.Connect(hid.GetOutputPort("joint_torque_command"),
                        torque_controller.GetInputPort("joint_torque_command"))
        builder.ExportInput(torque_controller.GetInputPort("load_cell_force"), "load_cell_force")
        velocity = torque_controller.GetInputPort("joint_velocity")
        if estimator is None:
            builder.ExportInput(velocity, "joint_velocity")
        else:
            builder.ConnectInput("joint_velocity", velocity)
        builder.ExportOutput(torque_controller.GetOutputPort("valve_command"), "valve_command")
    builder.ExportOutput(hid.GetOutputPort("joint_torque_command"), "joint_torque_command")
    builder.ExportOutput(hid.GetOutputPort("diagnostics"), "diagnostics")
    builder.ExportOutput(hid.GetOutputPort("predicted_centers_of_pressure"), "predicted_centers_of_pressure")

    diagram = builder.Build()
    diagram.set_name("controller")
    return ControllerStack(diagram, hid, estimator, torque_controller, model)


def connect_station_and_controller(builder: DiagramBuilder, station, controller, references: dict) -> None:
    """Connect the two Diagrams by port name: every controller input from the output
    port of that name in ``references`` (name -> OutputPort: ``com_reference``, and with a
    stepping plan `STEP_PLAN_INPUTS`) or else from the station output of that name, every
    station input from the controller output of that name. RuntimeError (Drake's) if a
    name is missing on the other side."""
    for i in range(controller.num_input_ports()):
        port = controller.get_input_port(i)
        name = port.get_name()
        source = references[name] if name in references else station.GetOutputPort(name)
        builder.Connect(source, port)
    for i in range(station.num_input_ports()):
        port = station.get_input_port(i)
        builder.Connect(controller.GetOutputPort(port.get_name()), port)
