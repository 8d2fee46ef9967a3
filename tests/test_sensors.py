"""The robot's sensors (hid_drake.systems.sensors), each against an independent computation:
analytic rigid-body motion, the simulated plant's own kinematics, or sample statistics of
the configured noise."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains, SpatialInertia, UnitInertia
from pydrake.multibody.math import SpatialVelocity
from pydrake.common.eigen_geometry import Quaternion
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink
from pydrake.systems.sensors import Accelerometer, Gyroscope

from hid_drake import _core
from hid_drake.robots import add_ground, add_robot, load_robot_description, standing_state
from hid_drake.systems.sensors import (
    FootForceTorqueConfig,
    ImuConfig,
    ImuMeasurement,
    ImuOrientationSensor,
    JointEncoderConfig,
    JointEncoders,
    LoadCellConfig,
    NoisyVectorSensor,
    RobotSensorsConfig,
    add_robot_sensors,
    load_sensors_config,
    quantize,
    set_sensor_noise_seed,
    standard_normal_samples,
)

G = 9.81
T = 1e-3


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """log(R) as a rotation vector (small or moderate angles)."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.zeros(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return w * angle / (2.0 * math.sin(angle))


def quaternion_to_rotation(wxyz) -> np.ndarray:
    wxyz = np.asarray(wxyz, float)
    return RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))).matrix()


# ----------------------------------------------------------------- IMU on a free body

