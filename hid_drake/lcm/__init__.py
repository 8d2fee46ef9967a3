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

Drake's own ``lcmt_*`` types were checked first: ``lcmt_robot_state`` carries joint positions
only, ``lcmt_iiwa_status`` / ``lcmt_panda_status`` have no IMU, load cells, foot wrenches or
sequence numbers, ``lcmt_iiwa_command`` / ``lcmt_panda_command`` no valve currents or
run/damp/off mode; ``lcmt_header`` (seq, utime), ``lcmt_quaternion`` and ``lcmt_force_torque``
would fit single fields, but nesting them would make the robot-side (C/C++) build depend on
Drake's lcmtypes for a few numbers, so the two messages here are self-contained.
"""

from __future__ import annotations

from enum import IntEnum

from hid_drake.lcm.hid_drake_lcmt import (
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
)

__all__ = ["lcmt_hydraulic_robot_status", "lcmt_hydraulic_robot_command", "CommandMode",
           "DEFAULT_STATUS_CHANNEL", "DEFAULT_COMMAND_CHANNEL"]

DEFAULT_STATUS_CHANNEL = "HID_ROBOT_STATUS"
DEFAULT_COMMAND_CHANNEL = "HID_ROBOT_COMMAND"


class CommandMode(IntEnum):
    """The ``mode`` of a command (the message's ``MODE_*`` constants).

    OFF: the controller does not control (valve currents zero; the robot's own amplifier
    safety applies); DAMP: the safety supervisor's damping currents; RUN: normal operation.
    """

    OFF = lcmt_hydraulic_robot_command.MODE_OFF
    DAMP = lcmt_hydraulic_robot_command.MODE_DAMP
    RUN = lcmt_hydraulic_robot_command.MODE_RUN
