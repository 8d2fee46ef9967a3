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
for moderate commands; one update of the 14 Sarcos joints costs ~80 µs of CPU
(tests/test_hydraulic_actuator.py).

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

# No "from __future__ import annotations": yaml_load_typed reads the dataclass
# field types, which must then be real types, not strings.
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
from pydrake.common.value import Value
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import DiscreteTimeApproximation
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer
from pydrake.systems.primitives import LinearSystem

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

_LPM = 1e-3 / 60.0   # 1 L/min in m^3/s


# ----------------------------------------------------------------- configuration
# Loaded with pydrake.common.yaml.yaml_load_typed; every key is required in the
# YAML (the defaults only let the loader construct the objects).

@dataclass
class HydraulicSupply:
    """The hydraulic power unit, shared by all joints.

    supply_pressure [Pa], tank_pressure [Pa] (gauge, return line),
    bulk_modulus [Pa] (effective, oil + hoses + seals).
    """
    supply_pressure: float = math.nan
    tank_pressure: float = math.nan
    bulk_modulus: float = math.nan


@dataclass
class ServoValve:
    """A flow-control servo valve.

    rated_current_ma [mA]: current for rated flow (also the saturation).
    rated_flow_lpm [L/min] at rated_pressure_drop [Pa] (total across the valve,
      i.e. both metering lands, no load).
    bandwidth [Hz], damping_ratio: the spool's second-order model.
    null_leakage_lpm [L/min]: internal leakage at null with blocked control ports
      at this config's supply pressure (laminar, across the metering lands).
    transition_pressure [Pa]: δ of the orifice law's regularisation near Δp = 0.
    """
    rated_current_ma: float = math.nan
    rated_flow_lpm: float = math.nan
    rated_pressure_drop: float = math.nan
    bandwidth: float = math.nan
    damping_ratio: float = math.nan
    null_leakage_lpm: float = math.nan
    transition_pressure: float = math.nan


@dataclass
class Cylinder:
    """A linear hydraulic cylinder.

    bore_diameter, rod_diameter [m]; double_rod: a rod through both end caps
    (equal areas A_a = A_b = π/4 (D² − d²)); otherwise A_a = π/4 D² (cap side)
    and A_b = π/4 (D² − d²). dead_volume [m³] per chamber at its end of stroke
    (valve ports, manifold, piping). end_clearance [m]: piston travel left at
    each end when the joint is at a position limit. viscous_friction [N s/m],
    coulomb_friction [N], coulomb_velocity [m/s] (tanh smoothing width),
    leakage [m³/(s Pa)] across the piston.
    """
    bore_diameter: float = math.nan
    rod_diameter: float = math.nan
    double_rod: bool = True
    dead_volume: float = math.nan
    end_clearance: float = math.nan
    viscous_friction: float = math.nan
    coulomb_friction: float = math.nan
    coulomb_velocity: float = math.nan
    leakage: float = math.nan


@dataclass
class TorqueLoopGains:
    """Gains of Eq. (15), v = PID(F_des, F) + K ẋ_piston + d (JointTorqueController).

    kp [mA/N], ki [mA/(N s)], kd [mA s/N], derivative_cutoff [Hz] (first-order
    filter of the derivative), velocity_gain K [mA/(m/s)], bias d [mA],
    velocity_filter_time_constant [s]: the first-order low-pass of the loop's own
    encoder difference quotient that gives ẋ_piston (0: the raw quotient).
    """
    kp: float = math.nan
    ki: float = math.nan
    kd: float = math.nan
    derivative_cutoff: float = math.nan
    velocity_gain: float = math.nan
    bias: float = math.nan
    velocity_filter_time_constant: float = math.nan


@dataclass
class JointHydraulics:
    """One joint: its lever arm [m] and the names of its valve, cylinder and gains."""
    lever_arm: float = math.nan
    valve: str = ""
    cylinder: str = ""
    torque_loop: str = ""


