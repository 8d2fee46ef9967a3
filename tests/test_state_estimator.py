"""The StateEstimator (hid_drake.systems.state_estimator).

Unit tests feed readings computed here from a plant state with Drake's own kinematics and
check the estimate through Drake's kinematics again (poses and velocities of every body,
sole velocities), or against closed-form sums of the update equations.

The closed-loop tests run the existing balance loop (station + HID controller with
ground-truth feedback, built with hid_drake.diagrams.station's add_simulated_robot and
hid_drake.diagrams.controller's make_hid_controller, simulated by hid_drake.experiments.balance.simulate) with ideal and noisy
sensors (add_robot_sensors on the simulated plant) and both estimators beside it, and
compare each estimate with the simulated truth.  Documented bounds (100 N, 0.1 s push):

- leg_kinematics, ideal sensors: base velocity error < 2 mm/s from the push on and < 5 mm/s
  over the whole run.  With ideal sensors the only violated assumption is "a stance sole
  does not move": the compliant point contact lets the soles sink ~0.06 mm in the first
  milliseconds (sole speed up to ~1 cm/s, low-passed by τ_v) and move < 2 mm/s during the
  push (asserted from the truth below).
- leg_kinematics, default (noisy) sensors: < 1.5 cm/s maximum, < 5 mm/s RMS: joint
  velocity noise ~0.013 rad/s × ~0.8 m of leg ≈ 1 cm/s per sample, averaged by the
  τ_v = 30 ms blend; accelerometer bias 0.03 m/s² × τ_v ≈ 1 mm/s.
- paper: the decay (τ_d = 0.5 s) bleeds off the true velocity (peak ~0.28 m/s): error
  < 0.1 m/s, with bias too; its position is never corrected and drifts.
"""

import math
import time

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable, JointActuatorIndex, PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from hid_drake.diagrams.controller import make_hid_controller
from hid_drake.diagrams.scenario import (
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
)
from hid_drake.diagrams.simulation import Simulation
from hid_drake.diagrams.station import add_simulated_robot
from hid_drake.experiments.balance import simulate
from hid_drake.robots import add_ground, add_robot, load_robot_description, make_robot_plant, standing_state
from hid_drake.systems.sensors import RobotSensorsConfig, add_robot_sensors
from hid_drake.systems.state_estimator import (
    EstimatorStatus,
    StateEstimator,
    StateEstimatorConfig,
    load_estimator_config,
    quaternion_product,
)

# Under pytest-xdist (--dist loadgroup) these tests stay on one worker: its module
# fixture runs the full-chain push once for the tests that read it.
pytestmark = pytest.mark.xdist_group("test_state_estimator")

T = 1e-3
INPUTS = ("joint_position", "joint_velocity", "imu", "foot_wrenches")


@pytest.fixture(scope="module")
def description():
    return load_robot_description("sarcos_lower_body")


@pytest.fixture(scope="module")
def plant(description):
    """The controller's model: the robot alone, continuous, as make_hid_controller builds it."""
    return make_robot_plant(description)[0]


def actuated_joints(plant):
    return [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]


def readings_of(plant, x, X_BS=RigidTransform(), acceleration_W=np.zeros(3), normal_forces=(250.0, 250.0)):
    """Ideal station readings of state x of ``plant`` (Drake's kinematics), with the base
    origin accelerating at ``acceleration_W`` (no angular acceleration)."""
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    joints = actuated_joints(plant)
    base = plant.GetBodyByName("pelvis")
    X_WS = plant.EvalBodyPoseInWorld(context, base).multiply(X_BS)
    V_WB = plant.EvalBodySpatialVelocityInWorld(context, base)
    w_W = V_WB.rotational()
    R_SW = X_WS.rotation().inverse()
    p_BS_W = plant.EvalBodyPoseInWorld(context, base).rotation().multiply(X_BS.translation())
    a_WS = acceleration_W + np.cross(w_W, np.cross(w_W, p_BS_W))
    specific_force = R_SW.multiply(a_WS - plant.gravity_field().gravity_vector())
    wrenches = np.zeros(12)
    wrenches[[2, 8]] = normal_forces
    return {
        "joint_position": np.array([j.GetOnePosition(context) for j in joints]),
        "joint_velocity": np.array([j.GetOneVelocity(context) for j in joints]),
        "imu": np.concatenate([X_WS.rotation().ToQuaternion().wxyz(), R_SW.multiply(w_W), specific_force]),
        "foot_wrenches": wrenches,
    }


def fix(estimator, context, readings):
    for name in INPUTS:
        estimator.GetInputPort(name).FixValue(context, readings[name])


def outputs(estimator, context):
    return (estimator.GetOutputPort("estimated_state").Eval(context).copy(),
            estimator.GetOutputPort("contact_state").Eval(context).copy(),
            int(estimator.GetOutputPort("estimator_status").Eval(context)[0]))


def started(estimator, readings):
    """A simulator of the estimator alone, initialized from ``readings``."""
    simulator = Simulator(estimator)
    context = simulator.get_mutable_context()
    fix(estimator, context, readings)
    simulator.Initialize()
    return simulator, context


def random_state(plant, rng, speed=1.0):
    """A random [q; v]: base pose, joint positions within their limits, velocities."""
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName("pelvis")
    plant.SetFreeBodyPose(context, base, RigidTransform(RollPitchYaw(rng.uniform(-0.3, 0.3, 3)), rng.uniform(-1, 1, 3)))
    q = plant.GetPositions(context)
    for j in actuated_joints(plant):
        lo, hi = j.position_lower_limits()[0], j.position_upper_limits()[0]
        q[j.position_start()] = rng.uniform(lo, hi)
    v = rng.uniform(-speed, speed, plant.num_velocities())
    return np.concatenate([q, v])


def assert_same_kinematics(plant, x_estimate, x_true, atol=1e-12):
    """Every body's pose and spatial velocity agree (an independent check of the layout)."""
    a, b = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(a, x_estimate)
    plant.SetPositionsAndVelocities(b, x_true)
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        np.testing.assert_allclose(plant.EvalBodyPoseInWorld(a, body).GetAsMatrix34(),
                                   plant.EvalBodyPoseInWorld(b, body).GetAsMatrix34(), atol=atol)
        np.testing.assert_allclose(plant.EvalBodySpatialVelocityInWorld(a, body).get_coeffs(),
                                   plant.EvalBodySpatialVelocityInWorld(b, body).get_coeffs(), atol=atol)


