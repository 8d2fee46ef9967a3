"""A timed stepping plan as the controller's references (the stepping task of Table I).

Each step of the plan has three phases:

1. weight shift (double support, ``weight_shift_duration``): the CoM reference moves
   from the middle of the feet to over the stance foot; in the last
   ``load_transfer_duration`` the swing foot's normal force limit is ramped from
   the robot's weight down to 0, so its load is gone when it lifts off;
2. swing (single support, ``swing_duration``): the foot is released
   (contact_state 0) and follows a swing trajectory to its target: horizontal
   position by a quintic (zero velocity and acceleration at both ends), height
   ``step_height`` · 64 s³ (1 − s)³ (the same) down to ``touchdown_depth`` below
   the foothold, orientation held;
3. settle (double support, ``settle_duration``): the foot is in contact again, its
   normal force limit ramped from 0 back to the weight in ``load_transfer_duration``,
   while the CoM reference moves to the middle of the new footholds.

Everything is a function of time (no state): the same time gives the same
references. Contacts that are not stepping keep contact_state 1 and no limit.

Output ports (contacts in the controller's ``contacts`` order, c of them):
  com_reference (9): desired CoM [position; velocity; acceleration].
  contact_state (c): 1 in contact, 0 swinging.
  swing_foot_reference (18 c): per contact [position (3), roll-pitch-yaw (3),
    spatial velocity (6), spatial acceleration (6)], world frame, [linear;
    angular]; a contact in stance holds its planned foothold, at rest.
  normal_force_limit (c): N; +inf where no ramp is active.
"""

# No "from __future__ import annotations": yaml_load_typed reads the dataclass field
# types of Step and StepTiming (scenario.references.stepping), which must then be real types.
import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer


@dataclass
class Step:
    """One step: ``foot`` (a contact name) moves by (dx, dy) in the world frame (m); its
    orientation is kept (YAML-loadable: ``scenario.references.stepping.steps``)."""
    foot: str = "right_foot"
    dx: float = 0.1
    dy: float = 0.0


@dataclass
class StepTiming:
    """Durations of each step's phases (s), the swing height (m) and where the
    CoM goes in single support: ``com_shift_fraction`` of the way from the middle
    of the feet to the middle of the stance feet (1 = right over it).
    ``touchdown_depth``: the swing ends this far below the foothold (m), so that the
    sole is pressed flat onto the ground when the contact is switched on (a swing
    that ends exactly at the ground touches it with whatever tracking error is left,
    an edge first, and the unloaded foot then bounces and tilts).
    YAML-loadable (``scenario.references.stepping.timing``); a `StepSequencer` keeps its own copy.

    The defaults, measured with humanoid25 on the full chain (hydraulics, sensors,
    estimator; four steps): ``com_shift_fraction`` 0.85 leaves the CoM 13 mm inside
    the stance sole's centre in single support, so the landing foot takes ~7 % of the
    weight as soon as it touches down (with 1.0 it hovered unloaded for ~0.4 s after
    touchdown and drifted 4.5 mm on the ground, and a run fell at the third step); the
    load ramps of ``load_transfer_duration`` 0.1 s (with 0.2 s the four steps slid
    12.9 mm and a sole tilted 11.5°, against 7.3 mm and 3.8° with 0.1 s)."""
    start_time: float = 0.5
    weight_shift_duration: float = 1.2
    swing_duration: float = 0.8
    settle_duration: float = 1.2
    load_transfer_duration: float = 0.1
    step_height: float = 0.04
    com_shift_fraction: float = 0.85
    touchdown_depth: float = 0.0

    def validate(self) -> None:
        for name in ("start_time", "step_height", "touchdown_depth"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"StepTiming.{name} must be >= 0, got {value}")
        for name in ("weight_shift_duration", "swing_duration", "settle_duration",
                     "load_transfer_duration"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"StepTiming.{name} must be > 0, got {value}")
        if self.load_transfer_duration > min(self.weight_shift_duration, self.settle_duration):
            raise ValueError("StepTiming.load_transfer_duration must not exceed the weight shift "
                             "and the settle durations")
        if not (np.isfinite(self.com_shift_fraction) and 0 <= self.com_shift_fraction <= 1):
            raise ValueError(f"StepTiming.com_shift_fraction must be in [0, 1], "
                             f"got {self.com_shift_fraction}")

    @property
    def step_duration(self) -> float:
        return self.weight_shift_duration + self.swing_duration + self.settle_duration