@dataclass
class HydraulicsConfig:
    """``models/<robot>_hydraulics.yaml``: the hydraulics of every actuated joint."""
    robot: str = ""
    supply: HydraulicSupply = field(default_factory=HydraulicSupply)
    valves: dict[str, ServoValve] = field(default_factory=dict)
    cylinders: dict[str, Cylinder] = field(default_factory=dict)
    torque_loops: dict[str, TorqueLoopGains] = field(default_factory=dict)
    joints: dict[str, JointHydraulics] = field(default_factory=dict)

    def validate(self) -> None:
        """ValueError naming the first bad number or dangling name."""
        s = self.supply
        for name in ("supply_pressure", "bulk_modulus"):
            _positive(getattr(s, name), f"supply.{name}")
        _finite(s.tank_pressure, "supply.tank_pressure")
        if not s.tank_pressure >= 0 or not s.tank_pressure < s.supply_pressure:
            raise ValueError(f"supply: need 0 <= tank_pressure ({s.tank_pressure}) < "
                             f"supply_pressure ({s.supply_pressure})")
        for vname, v in self.valves.items():
            where = f"valves.{vname}"
            for f in ("rated_current_ma", "rated_flow_lpm", "rated_pressure_drop", "bandwidth",
                      "damping_ratio", "transition_pressure"):
                _positive(getattr(v, f), f"{where}.{f}")
            _nonnegative(v.null_leakage_lpm, f"{where}.null_leakage_lpm")
        for cname, c in self.cylinders.items():
            where = f"cylinders.{cname}"
            for f in ("bore_diameter", "dead_volume", "coulomb_velocity"):
                _positive(getattr(c, f), f"{where}.{f}")
            for f in ("rod_diameter", "end_clearance", "viscous_friction", "coulomb_friction",
                      "leakage"):
                _nonnegative(getattr(c, f), f"{where}.{f}")
            if not c.rod_diameter < c.bore_diameter:
                raise ValueError(f"{where}: rod_diameter ({c.rod_diameter}) must be smaller than "
                                 f"bore_diameter ({c.bore_diameter})")
        for gname, g in self.torque_loops.items():
            where = f"torque_loops.{gname}"
            for f in ("kp", "ki", "kd", "velocity_gain", "velocity_filter_time_constant"):
                _nonnegative(getattr(g, f), f"{where}.{f}")
            _positive(g.derivative_cutoff, f"{where}.derivative_cutoff")
            _finite(g.bias, f"{where}.bias")
        if not self.joints:
            raise ValueError("hydraulics config has no joints")
        for jname, j in self.joints.items():
            where = f"joints.{jname}"
            _positive(j.lever_arm, f"{where}.lever_arm")
            for key, table in (("valve", self.valves), ("cylinder", self.cylinders),
                               ("torque_loop", self.torque_loops)):
                ref = getattr(j, key)
                if ref not in table:
                    raise ValueError(f"{where}.{key}: unknown name {ref!r}; known: {sorted(table)}")


def _finite(value, where):
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where} must be a finite number, got {value!r}")


def _positive(value, where):
    _finite(value, where)
    if not value > 0:
        raise ValueError(f"{where} must be > 0, got {value!r}")


def _nonnegative(value, where):
    _finite(value, where)
    if not value >= 0:
        raise ValueError(f"{where} must be >= 0, got {value!r}")


def hydraulics_file(robot: str) -> Path:
    """``models/<robot>_hydraulics.yaml`` of a shipped robot."""
    from hid_drake.resources import models_dir
    return models_dir() / f"{robot}_hydraulics.yaml"


def load_hydraulics_config(name_or_path: str) -> HydraulicsConfig:
    """The hydraulics of a shipped robot (by name) or from a YAML file (validated).

    Unknown or missing keys are errors (``yaml_load_typed``), bad numbers and
    dangling valve/cylinder/gain names raise ValueError.
    """
    path = Path(str(name_or_path))
    if path.suffix not in (".yaml", ".yml"):
        path = hydraulics_file(str(name_or_path))
    if not path.is_file():
        raise ValueError(f"hydraulics file '{path}' does not exist")
    try:
        config = yaml_load_typed(schema=HydraulicsConfig, filename=str(path),
                                 allow_schema_with_no_yaml=False)
    except RuntimeError as e:
        raise ValueError(f"{path}: {e}") from None
    config.validate()
    return config