def imu_on_free_body(X_BS: RigidTransform, gravity: bool, on_ground: bool, config: ImuConfig | None = None):
    """A discrete (1 ms SAP) plant with one box, its IMU chain as add_robot_sensors wires it."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=T, discrete_contact_approximation="sap"),
                                           builder)
    size = np.array([0.3, 0.2, 0.1])
    inertia = SpatialInertia(2.0, np.zeros(3), UnitInertia.SolidBox(*size))
    box = plant.AddRigidBody("box", inertia)
    if on_ground:
        from pydrake.geometry import AddContactMaterial, ProximityProperties
        from pydrake.multibody.plant import CoulombFriction
        props = ProximityProperties()
        AddContactMaterial(dissipation=50.0, point_stiffness=1e6, friction=CoulombFriction(1.0, 1.0),
                           properties=props)
        for i, (x, y) in enumerate([(-1, -1), (-1, 1), (1, -1), (1, 1)]):
            from pydrake.geometry import Sphere
            plant.RegisterCollisionGeometry(box, RigidTransform([x * 0.14, y * 0.09, -0.05]), Sphere(0.005),
                                            f"corner{i}", props)
        add_ground(plant)
    else:
        plant.RegisterVisualGeometry(box, RigidTransform(), Box(*size), "box", np.ones(4))
    if not gravity:
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    config = config or RobotSensorsConfig.ideal().imu
    g = np.asarray(plant.gravity_field().gravity_vector())
    accelerometer = builder.AddSystem(Accelerometer(box, X_BS, g))
    gyroscope = builder.AddSystem(Gyroscope(box, X_BS))
    orientation = builder.AddSystem(ImuOrientationSensor(plant, box, X_BS))
    imu = builder.AddSystem(ImuMeasurement(config, T, seed=3))
    for sensor in (accelerometer, gyroscope):
        builder.Connect(plant.get_body_poses_output_port(), sensor.get_body_poses_input_port())
        builder.Connect(plant.get_body_spatial_velocities_output_port(), sensor.get_body_velocities_input_port())
    builder.Connect(plant.get_body_spatial_accelerations_output_port(), accelerometer.get_body_accelerations_input_port())
    builder.Connect(plant.get_body_poses_output_port(), orientation.GetInputPort("body_poses"))
    builder.Connect(orientation.GetOutputPort("orientation"), imu.GetInputPort("orientation"))
    builder.Connect(gyroscope.get_measurement_output_port(), imu.GetInputPort("angular_velocity"))
    builder.Connect(accelerometer.get_measurement_output_port(), imu.GetInputPort("linear_acceleration"))
    diagram = builder.Build()
    return diagram, plant, box, imu


X_BS_TILTED = RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.05, -0.04, 0.03])


def test_accelerometer_of_a_box_at_rest_reads_plus_g_up():
    """A box resting on the ground: specific force = −g = +9.81 m/s² along world z, read in
    the (tilted, offset) sensor frame S: R_SW [0, 0, 9.81]."""
    diagram, plant, box, imu = imu_on_free_body(X_BS_TILTED, gravity=True, on_ground=True)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, box, RigidTransform(RollPitchYaw(0, 0, 0.7), [0.1, 0.2, 0.055]))
    simulator.AdvanceTo(0.5)
    X_WS = plant.EvalBodyPoseInWorld(plant_context, box).multiply(X_BS_TILTED)
    reading = imu.GetOutputPort("imu").Eval(imu.GetMyContextFromRoot(context))
    expected = X_WS.rotation().inverse().multiply(np.array([0.0, 0.0, G]))
    np.testing.assert_allclose(reading[7:10], expected, atol=1e-4)
    np.testing.assert_allclose(reading[4:7], 0.0, atol=1e-4)


def test_accelerometer_in_free_fall_reads_zero():
    diagram, plant, box, imu = imu_on_free_body(X_BS_TILTED, gravity=True, on_ground=False)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(0.05)
    reading = imu.GetOutputPort("imu").Eval(imu.GetMyContextFromRoot(context))
    np.testing.assert_allclose(reading[7:10], 0.0, atol=1e-9)
    # the sampled acceleration of a discrete plant is "at rest" before its first step
    context.SetTime(0.0)
    fresh = diagram.CreateDefaultContext()
    at_start = imu.GetOutputPort("imu").Eval(imu.GetMyContextFromRoot(fresh))
    np.testing.assert_allclose(at_start[7:10], RotationMatrix(RollPitchYaw(0.3, -0.2, 0.5)).inverse().multiply(
        np.array([0.0, 0.0, G])), atol=1e-12)


def test_gyroscope_orientation_and_centripetal_acceleration_of_a_spinning_body():
    """Zero gravity, a box spinning at 2 rad/s about its principal z axis while drifting:
    gyro = R_SB ω_B; accelerometer at p_BS = R_SB (ω × (ω × p_BS)); orientation = the
    plant's pose of S."""
    diagram, plant, box, imu = imu_on_free_body(X_BS_TILTED, gravity=False, on_ground=False)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    R_WB0 = RotationMatrix(RollPitchYaw(0.4, 0.1, -0.3))
    w_B = np.array([0.0, 0.0, 2.0])
    plant.SetFreeBodyPose(plant_context, box, RigidTransform(R_WB0, [0.0, 0.0, 1.0]))
    plant.SetFreeBodySpatialVelocity(plant_context, box, SpatialVelocity(R_WB0.multiply(w_B), [0.3, -0.1, 0.2]))
    R_SB = X_BS_TILTED.rotation().inverse()
    p_BS = X_BS_TILTED.translation()
    for t in (0.013, 0.2):
        simulator.AdvanceTo(t)
        reading = imu.GetOutputPort("imu").Eval(imu.GetMyContextFromRoot(context))
        np.testing.assert_allclose(reading[4:7], R_SB.multiply(w_B), atol=1e-9)
        np.testing.assert_allclose(reading[7:10], R_SB.multiply(np.cross(w_B, np.cross(w_B, p_BS))), atol=1e-9)
        R_WS = plant.EvalBodyPoseInWorld(plant_context, box).rotation().multiply(X_BS_TILTED.rotation())
        np.testing.assert_allclose(quaternion_to_rotation(reading[0:4]), R_WS.matrix(), atol=1e-12)
        assert reading[0] >= 0.0


# ---------------------------------------------------------- the robot standing still

def standing_robot_with_sensors(config: RobotSensorsConfig, duration_log_period=T, piston_force=None,
                                sampled_output_ports=True):
    """The biped held in its standing pose by stiff joint PD (a statue on the ground), with
    add_robot_sensors (its own FootWrenchSensor) and loggers on every reading."""
    description = load_robot_description("sarcos_lower_body")
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=T, discrete_contact_approximation="sap",
                                                      use_sampled_output_ports=sampled_output_ports), builder)
    instance = add_robot(plant, description)
    add_ground(plant)
    for k in range(plant.num_actuators()):
        plant.get_mutable_joint_actuator(JointActuatorIndex(k)).set_controller_gains(PdControllerGains(p=3000.0, d=30.0))
    plant.Finalize()
    x0 = standing_state(plant, description)
    q0 = x0[:plant.num_positions()]
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(instance)]
    desired = np.concatenate([[q0[j.position_start()] for j in joints], np.zeros(len(joints))])
    source = builder.AddSystem(ConstantVectorSource(desired))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    if piston_force is not None:
        force_source = builder.AddSystem(ConstantVectorSource(piston_force))
        piston_force = force_source.get_output_port()
    ports = add_robot_sensors(builder, plant, description, config, piston_force=piston_force)
    logs = {}
    for name, port in list(ports.items()) + [("true_state", plant.get_state_output_port())]:
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), duration_log_period))
        builder.Connect(port, logs[name].get_input_port())
    diagram = builder.Build()
    return diagram, plant, description, x0, ports, logs


