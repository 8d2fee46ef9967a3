"""LCM status decoder and command encoder: the controller's side of the hardware station.

On the paper's robot an off-board computer runs the controller at 1 kHz and sends the
servo-valve currents over the network (Herzog et al., ICRA 2014, Sect. III-A); the robot
reports its joint encoders, load cells, pelvis IMU and foot F/T sensors.  Here that link is
LCM (:mod:`hid_drake.lcm`):

    LcmSubscriberSystem(lcmt_hydraulic_robot_status) -> RobotStatusDecoder -> station outputs
    valve_command, mode -> RobotCommandEncoder -> LcmPublisherSystem(lcmt_hydraulic_robot_command)

The decoder's outputs carry exactly the simulated station's port names, so the controller
diagram does not know which station it is connected to.  :func:`add_status_receiver` and
:func:`add_command_sender` add and wire the LCM systems with consistent settings.

The robot's side of the same link (used by the robot stand-in, diagrams/robot_stand_in.py,
and a template for the robot's own software):

    station outputs, command_sequence -> RobotStatusEncoder -> LcmPublisherSystem (1 kHz)
    LcmSubscriberSystem(command) -> RobotCommandReceiver -> valve_command (robot watchdog)
"""

from __future__ import annotations

import itertools
from enum import IntEnum
from typing import Sequence

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem

from hid_drake.lcm import (
    DEFAULT_COMMAND_CHANNEL,
    DEFAULT_STATUS_CHANNEL,
    CommandMode,
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
)

__all__ = ["StatusInfo", "STATUS_INFO_SIZE", "RobotStatusDecoder", "RobotCommandEncoder",
           "make_status_message", "add_status_receiver", "add_command_sender",
           "DEFAULT_QUATERNION_NORM_TOLERANCE", "IMU_SIZE",
           "CommandInfo", "COMMAND_INFO_SIZE", "DEFAULT_COMMAND_TIMEOUT",
           "RobotStatusEncoder", "RobotCommandReceiver"]

IMU_SIZE = 10  # [quaternion w, x, y, z (4); angular velocity (3); specific force (3)]
DEFAULT_QUATERNION_NORM_TOLERANCE = 1e-3


class StatusInfo(IntEnum):
    """Indices of the decoder's ``status_info`` output vector.

    VALID             1 once a status has been accepted (the held values are real data), else 0
    AGE               [s] context time minus the receipt time of the latest accepted status
                      (+inf before the first)
    UTIME             [us] robot clock of the latest accepted status (0 before the first)
    SEQUENCE          sequence number of the latest accepted status (0 before the first)
    COMMAND_SEQUENCE  the latest accepted status's ``command_sequence`` (the last command the
                      robot applied; 0 = none)
    ACCEPTED          number of statuses accepted
    REJECTED          number of statuses rejected (MALFORMED + OUT_OF_ORDER)
    MALFORMED         rejected for wrong sizes, wrong joint names, non-finite values, a
                      quaternion off unit norm or a sequence number < 1
    OUT_OF_ORDER      rejected for a sequence number not above the latest accepted one
    SEQUENCE_GAPS     sequence numbers skipped between consecutive accepted statuses
                      (dropped, malformed or late messages)
    RECEIPT_TIME      [s] context time at which the latest accepted status was examined (NaN
                      before the first)
    """

    VALID = 0
    AGE = 1
    UTIME = 2
    SEQUENCE = 3
    COMMAND_SEQUENCE = 4
    ACCEPTED = 5
    REJECTED = 6
    MALFORMED = 7
    OUT_OF_ORDER = 8
    SEQUENCE_GAPS = 9
    RECEIPT_TIME = 10


STATUS_INFO_SIZE = len(StatusInfo)


class _Stream(IntEnum):
    """Indices of the decoder's discrete state group 1 (message-stream bookkeeping)."""

    LAST_SEEN_SEQUENCE = 0  # key (sequence, utime) of the last message examined
    LAST_SEEN_UTIME = 1
    VALID = 2
    SEQUENCE = 3
    UTIME = 4
    COMMAND_SEQUENCE = 5
    RECEIPT_TIME = 6
    ACCEPTED = 7
    MALFORMED = 8
    OUT_OF_ORDER = 9
    SEQUENCE_GAPS = 10


_STREAM_SIZE = len(_Stream)
_COPIED_FIELDS = ("VALID", "UTIME", "SEQUENCE", "COMMAND_SEQUENCE", "ACCEPTED", "MALFORMED",
                  "OUT_OF_ORDER", "SEQUENCE_GAPS")
_INFO_COPIED = np.array([StatusInfo[name] for name in _COPIED_FIELDS])
_STREAM_COPIED = np.array([_Stream[name] for name in _COPIED_FIELDS])
# plain ints for the per-step code (enum attribute access costs ~75 ns each)
_INFO_REJECTED, _INFO_RECEIPT_TIME, _INFO_AGE = (int(StatusInfo.REJECTED),
                                                 int(StatusInfo.RECEIPT_TIME),
                                                 int(StatusInfo.AGE))