# ----------------------------------------------------------- per-joint arrays

@dataclass(frozen=True)
class HydraulicJointParameters:
    """The hydraulics of n joints as arrays (actuator order), derived from a config.

    Lengths m, areas m², volumes m³, pressures Pa, currents mA, time s.
    ``flow_coefficient`` K_v [m³/(s √Pa)] per unit spool opening;
    ``piston_offset`` x_p0 and ``stroke`` L place the joint range
    [q_lower, q_upper] in the stroke with ``end_clearance`` at each end.
    """
    joint_names: tuple[str, ...]
    lever_arm: np.ndarray
    area_a: np.ndarray
    area_b: np.ndarray
    stroke: np.ndarray
    piston_offset: np.ndarray
    dead_volume: np.ndarray
    viscous_friction: np.ndarray
    coulomb_friction: np.ndarray
    coulomb_velocity: np.ndarray
    leakage: np.ndarray
    rated_current: np.ndarray
    flow_coefficient: np.ndarray
    null_leakage: np.ndarray         # G [m³/(s Pa)] per metering land
    transition_pressure: np.ndarray
    spool_natural_frequency: np.ndarray   # rad/s
    spool_damping_ratio: np.ndarray
    supply_pressure: float
    tank_pressure: float
    bulk_modulus: float
    gains: tuple[TorqueLoopGains, ...]

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def piston_position(self, q) -> np.ndarray:
        """x_p = x_p0 + r q [m] (not clipped)."""
        return self.piston_offset + self.lever_arm * np.asarray(q, dtype=float)

    def chamber_volumes(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(V_a, V_b) [m³] at joint positions q (piston clipped to the stroke)."""
        x = np.clip(self.piston_position(q), 0.0, self.stroke)
        return self.dead_volume + self.area_a * x, self.dead_volume + self.area_b * (self.stroke - x)

    def hydraulic_stiffness(self, q) -> np.ndarray:
        """Joint-side stiffness of the oil columns, k = r² β (A_a²/V_a + A_b²/V_b) [N m/rad]."""
        va, vb = self.chamber_volumes(q)
        return self.lever_arm ** 2 * self.bulk_modulus * (self.area_a ** 2 / va + self.area_b ** 2 / vb)

    def stall_torque(self) -> tuple[np.ndarray, np.ndarray]:
        """(extending, retracting) torque magnitudes [N m] with one chamber at supply
        and the other at tank, at rest (friction is zero at zero velocity)."""
        dp_a = self.supply_pressure * self.area_a - self.tank_pressure * self.area_b
        dp_b = self.supply_pressure * self.area_b - self.tank_pressure * self.area_a
        return self.lever_arm * dp_a, self.lever_arm * dp_b

    def no_load_speed(self) -> np.ndarray:
        """Joint speed [rad/s] at rated current with no load (each metering land drops
        half the supply-to-tank pressure; pure square-root law), slower direction."""
        q_flow = self.flow_coefficient * np.sqrt(0.5 * (self.supply_pressure - self.tank_pressure))
        return q_flow / (np.maximum(self.area_a, self.area_b) * self.lever_arm)

    def zero_force_equilibrium(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(spool s₀, p_a, p_b) at rest with zero pressure force: both chamber flows
        vanish (pure square-root law; the regularisation changes it by ~(δ/Δp)²)
        and p_a A_a = p_b A_b. For equal areas s₀ = 0, p_a = p_b = (p_s + p_t)/2.

        For s ≥ 0 (P→A and B→T open) both balances K_v s √(p_s − p_a) =
        G (2 p_a − p_s − p_t) and K_v s √(p_b − p_t) = G (p_s + p_t − 2 p_b) are
        solved by one y: p_a = p_s − y², p_b = p_t + y², K_v s y = G (p_s − p_t − 2 y²);
        zero force gives y² = (p_s A_a − p_t A_b)/(A_a + A_b). For s ≤ 0 the roles
        of the chambers swap (y² = (p_s A_b − p_t A_a)/(A_a + A_b)).
        """
        ps, pt = self.supply_pressure, self.tank_pressure
        aa, ab = self.area_a, self.area_b
        extend = aa >= ab    # A_a >= A_b needs s0 <= 0 (a opens to tank), and vice versa
        y_sq = np.where(extend, (ps * ab - pt * aa), (ps * aa - pt * ab)) / (aa + ab)
        magnitude = self.null_leakage * (ps - pt - 2.0 * y_sq) / (self.flow_coefficient * np.sqrt(y_sq))
        s0 = np.where(extend, -magnitude, magnitude)
        pa = np.where(extend, pt + y_sq, ps - y_sq)
        pb = np.where(extend, ps - y_sq, pt + y_sq)
        return s0, pa, pb


def joint_parameters(config: HydraulicsConfig, joint_names: Sequence[str],
                     position_lower: Sequence[float], position_upper: Sequence[float]
                     ) -> HydraulicJointParameters:
    """Per-joint arrays for ``joint_names`` (actuator order) with their position limits [rad].

    ValueError if a joint has no entry in the config or non-finite limits.
    """
    config.validate()
    names = tuple(str(j) for j in joint_names)
    lower = np.asarray(position_lower, dtype=float).reshape(-1)
    upper = np.asarray(position_upper, dtype=float).reshape(-1)
    if lower.shape != (len(names),) or upper.shape != (len(names),):
        raise ValueError(f"need {len(names)} lower and upper position limits, got "
                         f"{lower.shape} and {upper.shape}")
    missing = [j for j in names if j not in config.joints]
    if missing:
        raise ValueError(f"hydraulics config for {config.robot!r} has no entry for joints {missing}")
    bad = [j for j, lo, hi in zip(names, lower, upper)
           if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi)]
    if bad:
        raise ValueError(f"joints {bad} need finite position limits lower < upper (the piston "
                         f"stroke is sized from them)")
    entries = [config.joints[j] for j in names]
    valves = [config.valves[e.valve] for e in entries]
    cylinders = [config.cylinders[e.cylinder] for e in entries]

    def arr(values):
        a = np.array(values, dtype=float)
        a.setflags(write=False)
        return a

    r = arr([e.lever_arm for e in entries])
    bore = np.array([c.bore_diameter ** 2 for c in cylinders]) * math.pi / 4
    annulus = np.array([c.bore_diameter ** 2 - c.rod_diameter ** 2 for c in cylinders]) * math.pi / 4
    double_rod = np.array([c.double_rod for c in cylinders])
    area_a = arr(np.where(double_rod, annulus, bore))
    area_b = arr(annulus)
    clearance = np.array([c.end_clearance for c in cylinders])
    stroke = arr(r * (upper - lower) + 2 * clearance)
    offset = arr(clearance - r * lower)
    supply_drop = config.supply.supply_pressure - config.supply.tank_pressure
    null_leakage = arr([v.null_leakage_lpm * _LPM / supply_drop for v in valves])
    k_v = arr([v.rated_flow_lpm * _LPM / math.sqrt(0.5 * v.rated_pressure_drop) for v in valves])
    params = HydraulicJointParameters(
        joint_names=names, lever_arm=r, area_a=area_a, area_b=area_b, stroke=stroke,
        piston_offset=offset, dead_volume=arr([c.dead_volume for c in cylinders]),
        viscous_friction=arr([c.viscous_friction for c in cylinders]),
        coulomb_friction=arr([c.coulomb_friction for c in cylinders]),
        coulomb_velocity=arr([c.coulomb_velocity for c in cylinders]),
        leakage=arr([c.leakage for c in cylinders]),
        rated_current=arr([v.rated_current_ma for v in valves]),
        flow_coefficient=k_v, null_leakage=null_leakage,
        transition_pressure=arr([v.transition_pressure for v in valves]),
        spool_natural_frequency=arr([2 * math.pi * v.bandwidth for v in valves]),
        spool_damping_ratio=arr([v.damping_ratio for v in valves]),
        supply_pressure=float(config.supply.supply_pressure),
        tank_pressure=float(config.supply.tank_pressure),
        bulk_modulus=float(config.supply.bulk_modulus),
        gains=tuple(config.torque_loops[e.torque_loop] for e in entries))
    return params


