"""Summary metrics of a balance run (Sect. IV-B, Fig. 4) from a :class:`BalanceLog`.

The paper reports qualitatively that after a push "the change in momentum was damped out
quickly and the CoM was tracked", "the CoPs remained inside of the support polygons",
"CoP predictions are approximately correct (within 2cm error)" and "It took approximately
0.4ms to solve the optimization problem at each control cycle".  These metrics put numbers
on each of those statements.
"""

from __future__ import annotations

import math

import numpy as np

from hid_drake.experiments.log import BalanceLog

__all__ = ["signed_distance_to_convex_polygon", "compute_balance_metrics",
           "recovery_time", "settling", "longest_run_at_limit", "update_survival",
           "SURVIVAL_CRITERIA", "SETTLED_CRITERIA", "FAILURE_LIMITS", "MIN_TIME_AFTER_PUSH_S",
           "unsettled_sentence"]

#: survived ⇔ all of these hold at every sample (see compute_balance_metrics).
SURVIVAL_CRITERIA = {
    "min_pelvis_height_fraction": 0.7,   # pelvis z ≥ 0.7 × its initial z
    "max_sole_tilt_deg": 30.0,           # angle(sole z axis, world z) ≤ 30°
    "max_com_horizontal_deviation_m": 0.25,  # ‖(com − com_reference)_xy‖ < 0.25 m
}

#: settled ⇔ after every push (without a push: after the first sample) these hold
#: (see `settling`). Measured on the full chain (hydraulics, Eq. 15 loop, sensors,
#: estimator; 4 s runs, a 0.1 s push at the pelvis at t = 1 s): a robot at rest after a
#: 100 or 210 N push has per-joint torque errors of at most 1.2 N m RMS per 0.1 s (the
#: vertical CoM tracking motion, 6 cm at 0.25 Hz, up to 6.9 N m at a 200 N m hip), joint
#: speeds of at most 0.25 rad/s (the posture task bringing the legs back, slowly) and a
#: vibration of q̇ about its 50 ms means of at most 0.007 rad/s; the knee limit cycle
#: the 210 N push once left (144 Hz) had 85 N m, 1.9 rad/s and 0.96 rad/s.
SETTLED_CRITERIA = {
    "window_s": 1.0,                  # the push's end + this: everything below holds from then on
    "block_s": 0.1,                   # the RMS below are over consecutive blocks this long
    "max_torque_error_rms_fraction": 0.05,  # each joint: RMS(applied − commanded torque) per
                                      # block ≤ this × its effort limit (5-10 N m here)
    "max_joint_speed_rms_radps": 0.5,  # each joint: RMS(q̇) per block (true joint velocity)
    "oscillation_window_s": 1.0,      # the last second before the next push / the record's end:
    "max_torque_error_std_nm": 2.0,   #   each joint: std(applied − commanded torque)
    "max_joint_vibration_radps": 0.05,  # each joint: RMS of q̇ about its 50 ms block means
}

#: Failures that are not falls, each a survival check of its own (the robot stayed up
#: but a person watching would not call it a success): a sole slid or tilted, a joint's
#: torque pinned at its limit (within 1 %) for longer than max_torque_at_limit_s.
FAILURE_LIMITS = {
    "max_sole_slip_m": 0.01,
    "max_sole_tilt_deg": 5.0,
    "max_torque_at_limit_s": 0.2,
    "torque_at_limit_fraction": 0.99,
}

#: A record that ends sooner than this after the last push (or, without a push,
#: after its start) is too short to judge survival: a robot that is going to fall
#: may still be upright then (``survival_judged`` is False).
MIN_TIME_AFTER_PUSH_S = 1.5


def _ccw_convex(polygon) -> np.ndarray:
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise ValueError(f"polygon must be (k >= 3, 2), got {poly.shape}")
    if not np.all(np.isfinite(poly)):
        raise ValueError("polygon vertices must be finite")
    edges = np.roll(poly, -1, axis=0) - poly
    area2 = np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    if abs(area2) < 1e-15:
        raise ValueError("polygon is degenerate (zero area)")
    if area2 < 0:  # clockwise: reverse
        poly = poly[::-1].copy()
        edges = np.roll(poly, -1, axis=0) - poly
    cross = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    if np.any(cross < -1e-12):
        raise ValueError("polygon is not convex")
    return poly


