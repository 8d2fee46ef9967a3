"""Fuzzing both decoders (issue 17): 100,000 seeded random and mutated messages each.

Every message goes through the Drake system as the LCM subscriber delivers it (an
LcmRawMessage on the input, one simulator step per message).  Nothing may escape as an
exception, nothing non-finite or out of range may reach the held outputs, and the kinds
whose verdict is known from how they were made (truncated, extended, wrong fingerprint,
empty, NaN/inf, 1e30) must be counted exactly so.  Also over a memq:// bus: garbage on the
status and command channels of a running HardwareStation / robot stand-in.
"""

import time

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from hid_drake.diagrams.hardware import RobotInterface, make_hardware_station
from hid_drake.diagrams.robot_stand_in import make_robot_stand_in
from hid_drake.lcm import (
    DEFAULT_COMMAND_CHANNEL,
    DEFAULT_STATUS_CHANNEL,
    CommandMode,
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
)
from hid_drake.systems.lcm_codec import (
    CommandInfo,
    LcmRawMessage,
    RobotCommandReceiver,
    RobotStatusDecoder,
    StatusInfo,
    StatusLimits,
    Verdict,
    make_status_message,
)
from lcm_fakes import IMU_AT_REST, STANDING_WRENCHES, FirstOrderRobot

NAMES = ("l_hip", "l_knee", "r_hip", "r_knee")
N, C = len(NAMES), 2
DT = 1e-3
RATED = np.array([10.0, 12.0, 8.0, 10.0])
LIMITS = StatusLimits.for_robot(N, position_lower=[-1.0, -2.0, -1.0, -2.0],
                                position_upper=[1.0, 0.0, 1.0, 0.0], velocity_limit=6.0)
COUNT = 100_000
SEED = 17

# kind -> (weight, verdict it must get; None: any)
STATUS_KINDS = {
    "valid": (0.10, None), "random_bytes": (0.10, None), "bit_flips": (0.20, None),
    "truncated": (0.12, Verdict.TRUNCATED), "extended": (0.10, Verdict.UNDECODABLE),
    "wrong_fingerprint": (0.10, Verdict.WRONG_FINGERPRINT), "empty": (0.03, Verdict.TRUNCATED),
    "non_finite": (0.10, Verdict.NON_FINITE), "huge": (0.10, Verdict.OUT_OF_RANGE),
    "wrong_type": (0.05, Verdict.WRONG_FINGERPRINT),
}
# a 1e30 mA command is clamped, not rejected (or out of order after a bit flip raised the
# sequence number: then the watchdog's restart takes a later one)
COMMAND_KINDS = dict(STATUS_KINDS, huge=(0.10, None))
STATUS_ARRAYS = ("joint_position", "joint_velocity", "load_cell_force", "imu_orientation",
                 "imu_angular_velocity", "imu_linear_acceleration", "foot_wrench")


def _valid_status(k: int, rng) -> lcmt_hydraulic_robot_status:
    q = rng.uniform(-0.9, 0.0, N)
    v = rng.uniform(-5, 5, N)
    return make_status_message(NAMES, q, v, rng.uniform(-9e3, 9e3, N), IMU_AT_REST,
                               STANDING_WRENCHES, utime=1000 * k + 3, sequence=k,
                               command_sequence=k - 1)


def _valid_command(k: int, rng) -> lcmt_hydraulic_robot_command:
    msg = lcmt_hydraulic_robot_command()
    msg.utime, msg.sequence, msg.num_joints = 1000 * k + 1, k, N
    msg.controller_id = 5
    msg.valve_current = rng.uniform(-8, 8, N).tolist()
    msg.mode = int(rng.choice([CommandMode.OFF, CommandMode.DAMP, CommandMode.RUN]))
    return msg


