"""LCM status decoder and command encoder: the controller's side of the hardware station.

On the paper's robot an off-board computer runs the controller at 1 kHz and sends the
servo-valve currents over the network (Herzog et al., ICRA 2014, Sect. III-A); the robot
reports its joint encoders, load cells, pelvis IMU and foot F/T sensors.  Here that link is
LCM (:mod:`hid_drake.lcm`):

    LcmSubscriberSystem(RawLcmSerializer) -> RobotStatusDecoder -> station outputs
    valve_command, mode -> RobotCommandEncoder -> LcmPublisherSystem(lcmt_hydraulic_robot_command)

The decoder's outputs carry exactly the simulated station's port names, so the controller
diagram does not know which station it is connected to.  :func:`add_status_receiver` and
:func:`add_command_sender` add and wire the LCM systems with consistent settings.

The robot's side of the same link (used by the robot stand-in, diagrams/robot_stand_in.py,
and a template for the robot's own software):

    station outputs, command_sequence -> RobotStatusEncoder -> LcmPublisherSystem (1 kHz)
    LcmSubscriberSystem(RawLcmSerializer) -> RobotCommandReceiver -> valve_command (watchdog)

Decoding never raises into the loop.  Drake's ``LcmSubscriberSystem.Make(channel, lcm_type,
lcm)`` decodes inside the subscriber's update (``PySerializer.Deserialize``): one message
that does not decode raises out of ``Simulator.AdvanceTo``.  The subscribers here use
:class:`RawLcmSerializer` instead, whose ``Deserialize`` only keeps the bytes (and counts the
deliveries, in the subscriber's own Context state); the decoder systems decode with
:func:`decode_lcm_message`, which never raises, and classify every delivered message with a
:class:`Verdict`: accepted, or rejected and counted by kind.
"""

from __future__ import annotations

import io
import itertools
import math
from enum import IntEnum
from typing import Sequence

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem, SerializerInterface

from hid_drake.lcm import (
    DEFAULT_COMMAND_CHANNEL,
    DEFAULT_STATUS_CHANNEL,
    MAX_INSTANCE_ID,
    CommandMode,
    join_instance_id,
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
    new_instance_id,
    split_instance_id,
)

__all__ = ["StatusInfo", "STATUS_INFO_SIZE", "RobotStatusDecoder", "RobotCommandEncoder",
           "make_status_message", "add_status_receiver", "add_command_sender",
           "DEFAULT_QUATERNION_NORM_TOLERANCE", "IMU_SIZE",
           "CommandInfo", "COMMAND_INFO_SIZE", "DEFAULT_COMMAND_TIMEOUT",
           "RobotStatusEncoder", "RobotCommandReceiver",
           "LcmRawMessage", "RawLcmSerializer", "make_raw_subscriber", "Verdict",
           "decode_lcm_message", "StatusLimits", "DEFAULT_RATED_CURRENT"]

IMU_SIZE = 10  # [quaternion w, x, y, z (4); angular velocity (3); specific force (3)]
DEFAULT_QUATERNION_NORM_TOLERANCE = 1e-3


# ------------------------------------------------------- raw messages and verdicts


class LcmRawMessage:
    """One LCM message as delivered: its bytes and the delivery count (1, 2, ...).

    Immutable (copies are the object itself).  ``count`` 0 with empty ``data`` is the
    subscriber's "nothing delivered yet" default.  The count tells a decoder that a new
    message arrived even when its bytes equal the previous one's.
    """

    __slots__ = ("_data", "_count")

    def __init__(self, data: bytes = b"", count: int = 0):
        self._data = bytes(data)
        self._count = int(count)

    @property
    def data(self) -> bytes:
        return self._data

    @property
    def count(self) -> int:
        return self._count

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self

    def __eq__(self, other):
        return (isinstance(other, LcmRawMessage) and other._count == self._count
                and other._data == self._data)

    def __hash__(self):
        return hash((self._data, self._count))

    def __repr__(self):
        return f"LcmRawMessage({len(self._data)} bytes, count={self._count})"


class RawLcmSerializer(SerializerInterface):
    """A Drake LCM serializer that never raises: ``Deserialize`` keeps the raw bytes.

    For ``LcmSubscriberSystem(channel, RawLcmSerializer(), lcm)``: the subscriber's output
    is an :class:`LcmRawMessage` whose ``count`` is the previous one's + 1 (Drake
    deserializes into a copy of the subscriber's state, so the count lives in the Context
    and nothing on this object changes).  Messages that arrive between two updates of the
    subscriber are not all delivered: Drake keeps only the latest (the decoders see a
    sequence gap).  ``Serialize`` (for a publisher) accepts an LcmRawMessage, bytes or an
    lcm-gen message.
    """

    def __init__(self):
        SerializerInterface.__init__(self)

    def __repr__(self):
        return "RawLcmSerializer()"

    def CreateDefaultValue(self):
        return AbstractValue.Make(LcmRawMessage())

    def Deserialize(self, buffer, abstract_value):
        previous = abstract_value.get_value()
        count = previous.count + 1 if isinstance(previous, LcmRawMessage) else 1
        abstract_value.set_value(LcmRawMessage(bytes(buffer), count))

    def Serialize(self, abstract_value):
        value = abstract_value.get_value()
        if isinstance(value, LcmRawMessage):
            return value.data
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        return value.encode()


def make_raw_subscriber(channel: str, lcm, wait_for_message_on_initialization_timeout=0.0):
    """``LcmSubscriberSystem`` on ``channel`` with a :class:`RawLcmSerializer`."""
    return LcmSubscriberSystem(channel, RawLcmSerializer(), lcm,
                               wait_for_message_on_initialization_timeout)


class Verdict(IntEnum):
    """What a decoder made of one delivered message (the per-kind counters).

    ACCEPTED           passed on to the outputs
    TRUNCATED          shorter than the 8-byte fingerprint (empty included), or the message
                       ended before its declared fields did
    WRONG_FINGERPRINT  the first 8 bytes are not this message type's fingerprint (another
                       type, another version of the .lcm definition, garbage)
    UNDECODABLE        right fingerprint, but the fields do not decode (negative array
                       size, ...) or bytes are left over after the last field (extended)
    INVALID            decoded, but not this robot's layout: array sizes, joint names or
                       their order, foot count, unknown command mode, sequence < 1
    NON_FINITE         a NaN or infinite number
    OUT_OF_RANGE       a number outside the limits of its signal (StatusLimits; an IMU
                       quaternion off unit norm); commands are clamped instead
    FOREIGN            another sender than the one locked onto (instance ids)
    OUT_OF_ORDER       sequence number not above the latest accepted one
    """

    ACCEPTED = 0
    TRUNCATED = 1
    WRONG_FINGERPRINT = 2
    UNDECODABLE = 3
    INVALID = 4
    NON_FINITE = 5
    OUT_OF_RANGE = 6
    FOREIGN = 7
    OUT_OF_ORDER = 8


NUM_VERDICTS = len(Verdict)
#: The verdicts counted as "malformed" (the content is bad, whoever sent it).
MALFORMED_VERDICTS = (Verdict.TRUNCATED, Verdict.WRONG_FINGERPRINT, Verdict.UNDECODABLE,
                      Verdict.INVALID, Verdict.NON_FINITE, Verdict.OUT_OF_RANGE)
_MALFORMED = np.array([int(v) for v in MALFORMED_VERDICTS])
_ACCEPTED, _TRUNCATED, _WRONG_FINGERPRINT, _UNDECODABLE, _INVALID, _NON_FINITE, \
    _OUT_OF_RANGE, _FOREIGN, _OUT_OF_ORDER = range(NUM_VERDICTS)


class _CountingReader(io.BytesIO):
    """A BytesIO that notes a short read (lcm-gen code running out of data) and a negative
    one (a negative array size in the data; BytesIO would return everything)."""

    def __init__(self, data: bytes):
        super().__init__(data)
        self.short = False
        self.negative = False

    def read(self, size=-1):
        if size is None or size < 0:  # a negative array size in the data
            self.negative = True
            return b""
        data = super().read(size)
        if len(data) < size:
            self.short = True
        return data


def decode_lcm_message(lcm_type, data) -> tuple:
    """(message or None, :class:`Verdict`) for the bytes ``data`` of an ``lcm_type``
    (an lcm-gen Python class).  Never raises; the verdict is ACCEPTED (the message decoded
    and used every byte), TRUNCATED, WRONG_FINGERPRINT or UNDECODABLE."""
    try:
        data = bytes(data)
    except Exception:  # noqa: BLE001 - not bytes at all
        return None, Verdict.UNDECODABLE
    if len(data) < 8:
        return None, Verdict.TRUNCATED
    if data[:8] != lcm_type._get_packed_fingerprint():
        return None, Verdict.WRONG_FINGERPRINT
    reader = _CountingReader(data)
    reader.seek(8)
    try:
        msg = lcm_type._decode_one(reader)
    except Exception:  # noqa: BLE001 - struct.error, MemoryError, OverflowError, ...
        return None, (Verdict.TRUNCATED if reader.short and not reader.negative
                      else Verdict.UNDECODABLE)
    if reader.negative:
        return None, Verdict.UNDECODABLE
    if reader.short:
        return None, Verdict.TRUNCATED
    if reader.tell() != len(data):
        return None, Verdict.UNDECODABLE
    return msg, Verdict.ACCEPTED