def quintic(s: float) -> tuple[float, float, float]:
    """The rest-to-rest quintic 10 s³ − 15 s⁴ + 6 s⁵ and its first two derivatives in
    s, for s clipped to [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return (s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2,
            60 * s * (1 - s) * (1 - 2 * s))


def bump(s: float) -> tuple[float, float, float]:
    """64 s³ (1 − s)³ (1 at s = 1/2, zero with two derivatives at both ends) and its
    first two derivatives in s; 0 outside [0, 1]."""
    if not 0.0 < s < 1.0:
        return 0.0, 0.0, 0.0
    u = 1.0 - s
    return (64 * s ** 3 * u ** 3, 192 * s * s * u * u * (u - s),
            384 * s * u * (u * u - 3 * s * u + s * s))


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3 - 2 * s)


@dataclass(frozen=True)
class PlannedStep:
    """One step of the plan as the sequencer times it (s) and places it (m, world)."""
    foot: str
    t_shift: float        # weight shift starts
    t_lift: float         # swing starts
    t_touch: float        # touchdown, settle starts
    t_end: float          # settle ends
    start: np.ndarray     # sole position before the step (3,)
    target: np.ndarray    # after (3,)
    com_before: np.ndarray
    com_stance: np.ndarray
    com_after: np.ndarray


class StepSequencer(LeafSystem):
    """A timed stepping plan as references of `HierarchicalInverseDynamicsController`
    (module docstring: phases and ports).

    Args:
        contact_names: the controller's contacts, in its order.
        foot_poses: contact name -> (position (3,), R_WC (3, 3)) of every contact at
            the start (the robot standing).
        initial_com: CoM at the start (3,); its height is held.
        robot_weight: m g (N): the normal force limit ramps between it and 0.
        steps: sequence of `Step`; one foot swings at a time, the others stand.
        timing: `StepTiming` (default: its defaults); the sequencer keeps a copy.

    Raises ValueError for fewer than two contacts, an unknown foot, a non-finite step
    or a bad timing.
    """

    def __init__(self, contact_names, foot_poses: dict, initial_com, robot_weight: float,
                 steps, timing: StepTiming | None = None):
        super().__init__()
        timing = StepTiming() if timing is None else dataclasses.replace(timing)   # its own copy
        timing.validate()
        self._names = tuple(contact_names)
        if len(self._names) < 2:
            raise ValueError("StepSequencer needs at least two contacts")
        missing = [n for n in self._names if n not in foot_poses]
        if missing:
            raise ValueError(f"StepSequencer: no initial pose for contacts {missing}")
        if not (np.isfinite(robot_weight) and robot_weight > 0):
            raise ValueError(f"StepSequencer.robot_weight must be > 0, got {robot_weight}")
        self._timing = timing
        self._weight = float(robot_weight)
        positions = {n: np.asarray(foot_poses[n][0], float).copy() for n in self._names}
        self._rpy = {n: RollPitchYaw(np.asarray(foot_poses[n][1], float)).vector() for n in self._names}
        com = np.asarray(initial_com, float).copy()
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError("StepSequencer.initial_com must be 3 finite values")
        self._initial_com = com
        self._initial_positions = {n: p.copy() for n, p in positions.items()}
        plan, t, com_xy = [], timing.start_time, com[:2].copy()
        for i, step in enumerate(steps):
            if step.foot not in self._names:
                raise ValueError(f"step {i}: unknown foot {step.foot!r} (contacts: {list(self._names)})")
            d = np.array([step.dx, step.dy], dtype=float)
            if not np.all(np.isfinite(d)):
                raise ValueError(f"step {i}: the displacement (dx, dy) must be finite, got {d}")
            stance_middle = np.mean([positions[n] for n in self._names if n != step.foot], axis=0)
            com_stance = com_xy + timing.com_shift_fraction * (stance_middle[:2] - com_xy)
            start = positions[step.foot].copy()
            target = start + np.r_[d, 0.0]
            positions[step.foot] = target
            com_after = np.mean([positions[n] for n in self._names], axis=0)[:2]
            t_lift = t + timing.weight_shift_duration
            t_touch = t_lift + timing.swing_duration
            t_end = t_touch + timing.settle_duration
            plan.append(PlannedStep(step.foot, t, t_lift, t_touch, t_end, start, target,
                                     np.r_[com_xy, com[2]], np.r_[com_stance, com[2]],
                                     np.r_[com_after, com[2]]))
            t, com_xy = t_end, com_after
        self._plan = tuple(plan)
        self._end_time = t
        c = len(self._names)
        # the references of the context's time, evaluated once for all four outputs
        self._references = self.DeclareCacheEntry(
            "references", ValueProducer(
                allocate=lambda: AbstractValue.Make(dict()),
                calc=lambda context, value: value.set_value(self.evaluate(context.get_time()))),
            {self.time_ticket()})
        for name, size in (("com_reference", 9), ("contact_state", c),
                           ("swing_foot_reference", 18 * c), ("normal_force_limit", c)):
            self.DeclareVectorOutputPort(
                name, size, lambda context, output, name=name: output.SetFromVector(
                    self._references.Eval(context)[name]),
                prerequisites_of_calc={self._references.ticket()})

    @property
    def end_time(self) -> float:
        """When the last step has settled (s)."""
        return self._end_time

    @property
    def timing(self) -> StepTiming:
        """A copy of the plan's timing."""
        return dataclasses.replace(self._timing)

    def single_support_intervals(self) -> list[tuple[float, float, str]]:
        """(lift-off, touchdown, swing foot) of every step."""
        return [(p.t_lift, p.t_touch, p.foot) for p in self._plan]

    def planned_steps(self) -> tuple:
        """The `PlannedStep` of every step, in order."""
        return self._plan

    def planned_footholds(self) -> dict:
        """contact name -> its final planned position (3,)."""
        final = {n: p.copy() for n, p in self._initial_positions.items()}
        for p in self._plan:
            final[p.foot] = p.target.copy()
        return final

    def evaluate(self, t: float) -> dict:
        """The references at time t (s): a dict with the four output vectors."""
        names, timing = self._names, self._timing
        c = len(names)
        contact = np.ones(c)
        limits = np.full(c, np.inf)
        feet = {n: (p.copy(), np.zeros(3), np.zeros(3)) for n, p in self._initial_positions.items()}
        com = (self._initial_com.copy(), np.zeros(3), np.zeros(3))
        for p in self._plan:
            if t < p.t_shift:
                break
            i = names.index(p.foot)
            if t < p.t_lift:                                  # weight shift
                com = _interpolate(p.com_before, p.com_stance, t - p.t_shift, timing.weight_shift_duration)
                ramp_start = p.t_lift - timing.load_transfer_duration
                if t >= ramp_start:
                    limits[i] = self._weight * (1.0 - _smoothstep((t - ramp_start) /
                                                                  timing.load_transfer_duration))
                break
            if t < p.t_touch:                                 # swing
                contact[i] = 0.0
                com = (p.com_stance.copy(), np.zeros(3), np.zeros(3))
                feet[p.foot] = _swing(p, t, timing)
                break
            feet[p.foot] = (p.target.copy(), np.zeros(3), np.zeros(3))
            if t < p.t_end:                                   # settle
                com = _interpolate(p.com_stance, p.com_after, t - p.t_touch, timing.settle_duration)
                if t - p.t_touch < timing.load_transfer_duration:
                    limits[i] = self._weight * _smoothstep((t - p.t_touch) / timing.load_transfer_duration)
                break
            com = (p.com_after.copy(), np.zeros(3), np.zeros(3))
        swing = np.zeros(18 * c)
        for i, name in enumerate(names):
            position, velocity, acceleration = feet[name]
            block = swing[18 * i:18 * i + 18]
            block[0:3] = position
            block[3:6] = self._rpy[name]
            block[6:9] = velocity        # linear; the angular parts stay 0 (orientation held)
            block[12:15] = acceleration
        return {"com_reference": np.concatenate(com), "contact_state": contact,
                "swing_foot_reference": swing, "normal_force_limit": limits}


def _interpolate(a, b, elapsed, duration):
    s, ds, dds = quintic(elapsed / duration)
    delta = b - a
    return a + s * delta, ds / duration * delta, dds / duration ** 2 * delta


def _swing(p: PlannedStep, t: float, timing: StepTiming):
    T = timing.swing_duration
    position, velocity, acceleration = _interpolate(p.start, p.target, t - p.t_lift, T)
    h, dh, ddh = bump((t - p.t_lift) / T)
    d, dd, ddd = quintic((t - p.t_lift) / T)
    position[2] += timing.step_height * h - timing.touchdown_depth * d
    velocity[2] += (timing.step_height * dh - timing.touchdown_depth * dd) / T
    acceleration[2] += (timing.step_height * ddh - timing.touchdown_depth * ddd) / T ** 2
    return position, velocity, acceleration
