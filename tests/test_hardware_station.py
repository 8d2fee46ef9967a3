"""The hardware station (diagrams/hardware.py) and safety in the loop, over memq:// only.

The loop tests run the HardwareStation and a RobotStandIn around a first-order fake robot
(tests/lcm_fakes.py, closed-form response) in one process, with a "network" between them
that corrupts, drops, reorders or stalls messages, and check each defined behaviour: the
controller only ever sees readings the robot really had, the supervisor's transitions come
at the times its rules give, and the robot is never commanded from invalid data.

Timing through LCM in one process (HardwareStation docstring, "Timing"): both sides publish
at mid-period; a status published at t_k + 0.5 ms (the robot's state after its update at
t_k) is decoded then and read by the controller's update at t_(k+1); the command computed
at t_k is published at t_k + 0.5 ms and applied by the robot's update at t_(k+1).  Status
number s (1 = the one at initialization) is published at (s - 1.5) ms.
"""

import types

import numpy as np
import pytest
from balance_checks import check_full_chain_balances
from lcm_fakes import (
    C,
    DT,
    IMU_AT_REST,
    NAMES,
    STANDING_WRENCHES,
    N,
    PdValveController,
    make_fake_station,
)
from pydrake.common.yaml import yaml_load_typed
from pydrake.lcm import DrakeLcm, DrakeLcmParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.lcm import ApplyLcmBusConfig, LcmBuses, LcmInterfaceSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from hid_drake.diagrams.hardware import (
    HardwareStation,
    HardwareStationConfig,
    RobotInterface,
    make_hardware_station,
    robot_interface,
)
from hid_drake.diagrams.interface import connect_station_and_controller, station_interface_sizes
from hid_drake.diagrams.station import make_station
from hid_drake.diagrams.robot_stand_in import (
    RobotStandInConfig,
    make_lcm_loopback_station,
    make_robot_stand_in,
)
from hid_drake.lcm import (
    DEFAULT_COMMAND_CHANNEL,
    DEFAULT_STATUS_CHANNEL,
    CommandMode,
    join_instance_id,
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
)
from hid_drake.robots import load_robot_description, make_robot_plant
from hid_drake.systems.lcm_codec import (
    STATUS_INFO_SIZE,
    CommandInfo,
    StatusInfo,
    make_status_message,
)
from hid_drake.systems.fault_detector import FAULT_INFO_SIZE, FaultInfo
from hid_drake.systems.safety_supervisor import (
    SUPERVISOR_STATUS_SIZE,
    SafetySupervisorConfig,
    SupervisorReason,
    SupervisorStatus,
)
from hid_drake.diagrams.scenario import DisturbancesScenario, ExperimentScenario

OFF, DAMP, RUN = CommandMode.OFF, CommandMode.DAMP, CommandMode.RUN
R = SupervisorReason
VELOCITY_LIMIT = 1.5   # rad/s
RATED = 10.0           # mA
SPEED_PER_MA = 0.2     # the fake robot: v = 0.2 rad/s per mA
ROBOT = RobotInterface("fake", NAMES, ("left", "right"), np.full(N, VELOCITY_LIMIT),
                       np.full(N, RATED))
Q_TARGET = np.array([0.5, -0.3, 0.4, 0.2])
KP = 5.0               # mA/rad: |i| <= 2.5 mA, |v| <= 0.5 rad/s in normal operation
WIRE_STATUS, WIRE_COMMAND = "WIRE_STATUS", "WIRE_COMMAND"
TIMEOUT = 0.0207       # s; off the 0.5 ms grid of receipt and commit times
CONTROLLER_ID, ROBOT_ID = 0x5EED_0001, 0x5EED_0002


def _hardware_alone(url, robot=ROBOT, **config):
    lcm = DrakeLcm(url)
    builder = DiagramBuilder()
    station = builder.AddSystem(make_hardware_station(robot, HardwareStationConfig(**config),
                                                      lcm=lcm))
    return lcm, builder, station


# ------------------------------------------------------------------ ports, config


def test_ports_are_the_station_interface_plus_the_supervisor():
    station = make_hardware_station(ROBOT, lcm="memq://ports")
    assert isinstance(station, HardwareStation) and station.get_name() == "station"
    inputs = {station.get_input_port(i).get_name(): station.get_input_port(i)
              for i in range(station.num_input_ports())}
    outputs = {station.get_output_port(i).get_name(): station.get_output_port(i)
               for i in range(station.num_output_ports())}
    assert sorted(inputs) == ["initial_status", "reset", "valve_command"]
    assert inputs["valve_command"].size() == N and inputs["reset"].size() == 1
    assert {name: port.size() for name, port in outputs.items() if name != "transitions"} == {
        "joint_position": N, "joint_velocity": N, "load_cell_force": N, "imu": 10,
        "foot_wrenches": 6 * C, "status_info": STATUS_INFO_SIZE,
        "supervisor_status": SUPERVISOR_STATUS_SIZE, "reset_info": 3,
        "fault_info": FAULT_INFO_SIZE}
    assert "transitions" in outputs
    assert station_interface_sizes(station) == (N, C)
    # the station makes its own bus and pumps it
    assert station.lcm.get_lcm_url() == "memq://ports"
    assert any(isinstance(s, LcmInterfaceSystem) for s in station.GetSystems())


def test_the_paper_robot_gets_its_actuator_order_rated_currents_and_speed_limits():
    description = load_robot_description("sarcos_lower_body")
    station = make_hardware_station(description, lcm="memq://sarcos")
    plant, _ = make_robot_plant(description)
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    assert station.robot.joint_names == tuple(j.name() for j in joints)
    assert station.decoder.joint_names == station.robot.joint_names
    assert station_interface_sizes(station) == (14, 2)
    # models/sarcos_lower_body_hydraulics.yaml: Moog Series 30, 10 mA; URDF: 6 rad/s
    np.testing.assert_array_equal(station.supervisor.rated_current, np.full(14, 10.0))
    np.testing.assert_array_equal(station.supervisor.velocity_limit, np.full(14, 6.0))


def test_a_robot_without_hydraulics_file_needs_its_rated_current():
    description = load_robot_description("mini_biped")
    with pytest.raises(ValueError, match="rated_current"):
        make_hardware_station(description, lcm="memq://mini")
    config = HardwareStationConfig(supervisor=SafetySupervisorConfig(rated_current=[8.0]))
    station = make_hardware_station(description, config, lcm="memq://mini")
    np.testing.assert_array_equal(station.supervisor.rated_current, np.full(12, 8.0))


@pytest.mark.parametrize("config,match", [
    (dict(lcm_bus="robot"), "lcm_bus"),
    (dict(status_channel="X", command_channel="X"), "differ"),
    (dict(command_channel=""), "command_channel"),
    (dict(first_status_timeout=0.0), "first_status_timeout"),
    (dict(lcm_buses={"default": DrakeLcmParams(lcm_url=LcmBuses.kLcmUrlMemqNull)}), "null"),
    (dict(supervisor=SafetySupervisorConfig(status_timeout=-1.0)), "status_timeout"),
])
def test_configuration_errors(config, match):
    with pytest.raises(ValueError, match=match):
        make_hardware_station(ROBOT, HardwareStationConfig(**config))


def test_config_loads_from_yaml_with_drakes_lcm_bus_schema():
    config = yaml_load_typed(schema=HardwareStationConfig, data="""
lcm_buses:
  default: {lcm_url: "memq://from_yaml", channel_suffix: "_A"}
status_channel: S
command_channel: K
supervisor: {status_timeout: 0.015, velocity_limit_samples: 2}
""")
    station = make_hardware_station(ROBOT, config, control_period=2e-3)
    assert station.lcm.get_lcm_url() == "memq://from_yaml"
    assert station.supervisor.status_timeout == 0.015
    assert station.control_period == 2e-3 and station.encoder.publish_period == 2e-3
    # the channel suffix is applied by DrakeLcm on both sides (S -> S_A)
    context = station.CreateDefaultContext()
    station.GetInputPort("valve_command").FixValue(context, np.zeros(N))
    simulator = Simulator(station, context)
    station.lcm.Publish("S", _status(1).encode())
    simulator.AdvanceTo(DT)
    info = station.GetOutputPort("status_info").Eval(context)
    assert info[StatusInfo.VALID] == 1 and info[StatusInfo.SEQUENCE] == 1


def test_wrong_lcm_argument_is_a_clear_error():
    with pytest.raises(ValueError, match="lcm must be"):
        make_hardware_station(ROBOT, lcm=3)


def test_make_station_builds_the_hardware_station_for_hardware_true():
    from hid_drake.diagrams.scenario import HardwareScenario, Scenario
    scenario = Scenario(hardware=HardwareScenario(enabled=True, station=HardwareStationConfig(
        lcm_buses={"default": DrakeLcmParams(lcm_url="memq://scenario")})))
    station = make_station(scenario)
    assert isinstance(station, HardwareStation) and station.get_name() == "station"
    assert station.lcm.get_lcm_url() == "memq://scenario"


def test_make_station_builds_the_simulated_station_otherwise():
    from hid_drake.diagrams.scenario import Scenario
    station = make_station(Scenario(experiment=ExperimentScenario(meshcat=False)))
    assert not isinstance(station, HardwareStation) and station.get_name() == "station"
    assert station_interface_sizes(station) == (14, 2)
    assert station.HasOutputPort("true_state")