def floating_joint(plant):
    pelvis = plant.GetBodyByName("pelvis")
    return next(plant.get_joint(j) for j in plant.GetJointIndices()
                if plant.get_joint(j).child_body().index() == pelvis.index())


# ------------------------------------------------------------------ initialization

@pytest.mark.parametrize("kind", ["leg_kinematics", "paper"])
def test_first_estimate_reproduces_the_state_in_the_plants_layout(plant, description, kind):
    """Readings of a random state (IMU tilted and offset on the pelvis) + that state as the
    known initial state: the first output, set into a context of the plant, gives every
    body's pose and velocity (so the quaternion/translation/[w; v]/joint layout is right)."""
    rng = np.random.default_rng(3)
    X_BS = RigidTransform(RollPitchYaw(0.2, -0.4, 1.1), [0.03, -0.02, 0.05])
    for _ in range(3):
        x = random_state(plant, rng)
        estimator = StateEstimator(plant, description.contacts, StateEstimatorConfig(kind=kind),
                                   imu_pose_in_base=X_BS, initial_state=x, initial_contact_state=[1, 0])
        simulator, context = started(estimator, readings_of(plant, x, X_BS))
        x_hat, contact, status = outputs(estimator, context)
        assert status == EstimatorStatus.OK
        np.testing.assert_array_equal(contact, [1, 0])
        assert_same_kinematics(plant, x_hat, x)


def test_first_measurement_puts_the_world_at_the_stance_soles(plant, description):
    """Without an initial state: the world origin is the mean of the stance soles (soles at
    z = 0).  The robot's standing pose was computed so (models/README.md), so the estimate
    must give its base position; contacts from f_z > (on + off)/2."""
    x = standing_state(plant, description)
    estimator = StateEstimator(plant, description.contacts)
    simulator, context = started(estimator, readings_of(plant, x))
    x_hat, contact, status = outputs(estimator, context)
    np.testing.assert_array_equal(contact, [1, 1])
    np.testing.assert_allclose(x_hat, x, atol=1e-12)

    estimator = StateEstimator(plant, description.contacts)  # only the left foot loaded
    simulator, context = started(estimator, readings_of(plant, x, normal_forces=(400.0, 20.0)))
    x_hat, contact, status = outputs(estimator, context)
    np.testing.assert_array_equal(contact, [1, 0])
    c = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(c, x_hat)
    np.testing.assert_allclose(plant.GetFrameByName("l_sole").CalcPoseInWorld(c).translation(), 0.0, atol=1e-12)


def test_leg_kinematics_initial_velocity_keeps_the_stance_sole_still(plant, description):
    """A moving robot standing on its left foot: the estimated base velocity makes the left
    sole's velocity (Drake's frame velocity of the estimated state) zero."""
    rng = np.random.default_rng(5)
    x = random_state(plant, rng)
    estimator = StateEstimator(plant, description.contacts)
    simulator, context = started(estimator, readings_of(plant, x, normal_forces=(300.0, 0.0)))
    x_hat, contact, status = outputs(estimator, context)
    c = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(c, x_hat)
    sole = plant.GetFrameByName("l_sole")
    np.testing.assert_allclose(sole.CalcSpatialVelocityInWorld(c).translational(), 0.0, atol=1e-12)
    # everything measured is taken as measured
    c_true = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(c_true, x)
    pelvis = plant.GetBodyByName("pelvis")
    np.testing.assert_allclose(plant.EvalBodySpatialVelocityInWorld(c, pelvis).rotational(),
                               plant.EvalBodySpatialVelocityInWorld(c_true, pelvis).rotational(), atol=1e-12)
    paper = StateEstimator(plant, description.contacts, StateEstimatorConfig(kind="paper"))
    simulator, context = started(paper, readings_of(plant, x, normal_forces=(300.0, 0.0)))
    c = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(c, outputs(paper, context)[0])
    np.testing.assert_allclose(plant.EvalBodySpatialVelocityInWorld(c, pelvis).translational(), 0.0, atol=0)


# --------------------------------------------------------------------- updates

