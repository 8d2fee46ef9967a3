"""The robot stand-in: any station Diagram speaking the robot's side of the LCM link.

So that users develop without the robot and tests run the hardware diagram end to end, the
stand-in wraps a Diagram with the station interface (normally the simulated station) and
behaves as the paper's robot does towards its off-board controller (Herzog et al., ICRA 2014,
Sect. III-A): it publishes the sensor readings at 1 kHz and applies the valve currents it
receives.

    LcmSubscriberSystem(command) -> RobotCommandReceiver -> station.valve_command
    station sensor outputs, command_sequence -> RobotStatusEncoder -> LcmPublisherSystem
                                                       (1 kHz, mid-period by default)

- Commands are checked (sizes, finite, known mode, increasing sequence, the controller
  instance locked onto) and applied in RUN; DAMP, OFF, no command yet, no command for
  ``command_timeout`` (the robot's own watchdog) and a wall-clock deadline fault put the
  robot in its safe state: each valve holds its joint where it was with a position-hold
  law on the joint's own encoder (``hold_stiffness``, ``hold_damping``; zero gains: zero
  current, the servo valves at null, the joints hydraulically locked).
- Statuses carry sequence numbers 1, 2, ..., the robot's instance id (drawn once per
  stand-in) and ``command_sequence`` / ``controller_id`` / ``command_utime`` of the command
  on the valves during the sample period that ended with the readings (RobotStatusEncoder).

:func:`make_lcm_loopback_station` puts a stand-in and a HardwareStation on one in-process
``memq://`` bus inside a Diagram with the station's ports: a station that goes through LCM
and the SafetySupervisor, for ``hid-drake lcm-loopback`` and the tests.
"""

# no `from __future__ import annotations`: yaml_load_typed needs real type annotations
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.lcm import DrakeLcmParams
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem

from hid_drake.diagrams.controller import make_hid_controller, standing_com_reference, standing_torque
from hid_drake.diagrams.hardware import (
    HardwareStation,
    HardwareStationConfig,
    RobotInterface,
    _resolve_lcm,
    make_hardware_station,
    make_lcm,
    robot_interface,
)
from hid_drake.diagrams.interface import STATION_SENSOR_OUTPUTS, station_interface_sizes
from hid_drake.diagrams.station import make_station
from hid_drake.robots import load_robot_description, standing_state
from hid_drake.lcm import (
    DEFAULT_COMMAND_CHANNEL,
    DEFAULT_STATUS_CHANNEL,
    lcmt_hydraulic_robot_status,
    new_instance_id,
)
from hid_drake.systems.wall_clock_deadline import WallClockDeadline, WallClockDeadlineConfig
from hid_drake.systems.lcm_codec import (
    DEFAULT_COMMAND_TIMEOUT,
    DEFAULT_RATED_CURRENT,
    RobotCommandReceiver,
    RobotStatusEncoder,
    make_raw_subscriber,
)

__all__ = ["RobotStandInConfig", "RobotStandIn", "make_robot_stand_in", "LcmLoopbackStation",
           "make_lcm_loopback_station", "SimulatedRobotStandIn", "make_simulated_robot_stand_in",
           "DEFAULT_LOOPBACK_URL"]

DEFAULT_LOOPBACK_URL = "memq://hid_drake_loopback"
#: The safe state's hold gains: with the Sarcos valves' ~2.3 rad/s per mA (no load) a
#: position error of 1 deg meters ~0.35 mA (a 1/(50 ms) return), and k_d x 2.3 = 0.23 < 1.
DEFAULT_HOLD_STIFFNESS = 20.0   # [mA/rad]
DEFAULT_HOLD_DAMPING = 0.1      # [mA/(rad/s)]


