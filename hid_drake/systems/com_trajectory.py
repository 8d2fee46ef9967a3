"""A sinusoidal CoM reference for the tracking experiment (Sect. IV-C, Table III, Fig. 6).

The paper's CoM "performed various sine wave tracking tasks": 0.3 Hz with 0.02 m
amplitude forward and 0.03 m vertical, and 0.25 Hz with 0.06 m vertical. Here the
reference is a sine about the robot's initial CoM c, faded in so that it starts at
rest (position, velocity and acceleration continuous at the start)::

    p(t) = c + A e(s) sin(w (t - t0)),   w = 2 pi f (per axis),
    s = (t - t0) / T_ramp,   e(s) = 10 s^3 - 15 s^4 + 6 s^5 on [0, 1], 0 before, 1 after

e is the quintic "smootherstep": e(0) = e'(0) = e''(0) = 0 and e(1) = 1,
e'(1) = e''(1) = 0, so p, v and a are continuous everywhere and p(t0) = c with
v = a = 0. With ``ramp_duration`` 0 the sine starts at t0 at c with its full
velocity A w (a velocity step; documented, allowed). After the ramp the reference
is exactly the paper's sine of amplitude A about c.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hid_drake.checks import scalar_or_n

__all__ = ["SinusoidalComTrajectory", "smootherstep"]


def smootherstep(s):
    """(e, de/ds, d2e/ds2) of e(s) = 10 s^3 - 15 s^4 + 6 s^5, clamped to [0, 1]."""
    s = float(np.clip(s, 0.0, 1.0))
    e = s**3 * (10.0 + s * (-15.0 + 6.0 * s))
    de = 30.0 * s**2 * (1.0 - s) ** 2
    dde = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    return e, de, dde


class SinusoidalComTrajectory(LeafSystem):
    """Desired CoM [position; velocity; acceleration] of a faded-in sine (see module doc).

    Output ports:
      com_reference (9): [p (3) m; v (3) m/s; a (3) m/s^2] in the world frame, the
        reference the controller's CoM or momentum task tracks (Eqs. 17, 19 with a PD
        reference; Table III).

    No input ports and no state: the output is a function of the context's time only.

    Args:
        center: c (3,) [m], usually the robot's initial CoM.
        amplitude: A [m], scalar or per axis (x forward, y left, z up), >= 0.
        frequency: f [Hz], scalar or per axis, > 0.
        start_time: t0 [s], >= 0; the output is (c, 0, 0) before it.
        ramp_duration: T_ramp [s], >= 0, the fade-in time.

    Raises ValueError for wrong sizes, non-finite or out-of-range values.
    """

    def __init__(self, center, amplitude, frequency, start_time: float = 0.0,
                 ramp_duration: float = 0.0):
        super().__init__()
        self._center = scalar_or_n(center, 3, "center")
        self._amplitude = scalar_or_n(amplitude, 3, "amplitude", nonnegative=True)
        self._frequency = scalar_or_n(frequency, 3, "frequency", positive=True)
        if not (np.isfinite(start_time) and start_time >= 0):
            raise ValueError(f"start_time must be a number >= 0, got {start_time}")
        if not (np.isfinite(ramp_duration) and ramp_duration >= 0):
            raise ValueError(f"ramp_duration must be a number >= 0, got {ramp_duration}")
        self._start_time = float(start_time)
        self._ramp_duration = float(ramp_duration)
        self._omega = 2.0 * np.pi * self._frequency
        self.DeclareVectorOutputPort("com_reference", BasicVector(9), self._calc_reference,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def center(self) -> np.ndarray:
        return self._center.copy()

    @property
    def amplitude(self) -> np.ndarray:
        return self._amplitude.copy()

    @property
    def frequency(self) -> np.ndarray:
        return self._frequency.copy()

    @property
    def start_time(self) -> float:
        return self._start_time

    @property
    def ramp_duration(self) -> float:
        return self._ramp_duration

    def evaluate(self, t: float) -> np.ndarray:
        """The 9-vector [p; v; a] at time t (what the output port gives)."""
        tau = float(t) - self._start_time
        c, A, w = self._center, self._amplitude, self._omega
        if tau < 0.0:
            return np.concatenate([c, np.zeros(6)])
        sin, cos = np.sin(w * tau), np.cos(w * tau)
        if self._ramp_duration > 0.0 and tau < self._ramp_duration:
            e, de, dde = smootherstep(tau / self._ramp_duration)
            de /= self._ramp_duration
            dde /= self._ramp_duration**2
        else:
            e, de, dde = 1.0, 0.0, 0.0
        p = c + A * e * sin
        v = A * (de * sin + e * w * cos)
        a = A * (dde * sin + 2.0 * de * w * cos - e * w**2 * sin)
        return np.concatenate([p, v, a])

    def _calc_reference(self, context, output):
        output.SetFromVector(self.evaluate(context.get_time()))