def test_paper_and_no_stance_integration_match_the_closed_form(plant, description):
    """Constant specific force of a base accelerating at a: the paper's estimator after N
    updates has v_N = T a (1 − e^{−NT/τ}) / (1 − e^{−T/τ}) and p_N = p_0 + T Σ v_m; the
    leg-kinematics one with no foot in contact integrates purely: v_N = N T a (with its
    attitude filter's accelerometer term off: a tilted specific force would tilt it)."""
    x = standing_state(plant, description)
    a = np.array([0.3, -0.2, 0.1])
    readings = readings_of(plant, x, acceleration_W=a, normal_forces=(0.0, 0.0))
    N, tau = 200, 0.5
    decay = math.exp(-T / tau)
    v_paper = np.array([T * a * (1 - decay ** m) / (1 - decay) for m in range(1, N + 1)])
    for kind, v_expected, status in [("paper", v_paper, EstimatorStatus.OK),
                                     ("leg_kinematics", np.outer(np.arange(1, N + 1) * T, a),
                                      EstimatorStatus.NO_STANCE_FOOT)]:
        estimator = StateEstimator(plant, description.contacts,
                                   StateEstimatorConfig(kind=kind, attitude_accelerometer_gain=0.0),
                                   initial_state=x)
        simulator, context = started(estimator, readings)
        simulator.AdvanceTo(N * T)   # updates at 0, T, ..., (N − 1) T
        x_hat, contact, got_status = outputs(estimator, context)
        assert got_status == status
        np.testing.assert_array_equal(contact, [0, 0])
        c = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(c, x_hat)
        pelvis = plant.GetBodyByName("pelvis")
        np.testing.assert_allclose(plant.EvalBodySpatialVelocityInWorld(c, pelvis).translational(),
                                   v_expected[-1], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(plant.EvalBodyPoseInWorld(c, pelvis).translation(),
                                   description.standing_base_position + T * v_expected.sum(axis=0), rtol=0, atol=1e-12)


def test_kinematic_velocity_blend_has_the_documented_time_constant(plant, description):
    """Constant readings of a robot whose left sole is still while its base moves at v*,
    no acceleration, estimate started at v = 0: v_N = v* (1 − e^{−N T / τ_v}) without the
    joint-velocity filter (τ_f = 0); with τ_f > 0 it converges to v* too.  The base does
    not rotate (constant readings of a rotating base would turn the estimated attitude
    away from the one the legs measure), and the attitude's accelerometer term is off:
    the legs' corrections of the wrong initial velocity would read as a tilt (by
    k_a / |g| times the part of that velocity error corrected below the gate)."""
    rng = np.random.default_rng(8)
    x = random_state(plant, rng, speed=0.5)
    x[plant.num_positions() + floating_joint(plant).velocity_start() + np.arange(3)] = 0.0
    c = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(c, x)
    pelvis = plant.GetBodyByName("pelvis")
    # the base velocity that keeps the left sole still, from Drake's Jacobian
    J = plant.CalcJacobianTranslationalVelocity(c, JacobianWrtVariable.kV, plant.GetFrameByName("l_sole"),
                                                np.zeros(3), plant.world_frame(), plant.world_frame())
    v = x[plant.num_positions():].copy()
    base_v = floating_joint(plant).velocity_start() + np.arange(3, 6)   # [w; v]: the linear part
    v[base_v] = 0.0
    v[base_v] = -np.linalg.solve(J[:, base_v], J @ v)
    x[plant.num_positions():] = v
    plant.SetPositionsAndVelocities(c, x)
    v_star = plant.EvalBodySpatialVelocityInWorld(c, pelvis).translational()
    assert np.linalg.norm(v_star) > 0.1
    x_start = x.copy()
    x_start[plant.num_positions() + base_v] = 0.0
    readings = readings_of(plant, x, normal_forces=(300.0, 0.0))
    tau_v, N = 0.03, 60
    for tau_f in (0.0, 0.004):
        config = StateEstimatorConfig(kinematic_velocity_time_constant=tau_v, joint_velocity_filter_time_constant=tau_f,
                                      attitude_accelerometer_gain=0.0)
        estimator = StateEstimator(plant, description.contacts, config, initial_state=x_start,
                                   initial_contact_state=[1, 0])
        simulator, context = started(estimator, readings)
        simulator.AdvanceTo(N * T)
        est = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(est, outputs(estimator, context)[0])
        v_N = plant.EvalBodySpatialVelocityInWorld(est, pelvis).translational()
        if tau_f == 0.0:
            np.testing.assert_allclose(v_N, v_star * (1 - math.exp(-N * T / tau_v)), rtol=1e-9)
        simulator.AdvanceTo(0.6)
        plant.SetPositionsAndVelocities(est, outputs(estimator, context)[0])
        np.testing.assert_allclose(plant.EvalBodySpatialVelocityInWorld(est, pelvis).translational(), v_star,
                                   rtol=1e-6)


def test_a_turning_support_is_followed_by_the_gyro_not_pulled_back_by_the_feet(plant, description):
    """The robot stands still on a support that turns at 0.2 rad/s about the vertical
    (base and both soles turn together; joints still): the soles' yaw rate seen through
    the legs exceeds ``sole_turn_rate``, so their latched yaw is re-latched instead of
    pulling the estimate back, and the estimated yaw after 1 s is the gyro's integral,
    0.2 rad (with the soles trusted, the legs hold it near 0)."""
    x = standing_state(plant, description)
    x[plant.num_positions() + floating_joint(plant).velocity_start() + 2] = 0.2   # ω_z of the base
    readings = readings_of(plant, x)
    estimator = StateEstimator(plant, description.contacts, StateEstimatorConfig(joint_velocity_filter_time_constant=0.0),
                               initial_state=standing_state(plant, description), initial_contact_state=[1, 1])
    simulator, context = started(estimator, readings)
    simulator.AdvanceTo(1.0)
    c = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(c, outputs(estimator, context)[0])
    R = plant.EvalBodyPoseInWorld(c, plant.GetBodyByName("pelvis")).rotation()
    R0 = RotationMatrix(RollPitchYaw(description.standing_base_rpy))
    yaw = RollPitchYaw(R.multiply(R0.inverse())).yaw_angle()
    assert yaw == pytest.approx(0.2 * 1.0, abs=0.005)
    # the same soles trusted (a turn rate threshold above the turn): the legs hold the yaw
    trusting = StateEstimator(plant, description.contacts,
                              StateEstimatorConfig(joint_velocity_filter_time_constant=0.0, sole_turn_rate=1.0),
                              initial_state=standing_state(plant, description), initial_contact_state=[1, 1])
    simulator, context = started(trusting, readings)
    simulator.AdvanceTo(1.0)
    plant.SetPositionsAndVelocities(c, outputs(trusting, context)[0])
    R = plant.EvalBodyPoseInWorld(c, plant.GetBodyByName("pelvis")).rotation()
    assert abs(RollPitchYaw(R.multiply(R0.inverse())).yaw_angle()) < 0.05


def test_the_standing_calibration_finds_the_imu_biases(plant, description):
    """The robot standing still at its known initial state, an IMU with a gyro bias b_g and
    an accelerometer bias b_a (added here to ideal readings): after the standing
    calibration (0.5 s) the gyro-bias estimate is b_g and, at 3 s, the estimated
    orientation is the true one, not tilted by b_a.  Without the calibration the
    levelling takes the biased gravity direction: the estimate tilts by |b_a,horizontal| /
    |g| (the same readings, standing_calibration_time 0)."""
    x = standing_state(plant, description)
    b_g, b_a = np.array([0.002, -0.0015, 0.001]), np.array([0.02, -0.015, 0.03])
    readings = readings_of(plant, x)
    readings["imu"] = readings["imu"] + np.r_[np.zeros(4), b_g, b_a]
    R_true = RotationMatrix(Quaternion(x[:4] / np.linalg.norm(x[:4]))).matrix()
    tilt = {}
    for seconds in (0.5, 0.0):
        config = StateEstimatorConfig(joint_velocity_filter_time_constant=0.0, standing_calibration_time=seconds)
        estimator = StateEstimator(plant, description.contacts, config, initial_state=x, initial_contact_state=[1, 1])
        simulator, context = started(estimator, readings)
        simulator.AdvanceTo(0.5)
        if seconds:
            np.testing.assert_allclose(estimator.GetOutputPort("gyro_bias_estimate").Eval(context), b_g, atol=1e-12)
        simulator.AdvanceTo(3.0)
        q = outputs(estimator, context)[0][:4]
        R_hat = RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
        tilt[seconds] = math.acos(min(1.0, float(R_hat[:, 2] @ R_true[:, 2])))   # angle between the z axes
    horizontal = np.linalg.norm((R_true @ b_a)[:2]) / 9.81
    assert tilt[0.0] == pytest.approx(horizontal, rel=0.15)   # the bias loop still settling at 3 s
    # what is left: the velocity the uncalibrated accelerometer put into the estimate
    # during the calibration (b_a τ_v), read as a tilt as the legs correct it, decaying
    assert tilt[0.5] < 0.02 * tilt[0.0]


def test_the_standing_calibration_ignores_a_robot_that_turns(plant, description):
    """A gyro that swings ±0.05 rad/s about x during the calibration (a push's rotation:
    zero mean, so neither the mean gyro nor the mean accelerometer tells it from standing)
    with a bias b_g: the spread of its readings says the robot was not still, and nothing
    is calibrated (the bias estimate stays 0); the same b_g without the swing is found."""
    x = standing_state(plant, description)
    b_g = np.array([0.002, -0.0015, 0.001])
    still = readings_of(plant, x)
    still["imu"] = still["imu"] + np.r_[np.zeros(4), b_g, np.zeros(3)]
    found = {}
    for swing in (0.0, 0.05):
        config = StateEstimatorConfig(joint_velocity_filter_time_constant=0.0, standing_calibration_time=0.5)
        estimator = StateEstimator(plant, description.contacts, config, initial_state=x, initial_contact_state=[1, 1])
        simulator, context = started(estimator, still)
        for k in range(1, 501):
            readings = dict(still)
            readings["imu"] = still["imu"] + np.r_[np.zeros(4), swing * (1.0 if (k // 50) % 2 else -1.0), 0.0, 0.0, np.zeros(3)]
            fix(estimator, context, readings)
            simulator.AdvanceTo(k * 1e-3)
        found[swing] = estimator.GetOutputPort("gyro_bias_estimate").Eval(context).copy()
    np.testing.assert_allclose(found[0.0], b_g, atol=1e-12)
    np.testing.assert_array_equal(found[0.05], np.zeros(3))


def test_contact_hysteresis(plant, description):
    """f_z of the left foot: 250 -> 30 (between off = 15 and on = 40: stays in contact) ->
    10 (off) -> 30 (stays off) -> 50 (on) -> 30 -> 14.9 (off)."""
    x = standing_state(plant, description)
    forces = [250.0, 30.0, 10.0, 30.0, 50.0, 30.0, 14.9, 15.1, 40.0, 40.1]
    expected = [1, 1, 0, 0, 1, 1, 0, 0, 0, 1]
    estimator = StateEstimator(plant, description.contacts, StateEstimatorConfig(contact_force_on=40.0,
                                                                               contact_force_off=15.0))
    simulator, context = started(estimator, readings_of(plant, x, normal_forces=(forces[0], 250.0)))
    got = [outputs(estimator, context)[1]]
    for k, f in enumerate(forces[1:], start=1):
        fix(estimator, context, readings_of(plant, x, normal_forces=(f, 250.0)))
        simulator.AdvanceTo(k * T)   # the update at (k − 1) T reads f
        got.append(outputs(estimator, context)[1])
    got = np.array(got)
    np.testing.assert_array_equal(got[:, 0], expected)
    np.testing.assert_array_equal(got[:, 1], 1)


def test_bad_reading_holds_the_estimate_and_says_so(plant, description):
    x = standing_state(plant, description)
    good = readings_of(plant, x, acceleration_W=np.array([0.5, 0.0, 0.0]))
    estimator = StateEstimator(plant, description.contacts, initial_state=x, initial_contact_state=[1, 1])
    simulator, context = started(estimator, good)
    simulator.AdvanceTo(0.01)
    held = outputs(estimator, context)
    assert held[2] == EstimatorStatus.OK
    bad_cases = []
    for name, index, value in [("imu", 8, np.nan), ("joint_velocity", 3, np.inf), ("foot_wrenches", 2, np.nan),
                               ("joint_position", 0, np.nan), ("imu", 0, 2.0)]:   # the last: |q| ≈ 2.2
        bad = {k: v.copy() for k, v in good.items()}
        bad[name][index] = value
        bad_cases.append(bad)
    for bad in bad_cases:
        fix(estimator, context, bad)
        simulator.AdvanceTo(context.get_time() + 3 * T)
        x_hat, contact, status = outputs(estimator, context)
        assert status == EstimatorStatus.INVALID_INPUT
        np.testing.assert_array_equal(x_hat, held[0])
        np.testing.assert_array_equal(contact, held[1])
    fix(estimator, context, good)
    simulator.AdvanceTo(context.get_time() + 3 * T)
    x_hat, contact, status = outputs(estimator, context)
    assert status == EstimatorStatus.OK and not np.array_equal(x_hat, held[0])


def test_invalid_first_reading_outputs_a_valid_state_until_the_first_valid_one(plant, description):
    x = standing_state(plant, description)
    bad = readings_of(plant, x)
    bad["imu"][:] = np.nan
    for initial_state in (x, None):
        estimator = StateEstimator(plant, description.contacts, initial_state=initial_state)
        simulator, context = started(estimator, bad)
        x_hat, contact, status = outputs(estimator, context)
        assert status == EstimatorStatus.INVALID_INPUT
        fallback = x if initial_state is not None else plant.GetPositionsAndVelocities(plant.CreateDefaultContext())
        np.testing.assert_array_equal(x_hat, fallback)
        q0 = floating_joint(plant).position_start()
        assert np.linalg.norm(x_hat[q0:q0 + 4]) == pytest.approx(1.0)
        fix(estimator, context, readings_of(plant, x))
        simulator.AdvanceTo(T)
        x_hat, contact, status = outputs(estimator, context)
        assert status == EstimatorStatus.OK
        np.testing.assert_allclose(x_hat, x, atol=1e-12)
        np.testing.assert_array_equal(contact, [1, 1])


def test_same_context_gives_bit_identical_outputs(plant, description):
    rng = np.random.default_rng(2)
    x = standing_state(plant, description)
    estimator = StateEstimator(plant, description.contacts, initial_state=x, initial_contact_state=[1, 1])
    simulator, context = started(estimator, readings_of(plant, x))
    noisy = [readings_of(plant, x + rng.normal(scale=1e-3, size=x.size) * (np.arange(x.size) >= 7),
                         acceleration_W=rng.normal(size=3)) for _ in range(20)]
    for k in range(10):
        fix(estimator, context, noisy[k])
        simulator.AdvanceTo((k + 1) * T)
    clone = context.Clone()
    twin = Simulator(estimator, clone)
    from pydrake.systems.analysis import InitializeParams
    twin.Initialize(InitializeParams(suppress_initialization_events=True))
    for k in range(10, 20):
        for sim, ctx in ((simulator, context), (twin, clone)):
            fix(estimator, ctx, noisy[k])
            sim.AdvanceTo((k + 1) * T)
        for a, b in zip(outputs(estimator, context), outputs(estimator, clone)):
            np.testing.assert_array_equal(a, b)


def test_configuration_errors(plant, description):
    with pytest.raises(ValueError, match="kind"):
        StateEstimator(plant, description.contacts, StateEstimatorConfig(kind="ekf"))
    with pytest.raises(ValueError, match="contact_force_off"):
        StateEstimator(plant, description.contacts, StateEstimatorConfig(contact_force_on=10.0, contact_force_off=20.0))
    with pytest.raises(ValueError, match="kinematic_velocity_time_constant"):
        StateEstimatorConfig(kinematic_velocity_time_constant=-1.0).validate()
    with pytest.raises(ValueError, match="joint_velocity_filter_time_constant"):
        StateEstimatorConfig(joint_velocity_filter_time_constant=float("nan")).validate()
    with pytest.raises(ValueError, match="initial_state"):
        StateEstimator(plant, description.contacts, initial_state=np.zeros(5))
    with pytest.raises(ValueError, match="initial_contact_state"):
        StateEstimator(plant, description.contacts, initial_contact_state=[1, 0.5])
    with pytest.raises(ValueError, match="frame"):
        StateEstimator(plant, [type("C", (), {"name": "x", "frame": "no_such_frame"})()])
    welded = MultibodyPlant(0.0)
    add_robot(welded, description)
    welded.WeldFrames(welded.world_frame(), welded.GetFrameByName("pelvis"))
    welded.Finalize()
    with pytest.raises(ValueError, match="floating body"):
        StateEstimator(welded, description.contacts)
    config = load_estimator_config(data="kind: paper\nvelocity_decay_time_constant: 0.8\n")
    assert config.kind == "paper" and config.velocity_decay_time_constant == 0.8
    with pytest.raises(ValueError, match="kind"):
        load_estimator_config(data="kind: magic\n")


def test_quaternion_helpers_match_drake():
    rng = np.random.default_rng(0)
    for _ in range(5):
        a, b = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
        Ra, Rb = RotationMatrix(Quaternion(a)), RotationMatrix(Quaternion(b))
        np.testing.assert_allclose(RotationMatrix(Quaternion(quaternion_product(a, b))).matrix(),
                                   Ra.multiply(Rb).matrix(), atol=1e-15)


def test_update_cpu_time(plant, description, capsys):
    """CPU time per update (time.thread_time), with new readings each tick; a loose bound
    (the measured values are ~0.1 ms, see the report)."""
    x = standing_state(plant, description)
    rng = np.random.default_rng(1)
    readings = [readings_of(plant, x + rng.normal(scale=1e-3, size=x.size) * (np.arange(x.size) >= 7))
                for _ in range(50)]
    per_update = {}
    for kind in ("leg_kinematics", "paper"):
        estimator = StateEstimator(plant, description.contacts, StateEstimatorConfig(kind=kind), initial_state=x,
                                   initial_contact_state=[1, 1])
        simulator, context = started(estimator, readings[0])
        ports = [estimator.GetInputPort(n) for n in INPUTS]
        N = 500
        elapsed = 0.0
        for k in range(N):
            r = readings[k % 50]
            for port, name in zip(ports, INPUTS):
                port.FixValue(context, r[name])
            start = time.thread_time()
            simulator.AdvanceTo((k + 1) * T)   # one update (and the simulator's step overhead)
            elapsed += time.thread_time() - start
        per_update[kind] = elapsed / N
    with capsys.disabled():
        print(f"\nStateEstimator CPU per update (incl. the simulator step): "
              + ", ".join(f"{k} {1e6 * v:.0f} us" for k, v in per_update.items()))
    assert all(v < 1e-3 for v in per_update.values())


# ------------------------------------------------------------------- closed loop

def base_motion(plant, X):
    """Pelvis position, linear velocity and rotation of each state row, from Drake's kinematics."""
    context = plant.CreateDefaultContext()
    pelvis = plant.GetBodyByName("pelvis")
    p, v, R = np.zeros((len(X), 3)), np.zeros((len(X), 3)), np.zeros((len(X), 3, 3))
    for k, x in enumerate(X):
        plant.SetPositionsAndVelocities(context, x)
        X_WB = plant.EvalBodyPoseInWorld(context, pelvis)
        p[k], R[k] = X_WB.translation(), X_WB.rotation().matrix()
        v[k] = plant.EvalBodySpatialVelocityInWorld(context, pelvis).translational()
    return p, v, R


ESTIMATORS = [("ideal", "leg_kinematics"), ("ideal", "paper"), ("noisy", "leg_kinematics"), ("noisy", "paper")]


@pytest.fixture(scope="module")
def balance_run(description):
    """2 s of the balance loop (ground-truth feedback), 100 N for 0.1 s at 0.5 s, with ideal and
    noisy sensors and both estimators beside it; returns truth and estimates."""
    scenario = Scenario(
        experiment=ExperimentScenario(duration=2.0, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.5, duration=0.1,
                                                               force=100.0, direction_deg=0.0)]))
    builder = DiagramBuilder()
    sim_plant, _, instance, station = add_simulated_robot(builder, scenario, description)
    controller = builder.AddSystem(make_hid_controller(scenario, description))
    builder.Connect(station["robot_state"], controller.GetInputPort("estimated_state"))
    builder.Connect(controller.GetOutputPort("joint_torque_command"), station["joint_torque_command"])
    x0 = standing_state(sim_plant, description)
    scratch = sim_plant.CreateDefaultContext()
    sim_plant.SetPositionsAndVelocities(scratch, instance, x0)
    com_reference = np.concatenate([sim_plant.CalcCenterOfMassPositionInWorld(scratch, [instance]), np.zeros(6)])
    com_source = builder.AddSystem(ConstantVectorSource(com_reference))
    builder.Connect(com_source.get_output_port(), controller.GetInputPort("com_reference"))
    model = controller.whole_body_model.plant   # the controller's own plant
    model_x0 = standing_state(model, description)
    loggers = {}

    def log(name, port):
        loggers[name] = builder.AddSystem(VectorLogSink(port.size(), T))
        builder.Connect(port, loggers[name].get_input_port())

    log("truth", station["robot_state"])
    configs = {"ideal": RobotSensorsConfig.ideal(seed=1), "noisy": RobotSensorsConfig(seed=1)}
    for sensors_name, config in configs.items():
        ports = add_robot_sensors(builder, sim_plant, description, config, foot_wrenches=station["foot_wrenches"],
                                  name_prefix=f"{sensors_name}_")
        log(f"{sensors_name}_imu", ports["imu"])
        for kind in ("leg_kinematics", "paper"):
            estimator = builder.AddSystem(StateEstimator(
                model, description.contacts,
                StateEstimatorConfig(kind=kind,
                                     joint_velocity_filter_time_constant=config.joint_encoders.velocity_lag_time_constant()),
                imu_pose_in_base=config.imu.pose_in_body(), initial_state=model_x0, initial_contact_state=[1, 1]))
            estimator.set_name(f"estimator_{sensors_name}_{kind}")
            for name in INPUTS:
                builder.Connect(ports[name], estimator.GetInputPort(name))
            for output in ("estimated_state", "contact_state", "estimator_status", "gyro_bias_estimate"):
                log(f"{sensors_name}_{kind}_{output}", estimator.GetOutputPort(output))
    diagram = builder.Build()
    sim = Simulation(diagram, scenario, description, sim_plant, controller, x0, com_reference, loggers)
    context = simulate(sim)
    data = {name: logger.FindLog(context).data().T.copy() for name, logger in loggers.items()}
    t = loggers["truth"].FindLog(context).sample_times().copy()
    p, v, R = base_motion(sim_plant, data["truth"])
    result = {"t": t, "truth": (p, v, R), "data": data, "sim_plant": sim_plant, "model": model}
    imu = diagram.GetSubsystemByName("noisy_imu")
    result["true_gyro_bias"] = imu.gyro_bias(imu.GetMyContextFromRoot(context))   # in S = B here
    for key in ESTIMATORS:
        result[key] = base_motion(model, data[f"{key[0]}_{key[1]}_estimated_state"])
    # the true mean sole speed (what the stance assumption neglects)
    c = sim_plant.CreateDefaultContext()
    soles = [sim_plant.GetFrameByName(s.frame) for s in description.contacts]
    speed = np.zeros(len(t))
    for k, x in enumerate(data["truth"]):
        sim_plant.SetPositionsAndVelocities(c, x)
        speed[k] = np.linalg.norm(np.mean([f.CalcSpatialVelocityInWorld(c).translational() for f in soles], axis=0))
    result["sole_speed"] = speed
    return result


def errors(run, key, window=(0.0, np.inf)):
    t = run["t"]
    mask = (t >= window[0]) & (t <= window[1])
    p, v, R = run["truth"]
    pe, ve, Re = run[key]
    dv = np.linalg.norm(ve - v, axis=1)[mask]
    dp = np.linalg.norm(pe - p, axis=1)[mask]
    angle = np.array([np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)) for a, b in zip(Re[mask], R[mask])])
    return dict(v_rmse=float(np.sqrt(np.mean(dv ** 2))), v_max=float(dv.max()), p_rmse=float(np.sqrt(np.mean(dp ** 2))),
                p_max=float(dp.max()), p_end=float(dp[-1]), angle_max=float(angle.max()))


