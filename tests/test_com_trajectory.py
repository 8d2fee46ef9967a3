"""SinusoidalComTrajectory: the tracking reference of Sect. IV-C (Table III, Fig. 6)."""

import numpy as np
import pytest

from hid_drake.systems.com_trajectory import SinusoidalComTrajectory

CENTER = np.array([0.01, -0.02, 0.85])
AMPLITUDE = np.array([0.02, 0.0, 0.03])
FREQUENCY = 0.3


def output_at(system, context, t):
    context.SetTime(t)
    return system.GetOutputPort("com_reference").Eval(context).copy()


@pytest.mark.parametrize("ramp", [0.0, 2.0])
def test_velocity_and_acceleration_are_derivatives_of_position(ramp):
    system = SinusoidalComTrajectory(CENTER, AMPLITUDE, FREQUENCY, start_time=0.5,
                                     ramp_duration=ramp)
    context = system.CreateDefaultContext()
    h = 1e-5
    for t in np.linspace(0.6, 6.0, 23):
        before, now, after = (output_at(system, context, t + d) for d in (-h, 0.0, h))
        np.testing.assert_allclose((after[0:3] - before[0:3]) / (2 * h), now[3:6], atol=1e-7)
        np.testing.assert_allclose((after[3:6] - before[3:6]) / (2 * h), now[6:9], atol=1e-6)


def test_starts_at_rest_at_the_center_and_is_continuous():
    system = SinusoidalComTrajectory(CENTER, AMPLITUDE, FREQUENCY, start_time=0.5,
                                     ramp_duration=1.0 / FREQUENCY)
    context = system.CreateDefaultContext()
    for t in (0.0, 0.25, 0.5):
        np.testing.assert_allclose(output_at(system, context, t), np.r_[CENTER, np.zeros(6)],
                                   atol=1e-15)
    # continuity of p, v, a across the ramp's start and end
    for edge in (0.5, 0.5 + 1.0 / FREQUENCY):
        np.testing.assert_allclose(output_at(system, context, edge - 1e-9),
                                   output_at(system, context, edge + 1e-9), atol=1e-8)


def test_after_the_ramp_it_is_the_papers_sine():
    """One period of ramp: a quarter period later sin(2 pi 5/4) = 1, the crest."""
    period = 1.0 / FREQUENCY
    system = SinusoidalComTrajectory(CENTER, AMPLITUDE, FREQUENCY, start_time=0.5,
                                     ramp_duration=period)
    context = system.CreateDefaultContext()
    w = 2 * np.pi * FREQUENCY
    crest = output_at(system, context, 0.5 + period + period / 4)
    np.testing.assert_allclose(crest[0:3], CENTER + AMPLITUDE, atol=1e-12)
    np.testing.assert_allclose(crest[3:6], 0.0, atol=1e-12)
    np.testing.assert_allclose(crest[6:9], -AMPLITUDE * w**2, atol=1e-12)
    zero_crossing = output_at(system, context, 0.5 + 2 * period)
    np.testing.assert_allclose(zero_crossing[0:3], CENTER, atol=1e-12)
    np.testing.assert_allclose(zero_crossing[3:6], AMPLITUDE * w, atol=1e-12)


def test_per_axis_frequency():
    system = SinusoidalComTrajectory(CENTER, 0.01, [0.5, 1.0, 2.0])
    context = system.CreateDefaultContext()
    # at t = 1/8 s: sin(2 pi f / 8) for f = 0.5, 1, 2
    expected = CENTER + 0.01 * np.sin(2 * np.pi * np.array([0.5, 1.0, 2.0]) / 8)
    np.testing.assert_allclose(output_at(system, context, 0.125)[0:3], expected, atol=1e-15)


@pytest.mark.parametrize("kwargs", [
    dict(center=[0.0, 0.0], amplitude=0.01, frequency=0.3),
    dict(center=CENTER, amplitude=[0.01, np.nan, 0.0], frequency=0.3),
    dict(center=CENTER, amplitude=-0.01, frequency=0.3),
    dict(center=CENTER, amplitude=0.01, frequency=0.0),
    dict(center=CENTER, amplitude=0.01, frequency=0.3, start_time=-1.0),
    dict(center=CENTER, amplitude=0.01, frequency=0.3, ramp_duration=-0.1),
])
def test_bad_parameters_are_value_errors(kwargs):
    with pytest.raises(ValueError):
        SinusoidalComTrajectory(**kwargs)