def test_the_scenario_selects_the_hardware_station_from_yaml(tmp_path):
    from hid_drake.diagrams.scenario import Scenario, load_scenario
    path = tmp_path / "robot.yaml"
    path.write_text("""hardware:
  enabled: true
  station:
    lcm_buses: {default: {lcm_url: "memq://scenario_yaml"}}
    supervisor: {status_timeout: 0.01}
""")
    scenario = load_scenario(path)
    assert scenario.hardware.enabled and scenario.hardware.station.supervisor.status_timeout == 0.01
    station = make_station(scenario)
    assert isinstance(station, HardwareStation)
    assert station.lcm.get_lcm_url() == "memq://scenario_yaml"
    assert station.supervisor.status_timeout == 0.01
    assert Scenario().hardware.enabled is False and Scenario() == Scenario()
    path.write_text("hardware: {station: {lcm_bus: robot}}\n")
    with pytest.raises(ValueError, match="lcm_bus 'robot'"):
        load_scenario(path)


# ---------------------------------------------------------- the station on its own


def _status(sequence, q=None, v=None, command_sequence=0, **overrides):
    q = np.full(N, 0.1) if q is None else q
    v = np.zeros(N) if v is None else v
    msg = make_status_message(NAMES, q, v, np.zeros(N), IMU_AT_REST, STANDING_WRENCHES,
                              utime=1000 * sequence, sequence=sequence,
                              command_sequence=command_sequence)
    for name, value in overrides.items():
        setattr(msg, name, value)
    return msg


def test_only_off_before_the_first_valid_status_then_run():
    lcm, builder, station = _hardware_alone("memq://hardware_off")
    currents = builder.AddSystem(ConstantVectorSource([5.0, -5.0, 20.0, 1.0]))
    builder.Connect(currents.get_output_port(), station.GetInputPort("valve_command"))
    commands = []
    lcm.Subscribe(DEFAULT_COMMAND_CHANNEL,
                  lambda data: commands.append(lcmt_hydraulic_robot_command.decode(data)))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    for step in range(12):
        if step == 3:  # malformed: not a valid first status
            lcm.Publish(DEFAULT_STATUS_CHANNEL, _status(1, q=[np.nan] * N).encode())
        if step == 6:
            lcm.Publish(DEFAULT_STATUS_CHANNEL, _status(2).encode())
        simulator.AdvanceTo((step + 1) * DT)
    lcm.HandleSubscriptions(0)
    # commands at 0.5 .. 11.5 ms; the status published before the step from 6 ms is
    # decoded at 6 ms, so the command of 6.5 ms is the first RUN one (clamped to the
    # rated current)
    assert [c.sequence for c in commands] == list(range(1, 13))
    assert [c.utime for c in commands] == [1000 * k + 500 for k in range(12)]
    for c in commands:
        if c.utime < 6500:
            assert c.mode == OFF and list(c.valve_current) == [0.0] * N
        else:
            assert c.mode == RUN and list(c.valve_current) == [5.0, -5.0, 10.0, 1.0]


def test_wait_for_first_status_skips_malformed_ones_and_times_out():
    station = make_hardware_station(ROBOT, lcm="memq://wait")
    with pytest.raises(TimeoutError, match="no well-formed status on HID_ROBOT_STATUS"):
        station.wait_for_first_status(timeout=0.02)
    station.lcm.Publish(DEFAULT_STATUS_CHANNEL, _status(3, q=[np.nan] * N).encode())
    station.lcm.Publish(DEFAULT_STATUS_CHANNEL, _status(4, num_feet=1,
                                                        foot_wrench=[[0.0] * 6]).encode())
    station.lcm.Publish(DEFAULT_STATUS_CHANNEL, _status(5).encode())
    station.lcm.Publish(DEFAULT_STATUS_CHANNEL, _status(6).encode())
    first = station.wait_for_first_status(timeout=1.0)
    assert first.sequence == 5


def test_initial_status_is_what_the_controller_initialises_from():
    """The controller's initialization event (a discrete one, as the estimator's and the
    torque loop's) sees the initial status, and the supervisor runs from t0."""
    lcm, builder, station = _hardware_alone("memq://initial")
    controller = builder.AddSystem(PdValveController(Q_TARGET, kp=KP))
    connect_station_and_controller(builder, station, controller)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0 = np.array([0.3, -0.1, 0.2, 0.05])
    first = _status(40, q=q0)
    station.set_initial_status(context, first)
    commands = []
    lcm.Subscribe(DEFAULT_COMMAND_CHANNEL,
                  lambda data: commands.append(lcmt_hydraulic_robot_command.decode(data)))
    simulator.Initialize()
    station_context = station.GetMyContextFromRoot(context)
    np.testing.assert_array_equal(station.GetOutputPort("joint_position").Eval(station_context), q0)
    info = station.GetOutputPort("status_info").Eval(station_context)
    assert info[StatusInfo.VALID] == 1 and info[StatusInfo.SEQUENCE] == 40
    assert info[StatusInfo.RECEIPT_TIME] == 0.0
    np.testing.assert_allclose(controller.get_output_port().Eval(
        controller.GetMyContextFromRoot(context)), KP * (Q_TARGET - q0), rtol=1e-15)
    # the same status arriving over LCM is not examined again; the first command is RUN
    lcm.Publish(DEFAULT_STATUS_CHANNEL, first.encode())
    simulator.AdvanceTo(2 * DT)
    lcm.HandleSubscriptions(0)
    info = station.GetOutputPort("status_info").Eval(station_context)
    assert info[StatusInfo.ACCEPTED] == 1 and info[StatusInfo.REJECTED] == 0
    assert commands[0].mode == RUN
    np.testing.assert_allclose(commands[0].valve_current, KP * (Q_TARGET - q0), rtol=1e-15)


# ----------------------------------------------------------------- safety in the loop


class _Network:
    """Between the stand-in (wire channels) and the hardware station (default channels).

    ``status_policy(msg)`` / ``command_policy(msg)`` return the messages to deliver now (the
    message, a changed one, nothing, or held ones); None: deliver as is."""

    def __init__(self, lcm, status_policy=None, command_policy=None):
        self.lcm = lcm
        lcm.Subscribe(WIRE_STATUS, lambda data: self._forward(
            lcmt_hydraulic_robot_status.decode(data), status_policy, DEFAULT_STATUS_CHANNEL))
        lcm.Subscribe(DEFAULT_COMMAND_CHANNEL, lambda data: self._forward(
            lcmt_hydraulic_robot_command.decode(data), command_policy, WIRE_COMMAND))

    def _forward(self, msg, policy, channel):
        for m in ([msg] if policy is None else policy(msg)):
            self.lcm.Publish(channel, m.encode())


class _Loop:
    """LcmLoopbackStation(fake robot) + PdValveController, with a _Network in between."""

    def __init__(self, url, status_policy=None, command_policy=None, controller=None,
                 supervisor=None, command_timeout=0.020, robot=ROBOT, q0=None,
                 hold_stiffness=0.0, hold_damping=0.0):
        """The robot's safe state is zero current unless hold gains are given."""
        supervisor = supervisor or SafetySupervisorConfig(status_timeout=TIMEOUT)
        hardware_config = HardwareStationConfig(supervisor=supervisor)
        stand_in_config = RobotStandInConfig(status_channel=WIRE_STATUS,
                                             command_channel=WIRE_COMMAND,
                                             command_timeout=command_timeout,
                                             hold_stiffness=[hold_stiffness],
                                             hold_damping=[hold_damping])
        builder = DiagramBuilder()
        self.station = builder.AddSystem(make_lcm_loopback_station(
            make_fake_station(q0=q0, speed_per_ma=SPEED_PER_MA), robot, hardware_config,
            stand_in_config, lcm_url=url, controller_id=CONTROLLER_ID, robot_id=ROBOT_ID))
        self.network = _Network(self.station.lcm, status_policy, command_policy)
        self.controller = builder.AddSystem(controller or PdValveController(Q_TARGET, kp=KP))
        connect_station_and_controller(builder, self.station, self.controller)
        self.loggers = {name: LogVectorOutput(self.station.GetOutputPort(name), builder,
                                              publish_period=DT)
                        for name in ("joint_position", "joint_velocity", "status_info",
                                     "supervisor_status", "true_state", "applied_valve_command",
                                     "command_info")}
        self.loggers["controller_command"] = LogVectorOutput(
            self.controller.get_output_port(), builder, publish_period=DT)
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.reset(0.0)
        self.simulator.Initialize()

    def reset(self, value):
        self.station.GetInputPort("reset").FixValue(
            self.station.GetMyMutableContextFromRoot(self.context), [value])

    def run(self, t):
        self.simulator.AdvanceTo(t)

    def log(self, name):
        log = self.loggers[name].FindLog(self.context)
        return log.sample_times(), log.data()

    def transitions(self):
        station_context = self.station.GetMyContextFromRoot(self.context)
        return tuple(self.station.GetOutputPort("transitions").Eval(station_context))

    def assert_controller_saw_only_real_readings(self):
        """Every joint_position / joint_velocity the controller read is one the robot had."""
        _, true = self.log("true_state")
        _, seen_q = self.log("joint_position")
        _, seen_v = self.log("joint_velocity")
        seen = np.vstack([seen_q, seen_v])
        assert np.isfinite(seen).all()
        real = {tuple(column) for column in true.T}
        assert all(tuple(column) in real for column in seen.T)

    def assert_robot_only_got_supervised_commands(self):
        """Applied currents are finite, within the rated current, and each is zero or a
        (clamped) command of the controller."""
        _, applied = self.log("applied_valve_command")
        _, commanded = self.log("controller_command")
        assert np.isfinite(applied).all() and (np.abs(applied) <= RATED).all()
        allowed = {tuple(np.clip(column, -RATED, RATED)) for column in commanded.T}
        allowed.add(tuple(np.zeros(N)))
        assert all(tuple(column) in allowed for column in applied.T)


