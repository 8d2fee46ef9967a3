"""The robot's side of the LCM link: RobotStatusEncoder, RobotCommandReceiver and the
RobotStandIn diagram (diagrams/robot_stand_in.py), against a scripted controller over
memq:// and the closed-form response of the first-order fake robot (tests/lcm_fakes.py)."""

import numpy as np
import pytest
from lcm_fakes import (
    C,
    DT,
    IMU_AT_REST,
    NAMES,
    STANDING_WRENCHES,
    N,
    FirstOrderRobot,
    make_fake_station,
)
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hid_drake.diagrams.hardware import RobotInterface
from hid_drake.diagrams.robot_stand_in import (
    RobotStandIn,
    RobotStandInConfig,
    make_lcm_loopback_station,
    make_robot_stand_in,
)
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
    COMMAND_INFO_SIZE,
    CommandInfo,
    RobotCommandReceiver,
    RobotStatusEncoder,
)
from hid_drake.diagrams.scenario import ExperimentScenario

OFF, DAMP, RUN = CommandMode.OFF, CommandMode.DAMP, CommandMode.RUN
SPEED_PER_MA = 0.2


CONTROLLER_ID = 0x1234_5678_9ABC


def _command(sequence, currents, mode=RUN, utime=None, controller_id=CONTROLLER_ID, robot_id=0):
    msg = lcmt_hydraulic_robot_command()
    msg.utime = 1000 * sequence if utime is None else utime
    msg.sequence = sequence
    msg.controller_id = controller_id
    msg.robot_id = robot_id
    msg.num_joints = len(currents)
    msg.valve_current = list(currents)
    msg.mode = int(mode)
    return msg


# ------------------------------------------------------------------ RobotStatusEncoder


def test_status_encoder_packs_the_station_outputs():
    encoder = RobotStatusEncoder(NAMES, C)
    context = encoder.CreateDefaultContext()
    context.SetTime(0.0125)
    values = {"joint_position": [0.1, 0.2, 0.3, 0.4], "joint_velocity": [-1.0, 1.0, 0.5, 0.0],
              "load_cell_force": [10.0, -20.0, 30.0, -40.0],
              "imu": [0.5, 0.5, 0.5, 0.5, 0.1, 0.2, 0.3, 1.0, 2.0, 9.0],
              "foot_wrenches": np.arange(6 * C, dtype=float)}
    for name, value in values.items():
        encoder.GetInputPort(name).FixValue(context, value)
    msg = lcmt_hydraulic_robot_status.decode(
        encoder.GetOutputPort("lcm_status").Eval(context).encode())
    assert msg.utime == 12500 and msg.sequence == 1 and msg.command_sequence == 0
    assert list(msg.joint_name) == list(NAMES) and msg.num_joints == N and msg.num_feet == C
    assert list(msg.joint_position) == values["joint_position"]
    assert list(msg.joint_velocity) == values["joint_velocity"]
    assert list(msg.load_cell_force) == values["load_cell_force"]
    assert list(msg.imu_orientation) + list(msg.imu_angular_velocity) \
        + list(msg.imu_linear_acceleration) == values["imu"]
    assert [list(w) for w in msg.foot_wrench] == values["foot_wrenches"].reshape(C, 6).tolist()


@pytest.mark.parametrize("kwargs", [dict(joint_names=[], num_contacts=1),
                                    dict(joint_names=["a", "a"], num_contacts=1),
                                    dict(joint_names=["a"], num_contacts=-1),
                                    dict(joint_names=["a"], num_contacts=1, publish_period=0.0)])
def test_status_encoder_configuration_errors(kwargs):
    with pytest.raises(ValueError):
        RobotStatusEncoder(**kwargs)


# ---------------------------------------------------------------- RobotCommandReceiver


class _Receiver:
    def __init__(self, timeout=0.0105):
        self.system = RobotCommandReceiver(N, command_timeout=timeout)
        self.context = self.system.CreateDefaultContext()
        self.port = self.system.GetInputPort("lcm_command")
        self.port.FixValue(self.context, lcmt_hydraulic_robot_command())
        self.simulator = Simulator(self.system, self.context)
        self.simulator.Initialize()

    def give(self, msg):
        self.port.FixValue(self.context, msg)

    def step(self, count=1):
        for _ in range(count):
            self.simulator.AdvanceTo(self.context.get_time() + DT)

    def applied(self):
        return self.system.GetOutputPort("valve_command").Eval(self.context).copy()

    def info(self):
        return self.system.GetOutputPort("command_info").Eval(self.context).copy()