_STREAM_MALFORMED, _STREAM_OUT_OF_ORDER = int(_Stream.MALFORMED), int(_Stream.OUT_OF_ORDER)
_STREAM_VALID, _STREAM_RECEIPT_TIME = int(_Stream.VALID), int(_Stream.RECEIPT_TIME)


def make_status_message(joint_names: Sequence[str], joint_position, joint_velocity,
                        load_cell_force, imu, foot_wrenches, utime: int, sequence: int,
                        command_sequence: int = 0) -> lcmt_hydraulic_robot_status:
    """An ``lcmt_hydraulic_robot_status`` from station-port-shaped arrays.

    ``imu`` (10) = [quaternion w, x, y, z; angular velocity; specific force];
    ``foot_wrenches`` (6 c) = per foot [f; m].  No checks: this is also how tests build
    malformed messages.
    """
    imu = np.asarray(imu, dtype=float)
    wrenches = np.asarray(foot_wrenches, dtype=float).reshape(-1, 6)
    msg = lcmt_hydraulic_robot_status()
    msg.utime = int(utime)
    msg.sequence = int(sequence)
    msg.command_sequence = int(command_sequence)
    msg.num_joints = len(joint_names)
    msg.joint_name = list(joint_names)
    msg.joint_position = np.asarray(joint_position, dtype=float).tolist()
    msg.joint_velocity = np.asarray(joint_velocity, dtype=float).tolist()
    msg.load_cell_force = np.asarray(load_cell_force, dtype=float).tolist()
    msg.imu_orientation = imu[0:4].tolist()
    msg.imu_angular_velocity = imu[4:7].tolist()
    msg.imu_linear_acceleration = imu[7:10].tolist()
    msg.num_feet = wrenches.shape[0]
    msg.foot_wrench = wrenches.tolist()
    return msg