def run(diagram, plant, x0, duration, seed=None):
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), x0)
    if seed is not None:
        assert set_sensor_noise_seed(diagram, context, seed) == 4  # encoders, imu, F/T, load cells
    simulator.AdvanceTo(duration)
    return context


def test_standing_robot_ideal_readings_match_the_plant():
    """With RobotSensorsConfig.ideal() every station reading is the simulated truth: joint
    positions and velocities (actuator order, read from the plant with the joints' own
    starts), IMU +g up with the pelvis level, foot normal forces carrying the weight."""
    diagram, plant, description, x0, ports, logs = standing_robot_with_sensors(RobotSensorsConfig.ideal())
    context = run(diagram, plant, x0, 0.4)
    plant_context = plant.GetMyContextFromRoot(context)
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]

    def read(name):
        port = ports[name]
        return port.Eval(port.get_system().GetMyContextFromRoot(context))

    np.testing.assert_array_equal(read("joint_position"), [j.GetOnePosition(plant_context) for j in joints])
    np.testing.assert_array_equal(read("joint_velocity"), [j.GetOneVelocity(plant_context) for j in joints])
    imu = read("imu")
    pelvis = plant.GetBodyByName(description.floating_base_body)
    X_WP = plant.EvalBodyPoseInWorld(plant_context, pelvis)
    np.testing.assert_allclose(quaternion_to_rotation(imu[0:4]), X_WP.rotation().matrix(), atol=1e-12)
    w_P = X_WP.rotation().inverse().multiply(plant.EvalBodySpatialVelocityInWorld(plant_context, pelvis).rotational())
    np.testing.assert_allclose(imu[4:7], w_P, atol=1e-12)
    # specific force R_SW (a_WS − g) from the plant's own (sampled) pelvis acceleration; the
    # PD-held statue still sways at ~1 cm/s, so this is near but not exactly +g up
    A_WP = plant.get_body_spatial_accelerations_output_port().Eval(plant_context)[int(pelvis.index())]
    expected = X_WP.rotation().inverse().multiply(A_WP.translational() - plant.gravity_field().gravity_vector())
    np.testing.assert_allclose(imu[7:10], expected, atol=1e-12)
    np.testing.assert_allclose(imu[7:10], [0.0, 0.0, G], atol=0.2)
    wrenches = read("foot_wrenches")
    weight = plant.CalcTotalMass(plant_context) * G
    assert abs(wrenches[2] + wrenches[8] - weight) < 0.01 * weight


@pytest.mark.parametrize("sampled_output_ports", [True, False])
def test_all_zero_config_is_ideal_on_a_discrete_plant(sampled_output_ports):
    """All numbers zero (filtered differentiation kept, time constant 0): the difference
    quotient of exact positions is exactly the discrete plant's velocity, q_k = q_{k−1} + h v_k,
    in the logged readings, whichever stage the plant steps in (sampled output ports: an
    unrestricted update before the discrete ones; without: a discrete update)."""
    zero = RobotSensorsConfig(
        imu=ImuConfig(orientation_noise_std=0.0, orientation_bias_rpy=[0.0] * 3, angular_velocity_noise_std=0.0,
                      angular_velocity_bias=[0.0] * 3, angular_velocity_resolution=0.0,
                      linear_acceleration_noise_std=0.0, linear_acceleration_bias=[0.0] * 3,
                      linear_acceleration_resolution=0.0),
        joint_encoders=JointEncoderConfig(position_noise_std=0.0, position_resolution=0.0,
                                          velocity_filter_time_constant=0.0, velocity_noise_std=0.0),
        load_cells=LoadCellConfig(noise_std=0.0, resolution=0.0),
        foot_force_torque=FootForceTorqueConfig(force_noise_std=0.0, torque_noise_std=0.0, force_resolution=0.0,
                                                torque_resolution=0.0))
    assert zero.joint_encoders.velocity_source == "filtered_differentiation"
    diagram, plant, description, x0, ports, logs = standing_robot_with_sensors(
        zero, sampled_output_ports=sampled_output_ports)
    assert ports["joint_velocity"].get_system().update_kind == ("unrestricted" if sampled_output_ports else "discrete")
    x0 = x0.copy()
    x0[plant.GetJointByName("l_knee_flexion").position_start()] += 0.05  # the PD pulls it back: motion
    context = run(diagram, plant, x0, 0.1)
    truth = logs["true_state"].FindLog(context).data().T
    velocity = logs["joint_velocity"].FindLog(context).data().T
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    rows = plant.num_positions() + np.array([j.velocity_start() for j in joints])
    assert np.max(np.abs(truth[:, rows])) > 0.1
    np.testing.assert_allclose(velocity[1:], truth[1:, rows], atol=1e-10)