@dataclass
class RobotStandInConfig:
    """The robot's side of the link (YAML-loadable).

    lcm_buses, lcm_bus  Drake's LCM bus schema (as HardwareStationConfig).
    status_channel      published (lcmt_hydraulic_robot_status).
    command_channel     subscribed (lcmt_hydraulic_robot_command).
    status_period       [s] > 0: status rate (1 ms = the paper's 1 kHz).
    status_publish_offset  [s] in [0, status_period): when, after each robot update, the
                        status is published; None: half the period (HardwareStation:
                        "Timing").
    command_timeout     [s] > 0: the robot's watchdog; the safe state when the latest
                        accepted command is older.
    hold_stiffness      [mA/rad] >= 0 (one, or one per joint): the safe state's position
                        hold, i = k_p (q_hold - q) - k_d v, clipped to the rated current
                        (RobotCommandReceiver); 0 with hold_damping 0: zero current.
    hold_damping        [mA/(rad/s)] >= 0: k_d of the hold (keep k_d x the valve's no-load
                        joint speed per mA well below 1).
    wall_clock_deadline WallClockDeadlineConfig of the robot's own tick (off by default;
                        ``hid-drake robot-sim`` turns it on): a fault forces the safe state.
    """

    lcm_buses: dict[str, Optional[DrakeLcmParams]] = field(
        default_factory=lambda: {"default": DrakeLcmParams()})
    lcm_bus: str = "default"
    status_channel: str = DEFAULT_STATUS_CHANNEL
    command_channel: str = DEFAULT_COMMAND_CHANNEL
    status_period: float = 1e-3
    status_publish_offset: Optional[float] = None
    command_timeout: float = DEFAULT_COMMAND_TIMEOUT
    hold_stiffness: list[float] = field(default_factory=lambda: [DEFAULT_HOLD_STIFFNESS])
    hold_damping: list[float] = field(default_factory=lambda: [DEFAULT_HOLD_DAMPING])
    wall_clock_deadline: WallClockDeadlineConfig = field(
        default_factory=WallClockDeadlineConfig)

    def validate(self) -> None:
        if self.lcm_bus not in self.lcm_buses:
            raise ValueError(f"robot stand-in: lcm_bus {self.lcm_bus!r} is not one of "
                             f"lcm_buses {sorted(self.lcm_buses)}")
        if not self.status_channel or not self.command_channel \
                or self.status_channel == self.command_channel:
            raise ValueError("robot stand-in: status_channel and command_channel must be "
                             "non-empty and differ")
        for name in ("status_period", "command_timeout"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"robot stand-in: {name} must be > 0, got {value}")
        offset = self.status_publish_offset
        if offset is not None and not (np.isfinite(offset) and 0 <= offset < self.status_period):
            raise ValueError(f"robot stand-in: status_publish_offset must be None or in "
                             f"[0, status_period), got {offset}")
        for name in ("hold_stiffness", "hold_damping"):
            gains = np.asarray(getattr(self, name), dtype=float)
            if gains.size == 0 or not (np.isfinite(gains).all() and (gains >= 0).all()):
                raise ValueError(f"robot stand-in: {name} must be finite values >= 0, "
                                 f"got {getattr(self, name)}")
        self.wall_clock_deadline.validate()

    @property
    def effective_status_publish_offset(self) -> float:
        offset = self.status_publish_offset
        return 0.5 * self.status_period if offset is None else float(offset)


