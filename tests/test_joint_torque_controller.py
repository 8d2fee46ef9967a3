"""JointTorqueController (Eq. 15) against hand computations and the hydraulic plant.

The torque-loop tests close the loop on blocked joints (HydraulicActuator with
joint_velocity = 0 and fixed joint positions) and measure the actual torque's
gain and phase against the sine command by least squares; saturation and
anti-windup are checked against the rated current and an unwinding-time bound.
"""

import copy
import itertools
import math

import numpy as np
import pytest

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from hid_drake.experiments.torque_tracking import (
    FIG2_JOINTS,
    blocked_joint_frequency_response,
    fit_sine,
    plot_torque_tracking,
    torque_tracking_rmse,
)
from hid_drake.robots import add_robot, load_robot_description, standing_positions
from hid_drake.systems.hydraulic_actuator import (
    HydraulicActuator,
    actuated_joints,
    joint_parameters,
    load_hydraulics_config,
)
from hid_drake.systems.joint_torque_controller import JointTorqueController

# config, params, robot_plant: the Sarcos hydraulics fixtures of tests/conftest.py


def effort_limits(plant):
    return np.array([plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()])


def two_joint_params(config):
    """Knee and ankle flexion with every term of Eq. (15) non-zero."""
    cfg = copy.deepcopy(config)
    for name in ("knee_flexion", "ankle_flexion"):
        loop = cfg.torque_loops[name]
        loop.kd, loop.bias = 2e-7, 0.3
    return joint_parameters(cfg, ["l_knee_flexion", "l_ankle_flexion"], [0.0, -0.9], [2.4, 0.6]), cfg


# ------------------------------------------------------------------ the law

def test_one_tick_is_eq15_by_hand(config):
    params, cfg = two_joint_params(config)
    controller = JointTorqueController(params)
    context = controller.CreateDefaultContext()
    integral0, derivative0, error0 = np.array([0.4, -0.2]), np.array([1e4, -3e3]), np.array([150.0, -80.0])
    controller.set_state(context, integral=integral0, derivative=derivative0, previous_error=error0)
    tau, force, qdot = np.array([30.0, -12.0]), np.array([500.0, -350.0]), np.array([0.7, -1.1])
    q_previous, qdot_previous = np.array([0.9, -0.2]), np.array([0.3, 0.6])
    context.SetDiscreteState(4, q_previous)         # the previous encoder reading
    context.SetDiscreteState(5, qdot_previous)      # the loop's previous joint velocity
    controller.GetInputPort("joint_torque_command").FixValue(context, tau)
    controller.GetInputPort("load_cell_force").FixValue(context, force)
    # the loop's own q̇: the encoder difference over one period
    controller.GetInputPort("joint_position").FixValue(context, q_previous + 1e-3 * qdot)
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    for k, (joint, loop) in enumerate((("knee_flexion", 0.04), ("ankle_flexion", 0.03))):
        g = cfg.torque_loops[joint]
        r = loop
        e = tau[k] / r - force[k]
        alpha = math.exp(-2 * math.pi * g.derivative_cutoff * 1e-3)
        d = alpha * derivative0[k] + (1 - alpha) * (e - error0[k]) / 1e-3
        i = integral0[k] + g.ki * 1e-3 * e
        tau_v = g.velocity_filter_time_constant      # knee 0 (raw), ankle 4 ms
        beta = math.exp(-1e-3 / tau_v) if tau_v > 0 else 0.0
        qdot_loop = beta * qdot_previous[k] + (1 - beta) * qdot[k]
        v = g.kp * e + i + g.kd * d + g.velocity_gain * r * qdot_loop + g.bias
        assert abs(v) < 10.0     # this tick is not saturated
        assert update.get_vector(0).GetAtIndex(k) == pytest.approx(i, rel=1e-12)
        assert update.get_vector(1).GetAtIndex(k) == pytest.approx(d, rel=1e-12)
        assert update.get_vector(2).GetAtIndex(k) == pytest.approx(e, rel=1e-12)
        assert update.get_vector(3).GetAtIndex(k) == pytest.approx(v, rel=1e-9)
        assert update.get_vector(4).GetAtIndex(k) == pytest.approx(q_previous[k] + 1e-3 * qdot[k])
        assert update.get_vector(5).GetAtIndex(k) == pytest.approx(qdot_loop, rel=1e-9)
    assert config.torque_loops["knee_flexion"].velocity_filter_time_constant == 0.0
    assert config.torque_loops["ankle_flexion"].velocity_filter_time_constant == 0.004