def test_receiver_applies_run_and_damp_and_zero_for_off_and_before_any_command():
    rx = _Receiver()
    assert (rx.applied() == 0).all() and rx.info()[CommandInfo.VALID] == 0
    assert rx.info()[CommandInfo.AGE] == np.inf
    assert rx.system.GetOutputPort("command_sequence").Eval(rx.context)[0] == 0
    rx.give(_command(1, [1.0, -2.0, 3.0, 0.5]))
    rx.step()
    np.testing.assert_array_equal(rx.applied(), [1.0, -2.0, 3.0, 0.5])
    assert rx.info()[CommandInfo.APPLIED_MODE] == RUN
    rx.give(_command(2, [0.0, 0.1, -0.1, 0.0], mode=DAMP))
    rx.step()
    np.testing.assert_array_equal(rx.applied(), [0.0, 0.1, -0.1, 0.0])
    assert rx.info()[CommandInfo.APPLIED_MODE] == DAMP
    rx.give(_command(3, [4.0, 4.0, 4.0, 4.0], mode=OFF))
    rx.step()
    assert (rx.applied() == 0).all() and rx.info()[CommandInfo.APPLIED_MODE] == OFF
    assert rx.system.GetOutputPort("command_sequence").Eval(rx.context)[0] == 3
    assert rx.info()[CommandInfo.ACCEPTED] == 3 and rx.info()[CommandInfo.REJECTED] == 0


@pytest.mark.parametrize("label,msg", [
    ("nan", _command(2, [1.0, np.nan, 0.0, 0.0])),
    ("inf", _command(2, [np.inf, 0.0, 0.0, 0.0])),
    ("short", _command(2, [1.0, 1.0, 1.0])),
    ("count_mismatch", _command(2, [1.0, 1.0, 1.0, 1.0]).__class__.decode(
        _command(2, [9.0] * 5).encode())),
    ("unknown_mode", _command(2, [9.0] * N, mode=7)),
    ("sequence_zero", _command(0, [9.0] * N, utime=5)),
])
def test_receiver_rejects_malformed_commands_and_keeps_the_last_good_one(label, msg):
    rx = _Receiver()
    rx.give(_command(1, [1.0, 2.0, 3.0, 4.0]))
    rx.step()
    rx.give(msg)
    rx.step()
    np.testing.assert_array_equal(rx.applied(), [1.0, 2.0, 3.0, 4.0])
    info = rx.info()
    assert info[CommandInfo.MALFORMED] == 1 and info[CommandInfo.ACCEPTED] == 1
    assert info[CommandInfo.SEQUENCE] == 1


def test_receiver_out_of_order_gaps_and_duplicates():
    rx = _Receiver()
    for sequence in (1, 2, 5, 3, 5, 6):
        rx.give(_command(sequence, [float(sequence)] * N))
        rx.step()
    info = rx.info()
    # 3 arrives after 5 (out of order); the second 5 is a repeat of the same message but
    # follows another one, so it is examined again (out of order)
    assert info[CommandInfo.OUT_OF_ORDER] == 2 and info[CommandInfo.SEQUENCE_GAPS] == 2
    assert info[CommandInfo.ACCEPTED] == 4
    np.testing.assert_array_equal(rx.applied(), np.full(N, 6.0))
    rx.step(3)  # the same message held on the input is examined once
    assert rx.info()[CommandInfo.ACCEPTED] == 4 and rx.info()[CommandInfo.OUT_OF_ORDER] == 2


