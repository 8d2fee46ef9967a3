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
           "recovery_time", "SURVIVAL_CRITERIA", "MIN_TIME_AFTER_PUSH_S"]

#: survived ⇔ all of these hold at every sample (see compute_balance_metrics).
SURVIVAL_CRITERIA = {
    "min_pelvis_height_fraction": 0.7,   # pelvis z ≥ 0.7 × its initial z
    "max_sole_tilt_deg": 30.0,           # angle(sole z axis, world z) ≤ 30°
    "max_com_horizontal_deviation_m": 0.25,  # ‖(com − com_reference)_xy‖ < 0.25 m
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
                            SURVIVAL_CRITERIA["max_com_horizontal_deviation_m"]) -> dict:
    """Metrics of one balance run, JSON-ready (floats or None, never NaN).

    Keys:
      - ``survived`` (bool): at every sample the floating-base (pelvis) height ≥ min_pelvis_height_fraction
        (0.7) × its initial height, no sole tilted more than max_sole_tilt_deg (30°), and the
        horizontal CoM error ‖(com − com_reference)_xy‖ < max_com_horizontal_deviation_m
        (0.25 m).  ``survival_checks`` gives each criterion separately.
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
    checks = {
        "pelvis_height": bool(np.all(log.pelvis_height >= min_pelvis_height_fraction * h0)),
        "sole_tilt": bool(tilt <= max_sole_tilt_deg),
        "com_horizontal_deviation": bool(np.all(err_xy < max_com_horizontal_deviation_m)),
    }
    return {
        "survived": all(checks.values()),
        "survival_checks": checks,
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
