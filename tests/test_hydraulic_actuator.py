"""HydraulicActuator against independent computations.

The references here are written from the model equations (module docstring of
hid_drake/systems/hydraulic_actuator.py) using the YAML numbers directly (bore,
rod, rated flow, ...), not the actuator's derived arrays: hand-computed static
forces, a tight-tolerance scipy integration of the same ODE (pistons held over
a period), the exact (matrix exponential) response of the linearised model, a
trapezoidal integration of the orifice flows for the mass balance, and the
coupled valve + chambers + inertia ODE for the plant coupling.
"""

import copy
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, VectorLogSink

from hid_drake.robots import add_robot, load_robot_description
from hid_drake.systems.hydraulic_actuator import (
    HydraulicActuator,
    HydraulicsConfig,
    actuated_joints,
    joint_parameters,
    load_hydraulics_config,
)

LPM = 1e-3 / 60.0


class Reference:
    """The model written out from the config's own numbers for a list of joints."""

    def __init__(self, config: HydraulicsConfig, joints, lower, upper):
        s = config.supply
        self.ps, self.pt, self.beta = s.supply_pressure, s.tank_pressure, s.bulk_modulus
        entries = [config.joints[j] for j in joints]
        cyl = [config.cylinders[e.cylinder] for e in entries]
        val = [config.valves[e.valve] for e in entries]
        self.r = np.array([e.lever_arm for e in entries])
        annulus = np.array([math.pi / 4 * (c.bore_diameter ** 2 - c.rod_diameter ** 2) for c in cyl])
        full = np.array([math.pi / 4 * c.bore_diameter ** 2 for c in cyl])
        self.area_a = np.where([c.double_rod for c in cyl], annulus, full)
        self.area_b = annulus
        clearance = np.array([c.end_clearance for c in cyl])
        self.stroke = self.r * (np.asarray(upper) - np.asarray(lower)) + 2 * clearance
        self.x0 = clearance - self.r * np.asarray(lower)
        self.v0 = np.array([c.dead_volume for c in cyl])
        self.cv = np.array([c.viscous_friction for c in cyl])
        self.fc = np.array([c.coulomb_friction for c in cyl])
        self.vc = np.array([c.coulomb_velocity for c in cyl])
        self.leak = np.array([c.leakage for c in cyl])
        self.i_rated = np.array([v.rated_current_ma for v in val])
        # rated flow at rated current with half the rated (total) drop across each land
        self.kv = np.array([v.rated_flow_lpm * LPM / math.sqrt(v.rated_pressure_drop / 2) for v in val])
        self.g_null = np.array([v.null_leakage_lpm * LPM / (self.ps - self.pt) for v in val])
        self.delta = np.array([v.transition_pressure for v in val])
        self.w = np.array([2 * math.pi * v.bandwidth for v in val])
        self.zeta = np.array([v.damping_ratio for v in val])
        self.n = len(joints)

    def sqrt_law(self, dp):
        return dp / (dp * dp + self.delta * self.delta) ** 0.25

    def flows(self, s, pa, pb):
        """Net flows into chambers a and b through the valve [m³/s]."""
        g = self.sqrt_law
        qa = (self.kv * np.maximum(s, 0) * g(self.ps - pa) - self.kv * np.maximum(-s, 0) * g(pa - self.pt)
              + self.g_null * (self.ps - pa) - self.g_null * (pa - self.pt))
        qb = (self.kv * np.maximum(-s, 0) * g(self.ps - pb) - self.kv * np.maximum(s, 0) * g(pb - self.pt)
              + self.g_null * (self.ps - pb) - self.g_null * (pb - self.pt))
        return qa, qb

    def volumes(self, q):
        x = np.clip(self.x0 + self.r * q, 0, self.stroke)
        return self.v0 + self.area_a * x, self.v0 + self.area_b * (self.stroke - x)

    def force(self, pa, pb, qdot):
        xd = self.r * qdot
        return pa * self.area_a - pb * self.area_b - self.cv * xd - self.fc * np.tanh(xd / self.vc)

    def rhs(self, t, y, current, q, qdot):
        """Held-piston ODE, y = [s, ṡ, p_a, p_b] (4n)."""
        n = self.n
        s, sd, pa, pb = y[:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:]
        u = np.clip(current / self.i_rated, -1, 1)
        sdd = self.w ** 2 * (u - s) - 2 * self.zeta * self.w * sd
        qa, qb = self.flows(s, pa, pb)
        va, vb = self.volumes(q)
        xd = self.r * qdot
        ql = self.leak * (pa - pb)
        return np.concatenate([sd, sdd, self.beta / va * (qa - self.area_a * xd - ql),
                               self.beta / vb * (qb + self.area_b * xd + ql)])


