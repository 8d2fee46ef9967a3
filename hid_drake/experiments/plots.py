"""Fig. 4 of the paper from a :class:`BalanceLog`.

Fig. 4 (Herzog et al. 2014): "the recovery of desired CoG position, linear and angular
momentum after a push from the front [...] The change in CoP for each leg is also plotted in
the lower graph. The plot has the same ratio than the feet [...]". (The paper's dashed line
at the Sarcos foot's passive toe joint is not drawn: nothing here is specific to one robot.)

Axis conventions: the time-series panels use Drake's world axes (x forward, y left, z up).
The paper's figure uses X right, Y forward, Z up; the top view of the feet (d) is drawn the
paper's way round, forward up and the robot's right to the right, i.e. horizontal axis
−y_W, vertical axis x_W.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hid_drake.experiments.log import BalanceLog  # noqa: E402

__all__ = ["plot_balance", "plot_station", "plot_estimator_error", "fig2_joints", "push_description",
           "balance_title", "fall_time", "cop_view_limits", "off_sole_mask", "legend_outside",
           "log_bars_with_floor"]

#: Margin of the CoP view around the feet (m).
COP_VIEW_MARGIN_M = 0.03

_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
_CONVENTION = "Drake world axes: x forward, y left, z up (paper Fig. 4: X right, Y forward)"


def _shade_pushes(ax, log: BalanceLog, label: bool = False):
    for i, (s, d, _) in enumerate(log.pushes):
        ax.axvspan(s, s + max(d, 1e-4), color="0.8", zorder=0,
                   label="push" if (label and i == 0) else None)


def _direction_name(deg: float) -> str:
    names = {0: "forward", 90: "to the left", 180: "backward", 270: "to the right"}
    key = int(round(deg)) % 360
    return names.get(key, f"at {deg:.0f} deg")


def push_description(log: BalanceLog) -> str:
    """The pushes in words: size, direction (0 = forward +x, 90 = left +y), time."""
    if not log.pushes:
        return "no push"
    parts = []
    for start, duration, force in log.pushes:
        size = float(np.linalg.norm(force[:2]))
        deg = float(np.degrees(np.arctan2(force[1], force[0]))) % 360.0
        parts.append(f"{size:.0f} N {_direction_name(deg)} ({deg:.0f} deg) at "
                     f"t = {start:.2f} s for {duration:.2f} s")
    return "push: " + "; ".join(parts)


#: The survival check of `hid_drake.experiments.metrics`: the robot has fallen once its
#: pelvis is below this fraction of its initial height.
FALLEN_PELVIS_HEIGHT_FRACTION = 0.7


def fall_time(log: BalanceLog) -> float | None:
    """The first time the pelvis is below `FALLEN_PELVIS_HEIGHT_FRACTION` of its initial
    height (the robot fell), or None if it never is."""
    height = np.asarray(log.pelvis_height, dtype=float)
    if height.size == 0:
        return None
    fallen = height < FALLEN_PELVIS_HEIGHT_FRACTION * height[0]
    return float(log.time[np.argmax(fallen)]) if np.any(fallen) else None


def balance_title(log: BalanceLog) -> str:
    """The figure title of a balance run, from its own record: "Push recovery" only with
    a push, "the robot fell at t = ..." only when it fell (`fall_time`)."""
    title = (f"Push recovery (cf. Fig. 4), {push_description(log)}" if log.pushes else
             "Balance (cf. Fig. 4), no push")
    fell = fall_time(log)
    if fell is not None:
        title += f"; the robot fell at t = {fell:.2f} s (pelvis below 70 % of its height)"
    return title


def legend_outside(ax, **kwargs):
    """The legend to the right of ``ax``, outside the data."""
    return ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0,
                     **kwargs)


def log_bars_with_floor(ax, x, values, width, floor: float = 1e-12, **bar_kwargs):
    """Bars of ``values`` on a log axis; values below ``floor`` (0 included, which a log
    axis cannot show) are drawn at ``floor``, hatched, and labelled "< floor" so that a
    bar at the floor is not read as a value. Returns how many were floored."""
    values = np.asarray(values, dtype=float)
    floored = ~(values >= floor)       # also NaN
    heights = np.where(floored, floor, values)
    bars = ax.bar(x, heights, width, **bar_kwargs)
    for bar, low, value in zip(bars, floored, values):
        if low:
            bar.set_hatch("//")
            bar.set_alpha(0.45)
            ax.annotate("n/a" if np.isnan(value) else f"< {floor:.0e}",
                        (bar.get_x() + bar.get_width() / 2, floor), xytext=(0, 2),
                        textcoords="offset points", ha="center", va="bottom", fontsize=6,
                        rotation=90)
    return int(np.sum(floored))


def _plot_com(ax, log: BalanceLog):
    origin = log.com_reference[0]
    for k, (axis, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(log.time, log.com[:, k] - origin[k], color=color, lw=1.2, label=f"{axis}",
                zorder=2)
    for k, (axis, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        # on top of the measured lines, dashed and thicker, so that they stay visible
        ax.plot(log.time, log.com_reference[:, k] - origin[k], color=color, lw=2.0,
                ls=(0, (5, 3)), alpha=0.8, label=f"{axis} desired", zorder=3)
    ax.set_ylabel("CoG − desired$_0$ [m]")
    ax.set_title(f"(a) CoG position relative to the initial desired CoG "
                 f"({origin[0]:.3f}, {origin[1]:.3f}, {origin[2]:.3f}) m", fontsize=9,
                 loc="left")


def _plot_momentum(ax, log: BalanceLog, angular: bool):
    offset = 3 if angular else 0
    for k, (axis, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(log.time, log.momentum[:, offset + k], color=color, lw=1.2, label=axis)
    if angular:
        ax.set_ylabel("$h_{ang}$ [kg m$^2$/s]")
        ax.set_title("(c) angular momentum about the CoG", fontsize=9, loc="left")
    else:
        ax.set_ylabel("$h_{lin}$ [kg m/s]")
        ax.set_title("(b) linear momentum", fontsize=9, loc="left")


def _series_limits(values) -> tuple[float, float]:
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return -1.0, 1.0
    lo, hi = float(finite.min()), float(finite.max())
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-3) * 0.5
    return lo - pad, hi + pad


def _timeseries(axes, log: BalanceLog):
    _plot_com(axes[0], log)
    _plot_momentum(axes[1], log, angular=False)
    _plot_momentum(axes[2], log, angular=True)
    origin = log.com_reference[0]
    limits = [_series_limits(np.concatenate([(log.com - origin).ravel(),
                                             (log.com_reference - origin).ravel()])),
              _series_limits(log.momentum[:, :3]), _series_limits(log.momentum[:, 3:])]
    for i, ax in enumerate(axes):
        _shade_pushes(ax, log, label=(i == 0))
        ax.grid(True, lw=0.4, alpha=0.6)
        if i > 0:
            ax.axhline(0.0, color="0.3", lw=0.5, zorder=1)
        ax.set_ylim(*limits[i])   # the same range in every figure that shows this panel
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(log.time[0], log.time[-1])


def _to_view(p_W):
    """World xy → top-view plot coords (horizontal = −y (right), vertical = x (forward))."""
    p_W = np.atleast_2d(p_W)
    return -p_W[:, 1], p_W[:, 0]


def _sole_to_world(points_S, p_WS, R_WS):
    pts = np.atleast_2d(points_S)
    pts3 = np.column_stack([pts, np.zeros(len(pts))])
    return pts3 @ R_WS.T + p_WS


def _cop_trace_world(cop_S, p_WS, R_WS):
    """(T, 3) world CoP from a (T, 2) sole-frame trace and the (T,) sole poses."""
    cop3 = np.column_stack([cop_S, np.zeros(len(cop_S))])
    return np.einsum("tij,tj->ti", R_WS, cop3) + p_WS


#: A foot is "in place" while its sole origin is within this distance (m) and tilt (deg)
#: of its first pose; CoP traces are drawn only then (after a fall they mean little).
IN_PLACE_DISTANCE_M, IN_PLACE_TILT_DEG = 0.01, 3.0


def foot_in_place(log: BalanceLog, name: str) -> np.ndarray:
    """(T,) True while contact ``name``'s sole is near its first pose."""
    p, R = log.sole_position[name], log.sole_rotation[name]
    moved = np.linalg.norm(p - p[0], axis=1)
    tilt = np.degrees(np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0)))
    return (moved < IN_PLACE_DISTANCE_M) & (tilt < IN_PLACE_TILT_DEG)