def _message_key(msg):
    """(sequence, utime) as floats, or None when they are not numbers."""
    try:
        key = (float(msg.sequence), float(msg.utime))
    except (TypeError, ValueError, OverflowError, AttributeError):
        return None
    return key if math.isfinite(key[0]) and math.isfinite(key[1]) else None


# ------------------------------------------------------------------ signal limits

#: Full scales of the sensor model (hid_drake.systems.sensors, module docstring): a MEMS
#: AHRS of the Microstrain 3DM-GX3-25 class (gyro 16 bit over +-300 deg/s, accelerometer
#: over +-5 g) and ~+-10 kN piston load cells.  The sensor model names no F/T full scale;
#: the defaults are those of a 6-axis sensor sized for a biped's foot (ATI Omega160
#: SI-2500-400: Fx, Fy +-2500 N, Fz +-6250 N, Tx, Ty, Tz +-400 N m).
IMU_ANGULAR_VELOCITY_FULL_SCALE = math.radians(300.0)     # [rad/s]
IMU_LINEAR_ACCELERATION_FULL_SCALE = 5.0 * 9.80665        # [m/s^2]
LOAD_CELL_FULL_SCALE = 10e3                               # [N]
FOOT_FORCE_FULL_SCALE = (2500.0, 2500.0, 6250.0)          # [N]
FOOT_TORQUE_FULL_SCALE = (400.0, 400.0, 400.0)            # [N m]
#: A sensor at its full scale reads the full scale; more than this fraction beyond it
#: cannot be a reading.
SENSOR_RANGE_MARGIN = 0.05
#: [rad] beyond the URDF joint position limits (joint-limit compliance, encoder offset).
DEFAULT_POSITION_MARGIN = 0.1
#: |v| may reach this factor times the URDF velocity limit (the SafetySupervisor damps at
#: 1x; beyond this factor a reading is not believed at all).
DEFAULT_VELOCITY_FACTOR = 2.0
#: Without URDF limits: joint positions within +-2 pi, speeds within 50 rad/s.
GENERIC_POSITION_LIMIT = 2.0 * math.pi
GENERIC_VELOCITY_LIMIT = 50.0


def _per_joint(value, n: int, what: str) -> np.ndarray:
    array = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy() \
        if np.size(value) in (1, n) else None
    if array is None:
        raise ValueError(f"StatusLimits: {what} needs 1 or {n} values, got {np.size(value)}")
    return array


class StatusLimits:
    """The range of every signal of a status; a status with a value outside is rejected
    (Verdict.OUT_OF_RANGE).  All bounds inclusive; arrays in actuator / foot-axis order.

    joint_position_lower, joint_position_upper (n) [rad]: the URDF limits -+ a margin
    joint_velocity (n) [rad/s]: |v| bound (a factor times the URDF velocity limit)
    load_cell_force (n) [N]: |f| bound (load-cell full scale + margin)
    imu_angular_velocity [rad/s], imu_linear_acceleration [m/s^2]: per-axis |.| bounds
        (gyro and accelerometer full scale + margin)
    foot_force (3) [N], foot_torque (3) [N m]: per-axis |.| bounds of each foot's F/T sensor

    ``StatusLimits(n)`` gives the sensor model's full scales (+ SENSOR_RANGE_MARGIN) and
    generic joint bounds; :meth:`for_robot` the robot's URDF joint limits with margins.
    Raises ValueError for a wrong size, a NaN, a negative bound or lower > upper.
    """

    def __init__(self, num_joints: int, *, joint_position_lower=-GENERIC_POSITION_LIMIT,
                 joint_position_upper=GENERIC_POSITION_LIMIT,
                 joint_velocity=GENERIC_VELOCITY_LIMIT,
                 load_cell_force=LOAD_CELL_FULL_SCALE * (1 + SENSOR_RANGE_MARGIN),
                 imu_angular_velocity=IMU_ANGULAR_VELOCITY_FULL_SCALE * (1 + SENSOR_RANGE_MARGIN),
                 imu_linear_acceleration=IMU_LINEAR_ACCELERATION_FULL_SCALE
                 * (1 + SENSOR_RANGE_MARGIN),
                 foot_force=tuple(f * (1 + SENSOR_RANGE_MARGIN) for f in FOOT_FORCE_FULL_SCALE),
                 foot_torque=tuple(t * (1 + SENSOR_RANGE_MARGIN) for t in FOOT_TORQUE_FULL_SCALE)):
        n = int(num_joints)
        self.num_joints = n
        self.joint_position_lower = _per_joint(joint_position_lower, n, "joint_position_lower")
        self.joint_position_upper = _per_joint(joint_position_upper, n, "joint_position_upper")
        self.joint_velocity = _per_joint(joint_velocity, n, "joint_velocity")
        self.load_cell_force = _per_joint(load_cell_force, n, "load_cell_force")
        self.imu_angular_velocity = float(imu_angular_velocity)
        self.imu_linear_acceleration = float(imu_linear_acceleration)
        self.foot_force = _per_joint(foot_force, 3, "foot_force")
        self.foot_torque = _per_joint(foot_torque, 3, "foot_torque")
        bounds = np.concatenate([self.joint_velocity, self.load_cell_force, self.foot_force,
                                 self.foot_torque, [self.imu_angular_velocity,
                                                    self.imu_linear_acceleration]])
        if np.isnan(bounds).any() or (bounds < 0).any():
            raise ValueError("StatusLimits: bounds must be >= 0 (inf = unbounded)")
        if np.isnan(self.joint_position_lower).any() or np.isnan(self.joint_position_upper).any() \
                or (self.joint_position_lower > self.joint_position_upper).any():
            raise ValueError("StatusLimits: joint_position_lower must be <= joint_position_upper")
        for array in (self.joint_position_lower, self.joint_position_upper, self.joint_velocity,
                      self.load_cell_force, self.foot_force, self.foot_torque):
            array.flags.writeable = False

    @classmethod
    def for_robot(cls, num_joints: int, position_lower=None, position_upper=None,
                  velocity_limit=None, *, position_margin: float = DEFAULT_POSITION_MARGIN,
                  velocity_factor: float = DEFAULT_VELOCITY_FACTOR, **sensor_ranges):
        """Limits from the robot's model: URDF position limits widened by
        ``position_margin`` [rad], |v| <= ``velocity_factor`` x the URDF velocity limit.
        None or infinite URDF limits fall back to the generic bounds (+-2 pi, 50 rad/s);
        ``sensor_ranges`` override the sensor full scales (keywords of the constructor)."""
        n = int(num_joints)
        if not (math.isfinite(position_margin) and position_margin >= 0):
            raise ValueError("StatusLimits: position_margin must be >= 0")
        if not (math.isfinite(velocity_factor) and velocity_factor >= 1):
            raise ValueError("StatusLimits: velocity_factor must be >= 1")

        def widened(limits, sign, generic):
            if limits is None:
                return np.full(n, sign * generic)
            limits = _per_joint(limits, n, "URDF limits") + sign * position_margin
            return np.where(np.isfinite(limits), limits, sign * generic)

        lower = widened(position_lower, -1.0, GENERIC_POSITION_LIMIT)
        upper = widened(position_upper, +1.0, GENERIC_POSITION_LIMIT)
        if velocity_limit is None:
            velocity = np.full(n, GENERIC_VELOCITY_LIMIT)
        else:
            velocity = velocity_factor * np.abs(_per_joint(velocity_limit, n, "velocity limits"))
            velocity = np.where(np.isfinite(velocity), velocity, GENERIC_VELOCITY_LIMIT)
        return cls(n, joint_position_lower=lower, joint_position_upper=upper,
                   joint_velocity=velocity, **sensor_ranges)

    def bounds(self, num_contacts: int, quaternion_norm_tolerance: float):
        """(lower, upper) in the decoder's layout [q; v; f; quaternion; w; a; wrenches]."""
        quaternion = np.full(4, 1.0 + quaternion_norm_tolerance)
        wrench = np.concatenate([self.foot_force, self.foot_torque])
        upper = np.concatenate([
            self.joint_position_upper, self.joint_velocity, self.load_cell_force, quaternion,
            np.full(3, self.imu_angular_velocity), np.full(3, self.imu_linear_acceleration),
            np.tile(wrench, int(num_contacts))])
        lower = -upper
        lower[:self.num_joints] = self.joint_position_lower
        return lower, upper

    def table(self) -> list[tuple[str, str]]:
        """(signal, range) rows, for documentation and reports."""
        def span(a):
            return f"[{np.min(a):.4g}, {np.max(a):.4g}]"
        return [("joint_position [rad]", f"lower {span(self.joint_position_lower)}, "
                                          f"upper {span(self.joint_position_upper)}"),
                ("|joint_velocity| [rad/s]", f"<= {span(self.joint_velocity)}"),
                ("|load_cell_force| [N]", f"<= {span(self.load_cell_force)}"),
                ("|imu angular velocity| [rad/s]", f"<= {self.imu_angular_velocity:.4g}"),
                ("|imu specific force| [m/s^2]", f"<= {self.imu_linear_acceleration:.4g}"),
                ("|foot force| [N]", f"<= {self.foot_force.tolist()}"),
                ("|foot torque| [N m]", f"<= {self.foot_torque.tolist()}")]