# ------------------------------------------------------------ quantisation and noise

def test_quantize_function():
    x = np.array([0.04, 0.06, -0.26, 1.234567, 7.0])
    res = np.array([0.1, 0.1, 0.1, 0.0, 2.0])
    np.testing.assert_allclose(quantize(x, res), [0.0, 0.1, -0.3, 1.234567, 8.0], atol=1e-15)


def test_encoder_quantisation_step_is_exactly_the_resolution():
    """A slow ramp through a quantised encoder: every reading is an integer multiple of the
    resolution, within half a step of the truth, and consecutive readings differ by 0 or
    exactly one step."""
    description = load_robot_description("sarcos_lower_body")
    from hid_drake.robots import make_robot_plant
    plant, _ = make_robot_plant(description)
    resolution = 2.0 * math.pi / 2 ** 12
    encoders = JointEncoders(plant, JointEncoderConfig(position_noise_std=0.0, position_resolution=resolution,
                                                       velocity_filter_time_constant=0.0))
    context = encoders.CreateDefaultContext()
    x = standing_state(plant, description)
    joint = plant.get_joint_actuator(plant.GetJointActuatorIndices()[3]).joint()
    readings, truth = [], []
    for k, q in enumerate(np.linspace(0.3, 0.3 + 20 * resolution, 1001)):
        x[joint.position_start()] = q
        encoders.GetInputPort("plant_state").FixValue(context, x)
        context.SetTime(k * T)
        readings.append(encoders.GetOutputPort("joint_position").Eval(context)[3])
        truth.append(q)
    readings, truth = np.array(readings), np.array(truth)
    steps = readings / resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.max(np.abs(readings - truth)) <= 0.5 * resolution + 1e-12
    jumps = np.diff(readings)
    assert set(np.round(jumps[np.abs(jumps) > 1e-12] / resolution, 9)) == {1.0}
    assert np.count_nonzero(np.abs(jumps) > 1e-12) == 20


class _FirstReading(LeafSystem):
    """Stores, in its own initialization event, the ``joint_velocity`` it reads."""

    def __init__(self, n):
        super().__init__()
        self.DeclareVectorInputPort("joint_velocity", n)
        self._index = self.DeclareDiscreteState(np.full(n, np.nan))
        self.DeclareInitializationDiscreteUpdateEvent(self._store)

    def _store(self, context, state):
        state.get_mutable_vector(self._index).SetFromVector(self.get_input_port().Eval(context))

    def stored(self, context):
        return context.get_discrete_state(self._index).get_value().copy()


def test_differentiated_velocity_of_a_robot_at_rest_is_zero_for_initialization_consumers():
    """A consumer whose initialization event runs beside the encoders' (the torque loop,
    the estimator) reads velocity 0 for a robot at rest, not (q_0 - 0) / T; so do the
    readings after the initialization and after a step; positions are the plant's."""
    description = load_robot_description("sarcos_lower_body")
    from hid_drake.robots import make_robot_plant
    plant, _ = make_robot_plant(description)
    encoders = JointEncoders(plant, JointEncoderConfig(position_noise_std=0.0, position_resolution=0.0))
    assert encoders.velocity_filter_coefficient > 0   # filtered differentiation
    x = standing_state(plant, description)
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    q_joints = x[[j.position_start() for j in joints]]
    assert np.max(np.abs(q_joints)) > 0.1
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(x))
    builder.AddSystem(encoders)
    consumer = builder.AddSystem(_FirstReading(len(joints)))
    builder.Connect(source.get_output_port(), encoders.GetInputPort("plant_state"))
    builder.Connect(encoders.GetOutputPort("joint_velocity"), consumer.get_input_port())
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    encoder_context = encoders.GetMyContextFromRoot(context)
    np.testing.assert_array_equal(encoders.GetOutputPort("joint_velocity").Eval(encoder_context), 0.0)
    simulator.Initialize()
    np.testing.assert_array_equal(consumer.stored(consumer.GetMyContextFromRoot(context)), 0.0)
    np.testing.assert_array_equal(encoders.GetOutputPort("joint_velocity").Eval(encoder_context), 0.0)
    simulator.AdvanceTo(2.5 * T)
    np.testing.assert_array_equal(encoders.GetOutputPort("joint_velocity").Eval(encoder_context), 0.0)
    np.testing.assert_array_equal(encoders.GetOutputPort("joint_position").Eval(encoder_context), q_joints)


