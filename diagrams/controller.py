"""The controller as one Drake Diagram, against either station.

    controller (Diagram "controller")
      inputs  the station outputs it reads, by the same names (+ com_reference (9))
      StateEstimator -> HierarchicalInverseDynamicsController -> JointTorqueController
      (the HID's contact_state: every contact, "planned", unless the scenario's
      controller.contact_state is "estimated": then the estimator's; with a stepping
      plan the inputs contact_state, swing_foot_reference and normal_force_limit,
      `STEP_PLAN_INPUTS`)
      output  valve_command (n) (actuation ideal: joint_torque_command, no torque loop)
      monitoring outputs: joint_torque_command (the HID's tau), diagnostics,
      predicted_centers_of_pressure, estimated_state, contact_state, estimator_status
      (estimator ground_truth: input true_state goes to the HID, no estimator).

`build_hardware_diagram` puts this Diagram against the robot over LCM (the station of
``make_station(scenario, hardware=True)``), with a constant CoM reference.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from hid_drake.diagrams.interface import connect_station_and_controller
from hid_drake.diagrams.scenario import Scenario
from hid_drake.diagrams.station import hydraulics_config_for, make_station
from hid_drake.hierarchy import load_hierarchy
from hid_drake.robots import add_robot, load_robot_description, make_robot_plant, standing_state
from hid_drake.systems.hid_controller import HierarchicalInverseDynamicsController
from hid_drake.systems.joint_torque_controller import JointTorqueController
from hid_drake.systems.state_estimator import StateEstimator

__all__ = ["STEP_PLAN_INPUTS", "ControllerStack", "make_hid_controller", "make_controller_stack",
           "standing_com_reference", "standing_torque", "build_hardware_diagram"]

#: The controller's inputs from a stepping plan (`StepSequencer`), with ``scenario.references.stepping``.
STEP_PLAN_INPUTS = ("contact_state", "swing_foot_reference", "normal_force_limit")


@dataclass
class ControllerStack:
    """The controller Diagram and its parts."""
    diagram: object                 # the Diagram "controller"
    hid: HierarchicalInverseDynamicsController
    estimator: StateEstimator | None
    torque_controller: JointTorqueController | None
    plant: object                   # the controller's own MultibodyPlant (model)


def make_hid_controller(scenario: Scenario, description, solver_options: dict | None = None):
    """The HID controller on its own model of the robot (masses scaled as asked, with the
    inertial errors of ``scenario.model_error``);
    ``solver_options``: keyword arguments of `hid_drake.hqp.HierarchicalQpSolver`."""
    plant = MultibodyPlant(0.0)
    add_robot(plant, description, model_error=scenario.model_error)
    plant.Finalize()
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    nominal = np.array([description.standing_joint_positions.get(n, 0.0) for n in names])
    hierarchy = description.robot_hierarchy(load_hierarchy(scenario.controller.hierarchy_name))
    controller = HierarchicalInverseDynamicsController(
        plant, description.contacts, hierarchy,
        formulation=scenario.controller.formulation, control_period=scenario.controller.period,
        nominal_joint_positions=nominal, nominal_base_rpy=description.standing_base_rpy,
        nominal_base_position=description.standing_base_position, solver_options=solver_options)
    controller.set_name("hid_controller")
    return controller


def make_controller_stack(scenario: Scenario, description,
                          solver_options: dict | None = None) -> ControllerStack:
    """The Diagram "controller": estimator -> HID -> torque loop (module docstring)."""
    builder = DiagramBuilder()
    hid = builder.AddSystem(make_hid_controller(scenario, description, solver_options))
    model = hid.whole_body_model.plant
    builder.ExportInput(hid.GetInputPort("com_reference"), "com_reference")

    estimator = None
    if scenario.estimator.kind == "ground_truth":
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
        if scenario.controller.contact_state == "estimated":
            builder.Connect(estimator.GetOutputPort("contact_state"), hid.GetInputPort("contact_state"))
        for name in ("estimated_state", "contact_state", "estimator_status"):
            builder.ExportOutput(estimator.GetOutputPort(name), name)

    if scenario.references.stepping is not None:   # the plan's contacts, swing feet and load ramps
        for name in STEP_PLAN_INPUTS:
            builder.ExportInput(hid.GetInputPort(name), name)
    elif scenario.controller.contact_state == "planned":
        planned = builder.AddSystem(ConstantVectorSource(np.ones(len(description.contacts))))
        planned.set_name("planned_contact_state")
        builder.Connect(planned.get_output_port(), hid.GetInputPort("contact_state"))

    torque_controller = None
    if scenario.actuation.kind == "hydraulic":
        torque_controller = builder.AddSystem(JointTorqueController.for_plant(
            model, hydraulics_config_for(scenario, description), period=scenario.controller.period,
            anti_windup=scenario.actuation.anti_windup))
        torque_controller.set_name("joint_torque_controller")
        builder.Connect(hid.GetOutputPort("joint_torque_command"),
                        torque_controller.GetInputPort("joint_torque_command"))
        builder.ExportInput(torque_controller.GetInputPort("load_cell_force"), "load_cell_force")
        position = torque_controller.GetInputPort("joint_position")   # (its own q̇: Eq. 15)
        if estimator is None:
            builder.ExportInput(position, "joint_position")
        else:
            builder.ConnectInput("joint_position", position)
        builder.ExportOutput(torque_controller.GetOutputPort("valve_command"), "valve_command")
    builder.ExportOutput(hid.GetOutputPort("joint_torque_command"), "joint_torque_command")
    builder.ExportOutput(hid.GetOutputPort("diagnostics"), "diagnostics")
    builder.ExportOutput(hid.GetOutputPort("predicted_centers_of_pressure"), "predicted_centers_of_pressure")

    diagram = builder.Build()
    diagram.set_name("controller")
    return ControllerStack(diagram, hid, estimator, torque_controller, model)


def standing_com_reference(description, com_offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """[CoM position (3) m; velocity (3); acceleration (3)] of the robot's standing pose
    (plus ``com_offset``), as the balance experiment's reference."""
    plant, instance = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, standing_state(plant, description))
    com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
    return np.concatenate([com + np.asarray(com_offset, dtype=float), np.zeros(6)])