def test_initialization_event_computes_the_first_command(config):
    params, cfg = two_joint_params(config)
    builder = DiagramBuilder()
    controller = builder.AddSystem(JointTorqueController(params))
    tau, force, q = [40.0, 20.0], [200.0, 900.0], [0.5, -0.4]
    for port, value in (("joint_torque_command", tau), ("load_cell_force", force), ("joint_position", q)):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), controller.GetInputPort(port))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    context = controller.GetMyContextFromRoot(simulator.get_context())
    command = controller.GetOutputPort("valve_command").Eval(context)
    for k, (joint, r) in enumerate((("knee_flexion", 0.04), ("ankle_flexion", 0.03))):
        g = cfg.torque_loops[joint]
        expected = g.kp * (tau[k] / r - force[k]) + g.bias      # no position difference yet
        assert command[k] == pytest.approx(np.clip(expected, -10, 10), rel=1e-12)
    np.testing.assert_array_equal(controller.integral(context), 0.0)


# ------------------------------------------------------------------ closed loop on blocked joints

def test_blocked_joints_track_a_5hz_sine_within_10_percent(params, robot_plant):
    """A 5 Hz sine of half the effort limit, every joint, at the standing pose."""
    context = robot_plant.CreateDefaultContext()
    robot_plant.SetPositions(context, standing_positions(robot_plant, load_robot_description("sarcos_lower_body")))
    q = np.array([robot_plant.get_joint_actuator(i).joint().GetOnePosition(context)
                  for i in robot_plant.GetJointActuatorIndices()])
    response = blocked_joint_frequency_response(params, frequencies=(1.0, 5.0, 10.0),
                                                amplitude=0.5 * effort_limits(robot_plant), joint_positions=q)
    gain, phase = response["gain"], response["phase_deg"]
    for f, g, ph in zip(response["frequencies"], gain, phase):
        print(f"{f:4.0f} Hz: gain {g.min():.3f}..{g.max():.3f}, phase {ph.min():.1f}..{ph.max():.1f} deg")
    assert np.all(np.abs(gain[0] - 1) < 0.02) and np.all(np.abs(phase[0]) < 5)
    assert np.all(np.abs(gain[1] - 1) < 0.10)
    assert np.all(phase[1] < 0) and np.all(phase[1] > -15)
    assert np.all(np.abs(gain[2] - 1) < 0.20)
    # the fit is of the sine itself: residual small compared with the amplitude
    t, actual = response["time"][1], response["actual"][1]
    window = t >= t[-1] - 0.4
    amp, ph0, offset = fit_sine(t[window], actual[:, window], 5.0)
    fitted = amp[:, None] * np.sin(2 * np.pi * 5.0 * t[window] + ph0[:, None]) + offset[:, None]
    assert np.max(np.abs(actual[:, window] - fitted)) < 0.05 * np.max(amp)