class RobotStatusDecoder(LeafSystem):
    """Decodes and checks robot status messages; exposes the station's sensor output ports.

    The sensors of the paper's robot (Sect. III-A): joint position sensors, a load cell on
    each piston, a pelvis IMU (orientation, angular velocity, linear acceleration) and a
    6-axis force sensor in each foot, sampled and sent at 1 kHz.

    Every message on the input is examined once (a message is identified by its
    (sequence, utime) pair; the subscriber's default "no message yet", all zeros, is never
    examined).  It is **accepted** when it is well formed -- ``num_joints`` = n with the
    expected joint names in actuator order, ``num_feet`` = c, every array of the declared
    size, every number finite, the quaternion within ``quaternion_norm_tolerance`` of unit
    norm, sequence >= 1 -- and its sequence number is above the latest accepted one.
    Otherwise it is **rejected** and counted (malformed / out of order) and never passed on:
    the outputs keep the last accepted values.  An accepted quaternion is normalised.

    A per-step discrete update examines the input at every simulator step (a message already
    examined is skipped: no state write) and the outputs read the state (sample and hold).
    The LcmSubscriberSystem delivers a message by an unrestricted update at the time t it is
    handled, which Drake runs before the discrete updates of the same step, so the message
    is examined and on the outputs from t on: no sample delay is added (a consumer updating
    periodically at the control rate reads it at its next update, as it would read a
    simulated station's output).  The receipt time (for the message age) is that t.
    Before the first accepted status the sensor outputs hold placeholders (zeros, identity
    quaternion) and ``status_info[VALID]`` is 0: a consumer must check it (the
    SafetySupervisor sends only "off" until then).

    The first status.  Consumers that initialise from their inputs (the StateEstimator, the
    torque loop) would start from those placeholders, since an LcmSubscriberSystem delivers
    nothing before the simulator's first step.  So the optional ``initial_status`` input is
    examined (checked and counted exactly like a received one) by an *unrestricted*
    initialization event, which Drake runs before every discrete initialization event: the
    robot's status waited for before the start is on the outputs from t0 (receipt time t0).
    Leave it unconnected to start from the placeholders.  The same status arriving again over
    LCM (same sequence and utime) is not examined twice.

    Input ports:
      - ``lcm_status`` (abstract, ``lcmt_hydraulic_robot_status``): from
        ``LcmSubscriberSystem.Make(channel, lcmt_hydraulic_robot_status, lcm)``.
      - ``initial_status`` (abstract, ``lcmt_hydraulic_robot_status``): optional; read only
        at initialization (see above).

    Output ports (the station interface; actuator order, contact order):
      - ``joint_position`` (n) [rad]
      - ``joint_velocity`` (n) [rad/s]
      - ``load_cell_force`` (n) [N]: piston force of each joint's load cell
      - ``imu`` (10): quaternion w, x, y, z of the IMU frame in world (4); angular velocity
        in the IMU frame (3) [rad/s]; specific force in the IMU frame (3) [m/s^2]
      - ``foot_wrenches`` (6 c): per foot [f (3) N; m (3) N m] in the sole frame about the
        sole origin
      - ``status_info`` (``STATUS_INFO_SIZE``): see :class:`StatusInfo` (validity, message
        age [s], robot utime [us], sequence numbers, accepted / rejected / malformed /
        out-of-order / sequence-gap counts, receipt time [s]).

    Raises ValueError at construction for no or duplicate joint names, a negative contact
    count or a non-positive quaternion tolerance.  A robot that restarts its sequence numbers
    is rejected as out of order until the controller is restarted (fail safe).
    """

    def __init__(self, joint_names: Sequence[str], num_contacts: int,
                 quaternion_norm_tolerance: float = DEFAULT_QUATERNION_NORM_TOLERANCE):
        super().__init__()
        joint_names = tuple(joint_names)
        if not joint_names:
            raise ValueError("RobotStatusDecoder: need at least one joint name")
        if len(set(joint_names)) != len(joint_names):
            raise ValueError(f"RobotStatusDecoder: duplicate joint names {joint_names}")
        if not all(isinstance(name, str) for name in joint_names):
            raise ValueError("RobotStatusDecoder: joint names must be strings")
        if int(num_contacts) != num_contacts or num_contacts < 0:
            raise ValueError(f"RobotStatusDecoder: num_contacts must be an integer >= 0, "
                             f"got {num_contacts}")
        if not (np.isfinite(quaternion_norm_tolerance) and quaternion_norm_tolerance > 0):
            raise ValueError("RobotStatusDecoder: quaternion_norm_tolerance must be > 0")
        self._joint_names = joint_names
        self._joint_name_list = list(joint_names)
        n = self._n = len(joint_names)
        c = self._c = int(num_contacts)
        self._quaternion_tolerance = float(quaternion_norm_tolerance)

        # held measurements = [q (n); v (n); load-cell force (n); imu (10); wrenches (6c)]
        self._slices = {}
        start = 0
        for name, size in (("joint_position", n), ("joint_velocity", n),
                           ("load_cell_force", n), ("imu", IMU_SIZE), ("foot_wrenches", 6 * c)):
            self._slices[name] = slice(start, start + size)
            start += size
        imu_start = self._slices["imu"].start
        self._quaternion_slice = slice(imu_start, imu_start + 4)
        held0 = np.zeros(start)
        held0[imu_start] = 1.0  # identity quaternion placeholder
        self._held_index = self.DeclareDiscreteState(held0)
        self._stream_index = self.DeclareDiscreteState(np.zeros(_STREAM_SIZE))

        self._message_port = self.DeclareAbstractInputPort(
            "lcm_status", Value[object](lcmt_hydraulic_robot_status()))
        self._initial_port = self.DeclareAbstractInputPort(
            "initial_status", Value[object](lcmt_hydraulic_robot_status()))
        held = {self.discrete_state_ticket(self._held_index)}
        for name, sl in self._slices.items():
            self.DeclareVectorOutputPort(name, sl.stop - sl.start, self._make_held_output(sl),
                                         prerequisites_of_calc=held)
        self.DeclareVectorOutputPort(
            "status_info", STATUS_INFO_SIZE, self._calc_status_info,
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index),
                                   self.time_ticket()})
        self.DeclarePerStepDiscreteUpdateEvent(self._examine)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._examine_initial_status)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._joint_names

    @property
    def num_contacts(self) -> int:
        return self._c

    def well_formed(self, msg) -> bool:
        """Whether ``msg`` passes the checks of a status (sizes, names, finite values,
        quaternion norm, sequence >= 1); the order is not judged."""
        return isinstance(msg, lcmt_hydraulic_robot_status) \
            and self._well_formed_values(msg) is not None

    # -- examination of one message ----------------------------------------------------

    def _well_formed_values(self, msg) -> np.ndarray | None:
        """The held-measurement vector of ``msg``, or None when it is malformed."""
        n, c = self._n, self._c
        try:
            if (msg.num_joints != n or msg.num_feet != c or msg.sequence < 1
                    or len(msg.joint_position) != n or len(msg.joint_velocity) != n
                    or len(msg.load_cell_force) != n or len(msg.imu_orientation) != 4
                    or len(msg.imu_angular_velocity) != 3
                    or len(msg.imu_linear_acceleration) != 3 or len(msg.foot_wrench) != c
                    or not all(len(wrench) == 6 for wrench in msg.foot_wrench)
                    or list(msg.joint_name) != self._joint_name_list):
                return None
            # one conversion of the concatenated fields (cheaper than one array per field)
            values = np.array(tuple(msg.joint_position) + tuple(msg.joint_velocity)
                              + tuple(msg.load_cell_force) + tuple(msg.imu_orientation)
                              + tuple(msg.imu_angular_velocity)
                              + tuple(msg.imu_linear_acceleration)
                              + tuple(itertools.chain.from_iterable(msg.foot_wrench)),
                              dtype=float)
        except (TypeError, ValueError):
            return None
        if not np.isfinite(values).all():
            return None
        q = self._quaternion_slice
        norm = np.sqrt(values[q] @ values[q])
        if abs(norm - 1.0) > self._quaternion_tolerance:
            return None
        values[q] /= norm
        return values

    @staticmethod
    def _checked_message(msg, port_name: str):
        if not isinstance(msg, lcmt_hydraulic_robot_status):
            raise ValueError(f"RobotStatusDecoder: input '{port_name}' must hold an "
                             f"lcmt_hydraulic_robot_status, got {type(msg).__name__}")
        return msg

    def _examined(self, msg, stream: np.ndarray, now: float):
        """(stream, held values or None) after examining ``msg``; None for no change.

        ``stream`` is the current bookkeeping (not modified)."""
        S = _Stream
        if msg.sequence == 0 and msg.utime == 0:
            return None  # the subscriber's "no message yet" default
        if msg.sequence == stream[S.LAST_SEEN_SEQUENCE] and msg.utime == stream[S.LAST_SEEN_UTIME]:
            return None  # examined before
        stream = stream.copy()
        stream[S.LAST_SEEN_SEQUENCE] = msg.sequence
        stream[S.LAST_SEEN_UTIME] = msg.utime
        values = self._well_formed_values(msg)
        if values is None:
            stream[S.MALFORMED] += 1
        elif stream[S.VALID] and msg.sequence <= stream[S.SEQUENCE]:
            stream[S.OUT_OF_ORDER] += 1
            values = None
        else:
            if stream[S.VALID]:
                stream[S.SEQUENCE_GAPS] += msg.sequence - stream[S.SEQUENCE] - 1
            stream[S.VALID] = 1.0
            stream[S.SEQUENCE] = msg.sequence
            stream[S.UTIME] = msg.utime
            stream[S.COMMAND_SEQUENCE] = msg.command_sequence
            stream[S.RECEIPT_TIME] = now
            stream[S.ACCEPTED] += 1
        return stream, values

    def _examine(self, context, discrete_state):
        msg = self._checked_message(self._message_port.Eval(context), "lcm_status")
        result = self._examined(msg, context.get_discrete_state(self._stream_index).value(),
                                context.get_time())
        if result is None:
            return EventStatus.DidNothing()
        stream, values = result
        if values is not None:
            discrete_state.set_value(self._held_index, values)
        discrete_state.set_value(self._stream_index, stream)
        return EventStatus.Succeeded()

    def _examine_initial_status(self, context, state):
        if not self._initial_port.HasValue(context):
            return EventStatus.DidNothing()
        msg = self._checked_message(self._initial_port.Eval(context), "initial_status")
        result = self._examined(msg, context.get_discrete_state(self._stream_index).value(),
                                context.get_time())
        if result is None:
            return EventStatus.DidNothing()
        stream, values = result
        discrete_state = state.get_mutable_discrete_state()
        if values is not None:
            discrete_state.get_mutable_vector(self._held_index).SetFromVector(values)
        discrete_state.get_mutable_vector(self._stream_index).SetFromVector(stream)
        return EventStatus.Succeeded()

    # -- outputs -------------------------------------------------------------------------

    def _make_held_output(self, sl: slice):
        def calc(context, output: BasicVector):
            output.SetFromVector(context.get_discrete_state(self._held_index).value()[sl])
        return calc

    def _calc_status_info(self, context, output: BasicVector):
        stream = context.get_discrete_state(self._stream_index).value()
        info = np.empty(STATUS_INFO_SIZE)
        info[_INFO_COPIED] = stream[_STREAM_COPIED]
        info[_INFO_REJECTED] = stream[_STREAM_MALFORMED] + stream[_STREAM_OUT_OF_ORDER]
        if stream[_STREAM_VALID] > 0:
            receipt = stream[_STREAM_RECEIPT_TIME]
            info[_INFO_RECEIPT_TIME] = receipt
            info[_INFO_AGE] = context.get_time() - receipt
        else:
            info[_INFO_RECEIPT_TIME] = np.nan
            info[_INFO_AGE] = np.inf
        output.SetFromVector(info)