def _expected_q(currents_by_robot_update):
    """Closed form of the fake robot: q[k+1] = q[k] + h * 0.2 * i[k]."""
    return np.cumsum(DT * SPEED_PER_MA * np.asarray(currents_by_robot_update), axis=0)


def _direct_loop_states(duration):
    """The fake robot and the same controller wired directly (no LCM)."""
    builder = DiagramBuilder()
    station = builder.AddSystem(make_fake_station(speed_per_ma=SPEED_PER_MA))
    controller = builder.AddSystem(PdValveController(Q_TARGET, kp=KP))
    connect_station_and_controller(builder, station, controller)
    log = LogVectorOutput(station.GetOutputPort("true_state"), builder, publish_period=DT)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    return log.FindLog(simulator.get_context()).data()


def test_clean_loop_follows_the_closed_form_and_the_direct_wiring():
    loop = _Loop("memq://loop_clean")
    loop.run(0.05)
    t, true = loop.log("true_state")
    _, applied = loop.log("applied_valve_command")
    _, commanded = loop.log("controller_command")
    # the robot's update at t applies what the controller computed at t - 1 ms (published
    # at t - 0.5 ms), as with a direct wire; nothing at t = 0 (no command yet)
    np.testing.assert_array_equal(applied[:, 0], np.zeros(N))
    np.testing.assert_array_equal(applied[:, 1:], commanded[:, 1:])
    # q(t_k) = sum of h * 0.2 * i over the robot's updates before t_k
    q = np.vstack([np.zeros(N), _expected_q(applied.T[:-1])]).T
    np.testing.assert_allclose(true[:N], q, rtol=0, atol=1e-15)
    # the controller reads at t the robot's state at t (sampled after its update at t - 1)
    _, seen_q = loop.log("joint_position")
    np.testing.assert_array_equal(seen_q, true[:N])
    # the same trajectory as the direct wiring, but for the missing command at t = 0
    direct = _direct_loop_states(0.05)
    np.testing.assert_allclose(true[:N, 1:] - true[:N, 1:2], direct[:N, :-1] - direct[:N, :1],
                               rtol=0, atol=1e-15)
    _, supervisor = loop.log("supervisor_status")
    assert (supervisor[SupervisorStatus.MODE] == RUN).all()
    assert loop.transitions()[0].reason == R.FIRST_VALID_STATUS
    assert loop.transitions()[0].time == 0.0
    loop.assert_controller_saw_only_real_readings()


MALFORMED = {
    "nan_position": dict(joint_position=[np.nan] * N),
    "inf_force": dict(load_cell_force=[np.inf] + [0.0] * (N - 1)),
    "wrong_size": dict(num_joints=N + 1, joint_name=list(NAMES) + ["x"],
                       joint_position=[666.0] * (N + 1), joint_velocity=[666.0] * (N + 1),
                       load_cell_force=[666.0] * (N + 1)),
    "one_foot_missing": dict(num_feet=C - 1, foot_wrench=[[666.0] * 6] * (C - 1)),
    "wrong_joint_order": dict(joint_name=list(reversed(NAMES))),
    "quaternion_off_unit": dict(imu_orientation=[2.0, 0.0, 0.0, 0.0]),
}


@pytest.mark.parametrize("kind", sorted(MALFORMED))
def test_malformed_statuses_are_rejected_and_never_reach_the_controller(kind):
    corrupted = set(range(10, 40, 3))   # sequence numbers turned malformed on the wire

    def corrupt(msg):
        if msg.sequence in corrupted:
            for name, value in MALFORMED[kind].items():
                setattr(msg, name, value)
        return [msg]

    loop = _Loop(f"memq://loop_malformed_{kind}", status_policy=corrupt)
    loop.run(0.06)
    _, info = loop.log("status_info")
    final = info[:, -1]
    assert final[StatusInfo.MALFORMED] == len(corrupted)
    assert final[StatusInfo.SEQUENCE_GAPS] == len(corrupted)
    assert final[StatusInfo.OUT_OF_ORDER] == 0
    # isolated losses keep the stream fresh: the supervisor stays in RUN
    _, supervisor = loop.log("supervisor_status")
    assert (supervisor[SupervisorStatus.MODE] == RUN).all()
    assert supervisor[SupervisorStatus.REJECTED_STATUSES, -1] == len(corrupted)
    loop.assert_controller_saw_only_real_readings()
    loop.assert_robot_only_got_supervised_commands()


def test_stalled_status_stream_damps_at_the_timeout_latches_and_resets():
    stall = (0.030, 0.060)  # statuses sampled in [30, 60) ms are lost

    def stall_policy(msg):
        return [] if stall[0] * 1e6 <= msg.utime < stall[1] * 1e6 else [msg]

    loop = _Loop("memq://loop_stall", status_policy=stall_policy)
    loop.run(0.100)
    # last status before the stall: published (and decoded) at 29.5 ms; DAMP is committed
    # at the first control tick (1 ms grid) where its age exceeds the timeout
    last = 0.0295
    damp = loop.transitions()[1]
    assert (damp.from_mode, damp.to_mode, damp.reason) == (RUN, DAMP, R.STATUS_TIMEOUT)
    assert damp.time == pytest.approx(np.ceil((last + TIMEOUT) / DT) * DT, abs=1e-12)
    t, applied = loop.log("applied_valve_command")
    _, info = loop.log("command_info")
    # the supervisor's output shows DAMP as soon as the age exceeds the timeout, so the
    # command published half a period before the commit is DAMP (zero current: damping
    # gain 0); the valves have it from then on
    damped = t >= damp.time - 0.5 * DT
    assert (applied[:, damped] == 0).all() and (applied[:, t < damp.time - DT] != 0).any()
    assert (info[CommandInfo.APPLIED_MODE, damped] == DAMP).all()
    # the robot stops: its position stays where it was
    _, true = loop.log("true_state")
    after = t >= damp.time
    assert (true[:N, after] == true[:N, after][:, :1]).all()
    # statuses are back from 60 ms: DAMP is latched
    _, supervisor = loop.log("supervisor_status")
    assert (supervisor[SupervisorStatus.MODE, t > damp.time + 0.5 * DT] == DAMP).all()
    assert supervisor[SupervisorStatus.STATUS_AGE, -1] == pytest.approx(0.5 * DT, abs=1e-12)
    # a reset edge returns to RUN at the next control tick
    loop.reset(1.0)
    loop.run(0.110)
    rerun = loop.transitions()[2]
    assert (rerun.from_mode, rerun.to_mode, rerun.reason) == (DAMP, RUN, R.RESET)
    assert rerun.time == pytest.approx(0.100, abs=1e-12)
    t, applied = loop.log("applied_valve_command")
    assert (applied[:, t > 0.1025] != 0).any()
    loop.assert_controller_saw_only_real_readings()
    loop.assert_robot_only_got_supervised_commands()


def test_dropped_and_reordered_statuses_are_counted_and_old_ones_never_applied():
    dropped = {12, 13, 20}
    held = []

    def network(msg):
        if msg.sequence in dropped:
            return []
        if msg.sequence == 30:       # 30 is held back ...
            held.append(msg)
            return []
        if msg.sequence == 32:       # ... and delivered instead of 32
            return [held.pop()]
        return [msg]

    loop = _Loop("memq://loop_reorder", status_policy=network)
    loop.run(0.05)
    _, info = loop.log("status_info")
    final = info[:, -1]
    assert final[StatusInfo.OUT_OF_ORDER] == 1
    assert final[StatusInfo.MALFORMED] == 0
    # 12, 13, 20, 30 (skipped when 31 came), 32 (dropped in favour of 30)
    assert final[StatusInfo.SEQUENCE_GAPS] == 5
    sequence = info[StatusInfo.SEQUENCE]
    assert (np.diff(sequence) >= 0).all()
    assert not np.isin(sequence, [12, 13, 20, 30, 32]).any()
    # every joint moves towards its target monotonically: the controller never reads a
    # reading older than one it has read
    _, seen_q = loop.log("joint_position")
    direction = np.sign(Q_TARGET)[:, None]
    assert (np.diff(seen_q * direction, axis=1) >= 0).all()
    loop.assert_controller_saw_only_real_readings()