def off_sole_mask(log: BalanceLog, name: str) -> np.ndarray:
    """(T,) True where contact ``name`` is loaded and its measured CoP lies outside its
    support polygon (more than 0.1 mm: a point contact reports mid-penetration points)."""
    from hid_drake.experiments.metrics import signed_distance_to_convex_polygon
    cop = log.cop_measured[name]
    loaded = np.all(np.isfinite(cop), axis=1)
    mask = np.zeros(len(cop), dtype=bool)
    if np.any(loaded):
        mask[loaded] = signed_distance_to_convex_polygon(cop[loaded], log.support_polygon[name]) < -1e-4
    return mask


def cop_view_limits(log: BalanceLog) -> tuple[tuple[float, float], tuple[float, float]]:
    """((h_min, h_max), (v_min, v_max)) of the top view: the feet at their initial
    poses plus `COP_VIEW_MARGIN_M`, widened to equal scales (the plot has the
    ratio of the feet). CoP excursions beyond it are clipped (and marked)."""
    h, v = [], []
    for name in log.contact_names:
        outline = _sole_to_world(log.support_polygon[name], log.sole_position[name][0],
                                 log.sole_rotation[name][0])
        hh, vv = _to_view(outline)
        h.extend(hh)
        v.extend(vv)
    m = COP_VIEW_MARGIN_M
    return (min(h) - m, max(h) + m), (min(v) - m, max(v) + m)


