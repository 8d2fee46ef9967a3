"""Balance metrics on synthetic logs whose answers are known by construction; BalanceLog I/O."""

import json
import math

import numpy as np
import pytest

from hid_drake.experiments.log import BalanceLog
from hid_drake.experiments.metrics import (SETTLED_CRITERIA, compute_balance_metrics,
                                           longest_run_at_limit, recovery_time, settling,
                                           signed_distance_to_convex_polygon)

POLY = np.array([[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]])
DT = 1e-3
PUSH_START, PUSH_DURATION = 1.0, 0.1
E0, TAU = 0.05, 0.2  # CoM error at the end of the push, decay time constant


def _rot_x(deg):
    a = math.radians(deg)
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def make_log(pushes=True, pelvis_drop=None, tilt_deg=4.0, com_offset_xy=0.0, slip=0.005,
             torque_error=None):
    t = np.arange(0.0, 3.0 + DT / 2, DT)
    T = t.size
    t_end = PUSH_START + PUSH_DURATION
    e = np.where(t < PUSH_START, 0.0,
                 np.where(t < t_end, E0 * (t - PUSH_START) / PUSH_DURATION,
                          E0 * np.exp(-(t - t_end) / TAU)))
    if not pushes:
        e = np.zeros(T)
    ref = np.tile([0.0, 0.0, 0.75], (T, 1))
    direction = np.array([-0.6, 0.0, 0.8])  # unit vector
    com = ref + e[:, None] * direction + np.array([com_offset_xy, 0.0, 0.0])
    momentum = np.zeros((T, 6))
    momentum[:, 0] = -3.0 * np.gradient(e, t)
    momentum[:, 4] = 0.5 * np.gradient(e, t)

    cop_l = np.zeros((T, 2))
    cop_l[:, 0] = 0.02
    cop_l[1500] = [0.135, 0.0]        # 1 cm beyond the front edge → margin −0.01
    cop_l[1600:1700] = np.nan         # left foot unloaded for a while
    pred_l = cop_l + np.array([0.015, 0.0])
    pred_l[1600:1700] = [5.0, 5.0]    # ignored: not loaded
    cop_r = np.zeros((T, 2))
    cop_r[:, 1] = 0.03                # 0.015 from the left edge
    pred_r = cop_r.copy()

    sole_l = np.tile([0.0, 0.12, 0.0], (T, 1))
    sole_r = np.tile([0.0, -0.12, 0.0], (T, 1))
    sole_r[2000:] += [0.6 * slip, 0.8 * slip, 0.001]  # horizontal slip
    rot_l = np.tile(np.eye(3), (T, 1, 1))
    rot_l[1200:1300] = _rot_x(tilt_deg)
    rot_r = np.tile(np.eye(3), (T, 1, 1))

    pelvis = np.full(T, 0.9)
    if pelvis_drop is not None:
        pelvis[2500:] = pelvis_drop
    limit = np.array([100.0, 50.0, 200.0])
    tau = 0.5 * np.tile(limit, (T, 1)) * np.sin(t)[:, None]
    tau[777, 1] = -0.9 * limit[1]
    ticks = np.arange(1, 101) * 1e-3  # 1..100 ms

    return BalanceLog(
        time=t, com=com, com_reference=ref, momentum=momentum,
        cop_measured={"left_foot": cop_l, "right_foot": cop_r},
        cop_predicted={"left_foot": pred_l, "right_foot": pred_r},
        sole_position={"left_foot": sole_l, "right_foot": sole_r},
        sole_rotation={"left_foot": rot_l, "right_foot": rot_r},
        support_polygon={"left_foot": POLY, "right_foot": POLY},
        pelvis_height=pelvis, joint_torque=tau, torque_limit=limit,
        controller_tick_s=ticks, joint_names=("a", "b", "c"),
        joint_torque_command=tau - (0.0 if torque_error is None else torque_error(t)),
        pushes=[(PUSH_START, PUSH_DURATION, [-80.0, 0.0, 0.0])] if pushes else [])