def test_too_many_sequence_gaps_damp_when_configured():
    loop = _Loop("memq://loop_gaps", status_policy=lambda m: [] if m.sequence % 4 == 0 else [m],
                 supervisor=SafetySupervisorConfig(status_timeout=TIMEOUT, max_sequence_gaps=3))
    loop.run(0.03)
    damp = loop.transitions()[1]
    assert (damp.to_mode, damp.reason) == (DAMP, R.SEQUENCE_GAPS)
    # gaps 4, 8, 12, 16: the 4th is seen with status 17 (published and decoded at 15.5 ms)
    # and committed at the next control tick
    assert damp.time == pytest.approx(0.016, abs=1e-12)


@pytest.mark.parametrize("damping_gain", [0.0, 2.0])
def test_velocity_runaway_damps_after_n_samples_and_the_robot_brakes(damping_gain):
    runaway = 0.020
    samples = 3
    controller = PdValveController(Q_TARGET, kp=KP, runaway_time=runaway, runaway_current=30.0)
    loop = _Loop(f"memq://loop_runaway_{damping_gain}", controller=controller,
                 supervisor=SafetySupervisorConfig(status_timeout=TIMEOUT,
                                                   velocity_limit_samples=samples,
                                                   damping_gain=[damping_gain]))
    loop.run(0.070)
    damp = loop.transitions()[1]
    assert (damp.from_mode, damp.to_mode, damp.reason) == (RUN, DAMP, R.VELOCITY_LIMIT)
    # the statuses the controller side decoded, with their receipt times
    t, info = loop.log("status_info")
    _, seen_v = loop.log("joint_velocity")
    over = (np.abs(seen_v) > VELOCITY_LIMIT).any(axis=0)
    # sample-and-hold log at 1 ms: the k-th column is what was decoded at t_k - 1 ms
    first_over = t[np.argmax(over)] - DT
    # DAMP when the N-th consecutive over-limit status is committed (receipt + 1 period)
    assert damp.time == pytest.approx(first_over + (samples - 1) * DT + DT, abs=1e-12)
    # runaway command (30 mA) clamped to 10 mA: v = 2 rad/s > 1.5 rad/s
    assert seen_v[:, over].max() == pytest.approx(RATED * SPEED_PER_MA)
    # after DAMP: currents = clip(-gain v_seen): the robot brakes to rest
    t_applied, applied = loop.log("applied_valve_command")
    _, true = loop.log("true_state")
    late = t_applied > 0.065  # gain 2: |v| shrinks by 0.2 x 2 = 0.4 per 3 ms round trip
    if damping_gain == 0:
        assert (applied[:, t_applied > damp.time + 1.5 * DT] == 0).all()
    assert np.abs(true[N:, late]).max() < 1e-3
    assert np.abs(true[N:, t_applied < runaway]).max() < VELOCITY_LIMIT
    # the controller keeps asking for 30 mA; the robot never gets more than the rated 10
    _, commanded = loop.log("controller_command")
    assert (commanded[:, t_applied > runaway + DT] == 30.0).all()
    assert np.abs(applied).max() <= RATED
    loop.assert_controller_saw_only_real_readings()


def test_damp_currents_oppose_the_velocity_seen():
    """DAMP with a gain: each applied current is clip(-gain v) of the velocity in the status
    the supervisor had when the command was made (decoded 1 ms before it was sent)."""
    gain = 2.0
    controller = PdValveController(Q_TARGET, kp=KP, runaway_time=0.010, runaway_current=30.0)
    loop = _Loop("memq://loop_damp_gain", controller=controller,
                 supervisor=SafetySupervisorConfig(status_timeout=TIMEOUT, damping_gain=[gain]))
    loop.run(0.040)
    damp_time = loop.transitions()[1].time
    t, applied = loop.log("applied_valve_command")
    _, seen_v = loop.log("joint_velocity")
    # the robot's update at t applies the command published at t - 1 ms, which the
    # supervisor computed from the status decoded at t - 2 ms (logged at t - 1 ms)
    k = np.flatnonzero(t > damp_time + 1.5 * DT)
    np.testing.assert_allclose(applied[:, k], np.clip(-gain * seen_v[:, k - 1], -RATED, RATED),
                               rtol=0, atol=1e-15)


def test_dropped_commands_and_a_command_stall_trip_the_robot_watchdog():
    stall = (0.030, 0.060)

    def network(msg):
        if msg.sequence in (5, 6, 9):
            return []
        return [] if stall[0] * 1e6 <= msg.utime < stall[1] * 1e6 else [msg]

    loop = _Loop("memq://loop_command_stall", command_policy=network, command_timeout=0.0107)
    loop.run(0.080)
    t, info = loop.log("command_info")
    _, applied = loop.log("applied_valve_command")
    final = info[:, -1]
    # 5, 6, 9 and the 30 commands of [30, 60) ms (published at 30.5 .. 59.5 ms)
    assert final[CommandInfo.SEQUENCE_GAPS] == 3 + 30
    assert final[CommandInfo.WATCHDOG_TRIPS] == 1
    # the last command before the stall (sent and received at 29.5 ms): zero current once
    # it is older than 10.7 ms, until the first command after the stall (60.5 ms)
    tripped = (t > 0.0295 + 0.0107) & (t <= 0.0605)
    assert tripped.sum() == 20
    assert (applied[:, tripped] == 0).all()
    assert (info[CommandInfo.TIMED_OUT, tripped] == 1).all()
    assert (info[CommandInfo.APPLIED_MODE, tripped] == OFF).all()
    assert (applied[:, t > 0.0605] != 0).any()
    # the dropped single commands: the robot held the previous one
    assert (info[CommandInfo.TIMED_OUT, t < 0.0295] == 0).all()


def test_same_diagram_same_context_gives_identical_runs():
    a = _Loop("memq://loop_repeat_a")
    b = _Loop("memq://loop_repeat_b")
    a.run(0.03)
    b.run(0.03)
    for name in ("true_state", "applied_valve_command", "status_info", "supervisor_status"):
        np.testing.assert_array_equal(a.log(name)[1], b.log(name)[1])


def test_both_sides_on_a_bus_made_by_apply_lcm_bus_config():
    """Drake's own bus set-up: ApplyLcmBusConfig in the top-level builder, the stand-in and
    the station find the bus in its LcmBuses (and leave the pumping to it)."""
    builder = DiagramBuilder()
    buses = ApplyLcmBusConfig({"default": DrakeLcmParams(lcm_url="memq://apply_bus")}, builder)
    stand_in = builder.AddSystem(make_robot_stand_in(make_fake_station(), NAMES, lcm=buses))
    station = builder.AddSystem(make_hardware_station(ROBOT, lcm=buses))
    assert not any(isinstance(s, LcmInterfaceSystem) for s in station.GetSystems())
    builder.Connect(stand_in.GetOutputPort("status_message"),
                    station.GetInputPort("initial_status"))
    controller = builder.AddSystem(PdValveController(Q_TARGET, kp=KP))
    connect_station_and_controller(builder, station, controller)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.010)
    context = simulator.get_context()
    # the initial status and those of 0.5 .. 9.5 ms; the commands of 0.5 .. 9.5 ms
    info = station.GetOutputPort("status_info").Eval(station.GetMyContextFromRoot(context))
    assert info[StatusInfo.ACCEPTED] == 11 and info[StatusInfo.SEQUENCE_GAPS] == 0
    assert info[StatusInfo.REJECTED] == 0
    commands = stand_in.GetOutputPort("command_info").Eval(stand_in.GetMyContextFromRoot(context))
    assert commands[CommandInfo.ACCEPTED] == 10
    applied = stand_in.GetOutputPort("applied_valve_command").Eval(
        stand_in.GetMyContextFromRoot(context))
    assert (applied != 0).all()


# ------------------------------------------------------------ statistics and latency


def test_message_headers_read_by_the_monitor_match_the_decoded_fields():
    from hid_drake.experiments.lcm_loopback import _COMMAND_HEADER, _STATUS_HEADER
    status = _status(77, command_sequence=5)
    status.utime = 123456789
    assert _STATUS_HEADER.unpack_from(status.encode(), 8) == (123456789, 77, 5)
    command = lcmt_hydraulic_robot_command()
    command.utime, command.sequence, command.num_joints = 987654321, 42, 2
    command.valve_current, command.mode = [1.0, 2.0], int(RUN)
    assert _COMMAND_HEADER.unpack_from(command.encode(), 8) == (987654321, 42)


