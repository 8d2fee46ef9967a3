"""Fig. 4 of the paper from a :class:`BalanceLog`.

Fig. 4 (Herzog et al. 2014): "the recovery of desired CoG position, linear and angular
momentum after a push from the front [...] The change in CoP for each leg is also plotted in
the lower graph. The plot has the same ratio than the feet and the horizontal dashed line
shows the position of the passive joint at the front of the foot."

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

__all__ = ["plot_balance", "PASSIVE_TOE_FROM_TIP_M", "toe_line_in_sole"]

#: The Sarcos foot's passive toe joint sits 0.10 m behind the sole's front tip (Fig. 4).
PASSIVE_TOE_FROM_TIP_M = 0.10

_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
_CONVENTION = "Drake world axes: x forward, y left, z up (paper Fig. 4: X right, Y forward)"


def _shade_pushes(ax, log: BalanceLog, label: bool = False):
    for i, (s, d, _) in enumerate(log.pushes):
        ax.axvspan(s, s + max(d, 1e-4), color="0.8", zorder=0,
                   label="push" if (label and i == 0) else None)


def _plot_com(ax, log: BalanceLog):
    origin = log.com_reference[0]
    for k, (axis, color) in enumerate(zip("xyz", _AXIS_COLORS)):
        ax.plot(log.time, log.com[:, k] - origin[k], color=color, lw=1.4, label=f"{axis}")
        ax.plot(log.time, log.com_reference[:, k] - origin[k], color=color, lw=1.0,
                ls="--", label=f"{axis} desired")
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


def _timeseries(axes, log: BalanceLog):
    _plot_com(axes[0], log)
    _plot_momentum(axes[1], log, angular=False)
    _plot_momentum(axes[2], log, angular=True)
    for i, ax in enumerate(axes):
        _shade_pushes(ax, log, label=(i == 0))
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.axhline(0.0, color="0.3", lw=0.5)
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(log.time[0], log.time[-1])


def toe_line_in_sole(polygon, from_tip: float = PASSIVE_TOE_FROM_TIP_M):
    """Endpoints (2, 2) in the sole frame of the line x = x_tip − from_tip across the
    (convex) support polygon, or None if it misses the polygon."""
    poly = np.asarray(polygon, dtype=float)
    x_line = poly[:, 0].max() - from_tip
    ys = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        if (a[0] - x_line) * (b[0] - x_line) <= 0 and a[0] != b[0]:
            s = (x_line - a[0]) / (b[0] - a[0])
            ys.append(a[1] + s * (b[1] - a[1]))
    if len(ys) < 2:
        return None
    return np.array([[x_line, min(ys)], [x_line, max(ys)]])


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


def _plot_cops(ax, log: BalanceLog):
    for i, name in enumerate(log.contact_names):
        p0, R0 = log.sole_position[name][0], log.sole_rotation[name][0]
        poly = log.support_polygon[name]
        outline = _sole_to_world(np.vstack([poly, poly[:1]]), p0, R0)
        ax.plot(*_to_view(outline), color="k", lw=1.5,
                label="support polygon" if i == 0 else None)
        toe = toe_line_in_sole(poly)
        if toe is not None:
            ax.plot(*_to_view(_sole_to_world(toe, p0, R0)), color="k", lw=1.0, ls="--",
                    label=f"passive toe ({PASSIVE_TOE_FROM_TIP_M:.2f} m behind tip)"
                    if i == 0 else None)
        heel = _sole_to_world([poly[:, 0].min(), poly[:, 1].mean()], p0, R0)
        hx, hy = _to_view(heel)
        ax.annotate(name.replace("_", " "), (hx[0], hy[0]), xytext=(0, 4),
                    textcoords="offset points", ha="center", va="bottom", fontsize=8,
                    color="0.3")
        meas = _cop_trace_world(log.cop_measured[name], log.sole_position[name],
                                log.sole_rotation[name])
        pred = _cop_trace_world(log.cop_predicted[name], log.sole_position[name],
                                log.sole_rotation[name])
        ax.plot(*_to_view(pred), color="tab:orange", lw=1.0, ls="--",
                label="predicted CoP" if i == 0 else None)
        ax.plot(*_to_view(meas), color="tab:blue", lw=1.2,
                label="measured CoP" if i == 0 else None)
        finite = np.all(np.isfinite(meas), axis=1)
        if np.any(finite):
            first = meas[np.argmax(finite)]
            ax.plot(*_to_view(first), "o", color="tab:blue", ms=3,
                    label="start" if i == 0 else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("right  (−$y_W$) [m]")
    ax.set_ylabel("forward  ($x_W$) [m]")
    ax.set_title("(d) centres of pressure in the feet (top view)", fontsize=9, loc="left")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


def plot_balance(log: BalanceLog, output_dir, dpi: int = 130) -> list[Path]:
    """Writes Fig.-4-style PNGs to ``output_dir`` and returns their paths:

    - ``fig4_timeseries.png``: (a) CoG position (solid) and desired (dashed), relative to
      the initial desired CoG; (b) linear and (c) angular momentum about the CoG,
      [h_lin; h_ang] (Eq. 16); push windows shaded grey; shared time axis.
    - ``fig4_cops.png``: (d) top view of both soles at their (initial) world poses:
      support polygon outline, passive-toe line 0.10 m behind the tip (dashed), measured
      (solid) and predicted (dashed) CoP traces; equal aspect ratio.
    - ``fig4.png``: all four panels in the paper's layout.
    """
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8.0, 7.0), layout="constrained")
    _timeseries(axes, log)
    fig.suptitle("Push recovery (cf. Fig. 4)\n" + _CONVENTION, fontsize=9)
    paths.append(out / "fig4_timeseries.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8.0, 4.8), layout="constrained")
    _plot_cops(ax, log)
    fig.suptitle(_CONVENTION, fontsize=8)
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
    fig.suptitle("Push recovery (cf. Fig. 4)\n" + _CONVENTION, fontsize=9)
    paths.append(out / "fig4.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)
    return paths