def signed_distance_to_convex_polygon(points, polygon) -> np.ndarray | float:
    """Signed distance [m] of point(s) to the boundary of a convex polygon.

    Positive inside (the distance to the nearest edge: the CoP margin), negative outside
    (minus the Euclidean distance to the polygon), zero on the boundary.  ``polygon`` is
    (k, 2), either orientation; ``points`` is (2,) or (N, 2); NaN points give NaN.
    Raises ValueError for a degenerate or non-convex polygon.
    """
    poly = _ccw_convex(polygon)
    pts = np.asarray(points, dtype=float)
    single = pts.ndim == 1
    pts = np.atleast_2d(pts)
    a = poly                                   # (k, 2) edge starts
    e = np.roll(poly, -1, axis=0) - poly       # (k, 2) edge vectors (CCW)
    length = np.linalg.norm(e, axis=1)
    n_out = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]  # outward normals
    rel = pts[:, None, :] - a[None, :, :]      # (N, k, 2)
    d_line = np.einsum("nkj,kj->nk", rel, n_out)  # > 0 outside edge k's half-plane
    inside = np.all(d_line <= 0, axis=1)
    s = np.clip(np.einsum("nkj,kj->nk", rel, e) / length**2, 0.0, 1.0)
    nearest = a[None] + s[..., None] * e[None]
    d_seg = np.linalg.norm(pts[:, None, :] - nearest, axis=2).min(axis=1)
    out = np.where(inside, -d_line.max(axis=1), -d_seg)
    out[np.any(np.isnan(pts), axis=1)] = np.nan
    return float(out[0]) if single else out


def recovery_time(time, error, tolerance: float, t_start: float) -> float | None:
    """Time after ``t_start`` at which ``error`` enters ``[0, tolerance]`` and stays there
    until the end of the record.

    The crossing is linearly interpolated between the last sample above the tolerance
    and the next one.  Returns 0.0 if the error is within tolerance at every sample from
    t_start on, None if it is still above tolerance at the last sample (never recovered
    within the record).
    """
    time = np.asarray(time, dtype=float)
    error = np.asarray(error, dtype=float)
    mask = time >= t_start
    if not np.any(mask):
        return None
    t, err = time[mask], error[mask]
    bad = ~(err <= tolerance)  # NaN counts as outside
    if not np.any(bad):
        return 0.0
    k = int(np.nonzero(bad)[0][-1])
    if k == len(t) - 1:
        return None
    e0, e1 = err[k], err[k + 1]
    frac = (e0 - tolerance) / (e0 - e1) if np.isfinite(e0) and e0 != e1 else 1.0
    t_cross = t[k] + float(np.clip(frac, 0.0, 1.0)) * (t[k + 1] - t[k])
    return float(t_cross - t_start)


def _block_rms(x: np.ndarray, samples: int) -> np.ndarray:
    """RMS of each column of (T, n) ``x`` over consecutive blocks of ``samples`` rows
    (a last incomplete block dropped): (blocks, n)."""
    blocks = x.shape[0] // samples
    return np.sqrt(np.mean(x[:blocks * samples].reshape(blocks, samples, -1) ** 2, axis=1))