@pytest.fixture(scope="module")
def reference(config, robot_plant):
    return Reference(config, *actuated_joints(robot_plant))


def fine_period(reference, state, current, q, qdot, period=1e-3):
    n = reference.n
    atol = np.concatenate([np.full(2 * n, 1e-12), np.full(2 * n, 1e-3)])
    sol = solve_ivp(reference.rhs, (0.0, period), state, args=(current, q, qdot), method="Radau",
                    rtol=1e-10, atol=atol)
    assert sol.success
    return sol.y[:, -1]


# ------------------------------------------------------------------ parameters

def test_every_joint_reaches_its_effort_limit_and_velocity_limit(robot_plant, config):
    reference = Reference(config, *actuated_joints(robot_plant))
    for k, index in enumerate(robot_plant.GetJointActuatorIndices()):
        actuator = robot_plant.get_joint_actuator(index)
        joint = actuator.joint()
        # one chamber at supply, the other at tank, at rest (no friction)
        stall = reference.r[k] * min(reference.ps * reference.area_a[k] - reference.pt * reference.area_b[k],
                                     reference.ps * reference.area_b[k] - reference.pt * reference.area_a[k])
        assert stall >= 1.2 * actuator.effort_limit(), joint.name()
        # rated current, no load: each land drops half of p_s − p_t
        flow = reference.kv[k] * math.sqrt((reference.ps - reference.pt) / 2)
        speed = flow / (max(reference.area_a[k], reference.area_b[k]) * reference.r[k])
        assert speed > joint.velocity_upper_limits()[0], joint.name()


def test_derived_arrays_match_the_catalogue_numbers(params, reference):
    np.testing.assert_allclose(params.area_a, reference.area_a, rtol=1e-12)
    np.testing.assert_allclose(params.flow_coefficient, reference.kv, rtol=1e-12)
    # 12 L/min through two lands at 70 bar total: K_v sqrt(35 bar) = 12 L/min
    np.testing.assert_allclose(params.flow_coefficient * math.sqrt(35e5), 12 * LPM, rtol=1e-12)
    lower_stall, upper_stall = params.stall_torque()
    np.testing.assert_allclose(np.minimum(lower_stall, upper_stall),
                               reference.r * reference.ps * reference.area_b, rtol=1e-12)


def test_piston_stroke_spans_the_joint_range(robot_plant, params, config):
    names, lower, upper = actuated_joints(robot_plant)
    clearance = np.array([config.cylinders[config.joints[j].cylinder].end_clearance for j in names])
    np.testing.assert_allclose(params.piston_position(lower), clearance, atol=1e-15)
    np.testing.assert_allclose(params.piston_position(upper), params.stroke - clearance, atol=1e-15)


def test_hydraulics_file_of_humanoid25_loads_for_its_plant():
    plant = MultibodyPlant(1e-3)
    add_robot(plant, load_robot_description("humanoid25"))
    plant.Finalize()
    actuator = HydraulicActuator.for_plant(plant, "humanoid25")
    assert actuator.num_joints == plant.num_actuators() == 25
    extend, retract = actuator.parameters.stall_torque()
    limits = np.array([plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()])
    assert np.all(np.minimum(extend, retract) >= 1.2 * limits)
    assert np.all(actuator.parameters.no_load_speed() > 6.0)


# ------------------------------------------------------------------ statics