def test_receiver_watchdog_zeroes_the_valves_counts_once_and_recovers():
    rx = _Receiver(timeout=0.0105)
    rx.give(_command(1, [1.0] * N))
    rx.step()              # received at 0 ms (the step from 0 to 1 ms examines it at 0)
    applied, tripped = [], []
    for _ in range(15):
        applied.append(rx.applied()[0])
        tripped.append(rx.info()[CommandInfo.TIMED_OUT])
        rx.step()
    # at t = 1 .. 15 ms: applied while t - 0 <= 10.5 ms
    times = np.arange(1, 16) * DT
    np.testing.assert_array_equal(applied, np.where(times <= 0.0105, 1.0, 0.0))
    np.testing.assert_array_equal(tripped, np.where(times <= 0.0105, 0.0, 1.0))
    assert rx.info()[CommandInfo.WATCHDOG_TRIPS] == 1
    assert rx.info()[CommandInfo.APPLIED_MODE] == OFF
    rx.give(_command(2, [2.0] * N))
    rx.step()
    np.testing.assert_array_equal(rx.applied(), np.full(N, 2.0))
    assert rx.info()[CommandInfo.TIMED_OUT] == 0 and rx.info()[CommandInfo.SEQUENCE_GAPS] == 0
    assert rx.info()[CommandInfo.WATCHDOG_TRIPS] == 1


def test_receiver_obeys_a_restarted_controller_only_after_its_watchdog_tripped():
    rx = _Receiver(timeout=0.0105)
    for sequence in range(1, 6):
        rx.give(_command(sequence, [1.0] * N))
        rx.step()
    new_controller = CONTROLLER_ID + 1
    rx.give(_command(1, [3.0] * N, utime=99, controller_id=new_controller))  # old one fresh
    rx.step()
    assert rx.info()[CommandInfo.FOREIGN] == 1 and rx.applied()[0] == 1.0
    rx.give(_command(1, [3.0] * N, utime=98))  # the locked controller numbering from 1 again
    rx.step()
    assert rx.info()[CommandInfo.OUT_OF_ORDER] == 1 and rx.applied()[0] == 1.0
    rx.step(11)                                   # silence: the watchdog trips
    assert rx.info()[CommandInfo.TIMED_OUT] == 1
    rx.give(_command(2, [3.0] * N, utime=97))  # the same instance again: still out of order
    rx.step()
    assert rx.info()[CommandInfo.OUT_OF_ORDER] == 2 and (rx.applied() == 0).all()
    rx.give(_command(1, [2.0] * N, utime=100, controller_id=new_controller))
    rx.step()
    info = rx.info()
    np.testing.assert_array_equal(rx.applied(), np.full(N, 2.0))
    assert info[CommandInfo.RESTARTS] == 1 and info[CommandInfo.SEQUENCE] == 1
    assert info[CommandInfo.SEQUENCE_GAPS] == 0 and info[CommandInfo.TIMED_OUT] == 0
    assert join_instance_id(info[CommandInfo.CONTROLLER_ID_HIGH],
                            info[CommandInfo.CONTROLLER_ID_LOW]) == new_controller
    rx.give(_command(2, [2.5] * N, utime=101, controller_id=new_controller))
    rx.step()
    assert rx.applied()[0] == 2.5 and rx.info()[CommandInfo.RESTARTS] == 1
    rx.give(_command(6, [9.0] * N, utime=102))  # the old controller is back: foreign now
    rx.step()
    assert rx.applied()[0] == 2.5 and rx.info()[CommandInfo.FOREIGN] == 2
    echo = rx.system.GetOutputPort("command_echo").Eval(rx.context)
    np.testing.assert_array_equal(echo, [101.0, *split_instance_id(new_controller)])


def test_receiver_ignores_commands_for_another_robot_and_commands_without_an_id():
    rx = RobotCommandReceiver(N, robot_id=42)
    context = rx.CreateDefaultContext()
    simulator = Simulator(rx, context)
    port = rx.GetInputPort("lcm_command")
    given = [(_command(1, [1.0] * N, robot_id=43), "FOREIGN"),
             (_command(2, [1.0] * N, controller_id=0), "INVALID"),
             (_command(3, [1.0] * N, robot_id=-1), "INVALID"),
             (_command(4, [2.0] * N, robot_id=42), None),
             (_command(5, [3.0] * N, robot_id=0), None)]  # 0: not yet locked onto a robot
    for k, (msg, verdict) in enumerate(given, start=1):
        port.FixValue(context, msg)
        simulator.AdvanceTo(k * DT)
    info = rx.GetOutputPort("command_info").Eval(context)
    assert info[CommandInfo.FOREIGN] == 1 and info[CommandInfo.INVALID] == 2
    assert info[CommandInfo.ACCEPTED] == 2
    np.testing.assert_array_equal(rx.GetOutputPort("valve_command").Eval(context), [3.0] * N)
    with pytest.raises(ValueError, match="instance id"):
        RobotCommandReceiver(N, robot_id=0)


