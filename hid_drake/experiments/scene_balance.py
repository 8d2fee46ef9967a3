"""Balance on the scenes of Sect. IV-B: one foot on a block, a rolling platform, a
balance board in the lateral and in the sagittal plane (Fig. 5).

The scenes themselves are ``diagrams/scenes.py`` and ``models/scenes/*.sdf``.
`run_scene` runs the balance experiment on one (the Table II hierarchy by
default, no push); `scene_metrics` adds what "the feet remained flat" and
"stationary feet" mean on a moving support: each sole's displacement and tilt
relative to the body it stands on (from the scene's logged state, ``true_scene_state``),
besides the CoP margins and the CoM error of `compute_balance_metrics`.
`plot_scene` draws Fig. 5: CoG, linear and angular momentum, the support's
motion (board angle, platform position and yaw) with the moving intervals shaded,
and the measured and predicted CoPs in each sole.

Paper (Sect. IV-B): on the balance board (slope from -9.5 to 9.5 deg) "the feet
remained flat on the ground ... the CoPs were moving in a wider range, but still
remained in the interior of the foot soles with a margin"; on the rolling
platform "the CoM was moving away from its desired position initially, the
momentum change was damped out and the robot kept standing ... The stationary
feet indicated that forces were applied that were consistent with our CoP
boundaries"; one foot on a block: the robot balanced with non-coplanar feet.

The loop: the full chain by default (hydraulics, realistic sensors, the
leg-kinematics estimator, which assumes stationary feet, also on a support that
moves); ``ideal_loop=True`` runs `IDEAL_LOOP` (ideal torques, the true robot state,
ideal sensors: the controller alone on moving and non-coplanar supports).

The soles move with the support by design, so the summary's sole checks
(``sole_slip_1cm``, ``sole_tilt_5deg``) are those on the support (`scene_metrics`)
rather than in the world.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hid_drake.diagrams.scenes import moving_intervals, scene_motion, \
    support_poses
from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    DisturbancesScenario,
    EnvironmentScenario,
    ExperimentScenario,
    Scenario,
)
from hid_drake.experiments.balance import BalanceRun, run_balance
from hid_drake.experiments.outputs import save_figure

__all__ = ["SCENE_NAMES", "default_scene_duration", "scene_scenario", "run_scene",
           "scene_metrics", "plot_scene", "write_scene_outputs", "FEET_STATIONARY_M"]

SCENE_NAMES = ("block", "rolling_platform", "balance_board_lateral", "balance_board_sagittal")

#: A sole that moves less than this on its support [m] counts as stationary.
FEET_STATIONARY_M = 1e-3

PAPER_NOTES = {
    "block": "stood with one foot on a block (non-coplanar feet)",
    "rolling_platform": "kept standing, feet stationary, CoM tracking recovered",
    "balance_board_lateral": "slope -9.5..9.5 deg: feet flat, CoPs inside the soles with a "
                             "margin, predicted and measured contact forces differed",
    "balance_board_sagittal": "slope -9.5..9.5 deg: balanced",
}


def default_scene_duration(name: str) -> float:
    """The scene's motion plus 1 s to settle (3 s for a static scene) [s]."""
    motion = scene_motion(name)
    return 3.0 if motion is None else float(motion.times[-1]) + 1.0


def scene_scenario(name: str, duration: float | None = None, ideal_loop: bool = False,
                   meshcat: bool = False, **sections) -> Scenario:
    """A `Scenario` on scene ``name`` (no push unless given), on the full chain
    (the scenario's defaults: hydraulics, realistic sensors, estimator), or `IDEAL_LOOP`
    with ``ideal_loop``; ``sections``: the scenario's sections and choices by keyword
    (e.g. ``disturbances=DisturbancesScenario(pushes=[...])``), each replacing the
    scene's own."""
    if name not in SCENE_NAMES:
        raise ValueError(f"scene must be one of {SCENE_NAMES}, got {name!r}")
    own = {"environment": EnvironmentScenario(scene=name),
           "disturbances": DisturbancesScenario(pushes=[]),
           "experiment": ExperimentScenario(duration=duration or default_scene_duration(name),
                                            meshcat=meshcat),
           **(IDEAL_LOOP if ideal_loop else {})}
    return Scenario(**{**own, **sections})


def _scene_states(run: BalanceRun, times: np.ndarray) -> np.ndarray | None:
    if "scene_state" not in run.simulation.loggers:
        return None
    log = run.simulation.loggers["scene_state"].FindLog(run.context)
    idx = np.clip(np.searchsorted(log.sample_times(), times - 1e-9), 0, log.num_samples() - 1)
    return log.data().T[idx]