def _check_period_and_offset(owner: str, period: float, offset: float) -> None:
    if not (np.isfinite(period) and period > 0):
        raise ValueError(f"{owner}: publish_period must be > 0, got {period}")
    if not (np.isfinite(offset) and 0 <= offset < period):
        raise ValueError(f"{owner}: publish_offset must be in [0, publish_period), got {offset}")


class RobotCommandEncoder(LeafSystem):
    """Packs the (supervised) valve currents and mode into a robot command message.

    The paper's off-board computer sends "the desired current applied to each valve" at
    1 kHz (Sect. III-A); the currents come from the torque loop (Eq. 15) through the
    SafetySupervisor, which also chooses the mode.

    The sequence number is discrete state, starting at 1 and incremented by a periodic
    update with ``publish_period`` and ``publish_offset``: connect the output to an
    ``LcmPublisherSystem`` with the same period and offset (:func:`add_command_sender`
    does), then the k-th published command (k = 1, 2, ...) carries sequence k (Drake
    publishes at t before it updates at t).  ``utime`` is the context time in
    microseconds.  Defensive repacking: a mode that is not OFF/DAMP/RUN or any non-finite
    current gives an OFF command, and an OFF command always carries zero currents.

    Input ports:
      - ``valve_command`` (n) [mA]: servo-valve currents, actuator order.
      - ``mode`` (1): a :class:`~hid_drake.lcm.CommandMode` value (0 off, 1 damp, 2 run).

    Output ports:
      - ``lcm_command`` (abstract, ``lcmt_hydraulic_robot_command``): for
        ``LcmPublisherSystem.Make(channel, lcmt_hydraulic_robot_command, lcm, publish_period)``.

    Raises ValueError at construction for n < 1, a non-positive period or an offset outside
    [0, period).
    """

    def __init__(self, num_joints: int, publish_period: float = 1e-3,
                 publish_offset: float = 0.0):
        super().__init__()
        if int(num_joints) != num_joints or num_joints < 1:
            raise ValueError(f"RobotCommandEncoder: num_joints must be an integer >= 1, "
                             f"got {num_joints}")
        _check_period_and_offset("RobotCommandEncoder", publish_period, publish_offset)
        self._n = int(num_joints)
        self._period = float(publish_period)
        self._offset = float(publish_offset)
        self._valve_port = self.DeclareVectorInputPort("valve_command", self._n)
        self._mode_port = self.DeclareVectorInputPort("mode", 1)
        self._sequence_index = self.DeclareDiscreteState(np.ones(1))
        self.DeclareAbstractOutputPort(
            "lcm_command", lambda: Value[object](lcmt_hydraulic_robot_command()),
            self._calc_command,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket(),
                                   self.time_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, self._offset, self._advance_sequence)

    @property
    def publish_period(self) -> float:
        return self._period

    @property
    def publish_offset(self) -> float:
        return self._offset

    def _advance_sequence(self, context, discrete_state):
        sequence = context.get_discrete_state(self._sequence_index).value()
        discrete_state.set_value(self._sequence_index, sequence + 1.0)
        return EventStatus.Succeeded()

    def _calc_command(self, context, value):
        currents = self._valve_port.Eval(context)
        mode_value = self._mode_port.Eval(context)[0]
        known = (CommandMode.DAMP, CommandMode.RUN)
        mode = CommandMode.OFF
        if np.isfinite(currents).all() and mode_value in known:
            mode = CommandMode(int(mode_value))
        msg = lcmt_hydraulic_robot_command()
        msg.utime = int(round(context.get_time() * 1e6))
        msg.sequence = int(context.get_discrete_state(self._sequence_index).value()[0])
        msg.num_joints = self._n
        msg.valve_current = (currents.tolist() if mode != CommandMode.OFF
                             else [0.0] * self._n)
        msg.mode = int(mode)
        value.set_value(msg)


