"""The operator's reset over LCM: a reset request message held as the supervisor's reset.

The SafetySupervisor latches DAMP; the operator re-arms it with a reset (README,
"Deployment").  Besides the station's ``reset`` input, a reset can come as an
``lcmt_hydraulic_robot_reset`` message on ``HID_ROBOT_RESET`` (``python -m
hid_drake.lcm.reset --lcm-url URL`` sends one), so that an operator re-arms a running
``hid-drake hardware`` without stopping it.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from hid_drake.lcm import lcmt_hydraulic_robot_reset
from hid_drake.systems.lcm_codec import LcmRawMessage, Verdict, decode_lcm_message

__all__ = ["ResetListener", "DEFAULT_RESET_HOLD_TIME"]

#: [s] how long one reset message holds the reset pressed (the supervisor re-arms when all
#: is clear while it is held; after a robot restart the decoder relocks first).
DEFAULT_RESET_HOLD_TIME = 0.1

_LAST_DELIVERY, _REQUEST_TIME, _ACCEPTED, _REJECTED = range(4)


class ResetListener(LeafSystem):
    """Turns reset messages into a held reset signal (or-ed with a manual reset input).

    A delivered message that decodes as ``lcmt_hydraulic_robot_reset`` (never raises:
    decode_lcm_message) and names this controller (``controller_id`` 0 or ``controller_id``)
    is a reset request: the ``reset`` output is 1 for ``hold_time`` [s] of context time from
    its examination.  Anything else is counted as rejected and ignored.  A per-step
    discrete update examines the input (each delivery once, by its count).

    Input ports:
      - ``lcm_reset`` (abstract): LcmRawMessage from make_raw_subscriber(channel, lcm).
      - ``manual_reset`` (1): optional (unconnected = 0); passed through (max with the
        request).

    Output ports:
      - ``reset`` (1): 1 while a request is held or the manual input is > 0.5, else the
        manual input.
      - ``reset_info`` (3): [requests accepted, messages rejected, time of the latest
        request (NaN: none)].

    Raises ValueError for a hold time <= 0 or a bad controller id.
    """

    def __init__(self, controller_id: int, hold_time: float = DEFAULT_RESET_HOLD_TIME):
        super().__init__()
        if not (math.isfinite(hold_time) and hold_time > 0):
            raise ValueError(f"ResetListener: hold_time must be > 0, got {hold_time}")
        if isinstance(controller_id, bool) or int(controller_id) != controller_id \
                or controller_id < 1:
            raise ValueError(f"ResetListener: controller_id must be an integer >= 1, "
                             f"got {controller_id!r}")
        self._controller_id = int(controller_id)
        self._hold = float(hold_time)
        self._message_port = self.DeclareAbstractInputPort(
            "lcm_reset", Value[object](LcmRawMessage()))
        self._manual_port = self.DeclareVectorInputPort("manual_reset", 1)
        state0 = np.array([0.0, np.nan, 0.0, 0.0])
        self._state_index = self.DeclareDiscreteState(state0)
        self.DeclareVectorOutputPort(
            "reset", 1, self._calc_reset,
            prerequisites_of_calc={self.xd_ticket(), self.time_ticket(),
                                   self._manual_port.ticket()})
        self.DeclareVectorOutputPort(
            "reset_info", 3,
            lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._state_index).value()[1:][[1, 2, 0]]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePerStepDiscreteUpdateEvent(self._examine)

    def _examine(self, context, discrete_state):
        message = self._message_port.Eval(context)
        state = context.get_discrete_state(self._state_index).value()
        if not isinstance(message, LcmRawMessage):
            raise ValueError(f"ResetListener: input 'lcm_reset' must hold an LcmRawMessage, "
                             f"got {type(message).__name__}")
        if message.count == 0 or message.count == state[_LAST_DELIVERY]:
            return EventStatus.DidNothing()
        state = state.copy()
        state[_LAST_DELIVERY] = message.count
        msg, verdict = decode_lcm_message(lcmt_hydraulic_robot_reset, message.data)
        if verdict == Verdict.ACCEPTED and msg.controller_id in (0, self._controller_id):
            state[_ACCEPTED] += 1
            state[_REQUEST_TIME] = context.get_time()
        else:
            state[_REJECTED] += 1
        discrete_state.set_value(self._state_index, state)
        return EventStatus.Succeeded()

    def _calc_reset(self, context, output: BasicVector):
        manual = (float(self._manual_port.Eval(context)[0])
                  if self._manual_port.HasValue(context) else 0.0)
        request = context.get_discrete_state(self._state_index).value()[_REQUEST_TIME]
        held = not np.isnan(request) and context.get_time() - request <= self._hold
        output.SetAtIndex(0, max(manual, 1.0) if held else manual)