def test_statistics_and_end_to_end_latency_of_a_faulty_loop():
    from hid_drake.experiments.lcm_loopback import LcmTrafficMonitor, lcm_statistics
    corrupted = {10, 20}

    def network(msg):
        if msg.sequence in corrupted:
            msg.joint_position = [np.nan] * N
        return [msg]

    loop = _Loop("memq://loop_statistics", status_policy=network)
    # the hardware side's traffic (what a monitor next to the controller sees)
    monitor = LcmTrafficMonitor(loop.station.lcm, DEFAULT_STATUS_CHANNEL, DEFAULT_COMMAND_CHANNEL)
    loop.run(0.030)
    stats = lcm_statistics(loop.station, loop.context, monitor)
    # statuses 2 .. 31 and commands 1 .. 30, published at 0.5 .. 29.5 ms (status 1 is the
    # one given at initialization, not sent)
    assert stats["status_messages"] == 30 and stats["command_messages"] == 30
    assert stats["statuses"] == {"accepted": 29, "rejected": 2, "malformed": 2,
                                 "out_of_order": 0, "foreign": 0, "dropped": 2, "relocks": 0}
    assert stats["commands"] == {"accepted": 30, "rejected": 0, "foreign": 0, "dropped": 0,
                                 "watchdog_trips": 0}
    assert stats["controller_id"] == CONTROLLER_ID and stats["robot_id"] == ROBOT_ID
    assert 0 < stats["command_lag"] <= 3
    assert stats["safe_mode_entries"] == 0 and stats["mode"] == "run"
    assert stats["transitions"] == [{"time_s": 0.0, "from": "off", "to": "run",
                                     "reason": "first_valid_status"}]
    # command k, published at (k - 0.5) ms, is applied by the robot's update at k ms; the
    # status published at (k + 1.5) ms is the first to name it: 2 ms, for every command
    latency = stats["end_to_end_latency_ms"]
    assert latency["median"] == pytest.approx(2.0) and latency["max"] == pytest.approx(2.0)
    # statuses 4 .. 31 name commands 1 .. 28 (the monitor reads every status's header,
    # malformed or not: the latency is the link's)
    assert latency["samples"] == 28
    np.testing.assert_allclose(monitor.latencies, 2e-3, rtol=0, atol=1e-12)
    assert (monitor.wall_latencies > 0).all()
    json_ready = __import__("json").dumps(stats)
    assert "end_to_end_latency_wall_ms" in json_ready


# ----------------------------------------------------------------------------- CLI


def _one_error_line(capsys, argv, *expected):
    from hid_drake.cli import main
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    for text in expected:
        assert text in err[0], (text, err[0])


@pytest.mark.parametrize("argv,expected", [
    (["lcm-loopback", "--lcm-url", "udpm://239.255.76.67:7667"], "needs a memq:// URL"),
    (["hardware", "--lcm-url", "robot.local"], "expected an LCM URL"),
    (["hardware"], "--lcm-url"),
    (["robot-sim", "--lcm-url", "memq://x", "--realtime-rate", "0"], "--realtime-rate"),
    (["hardware", "--lcm-url", "memq://x", "--robot", "no_such_robot"], "--robot no_such_robot"),
])
def test_cli_lcm_usage_errors(capsys, argv, expected):
    _one_error_line(capsys, argv, expected)


def _fake_controller_module(monkeypatch):
    """A controller_stack stand-in for sarcos_lower_body (14 joints, 2 feet): PD valves."""
    from pydrake.systems.primitives import PassThrough

    def make_controller_stack(scenario, description):
        builder = DiagramBuilder()
        controller = builder.AddSystem(PdValveController(np.zeros(14), kp=1.0, c=2))
        for i in range(controller.num_input_ports()):
            port = controller.get_input_port(i)
            builder.ExportInput(port, port.get_name())
        com = builder.AddSystem(PassThrough(9))
        builder.ExportInput(com.get_input_port(), "com_reference")
        builder.ExportOutput(controller.get_output_port(), "valve_command")
        return types.SimpleNamespace(diagram=builder.Build())

    monkeypatch.setattr("hid_drake.diagrams.controller.make_controller_stack",
                        make_controller_stack)


def test_cli_hardware_starts_from_the_first_status_and_damps_when_the_robot_goes_silent(
        capsys, monkeypatch):
    """One status, then nothing: RUN at t0, DAMP when the status is 20 ms old; exit 1."""
    import json

    from hid_drake.cli import main
    _robot_answering_once(monkeypatch, "memq://cli_hardware")
    code = main(["hardware", "--lcm-url", "memq://cli_hardware", "--duration", "0.05",
                 "--realtime-rate", "1000", "--quiet", "--first-status-timeout", "1",
                 "--no-wall-clock-deadline"])
    captured = capsys.readouterr()
    assert captured.out.startswith("{"), (code, captured.err)
    stats = json.loads(captured.out)
    assert code == 1
    assert [(t["to"], t["reason"]) for t in stats["transitions"]] == [
        ("run", "first_valid_status"), ("damp", "status_timeout")]
    # each transition printed when it happened, and why the exit code is 1
    err = captured.err.splitlines()
    assert any(line.startswith("supervisor: t = 0.000 s") and "off -> run (first_valid_status)"
               in line for line in err), err
    assert any("run -> damp (status_timeout)" in line for line in err), err
    assert any(line.startswith("hardware: entered damp at t = 0.021 s: status_timeout: no valid "
                               "status") for line in err), err
    assert list(stats["end_to_end_latency_ms"]) == ["unavailable"]
    assert "two processes" in stats["end_to_end_latency_ms"]["unavailable"]
    # the status was received at t0; the default timeout is 20 ms (damp at the first
    # control tick where its age exceeds it)
    assert stats["transitions"][1]["time_s"] == pytest.approx(0.021, abs=1.5e-3)
    # commands at 0 .. 50 ms; the last one is not pumped (seen) before the run ends
    assert stats["statuses"]["accepted"] == 1 and stats["command_messages"] == 50


def _robot_answering_once(monkeypatch, url, imu=IMU_AT_REST):
    """The fake controller, and a robot that sends one status when the station listens
    (joints at zero: straight legs)."""
    _fake_controller_module(monkeypatch)
    lcm = DrakeLcm(url)
    monkeypatch.setattr("hid_drake.diagrams.hardware.make_lcm",
                        lambda buses, bus, lcm_url=None: (lcm, LcmBuses()))
    names = robot_interface(load_robot_description("sarcos_lower_body")).joint_names
    status = make_status_message(names, np.zeros(14), np.zeros(14), np.zeros(14), imu,
                                 np.zeros(12), utime=5, sequence=1)
    wait = HardwareStation.wait_for_first_status

    def robot_answers_once(station, timeout=None):
        # memq drops a message nobody subscribes to: publish once the station listens
        lcm.Publish(DEFAULT_STATUS_CHANNEL, status.encode())
        return wait(station, timeout)

    monkeypatch.setattr(HardwareStation, "wait_for_first_status", robot_answers_once)


def test_cli_hardware_damps_on_wall_clock_overruns_and_says_so(capsys, monkeypatch):
    """At --realtime-rate 1000 a 1 ms tick has 1 us of wall time: every tick overruns (> 2
    us), and the first gap is longer than --max-tick-gap / rate = 20 us: a deadline fault
    at the tick at 1 ms, committed by the supervisor at 2 ms (long before the 20 ms status
    timeout)."""
    import json

    from hid_drake.cli import main
    _robot_answering_once(monkeypatch, "memq://cli_deadline")
    code = main(["hardware", "--lcm-url", "memq://cli_deadline", "--duration", "0.03",
                 "--realtime-rate", "1000", "--quiet", "--first-status-timeout", "1"])
    captured = capsys.readouterr()
    stats = json.loads(captured.out)
    assert code == 1
    assert [(t["to"], t["reason"]) for t in stats["transitions"]] == [
        ("run", "first_valid_status"), ("damp", "deadline")]
    assert stats["transitions"][1]["time_s"] == pytest.approx(0.002, abs=1e-9)
    wall = stats["wall_clock"]
    assert wall["overruns"] == wall["ticks"] - 1 and sum(wall["gap_histogram_ms"].values()) \
        == wall["ticks"] - 1
    err = captured.err
    assert "wall clock: tick gap" in err and "hardware: entered damp at t = 0.002 s" in err
    assert "overran the wall-clock budget" in err


def test_the_base_height_above_the_soles_by_leg_kinematics():
    from hid_drake.diagrams.hardware import base_height_above_soles
    description = load_robot_description("sarcos_lower_body")
    names = robot_interface(description).joint_names
    standing = np.array([description.standing_joint_positions.get(n, 0.0) for n in names])
    # the standing pose puts the soles on z = 0 (robots.py): the base's z is the height
    assert base_height_above_soles(description) == pytest.approx(
        description.standing_base_position[2], rel=1e-12)

    def status(q, quaternion=(1.0, 0.0, 0.0, 0.0)):
        return make_status_message(names, q, np.zeros(14), np.zeros(14),
                                   np.concatenate([quaternion, IMU_AT_REST[4:]]), np.zeros(12),
                                   utime=1, sequence=1)

    assert base_height_above_soles(description, status(standing)) == pytest.approx(
        description.standing_base_position[2], rel=1e-12)
    crouch = standing.copy()
    for side in "lr":
        crouch[names.index(f"{side}_knee_flexion")] = 1.6
    low = base_height_above_soles(description, status(crouch))
    assert low < 0.9 * description.standing_base_position[2]
    # lying on its back: the base is about level with the feet
    lying = base_height_above_soles(description, status(
        standing, (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)))
    assert abs(lying) < 0.05


def test_cli_hardware_refuses_to_start_a_robot_that_is_not_standing(capsys, monkeypatch):
    """The first status says the pelvis is pitched 90 deg (lying; joints at zero): exit 2,
    before anything is commanded."""
    lying = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0, 0, 0, 0, 0, 0, 9.81])
    _robot_answering_once(monkeypatch, "memq://cli_lying", imu=lying)
    _one_error_line(capsys, ["hardware", "--lcm-url", "memq://cli_lying", "--duration", "0.01",
                             "--realtime-rate", "1000", "--quiet", "--first-status-timeout",
                             "1"], "the robot is not standing", "stand it up")