def test_static_force_and_torque_from_given_pressures(params, reference):
    actuator = HydraulicActuator(params)
    context = actuator.CreateDefaultContext()
    n = params.num_joints
    pa = np.linspace(3e6, 18e6, n)
    pb = np.linspace(15e6, 1e6, n)
    actuator.set_state(context, pressures=np.concatenate([pa, pb]))
    q = np.zeros(n)
    actuator.GetInputPort("joint_position").FixValue(context, q)
    actuator.GetInputPort("valve_command").FixValue(context, np.zeros(n))
    actuator.GetInputPort("joint_velocity").FixValue(context, np.zeros(n))
    # hand computation for the hip flexion cylinder (24 mm bore, 10 mm rod, r = 4 cm)
    area = math.pi / 4 * (0.024 ** 2 - 0.010 ** 2)
    force0 = pa[0] * area - pb[0] * area
    assert actuator.GetOutputPort("piston_force").Eval(context)[0] == pytest.approx(force0, rel=1e-12)
    assert actuator.GetOutputPort("joint_torque").Eval(context)[0] == pytest.approx(0.04 * force0, rel=1e-12)
    np.testing.assert_allclose(actuator.GetOutputPort("piston_force").Eval(context),
                               pa * reference.area_a - pb * reference.area_b, rtol=1e-12)
    np.testing.assert_array_equal(actuator.GetOutputPort("chamber_pressures").Eval(context),
                                  np.concatenate([pa, pb]))
    # moving: viscous + smoothed Coulomb friction on the piston, hand-computed
    qdot = np.linspace(-2.0, 2.0, n)
    actuator.GetInputPort("joint_velocity").FixValue(context, qdot)
    xd = 0.04 * qdot[0]
    friction0 = 500.0 * xd + 20.0 * math.tanh(xd / 0.01)
    assert actuator.GetOutputPort("piston_force").Eval(context)[0] == pytest.approx(force0 - friction0, rel=1e-12)
    np.testing.assert_allclose(actuator.GetOutputPort("joint_torque").Eval(context),
                               reference.r * reference.force(pa, pb, qdot), rtol=1e-12)


def test_initial_state_is_the_zero_force_equilibrium(params, reference):
    actuator = HydraulicActuator(params)
    context = actuator.CreateDefaultContext()
    n = params.num_joints
    pressures = actuator.state_pressures(context)
    np.testing.assert_allclose(pressures, np.full(2 * n, reference.ps / 2))   # equal areas
    spool, rate = actuator.spool_state(context)
    np.testing.assert_array_equal(spool, 0.0)
    np.testing.assert_array_equal(rate, 0.0)
    qa, qb = reference.flows(spool, pressures[:n], pressures[n:])
    np.testing.assert_allclose(np.concatenate([qa, qb]), 0.0, atol=1e-18)


def test_set_joint_torque_gives_that_static_torque(params, reference):
    actuator = HydraulicActuator(params)
    context = actuator.CreateDefaultContext()
    n = params.num_joints
    stall = np.minimum(*params.stall_torque())
    tau = np.linspace(-0.95, 0.95, n) * stall
    actuator.set_joint_torque(context, tau)
    actuator.GetInputPort("joint_position").FixValue(context, np.zeros(n))
    actuator.GetInputPort("joint_velocity").FixValue(context, np.zeros(n))
    pressures = actuator.state_pressures(context)
    np.testing.assert_allclose(reference.r * (pressures[:n] * reference.area_a - pressures[n:] * reference.area_b),
                               tau, rtol=1e-12)
    np.testing.assert_allclose(actuator.GetOutputPort("joint_torque").Eval(context), tau, rtol=1e-12)
    with pytest.raises(ValueError, match="out of the actuators' range"):
        actuator.set_joint_torque(context, np.full(n, 400.0))


def test_zero_force_equilibrium_of_a_single_rod_cylinder(config):
    cfg = copy.deepcopy(config)
    cfg.cylinders["hip_flexion_knee"].double_rod = False
    p = joint_parameters(cfg, ["l_knee_flexion"], [0.0], [2.4])
    s0, pa, pb = p.zero_force_equilibrium()
    ref = Reference(cfg, ["l_knee_flexion"], [0.0], [2.4])
    assert ref.area_a[0] > ref.area_b[0]
    assert pa * ref.area_a[0] == pytest.approx(pb * ref.area_b[0], rel=1e-12)
    # flows of the pure square-root law vanish (the regularisation shifts them by (δ/Δp)²)
    ref.delta = np.zeros(1)
    qa, qb = ref.flows(s0, pa, pb)
    assert abs(qa[0]) < 1e-12 * ref.kv[0] * math.sqrt(ref.ps) and abs(qb[0]) < 1e-12 * ref.kv[0] * math.sqrt(ref.ps)
    assert s0[0] < 0     # the larger cap side must be vented slightly to tank


# ------------------------------------------------------------------ dynamics