def _blocked_single_joint(params, demand, anti_windup, duration, q=1.2):
    builder = DiagramBuilder()
    actuator = builder.AddSystem(HydraulicActuator(params))
    controller = builder.AddSystem(JointTorqueController(params, anti_windup=anti_windup))
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial
    breaks, values = demand
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, values)))
    builder.Connect(source.get_output_port(), controller.GetInputPort("joint_torque_command"))
    builder.Connect(actuator.GetOutputPort("piston_force"), controller.GetInputPort("load_cell_force"))
    builder.Connect(controller.GetOutputPort("valve_command"), actuator.GetInputPort("valve_command"))
    position = builder.AddSystem(ConstantVectorSource([q]))
    velocity = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(position.get_output_port(), actuator.GetInputPort("joint_position"))
    builder.Connect(velocity.get_output_port(), actuator.GetInputPort("joint_velocity"))
    builder.Connect(position.get_output_port(), controller.GetInputPort("joint_position"))
    command_log = builder.AddSystem(VectorLogSink(1, 1e-3))
    builder.Connect(controller.GetOutputPort("valve_command"), command_log.get_input_port())
    torque_log = builder.AddSystem(VectorLogSink(1, 1e-3))
    builder.Connect(actuator.GetOutputPort("joint_torque"), torque_log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return (command_log.FindLog(context).sample_times(), command_log.FindLog(context).data()[0],
            torque_log.FindLog(context).data()[0], controller.integral(controller.GetMyContextFromRoot(context)))


def test_saturation_holds_and_the_force_reaches_the_stall_force(config):
    params = joint_parameters(config, ["l_knee_flexion"], [0.0], [2.4])
    stall = params.stall_torque()[0][0]
    demand = (np.array([0.0, 1.0]), np.array([[3.0 * stall, 3.0 * stall]]))
    t, command, torque, _ = _blocked_single_joint(params, demand, True, 0.3)
    assert np.all(np.abs(command) <= 10.0)
    # below saturation the error is at least (3 - 1) x the stall force (F <= stall), so
    # k_p e + k_i ∫e reaches the rated current by (10 - k_p e_min) / (k_i e_min)
    gains = config.torque_loops["knee_flexion"]
    e_min = 2.0 * stall / params.lever_arm[0]
    bound = (10.0 - gains.kp * e_min) / (gains.ki * e_min)
    first = np.argmax(command == 10.0)                  # reaches the rated current ...
    assert command[first] == 10.0 and t[first] <= bound + 2e-3
    assert np.all(command[first:] == 10.0)              # ... and stays there
    assert torque[-1] == pytest.approx(stall, rel=0.01)  # one chamber at supply, the other at tank


def test_anti_windup_leaves_saturation_promptly(config):
    """0.3 s of an impossible demand (3 x stall), then zero. With clamping the command
    leaves saturation within a tick; a winding integral needs (I − i_rated)/(k_i |e|)."""
    params = joint_parameters(config, ["l_knee_flexion"], [0.0], [2.4])
    stall = params.stall_torque()[0][0]
    gains = config.torque_loops["knee_flexion"]
    demand = (np.array([0.0, 0.3, 1.0]), np.array([[3.0 * stall, 0.0, 0.0]]))
    leave = {}
    for anti_windup in (True, False):
        t, command, torque, _ = _blocked_single_joint(params, demand, anti_windup, 0.8)
        after = t >= 0.3 - 1e-9
        inside = np.nonzero(after & (np.abs(command) < 10.0))[0]
        leave[anti_windup] = t[inside[0]] - 0.3 if inside.size else np.inf
        if not anti_windup:
            # unwinding bound: the integral gathered k_i T Σ e while saturated with
            # e ≥ (3 stall − stall)/r; it then loses at most k_i |e_max| per second,
            # |e_max| = stall force (F ≤ stall, F_des = 0)
            stall_force = stall / params.lever_arm[0]
            wound = gains.ki * 0.3 * 2 * stall_force
            bound = (wound - 10.0 - gains.kp * stall_force) / (gains.ki * stall_force)
    assert leave[True] <= 2e-3
    assert bound > 0.1
    assert leave[False] >= bound - 2e-3        # a lower bound, up to a tick or two
    print(f"leaves saturation after {leave[True] * 1e3:.0f} ms with anti-windup, "
          f"{leave[False] * 1e3:.0f} ms without (bound {bound * 1e3:.0f} ms)")


def test_integral_is_bounded_by_the_rated_current_with_anti_windup(config):
    params = joint_parameters(config, ["l_knee_flexion"], [0.0], [2.4])
    stall = params.stall_torque()[0][0]
    demand = (np.array([0.0, 1.0]), np.array([[-3.0 * stall, -3.0 * stall]]))
    *_, integral = _blocked_single_joint(params, demand, True, 0.3)
    assert abs(integral[0]) <= 10.0


# ------------------------------------------------------------------ stability of the discrete loop

def _loop_map(params, inertia, dt=1e-3, joint_damping=0.2, velocity_filter_time_constant=None):
    """One 1 ms tick of plant (semi-implicit Euler, implicit joint damping: Drake's
    discrete step), then actuator and controller (which see the plant's new state,
    as with Drake's sampled-output plant), with the joint velocity the Eq. 15 loop
    uses: its own difference quotient of the encoder, (q_{k+1} - q_k) / dt = v_{k+1},
    through its loop's low-pass (``velocity_filter_time_constant``, default the loop's
    configured one; 0 = the raw quotient; 0.004 = the station's joint_velocity, which
    every loop used to take): z = [spool, rate, p_a, p_b, q, v, I, D, e, v_cmd, v_filtered]."""
    if velocity_filter_time_constant is None:
        velocity_filter_time_constant = params.gains[0].velocity_filter_time_constant
    actuator = HydraulicActuator(params, period=dt)
    controller = JointTorqueController(params, period=dt)
    alpha = math.exp(-dt / velocity_filter_time_constant) if velocity_filter_time_constant > 0 else 0.0

    def step(z):
        xa, q, v = z[:4], z[4], z[5]
        torque = actuator.outputs(xa, [q], [v])[0]
        v1 = (v + dt / inertia * torque) / (1 + dt * joint_damping / inertia)
        q1 = q + dt * v1
        v_filtered = alpha * z[10] + (1 - alpha) * v1
        xa1 = actuator.advance(xa, [z[9]], [q1], [v1])
        force = actuator.outputs(xa, [q1], [v1])[1]
        i1, d1, e1, c1 = controller.step(z[6:7], z[7:8], z[8:9], [0.0], [force], [v_filtered])
        return np.concatenate([xa1, [q1, v1], i1, d1, e1, c1, [v_filtered]])

    return step, actuator.CreateDefaultContext().get_discrete_state_vector().get_value().copy()


def _spectral_radius(step, z0):
    scale = np.array([1e-3, 1, 1e4, 1e4, 1e-4, 1e-3, 1e-3, 1e1, 1e1, 1e-3, 1e-3]) * 1e-3
    jac = np.column_stack([(step(z0 + dz) - step(z0 - dz)) / (2 * dz.sum()) for dz in np.diag(scale)])
    eig = np.linalg.eigvals(jac)
    eig = eig[np.abs(eig - 1) > 1e-7]   # the joint position's own integrator
    return np.max(np.abs(eig))


def _robot_inverse_inertia(robot):
    description = load_robot_description(robot)
    plant = MultibodyPlant(1e-3)
    add_robot(plant, description)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, standing_positions(plant, description))
    actuation = plant.MakeActuationMatrix()
    return plant, np.diag(actuation.T @ np.linalg.inv(plant.CalcMassMatrix(context)) @ actuation)