def make_status_message(joint_names: Sequence[str], joint_position, joint_velocity,
                        load_cell_force, imu, foot_wrenches, utime: int, sequence: int,
                        command_sequence: int = 0, robot_id: int = 1, controller_id: int = 0,
                        command_utime: int = 0) -> lcmt_hydraulic_robot_status:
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
    msg.robot_id = int(robot_id)
    msg.controller_id = int(controller_id)
    msg.command_utime = int(command_utime)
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


DEFAULT_MAX_SEQUENCE_JUMP = 1_000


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
    REJECTED          number of statuses rejected (MALFORMED + OUT_OF_ORDER + FOREIGN)
    MALFORMED         rejected for their content, whoever sent them: the sum of TRUNCATED,
                      WRONG_FINGERPRINT, UNDECODABLE, INVALID, NON_FINITE, OUT_OF_RANGE
    OUT_OF_ORDER      rejected for a sequence number not above the latest accepted one
    SEQUENCE_GAPS     sequence numbers skipped between consecutive accepted statuses
                      (dropped, malformed or late messages)
    RECEIPT_TIME      [s] context time at which the latest accepted status was examined (NaN
                      before the first)
    TRUNCATED .. FOREIGN  rejected statuses by :class:`Verdict` (see there)
    ROBOT_ID_HIGH, ROBOT_ID_LOW  the robot instance locked onto (split_instance_id; 0, 0:
                      none yet, or unlocked by a relock)
    COMMAND_CONTROLLER_HIGH, COMMAND_CONTROLLER_LOW  the latest accepted status's
                      ``controller_id``: whose command the robot applied (0, 0: none)
    COMMAND_UTIME     [us] the latest accepted status's ``command_utime`` (the applied
                      command's utime, this controller's clock when it is ours; 0: none)
    FOREIGN_AGE       [s] context time minus the receipt of the latest well-formed status of
                      another robot instance (+inf: none): a restarted robot, or a second one
    RELOCKS           relock requests that unlocked the decoder (see ``relock``)
    LOCKED            1 while locked onto a robot instance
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
    TRUNCATED = 11
    WRONG_FINGERPRINT = 12
    UNDECODABLE = 13
    INVALID = 14
    NON_FINITE = 15
    OUT_OF_RANGE = 16
    FOREIGN = 17
    ROBOT_ID_HIGH = 18
    ROBOT_ID_LOW = 19
    COMMAND_CONTROLLER_HIGH = 20
    COMMAND_CONTROLLER_LOW = 21
    COMMAND_UTIME = 22
    FOREIGN_AGE = 23
    RELOCKS = 24
    LOCKED = 25


STATUS_INFO_SIZE = len(StatusInfo)


class _Stream(IntEnum):
    """Indices of the decoder's discrete state group 1 (message-stream bookkeeping)."""

    LAST_DELIVERY = 0        # LcmRawMessage.count of the last delivery examined
    LAST_SEEN_SEQUENCE = 1   # key (sequence, utime) of the last decoded message examined
    LAST_SEEN_UTIME = 2
    VALID = 3
    SEQUENCE = 4
    UTIME = 5
    COMMAND_SEQUENCE = 6
    RECEIPT_TIME = 7
    SEQUENCE_GAPS = 8
    LOCKED = 9               # 1 while locked onto the robot instance ROBOT_ID_*
    ROBOT_ID_HIGH = 10
    ROBOT_ID_LOW = 11
    COMMAND_CONTROLLER_HIGH = 12
    COMMAND_CONTROLLER_LOW = 13
    COMMAND_UTIME = 14
    FOREIGN_RECEIPT = 15     # receipt time of the latest well-formed foreign status (NaN)
    PREVIOUS_RELOCK = 16     # relock input at the latest examination (edge detection)
    RELOCKS = 17


_STREAM_SIZE = len(_Stream)
_S_DELIVERY, _S_SEEN_SEQ, _S_SEEN_UTIME, _S_VALID, _S_SEQ, _S_UTIME, _S_CMD_SEQ, \
    _S_RECEIPT, _S_GAPS, _S_LOCKED, _S_ROBOT_HI, _S_ROBOT_LO, _S_CMD_CTRL_HI, _S_CMD_CTRL_LO, \
    _S_CMD_UTIME, _S_FOREIGN_RECEIPT, _S_PREVIOUS_RELOCK, _S_RELOCKS = range(_STREAM_SIZE)
_INFO_FROM_STREAM = (  # (status_info index, stream index)
    (int(StatusInfo.VALID), _S_VALID), (int(StatusInfo.UTIME), _S_UTIME),
    (int(StatusInfo.SEQUENCE), _S_SEQ), (int(StatusInfo.COMMAND_SEQUENCE), _S_CMD_SEQ),
    (int(StatusInfo.SEQUENCE_GAPS), _S_GAPS), (int(StatusInfo.LOCKED), _S_LOCKED),
    (int(StatusInfo.ROBOT_ID_HIGH), _S_ROBOT_HI), (int(StatusInfo.ROBOT_ID_LOW), _S_ROBOT_LO),
    (int(StatusInfo.COMMAND_CONTROLLER_HIGH), _S_CMD_CTRL_HI),
    (int(StatusInfo.COMMAND_CONTROLLER_LOW), _S_CMD_CTRL_LO),
    (int(StatusInfo.COMMAND_UTIME), _S_CMD_UTIME), (int(StatusInfo.RELOCKS), _S_RELOCKS))
_INFO_FROM_COUNTS = tuple((int(StatusInfo[v.name]), int(v)) for v in Verdict)
_INFO_STREAM_IDX = np.array([i for i, _ in _INFO_FROM_STREAM])
_STREAM_INFO_IDX = np.array([s for _, s in _INFO_FROM_STREAM])
_INFO_COUNT_IDX = np.array([i for i, _ in _INFO_FROM_COUNTS])
_COUNT_INFO_IDX = np.array([c for _, c in _INFO_FROM_COUNTS])
_INFO_REJECTED, _INFO_MALFORMED, _INFO_RECEIPT_TIME, _INFO_AGE, _INFO_FOREIGN_AGE = (
    int(StatusInfo.REJECTED), int(StatusInfo.MALFORMED), int(StatusInfo.RECEIPT_TIME),
    int(StatusInfo.AGE), int(StatusInfo.FOREIGN_AGE))


def _counts_summary(counts: np.ndarray) -> tuple[float, float]:
    """(malformed, rejected) from the per-verdict counts."""
    malformed = float(counts[_MALFORMED].sum())
    return malformed, malformed + counts[_OUT_OF_ORDER] + counts[_FOREIGN]