@pytest.mark.parametrize("case", ["full_current_step_blocked", "moderate_commands_moving"])
def test_substepped_update_matches_fine_reference(params, reference, case):
    n = params.num_joints
    rng = np.random.default_rng(3)
    q = (0.5 * params.stroke - params.piston_offset) / params.lever_arm + rng.uniform(-0.2, 0.2, n)
    if case == "full_current_step_blocked":
        current, qdot, tolerance = np.full(n, 10.0), np.zeros(n), 0.015
    else:
        current, qdot, tolerance = rng.uniform(-3, 3, n), rng.uniform(-0.3, 0.3, n), 0.003
    stall = reference.ps * reference.area_a
    errors = {}
    for substeps in (4, 8):
        actuator = HydraulicActuator(params, substeps=substeps)
        x = actuator.CreateDefaultContext().get_discrete_state_vector().get_value().copy()
        y = x.copy()
        worst = 0.0
        for _ in range(20):
            x = actuator.advance(x, current, q, qdot)
            y = fine_period(reference, y, current, q, qdot)
            assert np.all(y[2 * n:] > reference.pt) and np.all(y[2 * n:] < reference.ps)  # clamp inactive
            np.testing.assert_allclose(x[:2 * n], y[:2 * n], atol=1e-9)   # the spool is exact
            force = x[2 * n:3 * n] * reference.area_a - x[3 * n:] * reference.area_b
            force_ref = y[2 * n:3 * n] * reference.area_a - y[3 * n:] * reference.area_b
            worst = max(worst, np.max(np.abs(force - force_ref) / stall))
        errors[substeps] = worst
    assert errors[4] < tolerance
    # convergence: halving h divides the error by > 2 (by ~4 for second order in the
    # smooth regime, less where the pressures run into the supply)
    assert errors[8] < errors[4] / 2.0
    print(f"{case}: max force error / stall force: 4 sub-steps {errors[4]:.2e}, 8 {errors[8]:.2e}")


def test_blocked_step_response_matches_the_linearised_model(config):
    joint = "l_knee_flexion"
    p = joint_parameters(config, [joint], [0.0], [2.4])
    ref = Reference(config, [joint], [0.0], [2.4])
    actuator = HydraulicActuator(p)
    q = np.array([1.2])
    va, vb = ref.volumes(q)
    # small step so the response stays linear: 0.003 mA = 0.03 % of rated (the
    # flow gain's √(p_s − p_a) changes by Δp/p_s ≈ 0.3 % over the response)
    current = 0.003
    u = current / ref.i_rated[0]
    w, z = ref.w[0], ref.zeta[0]
    kq = ref.kv[0] * math.sqrt(ref.ps / 2)          # flow gain at null, s > 0
    g2 = 2 * ref.g_null[0]                          # pressure-flow coefficient at null
    # linearised about s = 0, p = p_s/2: x = [s, ṡ, Δp_a, Δp_b], input u
    a = np.array([[0, 1, 0, 0],
                  [-w * w, -2 * z * w, 0, 0],
                  [ref.beta / va[0] * kq, 0, -ref.beta / va[0] * g2, 0],
                  [-ref.beta / vb[0] * kq, 0, 0, -ref.beta / vb[0] * g2]])
    b = np.array([0, w * w, 0, 0])
    aug = np.zeros((5, 5))
    aug[:4, :4] = a
    aug[:4, 4] = b * u
    context = actuator.CreateDefaultContext()
    x = context.get_discrete_state_vector().get_value().copy()
    forces, forces_ref = [], []
    for k in range(1, 21):
        x = actuator.advance(x, [current], q, [0.0])
        lin = expm(aug * k * 1e-3)[:4, 4]
        forces.append(ref.area_a[0] * (x[2] - x[3]))
        forces_ref.append(ref.area_a[0] * (lin[2] - lin[3]))
        assert x[0] == pytest.approx(lin[0], rel=1e-9, abs=1e-15)
    forces, forces_ref = np.array(forces), np.array(forces_ref)
    assert forces_ref[-1] > 30.0         # a measurable response (N)
    # the null leakage bends the ramp (pole 2 G β / V ≈ 30 /s): it is in both
    assert forces_ref[-1] - forces_ref[-2] < 0.8 * (forces_ref[9] - forces_ref[8])
    np.testing.assert_allclose(forces, forces_ref, rtol=0.01, atol=0.002 * forces_ref[-1])