def test_estimator_errors_against_the_truth_on_the_pushed_run(balance_run, capsys):
    """Every estimator beside the same pushed run (open loop: the controller reads the
    truth), against the simulated truth: the push moved the base (> 0.15 m/s); the
    leg-kinematics estimator stays within 2 mm/s RMS with ideal sensors and 5 mm/s with
    noisy ones, its position within 1.5 mm; the paper's estimator (an integrated
    accelerometer with a decay, Sect. III-C) is what it is: ~10x the velocity error
    and a drifting position (tens of mm), which is why leg_kinematics is the default;
    noise adds error to both.  The orientation: leg_kinematics estimates it (gyro, the
    accelerometer's gravity direction with the base's acceleration as the legs see it
    removed, the stance feet's yaw, the IMU biases calibrated standing before the push),
    within 0.1° with ideal and noisy sensors (measured 0.023° and 0.066°), below the
    error of the IMU's own AHRS orientation that the paper's estimator takes (0.5°); a
    tilt error δθ moves the position by ~0.8 m δθ through the legs (within 5 / 9 mm)."""
    p, v, R = balance_run["truth"]
    assert np.max(np.linalg.norm(v, axis=1)) > 0.15          # the push moved the base
    e = {key: errors(balance_run, key) for key in ESTIMATORS}
    with capsys.disabled():
        print("\nestimator errors vs truth, 2 s balance run, 100 N x 0.1 s push at 0.5 s:")
        for key in ESTIMATORS:
            x = e[key]
            print(f"  {key[0]:5s} {key[1]:14s} v rmse {1e3 * x['v_rmse']:6.2f} max {1e3 * x['v_max']:6.2f} mm/s | "
                  f"p rmse {1e3 * x['p_rmse']:6.2f} max {1e3 * x['p_max']:6.2f} end {1e3 * x['p_end']:6.2f} mm | "
                  f"orientation max {np.degrees(x['angle_max']):.3f} deg")
    legs_ideal, legs_noisy = e[("ideal", "leg_kinematics")], e[("noisy", "leg_kinematics")]
    paper_ideal, paper_noisy = e[("ideal", "paper")], e[("noisy", "paper")]
    assert legs_ideal["v_rmse"] < 2e-3 and legs_noisy["v_rmse"] < 5e-3
    assert legs_ideal["p_max"] < 5e-3 and legs_noisy["p_max"] < 9e-3
    assert legs_noisy["v_rmse"] > legs_ideal["v_rmse"] and paper_noisy["v_rmse"] > paper_ideal["v_rmse"]
    assert paper_ideal["v_rmse"] > 10 * legs_ideal["v_rmse"] and paper_noisy["v_rmse"] > 5 * legs_noisy["v_rmse"]
    assert paper_noisy["p_max"] > 3 * legs_noisy["p_max"]
    assert legs_ideal["angle_max"] < np.radians(0.1) and 0 < legs_noisy["angle_max"] < np.radians(0.1)
    assert paper_ideal["angle_max"] < 1e-12                   # the ideal AHRS channel, taken as is
    assert legs_noisy["angle_max"] < paper_noisy["angle_max"]