class RobotStatusDecoder(LeafSystem):
    """Decodes and checks robot status messages; exposes the station's sensor output ports.

    The sensors of the paper's robot (Sect. III-A): joint position sensors, a load cell on
    each piston, a pelvis IMU (orientation, angular velocity, linear acceleration) and a
    6-axis force sensor in each foot, sampled and sent at 1 kHz.

    What is examined.  The ``lcm_status`` input holds an :class:`LcmRawMessage` (from
    :func:`make_raw_subscriber`; each delivery, identified by its count, is examined once)
    or, in process, an ``lcmt_hydraulic_robot_status`` object (identified by its
    (sequence, utime) pair; the subscriber's all-zero default is never examined).  A
    decoded message with the (sequence, utime) of the message examined just before is the
    same message again (e.g. the start-up status, also delivered over LCM) and is skipped.

    The verdict (:class:`Verdict`, checked in this order; the first failure counts):
    the bytes decode (TRUNCATED, WRONG_FINGERPRINT, UNDECODABLE: :func:`decode_lcm_message`);
    the layout is this robot's (INVALID: ``num_joints`` = n with the expected joint names in
    actuator order, ``num_feet`` = c, every array of the declared size, numbers, sequence
    >= 1); every number is finite (NON_FINITE); every value is within ``limits``
    (:class:`StatusLimits`) and the quaternion within ``quaternion_norm_tolerance`` of unit
    norm (OUT_OF_RANGE); the sequence number is above the latest accepted one
    (OUT_OF_ORDER) by at most ``max_sequence_jump`` (default 1,000: 1 s of 1 kHz
    statuses; a bigger jump is a corrupted or foreign sequence that would otherwise lock the
    real robot out, counted OUT_OF_ORDER too).

    Peer identity.  A status's ``robot_id`` must be in [1, 2**63) (else INVALID).  The first
    accepted status locks the decoder onto its robot instance; from then on a well-formed
    status of another instance is FOREIGN (counted, ignored; its receipt time gives
    ``status_info[FOREIGN_AGE]``): a third publisher cannot take over, and a restarted
    robot's software (a new instance) is not followed silently -- its statuses are foreign,
    the locked stream goes stale and the supervisor damps.  A rising edge of the ``relock``
    input unlocks the decoder when, and only when, a foreign instance has been heard after
    the locked one's latest status (the robot restarted): the next well-formed status then
    locks onto its sender and the sequence bookkeeping starts again from it (the operator's
    reset; HardwareStation wires its reset here and to the supervisor, whose start-up checks
    decide whether RUN may be entered again).  Only an ACCEPTED status reaches the outputs (its quaternion
    normalised); any other is counted by kind and the outputs keep the last accepted
    values.  Nothing raises: a message can only be counted.

    Timing.  A per-step discrete update examines the input at every simulator step (a
    message already examined is skipped: no state write) and the outputs read the state
    (sample and hold).  The LcmSubscriberSystem delivers a message by an unrestricted
    update at the time t it is handled, which Drake runs before the discrete updates of the
    same step, so the message is examined and on the outputs from t on: no sample delay is
    added.  The receipt time (for the message age) is that t.  Before the first accepted
    status the sensor outputs hold placeholders (zeros, identity quaternion) and
    ``status_info[VALID]`` is 0: a consumer must check it (the SafetySupervisor sends only
    "off" until then).

    The first status.  Consumers that initialise from their inputs (the StateEstimator, the
    torque loop) would start from those placeholders, since an LcmSubscriberSystem delivers
    nothing before the simulator's first step.  So the optional ``initial_status`` input
    (an lcmt_hydraulic_robot_status, an LcmRawMessage or bytes) is examined, judged and
    counted exactly like a received one, by an *unrestricted* initialization event, which
    Drake runs before every discrete initialization event: the robot's status waited for
    before the start is on the outputs from t0 (receipt time t0).

    Input ports:
      - ``lcm_status`` (abstract): LcmRawMessage from ``make_raw_subscriber(channel, lcm)``
        (or an lcmt_hydraulic_robot_status).  Anything else is a wiring error (ValueError).
      - ``initial_status`` (abstract): optional; read only at initialization (see above).
      - ``relock`` (1): optional (unconnected = 0); a rising edge through 0.5 unlocks the
        decoder from a robot instance that a new one has replaced (see "Peer identity").

    Output ports (the station interface; actuator order, contact order):
      - ``joint_position`` (n) [rad]
      - ``joint_velocity`` (n) [rad/s]
      - ``load_cell_force`` (n) [N]: piston force of each joint's load cell
      - ``imu`` (10): quaternion w, x, y, z of the IMU frame in world (4); angular velocity
        in the IMU frame (3) [rad/s]; specific force in the IMU frame (3) [m/s^2]
      - ``foot_wrenches`` (6 c): per foot [f (3) N; m (3) N m] in the sole frame about the
        sole origin
      - ``status_info`` (``STATUS_INFO_SIZE``): see :class:`StatusInfo` (validity, message
        age [s], robot utime [us], sequence numbers, counts by verdict, receipt time [s]).
      - ``robot_id`` (2): [high, low] halves of the robot instance locked onto (zeros while
        unlocked), for the RobotCommandEncoder's addressee.

    Constructor: ``joint_names`` (actuator order), ``num_contacts`` c,
    ``quaternion_norm_tolerance``, ``max_sequence_jump``, ``limits`` (a :class:`StatusLimits` for n joints;
    default ``StatusLimits(n)``: the sensor model's full scales, generic joint bounds).
    Raises ValueError for no or duplicate joint names, a negative contact count, a
    non-positive quaternion tolerance or limits for another joint count.
    """

    def __init__(self, joint_names: Sequence[str], num_contacts: int,
                 quaternion_norm_tolerance: float = DEFAULT_QUATERNION_NORM_TOLERANCE,
                 limits: StatusLimits | None = None,
                 max_sequence_jump: int = DEFAULT_MAX_SEQUENCE_JUMP):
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
        limits = StatusLimits(n) if limits is None else limits
        if not isinstance(limits, StatusLimits) or limits.num_joints != n:
            raise ValueError(f"RobotStatusDecoder: limits must be StatusLimits for {n} joints")
        self._limits = limits
        if int(max_sequence_jump) != max_sequence_jump or max_sequence_jump < 1:
            raise ValueError("RobotStatusDecoder: max_sequence_jump must be an integer >= 1")
        self._max_jump = int(max_sequence_jump)
        self._lower, self._upper = limits.bounds(c, self._quaternion_tolerance)
        self._lower.flags.writeable = False
        self._upper.flags.writeable = False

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
        stream0 = np.zeros(_STREAM_SIZE)
        stream0[_S_RECEIPT] = np.nan
        stream0[_S_FOREIGN_RECEIPT] = np.nan
        self._stream_index = self.DeclareDiscreteState(stream0)
        self._counts_index = self.DeclareDiscreteState(np.zeros(NUM_VERDICTS))

        self._message_port = self.DeclareAbstractInputPort(
            "lcm_status", Value[object](LcmRawMessage()))
        self._initial_port = self.DeclareAbstractInputPort(
            "initial_status", Value[object](LcmRawMessage()))
        self._relock_port = self.DeclareVectorInputPort("relock", 1)
        held = {self.discrete_state_ticket(self._held_index)}
        for name, sl in self._slices.items():
            self.DeclareVectorOutputPort(name, sl.stop - sl.start, self._make_held_output(sl),
                                         prerequisites_of_calc=held)
        self.DeclareVectorOutputPort(
            "status_info", STATUS_INFO_SIZE, self._calc_status_info,
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index),
                                   self.discrete_state_ticket(self._counts_index),
                                   self.time_ticket()})
        self.DeclareVectorOutputPort(
            "robot_id", 2, self._calc_robot_id,
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index)})
        self.DeclarePerStepDiscreteUpdateEvent(self._examine)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._examine_initial_status)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._joint_names

    @property
    def num_contacts(self) -> int:
        return self._c

    @property
    def limits(self) -> StatusLimits:
        return self._limits

    def judge(self, message) -> tuple:
        """(Verdict, decoded message or None) of one status alone (bytes, an LcmRawMessage
        or an lcmt_hydraulic_robot_status): every check but the order.  Never raises."""
        msg, verdict = self._decoded(message)
        if msg is None:
            return verdict, None
        verdict, _ = self._judged_values(msg)
        return verdict, msg

    def well_formed(self, msg) -> bool:
        """Whether ``msg`` (a status, bytes or an LcmRawMessage) passes every check of a
        status but the order."""
        return self.judge(msg)[0] == Verdict.ACCEPTED

    # -- examination of one message ----------------------------------------------------

    @staticmethod
    def _decoded(message):
        """(message or None, verdict) of whatever is on an input."""
        if isinstance(message, lcmt_hydraulic_robot_status):
            return message, Verdict.ACCEPTED
        if isinstance(message, LcmRawMessage):
            message = message.data
        if isinstance(message, (bytes, bytearray, memoryview)):
            return decode_lcm_message(lcmt_hydraulic_robot_status, message)
        return None, Verdict.UNDECODABLE

    def _judged_values(self, msg) -> tuple:
        """(verdict, held-measurement vector or None) of a decoded ``msg``; order not judged."""
        n, c = self._n, self._c
        try:
            if (msg.num_joints != n or msg.num_feet != c or not msg.sequence >= 1
                    or len(msg.joint_position) != n or len(msg.joint_velocity) != n
                    or len(msg.load_cell_force) != n or len(msg.imu_orientation) != 4
                    or len(msg.imu_angular_velocity) != 3
                    or len(msg.imu_linear_acceleration) != 3 or len(msg.foot_wrench) != c
                    or not all(len(wrench) == 6 for wrench in msg.foot_wrench)
                    or list(msg.joint_name) != self._joint_name_list
                    or int(msg.robot_id) != msg.robot_id
                    or not 1 <= msg.robot_id <= MAX_INSTANCE_ID):
                return Verdict.INVALID, None
            # one conversion of the concatenated fields (cheaper than one array per field)
            values = np.array(tuple(msg.joint_position) + tuple(msg.joint_velocity)
                              + tuple(msg.load_cell_force) + tuple(msg.imu_orientation)
                              + tuple(msg.imu_angular_velocity)
                              + tuple(msg.imu_linear_acceleration)
                              + tuple(itertools.chain.from_iterable(msg.foot_wrench)),
                              dtype=float)
        except (TypeError, ValueError, OverflowError, AttributeError):
            return Verdict.INVALID, None
        if values.shape != self._lower.shape:
            return Verdict.INVALID, None
        if not np.isfinite(values).all():
            return Verdict.NON_FINITE, None
        if (values < self._lower).any() or (values > self._upper).any():
            return Verdict.OUT_OF_RANGE, None
        q = self._quaternion_slice
        norm = math.sqrt(values[q] @ values[q])
        if abs(norm - 1.0) > self._quaternion_tolerance:
            return Verdict.OUT_OF_RANGE, None
        values[q] /= norm
        return Verdict.ACCEPTED, values

    def _relocked(self, stream: np.ndarray, relock: float):
        """The stream after the ``relock`` input (a copy), or None when nothing changes."""
        edge = relock > 0.5 >= stream[_S_PREVIOUS_RELOCK]
        if relock == stream[_S_PREVIOUS_RELOCK]:
            return None
        stream = stream.copy()
        stream[_S_PREVIOUS_RELOCK] = relock
        replaced = stream[_S_LOCKED] and stream[_S_FOREIGN_RECEIPT] > stream[_S_RECEIPT]
        if edge and replaced:
            stream[_S_LOCKED] = 0.0
            stream[_S_RELOCKS] += 1
        return stream

    def _examined(self, message, stream: np.ndarray, counts: np.ndarray, now: float,
                  port_name: str):
        """(stream, counts, held values or None) after examining ``message``; None for no
        change.  ``stream`` and ``counts`` are the current bookkeeping (not modified)."""
        if isinstance(message, LcmRawMessage):
            if message.count == 0 or message.count == stream[_S_DELIVERY]:
                return None  # nothing delivered yet, or this delivery examined before
            stream = stream.copy()
            stream[_S_DELIVERY] = message.count
        elif isinstance(message, lcmt_hydraulic_robot_status):
            key = _message_key(message)
            if key == (0.0, 0.0) or key == (stream[_S_SEEN_SEQ], stream[_S_SEEN_UTIME]):
                return None  # the subscriber's "no message yet" default, or examined before
            stream = stream.copy()
        elif isinstance(message, (bytes, bytearray)) and port_name == "initial_status":
            stream = stream.copy()
        else:
            raise ValueError(f"RobotStatusDecoder: input '{port_name}' must hold an "
                             f"LcmRawMessage or an lcmt_hydraulic_robot_status, got "
                             f"{type(message).__name__}")
        msg, verdict = self._decoded(message)
        values = None
        if msg is not None:
            key = _message_key(msg)
            if key is not None:
                if key == (stream[_S_SEEN_SEQ], stream[_S_SEEN_UTIME]):
                    return stream, counts, None  # the same message again
                stream[_S_SEEN_SEQ], stream[_S_SEEN_UTIME] = key
            verdict, values = self._judged_values(msg)
            locked = bool(stream[_S_LOCKED])
            if verdict == Verdict.ACCEPTED and locked and split_instance_id(msg.robot_id) != (
                    stream[_S_ROBOT_HI], stream[_S_ROBOT_LO]):
                verdict, values = Verdict.FOREIGN, None
                stream[_S_FOREIGN_RECEIPT] = now
            elif verdict == Verdict.ACCEPTED and locked and not (
                    stream[_S_SEQ] < msg.sequence <= stream[_S_SEQ] + self._max_jump):
                verdict, values = Verdict.OUT_OF_ORDER, None
        counts = counts.copy()
        counts[int(verdict)] += 1
        if values is not None:
            if stream[_S_LOCKED]:
                stream[_S_GAPS] += msg.sequence - stream[_S_SEQ] - 1
            else:
                stream[_S_LOCKED] = 1.0
                stream[_S_ROBOT_HI], stream[_S_ROBOT_LO] = split_instance_id(msg.robot_id)
            stream[_S_VALID] = 1.0
            stream[_S_SEQ] = msg.sequence
            stream[_S_UTIME] = msg.utime
            stream[_S_CMD_SEQ] = msg.command_sequence
            try:
                echo = split_instance_id(msg.controller_id)
                command_utime = float(msg.command_utime)
            except (ValueError, TypeError, OverflowError):
                echo, command_utime = (0.0, 0.0), 0.0  # not a valid echo: as none
            stream[_S_CMD_CTRL_HI], stream[_S_CMD_CTRL_LO] = echo
            stream[_S_CMD_UTIME] = command_utime
            stream[_S_RECEIPT] = now
        return stream, counts, values

    def _examine(self, context, discrete_state):
        stream = context.get_discrete_state(self._stream_index).value()
        relocked = self._relocked(stream, self._relock_port.Eval(context)[0]
                                  if self._relock_port.HasValue(context) else 0.0)
        result = self._examined(self._message_port.Eval(context),
                                stream if relocked is None else relocked,
                                context.get_discrete_state(self._counts_index).value(),
                                context.get_time(), "lcm_status")
        if result is None:
            if relocked is None:
                return EventStatus.DidNothing()
            discrete_state.set_value(self._stream_index, relocked)
            return EventStatus.Succeeded()
        stream, counts, values = result
        if values is not None:
            discrete_state.set_value(self._held_index, values)
        discrete_state.set_value(self._stream_index, stream)
        discrete_state.set_value(self._counts_index, counts)
        return EventStatus.Succeeded()

    def _examine_initial_status(self, context, state):
        if not self._initial_port.HasValue(context):
            return EventStatus.DidNothing()
        result = self._examined(self._initial_port.Eval(context),
                                context.get_discrete_state(self._stream_index).value(),
                                context.get_discrete_state(self._counts_index).value(),
                                context.get_time(), "initial_status")
        if result is None:
            return EventStatus.DidNothing()
        stream, counts, values = result
        discrete_state = state.get_mutable_discrete_state()
        if values is not None:
            discrete_state.get_mutable_vector(self._held_index).SetFromVector(values)
        discrete_state.get_mutable_vector(self._stream_index).SetFromVector(stream)
        discrete_state.get_mutable_vector(self._counts_index).SetFromVector(counts)
        return EventStatus.Succeeded()

    # -- outputs -------------------------------------------------------------------------

    def _make_held_output(self, sl: slice):
        def calc(context, output: BasicVector):
            output.SetFromVector(context.get_discrete_state(self._held_index).value()[sl])
        return calc

    def _calc_robot_id(self, context, output: BasicVector):
        stream = context.get_discrete_state(self._stream_index).value()
        if stream[_S_LOCKED]:
            output.SetFromVector(stream[[_S_ROBOT_HI, _S_ROBOT_LO]])
        else:
            output.SetFromVector(np.zeros(2))

    def _calc_status_info(self, context, output: BasicVector):
        stream = context.get_discrete_state(self._stream_index).value()
        counts = context.get_discrete_state(self._counts_index).value()
        info = np.empty(STATUS_INFO_SIZE)
        info[_INFO_STREAM_IDX] = stream[_STREAM_INFO_IDX]
        info[_INFO_COUNT_IDX] = counts[_COUNT_INFO_IDX]
        info[_INFO_MALFORMED], info[_INFO_REJECTED] = _counts_summary(counts)
        if stream[_S_VALID] > 0:
            receipt = stream[_S_RECEIPT]
            info[_INFO_RECEIPT_TIME] = receipt
            info[_INFO_AGE] = context.get_time() - receipt
        else:
            info[_INFO_RECEIPT_TIME] = np.nan
            info[_INFO_AGE] = np.inf
        foreign = stream[_S_FOREIGN_RECEIPT]
        info[_INFO_FOREIGN_AGE] = np.inf if np.isnan(foreign) else context.get_time() - foreign
        output.SetFromVector(info)