def test_chamber_mass_balance_over_a_moving_interval(params, reference):
    """∫ Q_a dt = Σ V_a/β Δp_a + A_a ∫ ẋ_p dt (and − for chamber b) over 0.2 s of a
    sinusoidal joint motion; the valve current follows a sine force by a simple
    proportional law (open-loop currents would drive the pressures into the clamp)."""
    n = params.num_joints
    period = 1e-4
    actuator = HydraulicActuator(params, period=period, substeps=2)
    x = actuator.CreateDefaultContext().get_discrete_state_vector().get_value().copy()
    q_mid = (0.5 * params.stroke - params.piston_offset) / params.lever_arm
    steps = 2000
    inflow = np.zeros(2 * n)
    stored = np.zeros(2 * n)
    swept = np.zeros(2 * n)
    previous_flow = None
    for k in range(steps):
        t = k * period
        q = q_mid + 0.1 * np.sin(2 * np.pi * 3 * t)
        qdot = np.full(n, 0.1 * 2 * np.pi * 3 * np.cos(2 * np.pi * 3 * t))
        force = x[2 * n:3 * n] * reference.area_a - x[3 * n:] * reference.area_b
        force_target = 0.3 * reference.ps * reference.area_a * np.sin(2 * np.pi * 4 * t + np.arange(n))
        current = np.clip(2e-4 * (force_target - force), -10, 10)
        s_before = x[:n]
        p_before = x[2 * n:].copy()
        x = actuator.advance(x, current, q, qdot)
        va, vb = reference.volumes(q)
        stored += np.concatenate([va, vb]) / reference.beta * (x[2 * n:] - p_before)
        xd = reference.r * qdot * period
        swept += np.concatenate([reference.area_a * xd, -reference.area_b * xd])
        flow_start = np.concatenate(reference.flows(s_before, p_before[:n], p_before[n:]))
        flow_end = np.concatenate(reference.flows(x[:n], x[2 * n:3 * n], x[3 * n:]))
        inflow += 0.5 * period * (flow_start + flow_end)
        leak = reference.leak * (p_before[:n] - p_before[n:])
        inflow -= period * np.concatenate([leak, -leak])
        assert np.all(x[2 * n:] > reference.pt) and np.all(x[2 * n:] < reference.ps)
    scale = np.abs(inflow) + np.abs(swept)
    np.testing.assert_allclose(inflow, stored + swept, rtol=0, atol=5e-3 * scale.max())
    assert np.min(np.abs(swept)) > 0  # the pistons did move


# ------------------------------------------------------------------ coupling with a plant

def _single_joint_diagram(config, joint, lower, upper, inertia, current, sampled=True, **actuator_kw):
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(1e-3))
    body = plant.AddRigidBody("link", SpatialInertia(1.0, np.zeros(3), UnitInertia(inertia, inertia, inertia)))
    revolute = plant.AddJoint(RevoluteJoint(joint, plant.world_frame(), body.body_frame(), [0, 0, 1]))
    revolute.set_position_limits([lower], [upper])
    plant.AddJointActuator(joint, revolute)
    plant.SetUseSampledOutputPorts(sampled)
    plant.Finalize()
    actuator = builder.AddSystem(HydraulicActuator.for_plant(plant, config, **actuator_kw))
    demux = builder.AddSystem(Demultiplexer(2, 1))
    builder.Connect(plant.get_state_output_port(), demux.get_input_port())
    builder.Connect(demux.get_output_port(0), actuator.GetInputPort("joint_position"))
    builder.Connect(demux.get_output_port(1), actuator.GetInputPort("joint_velocity"))
    builder.Connect(actuator.GetOutputPort("joint_torque"), plant.get_actuation_input_port())
    source = builder.AddSystem(ConstantVectorSource([current]))
    builder.Connect(source.get_output_port(), actuator.GetInputPort("valve_command"))
    log = builder.AddSystem(VectorLogSink(2, 1e-3))
    builder.Connect(plant.get_state_output_port(), log.get_input_port())
    torque_log = builder.AddSystem(VectorLogSink(1, 1e-3))
    builder.Connect(actuator.GetOutputPort("joint_torque"), torque_log.get_input_port())
    simulator = Simulator(builder.Build())
    plant.SetPositions(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                       [0.5 * (lower + upper)])
    return simulator, log, torque_log, actuator