def scene_metrics(run: BalanceRun) -> dict:
    """Sole motion relative to the support each stands on, and the support's motion.

    max_sole_slip_on_support_m: max over soles and time of the in-plane displacement
      of the sole origin in the support's top-face frame S from its first position;
    max_sole_tilt_on_support_deg: max angle between the sole normal and S's normal;
    feet_stationary: the slip is below `FEET_STATIONARY_M`;
    support_motion: the range of every scene joint (m or deg) and the moving intervals.
    For static scenes S is the world (the block and the ground are world-fixed).
    """
    name = run.scenario.environment.scene or "flat"
    log = run.log
    states = _scene_states(run, log.time)
    if states is None:
        poses_R = np.tile(np.eye(3), (len(log.time), 1, 1))
        poses_p = np.zeros((len(log.time), 3))
    else:
        poses = support_poses(name, states)
        poses_R = np.array([X.rotation().matrix() for X in poses])
        poses_p = np.array([X.translation() for X in poses])
    slip, tilt = 0.0, 0.0
    per_foot = {}
    for foot in log.contact_names:
        p_W, R_W = log.sole_position[foot], log.sole_rotation[foot]
        p_S = np.einsum("tji,tj->ti", poses_R, p_W - poses_p)       # R_WS^T (p - p_WS)
        R_S = np.einsum("tji,tjk->tik", poses_R, R_W)               # R_WS^T R_WF
        foot_slip = float(np.max(np.linalg.norm(p_S[:, :2] - p_S[0, :2], axis=1)))
        foot_tilt = float(np.degrees(np.max(np.arccos(np.clip(R_S[:, 2, 2], -1.0, 1.0)))))
        per_foot[foot] = {"slip_on_support_m": foot_slip, "tilt_on_support_deg": foot_tilt}
        slip, tilt = max(slip, foot_slip), max(tilt, foot_tilt)
    out = {"experiment": "balance_scene", "scene": name,
           "max_sole_slip_on_support_m": slip, "max_sole_tilt_on_support_deg": tilt,
           "feet_stationary": bool(slip < FEET_STATIONARY_M), "per_foot": per_foot,
           "moving_intervals_s": moving_intervals(name), "paper": PAPER_NOTES.get(name, "")}
    motion = scene_motion(name)
    if motion is not None and states is not None:
        q = states[:, :len(motion.joints)]
        ranges = {}
        for k, joint in enumerate(motion.joints):
            scale = 1.0 if joint in ("platform_x", "platform_y") else np.degrees(1.0)
            ranges[joint] = [float(q[:, k].min() * scale), float(q[:, k].max() * scale)]
        out["support_motion_range"] = ranges
    return out


def run_scene(name: str, duration: float | None = None, meshcat=None, progress=None,
              realtime_rate: float | None = None, ideal_loop: bool = False,
              **sections) -> BalanceRun:
    """Balance on scene ``name`` (`scene_scenario`: the full chain, or `IDEAL_LOOP` with
    ``ideal_loop``); the summary has `compute_balance_metrics`' and `scene_metrics`' keys,
    its sole checks judged on the support."""
    run = run_balance(scene_scenario(name, duration, ideal_loop, meshcat is not None, **sections),
                      meshcat=meshcat,
                      progress=progress, realtime_rate=realtime_rate)
    judge_soles_on_the_support(run.summary, scene_metrics(run))
    return run


def judge_soles_on_the_support(summary: dict, metrics: dict) -> dict:
    """Add `scene_metrics`' ``metrics`` to a balance ``summary`` and judge its sole slip and
    tilt checks on the support (the soles move with it in the world)."""
    from hid_drake.experiments.metrics import FAILURE_LIMITS, update_survival
    summary.update(metrics)
    slip, tilt = metrics["max_sole_slip_on_support_m"], metrics["max_sole_tilt_on_support_deg"]
    summary["failure_details"].update(
        sole_slip_1cm=f"a sole slid {slip * 1e3:.1f} mm on its support > "
                      f"{FAILURE_LIMITS['max_sole_slip_m'] * 1e3:g} mm",
        sole_tilt_5deg=f"a sole tilted {tilt:.1f} deg on its support > "
                       f"{FAILURE_LIMITS['max_sole_tilt_deg']:g} deg")
    return update_survival(summary, sole_slip_1cm=bool(slip <= FAILURE_LIMITS["max_sole_slip_m"]),
                           sole_tilt_5deg=bool(tilt <= FAILURE_LIMITS["max_sole_tilt_deg"]))


