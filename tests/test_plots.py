"""Fig. 4 plots: the PNGs exist and are non-trivial; titles, view limits and off-sole marks."""

import numpy as np

from hid_drake.experiments.log import BalanceLog
from hid_drake.experiments.plots import (cop_view_limits, foot_in_place, off_sole_mask,
                                         plot_balance, push_description)

POLY = np.array([[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]])
MASS = 51.0


def push_response_log():
    """A push from the front (force −x) at t = 1 s: the CoM is knocked backwards and
    returns as a damped oscillation; the CoPs move back in both feet."""
    t = np.arange(0.0, 3.0, 1e-3)
    T = t.size
    s = np.clip(t - 1.0, 0.0, None)
    dx = -0.03 * np.exp(-4.0 * s) * np.sin(9.0 * s)
    ref = np.tile([-0.001, 0.0, 0.748], (T, 1))
    com = ref.copy()
    com[:, 0] += dx
    com[:, 2] += 0.2 * dx**2 / 0.03
    com[:, 1] += 0.1 * dx
    h = np.zeros((T, 6))
    h[:, :3] = MASS * np.gradient(com, t, axis=0)
    h[:, 4] = -2.0 * np.gradient(dx, t)
    cops, preds, pos, rot = {}, {}, {}, {}
    for name, y in (("left_foot", 0.11), ("right_foot", -0.11)):
        cop = np.column_stack([4.0 * dx - 0.002, np.full(T, 0.004 * np.sign(y))])
        cop[(t > 1.05) & (t < 1.08)] = np.nan if name == "right_foot" else cop[(t > 1.05) & (t < 1.08)]
        cops[name] = cop
        preds[name] = cop + np.array([0.008, -0.003])
        pos[name] = np.tile([0.0, y, 0.0], (T, 1))
        rot[name] = np.tile(np.eye(3), (T, 1, 1))
    return BalanceLog(time=t, com=com, com_reference=ref, momentum=h,
                      cop_measured=cops, cop_predicted=preds, sole_position=pos,
                      sole_rotation=rot,
                      support_polygon={"left_foot": POLY, "right_foot": POLY},
                      pelvis_height=np.full(T, 0.9), joint_torque=np.zeros((T, 14)),
                      torque_limit=np.full(14, 100.0),
                      pushes=[(1.0, 0.1, [-150.0, 0.0, 0.0])])