def _plot_cops(ax, log: BalanceLog):
    off_labelled = False
    left_place = []
    for i, name in enumerate(log.contact_names):
        p0, R0 = log.sole_position[name][0], log.sole_rotation[name][0]
        poly = log.support_polygon[name]
        outline = _sole_to_world(np.vstack([poly, poly[:1]]), p0, R0)
        ax.plot(*_to_view(outline), color="k", lw=1.5, zorder=2,
                label="support polygon" if i == 0 else None)
        heel = _sole_to_world([poly[:, 0].min(), poly[:, 1].mean()], p0, R0)
        hx, hy = _to_view(heel)
        ax.annotate(name.replace("_", " "), (hx[0], hy[0]), xytext=(0, 4),
                    textcoords="offset points", ha="center", va="bottom", fontsize=8,
                    color="0.3")
        meas = _cop_trace_world(log.cop_measured[name], log.sole_position[name],
                                log.sole_rotation[name])
        pred = _cop_trace_world(log.cop_predicted[name], log.sole_position[name],
                                log.sole_rotation[name])
        in_place = foot_in_place(log, name)
        if not np.all(in_place):
            left_place.append(float(log.time[np.argmin(in_place)]))
        meas[~in_place] = np.nan
        pred[~in_place] = np.nan
        ax.plot(*_to_view(meas), color="tab:blue", lw=1.2, zorder=3,
                label="measured CoP" if i == 0 else None)
        # predicted on top of measured, dashed: both stay visible where they agree
        ax.plot(*_to_view(pred), color="tab:orange", lw=1.5, ls=(0, (4, 2)), zorder=4,
                label="predicted CoP" if i == 0 else None)
        off = off_sole_mask(log, name) & in_place
        if np.any(off):
            ax.plot(*_to_view(meas[off]), "x", color="tab:red", ms=4, zorder=5,
                    label=None if off_labelled else "measured CoP off the sole")
            off_labelled = True
        finite = np.all(np.isfinite(meas), axis=1)
        if np.any(finite):
            first = meas[np.argmax(finite)]
            ax.plot(*_to_view(first), "o", color="tab:blue", ms=3, zorder=6,
                    label="start" if i == 0 else None)
    (h0, h1), (v0, v1) = cop_view_limits(log)
    ax.set_xlim(h0, h1)
    ax.set_ylim(v0, v1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("right  (−$y_W$) [m]")
    ax.set_ylabel("forward  ($x_W$) [m]")
    title = "(d) centres of pressure in the feet (top view, clipped to the feet)"
    if off_labelled:
        title += "; the CoP left a sole"
    if left_place:
        title += (f"\ntraces end at t = {min(left_place):.2f} s, when a foot moved > "
                  f"{1e3 * IN_PLACE_DISTANCE_M:.0f} mm or tilted > {IN_PLACE_TILT_DEG:.0f} deg\n"
                  f"from its first pose in the world")
        fell = fall_time(log)
        title += (f" (the robot fell at t = {fell:.2f} s)" if fell is not None else
                  " (no fall: the pelvis stayed above 70 % of its height)")
    ax.set_title(title, fontsize=9, loc="left")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


def plot_balance(log: BalanceLog, output_dir, dpi: int = 130) -> list[Path]:
    """Writes Fig.-4-style PNGs to ``output_dir`` and returns their paths:

    - ``fig4_timeseries.png``: (a) CoG position (solid) and desired (dashed), relative to
      the initial desired CoG; (b) linear and (c) angular momentum about the CoG,
      [h_lin; h_ang] (Eq. 16); push windows shaded grey; shared time axis.
    - ``fig4_cops.png``: (d) top view of both soles at their (initial) world poses:
      support polygon outline, measured (solid) and predicted (dashed, on top) CoP
      traces, measured CoPs outside the sole marked with red crosses; equal aspect
      ratio, clipped to the feet (`cop_view_limits`).

    Every title names the push (`push_description`) and says "fell" only when the
    record shows a fall (`balance_title`); a panel has the same axis ranges in every
    figure that shows it.
    - ``fig4.png``: all four panels in the paper's layout.
    """
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    title = balance_title(log)

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8.0, 7.0), layout="constrained")
    _timeseries(axes, log)
    fig.suptitle(title + "\n" + _CONVENTION, fontsize=9)
    paths.append(out / "fig4_timeseries.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8.0, 4.8), layout="constrained")
    _plot_cops(ax, log)
    fig.suptitle(title + "\n" + _CONVENTION, fontsize=8)
    paths.append(out / "fig4_cops.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    fig = plt.figure(figsize=(8.0, 11.0), layout="constrained")
    grid = fig.add_gridspec(4, 1, height_ratios=[1, 1, 1, 1.6])
    ax0 = fig.add_subplot(grid[0])
    axes = [ax0, fig.add_subplot(grid[1], sharex=ax0), fig.add_subplot(grid[2], sharex=ax0)]
    _timeseries(axes, log)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    _plot_cops(fig.add_subplot(grid[3]), log)
    fig.suptitle(title + "\n" + _CONVENTION, fontsize=9)
    paths.append(out / "fig4.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)
    return paths


def fig2_joints(joint_names) -> tuple[str, ...]:
    """The joints of Fig. 2 (left hip flexion, knee, ankle flexion and adduction) when the
    robot has them, else the first joint whose name contains "hip", "knee", "ankle"."""
    from hid_drake.experiments.torque_tracking import FIG2_JOINTS
    names = list(joint_names)
    if all(j in names for j in FIG2_JOINTS):
        return FIG2_JOINTS
    picked = []
    for word in ("hip", "knee", "ankle"):
        match = next((j for j in names if word in j and j not in picked), None)
        if match is not None:
            picked.append(match)
    return tuple(picked) or tuple(names[:3])


def plot_estimator_error(log: BalanceLog, path=None):
    """The state estimator's floating-base errors against the truth: (a) base velocity
    error v_est − v_true per world axis and its norm [m/s], (b) orientation error, the
    angle of R_est R_trueᵀ [deg]; pushes shaded. Returns the figure (saved to ``path``)."""
    if log.base_velocity_true is None:
        raise ValueError("plot_estimator_error: the log has no estimator data")
    error = log.base_velocity_estimated - log.base_velocity_true
    norm = np.linalg.norm(error, axis=1)
    rmse = float(np.sqrt(np.mean(norm ** 2)))
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8.0, 5.4), layout="constrained")
    ax = axes[0]
    _shade_pushes(ax, log, label=True)
    for k, (axis, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(log.time, error[:, k], color=color, lw=0.9, label=f"{axis}")
    ax.plot(log.time, norm, color="k", lw=1.1, label="norm")
    ax.set_ylabel("base velocity error [m/s]")
    ax.set_title(f"(a) base velocity, estimated − true (RMS of the norm {1e3 * rmse:.1f} mm/s)",
                 fontsize=9, loc="left")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    ax = axes[1]
    _shade_pushes(ax, log)
    ax.plot(log.time, np.degrees(log.base_orientation_error), color="tab:purple", lw=1.0)
    ax.set_ylabel("orientation error [deg]")
    ax.set_xlabel("time [s]")
    ax.set_title("(b) base orientation, angle of R_est R_true^T", fontsize=9, loc="left")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.set_xlim(log.time[0], log.time[-1])
    fig.suptitle(f"State estimator error, {push_description(log)}\n{_CONVENTION}", fontsize=9)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=130)
    return fig


def plot_station(log: BalanceLog, output_dir, torque_tracking: bool = True, dpi: int = 130) -> list[Path]:
    """The figures of the simulated robot's chain, written to ``output_dir``:

    - ``fig2_torque_tracking.png`` (when ``torque_tracking`` and the log has the
      commanded torques): desired (the controller's command, blue) and actual (the
      actuators' torque, green) torque of a hip, the knee and an ankle (`fig2_joints`),
      as Fig. 2 of the paper;
    - ``estimator_error.png`` (when the log has estimator data): `plot_estimator_error`.
    """
    from hid_drake.experiments.torque_tracking import plot_torque_tracking
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    if torque_tracking and log.joint_torque_command is not None and log.joint_names:
        fig = plot_torque_tracking(log.time, log.joint_torque_command.T, log.joint_torque.T,
                                   log.joint_names, joints=fig2_joints(log.joint_names),
                                   title=f"Torque tracking (cf. Fig. 2), {push_description(log)}")
        paths.append(out / "fig2_torque_tracking.png")
        fig.savefig(paths[-1], dpi=dpi)
        plt.close(fig)
    if log.base_velocity_true is not None:
        fig = plot_estimator_error(log)
        paths.append(out / "estimator_error.png")
        fig.savefig(paths[-1], dpi=dpi)
        plt.close(fig)
    return paths