def add_status_receiver(builder, lcm, joint_names: Sequence[str], num_contacts: int,
                        channel: str = DEFAULT_STATUS_CHANNEL, **decoder_options):
    """Adds ``LcmSubscriberSystem`` -> :class:`RobotStatusDecoder`; returns (subscriber, decoder).

    The diagram must also hold a ``LcmInterfaceSystem(lcm)`` (or the caller must call
    ``lcm.HandleSubscriptions``) for messages to arrive.
    """
    subscriber = builder.AddNamedSystem(
        "robot_status_subscriber",
        LcmSubscriberSystem.Make(channel, lcmt_hydraulic_robot_status, lcm))
    decoder = builder.AddNamedSystem(
        "robot_status_decoder", RobotStatusDecoder(joint_names, num_contacts, **decoder_options))
    builder.Connect(subscriber.get_output_port(), decoder.GetInputPort("lcm_status"))
    return subscriber, decoder


def add_command_sender(builder, lcm, num_joints: int, channel: str = DEFAULT_COMMAND_CHANNEL,
                       publish_period: float = 1e-3, publish_offset: float = 0.0):
    """Adds :class:`RobotCommandEncoder` -> ``LcmPublisherSystem`` at ``publish_period``
    (and ``publish_offset``).

    Returns (encoder, publisher); connect ``valve_command`` and ``mode`` of the encoder.
    """
    encoder = builder.AddNamedSystem(
        "robot_command_encoder", RobotCommandEncoder(num_joints, publish_period, publish_offset))
    publisher = builder.AddNamedSystem(
        "robot_command_publisher",
        LcmPublisherSystem.Make(channel, lcmt_hydraulic_robot_command, lcm,
                                publish_period=publish_period, publish_offset=publish_offset))
    builder.Connect(encoder.GetOutputPort("lcm_command"), publisher.get_input_port())
    return encoder, publisher


# ------------------------------------------------------------------ the robot's side