def test_metrics_known_by_construction():
    m = compute_balance_metrics(make_log(), recovery_tolerance=0.01)
    json.dumps(m)  # JSON-ready
    assert m["survived"] is True and m["upright"] is True and m["settled"] is True
    assert m["failures"] == []
    assert m["max_com_deviation_m"] == pytest.approx(E0, abs=1e-12)
    assert m["recovery_time_s"] == pytest.approx(TAU * math.log(E0 / 0.01), abs=1e-6)
    assert m["min_cop_margin_m"] == pytest.approx(-0.01, abs=1e-12)
    assert m["max_sole_slip_m"] == pytest.approx(0.005, abs=1e-12)
    assert m["max_sole_tilt_deg"] == pytest.approx(4.0, abs=1e-9)
    assert m["max_abs_torque_ratio"] == pytest.approx(0.9, abs=1e-12)
    assert m["controller_tick_ms"]["median"] == pytest.approx(50.5)
    assert m["controller_tick_ms"]["p99"] == pytest.approx(99.01)
    assert m["controller_tick_ms"]["max"] == pytest.approx(100.0)
    assert m["max_cop_prediction_error_m"] == pytest.approx(0.015, abs=1e-12)
    assert m["final_com_error_m"] == pytest.approx(E0 * math.exp(-1.9 / TAU), rel=1e-9)
    assert m["last_push_end_s"] == pytest.approx(1.1)


def test_recovery_time_tolerance_dependence():
    log = make_log()
    for tol in (0.02, 0.005, 0.001):
        m = compute_balance_metrics(log, recovery_tolerance=tol)
        assert m["recovery_time_s"] == pytest.approx(TAU * math.log(E0 / tol), abs=1e-6)
    # tighter than the final error → never recovered within the record
    assert compute_balance_metrics(log, recovery_tolerance=1e-6)["recovery_time_s"] is None


def test_no_push_always_within_gives_zero_recovery():
    m = compute_balance_metrics(make_log(pushes=False))
    assert m["recovery_time_s"] == 0.0
    assert m["max_com_deviation_m"] == 0.0
    assert m["last_push_end_s"] is None


def test_recovery_time_function():
    t = np.linspace(0, 1, 11)
    err = np.array([0.5, 0.5, 0.3, 0.1, 0.0, 0.3, 0.2, 0.05, 0.0, 0.0, 0.0])
    # last sample above 0.1 is t = 0.6 (0.2), next 0.05 → crossing at 0.6 + 0.1 * 2/3
    assert recovery_time(t, err, 0.1, 0.25) == pytest.approx(0.6 + 0.1 * (0.1 / 0.15) - 0.25)
    assert recovery_time(t, np.zeros(11), 0.1, 0.0) == 0.0
    assert recovery_time(t, np.ones(11), 0.1, 0.0) is None


@pytest.mark.parametrize("kwargs, failed, upright", [
    (dict(pelvis_drop=0.5), ["pelvis_height"], False),
    (dict(tilt_deg=40.0), ["sole_tilt", "sole_tilt_5deg"], False),
    (dict(com_offset_xy=0.3), ["com_horizontal_deviation"], False),
    (dict(tilt_deg=6.0), ["sole_tilt_5deg"], True),
    (dict(slip=0.012), ["sole_slip_1cm"], True),
])
def test_survival_criteria(kwargs, failed, upright):
    m = compute_balance_metrics(make_log(**kwargs))
    assert m["survived"] is False and m["upright"] is upright
    assert [k for k, ok in m["survival_checks"].items() if ok is False] == failed
    assert len(m["failures"]) == len(failed)


def limit_cycle(start=1.6, amplitude=60.0, frequency=144.0):
    """The knee limit cycle the 210 N push once left: applied − commanded torque a
    144 Hz sine of 60 N m from t = 1.6 s on (second joint only)."""
    def error(t):
        e = np.zeros((t.size, 3))
        e[:, 1] = np.where(t >= start, amplitude * np.sin(2 * np.pi * frequency * t), 0.0)
        return e
    return error


def test_a_torque_limit_cycle_is_not_settled():
    m = compute_balance_metrics(make_log(torque_error=limit_cycle()))
    assert m["upright"] is True and m["settled"] is False and m["survived"] is False
    event, = m["settling"]["events"]
    assert event["judged_from_s"] == pytest.approx(PUSH_START + PUSH_DURATION + SETTLED_CRITERIA["window_s"])
    # a sine's RMS and std: amplitude / sqrt(2) (whole periods: 144 Hz over 0.1 s blocks)
    assert event["max_torque_error_rms_nm"]["value"] == pytest.approx(60 / math.sqrt(2), rel=0.02)
    assert event["max_torque_error_rms_nm"]["joint"] == "b"
    assert event["torque_error_std_nm"]["value"] == pytest.approx(60 / math.sqrt(2), rel=0.02)
    assert set(event["failed"]) == {"torque_error", "torque_oscillation"}
    assert m["failures"] and m["failures"][0].startswith("not settled")