def _instance_id(instance_id, owner: str) -> int:
    """``instance_id`` checked (in [1, 2**63)), or a new random one for None."""
    if instance_id is None:
        return new_instance_id()
    if isinstance(instance_id, bool) or int(instance_id) != instance_id \
            or not 1 <= int(instance_id) <= MAX_INSTANCE_ID:
        raise ValueError(f"{owner}: an instance id must be an integer in [1, 2**63), "
                         f"got {instance_id!r}")
    return int(instance_id)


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
    ``controller_id`` is this controller's instance id (drawn once per process:
    ``new_instance_id()`` when None), ``robot_id`` the robot instance the decoder is locked
    onto (its ``status_info`` ROBOT_ID_HIGH/LOW; 0 when unconnected).

    Input ports:
      - ``valve_command`` (n) [mA]: servo-valve currents, actuator order.
      - ``mode`` (1): a :class:`~hid_drake.lcm.CommandMode` value (0 off, 1 damp, 2 run).
      - ``robot_id`` (2): optional; [high, low] halves (split_instance_id) of the addressee.

    Output ports:
      - ``lcm_command`` (abstract, ``lcmt_hydraulic_robot_command``): for
        ``LcmPublisherSystem.Make(channel, lcmt_hydraulic_robot_command, lcm, publish_period)``.
      - ``sent_sequence`` (1): the sequence of the latest published command (0: none yet),
        for the supervisor's acknowledgement check (depends on the state only).

    Raises ValueError at construction for n < 1, a non-positive period, an offset outside
    [0, period) or an id outside [1, 2**63).
    """

    def __init__(self, num_joints: int, publish_period: float = 1e-3,
                 publish_offset: float = 0.0, controller_id: int | None = None):
        super().__init__()
        if int(num_joints) != num_joints or num_joints < 1:
            raise ValueError(f"RobotCommandEncoder: num_joints must be an integer >= 1, "
                             f"got {num_joints}")
        _check_period_and_offset("RobotCommandEncoder", publish_period, publish_offset)
        self._controller_id = _instance_id(controller_id, "RobotCommandEncoder")
        self._n = int(num_joints)
        self._period = float(publish_period)
        self._offset = float(publish_offset)
        self._valve_port = self.DeclareVectorInputPort("valve_command", self._n)
        self._mode_port = self.DeclareVectorInputPort("mode", 1)
        self._robot_id_port = self.DeclareVectorInputPort("robot_id", 2)
        self._sequence_index = self.DeclareDiscreteState(np.ones(1))
        self.DeclareAbstractOutputPort(
            "lcm_command", lambda: Value[object](lcmt_hydraulic_robot_command()),
            self._calc_command,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket(),
                                   self.time_ticket()})
        self.DeclareVectorOutputPort(
            "sent_sequence", 1,
            lambda context, output: output.SetAtIndex(
                0, context.get_discrete_state(self._sequence_index).value()[0] - 1.0),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, self._offset, self._advance_sequence)

    @property
    def controller_id(self) -> int:
        return self._controller_id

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
        msg.controller_id = self._controller_id
        robot_id = 0
        if self._robot_id_port.HasValue(context):
            high, low = self._robot_id_port.Eval(context)
            robot_id = join_instance_id(high, low)
        msg.robot_id = robot_id
        msg.num_joints = self._n
        msg.valve_current = (currents.tolist() if mode != CommandMode.OFF
                             else [0.0] * self._n)
        msg.mode = int(mode)
        value.set_value(msg)


def add_status_receiver(builder, lcm, joint_names: Sequence[str], num_contacts: int,
                        channel: str = DEFAULT_STATUS_CHANNEL, **decoder_options):
    """Adds ``LcmSubscriberSystem`` (with a :class:`RawLcmSerializer`: it never raises) ->
    :class:`RobotStatusDecoder`; returns (subscriber, decoder).  ``decoder_options`` go to
    the decoder (``quaternion_norm_tolerance``, ``limits``, ``max_sequence_jump``).

    The diagram must also hold a ``LcmInterfaceSystem(lcm)`` (or the caller must call
    ``lcm.HandleSubscriptions``) for messages to arrive.
    """
    subscriber = builder.AddNamedSystem("robot_status_subscriber",
                                        make_raw_subscriber(channel, lcm))
    decoder = builder.AddNamedSystem(
        "robot_status_decoder", RobotStatusDecoder(joint_names, num_contacts, **decoder_options))
    builder.Connect(subscriber.get_output_port(), decoder.GetInputPort("lcm_status"))
    return subscriber, decoder


def add_command_sender(builder, lcm, num_joints: int, channel: str = DEFAULT_COMMAND_CHANNEL,
                       publish_period: float = 1e-3, publish_offset: float = 0.0,
                       controller_id: int | None = None):
    """Adds :class:`RobotCommandEncoder` -> ``LcmPublisherSystem`` at ``publish_period``
    (and ``publish_offset``).

    Returns (encoder, publisher); connect ``valve_command`` and ``mode`` of the encoder.
    """
    encoder = builder.AddNamedSystem(
        "robot_command_encoder", RobotCommandEncoder(num_joints, publish_period, publish_offset,
                                                     controller_id))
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
    readings.  ``command_echo`` (the applied command's utime and controller id) is sampled
    with it; ``robot_id`` is this robot's instance id (drawn once per process:
    ``new_instance_id()`` when None).

    Input ports:
      - ``joint_position`` (n) [rad], ``joint_velocity`` (n) [rad/s],
        ``load_cell_force`` (n) [N] (actuator order)
      - ``imu`` (10): quaternion w, x, y, z; angular velocity [rad/s]; specific force [m/s^2]
      - ``foot_wrenches`` (6 c): per foot [f (3) N; m (3) N m], sole frame, contact order
      - ``command_sequence`` (1): sequence number of the command being applied (0: none);
        optional (unconnected = 0).
      - ``command_echo`` (3): [utime, controller id high, low] of that command
        (RobotCommandReceiver's ``command_echo``); optional (unconnected = 0).

    Output ports:
      - ``lcm_status`` (abstract, ``lcmt_hydraulic_robot_status``).

    Raises ValueError at construction for no or duplicate joint names, a negative contact
    count, a non-positive period, an offset outside [0, period) or an id outside [1, 2**63).
    """

    def __init__(self, joint_names: Sequence[str], num_contacts: int,
                 publish_period: float = 1e-3, publish_offset: float = 0.0,
                 robot_id: int | None = None):
        super().__init__()
        joint_names = tuple(joint_names)
        if not joint_names or len(set(joint_names)) != len(joint_names) \
                or not all(isinstance(name, str) for name in joint_names):
            raise ValueError(f"RobotStatusEncoder: need distinct joint names, got {joint_names}")
        if int(num_contacts) != num_contacts or num_contacts < 0:
            raise ValueError(f"RobotStatusEncoder: num_contacts must be an integer >= 0, "
                             f"got {num_contacts}")
        _check_period_and_offset("RobotStatusEncoder", publish_period, publish_offset)
        self._robot_id = _instance_id(robot_id, "RobotStatusEncoder")
        self._joint_names = list(joint_names)
        n, c = len(joint_names), int(num_contacts)
        self._period = float(publish_period)
        self._offset = float(publish_offset)
        self._ports = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("joint_position", n), ("joint_velocity", n), ("load_cell_force", n),
            ("imu", IMU_SIZE), ("foot_wrenches", 6 * c))}
        self._command_sequence_port = self.DeclareVectorInputPort("command_sequence", 1)
        self._command_echo_port = self.DeclareVectorInputPort("command_echo", 3)
        # [sequence of the next status; command_sequence, command utime, controller id high,
        #  low sampled at the latest update]
        self._counter_index = self.DeclareDiscreteState(np.array([1.0, 0.0, 0.0, 0.0, 0.0]))
        self.DeclareAbstractOutputPort(
            "lcm_status", lambda: Value[object](lcmt_hydraulic_robot_status()),
            self._calc_status,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xd_ticket(),
                                   self.time_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, self._offset, self._advance)
        self.DeclareInitializationDiscreteUpdateEvent(self._advance)

    @property
    def robot_id(self) -> int:
        return self._robot_id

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
        echo = (self._command_echo_port.Eval(context)
                if self._command_echo_port.HasValue(context) else np.zeros(3))
        discrete_state.set_value(self._counter_index, np.concatenate(
            [[sequence + 1.0, self._command_sequence(context)], echo]))
        return EventStatus.Succeeded()

    def _calc_status(self, context, value):
        sequence, command_sequence, command_utime, controller_high, controller_low = \
            context.get_discrete_state(self._counter_index).value()
        ports = self._ports
        value.set_value(make_status_message(
            self._joint_names, ports["joint_position"].Eval(context),
            ports["joint_velocity"].Eval(context), ports["load_cell_force"].Eval(context),
            ports["imu"].Eval(context), ports["foot_wrenches"].Eval(context),
            utime=int(round(context.get_time() * 1e6)), sequence=int(sequence),
            command_sequence=int(command_sequence), robot_id=self._robot_id,
            controller_id=join_instance_id(controller_high, controller_low),
            command_utime=int(command_utime)))


