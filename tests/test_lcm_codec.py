"""RobotStatusDecoder and RobotCommandEncoder: FixValue'd unit tests and memq:// diagrams."""

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from hid_drake.lcm import (
    join_instance_id,
    split_instance_id,
    DEFAULT_COMMAND_CHANNEL,
    DEFAULT_STATUS_CHANNEL,
    CommandMode,
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
)
from hid_drake.systems.lcm_codec import (
    STATUS_INFO_SIZE,
    RobotCommandEncoder,
    RobotStatusDecoder,
    StatusInfo,
    add_command_sender,
    add_status_receiver,
    make_status_message,
)

NAMES = ["l_hip", "l_knee", "r_hip", "r_knee"]
N = len(NAMES)
C = 2
DT = 1e-3
SENSOR_PORTS = ("joint_position", "joint_velocity", "load_cell_force", "imu", "foot_wrenches")


def _measurements(k: int) -> dict:
    """Distinct, physically plausible sensor values for status number k."""
    rng = np.random.default_rng(k)
    angle = 0.1 * k
    quaternion = np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])  # yaw about z
    return {
        "joint_position": rng.uniform(-1, 1, N),
        "joint_velocity": rng.uniform(-2, 2, N),
        "load_cell_force": rng.uniform(-3e3, 3e3, N),
        "imu": np.concatenate([quaternion, rng.normal(size=3), [0.1, -0.2, 9.81]]),
        "foot_wrenches": rng.normal(size=6 * C) * 100,
    }


def _status(k: int, sequence=None, utime=None, **overrides) -> lcmt_hydraulic_robot_status:
    values = _measurements(k)
    msg = make_status_message(NAMES, values["joint_position"], values["joint_velocity"],
                              values["load_cell_force"], values["imu"], values["foot_wrenches"],
                              utime=1000 * k + 7 if utime is None else utime,
                              sequence=k if sequence is None else sequence,
                              command_sequence=max(k - 1, 0))
    for name, value in overrides.items():
        setattr(msg, name, value)
    return msg


def _outputs(system, context) -> dict:
    return {name: system.GetOutputPort(name).Eval(context).copy()
            for name in SENSOR_PORTS + ("status_info",)}


def _assert_sensor_values(values: dict, k: int):
    """The values of status k, bit-exact except the normalised quaternion (to rounding)."""
    expected = _measurements(k)
    for name in SENSOR_PORTS:
        if name == "imu":
            np.testing.assert_allclose(values[name][:4], expected[name][:4], rtol=0, atol=4e-16)
            np.testing.assert_array_equal(values[name][4:], expected[name][4:])
        else:
            np.testing.assert_array_equal(values[name], expected[name], err_msg=name)


class _Decoder:
    """A decoder and its context; `give` puts a message on the input, `step` commits."""

    def __init__(self, **options):
        self.system = RobotStatusDecoder(NAMES, C, **options)
        self.context = self.system.CreateDefaultContext()
        self.port = self.system.GetInputPort("lcm_status")
        self.port.FixValue(self.context, lcmt_hydraulic_robot_status())
        self.simulator = Simulator(self.system, self.context)

    def give(self, msg):
        self.port.FixValue(self.context, msg)

    def step(self):
        self.simulator.AdvanceTo(self.context.get_time() + DT)

    def info(self):
        return self.system.GetOutputPort("status_info").Eval(self.context).copy()

    def outputs(self):
        return _outputs(self.system, self.context)


# --------------------------------------------------------------------------- decoder


def test_ports_are_the_station_outputs():
    decoder = RobotStatusDecoder(NAMES, C)
    sizes = {decoder.get_output_port(i).get_name(): decoder.get_output_port(i).size()
             for i in range(decoder.num_output_ports())}
    assert sizes == {"joint_position": N, "joint_velocity": N, "load_cell_force": N, "imu": 10,
                     "foot_wrenches": 6 * C, "status_info": STATUS_INFO_SIZE, "robot_id": 2}
    assert [decoder.get_input_port(i).get_name() for i in range(decoder.num_input_ports())] \
        == ["lcm_status", "initial_status", "relock"]