class RobotStatusEncoder(LeafSystem):
    """Packs the robot's sensor readings into status messages (the robot's side of the link).

    The paper's robot samples its joint position sensors, load cells, pelvis IMU and foot
    force sensors and sends them to the off-board controller at 1 kHz (Sect. III-A).  The
    inputs are the station's sensor output ports; the message is
    :func:`make_status_message` of them (no checks: a robot reports what it measures, the
    controller's RobotStatusDecoder judges it).

    ``sequence`` is discrete state starting at 1, incremented by a periodic update with
    ``publish_period`` and ``publish_offset``: connect the output to an
    ``LcmPublisherSystem`` with the same period and offset, then the k-th published status
    carries sequence k + 1: the status at initialization is number 1 (an initialization
    event counts it), as the robot's status that a controller waits for before it starts
    (HardwareStation's ``initial_status``); ``utime`` is the context time [us] (the robot
    clock).  ``command_sequence`` is sampled by the same update: a status published at t
    carries the ``command_sequence`` input as it was at the update at t - publish_period,
    i.e. a command that was on the valves for at least the whole period before these
    readings.

    Input ports:
      - ``joint_position`` (n) [rad], ``joint_velocity`` (n) [rad/s],
        ``load_cell_force`` (n) [N] (actuator order)
      - ``imu`` (10): quaternion w, x, y, z; angular velocity [rad/s]; specific force [m/s^2]
      - ``foot_wrenches`` (6 c): per foot [f (3) N; m (3) N m], sole frame, contact order
      - ``command_sequence`` (1): sequence number of the command being applied (0: none);
        optional (unconnected = 0).

    Output ports:
      - ``lcm_status`` (abstract, ``lcmt_hydraulic_robot_status``).

    Raises ValueError at construction for no or duplicate joint names, a negative contact
    count, a non-positive period or an offset outside [0, period).
    """

    def __init__(self, joint_names: Sequence[str], num_contacts: int,
                 publish_period: float = 1e-3, publish_offset: float = 0.0):
        super().__init__()
        joint_names = tuple(joint_names)
        if not joint_names or len(set(joint_names)) != len(joint_names) \
                or not all(isinstance(name, str) for name in joint_names):
            raise ValueError(f"RobotStatusEncoder: need distinct joint names, got {joint_names}")
        if int(num_contacts) != num_contacts or num_contacts < 0:
            raise ValueError(f"RobotStatusEncoder: num_contacts must be an integer >= 0, "
                             f"got {num_contacts}")
        _check_period_and_offset("RobotStatusEncoder", publish_period, publish_offset)
        self._joint_names = list(joint_names)
        n, c = len(joint_names), int(num_contacts)
        self._period = float(publish_period)
        self._offset = float(publish_offset)
        self._ports = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("joint_position", n), ("joint_velocity", n), ("load_cell_force", n),
            ("imu", IMU_SIZE), ("foot_wrenches", 6 * c))}
        self._command_sequence_port = self.DeclareVectorInputPort("command_sequence", 1)
        # [sequence of the next status, command_sequence sampled at the latest update]
        self._counter_index = self.DeclareDiscreteState(np.array([1.0, 0.0]))
        self.DeclareAbstractOutputPort(
            "lcm_status", lambda: Value[object](lcmt_hydraulic_robot_status()),
            self._calc_status,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket(),
                                   self.time_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, self._offset, self._advance)
        self.DeclareInitializationDiscreteUpdateEvent(self._advance)

    @property
    def publish_period(self) -> float:
        return self._period

    @property
    def publish_offset(self) -> float:
        return self._offset

    def _command_sequence(self, context) -> float:
        if not self._command_sequence_port.HasValue(context):
            return 0.0
        return float(self._command_sequence_port.Eval(context)[0])

    def _advance(self, context, discrete_state):
        sequence = context.get_discrete_state(self._counter_index).value()[0]
        discrete_state.set_value(self._counter_index,
                                 np.array([sequence + 1.0, self._command_sequence(context)]))
        return EventStatus.Succeeded()

    def _calc_status(self, context, value):
        sequence, command_sequence = context.get_discrete_state(self._counter_index).value()
        ports = self._ports
        value.set_value(make_status_message(
            self._joint_names, ports["joint_position"].Eval(context),
            ports["joint_velocity"].Eval(context), ports["load_cell_force"].Eval(context),
            ports["imu"].Eval(context), ports["foot_wrenches"].Eval(context),
            utime=int(round(context.get_time() * 1e6)), sequence=int(sequence),
            command_sequence=int(command_sequence)))


DEFAULT_COMMAND_TIMEOUT = 0.020  # [s] the robot's command watchdog


