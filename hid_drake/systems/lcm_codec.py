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
           "DEFAULT_QUATERNION_NORM_TOLERANCE", "IMU_SIZE"]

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

    Input ports:
      - ``lcm_status`` (abstract, ``lcmt_hydraulic_robot_status``): from
        ``LcmSubscriberSystem.Make(channel, lcmt_hydraulic_robot_status, lcm)``.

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
        held = {self.discrete_state_ticket(self._held_index)}
        for name, sl in self._slices.items():
            self.DeclareVectorOutputPort(name, sl.stop - sl.start, self._make_held_output(sl),
                                         prerequisites_of_calc=held)
        self.DeclareVectorOutputPort(
            "status_info", STATUS_INFO_SIZE, self._calc_status_info,
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index),
                                   self.time_ticket()})
        self.DeclarePerStepDiscreteUpdateEvent(self._examine)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._joint_names

    @property
    def num_contacts(self) -> int:
        return self._c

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

    def _examine(self, context, discrete_state):
        msg = self._message_port.Eval(context)
        if not isinstance(msg, lcmt_hydraulic_robot_status):
            raise ValueError(f"RobotStatusDecoder: input 'lcm_status' must hold an "
                             f"lcmt_hydraulic_robot_status, got {type(msg).__name__}")
        stream = context.get_discrete_state(self._stream_index).value()
        S = _Stream
        if msg.sequence == stream[S.LAST_SEEN_SEQUENCE] and msg.utime == stream[S.LAST_SEEN_UTIME]:
            return EventStatus.DidNothing()  # examined before (or the all-zero default)
        stream = stream.copy()
        stream[S.LAST_SEEN_SEQUENCE] = msg.sequence
        stream[S.LAST_SEEN_UTIME] = msg.utime
        values = self._well_formed_values(msg)
        if values is None:
            stream[S.MALFORMED] += 1
        elif stream[S.VALID] and msg.sequence <= stream[S.SEQUENCE]:
            stream[S.OUT_OF_ORDER] += 1
        else:
            if stream[S.VALID]:
                stream[S.SEQUENCE_GAPS] += msg.sequence - stream[S.SEQUENCE] - 1
            stream[S.VALID] = 1.0
            stream[S.SEQUENCE] = msg.sequence
            stream[S.UTIME] = msg.utime
            stream[S.COMMAND_SEQUENCE] = msg.command_sequence
            stream[S.RECEIPT_TIME] = context.get_time()
            stream[S.ACCEPTED] += 1
            discrete_state.set_value(self._held_index, values)
        discrete_state.set_value(self._stream_index, stream)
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


class RobotCommandEncoder(LeafSystem):
    """Packs the (supervised) valve currents and mode into a robot command message.

    The paper's off-board computer sends "the desired current applied to each valve" at
    1 kHz (Sect. III-A); the currents come from the torque loop (Eq. 15) through the
    SafetySupervisor, which also chooses the mode.

    The sequence number is discrete state, starting at 1 and incremented by a periodic
    update with ``publish_period``: connect the output to an ``LcmPublisherSystem`` with the
    same period and zero offset (:func:`add_command_sender` does), then the k-th published
    command (k = 1, 2, ...) carries sequence k.  ``utime`` is the context time in
    microseconds.  Defensive repacking: a mode that is not OFF/DAMP/RUN or any non-finite
    current gives an OFF command, and an OFF command always carries zero currents.

    Input ports:
      - ``valve_command`` (n) [mA]: servo-valve currents, actuator order.
      - ``mode`` (1): a :class:`~hid_drake.lcm.CommandMode` value (0 off, 1 damp, 2 run).

    Output ports:
      - ``lcm_command`` (abstract, ``lcmt_hydraulic_robot_command``): for
        ``LcmPublisherSystem.Make(channel, lcmt_hydraulic_robot_command, lcm, publish_period)``.

    Raises ValueError at construction for n < 1 or a non-positive period.
    """

    def __init__(self, num_joints: int, publish_period: float = 1e-3):
        super().__init__()
        if int(num_joints) != num_joints or num_joints < 1:
            raise ValueError(f"RobotCommandEncoder: num_joints must be an integer >= 1, "
                             f"got {num_joints}")
        if not (np.isfinite(publish_period) and publish_period > 0):
            raise ValueError("RobotCommandEncoder: publish_period must be > 0")
        self._n = int(num_joints)
        self._period = float(publish_period)
        self._valve_port = self.DeclareVectorInputPort("valve_command", self._n)
        self._mode_port = self.DeclareVectorInputPort("mode", 1)
        self._sequence_index = self.DeclareDiscreteState(np.ones(1))
        self.DeclareAbstractOutputPort(
            "lcm_command", lambda: Value[object](lcmt_hydraulic_robot_command()),
            self._calc_command,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket(),
                                   self.time_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._advance_sequence)

    @property
    def publish_period(self) -> float:
        return self._period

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
                       publish_period: float = 1e-3):
    """Adds :class:`RobotCommandEncoder` -> ``LcmPublisherSystem`` at ``publish_period``.

    Returns (encoder, publisher); connect ``valve_command`` and ``mode`` of the encoder.
    """
    encoder = builder.AddNamedSystem("robot_command_encoder",
                                     RobotCommandEncoder(num_joints, publish_period))
    publisher = builder.AddNamedSystem(
        "robot_command_publisher",
        LcmPublisherSystem.Make(channel, lcmt_hydraulic_robot_command, lcm,
                                publish_period=publish_period))
    builder.Connect(encoder.GetOutputPort("lcm_command"), publisher.get_input_port())
    return encoder, publisher