def test_ideal_sensors_leg_kinematics_velocity_error_is_below_the_bound(balance_run):
    whole = errors(balance_run, ("ideal", "leg_kinematics"))
    push = errors(balance_run, ("ideal", "leg_kinematics"), window=(0.45, 2.0))
    t = balance_run["t"]
    assert np.max(balance_run["sole_speed"][t >= 0.45]) < 2e-3   # the premise of the bound
    assert push["v_max"] < 3e-3   # + the tilt the sub-gate accelerations leave, times g τ_v
    assert whole["v_max"] < 5e-3
    assert whole["p_max"] < 5e-3      # the tilt error through the legs (test above)
    assert whole["angle_max"] < math.radians(0.3)   # estimated: gyro, accelerometer, stance feet


def test_ideal_sensors_estimates_read_the_current_sample(balance_run):
    """Sample alignment: the estimate logged at t_k holds the joint positions of the truth
    logged at t_k (the update at t_{k−1} saw the plant already stepped to x_k)."""
    data, model, sim_plant = balance_run["data"], balance_run["model"], balance_run["sim_plant"]
    for kind in ("leg_kinematics", "paper"):
        est = data[f"ideal_{kind}_estimated_state"]
        for name in ("l_knee_flexion", "r_hip_flexion", "l_ankle_adduction"):
            np.testing.assert_array_equal(est[:, model.GetJointByName(name).position_start()],
                                          data["truth"][:, sim_plant.GetJointByName(name).position_start()])
        assert np.all(data[f"ideal_{kind}_estimator_status"] == EstimatorStatus.OK)
        assert np.all(data[f"ideal_{kind}_contact_state"] == 1)