#: Where along its range each joint's loop is checked: the position limits (the piston
#: end_clearance from its end stops, the stiffest oil column), near them and mid-stroke.
STROKE_FRACTIONS = (0.0, 0.02, 0.5, 0.98, 1.0)


@pytest.mark.parametrize("robot", ["sarcos_lower_body", "humanoid25"])
def test_linearised_torque_loop_is_stable_for_every_joint(robot):
    """Eigenvalues of the linearised 1 ms loop (plant + actuator + Eq. 15 at zero
    torque command, with the loop's own encoder difference quotient as q̇) inside the
    unit circle for every joint, at its position limits, near them and
    mid-stroke, for 1-100 x its free-floating inertia 1 / (M⁻¹)_jj."""
    plant, inverse_inertia = _robot_inverse_inertia(robot)
    names, lower, upper = actuated_joints(plant)
    cfg = load_hydraulics_config(robot)
    worst = 0.0
    for j, name in enumerate(names):
        if name.startswith("r_"):      # mirror of l_
            continue
        params = joint_parameters(cfg, [name], [lower[j]], [upper[j]])
        for scale, fraction in itertools.product((1.0, 5.0, 100.0), STROKE_FRACTIONS):
            step, x0 = _loop_map(params, scale / inverse_inertia[j])
            q0 = lower[j] + fraction * (upper[j] - lower[j])
            radius = _spectral_radius(step, np.concatenate([x0, [q0, 0, 0, 0, 0, 0, 0]]))
            assert radius < 1.0, (name, scale, fraction, radius)
            worst = max(worst, radius)
    print(f"{robot}: largest spectral radius {worst:.6f}")


