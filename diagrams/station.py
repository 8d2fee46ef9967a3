"""The station: the robot behind its ports, simulated or over LCM, from one factory.

`make_station(scenario, meshcat=None, hardware=False)` is the one entry point, as
``MakeHardwareStation`` in the manipulation course (RussTedrake/manipulation): the
simulated robot (`SimulatedStation`, built here) or the robot over LCM
(`hid_drake.diagrams.hardware.HardwareStation`), both named "station" and both exporting
the station interface of `hid_drake.diagrams.interface` (valve_command in; joint_position,
joint_velocity, load_cell_force, imu, foot_wrenches out), so the controller Diagram
(`hid_drake.diagrams.controller`) connects to either by port name.

The simulated station's ports:

      input   valve_command (n) [mA]            servo-valve currents, actuator order
              (actuation ideal: joint_torque_command (n) [N m] instead)
      outputs joint_position (n) [rad], joint_velocity (n) [rad/s]   joint encoders
              load_cell_force (n) [N]           piston load cells (hydraulic only)
              imu (10)                          [quaternion wxyz (4); angular velocity (3)
                                                 rad/s; specific force (3) m/s^2], IMU frame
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

Inside: MultibodyPlant (``scenario.plant``) + SceneGraph + ground + the scenario's scene
(`add_scene` before ``Finalize``; a moving scene's set-point source drives its joints
through the plant's desired-state input), PushDisturbance, FootWrenchSensor (true contact
wrenches), HydraulicActuator (valve -> torque, on the true joint positions and
velocities), the sensors of `add_robot_sensors` (encoders, IMU from Drake's
Accelerometer/Gyroscope, load cells on the piston force, foot F/T), and with a Meshcat
the visualization of ``ApplyVisualizationConfig``.

Event order at t_k (all periodic at the plant step / control period, offset 0): the
plant steps first (an unrestricted update: sampled output ports), beside it the sensors
advance their sample and the HID controller (also unrestricted) computes tau_k from the
estimate of the readings of x_k; then the discrete updates read x_{k+1}: the estimator
its new readings, the torque loop tau_k and the load cells, the actuator the valve
command of t_{k-1} (one tick of transport, as the 1 kHz valve link).

Visualization: Meshcat through Drake's ``ApplyVisualizationConfig`` inside the station,
only when a Meshcat is passed (headless runs and tests add nothing); its LCM publishers
go to an in-process ``memq://`` bus (no network).
"""

from pathlib import Path

from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import MatrixGain, PassThrough
from hid_drake.systems.balance_visualizer import add_station_visualization

from hid_drake.diagrams.hardware import HardwareStationConfig, make_hardware_station
from hid_drake.diagrams.interface import STATION_SENSOR_OUTPUTS, StationPorts
from hid_drake.diagrams.scenario import Scenario
from hid_drake.diagrams.scenes import add_scene, scene_robot_description
from hid_drake.model_error import JointFriction
from hid_drake.robots import add_ground, add_robot, load_robot_description
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor
from hid_drake.systems.hydraulic_actuator import (
    HydraulicActuator,
    HydraulicsConfig,
    load_hydraulics_config,
)
from hid_drake.systems.push_disturbance import PushDisturbance, push_from_direction
from hid_drake.systems.sensors import add_robot_sensors

__all__ = ["SimulatedStation", "make_station", "add_simulated_robot", "hydraulics_config_for",
           "scenario_robot_description"]


def scenario_robot_description(scenario: Scenario):
    """The scenario's `RobotDescription`: ``robot`` (with ``packages``), its standing pose
    on the scenario's scene (e.g. one foot raised onto the block), crouched by ``crouch``."""
    description = load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
    return scene_robot_description(description, scenario.environment.scene, scenario.robot.crouch)


def hydraulics_config_for(scenario: Scenario, description) -> HydraulicsConfig:
    """The hydraulics of the scenario's robot (`HydraulicActuation.hydraulics`, or
    ``<robot YAML stem>_hydraulics.yaml`` beside the robot's YAML); ValueError naming
    the file when there is none."""
    name = scenario.actuation.hydraulics
    if not name:
        robot_yaml = Path(description.yaml_path)
        path = robot_yaml.with_name(f"{robot_yaml.stem}_hydraulics.yaml")
        if not path.is_file():
            raise ValueError(f"actuation HydraulicActuation needs the hydraulics of robot {description.name!r}: "
                             f"{path} does not exist; write one (models/README.md, 'Hydraulics'), set "
                             f"actuation.hydraulics, or use actuation IdealActuation (--actuation ideal)")
        name = str(path)
    return load_hydraulics_config(name)


# ------------------------------------------------------------------------- station