DEFAULT_COMMAND_TIMEOUT = 0.020  # [s] the robot's command watchdog
#: [mA] the robot-side clamp when none is given: the Moog Series 30 rated current of the
#: project's robots (models/*_hydraulics.yaml, rated_current_ma).
DEFAULT_RATED_CURRENT = 10.0


class CommandInfo(IntEnum):
    """Indices of the RobotCommandReceiver's ``command_info`` output vector.

    VALID           1 once a command has been accepted, else 0
    APPLIED_MODE    CommandMode whose currents are on the valves now (OFF before the first
                    command, while the watchdog has tripped and during a deadline fault)
    AGE             [s] context time minus the receipt time of the latest accepted command
                    (+inf before the first)
    SEQUENCE        sequence number of the latest accepted command (0 before the first)
    ACCEPTED        number of commands accepted
    REJECTED        number rejected (MALFORMED + OUT_OF_ORDER + FOREIGN)
    MALFORMED       rejected for their content: the sum of TRUNCATED, WRONG_FINGERPRINT,
                    UNDECODABLE, INVALID (wrong size, unknown mode, sequence < 1, an id
                    outside [1, 2**63)) and NON_FINITE
    OUT_OF_ORDER    rejected for a sequence number not above the latest accepted one of the
                    same controller instance
    SEQUENCE_GAPS   sequence numbers skipped between consecutive accepted commands
    WATCHDOG_TRIPS  times the latest accepted command became older than the timeout
    TIMED_OUT       1 while the latest accepted command is older than the timeout
    RECEIPT_TIME    [s] context time of the latest accepted command (NaN before the first)
    RESTARTS        commands of a new controller instance accepted after the locked one
                    went silent (the robot in its safe state; sequence bookkeeping restarts)
    CLAMPED         accepted commands with at least one current beyond the rated current
                    (applied clamped to +-rated_current)
    TRUNCATED .. FOREIGN  rejected commands by :class:`Verdict` (FOREIGN: another controller
                    instance while the locked one is alive, or addressed to another robot)
    CONTROLLER_ID_HIGH, CONTROLLER_ID_LOW  the controller instance locked onto (0, 0: none)
    HOLDING         1 while the valves hold the joints (safe state, position-hold law)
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
    CLAMPED = 13
    TRUNCATED = 14
    WRONG_FINGERPRINT = 15
    UNDECODABLE = 16
    INVALID = 17
    NON_FINITE = 18
    FOREIGN = 19
    CONTROLLER_ID_HIGH = 20
    CONTROLLER_ID_LOW = 21
    HOLDING = 22


COMMAND_INFO_SIZE = len(CommandInfo)


class _Commands(IntEnum):
    """Indices of the receiver's discrete state group 1 (command-stream bookkeeping)."""

    LAST_DELIVERY = 0
    LAST_SEEN_SEQUENCE = 1
    LAST_SEEN_UTIME = 2
    VALID = 3
    SEQUENCE = 4
    MODE = 5
    RECEIPT_TIME = 6
    SEQUENCE_GAPS = 7
    WATCHDOG_TRIPS = 8
    TIMED_OUT = 9
    RESTARTS = 10
    CLAMPED = 11
    CONTROLLER_ID_HIGH = 12
    CONTROLLER_ID_LOW = 13
    COMMAND_UTIME = 14
    HOLDING = 15