def actuated_joints(plant, model_instance=None):
    """(joint names, lower limits, upper limits) in actuator order
    (``plant.GetJointActuatorIndices()``, optionally of one model instance)."""
    if model_instance is None:
        indices = plant.GetJointActuatorIndices()
    else:
        indices = plant.GetJointActuatorIndices(model_instance)
    joints = [plant.get_joint_actuator(i).joint() for i in indices]
    for j in joints:
        if j.num_positions() != 1:
            raise ValueError(f"joint {j.name()!r} has {j.num_positions()} positions; the hydraulic "
                             f"model needs single-DoF joints")
    names = [j.name() for j in joints]
    lower = [j.position_lower_limits()[0] for j in joints]
    upper = [j.position_upper_limits()[0] for j in joints]
    return names, np.array(lower), np.array(upper)


# ----------------------------------------------------------------- the system

def _regularised_sqrt(dp, delta_sq):
    """(g, g') with g(Δp) = Δp (Δp² + δ²)^(−1/4), g' = (Δp²/2 + δ²)(Δp² + δ²)^(−5/4)."""
    dp_sq = dp * dp
    w = dp_sq + delta_sq
    root = w ** -0.25
    return dp * root, (0.5 * dp_sq + delta_sq) * root / w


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
        self._spool_mid = spool_mid
        self._spool_end = spool_end

        # Chamber arrays, stacked [a (n); b (n)].
        self._area = np.concatenate([p.area_a, p.area_b])
        self._displacement_sign = np.concatenate([-np.ones(n), np.ones(n)])
        self._k_v = np.concatenate([p.flow_coefficient, p.flow_coefficient])
        self._delta_sq = np.concatenate([p.transition_pressure, p.transition_pressure])[None, :] ** 2
        self._leakage = np.concatenate([p.leakage, p.leakage])
        self._dead_volume = np.concatenate([p.dead_volume, p.dead_volume])
        # swept volumes [A_a x_p; A_b (L − x_p)] = volume_sign * [x_p; x_p] + volume_offset
        self._volume_sign = np.concatenate([p.area_a, -p.area_b])
        self._volume_offset = np.concatenate([np.zeros(n), p.area_b * p.stroke])
        self._null_leakage = np.concatenate([p.null_leakage, p.null_leakage])
        self._p_bounds = (p.tank_pressure, p.supply_pressure)
        self._inverse_rated_current = 1.0 / p.rated_current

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
        n, N, p = self._n, self._substeps, self._params
        state = np.asarray(state, dtype=float)
        i_cmd = np.asarray(valve_command, dtype=float)
        q = np.asarray(joint_position, dtype=float)
        v = np.asarray(joint_velocity, dtype=float)
        if state.shape != (4 * n,) or i_cmd.shape != (n,) or q.shape != (n,) or v.shape != (n,):
            raise ValueError(f"HydraulicActuator: need a state of {4 * n} and valve_command, "
                             f"joint_position, joint_velocity of {n} entries, got {state.shape}, "
                             f"{i_cmd.shape}, {q.shape}, {v.shape}")
        # (a sum is finite iff every entry is, short of overflow near 1e308)
        if not math.isfinite(q.sum() + v.sum()):
            bad = [name for name, ok in zip(p.joint_names, np.isfinite(q) & np.isfinite(v)) if not ok]
            raise ValueError(f"HydraulicActuator: non-finite joint position/velocity for {bad}")
        if not math.isfinite(i_cmd.sum()):
            i_cmd = np.where(np.isfinite(i_cmd), i_cmd, 0.0)
        u = np.minimum(np.maximum(i_cmd * self._inverse_rated_current, -1.0), 1.0)
        s, s_dot = state[:n], state[n:2 * n]
        c0, c1, c2 = self._spool_mid
        s_mid = c0 * s + c1 * s_dot + c2 * u                              # (N, n)
        # Orifice openings [a; b] per sub-step, times K_v: chamber a opens to
        # supply (and b to tank) for s > 0, and the other way round.
        sigma_s = np.concatenate([s_mid, -s_mid], axis=1)                 # (N, 2n)
        open_in = self._k_v * np.maximum(sigma_s, 0.0)
        open_out = self._k_v * np.maximum(-sigma_s, 0.0)

        pr = state[2 * n:]
        h = self._period / N
        h_gain = h * self._compressibility_gain(q)                         # h β / V
        x_dot = p.lever_arm * v
        # Flows that are constant over the period: the piston displacement
        # (x_p, ẋ_p held) and the slow cross-piston leakage (explicit, at the start);
        # the null leakage G (p_s − p) − G (p − p_t) is linear in p: exact in the step.
        leak_flow = self._leakage * (pr - np.concatenate([pr[n:], pr[:n]]))
        constant_flow = (self._displacement_sign * self._area * np.concatenate([x_dot, x_dot])
                         - leak_flow + self._null_leakage * (p.supply_pressure + p.tank_pressure))
        two_g = 2.0 * self._null_leakage
        jacobian_constant = two_g + 1e-30    # > 0: keeps h J < 0 (φ(0) = 1 limit)
        delta_sq = self._delta_sq
        lo, hi = self._p_bounds
        dp = np.empty((2, 2 * n))              # [p_s − p; p − p_t] across the in/out orifices
        for k in range(N):
            np.subtract(hi, pr, out=dp[0])
            np.subtract(pr, lo, out=dp[1])
            g, dg = _regularised_sqrt(dp, delta_sq)
            flow = open_in[k] * g[0] - open_out[k] * g[1] - two_g * pr + constant_flow
            hj = -h_gain * (open_in[k] * dg[0] + open_out[k] * dg[1] + jacobian_constant)
            pr = np.minimum(np.maximum(pr + (np.expm1(hj) / hj) * (h_gain * flow), lo), hi)
        c0, c1, c2 = self._spool_end
        spool = c0 * s + c1 * s_dot + c2 * u                              # (2, n)
        return np.concatenate([spool.ravel(), pr])

    def outputs(self, state: np.ndarray, joint_position, joint_velocity) -> np.ndarray:
        """[τ; F; p_a; p_b] (4n) from a state vector and the joint inputs (the outputs'
        computation, public for tests)."""
        n, p = self._n, self._params
        q = np.asarray(joint_position, dtype=float)
        v = np.asarray(joint_velocity, dtype=float)
        pr = np.asarray(state, dtype=float)[2 * n:]
        x_dot = p.lever_arm * v
        if self._implicit_output:
            compression = (self._period * self._compressibility_gain(q)) * self._displacement_sign * \
                self._area * np.concatenate([x_dot, x_dot])
            pr = np.clip(pr + compression, *self._p_bounds)
        friction = p.viscous_friction * x_dot + p.coulomb_friction * np.tanh(x_dot / p.coulomb_velocity)
        force = pr[:n] * p.area_a - pr[n:] * p.area_b - friction
        return np.concatenate([p.lever_arm * force, force, pr])

    # --------------------------------------------------------------- internal
    def _compressibility_gain(self, q) -> np.ndarray:
        """β / V of the chambers [a; b] (2n) at joint positions q (piston clipped to its stroke)."""
        p = self._params
        x_p = np.minimum(np.maximum(p.piston_offset + p.lever_arm * q, 0.0), p.stroke)
        return p.bulk_modulus / (self._dead_volume + self._volume_sign * np.concatenate([x_p, x_p])
                                 + self._volume_offset)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        new = self.advance(x, self._valve_port.Eval(context), self._position_port.Eval(context),
                           self._velocity_port.Eval(context))
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)

    def _calc_outputs(self, context, cache_value):
        x = context.get_discrete_state(self._state_index).get_value()
        cache_value.set_value(self.outputs(x, self._position_port.Eval(context),
                                           self._velocity_port.Eval(context)))

    def _copy_out(self, context, output, start, stop):
        output.SetFromVector(self._outputs_cache.Eval(context)[start:stop])