def add_simulated_robot(builder: DiagramBuilder, scenario: Scenario, description):
    """Add the physics of the simulated robot to ``builder``: the plant (``scenario.plant``)
    with the robot, the ground and the scenario's scene (`add_scene`), the push and the
    true foot wrenches.

    Returns (plant, scene_graph, instance, ports) with ports:
    ``joint_torque_command`` (the plant's actuation input of the robot), ``robot_state``
    (true [q; v] of the robot's model instance), ``foot_wrenches``,
    ``centers_of_pressure``, ``foot_normal_forces`` (true, from the contact results),
    ``push_force``, and for a moving scene ``true_scene_state`` (the scene's [q; v]).
    """
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name("plant")
    instance = add_robot(plant, description)
    friction = scenario.environment.friction
    add_ground(plant, static_friction=friction, dynamic_friction=friction)
    scene = add_scene(plant, scenario.environment.scene, description)  # before Finalize
    plant.Finalize()

    pushes = [push_from_direction(p.start_time, p.duration, p.force, p.direction_deg, p.height,
                                  heading_deg=description.standing_heading_deg)
              for p in scenario.disturbances.pushes]
    bodies = {p.body or description.floating_base_body for p in scenario.disturbances.pushes}
    if len(bodies) > 1:
        raise ValueError(f"all pushes of a scenario must act on the same body, got {sorted(bodies)}")
    body = bodies.pop() if bodies else description.floating_base_body
    push = builder.AddSystem(PushDisturbance(plant, body, pushes))
    push.set_name("push_disturbance")
    builder.Connect(push.GetOutputPort("applied_spatial_force"),
                    plant.get_applied_spatial_force_input_port())
    if scenario.model_error.has_friction:   # unmodelled joint friction (hid_drake.model_error)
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


class SimulatedStation(Diagram, StationPorts):
    """The simulated robot: the Diagram "station" of a scenario (ports in the module
    docstring).  Build it with `make_station`.

    Handles: ``plant`` (the simulated MultibodyPlant: robot, ground, scene),
    ``scene_graph``, ``instance`` (the robot's ModelInstanceIndex), ``actuator`` (the
    HydraulicActuator, None with ideal actuation), ``sensor_config`` (the
    RobotSensorsConfig simulated).  Their contexts: ``GetMyContextFromRoot``.
    """

    def __init__(self, scenario: Scenario, description, meshcat=None):
        Diagram.__init__(self)
        builder = DiagramBuilder()
        plant, scene_graph, instance, physics = add_simulated_robot(builder, scenario, description)
        n = plant.num_actuated_dofs(instance)
        sensor_config = scenario.effective_sensor_config()
        imu_body = sensor_config.imu.body or description.floating_base_body
        if imu_body != description.floating_base_body:
            raise ValueError(f"sensors imu body {imu_body!r}: the state estimator needs the IMU on "
                             f"the floating base {description.floating_base_body!r}")

        actuator = None
        if scenario.actuation.kind == "hydraulic":
            actuator = builder.AddSystem(HydraulicActuator.for_plant(
                plant, hydraulics_config_for(scenario, description), model_instance=instance,
                substeps=scenario.actuation.substeps))
            actuator.set_name("hydraulic_actuator")
            # The pistons move with the true joints (actuator order).
            joints = [plant.get_joint_actuator(a).joint().index()
                      for a in plant.GetJointActuatorIndices(instance)]
            selector = plant.MakeStateSelectorMatrix(joints)     # [q_joints; v_joints] from the plant state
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
        for name in STATION_SENSOR_OUTPUTS:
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
            add_station_visualization(builder, plant, scene_graph, meshcat,  # arrows to scale
                                      scenario.experiment.visualization, DrakeLcm("memq://null"),
                                      [instance])
        builder.BuildInto(self)
        self.set_name("station")
        self.plant, self.scene_graph, self.instance = plant, scene_graph, instance
        self.actuator, self.sensor_config = actuator, sensor_config


def make_station(scenario: Scenario, meshcat=None, hardware: bool | None = None, *,
                 description=None, lcm=None):
    """The Diagram "station" of ``scenario``: a `SimulatedStation`, or with ``hardware``
    the robot over LCM (`hid_drake.diagrams.hardware.HardwareStation`), both with the
    station interface (`hid_drake.diagrams.interface`).

    ``hardware``: None = the scenario's ``hardware``.  ``meshcat``: the simulated
    station's visualization (the hardware one draws nothing).  ``description``: the
    robot (default `scenario_robot_description`).  ``lcm``: the hardware station's bus
    (None: ``scenario.hardware.station.lcm_buses``; a URL, a DrakeLcm or LcmBuses: see
    `make_hardware_station`); its settings are ``scenario.hardware.station`` and its
    command rate ``scenario.controller.period``.
    """
    hardware = scenario.hardware.enabled if hardware is None else hardware
    if hardware:
        if description is None:
            description = load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
        config = scenario.hardware.station or HardwareStationConfig()
        return make_hardware_station(description, config, lcm=lcm,
                                     control_period=scenario.controller.period)
    if description is None:
        description = scenario_robot_description(scenario)
    return SimulatedStation(scenario, description, meshcat)