def test_a_transient_that_dies_within_the_window_is_settled():
    """The same sine, decaying with a 0.1 s time constant from the push's end: below
    5 N m RMS well before the window closes (60 e^-10 at 1.1 + 1.0 s)."""
    def error(t):
        e = np.zeros((t.size, 3))
        after = t >= PUSH_START + PUSH_DURATION
        e[after, 1] = 60.0 * np.exp(-(t[after] - 1.1) / 0.1) * np.sin(2 * np.pi * 144 * t[after])
        return e
    m = compute_balance_metrics(make_log(torque_error=error))
    assert m["settled"] is True and m["survived"] is True


def test_joint_speed_and_vibration_checks():
    t = np.arange(0.0, 3.0 + DT / 2, DT)
    zeros = np.zeros((t.size, 2))
    slow = np.column_stack([np.full(t.size, 0.2), np.zeros(t.size)])   # posture returning
    s = settling(t, zeros, slow, ("a", "b"), [(1.0, 0.1)], [100.0, 100.0])
    assert s["settled"] is True
    assert s["events"][0]["max_joint_speed_rms_radps"]["value"] == pytest.approx(0.2)
    assert s["events"][0]["joint_vibration_radps"]["value"] == pytest.approx(0.0, abs=1e-12)
    vibrating = slow.copy()
    vibrating[:, 1] = 0.5 * np.sin(2 * np.pi * 144 * t)      # 144 Hz: 7.2 periods per 50 ms
    s = settling(t, zeros, vibrating, ("a", "b"), [(1.0, 0.1)], [100.0, 100.0])
    event = s["events"][0]
    assert s["settled"] is False and event["failed"] == ["joint_vibration"]
    # about 50 ms means a non-integer number of periods leaves a small mean: RMS ~ 0.5/sqrt(2)
    assert event["joint_vibration_radps"]["value"] == pytest.approx(0.5 / math.sqrt(2), rel=0.05)
    fast = slow * 4.0                                        # 0.8 rad/s: still moving
    assert settling(t, zeros, fast, ("a", "b"), [(1.0, 0.1)], 100.0)["events"][0]["failed"] == ["joint_speed"]
    # a commanded motion (a moving CoM reference): speed not judged, vibration still is
    assert settling(t, zeros, fast, ("a", "b"), [(1.0, 0.1)], 100.0, check_joint_speed=False)["settled"] is True
    assert settling(t, zeros, vibrating, ("a", "b"), [(1.0, 0.1)], 100.0,
                    check_joint_speed=False)["settled"] is False
    # the torque-error bound scales with the effort limit: 4 N m RMS passes a 100 N m
    # joint (5 N m) and fails a 50 N m one (2.5 N m)
    steady = np.column_stack([np.full(t.size, 4.0), np.zeros(t.size)])
    assert settling(t, steady, None, ("a", "b"), [], [100.0, 100.0])["settled"] is True   # std 0
    assert settling(t, steady, None, ("a", "b"), [], [50.0, 100.0])["events"][0]["failed"] == ["torque_error"]


def test_settled_is_not_judged_on_a_record_that_ends_within_the_window():
    t = np.arange(0.0, 1.9, DT)
    s = settling(t, np.zeros((t.size, 1)), None, ("a",), [(1.0, 0.1)], 10.0)
    assert s["settled"] is None and s["events"][0]["settled"] is None
    with pytest.raises(ValueError, match="torque_error"):
        settling(t, np.zeros((3, 1)), None, ("a",), [(1.0, 0.1)], 10.0)


def test_torque_pinned_at_its_limit():
    t = np.arange(0.0, 2.0, 1e-3)
    limit = np.array([10.0, 20.0])
    torque = np.zeros((t.size, 2))
    torque[500:800, 1] = -20.0            # 0.3 s at the limit
    torque[1000:1150, 0] = 9.95           # 0.15 s within 1 %
    seconds, joint = longest_run_at_limit(t, torque, limit)
    assert seconds == pytest.approx(0.3) and joint == 1
    torque[500:800, 1] = 0.0
    assert longest_run_at_limit(t, torque, limit) == (pytest.approx(0.15), 0)
    log = make_log()
    log.joint_torque[1000:1300, 0] = log.torque_limit[0]
    m = compute_balance_metrics(log)
    assert m["survival_checks"]["torque_not_pinned"] is False and m["survived"] is False
    assert m["max_torque_at_limit_s"] == pytest.approx(0.3) and m["torque_at_limit_joint"] == "a"


