"""StepSequencer: the timed stepping plan as controller references."""

import numpy as np
import pytest

from hid_drake.systems.step_sequencer import Step, StepSequencer, StepTiming, bump, quintic

NAMES = ("left_foot", "right_foot")
POSES = {"left_foot": ([0.0, 0.09, 0.0], np.eye(3)), "right_foot": ([0.0, -0.09, 0.0], np.eye(3))}
COM = np.array([0.003, 0.0, 0.9])
WEIGHT = 700.0
TIMING = StepTiming(start_time=0.5, weight_shift_duration=1.0, swing_duration=0.6,
                    settle_duration=1.0, load_transfer_duration=0.2, step_height=0.05,
                    com_shift_fraction=1.0)
STEPS = [Step("right_foot", 0.1, 0.0), Step("left_foot", 0.2, 0.02)]


@pytest.fixture(scope="module")
def sequencer():
    return StepSequencer(NAMES, POSES, COM, WEIGHT, STEPS, TIMING)


def test_profiles_match_their_derivatives_by_finite_differences():
    h = 1e-6
    for s in np.linspace(0.01, 0.99, 23):
        for f in (quintic, bump):
            value, d1, d2 = f(s)
            assert d1 == pytest.approx((f(s + h)[0] - f(s - h)[0]) / (2 * h), abs=1e-6)
            assert d2 == pytest.approx((f(s + h)[1] - f(s - h)[1]) / (2 * h), abs=1e-5)
    assert quintic(0.0) == (0.0, 0.0, 0.0) and quintic(1.0)[0] == 1.0
    assert bump(0.5)[0] == pytest.approx(1.0) and bump(0.0) == bump(1.0) == (0.0, 0.0, 0.0)