def settling(time, torque_error, joint_velocity, joint_names, pushes, torque_limit,
             criteria=None, check_joint_speed: bool = True) -> dict:
    """The `settled` verdict: after each push the robot is back at rest and stays there.

    ``time`` (T,) [s]; ``torque_error`` (T, n) applied − commanded torque [N m] (zeros
    with ideal actuation); ``joint_velocity`` (T, n) true joint velocities [rad/s] or
    None (then the joint-speed and vibration checks are not made: None); ``pushes``
    [(start, duration, ...)]; ``torque_limit`` (n) [N m] the effort limits;
    ``criteria`` = `SETTLED_CRITERIA` by default.

    For push p (ending at e_p; the next push starting at s_{p+1}, or the record's end),
    judged on [e_p + window_s, s_{p+1}): every block_s block has, per joint,
    RMS(torque error) ≤ max_torque_error_rms_fraction × its effort limit and RMS(q̇) ≤
    max_joint_speed_rms_radps;
    and over the last oscillation_window_s of that interval (no sustained oscillation)
    std(torque error) ≤ max_torque_error_std_nm and the RMS of q̇ about its 50 ms
    block means ≤ max_joint_vibration_radps. Without a push the record from its first
    sample is judged the same way. An interval shorter than one block is not judged
    (``settled`` None). ``check_joint_speed`` False: no joint-speed check (a commanded
    motion, e.g. a moving CoM reference; the vibration check stays).

    Returns {"settled": bool or None (all judged events settled / one not / none
    judged), "events": [{"push_end_s", "judged_from_s", "judged_to_s", "settled",
    "max_torque_error_rms_nm", "max_joint_speed_rms_radps", "torque_error_std_nm",
    "joint_vibration_radps" (each {"value", "joint"}; None where not computed),
    "failed": [names of the failed checks]}], "criteria": criteria}.
    """
    c = dict(SETTLED_CRITERIA if criteria is None else criteria)
    t = np.asarray(time, dtype=float)
    error = np.asarray(torque_error, dtype=float)
    limit = np.broadcast_to(np.asarray(torque_limit, dtype=float), error.shape[1:])
    velocity = None if joint_velocity is None else np.asarray(joint_velocity, dtype=float)
    if error.ndim != 2 or error.shape[0] != t.size:
        raise ValueError(f"settling: torque_error must be (T={t.size}, n), got {error.shape}")
    if velocity is not None and velocity.shape != error.shape:
        raise ValueError(f"settling: joint_velocity must be {error.shape}, got {velocity.shape}")
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if pushes:
        ends = sorted(float(s + d) for s, d, *_ in pushes)
        starts = sorted(float(s) for s, *_ in pushes)
    else:
        ends, starts = [float(t[0])], []
    events = []
    for end in ends:
        later = [s for s in starts if s >= end - 1e-12]
        stop = min(later) if later else float(t[-1]) + 0.5 * dt
        begin = end + c["window_s"]
        mask = (t >= begin - 1e-9) & (t < stop)
        block = max(1, int(round(c["block_s"] / dt))) if dt > 0 else 1
        event = {"push_end_s": end if pushes else None, "judged_from_s": begin,
                 "judged_to_s": float(min(stop, t[-1])), "settled": None,
                 "max_torque_error_rms_nm": None, "max_joint_speed_rms_radps": None,
                 "torque_error_std_nm": None, "joint_vibration_radps": None, "failed": []}
        if dt <= 0 or mask.sum() < block:
            events.append(event)
            continue

        def worst(values):
            k = int(np.argmax(values))
            return {"value": float(values[k]), "joint": str(joint_names[k])}

        checks = {}
        rms = _block_rms(error[mask], block).max(axis=0)
        event["max_torque_error_rms_nm"] = worst(rms)
        checks["torque_error"] = bool(np.all(rms <= c["max_torque_error_rms_fraction"] * limit))
        last = mask & (t >= min(stop, t[-1] + dt) - c["oscillation_window_s"] - 1e-9)
        std = error[last].std(axis=0)
        event["torque_error_std_nm"] = worst(std)
        checks["torque_oscillation"] = std.max() <= c["max_torque_error_std_nm"]
        if velocity is not None:
            speed = _block_rms(velocity[mask], block).max(axis=0)
            event["max_joint_speed_rms_radps"] = worst(speed)
            if check_joint_speed:
                checks["joint_speed"] = speed.max() <= c["max_joint_speed_rms_radps"]
            short = max(1, int(round(0.05 / dt)))
            v = velocity[last]
            blocks = v.shape[0] // short
            if blocks:
                v = v[:blocks * short].reshape(blocks, short, -1)
                vibration = np.sqrt(np.mean((v - v.mean(axis=1, keepdims=True)) ** 2, axis=(0, 1)))
                event["joint_vibration_radps"] = worst(vibration)
                checks["joint_vibration"] = vibration.max() <= c["max_joint_vibration_radps"]
        event["failed"] = [name for name, ok in checks.items() if not ok]
        event["settled"] = not event["failed"]
        events.append(event)
    judged = [e["settled"] for e in events if e["settled"] is not None]
    return {"settled": (all(judged) if judged else None), "events": events, "criteria": c}