class RobotStandIn(Diagram):
    """A station Diagram behind the robot's side of the LCM link.

    Subsystems: the wrapped ``station``, ``robot_command_subscriber`` (LcmSubscriberSystem)
    -> ``robot_command_receiver`` (RobotCommandReceiver) -> the station's ``valve_command``;
    the station's sensor outputs -> ``robot_status_encoder`` (RobotStatusEncoder) ->
    ``robot_status_publisher`` (LcmPublisherSystem at ``status_period``); an
    ``LcmInterfaceSystem`` when it pumps its bus.  Build it with :func:`make_robot_stand_in`.

    Ports: every input of the station but ``valve_command`` and every output of the
    station, under the station's names, plus
      - output ``deadline_info`` (DeadlineInfo) when the wall-clock deadline is enabled,
      - output ``applied_valve_command`` (n) [mA]: the currents on the valves,
      - output ``command_info`` (CommandInfo): the command stream as the robot sees it,
      - output ``status_message`` (abstract lcmt_hydraulic_robot_status): the status the
        robot publishes at this time (for a HardwareStation's ``initial_status`` in one
        process).
    """

    def __init__(self, station, joint_names, config: RobotStandInConfig, lcm, pump_lcm: bool,
                 rated_current=None, robot_id=None, wall_clock=time.perf_counter):
        Diagram.__init__(self)
        n, c = station_interface_sizes(station)
        joint_names = tuple(joint_names)
        if len(joint_names) != n:
            raise ValueError(f"robot stand-in: {len(joint_names)} joint names for a station "
                             f"with {n} valves")
        reserved = {"applied_valve_command", "command_info", "status_message"}
        clash = reserved & {station.get_output_port(i).get_name()
                            for i in range(station.num_output_ports())}
        if clash:
            raise ValueError(f"robot stand-in: the station already has outputs {sorted(clash)}")
        self._lcm = lcm
        self._config = config
        self._joint_names = joint_names
        self._robot_id = new_instance_id() if robot_id is None else int(robot_id)
        builder = DiagramBuilder()
        if pump_lcm:
            builder.AddNamedSystem("lcm_interface", LcmInterfaceSystem(lcm))
        self._station = builder.AddSystem(station)
        subscriber = builder.AddNamedSystem(
            "robot_command_subscriber", make_raw_subscriber(config.command_channel, lcm))
        self._receiver = builder.AddNamedSystem(
            "robot_command_receiver", RobotCommandReceiver(
                n, config.command_timeout,
                DEFAULT_RATED_CURRENT if rated_current is None else rated_current,
                robot_id=self._robot_id, hold_stiffness=config.hold_stiffness,
                hold_damping=config.hold_damping))
        offset = config.effective_status_publish_offset
        self._encoder = builder.AddNamedSystem(
            "robot_status_encoder",
            RobotStatusEncoder(joint_names, c, config.status_period, offset, self._robot_id))
        publisher = builder.AddNamedSystem(
            "robot_status_publisher",
            LcmPublisherSystem.Make(config.status_channel, lcmt_hydraulic_robot_status, lcm,
                                    publish_period=config.status_period, publish_offset=offset))
        receiver, encoder = self._receiver, self._encoder
        builder.Connect(subscriber.get_output_port(), receiver.GetInputPort("lcm_command"))
        builder.Connect(receiver.GetOutputPort("valve_command"),
                        station.GetInputPort("valve_command"))
        builder.Connect(receiver.GetOutputPort("command_sequence"),
                        encoder.GetInputPort("command_sequence"))
        builder.Connect(receiver.GetOutputPort("command_echo"),
                        encoder.GetInputPort("command_echo"))
        for name in ("joint_position", "joint_velocity"):  # the joints' own sensors: the hold
            builder.Connect(station.GetOutputPort(name), receiver.GetInputPort(name))
        self._deadline = None
        if config.wall_clock_deadline.enabled:
            self._deadline = builder.AddNamedSystem(
                "wall_clock_deadline",
                WallClockDeadline(config.status_period, config.wall_clock_deadline, wall_clock))
            builder.Connect(self._deadline.GetOutputPort("deadline_fault"),
                            receiver.GetInputPort("deadline_fault"))
            builder.ExportOutput(self._deadline.GetOutputPort("deadline_info"), "deadline_info")
        for name in STATION_SENSOR_OUTPUTS:
            builder.Connect(station.GetOutputPort(name), encoder.GetInputPort(name))
        builder.Connect(encoder.GetOutputPort("lcm_status"), publisher.get_input_port())
        for i in range(station.num_input_ports()):
            port = station.get_input_port(i)
            if port.get_name() != "valve_command":
                builder.ExportInput(port, port.get_name())
        for i in range(station.num_output_ports()):
            port = station.get_output_port(i)
            builder.ExportOutput(port, port.get_name())
        builder.ExportOutput(receiver.GetOutputPort("valve_command"), "applied_valve_command")
        builder.ExportOutput(receiver.GetOutputPort("command_info"), "command_info")
        builder.ExportOutput(encoder.GetOutputPort("lcm_status"), "status_message")
        builder.BuildInto(self)
        self.set_name("robot_stand_in")

    @property
    def station(self):
        return self._station

    @property
    def lcm(self):
        return self._lcm

    @property
    def config(self) -> RobotStandInConfig:
        return self._config

    @property
    def joint_names(self) -> tuple:
        return self._joint_names

    @property
    def robot_id(self) -> int:
        """This robot's instance id (in every status)."""
        return self._robot_id

    @property
    def receiver(self) -> RobotCommandReceiver:
        return self._receiver

    @property
    def encoder(self) -> RobotStatusEncoder:
        return self._encoder


