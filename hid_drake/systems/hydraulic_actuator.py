"""The robot's hydraulic joints: servo valve, four-way spool, cylinder, lever arm.

Herzog et al. 2014, Sect. III-A: "each joint consists of a Moog Series 30 flow
control servo valve with a piston on which a load cell is attached to measure
the force at the piston [...] The control commands consist of the desired
current applied to each valve", sent at 1 kHz. This module models that per
joint and vectorised over all joints:

Valve (spool, normalised so that s = 1 is the spool opening at rated current):
    s̈ = ω_v² (u − s) − 2 ζ_v ω_v ṡ,     u = clip(i / i_rated, −1, 1)
  (second order, natural frequency ω_v = 2π·bandwidth, damping ζ_v; the current
  saturates at the rated current).

Four-way valve, critically lapped, turbulent orifices, plus a laminar null
leakage G across each metering land (the valve's internal leakage, which also
defines the chamber pressures at null):
    Q_PA = K_v max(s, 0) g(p_s − p_a),    Q_AT = K_v max(−s, 0) g(p_a − p_t),
    Q_PB = K_v max(−s, 0) g(p_s − p_b),   Q_BT = K_v max(s, 0) g(p_b − p_t),
    Q_a = Q_PA − Q_AT + G (p_s − p_a) − G (p_a − p_t),   Q_b likewise,
  with the regularised square root  g(Δp) = Δp (Δp² + δ²)^(−1/4): smooth (C^∞),
  odd, equal to sign(Δp)√|Δp| within 0.25 % for |Δp| ≥ 10 δ and linear,
  g ≈ Δp/√δ, for |Δp| ≪ δ (laminar-like near zero, finite slope). K_v follows
  from the catalogue rating: at rated current the valve passes the rated flow at
  the rated (total, both lands) valve pressure drop, K_v = Q_rated / √(Δp_rated/2);
  G = Q_null / (p_s − p_t) from the null leakage Q_null with blocked ports.
  (A zero-lap spool keeps the flow gain at null equal to the nominal one; an
  underlapped spool would double it there, and the Eq. (15) loop tuned for
  the large-signal gain would lose its margin at rest.)

Chambers (a: cap side, extends the piston; b: rod side), volumes from the
piston position, x_p ∈ [0, L] (clipped: the end stops):
    V_a = V₀ + A_a x_p,   V_b = V₀ + A_b (L − x_p)
    ṗ_a = β/V_a (Q_a − A_a ẋ_p − Q_L),   ṗ_b = β/V_b (Q_b + A_b ẋ_p + Q_L),
    Q_L = C_L (p_a − p_b)   (cross-piston leakage, laminar).
  Pressures are kept in [p_t, p_s]: after every sub-step they are projected onto
  that interval. Physically that is an ideal anti-cavitation check valve from
  tank into each chamber and an ideal relief valve from each chamber into the
  supply line (the oil those pass is not part of Q; in normal operation the
  clamp is inactive because the orifices themselves pull the pressures back).

Piston and joint (constant lever arm r):
    x_p = x_p0 + r q,  ẋ_p = r q̇,   x_p0 centres the joint range in the stroke
    F = p_a A_a − p_b A_b − c_v ẋ_p − F_c tanh(ẋ_p / v_c)   (what the load cell reads)
    τ = r F.

Discretisation (periodic discrete update, default 1 ms). With the piston
position and velocity held over the period (they are the plant's, sampled at
the update), the spool is linear and is stepped exactly (zero-order hold,
`DiscreteTimeApproximation`); each chamber pressure obeys a scalar stiff ODE
(time constants down to ~0.1 ms at full spool opening), integrated with
``substeps`` exponential Rosenbrock–Euler steps of h = T / substeps
    p ← p + h φ(h J) f(p, s̄_j),   φ(z) = (e^z − 1)/z,   J = ∂f/∂p ≤ 0,
with s̄_j the mean spool opening over sub-step j (from the exact spool
solution): exact for the linearised ODE, unconditionally stable (J ≤ 0), second
order where the flows are smooth. The cross-piston leakage is explicit (its
time constant is seconds). Default 4 sub-steps: against a tight-tolerance
reference of the same held-piston ODE the force error stays below 1 % of the
stall force for full-current steps into the supply pressure and below 0.2 %
for moderate commands (tests/test_hydraulic_actuator.py). The update and the
outputs are computed in the compiled core (`_core.HydraulicStep`, hydraulics.cpp):
a few µs for the 14 Sarcos joints.

Coupling with a discrete plant. The plant holds the joint torque over its
step; the actuator holds the piston velocity over its period. Against the
joint's inertia I the oil columns are a spring of joint-side stiffness
k = r² β (A_a²/V_a + A_b²/V_b), natural frequency ω = √(k/I), and how the two
discrete updates are ordered decides stability:
  - Drake's default discrete MultibodyPlant (``use_sampled_output_ports``
    true) steps its kinematics in an *unrestricted* update, which the Simulator
    applies before the other systems' discrete updates at the same time. The
    actuator's update at t_k therefore sees q_{k+1}, v_{k+1}, the motion over
    the step the plant has just taken with the torque of t_k: the coupled
    scheme is symplectic Euler, |λ| = 1 for ω h < 2 (h the step), and the
    physical damping makes it decay (with an explicit viscous joint-side
    damping c the bound is ω h < √(4 − 2 c h / I)).
  - With ``use_sampled_output_ports`` false the plant updates simultaneously
    with the actuator, which then integrates with v_k: explicit Euler,
    |λ| = √(1 + ω² h²) > 1, unstable. ``velocity_implicit_output=True`` (set
    automatically by `HydraulicActuator.for_plant` for such a plant) then adds
    to the outputs the compression of the plant's latest step the state has not
    seen, Δp_a = −(β/V_a) A_a ẋ_p T, Δp_b = +(β/V_b) A_b ẋ_p T, which restores
    the symplectic scheme.
  Either way the actuator period must equal the plant's time step. The
  numbers per joint are in models/sarcos_lower_body_hydraulics.yaml.
"""

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.analysis import DiscreteTimeApproximation
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer
from pydrake.systems.primitives import LinearSystem