def test_before_any_status_placeholders_and_invalid():
    d = _Decoder()
    d.step()
    out, info = d.outputs(), d.info()
    assert info[StatusInfo.VALID] == 0 and info[StatusInfo.AGE] == np.inf
    assert np.isnan(info[StatusInfo.RECEIPT_TIME])
    assert info[StatusInfo.ACCEPTED] == info[StatusInfo.REJECTED] == 0  # default not examined
    np.testing.assert_array_equal(out["imu"], [1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(out["joint_position"], np.zeros(N))


def test_valid_status_is_held_on_the_ports_from_its_examination():
    d = _Decoder()
    d.step()
    d.give(_status(3))
    assert d.info()[StatusInfo.VALID] == 0  # sample and hold: not yet examined
    t_receipt = d.context.get_time()
    d.step()  # examined at the start of the step, at t_receipt
    _assert_sensor_values(d.outputs(), 3)
    info = d.info()
    assert info[StatusInfo.VALID] == 1 and info[StatusInfo.RECEIPT_TIME] == t_receipt
    assert info[StatusInfo.SEQUENCE] == 3 and info[StatusInfo.UTIME] == 3007
    assert info[StatusInfo.COMMAND_SEQUENCE] == 2
    for _ in range(3):  # examined at every step, counted once; the age grows
        d.step()
    info = d.info()
    assert info[StatusInfo.ACCEPTED] == 1 and info[StatusInfo.REJECTED] == 0
    assert info[StatusInfo.RECEIPT_TIME] == t_receipt
    assert info[StatusInfo.AGE] == pytest.approx(4 * DT, abs=1e-12)
    _assert_sensor_values(d.outputs(), 3)


def test_quaternion_is_normalised():
    d = _Decoder()
    msg = _status(5)
    q = np.asarray(msg.imu_orientation)
    msg.imu_orientation = (q * (1 + 4e-4)).tolist()  # within the 1e-3 tolerance
    d.give(msg)
    d.step()
    imu = d.outputs()["imu"]
    np.testing.assert_allclose(imu[:4], q, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(imu[4:], _measurements(5)["imu"][4:])


def _malformed_variants():
    m = _measurements(9)
    nan_q = m["imu"].copy()
    nan_q[2] = np.nan
    yield "too few joints", dict(num_joints=N - 1, joint_name=NAMES[:-1],
                                 joint_position=m["joint_position"][:-1].tolist())
    yield "array shorter than num_joints", dict(joint_velocity=m["joint_velocity"][:-1].tolist())
    yield "joint order swapped", dict(joint_name=[NAMES[1], NAMES[0]] + NAMES[2:])
    yield "unknown joint name", dict(joint_name=NAMES[:-1] + ["r_ankle"])
    yield "one foot missing", dict(num_feet=1, foot_wrench=[m["foot_wrenches"][:6].tolist()])
    yield "wrench row of 5", dict(foot_wrench=[m["foot_wrenches"][:6].tolist(),
                                               m["foot_wrenches"][6:11].tolist()])
    yield "NaN position", dict(joint_position=[np.nan] + m["joint_position"][1:].tolist())
    yield "inf load cell", dict(load_cell_force=m["load_cell_force"][:-1].tolist() + [np.inf])
    yield "NaN quaternion", dict(imu_orientation=nan_q[:4].tolist())
    yield "NaN acceleration", dict(imu_linear_acceleration=[0.0, np.nan, 9.8])
    yield "NaN wrench", dict(foot_wrench=[[np.nan] * 6, m["foot_wrenches"][6:].tolist()])
    yield "quaternion off unit norm", dict(imu_orientation=(1.01 * m["imu"][:4]).tolist())
    yield "zero quaternion", dict(imu_orientation=[0.0, 0.0, 0.0, 0.0])
    yield "non-numeric value", dict(joint_velocity=["fast"] * N)


MALFORMED = list(_malformed_variants())


@pytest.mark.parametrize("label,overrides", MALFORMED, ids=[v[0] for v in MALFORMED])
def test_malformed_status_is_rejected_counted_and_never_passed_on(label, overrides):
    d = _Decoder()
    d.give(_status(4))
    d.step()
    d.give(_status(5, **overrides))
    for _ in range(2):
        d.step()  # counted once, however often it is examined
        out, info = d.outputs(), d.info()
        _assert_sensor_values(out, 4)
        assert info[StatusInfo.MALFORMED] == 1 and info[StatusInfo.REJECTED] == 1
        assert info[StatusInfo.SEQUENCE] == 4 and info[StatusInfo.ACCEPTED] == 1
    d.give(_status(6))
    d.step()
    info = d.info()
    _assert_sensor_values(d.outputs(), 6)
    assert info[StatusInfo.SEQUENCE_GAPS] == 1  # seq 5 never accepted


def test_robot_without_foot_sensors():
    decoder = RobotStatusDecoder(NAMES, 0)
    context = decoder.CreateDefaultContext()
    m = _measurements(2)
    msg = make_status_message(NAMES, m["joint_position"], m["joint_velocity"],
                              m["load_cell_force"], m["imu"], [], utime=5, sequence=1)
    decoder.GetInputPort("lcm_status").FixValue(
        context, lcmt_hydraulic_robot_status.decode(msg.encode()))
    Simulator(decoder, context).AdvanceTo(DT)
    assert decoder.GetOutputPort("foot_wrenches").size() == 0
    assert decoder.GetOutputPort("status_info").Eval(context)[StatusInfo.ACCEPTED] == 1


def test_malformed_first_status_leaves_outputs_invalid():
    d = _Decoder()
    d.give(_status(1, joint_position=[np.nan] * N))
    d.step()
    info = d.info()
    assert info[StatusInfo.VALID] == 0 and info[StatusInfo.MALFORMED] == 1
    np.testing.assert_array_equal(d.outputs()["joint_position"], np.zeros(N))


def test_sequence_zero_is_malformed_but_the_all_zero_default_is_ignored():
    d = _Decoder()
    d.give(_status(2, sequence=0))  # utime != 0: a real message with an invalid sequence
    d.step()
    assert d.info()[StatusInfo.MALFORMED] == 1


def test_out_of_order_duplicates_and_gaps():
    d = _Decoder()
    # (status index, sequence, utime) as they arrive; index = which values the message carries
    arrivals = [(1, 1, None), (2, 2, None), (4, 4, None), (3, 3, None),  # 3 arrives late
                (5, 4, 99999),   # sequence 4 again with another utime: a duplicate
                (7, 7, None)]    # 5, 6 dropped
    held = []
    for k, seq, utime in arrivals:
        d.give(_status(k, sequence=seq, utime=utime))
        d.step()
        held.append(d.info()[StatusInfo.SEQUENCE])
    info = d.info()
    assert held == [1, 2, 4, 4, 4, 7]
    assert info[StatusInfo.OUT_OF_ORDER] == 2 and info[StatusInfo.MALFORMED] == 0
    assert info[StatusInfo.REJECTED] == 2 and info[StatusInfo.ACCEPTED] == 4
    assert info[StatusInfo.SEQUENCE_GAPS] == 1 + 2  # 3 (late) and 5, 6 (dropped)
    _assert_sensor_values(d.outputs(), 7)


def test_same_context_gives_bit_identical_outputs():
    d = _Decoder()
    d.give(_status(2))
    d.step()
    d.give(_status(3, joint_velocity=[np.nan] * N))
    clone = d.context.Clone()
    a, b = d.outputs(), _outputs(d.system, clone)
    for name in a:
        assert a[name].tobytes() == b[name].tobytes()


def test_wrong_input_type_is_a_clear_error():
    d = _Decoder()
    d.give(lcmt_hydraulic_robot_command())
    with pytest.raises(ValueError, match="lcmt_hydraulic_robot_status"):
        d.step()


@pytest.mark.parametrize("kwargs", [dict(joint_names=[], num_contacts=2),
                                    dict(joint_names=["a", "a"], num_contacts=2),
                                    dict(joint_names=["a", 3], num_contacts=2),
                                    dict(joint_names=["a"], num_contacts=-1),
                                    dict(joint_names=["a"], num_contacts=1.5),
                                    dict(joint_names=["a"], num_contacts=1,
                                         quaternion_norm_tolerance=0.0)])
def test_decoder_configuration_errors(kwargs):
    with pytest.raises(ValueError):
        RobotStatusDecoder(**kwargs)


def _initialized_decoder(initial):
    decoder = _Decoder()
    decoder.system.GetInputPort("initial_status").FixValue(decoder.context, initial)
    decoder.simulator.Initialize()
    return decoder


def test_initial_status_is_on_the_outputs_after_initialization():
    decoder = _initialized_decoder(_status(7))
    _assert_sensor_values(decoder.outputs(), 7)
    info = decoder.info()
    assert info[StatusInfo.VALID] == 1 and info[StatusInfo.SEQUENCE] == 7
    assert info[StatusInfo.ACCEPTED] == 1 and info[StatusInfo.RECEIPT_TIME] == 0.0
    # the subscriber's default and the same status arriving again are not examined
    decoder.step()
    decoder.give(_status(7))
    decoder.step()
    assert decoder.info()[StatusInfo.ACCEPTED] == 1 and decoder.info()[StatusInfo.REJECTED] == 0
    decoder.give(_status(8))
    decoder.step()
    _assert_sensor_values(decoder.outputs(), 8)
    assert decoder.info()[StatusInfo.SEQUENCE_GAPS] == 0


def test_malformed_initial_status_is_counted_and_not_used():
    decoder = _initialized_decoder(_status(7, joint_velocity=[np.nan] * N))
    info = decoder.info()
    assert info[StatusInfo.VALID] == 0 and info[StatusInfo.MALFORMED] == 1
    np.testing.assert_array_equal(decoder.outputs()["joint_velocity"], np.zeros(N))


def test_well_formed_judges_a_message_alone():
    decoder = RobotStatusDecoder(NAMES, C)
    assert decoder.well_formed(_status(3))
    assert not decoder.well_formed(_status(3, joint_position=[np.nan] * N))
    assert not decoder.well_formed(_status(3, sequence=0))
    assert not decoder.well_formed("not a message")


# --------------------------------------------------------------- decoder over memq://


def _receiver_diagram(url):
    lcm = DrakeLcm(url)
    builder = DiagramBuilder()
    builder.AddSystem(LcmInterfaceSystem(lcm))
    _, decoder = add_status_receiver(builder, lcm, NAMES, C)
    loggers = {name: LogVectorOutput(decoder.GetOutputPort(name), builder, publish_period=DT)
               for name in SENSOR_PORTS + ("status_info",)}
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    return lcm, decoder, loggers, simulator


def test_statuses_over_memq_arrive_and_bad_ones_never_pass():
    """A scripted robot publishes through DrakeLcm('memq://'): good, malformed, stale,
    dropped and reordered statuses; the logged ports only ever show accepted values."""
    lcm, decoder, loggers, simulator = _receiver_diagram("memq://decoder_script")
    bad = 666.0
    script = {  # publish step -> message (published while the simulation is at that step)
        2: _status(1), 3: _status(2),
        4: _status(3, joint_position=[np.nan] * N),              # malformed: NaN
        5: _status(4, num_joints=N + 1, joint_name=NAMES + ["x"],
                   joint_position=[bad] * (N + 1), joint_velocity=[bad] * (N + 1),
                   load_cell_force=[bad] * (N + 1)),            # malformed: wrong size
        6: _status(5),
        # 7..9: nothing (stale); 6 and 7 dropped by the "network"
        10: _status(8), 11: _status(10), 12: _status(9),       # 9 arrives after 10
        13: _status(11, load_cell_force=[bad] * N, imu_orientation=[bad, 0, 0, 0]),  # malformed
    }
    for step in range(16):
        if step in script:
            lcm.Publish(DEFAULT_STATUS_CHANNEL, script[step].encode())
        simulator.AdvanceTo((step + 1) * DT)
    context = simulator.get_context()
    logs = {name: log.FindLog(context) for name, log in loggers.items()}
    times = logs["status_info"].sample_times()
    info = logs["status_info"].data()
    seq = info[StatusInfo.SEQUENCE]
    # a status published at step s is received at s*DT and logged from (s+1)*DT on
    expected_seq = {0: 0, 1: 0, 2: 0, 3: 1, 4: 2, 5: 2, 6: 2, 7: 5, 8: 5, 9: 5, 10: 5, 11: 8,
                    12: 10, 13: 10, 14: 10, 15: 10, 16: 10}
    np.testing.assert_array_equal(seq, [expected_seq[round(t / DT)] for t in times])
    # the held values are always those of the accepted status with that sequence number
    for column, s in enumerate(seq):
        if s == 0:
            assert info[StatusInfo.VALID, column] == 0
            continue
        _assert_sensor_values({name: logs[name].data()[:, column] for name in SENSOR_PORTS},
                              int(s))
    for name in SENSOR_PORTS:
        assert np.isfinite(logs[name].data()).all() and not (logs[name].data() == bad).any()
    final = info[:, -1]
    assert final[StatusInfo.ACCEPTED] == 5 and final[StatusInfo.MALFORMED] == 3
    assert final[StatusInfo.OUT_OF_ORDER] == 1 and final[StatusInfo.REJECTED] == 4
    # gaps: 3, 4 (malformed), 6, 7 (dropped), 9 (late)
    assert final[StatusInfo.SEQUENCE_GAPS] == 5
    # age: time since the receipt of the latest accepted status (seq 10, received at step 11)
    np.testing.assert_allclose(info[StatusInfo.AGE, -1], times[-1] - 11 * DT, atol=1e-12)
    stale = (times > 6.5 * DT) & (times < 10.5 * DT)  # seq 5 received at step 6
    np.testing.assert_allclose(info[StatusInfo.AGE, stale], times[stale] - 6 * DT, atol=1e-12)


def test_subscriber_default_message_is_not_examined():
    lcm, decoder, loggers, simulator = _receiver_diagram("memq://decoder_idle")
    simulator.AdvanceTo(5 * DT)
    info = loggers["status_info"].FindLog(simulator.get_context()).data()
    assert (info[StatusInfo.VALID] == 0).all() and (info[StatusInfo.REJECTED] == 0).all()


# --------------------------------------------------------------------------- encoder


def _encoder_message(currents, mode, time=0.0):
    encoder = RobotCommandEncoder(N)
    context = encoder.CreateDefaultContext()
    context.SetTime(time)
    encoder.GetInputPort("valve_command").FixValue(context, currents)
    encoder.GetInputPort("mode").FixValue(context, [mode])
    return encoder.GetOutputPort("lcm_command").Eval(context)


@pytest.mark.parametrize("mode", [CommandMode.RUN, CommandMode.DAMP])
def test_encoder_packs_currents_and_mode(mode):
    currents = [1.5, -2.0, 7.25, 0.0]
    msg = _encoder_message(currents, float(mode), time=0.0123)
    assert msg.mode == mode and msg.num_joints == N and list(msg.valve_current) == currents
    assert msg.utime == 12300 and msg.sequence == 1
    decoded = lcmt_hydraulic_robot_command.decode(msg.encode())
    assert list(decoded.valve_current) == currents and decoded.mode == mode


@pytest.mark.parametrize("currents,mode", [([1.0, 2.0, 3.0, 4.0], 0.0),       # off: zeroed
                                           ([1.0, np.nan, 3.0, 4.0], 2.0),    # NaN current
                                           ([1.0, 2.0, np.inf, 4.0], 1.0),    # inf current
                                           ([1.0, 2.0, 3.0, 4.0], 3.0),       # unknown mode
                                           ([1.0, 2.0, 3.0, 4.0], 1.5),
                                           ([1.0, 2.0, 3.0, 4.0], np.nan)])
def test_encoder_sends_off_with_zero_currents_for_off_or_invalid_input(currents, mode):
    msg = _encoder_message(currents, mode)
    assert msg.mode == CommandMode.OFF and list(msg.valve_current) == [0.0] * N


@pytest.mark.parametrize("kwargs", [dict(num_joints=0), dict(num_joints=2.5),
                                    dict(num_joints=3, publish_period=0.0),
                                    dict(num_joints=3, publish_period=np.nan)])
def test_encoder_configuration_errors(kwargs):
    with pytest.raises(ValueError):
        RobotCommandEncoder(**kwargs)


def test_commands_over_memq_at_the_control_rate_with_consecutive_sequences():
    lcm = DrakeLcm("memq://encoder_rate")
    received = []
    lcm.Subscribe(DEFAULT_COMMAND_CHANNEL,
                  lambda data: received.append(lcmt_hydraulic_robot_command.decode(data)))
    builder = DiagramBuilder()
    builder.AddSystem(LcmInterfaceSystem(lcm))
    encoder, _ = add_command_sender(builder, lcm, N, publish_period=DT)
    currents = builder.AddSystem(ConstantVectorSource([0.5, -0.5, 1.0, -1.0]))
    mode = builder.AddSystem(ConstantVectorSource([float(CommandMode.RUN)]))
    builder.Connect(currents.get_output_port(), encoder.GetInputPort("valve_command"))
    builder.Connect(mode.get_output_port(), encoder.GetInputPort("mode"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.0505)
    lcm.HandleSubscriptions(0)
    # one command per 1 ms from t = 0 to 50 ms, sequence k + 1, utime = k ms
    assert [m.sequence for m in received] == list(range(1, 52))
    assert [m.utime for m in received] == [1000 * k for k in range(51)]
    assert all(m.mode == CommandMode.RUN and list(m.valve_current) == [0.5, -0.5, 1.0, -1.0]
               for m in received)


# ------------------------------------------------- raw bytes, verdicts, signal limits

from hid_drake.systems.lcm_codec import (  # noqa: E402
    IMU_ANGULAR_VELOCITY_FULL_SCALE,
    IMU_LINEAR_ACCELERATION_FULL_SCALE,
    LOAD_CELL_FULL_SCALE,
    SENSOR_RANGE_MARGIN,
    LcmRawMessage,
    RawLcmSerializer,
    RobotCommandReceiver,
    StatusLimits,
    Verdict,
    decode_lcm_message,
)


def _raw(msg_or_bytes, count):
    data = msg_or_bytes if isinstance(msg_or_bytes, bytes) else msg_or_bytes.encode()
    return LcmRawMessage(data, count)


@pytest.mark.parametrize("label,data,verdict", [
    ("empty", b"", Verdict.TRUNCATED),
    ("shorter than the fingerprint", b"\x01" * 7, Verdict.TRUNCATED),
    ("other type", lcmt_hydraulic_robot_command().encode(), Verdict.WRONG_FINGERPRINT),
    ("cut in the names", _status(1).encode()[:50], Verdict.TRUNCATED),
    ("cut in the last wrench", _status(1).encode()[:-1], Verdict.TRUNCATED),
    ("two bytes too many", _status(1).encode() + b"\x00\x00", Verdict.UNDECODABLE),
    ("negative joint count",
     _status(1).encode()[:8 + 48] + (-3).to_bytes(4, "big", signed=True)
     + _status(1).encode()[8 + 52:], Verdict.UNDECODABLE),
    ("intact", _status(1).encode(), Verdict.ACCEPTED),
])
def test_decode_lcm_message_classifies_and_never_raises(label, data, verdict):
    msg, got = decode_lcm_message(lcmt_hydraulic_robot_status, data)
    assert got == verdict
    assert (msg is None) == (verdict != Verdict.ACCEPTED)


def test_raw_serializer_counts_deliveries_in_the_value_it_is_given():
    serializer = RawLcmSerializer()
    value = serializer.CreateDefaultValue()
    assert value.get_value() == LcmRawMessage(b"", 0)
    serializer.Deserialize(b"abc", value)
    serializer.Deserialize(b"abc", value)  # the same bytes again: a new delivery
    assert value.get_value() == LcmRawMessage(b"abc", 2)
    assert serializer.Serialize(value) == b"abc"


def test_a_raw_delivery_is_examined_once_and_the_same_message_again_is_skipped():
    d = _Decoder()
    d.give(_raw(_status(1), 1))
    d.step()
    d.step()
    d.give(_raw(_status(1), 2))  # the same status delivered again (e.g. the start-up one)
    d.step()
    d.give(_raw(b"", 3))         # an empty message: a delivery, counted
    d.step()
    info = d.info()
    assert info[StatusInfo.ACCEPTED] == 1 and info[StatusInfo.OUT_OF_ORDER] == 0
    assert info[StatusInfo.TRUNCATED] == 1 and info[StatusInfo.REJECTED] == 1
    _assert_sensor_values(d.outputs(), 1)


LIMITS = StatusLimits.for_robot(N, position_lower=[-1.0, -2.0, -1.0, -2.0],
                                position_upper=[1.0, 0.5, 1.0, 0.5], velocity_limit=[3.0] * N)


def _bounds_cases():
    """(label, field, index, the bound) for every signal; the bound itself is accepted."""
    yield "position below", "joint_position", 1, -2.0 - 0.1
    yield "position above", "joint_position", 3, 0.5 + 0.1
    yield "velocity", "joint_velocity", 0, 2 * 3.0
    yield "load cell", "load_cell_force", 2, LOAD_CELL_FULL_SCALE * (1 + SENSOR_RANGE_MARGIN)
    yield "gyro", "imu_angular_velocity", 1, IMU_ANGULAR_VELOCITY_FULL_SCALE * (1 + SENSOR_RANGE_MARGIN)
    yield "accelerometer", "imu_linear_acceleration", 2, \
        IMU_LINEAR_ACCELERATION_FULL_SCALE * (1 + SENSOR_RANGE_MARGIN)
    yield "foot force z", "foot_wrench", (1, 2), 6250.0 * (1 + SENSOR_RANGE_MARGIN)
    yield "foot torque x", "foot_wrench", (0, 3), 400.0 * (1 + SENSOR_RANGE_MARGIN)


@pytest.mark.parametrize("label,field,index,bound", list(_bounds_cases()),
                         ids=[c[0] for c in _bounds_cases()])
def test_each_signal_is_range_checked_at_its_bound(label, field, index, bound):
    decoder = RobotStatusDecoder(NAMES, C, limits=LIMITS)
    k = 3

    def with_value(value):
        msg = _status(k)
        if field == "foot_wrench":
            rows = [list(row) for row in msg.foot_wrench]
            rows[index[0]][index[1]] = value
            msg.foot_wrench = rows
        else:
            values = list(getattr(msg, field))
            values[index] = value
            setattr(msg, field, values)
        return msg

    assert decoder.judge(with_value(bound).encode())[0] == Verdict.ACCEPTED
    beyond = bound * (1 + 1e-9) if bound > 0 else bound * (1 + 1e-9)
    assert decoder.judge(with_value(beyond).encode())[0] == Verdict.OUT_OF_RANGE
    assert decoder.judge(with_value(1e30 if bound > 0 else -1e30))[0] == Verdict.OUT_OF_RANGE
    assert decoder.judge(with_value(np.nan))[0] == Verdict.NON_FINITE


def test_an_out_of_range_status_is_rejected_counted_and_never_passed_on():
    d = _Decoder(limits=LIMITS)
    d.give(_raw(_status(4), 1))
    d.step()
    d.give(_raw(_status(5, joint_velocity=[1e30] * N), 2))
    d.step()
    info = d.info()
    assert info[StatusInfo.OUT_OF_RANGE] == 1 and info[StatusInfo.MALFORMED] == 1
    _assert_sensor_values(d.outputs(), 4)


def test_a_huge_sequence_jump_is_out_of_order_and_does_not_lock_out_the_robot():
    d = _Decoder(max_sequence_jump=100)
    for k, seq in ((1, 1), (2, 2), (3, 2 + 101), (4, 4)):
        d.give(_status(k, sequence=seq))
        d.step()
    info = d.info()
    assert info[StatusInfo.OUT_OF_ORDER] == 1 and info[StatusInfo.SEQUENCE] == 4


def test_status_limits_errors_and_generic_fallbacks():
    with pytest.raises(ValueError):
        StatusLimits(2, joint_position_lower=[1.0, 0.0], joint_position_upper=[0.0, 1.0])
    with pytest.raises(ValueError):
        StatusLimits(2, joint_velocity=[-1.0, 1.0])
    with pytest.raises(ValueError):
        StatusLimits(2, joint_velocity=[1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="limits must be StatusLimits for 4 joints"):
        RobotStatusDecoder(NAMES, C, limits=StatusLimits(3))
    limits = StatusLimits.for_robot(2, [-np.inf, -1.0], [np.inf, 1.0], [np.inf, 2.0])
    np.testing.assert_array_equal(limits.joint_position_lower, [-2 * np.pi, -1.1])
    np.testing.assert_array_equal(limits.joint_velocity, [50.0, 4.0])


def test_receiver_clamps_to_the_rated_current_and_counts_it():
    rated = np.array([10.0, 5.0, 8.0, 1.0])
    rx = RobotCommandReceiver(N, rated_current=rated)
    context = rx.CreateDefaultContext()
    port = rx.GetInputPort("lcm_command")
    simulator = Simulator(rx, context)
    currents = [[1e30, -1e30, 3.0, 0.5], [9.0, 4.0, -8.0, 1.0]]
    applied = []
    for k, values in enumerate(currents, start=1):
        msg = lcmt_hydraulic_robot_command()
        msg.utime, msg.sequence, msg.num_joints, msg.mode = 1000 * k, k, N, int(CommandMode.RUN)
        msg.controller_id = 77
        msg.valve_current = values
        port.FixValue(context, _raw(msg, k))
        simulator.AdvanceTo(k * DT)
        applied.append(rx.GetOutputPort("valve_command").Eval(context).copy())
    np.testing.assert_array_equal(applied[0], [10.0, -5.0, 3.0, 0.5])
    np.testing.assert_array_equal(applied[1], [9.0, 4.0, -8.0, 1.0])  # at the bound: not clamped
    from hid_drake.systems.lcm_codec import CommandInfo
    info = rx.GetOutputPort("command_info").Eval(context)
    assert info[CommandInfo.CLAMPED] == 1 and info[CommandInfo.ACCEPTED] == 2
    with pytest.raises(ValueError, match="rated_current"):
        RobotCommandReceiver(N, rated_current=[1.0, 0.0, 1.0, 1.0])


# ------------------------------------------------------------------- peer identity

ROBOT_A, ROBOT_B = 0x7FFF_FFFF_FFFF_FF01, 12345  # the first needs both 32-bit halves


def test_the_decoder_locks_onto_the_first_robot_and_ignores_any_other():
    d = _Decoder()
    d.give(_status(1, robot_id=ROBOT_A))
    d.step()
    # a third publisher with its own instance and far higher sequence numbers
    for k in range(2, 6):
        d.give(_status(k, sequence=500 + k, robot_id=ROBOT_B))
        d.step()
        d.give(_status(k + 10, sequence=k, robot_id=ROBOT_A))
        d.step()
    info = d.info()
    assert info[StatusInfo.FOREIGN] == 4 and info[StatusInfo.ACCEPTED] == 5
    assert info[StatusInfo.SEQUENCE] == 5 and info[StatusInfo.OUT_OF_ORDER] == 0
    assert join_instance_id(info[StatusInfo.ROBOT_ID_HIGH],
                            info[StatusInfo.ROBOT_ID_LOW]) == ROBOT_A
    np.testing.assert_array_equal(d.system.GetOutputPort("robot_id").Eval(d.context),
                                  split_instance_id(ROBOT_A))
    _assert_sensor_values(d.outputs(), 15)  # only robot A's readings
    # B's latest was examined one step before A's latest
    assert info[StatusInfo.FOREIGN_AGE] == pytest.approx(info[StatusInfo.AGE] + DT)


@pytest.mark.parametrize("robot_id", [0, -1, 2**63 - 1 + 1])
def test_a_status_without_a_valid_instance_id_is_invalid(robot_id):
    d = _Decoder()
    msg = _status(1)
    msg.robot_id = robot_id
    verdict, _ = d.system.judge(msg)
    assert verdict == Verdict.INVALID


def test_relock_onto_a_restarted_robot_only_on_request_and_only_after_it_was_heard():
    d = _Decoder()
    relock = d.system.GetInputPort("relock")
    relock.FixValue(d.context, [0.0])
    for k in range(1, 4):
        d.give(_status(k, robot_id=ROBOT_A))
        d.step()
    relock.FixValue(d.context, [1.0])  # a request while A is the only robot: nothing
    d.step()
    relock.FixValue(d.context, [0.0])
    assert d.info()[StatusInfo.RELOCKS] == 0 and d.info()[StatusInfo.LOCKED] == 1
    # robot A restarts: instance B, numbering from 1 again
    for k in range(1, 4):
        d.give(_status(20 + k, sequence=k, robot_id=ROBOT_B))
        d.step()
    assert d.info()[StatusInfo.FOREIGN] == 3 and d.info()[StatusInfo.SEQUENCE] == 3
    _assert_sensor_values(d.outputs(), 3)
    relock.FixValue(d.context, [1.0])  # the operator's reset
    d.give(_status(24, sequence=4, robot_id=ROBOT_B))
    d.step()
    info = d.info()
    assert info[StatusInfo.RELOCKS] == 1 and info[StatusInfo.LOCKED] == 1
    assert join_instance_id(info[StatusInfo.ROBOT_ID_HIGH],
                            info[StatusInfo.ROBOT_ID_LOW]) == ROBOT_B
    assert info[StatusInfo.SEQUENCE] == 4 and info[StatusInfo.SEQUENCE_GAPS] == 0
    _assert_sensor_values(d.outputs(), 24)
    d.give(_status(25, sequence=50, robot_id=ROBOT_A))  # the old instance is foreign now
    d.step()
    assert d.info()[StatusInfo.FOREIGN] == 4 and d.info()[StatusInfo.SEQUENCE] == 4


def test_the_status_echo_of_the_applied_command_reaches_status_info():
    d = _Decoder()
    msg = _status(1)
    msg.controller_id, msg.command_utime = ROBOT_A, 123456
    d.give(msg)
    d.step()
    info = d.info()
    assert join_instance_id(info[StatusInfo.COMMAND_CONTROLLER_HIGH],
                            info[StatusInfo.COMMAND_CONTROLLER_LOW]) == ROBOT_A
    assert info[StatusInfo.COMMAND_UTIME] == 123456


def test_the_command_encoder_carries_its_instance_and_addressee():
    encoder = RobotCommandEncoder(N, controller_id=ROBOT_B)
    context = encoder.CreateDefaultContext()
    encoder.GetInputPort("valve_command").FixValue(context, np.zeros(N))
    encoder.GetInputPort("mode").FixValue(context, [float(CommandMode.RUN)])
    msg = encoder.GetOutputPort("lcm_command").Eval(context)
    assert msg.controller_id == ROBOT_B and msg.robot_id == 0
    encoder.GetInputPort("robot_id").FixValue(context, split_instance_id(ROBOT_A))
    assert encoder.GetOutputPort("lcm_command").Eval(context).robot_id == ROBOT_A
    assert encoder.GetOutputPort("sent_sequence").Eval(context)[0] == 0
    with pytest.raises(ValueError, match="instance id"):
        RobotCommandEncoder(N, controller_id=0)
    assert RobotCommandEncoder(N).controller_id != RobotCommandEncoder(N).controller_id


def test_instance_ids_split_into_exact_float_halves():
    for value in (1, 2**32 - 1, 2**32, ROBOT_A, 2**63 - 1):
        high, low = split_instance_id(value)
        assert float(int(high)) == high and float(int(low)) == low
        assert join_instance_id(high, low) == value
    for bad in (-1, 2**63, 1.5, True):
        with pytest.raises(ValueError):
            split_instance_id(bad)