_KNOWN_MODES = (int(CommandMode.OFF), int(CommandMode.DAMP), int(CommandMode.RUN))
_COMMAND_INFO_FROM_STREAM = tuple((int(CommandInfo[name]), int(_Commands[name])) for name in (
    "VALID", "SEQUENCE", "SEQUENCE_GAPS", "WATCHDOG_TRIPS", "RECEIPT_TIME", "RESTARTS",
    "CLAMPED", "CONTROLLER_ID_HIGH", "CONTROLLER_ID_LOW", "HOLDING"))
_COMMAND_INFO_FROM_COUNTS = tuple((int(CommandInfo[v.name]), int(v)) for v in Verdict
                                  if v.name in CommandInfo.__members__)


def _is_instance_id(value, allow_zero: bool) -> bool:
    try:
        return (not isinstance(value, bool) and int(value) == value
                and (0 if allow_zero else 1) <= value <= MAX_INSTANCE_ID)
    except (TypeError, ValueError, OverflowError):
        return False


class RobotCommandReceiver(LeafSystem):
    """Checks the controller's commands and drives the valves: the robot's side of the link.

    On the paper's robot the off-board controller sends "the desired current applied to each
    valve" at 1 kHz (Sect. III-A); the robot applies them.  The ``lcm_command`` input holds
    an :class:`LcmRawMessage` (from :func:`make_raw_subscriber`; each delivery examined
    once) or an ``lcmt_hydraulic_robot_command`` object (identified by (sequence, utime);
    the all-zero default is never examined); a decoded command with the (sequence, utime) of
    the one examined just before is skipped.  Verdicts as RobotStatusDecoder's (first
    failure counts): the bytes decode (TRUNCATED, WRONG_FINGERPRINT, UNDECODABLE); the
    layout (INVALID: ``num_joints`` = n with n currents, mode OFF, DAMP or RUN, sequence
    >= 1, ``controller_id`` in [1, 2**63), ``robot_id`` in [0, 2**63)); every current finite
    (NON_FINITE); the addressee (FOREIGN: ``robot_id`` is neither 0 nor this robot's
    ``robot_id``); the sender (below); the sequence above the latest accepted one of the
    same controller by at most ``max_sequence_jump`` (OUT_OF_ORDER; a corrupted sequence far
    ahead would lock the real controller out).  A rejected command is counted and never applied.  An
    accepted command's currents beyond ``rated_current`` are **clamped** to +-rated_current
    and the command counted CLAMPED: the valves never get more than their rated current,
    whatever arrives.

    Peer identity.  The first accepted command locks the receiver onto its
    ``controller_id``.  A command of another controller instance is FOREIGN while the locked
    one is alive; once the locked one has been silent for ``command_timeout`` (the watchdog
    has tripped: the robot is in its safe state) a good command of a new instance is
    accepted, the receiver locks onto it and its sequence numbers start a new session
    (RESTARTS): a restarted controller is obeyed without restarting the robot, a second
    controller never while the first one runs.

    The valves.  They get the latest accepted command's (clamped) currents in RUN (and in
    DAMP when the robot has no hold law, below); everything else is the robot's **safe
    state**: mode OFF, DAMP with a hold law, before the first command, while the command is
    older than ``command_timeout`` (the robot's own watchdog: a silent or dead controller)
    and while the ``deadline_fault`` input is set (the robot's own tick overran its
    budget, WallClockDeadline).  In the safe state each valve runs a position-hold law on its
    own joint's sensors, holding the angle the joint had when the safe state began:

        i = clip(hold_stiffness (q_hold - q) - hold_damping v, -rated_current, rated_current)

    (a flow-control valve: a current meters oil, i.e. joint speed, towards q_hold).  With
    zero gains (the default) the safe state is zero current: spool at null, the joint
    hydraulically locked, sinking by leakage.  The hold positions are captured by the
    per-step update at the first step in the safe state (zero current until then, at most
    one step).  The watchdog is not latched: a fresh RUN command drives the valves again
    (latching is the controller's SafetySupervisor's job).

    Timing as in RobotStatusDecoder: a per-step discrete update examines the input (a command
    handled at t is on the outputs from t on; the robot's actuators read it at their next
    update), and the outputs read the state; the watchdog compares the context time with
    the receipt time.

    Input ports:
      - ``lcm_command`` (abstract): LcmRawMessage from ``make_raw_subscriber(channel, lcm)``
        (or an lcmt_hydraulic_robot_command).  Anything else is a wiring error (ValueError).
      - ``joint_position`` (n) [rad], ``joint_velocity`` (n) [rad/s]: the joints' own
        sensors, for the hold law; required when a hold gain is > 0.
      - ``deadline_fault`` (1): optional (unconnected = 0); > 0.5 forces the safe state.

    Output ports:
      - ``valve_command`` (n) [mA]: the currents applied to the valves (actuator order),
        within +-rated_current.
      - ``command_sequence`` (1): sequence of the latest accepted command (0: none), for the
        status message.
      - ``command_echo`` (3): [utime, controller id high, low] of the latest accepted command
        (zeros: none), for the status message (RobotStatusEncoder).
      - ``command_info`` (``COMMAND_INFO_SIZE``): see :class:`CommandInfo`.

    Constructor: ``num_joints`` n, ``command_timeout`` [s], ``rated_current`` [mA] (one for
    all or one per joint, > 0; default DEFAULT_RATED_CURRENT, 10 mA: give the robot's own,
    models/<robot>_hydraulics.yaml), ``robot_id`` (this robot's instance id, its status
    ``robot_id``; None: any addressee accepted), ``hold_stiffness`` [mA/rad] and
    ``hold_damping`` [mA/(rad/s)] (one or n values >= 0), ``max_sequence_jump`` (default
    1,000).  Raises ValueError for n < 1, a
    non-positive timeout or rated current, negative gains or a bad id.
    """

    def __init__(self, num_joints: int, command_timeout: float = DEFAULT_COMMAND_TIMEOUT,
                 rated_current=DEFAULT_RATED_CURRENT, robot_id: int | None = None,
                 hold_stiffness=0.0, hold_damping=0.0,
                 max_sequence_jump: int = DEFAULT_MAX_SEQUENCE_JUMP):
        super().__init__()
        if int(max_sequence_jump) != max_sequence_jump or max_sequence_jump < 1:
            raise ValueError("RobotCommandReceiver: max_sequence_jump must be an integer >= 1")
        self._max_jump = int(max_sequence_jump)
        if int(num_joints) != num_joints or num_joints < 1:
            raise ValueError(f"RobotCommandReceiver: num_joints must be an integer >= 1, "
                             f"got {num_joints}")
        if not (np.isfinite(command_timeout) and command_timeout > 0):
            raise ValueError(f"RobotCommandReceiver: command_timeout must be > 0, "
                             f"got {command_timeout}")
        self._n = int(num_joints)
        rated = np.asarray(rated_current, dtype=float)
        if rated.size not in (1, self._n) or not (np.isfinite(rated).all() and (rated > 0).all()):
            raise ValueError(f"RobotCommandReceiver: rated_current must be 1 or {self._n} "
                             f"finite values > 0, got {rated_current}")
        self._rated = np.broadcast_to(rated.ravel(), (self._n,)).copy()
        self._rated.flags.writeable = False
        gains = []
        for name, value in (("hold_stiffness", hold_stiffness), ("hold_damping", hold_damping)):
            gain = np.asarray(value, dtype=float)
            if gain.size not in (1, self._n) or not (np.isfinite(gain).all()
                                                     and (gain >= 0).all()):
                raise ValueError(f"RobotCommandReceiver: {name} must be 1 or {self._n} "
                                 f"finite values >= 0, got {value}")
            gain = np.broadcast_to(gain.ravel(), (self._n,)).copy()
            gain.flags.writeable = False
            gains.append(gain)
        self._hold_stiffness, self._hold_damping = gains
        self._holds = bool((self._hold_stiffness > 0).any() or (self._hold_damping > 0).any())
        self._applied_modes = ((float(CommandMode.RUN),) if self._holds
                               else (float(CommandMode.DAMP), float(CommandMode.RUN)))
        self._robot_id = None if robot_id is None else _instance_id(robot_id,
                                                                     "RobotCommandReceiver")
        self._timeout = float(command_timeout)
        self._message_port = self.DeclareAbstractInputPort(
            "lcm_command", Value[object](LcmRawMessage()))
        self._position_port = self.DeclareVectorInputPort("joint_position", self._n)
        self._velocity_port = self.DeclareVectorInputPort("joint_velocity", self._n)
        self._deadline_port = self.DeclareVectorInputPort("deadline_fault", 1)
        self._currents_index = self.DeclareDiscreteState(np.zeros(self._n))
        stream0 = np.zeros(len(_Commands))
        stream0[_Commands.RECEIPT_TIME] = np.nan
        self._stream_index = self.DeclareDiscreteState(stream0)
        self._counts_index = self.DeclareDiscreteState(np.zeros(NUM_VERDICTS))
        self._hold_index = self.DeclareDiscreteState(np.zeros(self._n))
        state_and_time = {self.xd_ticket(), self.time_ticket()}
        self.DeclareVectorOutputPort("valve_command", self._n, self._calc_valve_command,
                                     prerequisites_of_calc=state_and_time
                                     | {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort(
            "command_sequence", 1,
            lambda context, output: output.SetAtIndex(0, self._stream(context)[_Commands.SEQUENCE]),
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index)})
        self.DeclareVectorOutputPort(
            "command_echo", 3, self._calc_echo,
            prerequisites_of_calc={self.discrete_state_ticket(self._stream_index)})
        self.DeclareVectorOutputPort("command_info", COMMAND_INFO_SIZE, self._calc_info,
                                     prerequisites_of_calc=state_and_time
                                     | {self.all_input_ports_ticket()})
        self.DeclarePerStepDiscreteUpdateEvent(self._examine)

    @property
    def command_timeout(self) -> float:
        return self._timeout

    @property
    def rated_current(self) -> np.ndarray:
        return self._rated.copy()

    @property
    def robot_id(self):
        return self._robot_id

    def _stream(self, context) -> np.ndarray:
        return context.get_discrete_state(self._stream_index).value()

    def _timed_out(self, stream: np.ndarray, now: float) -> bool:
        return (bool(stream[_Commands.VALID])
                and now - stream[_Commands.RECEIPT_TIME] > self._timeout)

    def _deadline_fault(self, context) -> bool:
        return bool(self._deadline_port.HasValue(context)
                    and self._deadline_port.Eval(context)[0] > 0.5)

    def _applying(self, stream: np.ndarray, now: float, deadline_fault: bool) -> bool:
        return (stream[_Commands.MODE] in self._applied_modes
                and not self._timed_out(stream, now) and not deadline_fault)

    def _judged_currents(self, msg) -> tuple:
        """(verdict, currents or None) of a decoded command; sender and order not judged."""
        try:
            if (msg.num_joints != self._n or len(msg.valve_current) != self._n
                    or not msg.sequence >= 1 or msg.mode not in _KNOWN_MODES
                    or not _is_instance_id(msg.controller_id, allow_zero=False)
                    or not _is_instance_id(msg.robot_id, allow_zero=True)):
                return Verdict.INVALID, None
            currents = np.array(msg.valve_current, dtype=float)
        except (TypeError, ValueError, OverflowError, AttributeError):
            return Verdict.INVALID, None
        if currents.shape != (self._n,):
            return Verdict.INVALID, None
        if not np.isfinite(currents).all():
            return Verdict.NON_FINITE, None
        if self._robot_id is not None and msg.robot_id not in (0, self._robot_id):
            return Verdict.FOREIGN, None
        return Verdict.ACCEPTED, currents

    def _examine(self, context, discrete_state):
        message = self._message_port.Eval(context)
        K = _Commands
        stream = self._stream(context)
        now = context.get_time()
        if isinstance(message, LcmRawMessage):
            new_message = message.count != 0 and message.count != stream[K.LAST_DELIVERY]
        elif isinstance(message, lcmt_hydraulic_robot_command):
            key = _message_key(message)
            new_message = not (key == (0.0, 0.0)  # the "no message" default
                               or key == (stream[K.LAST_SEEN_SEQUENCE], stream[K.LAST_SEEN_UTIME]))
        else:
            raise ValueError(f"RobotCommandReceiver: input 'lcm_command' must hold an "
                             f"LcmRawMessage or an lcmt_hydraulic_robot_command, got "
                             f"{type(message).__name__}")
        timed_out = self._timed_out(stream, now)
        trips = timed_out and not stream[K.TIMED_OUT]
        original = stream
        stream = stream.copy()
        if trips:
            stream[K.TIMED_OUT] = 1.0
            stream[K.WATCHDOG_TRIPS] += 1
        if new_message:
            verdict = self._examined(message, stream, timed_out, now, discrete_state)
            if verdict is not None:
                counts = context.get_discrete_state(self._counts_index).value().copy()
                counts[int(verdict)] += 1
                discrete_state.set_value(self._counts_index, counts)
        safe = not self._applying(stream, now, self._deadline_fault(context))
        if safe and not stream[K.HOLDING] and self._holds:
            stream[K.HOLDING] = 1.0
            discrete_state.set_value(self._hold_index, self._position_port.Eval(context))
        elif not safe and stream[K.HOLDING]:
            stream[K.HOLDING] = 0.0
        if (stream == original).all():
            return EventStatus.DidNothing()
        discrete_state.set_value(self._stream_index, stream)
        return EventStatus.Succeeded()

    def _examined(self, message, stream, timed_out: bool, now: float, discrete_state):
        """Examines a new ``message``, updating ``stream`` in place (and the currents);
        returns its verdict, or None for the same message as the one examined before."""
        K = _Commands
        if isinstance(message, LcmRawMessage):
            stream[K.LAST_DELIVERY] = message.count
            msg, verdict = decode_lcm_message(lcmt_hydraulic_robot_command, message.data)
        else:
            msg, verdict = message, Verdict.ACCEPTED
        if msg is None:
            return verdict
        key = _message_key(msg)
        if key is not None:
            if key == (stream[K.LAST_SEEN_SEQUENCE], stream[K.LAST_SEEN_UTIME]):
                return None
            stream[K.LAST_SEEN_SEQUENCE], stream[K.LAST_SEEN_UTIME] = key
        verdict, currents = self._judged_currents(msg)
        if currents is None:
            return verdict
        sender = split_instance_id(msg.controller_id)
        new_sender = bool(stream[K.VALID]) and sender != (stream[K.CONTROLLER_ID_HIGH],
                                                          stream[K.CONTROLLER_ID_LOW])
        if new_sender and not timed_out:
            return Verdict.FOREIGN
        if new_sender:
            stream[K.RESTARTS] += 1
        elif stream[K.VALID]:
            if not stream[K.SEQUENCE] < msg.sequence <= stream[K.SEQUENCE] + self._max_jump:
                return Verdict.OUT_OF_ORDER
            stream[K.SEQUENCE_GAPS] += msg.sequence - stream[K.SEQUENCE] - 1
        clamped = np.clip(currents, -self._rated, self._rated)
        if (clamped != currents).any():
            stream[K.CLAMPED] += 1
        stream[K.VALID] = 1.0
        stream[K.SEQUENCE] = msg.sequence
        stream[K.MODE] = msg.mode
        stream[K.RECEIPT_TIME] = now
        stream[K.TIMED_OUT] = 0.0
        stream[K.CONTROLLER_ID_HIGH], stream[K.CONTROLLER_ID_LOW] = sender
        stream[K.COMMAND_UTIME] = float(msg.utime)
        discrete_state.set_value(self._currents_index, clamped)
        return Verdict.ACCEPTED

    def _calc_valve_command(self, context, output: BasicVector):
        stream = self._stream(context)
        if self._applying(stream, context.get_time(), self._deadline_fault(context)):
            output.SetFromVector(context.get_discrete_state(self._currents_index).value())
        elif stream[_Commands.HOLDING]:
            hold = context.get_discrete_state(self._hold_index).value()
            current = (self._hold_stiffness * (hold - self._position_port.Eval(context))
                       - self._hold_damping * self._velocity_port.Eval(context))
            if not np.isfinite(current).all():  # a broken sensor: the valve at null
                current = np.zeros(self._n)
            output.SetFromVector(np.clip(current, -self._rated, self._rated))
        else:
            output.SetFromVector(np.zeros(self._n))

    def _calc_echo(self, context, output: BasicVector):
        stream = self._stream(context)
        K = _Commands
        output.SetFromVector([stream[K.COMMAND_UTIME], stream[K.CONTROLLER_ID_HIGH],
                              stream[K.CONTROLLER_ID_LOW]])

    def _calc_info(self, context, output: BasicVector):
        stream = self._stream(context)
        counts = context.get_discrete_state(self._counts_index).value()
        now = context.get_time()
        info = np.empty(COMMAND_INFO_SIZE)
        for i, k in _COMMAND_INFO_FROM_STREAM:
            info[i] = stream[k]
        for i, k in _COMMAND_INFO_FROM_COUNTS:
            info[i] = counts[k]
        malformed = float(counts[_MALFORMED].sum())
        info[CommandInfo.MALFORMED] = malformed
        info[CommandInfo.REJECTED] = malformed + counts[_OUT_OF_ORDER] + counts[_FOREIGN]
        timed_out = self._timed_out(stream, now)
        info[CommandInfo.TIMED_OUT] = float(timed_out)
        info[CommandInfo.APPLIED_MODE] = (
            stream[_Commands.MODE] if self._applying(stream, now, self._deadline_fault(context))
            else CommandMode.OFF)
        info[CommandInfo.AGE] = now - stream[_Commands.RECEIPT_TIME] if stream[_Commands.VALID] \
            else np.inf
        output.SetFromVector(info)