@pytest.mark.parametrize("kwargs", [dict(num_joints=0), dict(num_joints=1.5),
                                    dict(num_joints=2, command_timeout=0.0),
                                    dict(num_joints=2, command_timeout=np.nan)])
def test_receiver_configuration_errors(kwargs):
    with pytest.raises(ValueError):
        RobotCommandReceiver(**kwargs)


def test_receiver_ports():
    rx = RobotCommandReceiver(N)
    assert rx.GetOutputPort("valve_command").size() == N
    assert rx.GetOutputPort("command_sequence").size() == 1
    assert rx.GetOutputPort("command_info").size() == COMMAND_INFO_SIZE


# ----------------------------------------------------------------------- the stand-in


def test_stand_in_exports_the_station_ports_and_its_own():
    stand_in = make_robot_stand_in(make_fake_station(), NAMES, lcm="memq://stand_in_ports")
    assert isinstance(stand_in, RobotStandIn) and stand_in.get_name() == "robot_stand_in"
    outputs = {stand_in.get_output_port(i).get_name() for i in range(stand_in.num_output_ports())}
    assert outputs == {"joint_position", "joint_velocity", "load_cell_force", "imu",
                       "foot_wrenches", "true_state", "applied_valve_command", "command_info",
                       "status_message"}
    assert stand_in.num_input_ports() == 0  # valve_command comes over LCM


def test_stand_in_rejects_a_station_without_the_interface():
    builder = DiagramBuilder()
    robot = builder.AddSystem(FirstOrderRobot())
    builder.ExportInput(robot.get_input_port(), "joint_torque_command")
    builder.ExportOutput(robot.GetOutputPort("joint_position"), "joint_position")
    builder.ExportOutput(robot.GetOutputPort("foot_wrenches"), "imu")
    wrong = builder.Build()
    with pytest.raises(ValueError, match=r"no input 'valve_command'.*no output "
                                         r"'joint_velocity'.*no output 'foot_wrenches'"):
        make_robot_stand_in(wrong, NAMES, lcm="memq://wrong_station")
    with pytest.raises(ValueError, match="3 joint names for a station with 4 valves"):
        make_robot_stand_in(make_fake_station(), NAMES[:3], lcm="memq://wrong_names")
    with pytest.raises(ValueError, match="status_period"):
        make_robot_stand_in(make_fake_station(), NAMES, RobotStandInConfig(status_period=0.0),
                            lcm="memq://wrong_period")