def test_velocities_and_accelerations_are_the_derivatives_of_the_positions(sequencer):
    """CoM and swing-foot references: the output velocity and acceleration against central
    differences of the output positions, all through the plan."""
    h = 1e-5
    for t in np.linspace(0.0, sequencer.end_time + 0.2, 157):
        e, ep, em = (sequencer.evaluate(x) for x in (t, t + h, t - h))
        com, comp, comm = e["com_reference"], ep["com_reference"], em["com_reference"]
        np.testing.assert_allclose(com[3:6], (comp[:3] - comm[:3]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(com[6:9], (comp[3:6] - comm[3:6]) / (2 * h), atol=1e-4)
        for i in range(2):
            b, bp, bm = (x["swing_foot_reference"][18 * i:18 * i + 18] for x in (e, ep, em))
            np.testing.assert_allclose(b[6:9], (bp[0:3] - bm[0:3]) / (2 * h), atol=1e-6)
            np.testing.assert_allclose(b[12:15], (bp[6:9] - bm[6:9]) / (2 * h), atol=1e-4)


def test_references_are_continuous_across_the_phase_boundaries(sequencer):
    """No jump in the CoM or swing-foot references at any phase boundary (the contact
    state and the ramps are the only discrete parts)."""
    for p in sequencer.planned_steps():
        for t in (p.t_shift, p.t_lift, p.t_touch, p.t_end):
            before, after = sequencer.evaluate(t - 1e-9), sequencer.evaluate(t + 1e-9)
            np.testing.assert_allclose(before["com_reference"], after["com_reference"], atol=1e-6)
            np.testing.assert_allclose(before["swing_foot_reference"], after["swing_foot_reference"],
                                       atol=1e-6)


def test_phases_contacts_and_load_ramps(sequencer):
    first, second = sequencer.planned_steps()
    ramp = TIMING.load_transfer_duration
    e = sequencer.evaluate(first.t_shift + 0.1)            # weight shift, before the ramp
    assert list(e["contact_state"]) == [1, 1] and np.all(np.isinf(e["normal_force_limit"]))
    e = sequencer.evaluate(first.t_lift - ramp)            # ramp starts at the weight
    assert e["normal_force_limit"][1] == pytest.approx(WEIGHT)
    e = sequencer.evaluate(first.t_lift - 1e-9)            # ... and reaches 0 at lift-off
    assert e["normal_force_limit"][1] == pytest.approx(0.0, abs=1e-3)
    assert np.isinf(e["normal_force_limit"][0])
    mid = sequencer.evaluate(0.5 * (first.t_lift + first.t_touch))
    assert list(mid["contact_state"]) == [1, 0]
    foot = mid["swing_foot_reference"][18:36]
    assert foot[2] == pytest.approx(TIMING.step_height)    # the top of the swing
    assert foot[0] == pytest.approx(0.05)                  # half way
    e = sequencer.evaluate(first.t_touch + 1e-6)           # touchdown: loaded from 0
    assert list(e["contact_state"]) == [1, 1]
    assert e["normal_force_limit"][1] == pytest.approx(0.0, abs=1e-3)
    e = sequencer.evaluate(first.t_touch + ramp + 1e-6)
    assert np.all(np.isinf(e["normal_force_limit"]))
    # the CoM is over the stance foot in single support, between the new footholds after
    np.testing.assert_allclose(mid["com_reference"][:2], [0.0, 0.09], atol=1e-12)
    e = sequencer.evaluate(sequencer.end_time + 1.0)
    final = sequencer.planned_footholds()
    np.testing.assert_allclose(final["left_foot"], [0.2, 0.11, 0.0])
    np.testing.assert_allclose(final["right_foot"], [0.1, -0.09, 0.0])
    np.testing.assert_allclose(e["com_reference"][:3], [0.15, 0.01, COM[2]], atol=1e-12)
    np.testing.assert_allclose(e["com_reference"][3:], 0.0, atol=1e-12)
    assert second.t_shift == pytest.approx(first.t_end)
    assert sequencer.single_support_intervals() == [(first.t_lift, first.t_touch, "right_foot"),
                                                    (second.t_lift, second.t_touch, "left_foot")]


def test_output_ports_give_the_evaluated_references(sequencer):
    context = sequencer.CreateDefaultContext()
    for t in (0.0, 1.7, 2.0, 3.3):
        context.SetTime(t)
        e = sequencer.evaluate(t)
        for name, value in e.items():
            np.testing.assert_array_equal(sequencer.GetOutputPort(name).Eval(context), value)


def test_touchdown_depth_ends_the_swing_below_the_foothold():
    timing = StepTiming(touchdown_depth=0.003)
    seq = StepSequencer(NAMES, POSES, COM, WEIGHT, STEPS[:1], timing)
    p = seq.planned_steps()[0]
    end = seq.evaluate(p.t_touch - 1e-9)["swing_foot_reference"][18:36]
    assert end[2] == pytest.approx(-0.003, abs=1e-6)
    np.testing.assert_allclose(end[6:9], 0.0, atol=1e-5)


@pytest.mark.parametrize("kwargs, match", [
    ({"steps": [Step("nose", 0.1, 0.0)]}, "unknown foot"),
    ({"steps": [Step("left_foot", np.nan, 0.0)]}, "displacement"),
    ({"timing": StepTiming(swing_duration=0.0)}, "swing_duration"),
    ({"timing": StepTiming(load_transfer_duration=5.0)}, "load_transfer_duration"),
    ({"timing": StepTiming(com_shift_fraction=1.5)}, "com_shift_fraction"),
    ({"robot_weight": -1.0}, "robot_weight"),
    ({"contact_names": ("left_foot",)}, "two contacts"),
    ({"initial_com": [0.0, np.inf, 0.9]}, "initial_com"),
])
def test_bad_plans_are_refused(kwargs, match):
    args = {"contact_names": NAMES, "foot_poses": POSES, "initial_com": COM, "robot_weight": WEIGHT,
            "steps": STEPS, "timing": TIMING}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        StepSequencer(**args)