def _brute_force_signed_distance(p, poly, n=4000):
    """Dense boundary sampling + half-plane inside test."""
    pts = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        s = np.linspace(0, 1, n)[:, None]
        pts.append(a + s * (b - a))
    d = np.min(np.linalg.norm(np.vstack(pts) - p, axis=1))
    e = np.roll(poly, -1, axis=0) - poly
    cross = e[:, 0] * (p[1] - poly[:, 1]) - e[:, 1] * (p[0] - poly[:, 0])
    return d if np.all(cross >= 0) else -d


def test_signed_distance_against_brute_force():
    rng = np.random.default_rng(0)
    hexagon = np.array([[0.1, 0.0], [0.05, 0.08], [-0.06, 0.07], [-0.12, 0.0],
                        [-0.05, -0.09], [0.06, -0.06]])
    for poly in (POLY, hexagon):
        pts = rng.uniform(-0.25, 0.25, size=(300, 2))
        got = signed_distance_to_convex_polygon(pts, poly)
        want = np.array([_brute_force_signed_distance(p, poly) for p in pts])
        np.testing.assert_allclose(got, want, atol=1e-4)  # sampling resolution ~ 0.25/4000
        # orientation does not matter
        np.testing.assert_allclose(signed_distance_to_convex_polygon(pts, poly[::-1]), got)
    assert signed_distance_to_convex_polygon([0.0, 0.0], POLY) == pytest.approx(0.045)
    assert signed_distance_to_convex_polygon([0.135, 0.0], POLY) == pytest.approx(-0.01)
    assert signed_distance_to_convex_polygon([0.135, 0.055], POLY) == pytest.approx(
        -math.hypot(0.01, 0.01))
    assert math.isnan(signed_distance_to_convex_polygon([np.nan, 0.0], POLY))
    with pytest.raises(ValueError, match="convex"):
        signed_distance_to_convex_polygon([0, 0], [[0, 0], [1, 0], [0.2, 0.2], [0, 1]])
    with pytest.raises(ValueError, match="degenerate"):
        signed_distance_to_convex_polygon([0, 0], [[0, 0], [1, 0], [2, 0]])


def test_log_roundtrip_and_validation(tmp_path):
    log = make_log()
    path = log.save_npz(tmp_path / "run" / "log.npz")
    back = BalanceLog.load_npz(path)
    assert back.contact_names == ("left_foot", "right_foot")
    np.testing.assert_array_equal(back.com, log.com)
    np.testing.assert_array_equal(back.cop_measured["left_foot"], log.cop_measured["left_foot"])
    np.testing.assert_array_equal(back.sole_rotation["right_foot"],
                                  log.sole_rotation["right_foot"])
    assert len(back.pushes) == 1 and back.pushes[0][0] == PUSH_START
    np.testing.assert_array_equal(back.pushes[0][2], [-80.0, 0.0, 0.0])
    assert compute_balance_metrics(back) == compute_balance_metrics(log)
    from hid_drake.systems.push_disturbance import Push
    log.pushes = [Push(PUSH_START, PUSH_DURATION, [-80.0, 0.0, 0.0])]
    log.__post_init__()
    assert compute_balance_metrics(log) == compute_balance_metrics(back)
    with pytest.raises(ValueError, match="com"):
        BalanceLog(time=log.time, com=log.com[:-1], com_reference=log.com_reference,
                   momentum=log.momentum, cop_measured=log.cop_measured,
                   cop_predicted=log.cop_predicted, sole_position=log.sole_position,
                   sole_rotation=log.sole_rotation, support_polygon=log.support_polygon,
                   pelvis_height=log.pelvis_height, joint_torque=log.joint_torque,
                   torque_limit=log.torque_limit)


def test_survival_judged_needs_1_5_s_after_the_last_push():
    """make_log's record ends at 3.0 s; its push ends at 1.1 s: 1.9 s after it."""
    m = compute_balance_metrics(make_log())
    assert m["survival_judged"] is True
    assert m["time_after_last_push_s"] == pytest.approx(3.0 - (PUSH_START + PUSH_DURATION))
    log = make_log()
    log.pushes = [(2.0, 0.1, np.array([-80.0, 0.0, 0.0]))]   # ends 0.9 s before the record
    m = compute_balance_metrics(log)
    assert m["survival_judged"] is False
    assert m["time_after_last_push_s"] == pytest.approx(0.9)