class CommandInfo(IntEnum):
    """Indices of the RobotCommandReceiver's ``command_info`` output vector.

    VALID           1 once a command has been accepted, else 0
    APPLIED_MODE    CommandMode whose currents are on the valves now (OFF before the first
                    command and while the watchdog has tripped)
    AGE             [s] context time minus the receipt time of the latest accepted command
                    (+inf before the first)
    SEQUENCE        sequence number of the latest accepted command (0 before the first)
    ACCEPTED        number of commands accepted
    REJECTED        number rejected (MALFORMED + OUT_OF_ORDER)
    MALFORMED       rejected for a wrong size, a non-finite current, an unknown mode or a
                    sequence number < 1
    OUT_OF_ORDER    rejected for a sequence number not above the latest accepted one
    SEQUENCE_GAPS   sequence numbers skipped between consecutive accepted commands
    WATCHDOG_TRIPS  times the latest accepted command became older than the timeout
    TIMED_OUT       1 while the latest accepted command is older than the timeout
    RECEIPT_TIME    [s] context time of the latest accepted command (NaN before the first)
    RESTARTS        commands accepted with a sequence not above the latest one because the
                    watchdog had tripped (a restarted controller numbering from 1 again)
    """

    VALID = 0
    APPLIED_MODE = 1
    AGE = 2
    SEQUENCE = 3
    ACCEPTED = 4
    REJECTED = 5
    MALFORMED = 6
    OUT_OF_ORDER = 7
    SEQUENCE_GAPS = 8
    WATCHDOG_TRIPS = 9
    TIMED_OUT = 10
    RECEIPT_TIME = 11
    RESTARTS = 12


COMMAND_INFO_SIZE = len(CommandInfo)


class _Commands(IntEnum):
    """Indices of the receiver's discrete state group 1 (command-stream bookkeeping)."""

    LAST_SEEN_SEQUENCE = 0
    LAST_SEEN_UTIME = 1
    VALID = 2
    SEQUENCE = 3
    MODE = 4
    RECEIPT_TIME = 5
    ACCEPTED = 6
    MALFORMED = 7
    OUT_OF_ORDER = 8
    SEQUENCE_GAPS = 9
    WATCHDOG_TRIPS = 10
    TIMED_OUT = 11
    RESTARTS = 12


_APPLIED_MODES = (float(CommandMode.DAMP), float(CommandMode.RUN))