from hid_drake import _core
from hid_drake.systems.hydraulic_config import (
    Cylinder,
    HydraulicJointParameters,
    HydraulicSupply,
    HydraulicsConfig,
    JointHydraulics,
    ServoValve,
    TorqueLoopGains,
    actuated_joints,
    hydraulics_file,
    joint_parameters,
    load_hydraulics_config,
)

__all__ = [
    "HydraulicSupply",
    "ServoValve",
    "Cylinder",
    "TorqueLoopGains",
    "JointHydraulics",
    "HydraulicsConfig",
    "HydraulicJointParameters",
    "load_hydraulics_config",
    "hydraulics_file",
    "joint_parameters",
    "actuated_joints",
    "HydraulicActuator",
]

# ----------------------------------------------------------------- the system

class HydraulicActuator(LeafSystem):
    """Servo valve + cylinder + lever arm of every actuated joint (Sect. III-A).

    The model and its discretisation are in the module docstring.

    Input ports (actuator order, n = number of joints):
      valve_command (n) [mA]: servo-valve currents; saturated at ± rated current;
        a non-finite entry is taken as 0 mA (spool spring-centred: the joint
        locks hydraulically).
      joint_position (n) [rad], joint_velocity (n) [rad/s]: the plant's joints
        (non-finite values raise ValueError at the update: the plant diverged).

    Output ports (functions of the state and of joint_velocity, through the
    friction; with ``velocity_implicit_output`` the pressures also include the
    compression of the plant's latest step, see the module docstring):
      joint_torque (n) [N m]: τ = r F, for the plant's actuation input.
      piston_force (n) [N]: F = p_a A_a − p_b A_b − friction, what the load cell
        measures (before sensor noise).
      chamber_pressures (2n) [Pa]: [p_a; p_b].

    State: one discrete group of 4n, [s; ṡ [1/s]; p_a; p_b] (spool opening
    normalised to the rated opening), updated every ``period`` seconds.
    Initial state: spool at its zero-force position, at rest; pressures the
    zero-force equilibrium (`HydraulicJointParameters.zero_force_equilibrium`:
    p_a = p_b = (p_s + p_t)/2 for equal areas).

    Args:
        parameters: `HydraulicJointParameters` (see `joint_parameters`, `for_plant`).
        period: update period [s], equal to the plant's time step (see the module
            docstring); 1 ms default.
        substeps: pressure sub-steps per period (4 default).
        velocity_implicit_output: add the velocity-implicit correction to the
            outputs: needed only with a plant whose update is simultaneous with
            this one's (``use_sampled_output_ports`` false); default False.
    """

    def __init__(self, parameters: HydraulicJointParameters, period: float = 1e-3,
                 substeps: int = 4, velocity_implicit_output: bool = False):
        super().__init__()
        if not isinstance(parameters, HydraulicJointParameters):
            raise ValueError("parameters must be a HydraulicJointParameters "
                             "(see joint_parameters or HydraulicActuator.for_plant)")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        self._params = p = parameters
        self._period = float(period)
        self._substeps = N = int(substeps)
        self._implicit_output = bool(velocity_implicit_output)
        n = p.num_joints
        self._n = n
        h = self._period / N

        # Spool: exact ZOH maps of z = [s, ṡ, u]: the mean of s over sub-step k is
        # Σ_c spool_mean[c, k] z_c with spool_mean (3, N, n), and [s; ṡ] at the end
        # of the period Σ_c spool_end[c] z_c with spool_end (3, 2, n). The mean
        # comes from the spool augmented with w' = s, discretised over h.
        spool_mid = np.zeros((3, N, n))
        spool_end = np.zeros((3, 2, n))
        for j in range(n):
            w, zeta = p.spool_natural_frequency[j], p.spool_damping_ratio[j]
            a = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * zeta * w, 0.0], [1.0, 0.0, 0.0]])
            b = np.array([[0.0], [w * w], [0.0]])
            zoh = DiscreteTimeApproximation(LinearSystem(a, b, np.eye(3), np.zeros((3, 1))), h)
            step = np.block([[zoh.A()[:2, :2], zoh.B()[:2]], [np.zeros((1, 2)), np.ones((1, 1))]])
            mean_row = np.concatenate([zoh.A()[2, :2], zoh.B()[2]]) / h   # (3,)
            m = np.eye(3)                                         # z(t_k) = m z(0)
            for k in range(N):
                spool_mid[:, k, j] = mean_row @ m
                m = step @ m
            spool_end[:, :, j] = m[:2].T
        joints = _core.HydraulicJointArrays()
        for name in ("lever_arm", "area_a", "area_b", "stroke", "piston_offset", "dead_volume",
                     "viscous_friction", "coulomb_friction", "coulomb_velocity", "leakage",
                     "rated_current", "flow_coefficient", "null_leakage", "transition_pressure"):
            setattr(joints, name, np.asarray(getattr(p, name), dtype=float))
        joints.supply_pressure = p.supply_pressure
        joints.tank_pressure = p.tank_pressure
        joints.bulk_modulus = p.bulk_modulus
        self._step = _core.HydraulicStep(joints, self._period, N, spool_mid.reshape(3, N * n),
                                         spool_end.reshape(3, 2 * n), self._implicit_output)
        self._p_bounds = (p.tank_pressure, p.supply_pressure)
        self._zero_current = np.zeros(n)

        s0, pa0, pb0 = p.zero_force_equilibrium()
        initial = np.concatenate([s0, np.zeros(n), pa0, pb0])
        self._state_index = self.DeclareDiscreteState(BasicVector(initial))
        self._valve_port = self.DeclareVectorInputPort("valve_command", n)
        self._position_port = self.DeclareVectorInputPort("joint_position", n)
        self._velocity_port = self.DeclareVectorInputPort("joint_velocity", n)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

        deps = {self.discrete_state_ticket(self._state_index),
                self.input_port_ticket(self._position_port.get_index()),
                self.input_port_ticket(self._velocity_port.get_index())}
        self._outputs_cache = self.DeclareCacheEntry(
            "hydraulic outputs [tau; F; p_a; p_b]",
            ValueProducer(allocate=lambda: Value(np.zeros(4 * n)), calc=self._calc_outputs),
            prerequisites_of_calc=deps)
        out_deps = {self._outputs_cache.ticket()}
        self.DeclareVectorOutputPort("joint_torque", n, lambda c, o: self._copy_out(c, o, 0, n),
                                     prerequisites_of_calc=out_deps)
        self.DeclareVectorOutputPort("piston_force", n, lambda c, o: self._copy_out(c, o, n, 2 * n),
                                     prerequisites_of_calc=out_deps)
        self.DeclareVectorOutputPort("chamber_pressures", 2 * n,
                                     lambda c, o: self._copy_out(c, o, 2 * n, 4 * n),
                                     prerequisites_of_calc=out_deps)

    @classmethod
    def for_plant(cls, plant, config: HydraulicsConfig | str, model_instance=None, **kwargs):
        """The actuator of every actuated joint of ``plant`` (actuator order), its
        position limits sizing the strokes; ``config`` a config or robot name / YAML path.

        Unless given, ``period`` is the plant's time step and
        ``velocity_implicit_output`` is true iff the plant is discrete without
        sampled output ports (see the module docstring)."""
        if not isinstance(config, HydraulicsConfig):
            config = load_hydraulics_config(config)
        if plant.time_step() > 0:
            kwargs.setdefault("period", plant.time_step())
            kwargs.setdefault("velocity_implicit_output", not plant.has_sampled_output_ports())
        names, lower, upper = actuated_joints(plant, model_instance)
        return cls(joint_parameters(config, names, lower, upper), **kwargs)

    # ----------------------------------------------------------------- public
    @property
    def parameters(self) -> HydraulicJointParameters:
        return self._params

    @property
    def period(self) -> float:
        return self._period

    @property
    def substeps(self) -> int:
        return self._substeps

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def velocity_implicit_output(self) -> bool:
        return self._implicit_output

    def spool_state(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(s, ṡ) from the discrete state (s normalised to the rated opening)."""
        x = context.get_discrete_state(self._state_index).get_value()
        return x[:self._n].copy(), x[self._n:2 * self._n].copy()

    def state_pressures(self, context) -> np.ndarray:
        """[p_a; p_b] (2n) from the discrete state (without the output correction)."""
        return context.get_discrete_state(self._state_index).get_value()[2 * self._n:].copy()

    def set_state(self, context, spool=None, spool_rate=None, pressures=None) -> None:
        """Overwrite parts of the state (tests, initial conditions); sizes checked."""
        n = self._n
        x = context.get_discrete_state(self._state_index).get_value().copy()
        for value, sl, size, name in ((spool, slice(0, n), n, "spool"),
                                      (spool_rate, slice(n, 2 * n), n, "spool_rate"),
                                      (pressures, slice(2 * n, 4 * n), 2 * n, "pressures")):
            if value is None:
                continue
            arr = np.asarray(value, dtype=float).reshape(-1)
            if arr.shape != (size,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be {size} finite values, got shape {arr.shape}")
            x[sl] = arr
        context.SetDiscreteState(self._state_index, x)

    def set_joint_torque(self, context, joint_torque) -> None:
        """Set the chamber pressures so that the joints at rest produce ``joint_torque``
        (n) [N m]: p_a = p_a0 + F/(2 A_a), p_b = p_b0 − F/(2 A_b) around the zero-force
        equilibrium, F = τ / r (e.g. to start a simulation already holding the robot's
        static torques). ValueError if a torque needs pressures outside [p_t, p_s]."""
        p = self._params
        tau = np.asarray(joint_torque, dtype=float).reshape(-1)
        if tau.shape != (self._n,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"joint_torque must be {self._n} finite values, got shape {tau.shape}")
        _, pa0, pb0 = p.zero_force_equilibrium()
        force = tau / p.lever_arm
        pressures = np.concatenate([pa0 + force / (2 * p.area_a), pb0 - force / (2 * p.area_b)])
        lo, hi = self._p_bounds
        if np.any(pressures < lo) or np.any(pressures > hi):
            bad = [j for j, ok in zip(p.joint_names * 2, (pressures >= lo) & (pressures <= hi)) if not ok]
            raise ValueError(f"torques out of the actuators' range for {sorted(set(bad))}")
        self.set_state(context, pressures=pressures)

    def advance(self, state: np.ndarray, valve_command, joint_position, joint_velocity) -> np.ndarray:
        """One period of the discrete update on a state vector [s; ṡ; p_a; p_b] (4n):
        the function the periodic update applies (public for tests and benchmarks)."""
        state, i_cmd, q, v = self._checked(state, valve_command, joint_position, joint_velocity)
        new = np.empty(4 * self._n)
        self._step.advance(state, i_cmd, q, v, new)
        return new

    def outputs(self, state: np.ndarray, joint_position, joint_velocity) -> np.ndarray:
        """[τ; F; p_a; p_b] (4n) from a state vector and the joint inputs (the outputs'
        computation, public for tests)."""
        state, _, q, v = self._checked(state, np.zeros(self._n), joint_position, joint_velocity)
        out = np.empty(4 * self._n)
        self._step.outputs(state, q, v, out)
        return out

    # --------------------------------------------------------------- internal
    def _checked(self, state, valve_command, joint_position, joint_velocity):
        """The arguments as float arrays; ValueError on wrong sizes or a non-finite joint
        position/velocity (the plant diverged).  A non-finite current is the core's 0 mA."""
        n = self._n
        state = np.ascontiguousarray(state, dtype=float)
        i_cmd = np.ascontiguousarray(valve_command, dtype=float)
        q = np.ascontiguousarray(joint_position, dtype=float)
        v = np.ascontiguousarray(joint_velocity, dtype=float)
        if state.shape != (4 * n,) or i_cmd.shape != (n,) or q.shape != (n,) or v.shape != (n,):
            raise ValueError(f"HydraulicActuator: need a state of {4 * n} and valve_command, "
                             f"joint_position, joint_velocity of {n} entries, got {state.shape}, "
                             f"{i_cmd.shape}, {q.shape}, {v.shape}")
        # (a sum is finite iff every entry is, short of overflow near 1e308)
        if not math.isfinite(q.sum() + v.sum()):
            bad = [name for name, ok in zip(self._params.joint_names, np.isfinite(q) & np.isfinite(v)) if not ok]
            raise ValueError(f"HydraulicActuator: non-finite joint position/velocity for {bad}")
        return state, i_cmd, q, v

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        state, i_cmd, q, v = self._checked(x, self._valve_port.Eval(context), self._position_port.Eval(context),
                                           self._velocity_port.Eval(context))
        self._step.advance(state, i_cmd, q, v,
                           discrete_state.get_mutable_vector(self._state_index).get_mutable_value())

    def _calc_outputs(self, context, cache_value):
        x = context.get_discrete_state(self._state_index).get_value()
        state, _, q, v = self._checked(x, self._zero_current, self._position_port.Eval(context),
                                       self._velocity_port.Eval(context))
        self._step.outputs(state, q, v, cache_value.get_mutable_value())

    def _copy_out(self, context, output, start, stop):
        output.SetFromVector(self._outputs_cache.Eval(context)[start:stop])
