"""LCM messages between the hid_drake controller and a (real or simulated) hydraulic robot.

The definitions are the ``.lcm`` files beside this module (shipped with the package); the
Python classes in :mod:`hid_drake.lcm.hid_drake_lcmt` are generated from them by ``lcm-gen``
(pip ``lcm``) and committed -- regenerate with ``python -m hid_drake.lcm.regenerate``.

- :class:`lcmt_hydraulic_robot_status` (robot -> controller, 1 kHz): utime, sequence, the
  last applied command's sequence, joint names + positions, velocities and load-cell forces in
  actuator order, IMU quaternion (w, x, y, z) / angular velocity / specific force, and one
  6-axis wrench per foot in the robot's contact order: exactly the station's output ports.
- :class:`lcmt_hydraulic_robot_command` (controller -> robot, 1 kHz): utime, sequence, one
  servo-valve current per joint [mA] and a :class:`CommandMode`.
- :class:`lcmt_hydraulic_robot_reset` (operator -> controller): a reset request for the
  safety supervisor (``python -m hid_drake.lcm.reset --lcm-url URL`` sends one).

Peer identity.  Each process draws a random instance id at start (:func:`new_instance_id`)
and sends it in every message (status ``robot_id``, command ``controller_id``); each side
locks onto one instance of the other.  In a Drake context an id is kept as two exact float
halves (:func:`split_instance_id`, :func:`join_instance_id`): a float64 holds only 53 bits.

Drake's own ``lcmt_*`` types were checked first: ``lcmt_robot_state`` carries joint positions
only, ``lcmt_iiwa_status`` / ``lcmt_panda_status`` have no IMU, load cells, foot wrenches or
sequence numbers, ``lcmt_iiwa_command`` / ``lcmt_panda_command`` no valve currents or
run/damp/off mode; ``lcmt_header`` (seq, utime), ``lcmt_quaternion`` and ``lcmt_force_torque``
would fit single fields, but nesting them would make the robot-side (C/C++) build depend on
Drake's lcmtypes for a few numbers, so the two messages here are self-contained.
"""

from __future__ import annotations

import secrets
from enum import IntEnum

from hid_drake.lcm.hid_drake_lcmt import (
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_reset,
    lcmt_hydraulic_robot_status,
)

__all__ = ["lcmt_hydraulic_robot_status", "lcmt_hydraulic_robot_command",
           "lcmt_hydraulic_robot_reset", "CommandMode", "DEFAULT_STATUS_CHANNEL",
           "DEFAULT_COMMAND_CHANNEL", "DEFAULT_RESET_CHANNEL", "new_instance_id",
           "split_instance_id", "join_instance_id", "MAX_INSTANCE_ID"]

DEFAULT_STATUS_CHANNEL = "HID_ROBOT_STATUS"
DEFAULT_COMMAND_CHANNEL = "HID_ROBOT_COMMAND"
DEFAULT_RESET_CHANNEL = "HID_ROBOT_RESET"

#: Instance ids are in [1, MAX_INSTANCE_ID] (positive int64; 0 means "none").
MAX_INSTANCE_ID = 2**63 - 1


def new_instance_id() -> int:
    """A random instance id in [1, 2**63 - 1] (from the OS's entropy: two processes started
    together differ)."""
    return secrets.randbelow(MAX_INSTANCE_ID) + 1


def split_instance_id(instance_id: int) -> tuple[float, float]:
    """(high 31 bits, low 32 bits) of an id in [0, 2**63), each exact in a float64.

    Raises ValueError for anything else (a negative or too big number, not an integer).
    """
    if isinstance(instance_id, bool) or int(instance_id) != instance_id \
            or not 0 <= int(instance_id) <= MAX_INSTANCE_ID:
        raise ValueError(f"an instance id is an integer in [0, 2**63), got {instance_id!r}")
    value = int(instance_id)
    return float(value >> 32), float(value & 0xFFFFFFFF)


def join_instance_id(high: float, low: float) -> int:
    """The id of :func:`split_instance_id`'s halves."""
    return (int(high) << 32) | int(low)


class CommandMode(IntEnum):
    """The ``mode`` of a command (the message's ``MODE_*`` constants).

    OFF: the controller does not control (valve currents zero; the robot's own amplifier
    safety applies); DAMP: the safety supervisor's damping currents; RUN: normal operation.
    """

    OFF = lcmt_hydraulic_robot_command.MODE_OFF
    DAMP = lcmt_hydraulic_robot_command.MODE_DAMP
    RUN = lcmt_hydraulic_robot_command.MODE_RUN


# --- cheap copies ------------------------------------------------------------------------
# pydrake holds a Python message in a Value[object], and Drake copies a subscriber's message
# (state update buffer, state, output port) with copy.deepcopy: three copies per received
# status, ~45 us each through the generic deepcopy of an lcm-gen object (14 joints).  The
# messages hold only primitive fields, so a deep copy is a new object with fresh lists
# (tuples, from decode, are immutable and shared); ~3 us.

_PRIMITIVE_TYPES = {"int8_t", "int16_t", "int32_t", "int64_t", "float", "double", "string",
                    "boolean", "byte"}


def _copy_array(value, depth: int):
    if depth == 1:
        return value if isinstance(value, tuple) else list(value)
    items = [_copy_array(item, depth - 1) for item in value]
    return tuple(items) if isinstance(value, tuple) else items


def _install_fast_deepcopy(lcm_type) -> None:
    fields = tuple(zip(lcm_type.__slots__, lcm_type.__typenames__, lcm_type.__dimensions__))
    if not all(typename in _PRIMITIVE_TYPES for _, typename, _ in fields):
        raise TypeError(f"{lcm_type.__name__} has nested types; keep the generic deepcopy")

    def __deepcopy__(self, memo):
        new = lcm_type.__new__(lcm_type)
        for name, _, dims in fields:
            value = getattr(self, name)
            setattr(new, name, value if dims is None else _copy_array(value, len(dims)))
        return new

    def __copy__(self):
        return __deepcopy__(self, {})

    lcm_type.__deepcopy__ = __deepcopy__
    lcm_type.__copy__ = __copy__


for _lcm_type in (lcmt_hydraulic_robot_status, lcmt_hydraulic_robot_command,
                  lcmt_hydraulic_robot_reset):
    _install_fast_deepcopy(_lcm_type)
del _lcm_type