def test_the_filtered_station_velocity_destabilises_the_knee_loop_at_its_stroke_end(config):
    """Why the knee loop differentiates the encoder itself, unfiltered: fed the station's
    4 ms low-passed joint_velocity (as it used to be), the knee's loop, same gains, grows at
    ~150 Hz at the knee's straight-leg limit (the oil column on one side 2 mm long): the
    limit cycle a 210 N push left on the full chain once the knees had straightened onto
    their limit. Its own unfiltered quotient keeps it stable there. The earlier check
    fed the true velocity and looked 2 % from the ends: it could not see either."""
    params = joint_parameters(config, ["l_knee_flexion"], [0.0], [2.4])
    _, inverse_inertia = _robot_inverse_inertia("sarcos_lower_body")
    at_limit = [0.0, 0, 0, 0, 0, 0, 0]
    step, x0 = _loop_map(params, 1.0 / inverse_inertia[3], velocity_filter_time_constant=0.004)
    assert _spectral_radius(step, np.concatenate([x0, at_limit])) > 1.02
    step, x0 = _loop_map(params, 1.0 / inverse_inertia[3])
    assert _spectral_radius(step, np.concatenate([x0, at_limit])) < 1.0


def test_hip_flexion_gain_of_a_30_hz_loop_is_unstable_at_its_stroke_end(config):
    """hip_flexion's kp is 0.8 x the 30 Hz design value: with the design value the loop
    (even with the unfiltered velocity) grows at its position limits."""
    cfg = copy.deepcopy(config)
    loop = cfg.torque_loops["hip_flexion"]
    loop.kp, loop.ki = loop.kp / 0.8, loop.ki / 0.8
    plant, inverse_inertia = _robot_inverse_inertia("sarcos_lower_body")
    names, lower, upper = actuated_joints(plant)
    j = names.index("l_hip_flexion")
    params = joint_parameters(cfg, ["l_hip_flexion"], [lower[j]], [upper[j]])
    step, x0 = _loop_map(params, 1.0 / inverse_inertia[j])
    assert _spectral_radius(step, np.concatenate([x0, [upper[j], 0, 0, 0, 0, 0, 0]])) > 1.0


def test_velocity_gain_beyond_the_stable_window_is_detected(config, robot_plant):
    """The check above can fail: K = 1.6 K_nominal over-compensates the piston flow."""
    cfg = copy.deepcopy(config)
    cfg.torque_loops["knee_flexion"].velocity_gain *= 2.0
    params = joint_parameters(cfg, ["l_knee_flexion"], [0.0], [2.4])
    step, x0 = _loop_map(params, 0.0823)
    assert _spectral_radius(step, np.concatenate([x0, [0.05, 0, 0, 0, 0, 0, 0]])) > 1.0


# ------------------------------------------------------------------ errors, determinism, cost