def test_cli_hardware_without_a_robot_is_a_one_line_error(capsys, monkeypatch):
    _fake_controller_module(monkeypatch)
    _one_error_line(capsys, ["hardware", "--lcm-url", "memq://nobody", "--first-status-timeout",
                             "0.05", "--quiet"], "no well-formed status", "robot-sim")


def test_cli_robot_sim_runs_the_simulated_station_on_lcm(capsys):
    """The real simulated station (hydraulics, sensors) behind LCM; no controller talks to
    it: nothing is accepted and the valves stay at zero current (mode off)."""
    import json

    from hid_drake.cli import main
    code = main(["robot-sim", "--lcm-url", "memq://cli_robot", "--duration", "0.01",
                 "--realtime-rate", "1000", "--quiet"])
    info = json.loads(capsys.readouterr().out)
    assert code == 0 and info["accepted"] == 0 and info["applied_mode"] == OFF


def test_simulated_robot_stand_in_starts_standing_and_publishes_its_readings():
    from hid_drake.diagrams.robot_stand_in import make_simulated_robot_stand_in
    from hid_drake.diagrams.scenario import Scenario
    robot = make_simulated_robot_stand_in(Scenario(experiment=ExperimentScenario(meshcat=False)), lcm="memq://sim_robot")
    simulator = Simulator(robot.stand_in)
    context = simulator.get_mutable_context()
    robot.set_initial_conditions(context)
    initial = robot.stand_in.GetOutputPort("status_message").Eval(context)
    statuses = []
    robot.stand_in.lcm.Subscribe(DEFAULT_STATUS_CHANNEL,
                                 lambda data: statuses.append(lcmt_hydraulic_robot_status.decode(data)))
    simulator.AdvanceTo(0.0055)
    robot.stand_in.lcm.HandleSubscriptions(0)
    assert [s.sequence for s in statuses] == [2, 3, 4, 5, 6, 7] and initial.sequence == 1
    description = load_robot_description("sarcos_lower_body")
    assert list(statuses[0].joint_name) == list(robot_interface(description).joint_names)
    # the encoders read the standing pose (within their quantisation); at t0 the robot is
    # at rest: the IMU reads +g up
    standing = [description.standing_joint_positions.get(name, 0.0)
                for name in statuses[0].joint_name]
    np.testing.assert_allclose(statuses[-1].joint_position, standing, atol=2e-3)
    assert initial.imu_linear_acceleration[2] == pytest.approx(9.81, abs=0.05)
    # the chambers hold the standing torques: the feet carry the weight (51 kg)
    weight = 51.0 * 9.81
    assert sum(w[2] for w in statuses[-1].foot_wrench) == pytest.approx(weight, rel=0.1)


def test_loopback_simulation_wraps_the_simulated_station_of_build_simulation(monkeypatch):
    """build_lcm_loopback_simulation hands build_simulation a wrap_station that puts the
    simulated station behind LCM (here a 14-joint fake for sarcos_lower_body)."""
    from hid_drake.diagrams import simulation
    from hid_drake.diagrams.robot_stand_in import LcmLoopbackStation
    from hid_drake.diagrams.scenario import Scenario
    from hid_drake.experiments.lcm_loopback import build_lcm_loopback_simulation, lcm_statistics

    def build_simulation(scenario, meshcat=None, wrap_station=None):
        builder = DiagramBuilder()
        station = builder.AddSystem(wrap_station(make_fake_station(n=14, c=2)))
        controller = builder.AddSystem(PdValveController(np.full(14, 0.1), kp=1.0, c=2))
        connect_station_and_controller(builder, station, controller)
        return types.SimpleNamespace(diagram=builder.Build())

    monkeypatch.setattr(simulation, "build_simulation", build_simulation)
    scenario = Scenario()
    sim, loopback, monitor = build_lcm_loopback_simulation(scenario, lcm_url="memq://wrapped")
    assert isinstance(loopback, LcmLoopbackStation)
    assert loopback.hardware.robot.joint_names == robot_interface(
        load_robot_description("sarcos_lower_body")).joint_names
    simulator = Simulator(sim.diagram)
    simulator.AdvanceTo(0.020)
    stats = lcm_statistics(loopback, simulator.get_context(), monitor)
    # the initial status and 0.5 .. 19.5 ms
    assert stats["statuses"]["accepted"] == 21 and stats["commands"]["accepted"] == 20
    assert stats["end_to_end_latency_ms"]["median"] == pytest.approx(2.0)


# ------------------------------------------------- the full chain through LCM (slow)


@pytest.mark.slow
def test_full_chain_through_lcm_balances_a_100_n_push(tmp_path):
    """The simulated station (hydraulics, realistic sensors) behind the robot stand-in, the
    controller (estimator -> HID -> Eq. 15 loop) behind the hardware station, one memq://
    bus: the criteria of the simulated full-chain test (tests/test_station.py) hold, and
    the link is clean (no rejected or dropped message, no safe mode).

    Through LCM the controller reads the readings one period later than in the simulated
    station (HardwareStation, "Timing").  With K = 0.8 K_nominal of Eq. 15 that extra
    period made the loop marginal: after this push the torque error grew (41 N m RMS,
    torques to 1.4x their limits, 5 cm of sole slip) and the supervisor damped on a
    velocity runaway at 1.3 s.  The shipped K = 0.6 K_nominal (inside the 0.5-1.1 range
    the hydraulics file gives for the 1 ms loop) balances as the direct chain does.
    """
    from hid_drake.diagrams.scenario import Scenario, PushScenario
    from hid_drake.experiments.balance import run_balance
    from hid_drake.experiments.lcm_loopback import build_lcm_loopback_simulation, lcm_statistics
    scenario = Scenario(
        experiment=ExperimentScenario(duration=2.0, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.3, duration=0.1,
                                                               force=100.0)]))
    sim, loopback, monitor = build_lcm_loopback_simulation(scenario, lcm_url="memq://full_chain")
    run = run_balance(scenario, sim=sim)
    check_full_chain_balances(run)
    stats = lcm_statistics(loopback, run.context, monitor)
    assert stats["mode"] == "run" and stats["safe_mode_entries"] == 0
    assert stats["statuses"]["rejected"] == 0 and stats["statuses"]["dropped"] == 0
    assert stats["commands"] == {"accepted": 2000, "rejected": 0, "foreign": 0, "dropped": 0,
                                 "watchdog_trips": 0}
    assert stats["end_to_end_latency_ms"]["max"] == pytest.approx(2.0)
    # the fault detector's residuals stay well below their thresholds (measured: valve 0.016
    # of its threshold, orientation 0.09 deg of 1 deg, angular velocity 0.002 of 0.05 rad/s)
    info = loopback.GetOutputPort("fault_info").Eval(loopback.GetMyContextFromRoot(run.context))
    config = scenario.hardware.station.fault_detector
    assert info[FaultInfo.FAULT] == 0
    assert info[FaultInfo.PEAK_VALVE_RESIDUAL] < 0.5
    assert info[FaultInfo.PEAK_ORIENTATION_RESIDUAL] < 0.5 * config.imu_orientation_threshold
    assert (info[FaultInfo.PEAK_ANGULAR_VELOCITY_RESIDUAL]
            < 0.5 * config.imu_angular_velocity_threshold)


# ---------------------------------------------------------------------- peer identity

OTHER_ROBOT = 0x0BAD_0BAD_0BAD


def test_a_third_publisher_is_counted_foreign_and_never_reaches_the_controller():
    """Another process sends well-formed statuses with far higher sequence numbers (it
    used to lock the real robot out): the decoder stays locked onto the real robot.  The
    subscriber keeps the latest message of a tick, so each intruder status displaces one of
    the robot's (every second tick from 10 ms on)."""
    def status_policy(msg):
        if msg.utime < 10_000 or msg.sequence % 2:
            return [msg]
        intruder = lcmt_hydraulic_robot_status.decode(msg.encode())
        intruder.robot_id, intruder.sequence = OTHER_ROBOT, msg.sequence + 500
        intruder.joint_position = [9.0e-3] * N  # readings the real robot never had
        return [intruder]

    loop = _Loop("memq://loop_intruder", status_policy=status_policy)
    loop.run(0.060)
    t, info = loop.log("status_info")
    final = info[:, -1]
    # statuses published at 10.5 .. 59.5 ms; the even sequences of them are the intruder's
    intruded = sum(1 for s in range(12, 62) if s % 2 == 0)
    assert final[StatusInfo.FOREIGN] == intruded and final[StatusInfo.OUT_OF_ORDER] == 0
    assert final[StatusInfo.SEQUENCE_GAPS] == intruded
    assert [tr.to_mode for tr in loop.transitions()] == [RUN]
    _, supervisor = loop.log("supervisor_status")
    assert supervisor[SupervisorStatus.FOREIGN_STATUSES, -1] == intruded
    loop.assert_controller_saw_only_real_readings()


def _restarting_robot(restart_time, sequence_offset):
    """A network that makes the robot look restarted from ``restart_time`` on: a new
    instance id and sequence numbers from 1 again."""
    def status_policy(msg):
        if msg.utime >= restart_time * 1e6:
            msg.robot_id = OTHER_ROBOT
            msg.sequence -= sequence_offset
        return [msg]
    return status_policy