@pytest.mark.parametrize("joint, lower, upper, inertia, settled_tolerance", [
    ("l_knee_flexion", 0.0, 2.4, 0.0823, 0.05),       # ω h = 0.6
    ("l_ankle_adduction", -0.4, 0.4, 0.0030, 0.12),   # ω h = 1.4, the stiffest the robot has
])
def test_joint_coupled_at_1ms_matches_the_coupled_ode(config, joint, lower, upper, inertia,
                                                      settled_tolerance):
    """Drake's 1 ms plant + the actuator vs. the continuous valve-chambers-inertia ODE
    (a 0.5 mA valve step on a free inertia). The discrete loop holds each torque over
    a step, so the first milliseconds lag by about a step; afterwards the ringing of
    the oil-column mode and the final speed must agree."""
    current = 0.5   # mA: the spool opens to 5 %, the piston accelerates to ~flow / A
    simulator, log, torque_log, actuator = _single_joint_diagram(config, joint, lower, upper, inertia, current)
    simulator.AdvanceTo(0.1)
    data = log.FindLog(simulator.get_context()).data()
    times = log.FindLog(simulator.get_context()).sample_times()
    ref = Reference(config, [joint], [lower], [upper])
    s0, pa0, pb0 = actuator.parameters.zero_force_equilibrium()

    def coupled(t, y):
        s, sd, pa, pb, q, v = y
        hydraulic = ref.rhs(t, np.array([s, sd, pa, pb]), np.array([current]), np.array([q]), np.array([v]))
        torque = ref.r[0] * ref.force(np.array([pa]), np.array([pb]), np.array([v]))[0]
        return np.concatenate([hydraulic, [v, torque / inertia]])

    y0 = np.array([s0[0], 0.0, pa0[0], pb0[0], 0.5 * (lower + upper), 0.0])
    sol = solve_ivp(coupled, (0, times[-1]), y0, method="Radau", t_eval=times, rtol=1e-9,
                    atol=[1e-12, 1e-9, 1e-2, 1e-2, 1e-12, 1e-10])
    assert sol.success
    v, v_ref = data[1], sol.y[5]
    peak = np.max(np.abs(v_ref))
    assert peak > 1.0     # it moved (rad/s)
    settled = times >= 0.02
    assert np.max(np.abs(v - v_ref)[settled]) < settled_tolerance * peak
    assert np.max(np.abs(v - v_ref)) < 0.3 * peak                 # the first-step lag
    assert v[-1] == pytest.approx(v_ref[-1], rel=0.01)
    np.testing.assert_allclose(data[0], sol.y[4], atol=settled_tolerance * np.ptp(sol.y[4]))


def test_coupling_with_a_simultaneous_plant_needs_the_velocity_implicit_output(config):
    """use_sampled_output_ports=False: the plant updates with the actuator, an explicit
    coupling that grows at ω h = 1.4 unless the outputs carry the implicit term
    (which for_plant switches on by itself)."""
    peaks = {}
    for label, kwargs in (("auto", {}), ("explicit", {"velocity_implicit_output": False})):
        simulator, log, _, actuator = _single_joint_diagram(config, "l_ankle_adduction", -0.4, 0.4, 0.003,
                                                            0.5, sampled=False, **kwargs)
        if label == "auto":
            assert actuator.velocity_implicit_output
        simulator.AdvanceTo(0.1)
        v = log.FindLog(simulator.get_context()).data()[1]
        peaks[label] = (np.max(np.abs(v[:30])), np.max(np.abs(v[-30:])))
    assert peaks["auto"][1] < 5.0                           # bounded: ~flow/A
    assert peaks["explicit"][1] > 10 * peaks["auto"][1]     # runs away


# ------------------------------------------------------------------ errors and determinism

def test_bad_parameters_are_rejected(config, robot_plant):
    names, lower, upper = actuated_joints(robot_plant)
    cases = [
        (lambda c: setattr(c.supply, "bulk_modulus", -1.0), "bulk_modulus"),
        (lambda c: setattr(c.supply, "tank_pressure", 30e6), "tank_pressure"),
        (lambda c: setattr(c.cylinders["ankle"], "rod_diameter", 0.03), "rod_diameter"),
        (lambda c: setattr(c.valves["moog_series_30"], "bandwidth", float("nan")), "bandwidth"),
        (lambda c: setattr(c.joints["l_knee_flexion"], "valve", "moog_series_99"), "unknown name"),
        (lambda c: setattr(c.joints["l_knee_flexion"], "lever_arm", 0.0), "lever_arm"),
        (lambda c: c.joints.pop("r_ankle_adduction"), "no entry for joints"),
    ]
    for mutate, message in cases:
        bad = copy.deepcopy(config)
        mutate(bad)
        with pytest.raises(ValueError, match=message):
            joint_parameters(bad, names, lower, upper)
    with pytest.raises(ValueError, match="position limits"):
        joint_parameters(config, names[:1], [-np.inf], [1.0])
    params = joint_parameters(config, names, lower, upper)
    with pytest.raises(ValueError, match="period"):
        HydraulicActuator(params, period=0.0)
    with pytest.raises(ValueError, match="substeps"):
        HydraulicActuator(params, substeps=0)
    with pytest.raises(ValueError, match="HydraulicJointParameters"):
        HydraulicActuator(config)