def longest_run_at_limit(time, torque, limit, fraction: float = FAILURE_LIMITS["torque_at_limit_fraction"]):
    """The longest time [s] any joint's |torque| stayed ≥ ``fraction`` × its limit, and
    that joint's index (None if never): (seconds, index). Each sample counts for the
    sampling interval it starts."""
    t = np.asarray(time, dtype=float)
    at = np.abs(np.asarray(torque, dtype=float)) >= fraction * np.asarray(limit, dtype=float)
    if t.size < 2 or not np.any(at):
        return 0.0, None
    dt = float(np.median(np.diff(t)))
    best, joint = 0, None
    for j in range(at.shape[1]):
        run = longest = 0
        for flag in at[:, j]:
            run = run + 1 if flag else 0
            longest = max(longest, run)
        if longest > best:
            best, joint = longest, j
    return best * dt, joint


#: The survival checks: the upright ones (a fall), then the others (`update_survival`).
UPRIGHT_CHECKS = ("pelvis_height", "sole_tilt", "com_horizontal_deviation")


def update_survival(summary: dict, **checks) -> dict:
    """Set survival checks (name=bool or None, None = not judged) in
    ``summary["survival_checks"]`` and recompute ``upright`` (the checks of
    `UPRIGHT_CHECKS`), ``survived`` (no check False) and ``failures`` (one sentence per
    failed check, from ``summary["failure_details"]``). Experiments whose soles move on
    purpose (steps, a moving support) replace the sole checks with their own."""
    summary["survival_checks"].update(checks)
    c = summary["survival_checks"]
    summary["upright"] = all(c[name] for name in UPRIGHT_CHECKS)
    summary["survived"] = all(v is not False for v in c.values())
    details = summary.get("failure_details", {})
    summary["failures"] = [details.get(name, name) for name, v in c.items() if v is False]
    return summary