def test_a_restarted_robot_damps_and_is_relocked_only_by_an_lcm_reset_but_not_rerun():
    from hid_drake.lcm.reset import send_reset
    loop = _Loop("memq://loop_restart", status_policy=_restarting_robot(0.030, 30))
    loop.run(0.080)
    damp = loop.transitions()[1]
    assert (damp.from_mode, damp.to_mode, damp.reason) == (RUN, DAMP, R.ROBOT_REPLACED)
    # the last status of the old instance was published at 29.5 ms
    assert damp.time == pytest.approx(np.ceil((0.0295 + TIMEOUT) / DT) * DT, abs=1e-12)
    t, info = loop.log("status_info")
    assert info[StatusInfo.FOREIGN, -1] == 50 and info[StatusInfo.SEQUENCE, -1] == 31
    send_reset(loop.station.lcm, controller_id=CONTROLLER_ID + 1)  # another controller's
    loop.run(0.090)
    assert len(loop.transitions()) == 2
    send_reset(loop.station.lcm, controller_id=CONTROLLER_ID)  # the operator's reset
    loop.run(0.100)
    # relocked onto the new instance: its statuses are accepted again ...
    t, info = loop.log("status_info")
    final = info[:, -1]
    assert final[StatusInfo.RELOCKS] == 1 and final[StatusInfo.AGE] < TIMEOUT
    loop.assert_controller_saw_only_real_readings()
    # ... but this controller's state is the old robot's: no RUN, whatever the resets
    loop.reset(1.0)
    loop.run(0.105)
    loop.reset(0.0)
    loop.run(0.110)
    loop.reset(1.0)
    loop.run(0.115)
    assert [tr.to_mode for tr in loop.transitions()] == [RUN, DAMP]
    assert join_instance_id(final[StatusInfo.ROBOT_ID_HIGH],
                            final[StatusInfo.ROBOT_ID_LOW]) == OTHER_ROBOT
    station_context = loop.station.GetMyContextFromRoot(loop.context)
    reset_info = loop.station.GetOutputPort("reset_info").Eval(station_context)
    assert reset_info[0] == 1 and reset_info[1] == 1  # accepted, rejected
    loop.assert_controller_saw_only_real_readings()


def test_a_robot_that_stops_acknowledging_our_commands_damps_on_the_lag():
    """From 30 ms the statuses say the robot applies another controller's commands."""
    def status_policy(msg):
        if msg.utime >= 30_000:
            msg.controller_id = CONTROLLER_ID + 7
        return [msg]

    loop = _Loop("memq://loop_lag", status_policy=status_policy)
    loop.run(0.080)
    damp = loop.transitions()[1]
    assert (damp.from_mode, damp.to_mode, damp.reason) == (RUN, DAMP, R.COMMAND_LAG)
    # nothing of ours is acknowledged: the lag is the number of commands sent, over 50
    # after the 51st command (published at 50.5 ms), committed at the next tick
    assert damp.time == pytest.approx(0.051, abs=1.5e-3)
    t, supervisor = loop.log("supervisor_status")
    assert (supervisor[SupervisorStatus.COMMAND_LAG, t < 0.029] <= 3).all()


def test_a_falling_robot_damps_and_a_reset_rearms_only_once_it_is_upright():
    """From 20 ms the IMU reads 40 deg of roll (the default max_tilt is 30 deg), from 60 ms
    upright again."""
    tilted = [np.cos(np.radians(40) / 2), np.sin(np.radians(40) / 2), 0.0, 0.0]

    def status_policy(msg):
        if 20_000 <= msg.utime < 60_000:
            msg.imu_orientation = tilted
        return [msg]

    loop = _Loop("memq://loop_fallen", status_policy=status_policy)
    loop.run(0.040)
    damp = loop.transitions()[1]
    assert (damp.to_mode, damp.reason) == (DAMP, R.TILT)
    assert damp.time == pytest.approx(0.0215, abs=1e-3)
    _, supervisor = loop.log("supervisor_status")
    assert supervisor[SupervisorStatus.TILT, -1] == pytest.approx(np.radians(40), rel=1e-9)
    loop.reset(1.0)  # held while the robot lies there: nothing
    loop.run(0.055)
    assert len(loop.transitions()) == 2
    loop.run(0.070)  # upright again, the reset still held: RUN
    rerun = loop.transitions()[2]
    assert (rerun.to_mode, rerun.reason) == (RUN, R.RESET)
    assert 0.060 < rerun.time < 0.063


def test_the_robots_safe_state_holds_the_joints_where_damp_found_them():
    """A runaway controller: DAMP on the velocity limit; the stand-in's valves then hold
    the angles of the damp instant with their own encoders (the fake robot moves at
    0.2 rad/s per mA: a hold current k_p (q_hold - q) returns it there)."""
    stiffness = 20.0
    controller = PdValveController(Q_TARGET, kp=KP, runaway_time=0.030, runaway_current=30.0)
    loop = _Loop("memq://loop_hold", controller=controller, hold_stiffness=stiffness)
    loop.run(0.120)
    damp = loop.transitions()[1]
    assert damp.reason == R.VELOCITY_LIMIT
    t, applied = loop.log("applied_valve_command")
    _, info = loop.log("command_info")
    _, true = loop.log("true_state")
    holding = info[CommandInfo.HOLDING] == 1
    first = np.argmax(holding)
    assert t[first] == pytest.approx(damp.time + DT, abs=1.5 * DT)
    assert holding[first:].all()
    # the law, recomputed from the logged encoder readings and the captured angles
    q_hold = true[:N, first]
    k = np.flatnonzero(holding)
    np.testing.assert_allclose(applied[:, k], np.clip(stiffness * (q_hold[:, None]
                                                                   - true[:N, k]), -RATED, RATED),
                               rtol=0, atol=1e-12)
    assert (true[:N, k] == q_hold[:, None]).all()  # held where damp found it


class _FrozenEncoder(LeafSystem):
    """joint_position passed through until ``freeze_time``, then joint ``joint`` reads the
    value it had then (a frozen encoder), the others still pass."""

    def __init__(self, n, joint, freeze_time):
        super().__init__()
        self._joint, self._freeze_time = joint, freeze_time
        self._input = self.DeclareVectorInputPort("joint_position", n)
        self._held = self.DeclareDiscreteState(1)
        self.DeclareVectorOutputPort("joint_position", n, self._calc,
                                     prerequisites_of_calc={self.all_sources_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(DT, 0.0, self._update)

    def _update(self, context, discrete_state):
        if context.get_time() < self._freeze_time:
            discrete_state.set_value(self._held, [self._input.Eval(context)[self._joint]])
        return EventStatus.Succeeded()

    def _calc(self, context, output):
        q = self._input.Eval(context).copy()
        if context.get_time() >= self._freeze_time:
            q[self._joint] = context.get_discrete_state(self._held).value()[0]
        output.SetFromVector(q)


def _with_frozen_encoder(station, joint, freeze_time):
    """The station Diagram with joint ``joint``'s encoder frozen from ``freeze_time``."""
    builder = DiagramBuilder()
    builder.AddSystem(station)
    n = station.GetOutputPort("joint_position").size()
    frozen = builder.AddSystem(_FrozenEncoder(n, joint, freeze_time))
    builder.Connect(station.GetOutputPort("joint_position"), frozen.get_input_port())
    for i in range(station.num_input_ports()):
        port = station.get_input_port(i)
        builder.ExportInput(port, port.get_name())
    for i in range(station.num_output_ports()):
        port = station.get_output_port(i)
        if port.get_name() != "joint_position":
            builder.ExportOutput(port, port.get_name())
    builder.ExportOutput(frozen.get_output_port(), "joint_position")
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram


@pytest.mark.slow
def test_full_chain_a_frozen_knee_encoder_is_detected_before_the_robot_falls():
    """The full chain through LCM; the left knee's encoder freezes at 0.25 s, before a 100
    N push at 0.3 s.  Undetected (frozen_encoder_current 2 mA: the controller never drove
    the knee that hard) the robot fell at ~2 s, the supervisor damping on the velocity limit
    at 2.04 s.  At the default 0.5 mA the supervisor damps on the frozen encoder at 1.08 s
    and the robot, held by its valves, stands to the end (3 s).  The clean 100 N push of
    test_full_chain_through_lcm_balances_a_100_n_push runs with the same check: no damp."""
    from hid_drake.diagrams import simulation
    from hid_drake.diagrams.scenario import Scenario, PushScenario
    from hid_drake.experiments.balance import run_balance
    scenario = Scenario(
        experiment=ExperimentScenario(duration=3.0, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.3, duration=0.1,
                                                               force=100.0)]))
    description = load_robot_description(scenario.robot.name)
    robot = robot_interface(description)
    knee = robot.joint_names.index("l_knee_flexion")
    made = {}

    def wrap(station):
        made["loopback"] = make_lcm_loopback_station(
            _with_frozen_encoder(station, knee, 0.25), robot, scenario.hardware.station,
            lcm_url="memq://frozen_knee", control_period=scenario.controller.period,
            expose_reset=False)
        return made["loopback"]

    sim = simulation.build_simulation(scenario, wrap_station=wrap)
    run = run_balance(scenario, sim=sim)
    loopback = made["loopback"]
    transitions = loopback.GetOutputPort("transitions").Eval(
        loopback.GetMyContextFromRoot(run.context))
    damp = [t for t in transitions if t.to_mode == DAMP]
    assert damp and damp[0].reason == R.FROZEN_ENCODER, transitions
    assert 0.25 < damp[0].time < 1.5, damp
    # held by its valves after the damp, the robot stays up (it is not "settled": the
    # controller's torques no longer reach the joints once damped)
    assert run.summary["upright"], run.summary["survival_checks"]