class RobotCommandReceiver(LeafSystem):
    """Checks the controller's commands and drives the valves: the robot's side of the link.

    On the paper's robot the off-board controller sends "the desired current applied to each
    valve" at 1 kHz (Sect. III-A); the robot applies them.  Every command on the input is
    examined once (identified by (sequence, utime); the subscriber's all-zero default is never
    examined), as the RobotStatusDecoder does with statuses: it is **accepted** when
    ``num_joints`` = n with n currents, all finite, the mode is OFF, DAMP or RUN and
    sequence >= 1, and its sequence is above the latest accepted one -- or the watchdog
    has tripped (below): then a well-formed command starts a new session whatever its
    sequence, so that a restarted controller, numbering from 1 again, is obeyed once it has
    been silent for the timeout; otherwise it is rejected, counted and never applied.

    The valves get the latest accepted command's currents when its mode is RUN or DAMP, and
    zero current (spool at null, the servo valve's fail-safe: the joint is hydraulically
    locked) when its mode is OFF, before the first command, and while the command is older
    than ``command_timeout`` (the robot's own watchdog: a silent or dead controller).  The
    watchdog is not latched: a fresh RUN command drives the valves again (latching is the
    controller's SafetySupervisor's job; it also counts its DAMP entries).

    Timing as in RobotStatusDecoder: a per-step discrete update examines the input (a command
    handled at t is on the outputs from t on; the robot's actuators read it at their next
    update), and the outputs read the state; the watchdog compares the context time with
    the receipt time.

    Input ports:
      - ``lcm_command`` (abstract, ``lcmt_hydraulic_robot_command``): from
        ``LcmSubscriberSystem.Make(channel, lcmt_hydraulic_robot_command, lcm)``.

    Output ports:
      - ``valve_command`` (n) [mA]: the currents applied to the valves (actuator order).
      - ``command_sequence`` (1): sequence of the latest accepted command (0: none), for the
        status message.
      - ``command_info`` (``COMMAND_INFO_SIZE``): see :class:`CommandInfo`.

    Raises ValueError at construction for n < 1 or a non-positive timeout.
    """

    def __init__(self, num_joints: int, command_timeout: float = DEFAULT_COMMAND_TIMEOUT):
        super().__init__()
        if int(num_joints) != num_joints or num_joints < 1:
            raise ValueError(f"RobotCommandReceiver: num_joints must be an integer >= 1, "
                             f"got {num_joints}")
        if not (np.isfinite(command_timeout) and command_timeout > 0):
            raise ValueError(f"RobotCommandReceiver: command_timeout must be > 0, "
                             f"got {command_timeout}")
        self._n = int(num_joints)
        self._timeout = float(command_timeout)
        self._message_port = self.DeclareAbstractInputPort(
            "lcm_command", Value[object](lcmt_hydraulic_robot_command()))
        self._currents_index = self.DeclareDiscreteState(np.zeros(self._n))
        stream0 = np.zeros(len(_Commands))
        stream0[_Commands.RECEIPT_TIME] = np.nan
        self._stream_index = self.DeclareDiscreteState(stream0)
        state_and_time = {self.xd_ticket(), self.time_ticket()}
        self.DeclareVectorOutputPort("valve_command", self._n, self._calc_valve_command,
                                     prerequisites_of_calc=state_and_time)
        self.DeclareVectorOutputPort(
            "command_sequence", 1,
            lambda context, output: output.SetAtIndex(0, self._stream(context)[_Commands.SEQUENCE]),
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index)})
        self.DeclareVectorOutputPort("command_info", COMMAND_INFO_SIZE, self._calc_info,
                                     prerequisites_of_calc=state_and_time)
        self.DeclarePerStepDiscreteUpdateEvent(self._examine)

    @property
    def command_timeout(self) -> float:
        return self._timeout

    def _stream(self, context) -> np.ndarray:
        return context.get_discrete_state(self._stream_index).value()

    def _timed_out(self, stream: np.ndarray, now: float) -> bool:
        return (bool(stream[_Commands.VALID])
                and now - stream[_Commands.RECEIPT_TIME] > self._timeout)

    def _applying(self, stream: np.ndarray, now: float) -> bool:
        return stream[_Commands.MODE] in _APPLIED_MODES and not self._timed_out(stream, now)

    def _well_formed_currents(self, msg) -> np.ndarray | None:
        try:
            if (msg.num_joints != self._n or len(msg.valve_current) != self._n
                    or msg.sequence < 1 or msg.mode not in (CommandMode.OFF, CommandMode.DAMP,
                                                            CommandMode.RUN)):
                return None
            currents = np.array(msg.valve_current, dtype=float)
        except (TypeError, ValueError):
            return None
        return currents if np.isfinite(currents).all() else None

    def _examine(self, context, discrete_state):
        msg = self._message_port.Eval(context)
        if not isinstance(msg, lcmt_hydraulic_robot_command):
            raise ValueError(f"RobotCommandReceiver: input 'lcm_command' must hold an "
                             f"lcmt_hydraulic_robot_command, got {type(msg).__name__}")
        K = _Commands
        stream = self._stream(context)
        now = context.get_time()
        new_message = not ((msg.sequence == 0 and msg.utime == 0)  # the "no message" default
                           or (msg.sequence == stream[K.LAST_SEEN_SEQUENCE]
                               and msg.utime == stream[K.LAST_SEEN_UTIME]))
        timed_out = self._timed_out(stream, now)
        trips = timed_out and not stream[K.TIMED_OUT]
        if not (new_message or trips):
            return EventStatus.DidNothing()
        stream = stream.copy()
        if trips:
            stream[K.TIMED_OUT] = 1.0
            stream[K.WATCHDOG_TRIPS] += 1
        if new_message:
            stream[K.LAST_SEEN_SEQUENCE] = msg.sequence
            stream[K.LAST_SEEN_UTIME] = msg.utime
            currents = self._well_formed_currents(msg)
            restart = bool(stream[K.VALID]) and msg.sequence <= stream[K.SEQUENCE]
            if currents is None:
                stream[K.MALFORMED] += 1
            elif restart and not timed_out:
                stream[K.OUT_OF_ORDER] += 1
            else:
                if restart:
                    stream[K.RESTARTS] += 1
                elif stream[K.VALID]:
                    stream[K.SEQUENCE_GAPS] += msg.sequence - stream[K.SEQUENCE] - 1
                stream[K.VALID] = 1.0
                stream[K.SEQUENCE] = msg.sequence
                stream[K.MODE] = msg.mode
                stream[K.RECEIPT_TIME] = now
                stream[K.ACCEPTED] += 1
                stream[K.TIMED_OUT] = 0.0
                discrete_state.set_value(self._currents_index, currents)
        discrete_state.set_value(self._stream_index, stream)
        return EventStatus.Succeeded()

    def _calc_valve_command(self, context, output: BasicVector):
        if self._applying(self._stream(context), context.get_time()):
            output.SetFromVector(context.get_discrete_state(self._currents_index).value())
        else:
            output.SetFromVector(np.zeros(self._n))

    def _calc_info(self, context, output: BasicVector):
        K, I = _Commands, CommandInfo
        stream = self._stream(context)
        now = context.get_time()
        info = np.empty(COMMAND_INFO_SIZE)
        for name in ("VALID", "SEQUENCE", "ACCEPTED", "MALFORMED", "OUT_OF_ORDER",
                     "SEQUENCE_GAPS", "WATCHDOG_TRIPS", "RECEIPT_TIME", "RESTARTS"):
            info[I[name]] = stream[K[name]]
        info[I.REJECTED] = stream[K.MALFORMED] + stream[K.OUT_OF_ORDER]
        timed_out = self._timed_out(stream, now)
        info[I.TIMED_OUT] = float(timed_out)
        info[I.APPLIED_MODE] = stream[K.MODE] if self._applying(stream, now) else CommandMode.OFF
        info[I.AGE] = now - stream[K.RECEIPT_TIME] if stream[K.VALID] else np.inf
        output.SetFromVector(info)