def test_yaml_with_a_missing_key_is_rejected(tmp_path):
    from hid_drake.systems.hydraulic_actuator import hydraulics_file
    text = hydraulics_file("sarcos_lower_body").read_text().replace("    null_leakage_lpm: 0.4\n", "", 1)
    path = tmp_path / "bad_hydraulics.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match="null_leakage_lpm"):
        load_hydraulics_config(path)
    with pytest.raises(ValueError, match="does not exist"):
        load_hydraulics_config("no_such_robot")


def test_bad_input_sizes_and_values(params):
    actuator = HydraulicActuator(params)
    n = params.num_joints
    x = actuator.CreateDefaultContext().get_discrete_state_vector().get_value().copy()
    with pytest.raises(ValueError, match="entries"):
        actuator.advance(x, np.zeros(n - 1), np.zeros(n), np.zeros(n))
    context = actuator.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="size=14"):   # Drake's own port check
        actuator.GetInputPort("valve_command").FixValue(context, np.zeros(3))
    q = (0.5 * params.stroke - params.piston_offset) / params.lever_arm
    v = np.zeros(n)
    v[5] = np.nan
    with pytest.raises(ValueError, match="l_ankle_flexion"):
        actuator.advance(x, np.zeros(n), q, v)
    # a non-finite current is a centred valve (0 mA) for that joint only
    current = np.linspace(-5, 5, n)
    bad = current.copy()
    bad[2] = np.inf
    expected = current.copy()
    expected[2] = 0.0
    np.testing.assert_array_equal(actuator.advance(x, bad, q, np.zeros(n)),
                                  actuator.advance(x, expected, q, np.zeros(n)))


def test_same_context_gives_bit_identical_update_and_outputs(params):
    actuator = HydraulicActuator(params)
    n = params.num_joints
    context = actuator.CreateDefaultContext()
    q = (0.5 * params.stroke - params.piston_offset) / params.lever_arm
    actuator.GetInputPort("valve_command").FixValue(context, np.linspace(-4, 4, n))
    actuator.GetInputPort("joint_position").FixValue(context, q)
    actuator.GetInputPort("joint_velocity").FixValue(context, np.linspace(-1, 1, n))
    first = actuator.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector()
    clone = context.Clone()
    second = actuator.EvalUniquePeriodicDiscreteUpdate(clone).get_vector().CopyToVector()
    np.testing.assert_array_equal(first, second)
    x = context.get_discrete_state_vector().get_value()
    np.testing.assert_array_equal(first, actuator.advance(x, np.linspace(-4, 4, n), q, np.linspace(-1, 1, n)))
    np.testing.assert_array_equal(actuator.GetOutputPort("joint_torque").Eval(context),
                                  actuator.GetOutputPort("joint_torque").Eval(clone))