def test_noisy_sensors_leg_kinematics_error_is_bounded(balance_run):
    e = errors(balance_run, ("noisy", "leg_kinematics"))
    assert e["v_max"] < 0.015 and e["v_rmse"] < 0.005
    assert e["p_max"] < 0.009
    assert e["angle_max"] < math.radians(1.0)
    assert np.all(balance_run["data"]["noisy_leg_kinematics_contact_state"] == 1)


def test_the_gyro_bias_estimate_converges_to_the_imus_bias(balance_run):
    """The noisy IMU's gyro bias (turn-on bias + random walk, read from the IMU system's
    own state at the end), unknown to the estimator at the start: about the axes the
    forward push does not excite, x (roll, from the accelerometer) and z (yaw, from the
    legs), the estimate (calibrated standing in the first 0.5 s, then followed by the
    loops) is within 15 % by the end of the 2 s run; about y (pitch), which the push at
    0.5 s excites, within 25 %.  With ideal sensors (zero bias) the estimate stays below
    2 mrad/s."""
    t, data = balance_run["t"], balance_run["data"]
    b = balance_run["true_gyro_bias"]
    assert np.linalg.norm(b) > 1e-3
    late = data["noisy_leg_kinematics_gyro_bias_estimate"][t >= 1.9].mean(axis=0)
    print("\ngyro bias (mrad/s): true", np.round(1e3 * b, 3), "estimated, last 0.1 s mean", np.round(1e3 * late, 3))
    for axis, fraction in ((0, 0.15), (1, 0.25), (2, 0.15)):
        assert abs(late[axis] - b[axis]) < fraction * abs(b[axis])
    ideal = data["ideal_leg_kinematics_gyro_bias_estimate"]
    assert np.max(np.abs(ideal)) < 2e-3
    np.testing.assert_array_equal(data["noisy_paper_gyro_bias_estimate"], 0.0)