def test_plot_balance_writes_pngs(tmp_path):
    paths = plot_balance(push_response_log(), tmp_path / "plots")
    assert [p.name for p in paths] == ["fig4_timeseries.png", "fig4_cops.png", "fig4.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert len(data) > 20_000, (p, len(data))  # drawn content, not a blank canvas


def test_plot_without_pushes_and_unloaded_foot(tmp_path):
    log = push_response_log()
    log.pushes = []
    log.cop_measured["right_foot"][:] = np.nan  # never loaded: no trace, no crash
    paths = plot_balance(log, tmp_path)
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_push_description_names_size_direction_and_time():
    log = push_response_log()
    assert push_description(log) == "push: 150 N backward (180 deg) at t = 1.00 s for 0.10 s"
    log.pushes = [(0.5, 3.0, [0.0, 30.0, 0.0])]
    assert push_description(log) == "push: 30 N to the left (90 deg) at t = 0.50 s for 3.00 s"
    log.pushes = []
    assert push_description(log) == "no push"


def test_cop_view_is_the_feet_plus_margin():
    """Top view: horizontal −y_W, vertical x_W; feet at y = ±0.11, 0.25 x 0.09 soles."""
    (h0, h1), (v0, v1) = cop_view_limits(push_response_log())
    np.testing.assert_allclose([h0, h1], [-0.11 - 0.045 - 0.03, 0.11 + 0.045 + 0.03])
    np.testing.assert_allclose([v0, v1], [-0.125 - 0.03, 0.125 + 0.03])


def test_off_sole_and_in_place_masks():
    log = push_response_log()
    cop = log.cop_measured["left_foot"]
    cop[:] = [0.0, 0.0]
    cop[10] = [0.2, 0.0]          # 7.5 cm in front of the toe
    cop[11] = [0.12505, 0.0]      # within 0.1 mm of the edge: a point contact's noise
    cop[12] = np.nan              # unloaded
    off = off_sole_mask(log, "left_foot")
    assert np.flatnonzero(off).tolist() == [10]
    log.sole_position["right_foot"][2000:] += [0.0, 0.0, 0.05]   # the foot lifts 5 cm
    in_place = foot_in_place(log, "right_foot")
    assert in_place[:2000].all() and not in_place[2000:].any()


def test_plot_of_a_fall(tmp_path):
    log = push_response_log()
    log.sole_position["right_foot"][2000:] += [0.0, 0.0, 0.05]
    log.cop_measured["left_foot"][1500:1600] = [0.3, 0.0]        # far off the sole: clipped
    paths = plot_balance(log, tmp_path)
    assert all(p.stat().st_size > 10_000 for p in paths)


def _cops_title(log):
    import matplotlib.pyplot as plt
    from hid_drake.experiments.plots import _plot_cops
    fig, ax = plt.subplots()
    _plot_cops(ax, log)
    title = ax.get_title(loc="left")
    plt.close(fig)
    return title


def test_titles_say_fall_and_push_only_when_the_record_shows_them():
    from hid_drake.experiments.plots import balance_title, fall_time
    log = push_response_log()
    assert balance_title(log) == ("Push recovery (cf. Fig. 4), push: 150 N backward (180 deg) "
                                  "at t = 1.00 s for 0.10 s")
    log.pushes = []
    assert balance_title(log) == "Balance (cf. Fig. 4), no push"
    # a foot that moves with its support (a balance board): traces end, no fall claimed
    log.sole_position["right_foot"][1060:] += [0.0, 0.0, 0.02]
    title = _cops_title(log)
    assert "traces end at t = 1.06 s" in title
    assert "fell" not in title and fall_time(log) is None
    assert "(no fall: the pelvis stayed above 70 % of its height)" in title
    # the pelvis drops below 70 % of its height at t = 2.5 s: a fall, said so
    log.pelvis_height[2500:] = 0.5
    assert fall_time(log) == 2.5
    assert "the robot fell at t = 2.50 s" in balance_title(log)
    assert "(the robot fell at t = 2.50 s)" in _cops_title(log)


def test_log_bars_at_the_floor_are_marked():
    import matplotlib.pyplot as plt
    from hid_drake.experiments.plots import log_bars_with_floor
    fig, ax = plt.subplots()
    ax.set_yscale("log")
    n = log_bars_with_floor(ax, [0, 1, 2, 3], [0.0, 4e-13, 3e-5, np.nan], 0.4, floor=1e-12)
    assert n == 3
    bars = ax.patches
    assert [b.get_height() for b in bars] == [1e-12, 1e-12, 3e-5, 1e-12]
    assert [b.get_hatch() for b in bars] == ["//", "//", None, "//"]
    labels = sorted(t.get_text() for t in ax.texts)
    assert labels == ["< 1e-12", "< 1e-12", "n/a"]
    plt.close(fig)


def test_lengths_in_figures_have_units_and_two_significant_digits():
    from hid_drake.experiments.outputs import format_length, format_reduction
    assert format_length(5.04e-5) == "50 µm" and format_length(0.0058) == "5.8 mm"
    assert format_reduction(0.4) == "40 % less" and format_reduction(-0.08) == "8 % more"


def test_scene_figure_of_a_support_that_does_not_move_has_no_empty_legend(tmp_path):
    """fig5 of the block (a support that does not move): no "No artists with labels"
    warning from an empty legend."""
    import warnings

    from hid_drake.experiments.scene_balance import run_scene, write_scene_outputs
    run = run_scene("block", duration=0.05, meshcat=None)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        write_scene_outputs(run, tmp_path)
    assert (tmp_path / "fig5.png").stat().st_size > 10_000