def logged_readings(sensor, inputs: dict, output: str, num_samples: int) -> np.ndarray:
    """(num_samples, size) readings of ``sensor`` with constant inputs, logged every sample
    period of a simulation (its sample counter advances in its periodic update)."""
    builder = DiagramBuilder()
    system = builder.AddSystem(sensor)
    for name, value in inputs.items():
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), system.GetInputPort(name))
    port = system.GetOutputPort(output)
    log = builder.AddSystem(VectorLogSink(port.size(), sensor.sample_period))
    builder.Connect(port, log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo((num_samples - 0.5) * sensor.sample_period)
    data = log.FindLog(simulator.get_context()).data().T
    assert data.shape[0] == num_samples
    return data


def test_vector_sensor_noise_statistics_match_the_settings():
    std = np.array([0.5, 2.0, 0.02])
    bias = np.array([1.0, -2.0, 0.1])
    ideal = np.array([10.0, 20.0, -3.0])
    sensor = NoisyVectorSensor(3, "ideal", "reading", noise_std=std, bias=bias, seed=11, stream=5)
    N = 20000
    samples = logged_readings(sensor, {"ideal": ideal}, "reading", N)
    error = samples - ideal
    assert np.all(np.abs(error.mean(axis=0) - bias) < 4.0 * std / math.sqrt(N))
    np.testing.assert_allclose(error.std(axis=0), std, rtol=0.03)
    centred = (error - error.mean(axis=0)) / error.std(axis=0)
    assert np.all(np.abs(np.corrcoef(centred.T)[np.triu_indices(3, 1)]) < 0.03)       # independent channels
    assert np.all(np.abs(np.mean(centred[1:] * centred[:-1], axis=0)) < 0.03)          # white in time
    # a reading is a function of the sample counter in the state, not of the time
    context = sensor.CreateDefaultContext()
    sensor.get_input_port(0).FixValue(context, ideal)
    a = sensor.get_output_port(0).Eval(context).copy()
    context.SetTime(0.7 * T)
    np.testing.assert_array_equal(sensor.get_output_port(0).Eval(context), a)
    np.testing.assert_array_equal(a, samples[0])


def test_filtered_velocity_noise_matches_the_filter_formula():
    """White position noise σ through v_k = α v_{k−1} + (1 − α)(q_k − q_{k−1})/T has
    std σ (1 − α)/T sqrt(2/(1 + α)) (sum of the squared impulse response)."""
    from hid_drake.robots import make_robot_plant
    description = load_robot_description("sarcos_lower_body")
    plant, _ = make_robot_plant(description)
    sigma, tau = 1e-4, 0.004
    encoders = JointEncoders(plant, JointEncoderConfig(position_noise_std=sigma, position_resolution=0.0,
                                                       velocity_filter_time_constant=tau), seed=4)
    diagram_builder = DiagramBuilder()
    system = diagram_builder.AddSystem(encoders)
    source = diagram_builder.AddSystem(ConstantVectorSource(standing_state(plant, description)))
    diagram_builder.Connect(source.get_output_port(), system.GetInputPort("plant_state"))
    log = diagram_builder.AddSystem(VectorLogSink(14, T))
    diagram_builder.Connect(system.GetOutputPort("joint_velocity"), log.get_input_port())
    diagram = diagram_builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(3.0)
    v = log.FindLog(simulator.get_context()).data()[:, 100:]   # past the filter's start-up
    alpha = math.exp(-T / tau)
    assert encoders.velocity_filter_coefficient == pytest.approx(alpha)
    expected = sigma * (1.0 - alpha) / T * math.sqrt(2.0 / (1.0 + alpha))
    np.testing.assert_allclose(v.std(axis=1), expected, rtol=0.05)
    assert np.all(np.abs(v.mean(axis=1)) < 4.0 * expected / math.sqrt(v.shape[1] / 20))


def test_imu_noise_and_bias_statistics_match_the_settings():
    config = ImuConfig()
    R_true = RotationMatrix(RollPitchYaw(0.2, -0.1, 1.0))
    w, f = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.2, 9.8])
    N = 10000
    readings = logged_readings(ImuMeasurement(config, T, seed=21),
                               {"orientation": R_true.ToQuaternion().wxyz(), "angular_velocity": w,
                                "linear_acceleration": f}, "imu", N)
    R_bias = RollPitchYaw(config.orientation_bias_rpy).ToRotationMatrix().matrix()
    assert np.all(readings[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(readings[:, 0:4], axis=1), 1.0, atol=1e-12)
    # R_meas = R_noise R_bias R_true
    angle_errors = np.array([rotation_vector(quaternion_to_rotation(r[0:4]) @ R_true.matrix().T @ R_bias.T)
                             for r in readings])
    np.testing.assert_allclose(angle_errors.std(axis=0), config.orientation_noise_std, rtol=0.04)
    assert np.all(np.abs(angle_errors.mean(axis=0)) < 4 * config.orientation_noise_std / math.sqrt(N))
    std = np.r_[np.full(3, config.angular_velocity_noise_std), np.full(3, config.linear_acceleration_noise_std)]
    bias = np.r_[config.angular_velocity_bias, config.linear_acceleration_bias]
    error = readings[:, 4:10] - np.r_[w, f]
    # the resolution (1.6e-4, 1.5e-3) is far below the noise: it adds resolution²/12 of variance
    resolution = np.r_[np.full(3, config.angular_velocity_resolution), np.full(3, config.linear_acceleration_resolution)]
    np.testing.assert_allclose(error.std(axis=0), np.sqrt(std ** 2 + resolution ** 2 / 12), rtol=0.04)
    assert np.all(np.abs(error.mean(axis=0) - bias) < 4 * std / math.sqrt(N) + resolution / 2)
    steps = readings[:, 4:10] / resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_gyro_bias_is_a_random_walk_of_the_configured_density():
    """Gyro white noise and quantisation off: the reading's error is the bias b_k, a random
    walk from the turn-on bias b_0 with steps of std K √T, independent between samples
    and axes (sample statistics over 20000 steps), in the gyro channels only."""
    K = 0.01   # rad/s/√s, exaggerated so the walk is large against nothing
    b0 = [0.002, -0.0015, 0.001]
    config = ImuConfig(orientation_noise_std=0.0, orientation_bias_rpy=[0.0] * 3, angular_velocity_noise_std=0.0,
                       angular_velocity_bias=b0, angular_velocity_bias_random_walk=K,
                       angular_velocity_resolution=0.0, linear_acceleration_noise_std=0.0,
                       linear_acceleration_bias=[0.0] * 3, linear_acceleration_resolution=0.0)
    w, f = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.2, 9.8])
    N = 20001
    readings = logged_readings(ImuMeasurement(config, T, seed=4),
                               {"orientation": [1.0, 0.0, 0.0, 0.0], "angular_velocity": w,
                                "linear_acceleration": f}, "imu", N)
    bias = readings[:, 4:7] - w
    np.testing.assert_allclose(bias[0], b0, atol=1e-15)
    steps = np.diff(bias, axis=0)
    np.testing.assert_allclose(steps.std(axis=0), K * math.sqrt(T), rtol=0.03)
    assert np.all(np.abs(steps.mean(axis=0)) < 4 * K * math.sqrt(T) / math.sqrt(N))
    lag1 = [np.corrcoef(steps[1:, i], steps[:-1, i])[0, 1] for i in range(3)]
    assert np.all(np.abs(lag1) < 4 / math.sqrt(N))
    assert abs(np.corrcoef(steps[:, 0], steps[:, 1])[0, 1]) < 4 / math.sqrt(N)
    np.testing.assert_array_equal(readings[:, 7:10], np.tile(f, (N, 1)))   # the accelerometer does not walk
    # the white noise's stream is not the walk's: with both on, the white part is unchanged
    noisy = dataclasses.replace(config, angular_velocity_noise_std=0.003)
    both = logged_readings(ImuMeasurement(noisy, T, seed=4),
                           {"orientation": [1.0, 0.0, 0.0, 0.0], "angular_velocity": w,
                            "linear_acceleration": f}, "imu", 50)
    white = np.array([0.003 * standard_normal_samples(4, 2, k, 9)[3:6] for k in range(50)])
    np.testing.assert_allclose(both[:, 4:7] - readings[:50, 4:7], white, atol=1e-15)