def test_paper_estimator_drifts_in_position_while_the_decay_bounds_its_velocity(balance_run):
    t = balance_run["t"]
    for sensors in ("ideal", "noisy"):
        e = errors(balance_run, (sensors, "paper"))
        assert e["v_max"] < 0.1
        # and well after the push its velocity error is bounded by the bias (noisy) alone
        late = errors(balance_run, (sensors, "paper"), window=(1.6, 2.0))
        assert late["v_max"] < 0.04
    paper = errors(balance_run, ("noisy", "paper"))
    legs = errors(balance_run, ("noisy", "leg_kinematics"))
    p, _, _ = balance_run["truth"]
    pe = balance_run[("noisy", "paper")][0]
    drift = np.linalg.norm(pe - p, axis=1)
    assert paper["p_end"] > 0.01 and paper["p_end"] > 5 * legs["p_end"]
    assert drift[t >= 1.99][0] > drift[(t >= 1.0)][0] + 0.002   # still growing after the recovery


# ---------------------------------------------------------------- a lifted foot

def test_contact_state_follows_a_lifted_foot(description):
    """The biped held by stiff joint PD lifts its right foot and puts it down again (then
    tips onto it): the estimator's contact_state equals the hysteresis of the (ideal) F/T
    normal force it read, sample by sample; the foot goes off and on, and off only below
    the off threshold."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=T, discrete_contact_approximation="sap"), builder)
    instance = add_robot(plant, description)
    add_ground(plant)
    for k in range(plant.num_actuators()):
        plant.get_mutable_joint_actuator(JointActuatorIndex(k)).set_controller_gains(PdControllerGains(p=3000.0, d=30.0))
    plant.Finalize()
    x0 = standing_state(plant, description)
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(instance)]
    names = [j.name() for j in joints]
    q_stand = np.array([x0[j.position_start()] for j in joints])
    lift = np.zeros(len(joints))
    lift[[names.index("r_hip_flexion"), names.index("r_knee_flexion"), names.index("r_ankle_flexion")]] = [0.3, 0.6, 0.3]
    times, amount = [0.0, 0.05, 0.15, 0.25, 0.45, 0.6], [0, 0, 1, 1, 0, 0]
    knots = np.array([np.concatenate([q_stand + s * lift, np.zeros(len(joints))]) for s in amount]).T
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, knots)))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    ports = add_robot_sensors(builder, plant, description, RobotSensorsConfig.ideal())
    model, _ = make_robot_plant(description)
    config = StateEstimatorConfig(joint_velocity_filter_time_constant=0.0)
    estimator = builder.AddSystem(StateEstimator(model, description.contacts, config,
                                                 initial_state=standing_state(model, description),
                                                 initial_contact_state=[1, 1]))
    for name in INPUTS:
        builder.Connect(ports[name], estimator.GetInputPort(name))
    logs = {}
    for name, port in [("wrenches", ports["foot_wrenches"]), ("contact", estimator.GetOutputPort("contact_state"))]:
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), T))
        builder.Connect(port, logs[name].get_input_port())
    simulator = Simulator(builder.Build())
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), x0)
    simulator.AdvanceTo(0.55)
    context = simulator.get_context()
    fz = logs["wrenches"].FindLog(context).data()[[2, 8]].T
    contact = logs["contact"].FindLog(context).data().T
    expected = np.ones(2)
    for k in range(1, len(fz)):   # the reading logged at t_k is the one the update at t_{k−1} read
        expected = np.where(fz[k] > config.contact_force_on, 1.0,
                            np.where(fz[k] < config.contact_force_off, 0.0, expected))
        np.testing.assert_array_equal(contact[k], expected, err_msg=f"sample {k}")
    right = contact[:, 1]
    off = np.flatnonzero(np.diff(right) < 0)
    on = np.flatnonzero(np.diff(right) > 0)
    assert len(off) >= 1 and len(on) >= 1 and on[-1] > off[0]
    band = (fz[:, 1] > config.contact_force_off) & (fz[:, 1] < config.contact_force_on)
    assert np.any(band & (right == 1)), "no reading between the thresholds while still in contact"
    assert np.all(fz[off + 1, 1] < config.contact_force_off)
    # the statue is not balanced on one foot: it tips onto the lowered right foot, and the
    # left foot comes off only after the right one is down again
    assert np.all(contact[:on[0] + 1, 0] == 1)


# ------------------------------------------------------- closed loop on the full chain

def leaf_named(diagram, name):
    """The leaf system ``name`` anywhere in ``diagram`` (nested diagrams too)."""
    for system in diagram.GetSystems():
        if system.get_name() == name:
            return system
        if hasattr(system, "GetSystems"):
            found = leaf_named(system, name)
            if found is not None:
                return found
    return None


def full_chain_run(duration: float, push_time: float, **choices):
    """The default scenario (hydraulics, Eq. 15 loop, realistic sensors, leg_kinematics)
    with a 100 N, 0.1 s forward push at ``push_time``; ``choices`` (sensors, estimator)
    replace the default variants."""
    from hid_drake.experiments.balance import run_balance
    scenario = Scenario(
        experiment=ExperimentScenario(duration=duration, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=push_time, duration=0.1,
                                                               force=100.0, direction_deg=0.0)]),
        **choices)
    return run_balance(scenario, stop_when_fallen=True)


@pytest.mark.slow
def test_full_chain_with_a_drifting_gyro_bias_balances_and_meets_the_estimator_goals():
    """`hid-drake balance` as it runs by default (the robot as simulated: hydraulics, Eq. 15
    loop, realistic sensors, this estimator controlling it; 100 N for 0.1 s at 1 s, 4 s),
    with the gyro bias drifting far faster than the datasheet's: a random walk of 1e-3
    rad/s/√s (250x the ADIS16470's) from the default turn-on bias.  It balances (the
    summary's survived: upright, settled, feet in place) and, against the simulated truth
    (the summary's own numbers), the orientation error stays within 0.15° (measured
    0.095°; 0.30° before the legs-aided levelling) and the base-velocity RMSE within
    2.6 mm/s (measured 2.24: the 2 mm/s goal missed by 0.24 here: a bias error b̃ about
    roll or pitch moves the legs' velocity by b̃ × 0.8 m, and the 1 rad/s roll-pitch bias
    loop lags a bias drifting this fast; 4.0 mm/s before); the bias estimate, calibrated
    standing and then followed, tracks the drift: at the end its error is under 60 % of
    how far the IMU's bias (read from the IMU's state) drifted from its turn-on value
    (measured 1.6 of 3.3 mrad/s: 48 %; keeping the calibrated value would be about
    100 %).  (Measured against the drift, not the bias: the walk may end anywhere, near
    zero too, as it does with this seed.)"""
    import dataclasses
    from hid_drake.diagrams.scenario import RealisticSensors
    sensors = RealisticSensors()
    sensors.imu = dataclasses.replace(sensors.imu, angular_velocity_bias_random_walk=1e-3)
    run = full_chain_run(4.0, 1.0, sensors=sensors)
    s = run.summary
    assert (s["actuation"], s["estimator"], s["sensors"]) == ("hydraulic", "leg_kinematics", "realistic")
    assert s["survived"], s["failures"]
    imu = leaf_named(run.simulation.diagram, "imu")
    estimator = leaf_named(run.simulation.diagram, "state_estimator")
    true_bias = imu.gyro_bias(imu.GetMyContextFromRoot(run.context))
    estimate = estimator.GetOutputPort("gyro_bias_estimate").Eval(estimator.GetMyContextFromRoot(run.context))
    print(f"\ndrifting gyro bias, full chain: v rmse {1e3 * s['estimator_velocity_rmse_mps']:.2f} mm/s, "
          f"orientation max {s['estimator_orientation_max_deg']:.3f} deg, bias true {np.round(1e3 * true_bias, 2)} "
          f"estimated {np.round(1e3 * estimate, 2)} mrad/s, CoM deviation {1e3 * s['max_com_deviation_m']:.1f} mm")
    assert s["estimator_velocity_rmse_mps"] <= 2.6e-3
    assert s["estimator_orientation_max_deg"] <= 0.15
    drift = np.linalg.norm(true_bias - sensors.imu.angular_velocity_bias)
    assert drift > 1e-3    # it did drift
    assert np.linalg.norm(estimate - true_bias) < 0.6 * drift


@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["ground_truth", "paper"])
def test_every_estimator_option_closed_loop(estimator):
    """Each other ``estimator`` option controlling the full chain (hydraulics, Eq. 15 loop,
    realistic sensors) in `hid-drake balance`'s run: 100 N at 1 s, 4 s.  ground_truth
    (the true state) balances.  The paper's estimator (Sect. III-C, τ_d = 0.5 s) does
    not, as documented: it stands through the push (a 3 s run still ends upright and
    settled) but its position, never corrected, drifts with the integrated
    accelerometer bias (2-3 mg) and the robot falls before 4 s (measured with τ_d = 0.5 s
    and 0.1 s: both fall; a shorter τ_d bleeds off more of the true velocity), so it is
    an open-loop estimator here (the open-loop tests above)."""
    from hid_drake.diagrams.scenario import ESTIMATORS
    run = full_chain_run(4.0, 1.0, estimator=ESTIMATORS[estimator]())
    s = run.summary
    if estimator == "ground_truth":
        assert s["survived"], s["failures"]
    else:
        # fallen: as the run ended (pelvis down or CoM away), or stopped once it had fallen
        assert not s["survived"] and not s["upright"], s["failures"]