def plot_scene(run: BalanceRun, path, dpi: int = 130) -> Path:
    """Fig. 5: (a) CoG − desired, (b) linear and (c) angular momentum, (d) the support's
    motion, with the intervals in which the support moves shaded; (e) measured (blue)
    and predicted (orange, dashed) CoPs in each sole frame, inside the support
    polygon (top view: forward up, the robot's right to the right)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from hid_drake.experiments.plots import _plot_com, _plot_momentum

    log, name = run.log, run.scenario.environment.scene or "flat"
    intervals = moving_intervals(name)
    states = _scene_states(run, log.time)
    motion = scene_motion(name)
    fig = plt.figure(figsize=(9.0, 12.0), layout="constrained")
    grid = fig.add_gridspec(5, 2, height_ratios=[1, 1, 1, 1, 1.5])
    axes = [fig.add_subplot(grid[0, :])]
    axes += [fig.add_subplot(grid[i, :], sharex=axes[0]) for i in (1, 2, 3)]
    _plot_com(axes[0], log)
    _plot_momentum(axes[1], log, angular=False)
    _plot_momentum(axes[2], log, angular=True)
    ax = axes[3]
    if motion is not None and states is not None:
        for k, joint in enumerate(motion.joints):
            if joint in ("platform_x", "platform_y"):
                ax.plot(log.time, states[:, k] * 100.0, lw=1.3, label=f"{joint} [cm]")
            else:
                ax.plot(log.time, np.degrees(states[:, k]), lw=1.3, label=f"{joint} [deg]")
        ax.set_ylabel("support motion")
        ax.set_title("(d) the support's motion (shaded: moving)", fontsize=9, loc="left")
    else:
        ax.text(0.5, 0.5, f"{name}: the support does not move", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_title("(d) the support", fontsize=9, loc="left")
    for i, a in enumerate(axes):
        for k, (s, e) in enumerate(intervals):
            a.axvspan(s, e, color="0.85", zorder=0, label="moving" if (i == 0 and k == 0) else None)
        a.grid(True, lw=0.4, alpha=0.6)
        if a.get_legend_handles_labels()[1]:   # (d) of a support that does not move: none
            a.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(log.time[0], log.time[-1])
    # (e) CoPs in the sole frames, the feet drawn at their sole-frame offsets
    for col, foot in enumerate(log.contact_names[:2]):
        a = fig.add_subplot(grid[4, col])  # the first (left) foot on the left
        poly = np.vstack([log.support_polygon[foot], log.support_polygon[foot][:1]])
        a.plot(-poly[:, 1], poly[:, 0], color="k", lw=1.5, label="support polygon")
        meas, pred = log.cop_measured[foot], log.cop_predicted[foot]
        a.plot(-meas[:, 1], meas[:, 0], color="tab:blue", lw=1.0, label="measured CoP")
        a.plot(-pred[:, 1], pred[:, 0], color="tab:orange", lw=1.2, ls=(0, (4, 2)),
               label="predicted CoP")
        a.set_aspect("equal", adjustable="datalim")
        a.set_title(f"(e) {foot.replace('_', ' ')}: CoPs in the sole frame", fontsize=9)
        a.set_xlabel("right (−$y_S$) [m]")
        a.set_ylabel("forward ($x_S$) [m]")
        a.grid(True, lw=0.4, alpha=0.6)
        if col == 0:
            a.legend(fontsize=7, loc="lower left")
    s = run.summary
    fig.suptitle(f"Balance on the {name.replace('_', ' ')} (cf. Fig. 5): min CoP margin "
                 f"{(s.get('min_cop_margin_m') or float('nan')) * 1e3:.1f} mm, sole slip on "
                 f"the support {s.get('max_sole_slip_on_support_m', float('nan')) * 1e3:.2f} mm"
                 f"\nDrake world axes: x forward, y left, z up (paper Fig. 5: X right, "
                 f"Y forward)", fontsize=9)
    return save_figure(fig, path, dpi)


def write_scene_outputs(run: BalanceRun, output_dir) -> list[Path]:
    """The balance outputs (Fig. 4-style plots, summary.json with the scene metrics,
    log.npz) and fig5.png into ``output_dir``."""
    from hid_drake.experiments.balance import write_outputs
    paths = write_outputs(run, output_dir)
    paths.insert(0, plot_scene(run, Path(output_dir) / "fig5.png"))
    return paths