# ---------------------------------------------------------------- seeds and configs

def test_counter_based_generator_is_a_pure_function():
    a = standard_normal_samples(7, 2, 123, 10)
    np.testing.assert_array_equal(a, standard_normal_samples(7, 2, 123, 10))
    assert not np.allclose(a, standard_normal_samples(8, 2, 123, 10))
    assert not np.allclose(a, standard_normal_samples(7, 3, 123, 10))
    assert not np.allclose(a, standard_normal_samples(7, 2, 124, 10))
    # a longer draw starts with the shorter one (no overlap between samples k and k + 1)
    np.testing.assert_array_equal(standard_normal_samples(7, 2, 123, 30)[:10], a)


def test_generator_is_numpys_philox_stream_through_box_muller():
    """The compiled generator against an independent computation: numpy's own Philox4x64-10
    (its raw words for key = seed, counter = (0, k, stream, 0)), turned into normals by
    Box-Muller in numpy."""
    seed, stream, k, size = 2 ** 40 + 17, 3, 987654, 11
    words = np.random.Philox(key=seed, counter=[0, k, stream, 0]).random_raw(12)
    u = ((words >> np.uint64(11)).astype(float) + 1.0) * 2.0 ** -53    # (0, 1]
    radius, angle = np.sqrt(-2.0 * np.log(u[0::2])), 2.0 * np.pi * u[1::2]
    expected = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]).ravel()[:size]
    np.testing.assert_allclose(standard_normal_samples(seed, stream, k, size), expected, rtol=1e-14, atol=1e-15)
    assert tuple(int(w) for w in words[:4]) == _core.philox4x64(1, k, stream, 0, seed, 0)