def _f(x):
    """JSON-friendly float: NaN/inf → None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def compute_balance_metrics(log: BalanceLog, recovery_tolerance: float = 0.01,
                            min_pelvis_height_fraction: float =
                            SURVIVAL_CRITERIA["min_pelvis_height_fraction"],
                            max_sole_tilt_deg: float = SURVIVAL_CRITERIA["max_sole_tilt_deg"],
                            max_com_horizontal_deviation_m: float =
                            SURVIVAL_CRITERIA["max_com_horizontal_deviation_m"],
                            joint_velocity=None) -> dict:
    """Metrics of one balance run, JSON-ready (floats or None, never NaN).

    ``joint_velocity`` (T, n) [rad/s]: the true joint velocities at the log's samples
    (actuator order), for the settled verdict's joint-speed and vibration checks
    (None: not made).

    Keys:
      - ``upright`` (bool): at every sample the floating-base (pelvis) height ≥
        min_pelvis_height_fraction (0.7) × its initial height, no sole tilted more than
        max_sole_tilt_deg (30°), and the horizontal CoM error ‖(com − com_reference)_xy‖ <
        max_com_horizontal_deviation_m (0.25 m): the robot did not fall.
      - ``settled`` (bool or None) and ``settling`` (`settling`: per push, the numbers
        against `SETTLED_CRITERIA`): back at rest after every push, no oscillation (with a
        moving CoM reference the joint speeds are not checked: the motion is commanded).
      - ``survived`` (bool): upright, settled (unless not judged), no sole slid more than
        1 cm nor tilted more than 5° (`FAILURE_LIMITS`), no torque pinned at its limit
        for more than 0.2 s (``max_torque_at_limit_s``, ``torque_at_limit_joint``).
        ``survival_checks`` gives each check (None = not judged), ``failures`` one
        sentence per failed check.
      - ``survival_judged`` (bool): the record goes on for at least
        MIN_TIME_AFTER_PUSH_S (1.5 s) after the end of the last push (without a
        push, after its first sample); ``time_after_last_push_s`` is that time.
        When False, ``survived`` only says the robot had not fallen yet.
      - ``max_com_deviation_m``: max_t ‖com − com_reference‖.
      - ``recovery_time_s``: time from the end of the last push until ‖com − com_reference‖
        enters and stays ≤ recovery_tolerance (see :func:`recovery_time`); None if never; with
        no push measured from the first sample (0 if always within).
      - ``min_cop_margin_m``: min over contacts and loaded samples (CoP not NaN) of the
        signed distance of the measured CoP to its support polygon's boundary (negative =
        outside); None if no foot was ever loaded.
      - ``max_sole_slip_m``: max horizontal displacement of any sole origin from its first
        sample.
      - ``max_sole_tilt_deg``: max angle between any sole z axis and world z.
      - ``max_abs_torque_ratio``: max_t,i |τ_i| / limit_i.
      - ``controller_tick_ms``: {median, p99, max} of the controller wall-clock tick times
        (None entries if none were logged).
    Extra keys: ``final_com_error_m``, ``max_cop_prediction_error_m`` /
    ``mean_cop_prediction_error_m`` (‖measured − predicted CoP‖ where both exist; the paper:
    "within 2cm"), ``max_linear_momentum_norm``, ``max_angular_momentum_norm``,
    ``min_pelvis_height_fraction``, ``last_push_end_s``, ``recovery_tolerance_m``.
    """
    if not recovery_tolerance > 0:
        raise ValueError("recovery_tolerance must be > 0")
    t = log.time
    if t.size == 0:
        raise ValueError("compute_balance_metrics: empty log")
    err = np.linalg.norm(log.com - log.com_reference, axis=1)
    err_xy = np.linalg.norm((log.com - log.com_reference)[:, :2], axis=1)

    # pushes
    if log.pushes:
        t_last = max(s + d for s, d, _ in log.pushes)
    else:
        t_last = float(t[0])
    rec = recovery_time(t, err, recovery_tolerance, t_last)

    # CoP margins and prediction error
    margins, pred_err = [], []
    for name in log.contact_names:
        cop = log.cop_measured[name]
        loaded = np.all(np.isfinite(cop), axis=1)
        if np.any(loaded):
            margins.append(np.min(signed_distance_to_convex_polygon(
                cop[loaded], log.support_polygon[name])))
        pred = log.cop_predicted[name]
        both = loaded & np.all(np.isfinite(pred), axis=1)
        if np.any(both):
            pred_err.append(np.linalg.norm(cop[both] - pred[both], axis=1))
    pred_err = np.concatenate(pred_err) if pred_err else np.zeros(0)

    # soles
    slip, tilt = 0.0, 0.0
    for name in log.contact_names:
        p = log.sole_position[name]
        slip = max(slip, float(np.max(np.linalg.norm(p[:, :2] - p[0, :2], axis=1))))
        cos_tilt = np.clip(log.sole_rotation[name][:, 2, 2], -1.0, 1.0)  # (R_WS e_z)·e_z
        tilt = max(tilt, float(np.degrees(np.max(np.arccos(cos_tilt)))))

    # torques
    limit = log.torque_limit
    if np.any(~(limit > 0)):
        raise ValueError("torque_limit entries must be > 0 (use inf for unlimited)")
    torque_ratio = (float(np.max(np.abs(log.joint_torque) / limit))
                    if log.joint_torque.size else 0.0)

    ticks_ms = log.controller_tick_s * 1e3
    if ticks_ms.size:
        tick = {"median": _f(np.median(ticks_ms)), "p99": _f(np.percentile(ticks_ms, 99)),
                "max": _f(np.max(ticks_ms))}
    else:
        tick = {"median": None, "p99": None, "max": None}

    time_after_push = float(t[-1] - t_last)
    h0 = log.pelvis_height[0]
    height_fraction = float(np.min(log.pelvis_height) / h0) if h0 > 0 else float("nan")
    if log.joint_torque.size and log.joint_torque_command is not None:
        torque_error = log.joint_torque - log.joint_torque_command
    else:
        torque_error = np.zeros((t.size, max(1, len(log.joint_names or ()))))
    names = tuple(log.joint_names) if log.joint_names else tuple(
        f"joint_{i}" for i in range(torque_error.shape[1]))
    # a CoM reference that moves (tracking, steps) commands motion: no joint-speed check
    reference_moves = bool(np.max(np.ptp(log.com_reference, axis=0)) > 1e-6)
    settle = settling(t, torque_error, joint_velocity, names, log.pushes,
                      limit if limit.size == torque_error.shape[1] else np.inf,
                      check_joint_speed=not reference_moves)
    at_limit_s, at_limit_joint = (longest_run_at_limit(t, log.joint_torque, limit)
                                  if log.joint_torque.size else (0.0, None))
    limits = FAILURE_LIMITS
    checks = {
        "pelvis_height": bool(np.all(log.pelvis_height >= min_pelvis_height_fraction * h0)),
        "sole_tilt": bool(tilt <= max_sole_tilt_deg),
        "com_horizontal_deviation": bool(np.all(err_xy < max_com_horizontal_deviation_m)),
        "settled": settle["settled"],
        "sole_slip_1cm": bool(slip <= limits["max_sole_slip_m"]),
        "sole_tilt_5deg": bool(tilt <= limits["max_sole_tilt_deg"]),
        "torque_not_pinned": bool(at_limit_s <= limits["max_torque_at_limit_s"]),
    }
    details = {
        "pelvis_height": f"fell: pelvis below {min_pelvis_height_fraction:g} of its initial height",
        "sole_tilt": f"fell: a sole tilted {tilt:.1f} deg > {max_sole_tilt_deg:g} deg",
        "com_horizontal_deviation": f"fell: CoM more than {max_com_horizontal_deviation_m:g} m "
                                    f"from its reference",
        "settled": unsettled_sentence(settle),
        "sole_slip_1cm": f"a sole slid {slip * 1e3:.1f} mm > {limits['max_sole_slip_m'] * 1e3:g} mm",
        "sole_tilt_5deg": f"a sole tilted {tilt:.1f} deg > {limits['max_sole_tilt_deg']:g} deg",
        "torque_not_pinned": (f"torque pinned at its limit for {at_limit_s:.2f} s "
                              f"({names[at_limit_joint] if at_limit_joint is not None else '?'}) "
                              f"> {limits['max_torque_at_limit_s']:g} s"),
    }
    summary = {
        "survived": None,
        "upright": None,
        "survival_checks": checks,
        "failures": [],
        "failure_details": details,
        "settled": settle["settled"],
        "settling": settle,
        "max_torque_at_limit_s": _f(at_limit_s),
        "torque_at_limit_joint": names[at_limit_joint] if at_limit_joint is not None else None,
        "survival_judged": bool(time_after_push >= MIN_TIME_AFTER_PUSH_S - 1e-9),
        "time_after_last_push_s": _f(time_after_push),
        "max_com_deviation_m": _f(np.max(err)),
        "recovery_time_s": _f(rec),
        "min_cop_margin_m": _f(min(margins)) if margins else None,
        "max_sole_slip_m": _f(slip),
        "max_sole_tilt_deg": _f(tilt),
        "max_abs_torque_ratio": _f(torque_ratio),
        "controller_tick_ms": tick,
        "final_com_error_m": _f(err[-1]),
        "max_cop_prediction_error_m": _f(np.max(pred_err)) if pred_err.size else None,
        "mean_cop_prediction_error_m": _f(np.mean(pred_err)) if pred_err.size else None,
        "max_linear_momentum_norm": _f(np.max(np.linalg.norm(log.momentum[:, :3], axis=1))),
        "max_angular_momentum_norm": _f(np.max(np.linalg.norm(log.momentum[:, 3:], axis=1))),
        "min_pelvis_height_fraction": _f(height_fraction),
        "last_push_end_s": _f(t_last) if log.pushes else None,
        "recovery_tolerance_m": float(recovery_tolerance),
    }
    return update_survival(summary)


_SETTLE_LABELS = {
    "torque_error": ("max_torque_error_rms_nm", "torque error RMS {v:.1f} N m ({j}) > {lim:g} "
                     "x its effort limit", "max_torque_error_rms_fraction"),
    "torque_oscillation": ("torque_error_std_nm", "torque error std {v:.1f} N m over the last "
                           "second ({j}) > {lim:g}", "max_torque_error_std_nm"),
    "joint_speed": ("max_joint_speed_rms_radps", "joint speed RMS {v:.2f} rad/s ({j}) > {lim:g}",
                    "max_joint_speed_rms_radps"),
    "joint_vibration": ("joint_vibration_radps", "joint vibration {v:.3f} rad/s ({j}) > {lim:g}",
                        "max_joint_vibration_radps"),
}


def unsettled_sentence(settle: dict, disturbance: str = "push") -> str:
    """The failure sentence of a `settling` result: per unsettled event, after the
    ``disturbance`` ending when, which check failed by how much."""
    unsettled = [e for e in settle["events"] if e["settled"] is False]
    return "not settled: " + "; ".join(
        f"after the {disturbance} ending at {e['push_end_s'] or 0.0:.2f} s, "
        + ", ".join(_settle_failure(e, name) for name in e["failed"]) for e in unsettled)


def _settle_failure(event: dict, name: str) -> str:
    key, text, limit = _SETTLE_LABELS[name]
    value = event[key]
    return text.format(v=value["value"], j=value["joint"], lim=SETTLED_CRITERIA[limit])