def test_non_finite_inputs_centre_that_valve_and_hold_its_state(config):
    params, _ = two_joint_params(config)
    controller = JointTorqueController(params)
    integral, derivative, error = np.array([0.2, 0.3]), np.array([10.0, 20.0]), np.array([5.0, 6.0])
    tau, force, qdot = np.array([20.0, np.nan]), np.array([100.0, 50.0]), np.array([0.1, 0.2])
    i1, d1, e1, c1 = controller.step(integral, derivative, error, tau, force, qdot)
    clean = controller.step(integral, derivative, error, np.array([20.0, 1.0]), force, qdot)
    assert c1[1] == 0.0 and i1[1] == integral[1] and d1[1] == derivative[1] and e1[1] == error[1]
    assert (i1[0], d1[0], e1[0], c1[0]) == (clean[0][0], clean[1][0], clean[2][0], clean[3][0])
    with pytest.raises(ValueError, match="entries"):
        controller.step(integral, derivative, error, tau[:1], force, qdot)


def test_bad_parameters_are_rejected(config, params):
    with pytest.raises(ValueError, match="period"):
        JointTorqueController(params, period=-1e-3)
    with pytest.raises(ValueError, match="HydraulicJointParameters"):
        JointTorqueController(config)
    for field, value in (("kp", -1.0), ("derivative_cutoff", 0.0), ("bias", float("inf"))):
        bad = copy.deepcopy(config)
        setattr(bad.torque_loops["knee_flexion"], field, value)
        with pytest.raises(ValueError, match=field):
            joint_parameters(bad, ["l_knee_flexion"], [0.0], [2.4])
    controller = JointTorqueController(params)
    with pytest.raises(ValueError, match="integral"):
        controller.set_state(controller.CreateDefaultContext(), integral=np.zeros(3))


def test_same_context_gives_bit_identical_update(params):
    controller = JointTorqueController(params)
    n = params.num_joints
    context = controller.CreateDefaultContext()
    controller.set_state(context, integral=np.linspace(-1, 1, n), derivative=np.linspace(-5e3, 5e3, n),
                         previous_error=np.linspace(-100, 100, n))
    controller.GetInputPort("joint_torque_command").FixValue(context, np.linspace(-50, 50, n))
    controller.GetInputPort("load_cell_force").FixValue(context, np.linspace(900, -900, n))
    controller.GetInputPort("joint_position").FixValue(context, np.linspace(-1, 1, n))
    first = controller.EvalUniquePeriodicDiscreteUpdate(context)
    values = [first.get_vector(i).CopyToVector() for i in range(6)]
    clone = context.Clone()
    again = controller.EvalUniquePeriodicDiscreteUpdate(clone)
    for i in range(6):
        np.testing.assert_array_equal(values[i], again.get_vector(i).CopyToVector())


# ------------------------------------------------------------------ Fig. 2 helpers

def test_torque_tracking_rmse_and_figure(tmp_path):
    t = np.linspace(0, 1, 101)
    names = list(FIG2_JOINTS) + ["r_knee_flexion"]
    desired = np.vstack([np.sin(2 * np.pi * t) * (k + 1) for k in range(5)])
    actual = desired + np.array([[0.0], [1.0], [-2.0], [0.5], [3.0]])
    per_joint, worst = torque_tracking_rmse(desired, actual)
    np.testing.assert_allclose(per_joint, [0.0, 1.0, 2.0, 0.5, 3.0])
    assert worst == 3.0
    path = tmp_path / "fig2.png"
    figure = plot_torque_tracking(t, desired, actual, names, path=path)
    assert path.stat().st_size > 1000 and len(figure.axes) == 4
    with pytest.raises(ValueError, match="not among"):
        plot_torque_tracking(t, desired, actual, names, joints=("neck",))
    with pytest.raises(ValueError, match="equal"):
        torque_tracking_rmse(desired, actual[:, :10])