def make_robot_stand_in(station, joint_names, config: Optional[RobotStandInConfig] = None, *,
                        lcm=None, pump_lcm: Optional[bool] = None,
                        rated_current=None, robot_id: Optional[int] = None,
                        wall_clock=time.perf_counter) -> RobotStandIn:
    """Wraps ``station`` (any Diagram with the station interface) as a robot on LCM.

    ``joint_names``: the station's joints in actuator order (what the statuses report; the
    controller's decoder checks them).  ``lcm`` and ``pump_lcm`` as for
    make_hardware_station (None, a URL, a DrakeLcm: pumped here; LcmBuses: not).
    ``rated_current`` [mA]: the robot-side clamp of every applied current (None:
    DEFAULT_RATED_CURRENT).  ``robot_id``: the instance id (None: drawn at random);
    ``wall_clock``: the wall-clock deadline's clock.
    Raises ValueError when the station lacks the interface or the names do not fit.
    """
    config = RobotStandInConfig() if config is None else config
    config.validate()
    bus, pumped = _resolve_lcm(lcm, config.lcm_buses, config.lcm_bus, "robot stand-in")
    return RobotStandIn(station, joint_names, config, bus,
                        pumped if pump_lcm is None else bool(pump_lcm), rated_current,
                        robot_id, wall_clock)


class LcmLoopbackStation(Diagram):
    """A station whose sensors and valves go through LCM: stand-in + hardware station.

    One in-process bus (``memq://``, pumped by an LcmInterfaceSystem here) carries the
    statuses of a RobotStandIn around the simulated station to a HardwareStation and its
    commands back.  The stand-in's status at initialization goes to the hardware station's
    ``initial_status`` (the start-up wait of a real robot, in one process).

    Ports: the HardwareStation's (inputs ``valve_command``, ``reset`` (unless
    ``expose_reset`` is False: then exactly the simulated station's inputs); outputs
    ``joint_position``, ``joint_velocity``, ``load_cell_force``, ``imu``, ``foot_wrenches``,
    ``status_info``, ``supervisor_status``, ``transitions``), and the stand-in's other ports
    (the simulated station's ``true_*`` and other outputs and inputs, ``applied_valve_command``,
    ``command_info``).
    """

    def __init__(self, simulated_station, robot: RobotInterface,
                 hardware_config: HardwareStationConfig, stand_in_config: RobotStandInConfig,
                 lcm_url: str, control_period: float, expose_reset: bool = True,
                 controller_id=None, robot_id=None):
        Diagram.__init__(self)
        lcm, _ = make_lcm({"loopback": DrakeLcmParams(lcm_url=lcm_url)}, "loopback")
        if lcm is None:
            raise ValueError("lcm loopback: the URL must not be memq://null")
        self._lcm = lcm
        builder = DiagramBuilder()
        builder.AddNamedSystem("lcm_interface", LcmInterfaceSystem(lcm))
        self._stand_in = builder.AddSystem(
            make_robot_stand_in(simulated_station, robot.joint_names, stand_in_config, lcm=lcm,
                                pump_lcm=False, rated_current=robot.rated_currents,
                                robot_id=robot_id))
        self._hardware = builder.AddSystem(
            make_hardware_station(robot, hardware_config, lcm=lcm, control_period=control_period,
                                  pump_lcm=False, controller_id=controller_id))
        stand_in, hardware = self._stand_in, self._hardware
        builder.Connect(stand_in.GetOutputPort("status_message"),
                        hardware.GetInputPort("initial_status"))
        for name in ("valve_command", "reset") if expose_reset else ("valve_command",):
            builder.ExportInput(hardware.GetInputPort(name), name)
        hardware_outputs = set()
        for i in range(hardware.num_output_ports()):
            name = hardware.get_output_port(i).get_name()
            hardware_outputs.add(name)
            builder.ExportOutput(hardware.get_output_port(i), name)
        for i in range(stand_in.num_input_ports()):
            port = stand_in.get_input_port(i)
            builder.ExportInput(port, port.get_name())
        for i in range(stand_in.num_output_ports()):
            port = stand_in.get_output_port(i)
            if port.get_name() not in hardware_outputs | {"status_message"}:
                builder.ExportOutput(port, port.get_name())
        builder.BuildInto(self)
        self.set_name("station")

    @property
    def lcm(self):
        return self._lcm

    @property
    def stand_in(self) -> RobotStandIn:
        return self._stand_in

    @property
    def hardware(self) -> HardwareStation:
        return self._hardware

    @property
    def simulated_station(self):
        return self._stand_in.station