def _with_value(msg, value, rng, arrays):
    name = arrays[rng.integers(len(arrays))]
    field = getattr(msg, name)
    if name == "foot_wrench":
        rows = [list(row) for row in field]
        rows[rng.integers(len(rows))][rng.integers(6)] = value
        setattr(msg, name, rows)
    else:
        field = list(field)
        field[rng.integers(len(field))] = value
        setattr(msg, name, field)
    return msg


def _mutated(kind: str, msg, rng, arrays, other_type_bytes: bytes) -> bytes:
    if kind == "non_finite":
        return _with_value(msg, float(rng.choice([np.nan, np.inf, -np.inf])), rng,
                           arrays).encode()
    if kind == "huge":
        return _with_value(msg, float(rng.choice([1e30, -1e30])), rng, arrays).encode()
    data = msg.encode()
    if kind == "valid":
        return data
    if kind == "random_bytes":
        return rng.bytes(int(rng.integers(0, 300)))
    if kind == "bit_flips":
        buffer = bytearray(data)
        for bit in rng.integers(0, 8 * len(buffer), int(rng.integers(1, 9))):
            buffer[bit // 8] ^= 1 << (bit % 8)
        return bytes(buffer)
    if kind == "truncated":
        return data[:int(rng.integers(0, len(data)))]
    if kind == "extended":
        return data + rng.bytes(int(rng.integers(1, 65)))
    if kind == "wrong_fingerprint":
        fingerprint = rng.bytes(8)
        while fingerprint == data[:8]:
            fingerprint = rng.bytes(8)
        return fingerprint + data[8:]
    if kind == "empty":
        return b""
    if kind == "wrong_type":  # a well-formed message of the other type on this channel
        return other_type_bytes
    raise AssertionError(kind)


def _fuzz(system, port_name, kinds, make_valid, arrays, other_type, check, seed):
    """Feeds COUNT messages, calling ``check(context)`` after each; returns (context,
    messages made by kind, expected count by verdict, seconds)."""
    rng = np.random.default_rng(seed)
    names = sorted(kinds)
    weights = np.array([kinds[name][0] for name in names])
    choice = rng.choice(len(names), size=COUNT, p=weights / weights.sum())
    context = system.CreateDefaultContext()
    port = system.GetInputPort(port_name)
    port.FixValue(context, LcmRawMessage())
    simulator = Simulator(system, context)
    simulator.Initialize()
    made = dict.fromkeys(names, 0)
    expected = dict.fromkeys(Verdict, 0)
    start = time.perf_counter()
    for k in range(1, COUNT + 1):
        kind = names[choice[k - 1]]
        made[kind] += 1
        if kinds[kind][1] is not None:
            expected[kinds[kind][1]] += 1
        data = _mutated(kind, make_valid(k, rng), rng, arrays, other_type)
        port.FixValue(context, LcmRawMessage(data, k))
        simulator.AdvanceTo(k * DT)   # must not raise
        check(context)
    return context, made, expected, time.perf_counter() - start


def _report(what, made, counts, seconds):
    print(f"\n{what} fuzz: {COUNT} messages in {seconds:.1f} s; made {made}; verdicts "
          + ", ".join(f"{v.name.lower()} {int(counts[v])}" for v in Verdict))


def _assert_counts(counts, expected, made, kinds):
    """Exact where the verdict is known; the kinds of unknown verdict (valid, random bytes,
    bit flips, 1e30 commands)
    account for the rest (a bit-flipped copy of the message before is skipped, not counted)."""
    unknown = sum(made[kind] for kind, (_, verdict) in kinds.items() if verdict is None)
    for verdict in Verdict:
        assert expected[verdict] <= counts[verdict] <= expected[verdict] + unknown, verdict
    assert COUNT - unknown <= counts.sum() <= COUNT


def test_fuzzing_the_status_decoder_never_raises_and_passes_on_nothing_bad():
    decoder = RobotStatusDecoder(NAMES, C, limits=LIMITS)
    lower, upper = LIMITS.bounds(C, 1e-3)

    def check(context):
        held = context.get_discrete_state(0).value()
        assert np.isfinite(held).all() and (held >= lower).all() and (held <= upper).all()

    other = _valid_command(1, np.random.default_rng(0)).encode()
    context, made, expected, seconds = _fuzz(decoder, "lcm_status", STATUS_KINDS,
                                             _valid_status, STATUS_ARRAYS, other, check, SEED)
    counts = context.get_discrete_state(2).value()
    info = decoder.GetOutputPort("status_info").Eval(context)
    _report("status", made, counts, seconds)
    _assert_counts(counts, expected, made, STATUS_KINDS)
    # the valid ones get through, but for those after a bit flip raised the sequence number
    assert counts[Verdict.ACCEPTED] >= 0.5 * made["valid"]
    assert info[StatusInfo.REJECTED] + info[StatusInfo.ACCEPTED] == counts.sum()
    for name in ("joint_position", "joint_velocity", "load_cell_force", "imu", "foot_wrenches"):
        assert np.isfinite(decoder.GetOutputPort(name).Eval(context)).all()
    assert seconds < 60.0


def test_fuzzing_the_command_receiver_never_raises_and_never_exceeds_the_rated_current():
    receiver = RobotCommandReceiver(N, command_timeout=0.02, rated_current=RATED)
    valve = receiver.GetOutputPort("valve_command")

    def check(context):
        currents = valve.Eval(context)
        assert np.isfinite(currents).all() and (np.abs(currents) <= RATED).all()

    other = _valid_status(1, np.random.default_rng(0)).encode()
    context, made, expected, seconds = _fuzz(receiver, "lcm_command", COMMAND_KINDS,
                                             _valid_command, ("valve_current",), other, check,
                                             SEED + 1)
    counts = context.get_discrete_state(2).value()
    info = receiver.GetOutputPort("command_info").Eval(context)
    _report("command", made, counts, seconds)
    _assert_counts(counts, expected, made, COMMAND_KINDS)
    assert counts[Verdict.OUT_OF_RANGE] == 0            # commands are clamped, never rejected
    assert info[CommandInfo.CLAMPED] >= 0.5 * made["huge"]
    assert info[CommandInfo.REJECTED] + info[CommandInfo.ACCEPTED] == counts.sum()
    assert seconds < 60.0


# ------------------------------------------------------------ over a memq:// bus

ROBOT = RobotInterface("fake", NAMES, ("left", "right"), np.full(N, 6.0), RATED,
                       np.full(N, -1.0), np.full(N, 1.0))  # URDF-like limits [rad]
# (bytes, the verdict a status decoder must give them)
GARBAGE_VERDICTS = [
    (b"", Verdict.TRUNCATED), (b"\x00", Verdict.TRUNCATED), (b"\xff" * 7, Verdict.TRUNCATED),
    (b"garbage that is not an lcm message", Verdict.WRONG_FINGERPRINT),
    (_valid_status(3, np.random.default_rng(1)).encode()[:40], Verdict.TRUNCATED),
    (_valid_status(4, np.random.default_rng(1)).encode() + b"\x01\x02", Verdict.UNDECODABLE),
    (_valid_command(5, np.random.default_rng(1)).encode(), Verdict.WRONG_FINGERPRINT)]
GARBAGE = [data for data, _ in GARBAGE_VERDICTS]


def _status_bytes(sequence, **overrides):
    msg = make_status_message(NAMES, np.full(N, -0.1), np.zeros(N), np.zeros(N), IMU_AT_REST,
                              STANDING_WRENCHES, utime=1000 * sequence, sequence=sequence)
    for name, value in overrides.items():
        setattr(msg, name, value)
    return msg.encode()


def test_garbage_on_the_status_channel_is_counted_and_the_station_keeps_running():
    lcm = DrakeLcm("memq://fuzz_station")
    builder = DiagramBuilder()
    station = builder.AddSystem(make_hardware_station(ROBOT, lcm=lcm))
    source = builder.AddSystem(ConstantVectorSource(np.full(N, 1.0)))
    builder.Connect(source.get_output_port(), station.GetInputPort("valve_command"))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    simulator.Initialize()
    expected = dict.fromkeys(Verdict, 0)
    for step in range(40):
        if step % 2 == 0:
            lcm.Publish(DEFAULT_STATUS_CHANNEL, _status_bytes(step + 1))
            expected[Verdict.ACCEPTED] += 1
        else:
            data, verdict = GARBAGE_VERDICTS[(step // 2) % len(GARBAGE_VERDICTS)]
            lcm.Publish(DEFAULT_STATUS_CHANNEL, data)
            expected[verdict] += 1
        simulator.AdvanceTo((step + 1) * DT)   # a raise here was issue 17's first bullet
    info = station.GetOutputPort("status_info").Eval(station.GetMyContextFromRoot(context))
    for verdict, count in expected.items():
        assert info[StatusInfo[verdict.name]] == count, verdict
    assert info[StatusInfo.MALFORMED] == 20 and info[StatusInfo.REJECTED] == 20


def test_the_start_up_wait_skips_truncated_and_out_of_range_statuses():
    station = make_hardware_station(ROBOT, lcm="memq://fuzz_wait")
    for data in GARBAGE + [_status_bytes(2, joint_velocity=[1e30] * N),
                           _status_bytes(3, joint_position=[5.0] * N)]:
        station.lcm.Publish(DEFAULT_STATUS_CHANNEL, data)
    station.lcm.Publish(DEFAULT_STATUS_CHANNEL, _status_bytes(9))
    first = station.wait_for_first_status(timeout=1.0)
    assert first.sequence == 9


def test_garbage_and_1e30_commands_never_reach_the_robots_valves():
    lcm = DrakeLcm("memq://fuzz_robot")
    builder = DiagramBuilder()
    stand_in = builder.AddSystem(make_robot_stand_in(FirstOrderRobot(), NAMES, lcm=lcm,
                                                     rated_current=RATED))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    simulator.Initialize()
    applied = []
    for step in range(30):
        command = _valid_command(step + 1, np.random.default_rng(step))
        command.mode = int(CommandMode.RUN)
        if step % 3 == 1:
            command.valve_current = [1e30, -1e30, 5.0, -1e30]
        lcm.Publish(DEFAULT_COMMAND_CHANNEL, command.encode())
        lcm.Publish(DEFAULT_COMMAND_CHANNEL + "_unused", b"")  # other channels: not heard
        if step % 3 == 2:
            lcm.Publish(DEFAULT_COMMAND_CHANNEL, GARBAGE[step % len(GARBAGE)])
        simulator.AdvanceTo((step + 1) * DT)
        applied.append(stand_in.GetOutputPort("applied_valve_command").Eval(
            stand_in.GetMyContextFromRoot(context)).copy())
    applied = np.array(applied)
    assert np.isfinite(applied).all() and (np.abs(applied) <= RATED).all()
    info = stand_in.GetOutputPort("command_info").Eval(stand_in.GetMyContextFromRoot(context))
    # on steps 1, 4, ...: the clamped 1e30 command was applied as +-rated
    np.testing.assert_array_equal(applied[1], [RATED[0], -RATED[1], 5.0, -RATED[3]])
    assert info[CommandInfo.CLAMPED] == 10
    # a garbage message published after the command of the same step replaces it (Drake
    # keeps the latest message only): 10 steps deliver garbage instead of a command; one of
    # them (step 20) is GARBAGE[6], a well-formed command with the old sequence number 5
    assert info[CommandInfo.ACCEPTED] == 20
    assert info[CommandInfo.MALFORMED] == 9 and info[CommandInfo.OUT_OF_ORDER] == 1