def test_stand_in_over_memq_against_a_scripted_controller():
    """Statuses at 1 kHz with consecutive sequence numbers and the fake robot's readings;
    command_sequence names the command whose currents produced the readings; OFF and a
    silent controller give zero current."""
    lcm = DrakeLcm("memq://stand_in_script")
    stand_in = make_robot_stand_in(make_fake_station(speed_per_ma=SPEED_PER_MA), NAMES,
                                   RobotStandInConfig(command_timeout=0.0055,
                                                      hold_stiffness=[0.0], hold_damping=[0.0]),
                                   lcm=lcm)
    statuses = []
    lcm.Subscribe(DEFAULT_STATUS_CHANNEL,
                  lambda data: statuses.append(lcmt_hydraulic_robot_status.decode(data)))
    simulator = Simulator(stand_in)
    simulator.Initialize()
    script = {}
    for step in range(1, 10):
        script[step] = _command(step, [0.5 * step, -0.5 * step, 1.0, 0.0])
    script[10] = _command(10, [5.0] * N, mode=OFF)
    script[11] = _command(11, [2.0] * N)
    # nothing from 12 on: the watchdog (5.5 ms) zeroes the valves after 16.5 ms
    for step in range(30):
        if step in script:
            lcm.Publish(DEFAULT_COMMAND_CHANNEL, script[step].encode())
        simulator.AdvanceTo((step + 1) * DT)
    lcm.HandleSubscriptions(0)
    # published at (k + 0.5) ms, k = 0 .. 29; number 1 is the status at initialization
    assert [s.sequence for s in statuses] == list(range(2, 32))
    assert [s.utime for s in statuses] == [1000 * k + 500 for k in range(30)]
    assert all(list(s.joint_name) == list(NAMES) for s in statuses)
    # a command published between the steps to k and k+1 ms is received at k ms, after
    # the robot's update at k ms: the robot's update at k+1 ms applies it
    currents = np.zeros((31, N))  # by robot update time (ms)
    for k, msg in script.items():
        applied = np.asarray(msg.valve_current) if msg.mode != OFF else np.zeros(N)
        currents[k + 1:] = applied
    currents[11 + 6:] = 0.0  # watchdog: command 11 (received at 11 ms) older than 5.5 ms
    velocity = SPEED_PER_MA * currents        # over [k, k+1] ms
    position = np.vstack([np.zeros(N), np.cumsum(DT * velocity, axis=0)])  # at k ms
    for s in statuses:
        k = (s.utime - 500) // 1000
        # the readings after the robot's update at k ms
        np.testing.assert_allclose(s.joint_position, position[k + 1], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(s.joint_velocity, velocity[k])
        np.testing.assert_array_equal(s.load_cell_force, 30.0 * currents[k])
        np.testing.assert_array_equal(list(s.imu_orientation) + list(s.imu_angular_velocity)
                                      + list(s.imu_linear_acceleration), IMU_AT_REST)
        np.testing.assert_array_equal(np.ravel(s.foot_wrench), STANDING_WRENCHES)
        # command_sequence: the command whose currents produced these readings (the one the
        # robot's update at k ms applied: command k - 1), 0 before any
        expected_sequence = min(k - 1, 11) if k >= 2 else 0
        assert s.command_sequence == expected_sequence, k
    context = stand_in.GetMyContextFromRoot(simulator.get_context())
    info = stand_in.GetOutputPort("command_info").Eval(context)
    assert info[CommandInfo.ACCEPTED] == 11 and info[CommandInfo.WATCHDOG_TRIPS] == 1


def test_loopback_station_has_the_station_ports_and_private_buses():
    robot = RobotInterface("fake", NAMES, ("left", "right"), np.full(N, 3.0), np.full(N, 10.0))
    a = make_lcm_loopback_station(make_fake_station(), robot, lcm_url="memq://private")
    b = make_lcm_loopback_station(make_fake_station(), robot, lcm_url="memq://private")
    inputs = {a.get_input_port(i).get_name() for i in range(a.num_input_ports())}
    outputs = {a.get_output_port(i).get_name() for i in range(a.num_output_ports())}
    assert inputs == {"valve_command", "reset"}
    assert outputs == {"joint_position", "joint_velocity", "load_cell_force", "imu",
                       "foot_wrenches", "status_info", "supervisor_status", "transitions",
                       "reset_info", "fault_info",
                       "true_state", "applied_valve_command", "command_info"}
    assert a.get_name() == "station" and a.lcm is not b.lcm
    received = []
    b.lcm.Subscribe(DEFAULT_STATUS_CHANNEL, lambda data: received.append(data))
    a.lcm.Publish(DEFAULT_STATUS_CHANNEL, b"not for b")
    b.lcm.HandleSubscriptions(0)
    assert received == []


def test_receiver_safe_state_holds_each_joint_on_its_own_encoder():
    """OFF, DAMP, before the first command, after the watchdog: i = clip(k_p (q_hold - q)
    - k_d v) with q_hold the encoder reading when the safe state began."""
    kp, kd = np.array([20.0, 10.0, 5.0, 40.0]), 0.1
    rated = 2.0
    rx = RobotCommandReceiver(N, command_timeout=0.0055, rated_current=rated,
                              hold_stiffness=kp, hold_damping=kd)
    context = rx.CreateDefaultContext()
    simulator = Simulator(rx, context)
    command, q_port, v_port = (rx.GetInputPort(name) for name in
                               ("lcm_command", "joint_position", "joint_velocity"))
    command.FixValue(context, lcmt_hydraulic_robot_command())
    q0 = np.array([0.1, -0.2, 0.3, 0.0])
    q_port.FixValue(context, q0)
    v_port.FixValue(context, np.zeros(N))
    simulator.AdvanceTo(DT)  # no command yet: holding q0
    valve = rx.GetOutputPort("valve_command")
    info = rx.GetOutputPort("command_info")
    assert info.Eval(context)[CommandInfo.HOLDING] == 1
    q, v = q0 + [0.01, -0.02, 1.0, 0.0], np.array([0.5, 0.0, 0.0, -1.0])
    q_port.FixValue(context, q)
    v_port.FixValue(context, v)
    np.testing.assert_allclose(valve.Eval(context), np.clip(kp * (q0 - q) - kd * v,
                                                            -rated, rated), rtol=1e-15)
    command.FixValue(context, _command(1, [1.5] * N, mode=RUN))  # RUN: the command
    simulator.AdvanceTo(2 * DT)
    np.testing.assert_array_equal(valve.Eval(context), [1.5] * N)
    assert info.Eval(context)[CommandInfo.HOLDING] == 0
    q_damp = q + 0.05
    q_port.FixValue(context, q_damp)
    command.FixValue(context, _command(2, [1.5] * N, mode=DAMP))  # DAMP: hold from here
    simulator.AdvanceTo(3 * DT)
    q_port.FixValue(context, q_damp + 0.01)
    v_port.FixValue(context, np.zeros(N))
    np.testing.assert_allclose(valve.Eval(context), np.clip(kp * -0.01, -rated, rated),
                               rtol=1e-12)
    q_port.FixValue(context, np.full(N, np.nan))  # a broken encoder: valve at null
    np.testing.assert_array_equal(valve.Eval(context), np.zeros(N))
    with pytest.raises(ValueError, match="hold_stiffness"):
        RobotCommandReceiver(N, hold_stiffness=-1.0)


def _time_standing(hold_stiffness, hold_damping, duration):
    """The simulated Sarcos stand-in with no controller at all (its safe state from t = 0,
    standing with the chambers' standing torques): the time its pelvis first drops 10 cm
    or tilts 30 deg (None: it stood for ``duration``), and the largest tilt [deg]."""
    from hid_drake.diagrams.robot_stand_in import make_simulated_robot_stand_in
    from hid_drake.diagrams.scenario import Scenario
    config = RobotStandInConfig(hold_stiffness=[hold_stiffness], hold_damping=[hold_damping])
    robot = make_simulated_robot_stand_in(Scenario(experiment=ExperimentScenario(meshcat=False)),
                                          lcm="memq://standing", config=config)
    simulator = Simulator(robot.stand_in)
    context = simulator.get_mutable_context()
    robot.set_initial_conditions(context)
    plant = robot.station.plant
    (base,) = plant.GetFloatingBaseBodies()
    plant_context = plant.GetMyContextFromRoot(context)

    def pose():
        X = plant.EvalBodyPoseInWorld(plant_context, plant.get_body(base))
        return X.translation()[2], np.degrees(np.arccos(np.clip(X.rotation().matrix()[2, 2],
                                                                -1, 1)))

    simulator.Initialize()
    height0, _ = pose()
    worst = 0.0
    for k in range(1, int(round(duration / 0.05)) + 1):
        simulator.AdvanceTo(0.05 * k)
        height, tilt = pose()
        worst = max(worst, tilt)
        if height < height0 - 0.10 or tilt > 30.0:
            return 0.05 * k, worst
    return None, worst


@pytest.mark.slow
def test_the_stand_in_stays_up_in_its_safe_state_and_topples_at_zero_current():
    """The safe state that holds: each valve's position hold on its own encoder keeps the
    robot standing; zero current (valves at null) lets it topple within seconds."""
    fell, _ = _time_standing(0.0, 0.0, 4.0)
    assert fell is not None and 1.0 < fell < 4.0, fell
    fell, worst_tilt = _time_standing(20.0, 0.1, 4.0)
    assert fell is None and worst_tilt < 1.0, (fell, worst_tilt)