def make_lcm_loopback_station(simulated_station, robot,
                              hardware_config: Optional[HardwareStationConfig] = None,
                              stand_in_config: Optional[RobotStandInConfig] = None, *,
                              lcm_url: str = DEFAULT_LOOPBACK_URL,
                              control_period: float = 1e-3, expose_reset: bool = True,
                              controller_id: Optional[int] = None,
                              robot_id: Optional[int] = None) -> LcmLoopbackStation:
    """``simulated_station`` behind LCM (see LcmLoopbackStation); ``robot`` a RobotDescription
    or RobotInterface.  By default the stand-in uses the hardware station's channels; give a
    ``stand_in_config`` with other channels to put something (a faulty network) between them.
    Each ``memq://`` bus is private to its DrakeLcm: two loopback stations do not interfere.
    ``controller_id``, ``robot_id``: the two instance ids (None: drawn at random).
    """
    hardware_config = HardwareStationConfig() if hardware_config is None else hardware_config
    if stand_in_config is None:
        stand_in_config = RobotStandInConfig(status_channel=hardware_config.status_channel,
                                             command_channel=hardware_config.command_channel)
    if not isinstance(robot, RobotInterface):
        robot = robot_interface(robot)
    return LcmLoopbackStation(simulated_station, robot, hardware_config, stand_in_config,
                              lcm_url, control_period, expose_reset, controller_id, robot_id)


@dataclass
class SimulatedRobotStandIn:
    """The simulated robot of a scenario behind LCM, and how it starts.

    ``stand_in`` the RobotStandIn Diagram; ``station`` the `SimulatedStation` (its
    handles: plant, actuator); ``initial_state`` the
    standing [q; v]; ``standing_torque`` [N m] (actuator order) what the chambers hold at
    t = 0 (None: ideal actuation, or not asked by the scenario).
    """

    stand_in: RobotStandIn
    station: object
    initial_state: np.ndarray
    standing_torque: Optional[np.ndarray] = None

    def set_initial_conditions(self, root_context) -> None:
        """Before Simulator.Initialize: the robot standing, as in the balance experiment."""
        plant = self.station.plant
        plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(root_context),
                                        self.initial_state)
        actuator = self.station.actuator
        if actuator is not None and self.standing_torque is not None:
            actuator.set_joint_torque(actuator.GetMyMutableContextFromRoot(root_context),
                                      self.standing_torque)


def make_simulated_robot_stand_in(scenario, *, lcm=None,
                                  config: Optional[RobotStandInConfig] = None
                                  ) -> SimulatedRobotStandIn:
    """The simulated station of ``scenario`` (`make_station`) as a robot on LCM (``lcm`` as for
    make_robot_stand_in), starting as the balance experiment does: standing, with the
    hydraulic chambers holding the torques the controller's first tick asks for.
    """
    description = load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
    robot = robot_interface(description)
    station = make_station(scenario, hardware=False, description=description)
    stand_in = make_robot_stand_in(station, robot.joint_names, config, lcm=lcm,
                                   rated_current=robot.rated_currents)
    initial_state = standing_state(station.plant, description)
    torque = None
    if station.actuator is not None and scenario.actuation.start_with_standing_torques:
        torque = standing_torque(make_hid_controller(scenario, description), description,
                                 standing_com_reference(description, scenario.references.com_offset))
    return SimulatedRobotStandIn(stand_in, station, initial_state, torque)
