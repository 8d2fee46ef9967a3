"""Wall-clock deadline of a real-time loop: tick gaps, overruns, a fault past a budget.

The Simulator's time is not the robot's: when a Python diagram cannot hold its rate the
Simulator falls behind the wall clock and every timeout counted in simulator time (the
supervisor's status timeout, the robot's watchdog) stretches with it.  On the paper's
robot the controller runs at 1 kHz (Herzog et al., ICRA 2014, Sect. III-A); a tick that
comes late is a fault of its own.  :class:`WallClockDeadline` measures the gap between
consecutive control ticks against a wall clock (``time.perf_counter`` by default; tests
inject a scripted clock, so the system is deterministic given its clock), counts
overruns, keeps a histogram of the gaps, warns on stderr (at most once per
``warn_interval`` of wall time), and raises ``deadline_fault`` while the budget is
exceeded: ``max_consecutive_overruns`` overruns in a row, or one gap longer than
``max_gap``.  The SafetySupervisor (controller side) damps on it; the
RobotCommandReceiver (robot side) goes to its safe state while it is set.
"""

# no `from __future__ import annotations`: yaml_load_typed needs real type annotations
import math
import sys
import time
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

__all__ = ["WallClockDeadlineConfig", "WallClockDeadline", "DeadlineInfo", "DEADLINE_INFO_SIZE",
           "GAP_BIN_EDGES_MS",
           "deadline_statistics"]

#: Histogram bin edges of the tick gaps [ms] (the last bin is open).
GAP_BIN_EDGES_MS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0, math.inf)
_NUM_BINS = len(GAP_BIN_EDGES_MS) - 1


@dataclass
class WallClockDeadlineConfig:
    """Parameters of :class:`WallClockDeadline` (YAML-loadable).

    enabled                  measure at all (hardware mode; a simulation test leaves it off)
    realtime_rate            > 0: the Simulator's target rate; the expected wall-clock gap
                             between ticks is the control period / realtime_rate
    overrun_factor           >= 1: a gap longer than this x the expected gap is an overrun
    max_consecutive_overruns >= 1: this many overruns in a row is a deadline fault
    max_gap                  [s] > 0: one gap longer than this / realtime_rate (wall clock)
                             is a deadline fault (default 20 ms: the robot's watchdog; at
                             rate 1 a wall-clock gap of 20 ms)
    warn_interval            [s] >= 0: at most one stderr warning per this much wall time
    """

    enabled: bool = False
    realtime_rate: float = 1.0
    overrun_factor: float = 2.0
    max_consecutive_overruns: int = 10
    max_gap: float = 0.020
    warn_interval: float = 1.0

    def validate(self) -> None:
        if not (math.isfinite(self.realtime_rate) and self.realtime_rate > 0):
            raise ValueError(f"wall-clock deadline: realtime_rate must be > 0, "
                             f"got {self.realtime_rate}")
        if not (math.isfinite(self.overrun_factor) and self.overrun_factor >= 1):
            raise ValueError(f"wall-clock deadline: overrun_factor must be >= 1, "
                             f"got {self.overrun_factor}")
        count = self.max_consecutive_overruns
        if int(count) != count or count < 1:
            raise ValueError(f"wall-clock deadline: max_consecutive_overruns must be an "
                             f"integer >= 1, got {count}")
        if not (math.isfinite(self.max_gap) and self.max_gap > 0):
            raise ValueError(f"wall-clock deadline: max_gap must be > 0, got {self.max_gap}")
        if not (math.isfinite(self.warn_interval) and self.warn_interval >= 0):
            raise ValueError(f"wall-clock deadline: warn_interval must be >= 0, "
                             f"got {self.warn_interval}")


class DeadlineInfo(IntEnum):
    """Indices of the ``deadline_info`` output (the first ``HISTOGRAM`` entries) and of the
    state.

    TICKS        ticks measured (the first tick only starts the clock)
    OVERRUNS     gaps longer than overrun_factor x the expected gap
    CONSECUTIVE  overruns in a row now
    LAST_GAP     [s] wall-clock gap before the latest tick (NaN before the second tick)
    MAX_GAP      [s] longest gap so far (0 before the second tick)
    FAULTS       ticks that ended with the fault set
    FAULT        1 while the budget is exceeded
    WARNINGS     warnings printed
    LAST_WALL    [s] wall clock at the latest tick (NaN before the first)
    LAST_WARN    [s] wall clock at the latest warning (NaN: none)
    HISTOGRAM    first of the GAP_BIN_EDGES_MS bins (counts)
    """

    TICKS = 0
    OVERRUNS = 1
    CONSECUTIVE = 2
    LAST_GAP = 3
    MAX_GAP = 4
    FAULTS = 5
    FAULT = 6
    WARNINGS = 7
    LAST_WALL = 8
    LAST_WARN = 9
    HISTOGRAM = 10