def test_generator_draws_standard_normal_numbers():
    """Across 40,000 samples of 4 numbers: mean 0, variance 1, the normal's tail fractions
    and no correlation between the numbers of a draw or successive samples."""
    draws = np.array([standard_normal_samples(11, 1, k, 4) for k in range(40000)])
    x = draws.ravel()
    n = x.size
    assert abs(x.mean()) < 4 / math.sqrt(n)
    assert abs(x.var() - 1.0) < 4 * math.sqrt(2 / n)
    for threshold, tail in ((1.0, 0.3173), (2.0, 0.0455), (3.0, 0.0027)):
        fraction = np.mean(np.abs(x) > threshold)
        assert abs(fraction - tail) < 4 * math.sqrt(tail * (1 - tail) / n), (threshold, fraction)
    correlation = np.corrcoef(np.column_stack([draws, np.roll(draws[:, 0], 1)]).T)
    off_diagonal = correlation[~np.eye(5, dtype=bool)]
    assert np.all(np.abs(off_diagonal) < 4 / math.sqrt(draws.shape[0]))


def test_generator_needs_a_float_output_array():
    with pytest.raises(TypeError):
        _core.standard_normals(1, 1, 0, np.zeros(4, dtype=np.float32))
    with pytest.raises(TypeError):
        _core.standard_normals(-1, 1, 0, np.zeros(4))


def test_readings_are_reproducible_by_seed():
    """Two separately built diagrams with the same seed give bit-identical readings; another
    seed (set in the Context) gives others; a cloned context continues identically."""
    config = RobotSensorsConfig(seed=5)
    forces = np.linspace(100.0, 1400.0, 14)

    def readings(seed=None):
        diagram, plant, description, x0, ports, logs = standing_robot_with_sensors(config, piston_force=forces)
        context = run(diagram, plant, x0, 0.03, seed=seed)
        return {name: logs[name].FindLog(context).data().copy() for name in ports}

    first, second, other = readings(), readings(), readings(seed=6)
    assert set(first) == {"joint_position", "joint_velocity", "imu", "foot_wrenches", "load_cell_force"}
    for name in first:
        np.testing.assert_array_equal(first[name], second[name])
        assert not np.array_equal(first[name], other[name]), name
    load = first["load_cell_force"]
    assert np.all(np.abs(load - forces[:, None]) < 6 * config.load_cells.noise_std + config.load_cells.resolution)

    diagram, plant, description, x0, ports, logs = standing_robot_with_sensors(config)
    simulator = Simulator(diagram)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), x0)
    simulator.AdvanceTo(0.01)
    clone = simulator.get_context().Clone()
    twin = Simulator(diagram, clone)
    from pydrake.systems.analysis import InitializeParams
    twin.Initialize(InitializeParams(suppress_initialization_events=True))  # continue, not restart
    simulator.AdvanceTo(0.02)
    twin.AdvanceTo(0.02)
    for port in ports.values():
        system = port.get_system()
        np.testing.assert_array_equal(port.Eval(system.GetMyContextFromRoot(simulator.get_context())),
                                      port.Eval(system.GetMyContextFromRoot(clone)))