# ------------------------------------------ detected faults, the full chain through LCM


class _FaultInjector(LeafSystem):
    """A vector passed through until ``start_time``, then ``fault(vector)`` instead."""

    def __init__(self, size, start_time, fault):
        super().__init__()
        self._start_time, self._fault = start_time, fault
        self._input = self.DeclareVectorInputPort("in", size)
        self.DeclareVectorOutputPort("out", size, self._calc,
                                     prerequisites_of_calc={self.all_sources_ticket()})

    def _calc(self, context, output):
        value = self._input.Eval(context).copy()
        output.SetFromVector(self._fault(value) if context.get_time() >= self._start_time
                             else value)


def _with_injector(station, port_name, injector):
    """The station Diagram with ``injector`` on its input or output ``port_name``."""
    builder = DiagramBuilder()
    builder.AddSystem(station)
    builder.AddSystem(injector)
    on_input = station.HasInputPort(port_name)
    if on_input:
        builder.Connect(injector.get_output_port(), station.GetInputPort(port_name))
        builder.ExportInput(injector.get_input_port(), port_name)
    else:
        builder.Connect(station.GetOutputPort(port_name), injector.get_input_port())
        builder.ExportOutput(injector.get_output_port(), port_name)
    for i in range(station.num_input_ports()):
        port = station.get_input_port(i)
        if port.get_name() != port_name:
            builder.ExportInput(port, port.get_name())
    for i in range(station.num_output_ports()):
        port = station.get_output_port(i)
        if port.get_name() != port_name:
            builder.ExportOutput(port, port.get_name())
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram


def _stuck_valve(joint, current):
    def fault(valve_command):
        valve_command[joint] = current
        return valve_command
    return fault


def _biased_imu(roll=0.0, gyro=(0.0, 0.0, 0.0)):
    """The IMU's orientation turned by ``roll`` [rad] about the world x axis (a constant
    attitude error on the world side, as the sensor model's bias) and ``gyro`` [rad/s] added
    to its angular velocity."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    def fault(imu):
        measured = RotationMatrix.MakeXRotation(roll) @ RotationMatrix(
            Quaternion(imu[0:4] / np.linalg.norm(imu[0:4])))
        q = measured.ToQuaternion()
        imu[0:4] = [q.w(), q.x(), q.y(), q.z()]
        imu[4:7] += gyro
        return imu
    return fault


def _run_full_chain_with_fault(name, port_name, start_time, fault, duration=2.0):
    """The 100 N push at 0.3 s through LCM with ``fault`` injected on the simulated
    station's port ``port_name`` (robot side) from ``start_time``: (run, transitions,
    fault_info at the end)."""
    from hid_drake.diagrams import simulation
    from hid_drake.diagrams.scenario import PushScenario, Scenario
    from hid_drake.experiments.balance import run_balance
    scenario = Scenario(
        experiment=ExperimentScenario(duration=duration, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.3, duration=0.1,
                                                               force=100.0)]))
    robot = robot_interface(load_robot_description(scenario.robot.name))
    made = {}

    def wrap(station):
        size = (station.GetInputPort(port_name) if station.HasInputPort(port_name)
                else station.GetOutputPort(port_name)).size()
        made["loopback"] = make_lcm_loopback_station(
            _with_injector(station, port_name, _FaultInjector(size, start_time, fault)), robot,
            scenario.hardware.station, lcm_url=f"memq://{name}",
            control_period=scenario.controller.period, expose_reset=False)
        return made["loopback"]

    run = run_balance(scenario, sim=simulation.build_simulation(scenario, wrap_station=wrap))
    context = made["loopback"].GetMyContextFromRoot(run.context)
    return (run, made["loopback"].GetOutputPort("transitions").Eval(context),
            made["loopback"].GetOutputPort("fault_info").Eval(context), robot)


@pytest.mark.slow
def test_full_chain_a_stuck_knee_valve_is_detected_within_15_ms():
    """The left knee's valve stuck at 2 mA from 0.25 s, whatever the command: its flow
    (encoder motion and load-cell compression) no longer follows the currents sent, and the
    supervisor damps on STUCK_VALVE 12-13 ms later (measured: 0.262 s detected, 0.263 s
    damped; the same with -2 mA).  Damp cannot close a stuck valve: the knee runs on at the
    valve's flow and the robot falls (README, hardware safety table)."""
    robot = robot_interface(load_robot_description("sarcos_lower_body"))
    knee = robot.joint_names.index("l_knee_flexion")
    run, transitions, info, _ = _run_full_chain_with_fault(
        "stuck_knee", "valve_command", 0.25, _stuck_valve(knee, 2.0), duration=0.35)
    damp = [t for t in transitions if t.to_mode == DAMP]
    assert damp and damp[0].reason == R.STUCK_VALVE, transitions
    assert 0.25 < damp[0].time < 0.265, damp
    assert info[FaultInfo.JOINT] == knee and info[FaultInfo.FAULT] == R.STUCK_VALVE


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["orientation", "gyro"])
def test_full_chain_an_imu_bias_is_detected_and_the_held_robot_stays_up(kind):
    """From 0.25 s the IMU reads 2 deg of roll too much (orientation) or 0.1 rad/s too much
    about x (gyro), before the 100 N push at 0.3 s: leg odometry of the stance feet
    disagrees, the supervisor damps on IMU_ORIENTATION_BIAS at 0.312 s (its 100 ms
    low-pass) or GYRO_BIAS at 0.609 s (the gyro's 500 ms low-pass), and the robot, held by
    its valves, stays up."""
    fault = (_biased_imu(roll=np.radians(2.0)) if kind == "orientation"
             else _biased_imu(gyro=np.array([0.1, 0.0, 0.0])))
    expected = R.IMU_ORIENTATION_BIAS if kind == "orientation" else R.GYRO_BIAS
    run, transitions, info, _ = _run_full_chain_with_fault(f"biased_{kind}", "imu", 0.25,
                                                           fault, duration=1.5)
    damp = [t for t in transitions if t.to_mode == DAMP]
    assert damp and damp[0].reason == expected, transitions
    assert 0.25 < damp[0].time < (0.35 if kind == "orientation" else 0.7), damp
    assert run.summary["upright"], run.summary["survival_checks"]


@pytest.mark.slow
def test_full_chain_statuses_two_ticks_late_rock_the_robot_until_the_supervisor_damps():
    """Why a controller over UDP sometimes damped on the velocity limit shortly after its
    start: the closed loop tolerates one extra control period of status latency, not two.
    Two processes at 0.05x real time had a median latency of 1.6-2.4 ticks (README).  Here,
    in one process, a network holds every status back by 1 or 2 ticks: at 1 the robot
    stands 1 s without a push; at 2 its feet rock onto their edges (sole tilt ~18 deg) and
    the supervisor damps within 1 s (measured: on the velocity limit at 0.722 s with the
    IMU checks off, on gyro_bias -- leg odometry against the gyro -- at 0.625 s with them;
    with the estimated attitude and the ADIS16470-class IMU, on imu_orientation_bias -- the
    IMU's vertical against the rocking feet's -- at 0.427 s: the same rocking, seen first by
    another of the leg-odometry checks)."""
    import collections

    from hid_drake.diagrams import simulation
    from hid_drake.diagrams.scenario import Scenario
    from hid_drake.experiments.balance import run_balance

    def run(delay):
        scenario = Scenario(experiment=ExperimentScenario(duration=1.0, meshcat=False),
                            disturbances=DisturbancesScenario(pushes=[]))
        robot = robot_interface(load_robot_description(scenario.robot.name))
        held = collections.deque()
        made = {}

        def late(msg):
            held.append(msg)
            return [held.popleft()] if len(held) > delay else []

        def wrap(station):
            made["loopback"] = make_lcm_loopback_station(
                station, robot, scenario.hardware.station,
                RobotStandInConfig(status_channel=WIRE_STATUS, command_channel=WIRE_COMMAND),
                lcm_url=f"memq://late_{delay}", control_period=scenario.controller.period,
                expose_reset=False)
            made["network"] = _Network(made["loopback"].lcm, status_policy=late)
            return made["loopback"]

        result = run_balance(scenario, sim=simulation.build_simulation(scenario,
                                                                       wrap_station=wrap))
        loopback = made["loopback"]
        return result, loopback.GetOutputPort("transitions").Eval(
            loopback.GetMyContextFromRoot(result.context))

    one_late, transitions = run(1)
    assert [t.to_mode for t in transitions] == [RUN]
    assert one_late.summary["max_sole_tilt_deg"] < 1.0
    two_late, transitions = run(2)
    damp = [t for t in transitions if t.to_mode == DAMP]
    assert damp and damp[0].reason in (R.GYRO_BIAS, R.IMU_ORIENTATION_BIAS, R.VELOCITY_LIMIT) \
        and damp[0].time < 1.0
    assert two_late.summary["max_sole_tilt_deg"] > 5.0