def standing_torque(controller: HierarchicalInverseDynamicsController, description,
                    com_reference) -> np.ndarray:
    """[N m] (actuator order) what ``controller`` commands at t = 0 for the robot standing
    still at its model's standing state (its initialization event solves the same
    problem: the estimator's first output is that state): what the hydraulic chambers
    hold at the start (``actuation.start_with_standing_torques``)."""
    model = controller.whole_body_model.plant
    x0 = standing_state(model, description)
    q0, v0 = x0[:model.num_positions()], x0[model.num_positions():]
    return controller.inverse_dynamics().solve(
        q0, v0, controller.default_references(com_reference, q0)).tau


def build_hardware_diagram(scenario: Scenario, *, lcm=None):
    """(diagram, station, controller): the controller Diagram of ``scenario`` against the
    robot over LCM (``make_station(scenario, hardware=True, lcm=lcm)``, settings
    ``scenario.hardware.station``), with a constant ``com_reference`` at the standing CoM
    (+ ``scenario.references.com_offset``).

    ValueError when the controller does not command valves (actuation ideal) or has
    inputs the station does not provide.
    """
    description = load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
    controller = make_controller_stack(scenario, description).diagram
    if not controller.HasOutputPort("valve_command"):
        raise ValueError("the controller diagram has no valve_command output: the robot "
                         "takes valve currents (actuation HydraulicActuation)")
    station = make_station(scenario, hardware=True, description=description, lcm=lcm)
    builder = DiagramBuilder()
    builder.AddSystem(station)
    builder.AddSystem(controller)
    com_source = builder.AddNamedSystem("com_reference", ConstantVectorSource(
        standing_com_reference(description, scenario.references.com_offset)))
    unconnected = connect_station_and_controller(
        builder, station, controller, {"com_reference": com_source.get_output_port()})
    if unconnected:
        raise ValueError(f"the controller diagram has inputs the hardware station does not "
                         f"provide: {unconnected}")
    diagram = builder.Build()
    diagram.set_name("hardware")
    return diagram, station, controller