def test_config_loads_from_yaml_and_rejects_bad_values():
    config = load_sensors_config(data="""
seed: 42
imu:
  angular_velocity_noise_std: 0.02
  linear_acceleration_bias: [0.1, 0.0, -0.1]
joint_encoders:
  velocity_source: measured
  position_bias: [0.001]
load_cells: {noise_std: 1.0}
""")
    assert config.seed == 42 and config.imu.angular_velocity_noise_std == 0.02
    assert config.imu.linear_acceleration_bias == [0.1, 0.0, -0.1]
    assert config.joint_encoders.velocity_source == "measured"
    assert config.joint_encoders.velocity_lag_time_constant() == 0.0
    assert RobotSensorsConfig().joint_encoders.velocity_lag_time_constant() == 0.004
    assert config.foot_force_torque == FootForceTorqueConfig()   # defaults kept
    with pytest.raises(Exception, match="unknown_key"):
        load_sensors_config(data="unknown_key: 1")
    with pytest.raises(ValueError, match="noise_std"):
        load_sensors_config(data="load_cells: {noise_std: -1.0}")
    with pytest.raises(ValueError, match="velocity_source"):
        load_sensors_config(data="joint_encoders: {velocity_source: tachometer}")
    with pytest.raises(ValueError, match="linear_acceleration_bias"):
        load_sensors_config(data="imu: {linear_acceleration_bias: [0.1, 0.2]}")
    with pytest.raises(ValueError, match="seed"):
        RobotSensorsConfig(seed=-1).validate()
    with pytest.raises(ValueError, match="bias"):
        NoisyVectorSensor(3, "a", "b", bias=[1.0, 2.0])
    from hid_drake.robots import make_robot_plant
    plant, _ = make_robot_plant(load_robot_description("sarcos_lower_body"))
    with pytest.raises(ValueError, match="position_bias"):
        JointEncoders(plant, JointEncoderConfig(position_bias=[0.0, 1.0]))


def test_add_robot_sensors_checks_the_signal_sizes():
    description = load_robot_description("sarcos_lower_body")
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=T), builder)
    add_robot(plant, description)
    add_ground(plant)
    plant.Finalize()
    wrong = builder.AddSystem(ConstantVectorSource(np.zeros(5))).get_output_port()
    with pytest.raises(ValueError, match="foot_wrenches"):
        add_robot_sensors(builder, plant, description, foot_wrenches=wrong)
    with pytest.raises(ValueError, match="piston_force"):
        add_robot_sensors(builder, plant, description, piston_force=wrong, name_prefix="b_")
    with pytest.raises(ValueError, match="sample_period"):
        add_robot_sensors(builder, plant, description, RobotSensorsConfig(sample_period=0.0), name_prefix="c_")


def test_perturbed_orientation_against_drakes_rotations():
    """The core's exp([theta]x) R_bias R(q) against pydrake's AngleAxis / RotationMatrix, on
    random quaternions (not normalised), bias rotations and noise; w >= 0 always."""
    from pydrake.common.eigen_geometry import AngleAxis
    rng = np.random.default_rng(9)
    out = np.empty(4)
    for _ in range(50):
        wxyz = rng.normal(size=4) * rng.uniform(0.5, 2.0)
        bias = RollPitchYaw(rng.uniform(-0.2, 0.2, 3)).ToRotationMatrix()
        theta = rng.normal(scale=0.01, size=3)
        _core.perturbed_orientation(wxyz, np.ascontiguousarray(bias.matrix()), theta, out)
        expected = RotationMatrix(AngleAxis(np.linalg.norm(theta), theta / np.linalg.norm(theta))).multiply(
            bias.multiply(RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz)))))
        assert out[0] >= 0
        np.testing.assert_allclose(RotationMatrix(Quaternion(out)).matrix(), expected.matrix(), atol=1e-14)
    _core.perturbed_orientation(np.array([0.0, 1.0, 0.0, 0.0]), np.eye(3), np.zeros(3), out)
    np.testing.assert_allclose(np.abs(out), [0.0, 1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="nonzero"):
        _core.perturbed_orientation(np.zeros(4), np.eye(3), np.zeros(3), out)