def _numpy_advance(actuator, params, state, current, q, v):
    """The update in numpy, vectorised over the chambers, written from the module docstring's
    equations independently of the compiled core (the oracle of the next test)."""
    n, N, p = params.num_joints, actuator.substeps, params
    h = actuator.period / N
    u = np.clip(np.where(np.isfinite(current), current, 0.0) / p.rated_current, -1.0, 1.0)
    s, s_dot, pr = state[:n], state[n:2 * n], state[2 * n:].copy()
    # the spool per joint, exactly: z = [s, s', integral of s, u] with z' = F z, over each sub-step
    means, ends = np.zeros((N, n)), np.zeros((2, n))
    for j in range(n):
        w, zeta = p.spool_natural_frequency[j], p.spool_damping_ratio[j]
        F = np.array([[0, 1, 0, 0], [-w * w, -2 * zeta * w, 0, w * w], [1, 0, 0, 0], [0, 0, 0, 0]])
        step = expm(F * h)
        z = np.array([s[j], s_dot[j], 0.0, u[j]])
        for k in range(N):
            z = step @ z
            means[k, j] = z[2] / h
            z[2] = 0.0
        ends[:, j] = z[:2]
    x_p = np.clip(p.piston_offset + p.lever_arm * q, 0.0, p.stroke)
    gain = p.bulk_modulus / np.concatenate([p.dead_volume + p.area_a * x_p,
                                            p.dead_volume + p.area_b * (p.stroke - x_p)])
    x_dot = p.lever_arm * v
    area = np.concatenate([p.area_a, p.area_b])
    sign = np.concatenate([np.ones(n), -np.ones(n)])
    leak = np.tile(p.leakage, 2) * (pr - np.concatenate([pr[n:], pr[:n]]))
    constant = -sign * area * np.tile(x_dot, 2) - leak + np.tile(p.null_leakage, 2) * (p.supply_pressure + p.tank_pressure)
    k_v, g2, delta_sq = np.tile(p.flow_coefficient, 2), 2 * np.tile(p.null_leakage, 2), np.tile(p.transition_pressure, 2) ** 2
    for k in range(N):
        opening = sign * np.tile(means[k], 2)
        open_in, open_out = k_v * np.maximum(opening, 0.0), k_v * np.maximum(-opening, 0.0)
        dp_in, dp_out = p.supply_pressure - pr, pr - p.tank_pressure
        g_in, g_out = dp_in * (dp_in ** 2 + delta_sq) ** -0.25, dp_out * (dp_out ** 2 + delta_sq) ** -0.25
        dg_in = (0.5 * dp_in ** 2 + delta_sq) * (dp_in ** 2 + delta_sq) ** -1.25
        dg_out = (0.5 * dp_out ** 2 + delta_sq) * (dp_out ** 2 + delta_sq) ** -1.25
        flow = open_in * g_in - open_out * g_out - g2 * pr + constant
        hj = -h * gain * (open_in * dg_in + open_out * dg_out + g2 + 1e-30)
        pr = np.clip(pr + np.expm1(hj) / hj * h * gain * flow, p.tank_pressure, p.supply_pressure)
    return np.concatenate([ends[0], ends[1], pr])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_update_matches_the_equations_in_numpy(params, seed):
    """The core's update against `_numpy_advance` on random states, currents (beyond the
    rated one, one NaN), positions (some beyond the stroke: the end stops) and velocities:
    the same discretisation, so to rounding (the spool through scipy's matrix exponential)."""
    n = params.num_joints
    rng = np.random.default_rng(seed)
    actuator = HydraulicActuator(params)
    x0 = actuator.CreateDefaultContext().get_discrete_state_vector().get_value().copy()
    state = x0 + np.concatenate([rng.uniform(-0.5, 0.5, n), rng.uniform(-50, 50, n),
                                 rng.uniform(-2e6, 2e6, 2 * n)])
    state[2 * n:] = np.clip(state[2 * n:], params.tank_pressure, params.supply_pressure)
    current = rng.uniform(-1.5, 1.5, n) * params.rated_current
    current[seed] = np.nan
    mid = (0.5 * params.stroke - params.piston_offset) / params.lever_arm
    q = mid + rng.uniform(-1.2, 1.2, n) * 0.5 * params.stroke / np.abs(params.lever_arm)
    v = rng.uniform(-2, 2, n)
    new = actuator.advance(state, current, q, v)
    expected = _numpy_advance(actuator, params, state, current, q, v)
    np.testing.assert_allclose(new[:2 * n], expected[:2 * n], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(new[2 * n:], expected[2 * n:], rtol=1e-9)
    # the outputs: F = p_a A_a - p_b A_b - friction, tau = r F
    out = actuator.outputs(new, q, v)
    x_dot = params.lever_arm * v
    friction = params.viscous_friction * x_dot + params.coulomb_friction * np.tanh(x_dot / params.coulomb_velocity)
    force = new[2 * n:3 * n] * params.area_a - new[3 * n:] * params.area_b - friction
    np.testing.assert_allclose(out, np.concatenate([params.lever_arm * force, force, new[2 * n:]]), rtol=1e-12)


def test_compiled_update_rejects_wrong_arrays(params):
    actuator = HydraulicActuator(params)
    n = params.num_joints
    x = actuator.CreateDefaultContext().get_discrete_state_vector().get_value().copy()
    step = actuator._step
    with pytest.raises(ValueError, match="valve_current"):
        step.advance(x, np.zeros(n + 1), np.zeros(n), np.zeros(n), np.empty(4 * n))
    with pytest.raises(ValueError, match="aliases"):
        step.advance(x, np.zeros(n), np.zeros(n), np.zeros(n), x)
    with pytest.raises(TypeError):   # the output must be a float64 array (no silent copy)
        step.outputs(x, np.zeros(n), np.zeros(n), np.empty(4 * n, dtype=np.float32))
