"""WallClockDeadline with a scripted clock: gaps, overruns, the histogram, the fault and the
rate-limited warning; and the fault's effect on the supervisor and on the robot's receiver."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from hid_drake.systems.wall_clock_deadline import (
    GAP_BIN_EDGES_MS,
    DeadlineInfo,
    WallClockDeadline,
    WallClockDeadlineConfig,
    deadline_statistics,
)

DT = 1e-3


class _ScriptedClock:
    """Returns the given wall times one per call (the ticks of the test)."""

    def __init__(self, times):
        self.times = list(times)
        self.calls = 0

    def __call__(self):
        value = self.times[self.calls]
        self.calls += 1
        return value


def _run(gaps_ms, **config):
    times = np.concatenate([[100.0], 100.0 + np.cumsum(gaps_ms) * 1e-3])
    clock = _ScriptedClock(times)
    warnings = []
    system = WallClockDeadline(DT, WallClockDeadlineConfig(enabled=True, **config), clock,
                               warnings.append)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    infos = []
    for k in range(len(times)):
        simulator.AdvanceTo((k + 0.5) * DT)  # past the periodic tick at k ms
        infos.append(system.GetOutputPort("deadline_info").Eval(context).copy())
    assert clock.calls == len(times)
    return system, context, np.array(infos), warnings


def test_overruns_and_the_gap_histogram_match_the_scripted_clock():
    gaps = [0.9, 0.9, 2.5, 0.2, 1.1, 7.0, 1.9, 30.0, 0.9]  # none on a bin edge
    system, context, infos, warnings = _run(gaps, max_gap=1.0, max_consecutive_overruns=100)
    final = infos[-1]
    threshold = 2.0  # ms: overrun_factor 2 x the 1 ms period
    assert final[DeadlineInfo.TICKS] == len(gaps) + 1
    assert final[DeadlineInfo.OVERRUNS] == sum(g > threshold for g in gaps)
    assert final[DeadlineInfo.MAX_GAP] == pytest.approx(0.030)
    assert final[DeadlineInfo.LAST_GAP] == pytest.approx(0.0009)
    counts, _ = np.histogram(gaps, bins=[e if math.isfinite(e) else 1e9
                                         for e in GAP_BIN_EDGES_MS])
    np.testing.assert_array_equal(final[DeadlineInfo.HISTOGRAM:], counts)
    stats = deadline_statistics(final)
    assert stats["overruns"] == 3 and stats["gap_histogram_ms"]["20-50"] == 1
    assert stats["max_gap_ms"] == pytest.approx(30.0)


def test_the_fault_needs_n_consecutive_overruns_or_one_long_gap():
    gaps = [3.0, 3.0, 1.0, 3.0, 3.0, 3.0, 1.0, 1.0, 25.0, 1.0]
    _, _, infos, _ = _run(gaps, max_consecutive_overruns=3, max_gap=0.020)
    fault = infos[1:, DeadlineInfo.FAULT]  # after each gap
    assert fault.tolist() == [0, 0, 0, 0, 0, 1, 0, 0, 1, 0]
    assert infos[-1, DeadlineInfo.FAULTS] == 2


def test_warnings_are_rate_limited_by_wall_time():
    gaps = [5.0] * 400  # 2 s of 5 ms gaps: every tick an overrun
    _, _, infos, warnings = _run(gaps, warn_interval=0.5, max_gap=1.0,
                                 max_consecutive_overruns=10**6)
    assert len(warnings) == 4 and infos[-1, DeadlineInfo.WARNINGS] == 4  # 0, 0.5, 1.0, 1.5 s
    assert warnings[0].startswith("wall clock: tick gap 5.0 ms > 2.0 ms")


def test_the_realtime_rate_scales_the_expected_gap():
    system = WallClockDeadline(DT, WallClockDeadlineConfig(realtime_rate=0.25), lambda: 0.0)
    assert system.overrun_threshold == pytest.approx(2 * DT / 0.25)
    assert system.max_gap == pytest.approx(0.020 / 0.25)


@pytest.mark.parametrize("config", [dict(realtime_rate=0.0), dict(overrun_factor=0.5),
                                    dict(max_consecutive_overruns=0), dict(max_gap=-1.0),
                                    dict(warn_interval=math.nan)])
def test_configuration_errors(config):
    with pytest.raises(ValueError, match="wall-clock deadline"):
        WallClockDeadline(DT, WallClockDeadlineConfig(**config))


def test_a_deadline_fault_damps_the_supervisor_and_puts_the_robot_in_its_safe_state():
    from hid_drake.lcm import CommandMode
    from hid_drake.systems.lcm_codec import CommandInfo, RobotCommandReceiver
    from hid_drake.systems.safety_supervisor import (
        SafetySupervisor,
        SafetySupervisorConfig,
        SupervisorReason,
    )
    from hid_drake.systems.lcm_codec import STATUS_INFO_SIZE, StatusInfo
    n = 2
    supervisor = SafetySupervisor(n, SafetySupervisorConfig(rated_current=[10.0],
                                                            velocity_limit=[5.0]))
    context = supervisor.CreateDefaultContext()
    info = np.zeros(STATUS_INFO_SIZE)
    info[StatusInfo.VALID], info[StatusInfo.SEQUENCE] = 1.0, 1.0
    supervisor.GetInputPort("status_info").FixValue(context, info)
    supervisor.GetInputPort("joint_velocity").FixValue(context, np.zeros(n))
    supervisor.GetInputPort("valve_command").FixValue(context, np.ones(n))
    supervisor.GetInputPort("deadline_fault").FixValue(context, [1.0])
    mode = supervisor.GetOutputPort("mode")
    assert mode.Eval(context)[0] == CommandMode.OFF  # not all clear: no RUN
    supervisor.GetInputPort("deadline_fault").FixValue(context, [0.0])
    simulator = Simulator(supervisor, context)
    simulator.AdvanceTo(DT)
    assert mode.Eval(context)[0] == CommandMode.RUN
    supervisor.GetInputPort("deadline_fault").FixValue(context, [1.0])
    simulator.AdvanceTo(2 * DT)
    transition = supervisor.GetOutputPort("transitions").Eval(context)[-1]
    assert (transition.to_mode, transition.reason) == (CommandMode.DAMP,
                                                       SupervisorReason.DEADLINE)

    receiver = RobotCommandReceiver(n)
    rx_context = receiver.CreateDefaultContext()
    from hid_drake.lcm import lcmt_hydraulic_robot_command
    msg = lcmt_hydraulic_robot_command()
    msg.utime, msg.sequence, msg.controller_id, msg.num_joints = 1, 1, 9, n
    msg.valve_current, msg.mode = [3.0, -3.0], int(CommandMode.RUN)
    receiver.GetInputPort("lcm_command").FixValue(rx_context, msg)
    rx_simulator = Simulator(receiver, rx_context)
    rx_simulator.AdvanceTo(DT)
    valve = receiver.GetOutputPort("valve_command")
    np.testing.assert_array_equal(valve.Eval(rx_context), [3.0, -3.0])
    receiver.GetInputPort("deadline_fault").FixValue(rx_context, [1.0])
    np.testing.assert_array_equal(valve.Eval(rx_context), [0.0, 0.0])
    assert receiver.GetOutputPort("command_info").Eval(rx_context)[CommandInfo.APPLIED_MODE] \
        == CommandMode.OFF