DEADLINE_INFO_SIZE = int(DeadlineInfo.HISTOGRAM) + _NUM_BINS


def _stderr_warning(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


class WallClockDeadline(LeafSystem):
    """Measures each control tick against a wall clock (see the module docstring).

    A periodic discrete update at ``period`` [s] (the control period) reads ``clock()``
    once and records the gap since the previous tick; the outputs read the state.

    Output ports:
      - ``deadline_fault`` (1): 1 while the budget is exceeded (consecutive overruns, or the
        latest gap over max_gap), else 0.
      - ``deadline_info`` (``DEADLINE_INFO_SIZE``): see :class:`DeadlineInfo`.

    Constructor: ``period`` [s] > 0, a :class:`WallClockDeadlineConfig`, ``clock`` (a
    callable returning seconds, monotonic), ``warn`` (a callable taking one line; default
    prints it on stderr).  Raises ValueError for a bad period or configuration.
    """

    def __init__(self, period: float, config: WallClockDeadlineConfig,
                 clock=time.perf_counter, warn=_stderr_warning):
        super().__init__()
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"wall-clock deadline: period must be > 0, got {period}")
        config.validate()
        self._period = float(period)
        self._config = config
        self._expected = self._period / config.realtime_rate
        self._threshold = config.overrun_factor * self._expected
        self._max_gap = config.max_gap / config.realtime_rate
        self._clock = clock
        self._warn = warn
        self._edges = np.array(GAP_BIN_EDGES_MS[1:-1]) * 1e-3
        state0 = np.zeros(DEADLINE_INFO_SIZE)
        state0[[DeadlineInfo.LAST_GAP, DeadlineInfo.LAST_WALL, DeadlineInfo.LAST_WARN]] = np.nan
        self._state_index = self.DeclareDiscreteState(state0)
        self.DeclareVectorOutputPort(
            "deadline_fault", 1,
            lambda context, output: output.SetAtIndex(
                0, context.get_discrete_state(self._state_index).value()[DeadlineInfo.FAULT]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "deadline_info", DEADLINE_INFO_SIZE,
            lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._state_index).value()),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._tick)

    @property
    def overrun_threshold(self) -> float:
        """[s] the wall-clock gap above which a tick is an overrun."""
        return self._threshold

    @property
    def max_gap(self) -> float:
        """[s] the wall-clock gap that is a deadline fault by itself."""
        return self._max_gap

    def _tick(self, context, discrete_state):
        D = DeadlineInfo
        state = context.get_discrete_state(self._state_index).value().copy()
        now = float(self._clock())
        last = state[D.LAST_WALL]
        state[D.LAST_WALL] = now
        state[D.TICKS] += 1
        if not np.isnan(last):
            gap = now - last
            state[D.LAST_GAP] = gap
            state[D.MAX_GAP] = max(state[D.MAX_GAP], gap)
            state[D.HISTOGRAM + int(np.searchsorted(self._edges, gap))] += 1  # (a, b]
            overrun = gap > self._threshold
            state[D.OVERRUNS] += overrun
            state[D.CONSECUTIVE] = state[D.CONSECUTIVE] + 1 if overrun else 0.0
            fault = (state[D.CONSECUTIVE] >= self._config.max_consecutive_overruns
                     or gap > self._max_gap)
            state[D.FAULT] = float(fault)
            state[D.FAULTS] += fault
            last_warn = state[D.LAST_WARN]
            if overrun and (np.isnan(last_warn)
                            or now - last_warn >= self._config.warn_interval):
                state[D.LAST_WARN] = now
                state[D.WARNINGS] += 1
                self._warn(f"wall clock: tick gap {gap * 1e3:.1f} ms > "
                           f"{self._threshold * 1e3:.1f} ms at t = {context.get_time():.3f} s "
                           f"({int(state[D.OVERRUNS])} overruns in {int(state[D.TICKS]) - 1} "
                           f"gaps{'; deadline fault' if fault else ''})")
        discrete_state.set_value(self._state_index, state)
        return EventStatus.Succeeded()


def deadline_statistics(info) -> dict:
    """JSON-ready statistics from a ``deadline_info`` vector."""
    D = DeadlineInfo
    histogram = {}
    for k in range(_NUM_BINS):
        low, high = GAP_BIN_EDGES_MS[k], GAP_BIN_EDGES_MS[k + 1]
        label = f"{low:g}-{high:g}" if math.isfinite(high) else f">{low:g}"
        histogram[label] = int(info[D.HISTOGRAM + k])
    last_gap = info[D.LAST_GAP]
    return {"ticks": int(info[D.TICKS]), "overruns": int(info[D.OVERRUNS]),
            "fault_ticks": int(info[D.FAULTS]), "warnings": int(info[D.WARNINGS]),
            "max_gap_ms": float(info[D.MAX_GAP]) * 1e3,
            "last_gap_ms": None if np.isnan(last_gap) else float(last_gap) * 1e3,
            "gap_histogram_ms": histogram}
