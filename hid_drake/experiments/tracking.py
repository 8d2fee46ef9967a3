"""The CoM tracking experiment of Sect. IV-C (Table III, Fig. 6).

The robot stands on flat ground and its CoM follows a sine about its initial
position (`hid_drake.systems.com_trajectory.SinusoidalComTrajectory`), with the
five-priority hierarchy of Table III (``table3_tracking``: the CoM task in the
force form of Eq. 19 with a PD reference). Two motions, as in the paper:

- ``forward_vertical``: 0.3 Hz, 0.02 m forward and 0.03 m vertical (paper: position
  RMSE 0.0058 m, Fig. 6b);
- ``vertical``: 0.25 Hz, 0.06 m vertical (paper: RMSE 0.0094 m, Fig. 6a).

The sine is faded in over ``ramp_periods`` periods from rest (so the reference
starts with zero velocity and acceleration); the RMSEs are taken over the
``periods`` full periods that follow (the evaluation window). The paper reports
the controller's time per tick, 0.9 ms on average (sd 0.045 ms), for this
hierarchy; `run_tracking` reports the mean and sd of the wall-clock and thread
CPU time of every tick (`TickProfiler`).

`write_tracking_outputs` writes ``fig6.png`` (desired vs actual position and
velocity of every moving axis, vertical first), ``summary.json`` and ``log.npz``.

The loop: the full chain by default (hydraulic actuators behind the Eq. 15 torque
loop, realistic sensors, the leg-kinematics estimator), as on the paper's robot;
``ideal_loop=True`` runs `IDEAL_LOOP` instead (the HID's torques straight into the
joints, the true state as its feedback, ideal sensors: the controller alone, what
the hierarchy itself tracks); ``actuation``, ``estimator`` and ``sensors`` can also
be given one by one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hid_drake.diagrams.overrides import apply_overrides
from hid_drake.diagrams.scenario import (IDEAL_LOOP, ComTrajectoryScenario, ControllerScenario,
                                         DisturbancesScenario, ExperimentScenario,
                                         ReferencesScenario, RobotScenario, Scenario)
from hid_drake.experiments.balance import BalanceRun, run_balance
from hid_drake.experiments.outputs import format_length, output_folder, save_figure, write_summary

__all__ = ["TrackingMotion", "TRACKING_MOTIONS", "PAPER_TICK_MS", "TrackingRun",
           "tracking_scenario", "run_tracking", "tracking_metrics", "tick_statistics",
           "plot_tracking", "write_tracking_outputs"]


@dataclass(frozen=True)
class TrackingMotion:
    """One of the paper's sines: amplitude [m] per axis (x forward, y left, z up),
    frequency [Hz], the position RMSE the paper reports for it [m], and the crouch
    [m] the robot starts in (its CoM that much below the standing pose's, see
    `Scenario.crouch`): the shipped standing pose has the knees almost
    straight (0.4 rad: the hip-ankle distance is 1.5 cm short of the stretched
    leg), so the crest of a 3 or 6 cm sine would need a stretched or overstretched
    knee; the crouch leaves about 2 cm to spare at the crest."""
    amplitude: tuple
    frequency_hz: float
    paper_rmse_m: float
    paper_figure: str
    crouch_m: float


TRACKING_MOTIONS = {
    "forward_vertical": TrackingMotion((0.02, 0.0, 0.03), 0.3, 0.0058, "Fig. 6b", 0.05),
    "vertical": TrackingMotion((0.0, 0.0, 0.06), 0.25, 0.0094, "Fig. 6a", 0.08),
}

#: The paper's controller time per tick for the Table III hierarchy (Sect. IV-C) [ms].
PAPER_TICK_MS = {"mean": 0.9, "sd": 0.045}

#: When the sine starts (after the robot settles) [s].
START_TIME_S = 0.5


@dataclass
class TrackingRun:
    """One tracking run: the balance run underneath, the tracking summary and the
    time series of Fig. 6 (T samples)."""
    motion: str
    balance: BalanceRun
    summary: dict
    time: np.ndarray               # (T,)
    com: np.ndarray                # (T, 3) actual CoM [m]
    com_velocity: np.ndarray       # (T, 3) actual CoM velocity [m/s]
    com_reference: np.ndarray      # (T, 3) desired CoM [m]
    com_velocity_reference: np.ndarray  # (T, 3) [m/s]
    window: tuple                  # (start, end) of the RMSE window [s]


def tracking_scenario(motion: str = "vertical", periods: float = 2.0, ramp_periods: float = 1.0,
                      duration: float | None = None, ideal_loop: bool = False, meshcat: bool = False,
                      overrides=(), **sections) -> Scenario:
    """The `Scenario` of one tracking motion: Table III, no push, the robot
    crouched by the motion's ``crouch_m``, the sine from `START_TIME_S`, faded in over
    ``ramp_periods`` periods, then ``periods`` periods (or ``duration`` s in all); the
    full chain (the scenario's defaults: hydraulics, realistic sensors, estimator), or
    `IDEAL_LOOP` with ``ideal_loop``. ``sections``: the scenario's sections and choices
    by keyword (``robot=RobotScenario(...)``, ``estimator=PaperEstimator()``), each
    replacing the experiment's own; then ``overrides`` ((field, text) pairs,
    `hid_drake.diagrams.overrides.apply_overrides`: the command line's)."""
    if motion not in TRACKING_MOTIONS:
        raise ValueError(f"motion must be one of {sorted(TRACKING_MOTIONS)}, got {motion!r}")
    for name, value in (("periods", periods), ("ramp_periods", ramp_periods)):
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a number >= 0, got {value}")
    m = TRACKING_MOTIONS[motion]
    period = 1.0 / m.frequency_hz
    ramp = ramp_periods * period
    if duration is None:
        duration = START_TIME_S + ramp + periods * period
    trajectory = ComTrajectoryScenario(amplitude=list(m.amplitude), frequency_hz=m.frequency_hz,
                                       start_time=START_TIME_S, ramp_duration=ramp)
    own = {"robot": RobotScenario(crouch=m.crouch_m),
           "controller": ControllerScenario(hierarchy="table3_tracking"),
           "references": ReferencesScenario(com_trajectory=trajectory),
           "disturbances": DisturbancesScenario(pushes=[]),
           "experiment": ExperimentScenario(duration=duration, meshcat=meshcat),
           **(IDEAL_LOOP if ideal_loop else {})}
    return apply_overrides(Scenario(**{**own, **sections}), overrides)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def tracking_metrics(time, com, com_velocity, com_reference, com_velocity_reference,
                     window: tuple) -> dict:
    """RMSEs over ``window`` = (start, end) [s] (samples with start <= t <= end):

    com_rmse_m: sqrt(mean ||p - p_des||^2) (3-D position error);
    com_rmse_axis_m: per axis {x, y, z}; com_vertical_rmse_m: the z one (the axis of
    Fig. 6, the paper's RMSE); com_velocity_rmse_mps, com_velocity_rmse_axis_mps:
    the same for the velocity; com_max_error_m: max ||p - p_des|| in the window.
    """
    t = np.asarray(time, dtype=float)
    sel = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    if not np.any(sel):
        raise ValueError(f"the evaluation window {window} holds no sample "
                         f"(record {t[0] if t.size else None}..{t[-1] if t.size else None} s)")
    ep = (np.asarray(com) - np.asarray(com_reference))[sel]
    ev = (np.asarray(com_velocity) - np.asarray(com_velocity_reference))[sel]
    return {
        "com_rmse_m": _rms(np.linalg.norm(ep, axis=1)),
        "com_rmse_axis_m": {a: _rms(ep[:, k]) for k, a in enumerate("xyz")},
        "com_vertical_rmse_m": _rms(ep[:, 2]),
        "com_velocity_rmse_mps": _rms(np.linalg.norm(ev, axis=1)),
        "com_velocity_rmse_axis_mps": {a: _rms(ev[:, k]) for k, a in enumerate("xyz")},
        "com_max_error_m": float(np.max(np.linalg.norm(ep, axis=1))),
        "evaluation_window_s": [float(t[sel][0]), float(t[sel][-1])],
        "evaluation_samples": int(np.sum(sel)),
    }


def tick_statistics(seconds) -> dict:
    """mean, sd, median, p99, max [ms] of per-tick times given in seconds."""
    ms = np.asarray(seconds, dtype=float) * 1e3
    if not ms.size:
        return {k: None for k in ("mean", "sd", "median", "p99", "max")}
    return {"mean": float(ms.mean()), "sd": float(ms.std()), "median": float(np.median(ms)),
            "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}


def _reference_log(sim, context, t: np.ndarray) -> np.ndarray:
    log = sim.loggers["com_reference"].FindLog(context)
    idx = np.clip(np.searchsorted(log.sample_times(), t - 1e-9), 0, log.num_samples() - 1)
    return log.data().T[idx]


def run_tracking(motion: str = "vertical", periods: float = 2.0, ramp_periods: float = 1.0,
                 duration: float | None = None, meshcat=None, progress=None,
                 realtime_rate: float | None = None, **scenario_options) -> TrackingRun:
    """Simulate one tracking motion and evaluate it (see the module docstring).

    ``duration`` overrides ``periods`` (short runs: the window is then whatever
    follows the ramp, or, if nothing does, everything after the start).
    ``ideal_loop``, ``overrides`` and the scenario's sections: `tracking_scenario`.
    """
    scenario = tracking_scenario(motion, periods, ramp_periods, duration,
                                 meshcat=meshcat is not None, **scenario_options)
    balance = run_balance(scenario, meshcat=meshcat, progress=progress,
                          realtime_rate=realtime_rate)
    sim, log = balance.simulation, balance.log
    traj = scenario.references.com_trajectory
    com_velocity = log.momentum[:, 0:3] / _robot_mass(sim)   # h_lin = m v_com (Eq. 16)
    # the reference as the controller saw it (logged): position and velocity
    reference = _reference_log(sim, balance.context, log.time)
    start = traj.start_time + traj.ramp_duration
    end = float(log.time[-1])
    if end <= start:  # a short run: everything after the start
        start = traj.start_time
    window = (start, end)
    m = TRACKING_MOTIONS[motion]
    summary = dict(balance.summary)
    summary.update(tracking_metrics(log.time, log.com, com_velocity, reference[:, 0:3],
                                    reference[:, 3:6], window))
    wall = sim.controller.profiler.wall_times()
    cpu = sim.controller.profiler.cpu_times()
    summary["controller_tick_ms"] = tick_statistics(wall)
    summary["controller_tick_cpu_ms"] = tick_statistics(cpu)
    summary.update({
        "experiment": "tracking", "motion": motion, "amplitude_m": list(m.amplitude),
        "frequency_hz": m.frequency_hz, "ramp_duration_s": traj.ramp_duration,
        "crouch_m": scenario.robot.crouch, "hierarchy": scenario.controller.hierarchy_name,
        "paper": {"com_rmse_m": m.paper_rmse_m, "figure": m.paper_figure,
                  "controller_tick_ms_mean": PAPER_TICK_MS["mean"],
                  "controller_tick_ms_sd": PAPER_TICK_MS["sd"]},
    })
    return TrackingRun(motion, balance, summary, log.time, log.com, com_velocity,
                       reference[:, 0:3], reference[:, 3:6], window)


def _robot_mass(sim) -> float:
    from hid_drake.robots import make_robot_plant
    plant = make_robot_plant(sim.description)[0]
    return float(plant.CalcTotalMass(plant.CreateDefaultContext()))


def plot_tracking(run: TrackingRun, path, dpi: int = 130) -> Path:
    """Fig. 6: for every axis the sine moves (vertical first), the desired (green,
    dashed) and actual (blue) CoM position relative to the initial CoM (upper) and
    velocity (lower); the fade-in is shaded and the RMSE window marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = TRACKING_MOTIONS[run.motion]
    axes_moving = [k for k in (2, 0, 1) if m.amplitude[k] > 0]
    fig, axes = plt.subplots(2, len(axes_moving), sharex=True, squeeze=False,
                             figsize=(5.5 * len(axes_moving), 5.5), layout="constrained")
    origin = run.com_reference[0]
    traj = run.balance.scenario.references.com_trajectory
    names = {0: "forward (x)", 1: "lateral (y)", 2: "vertical (z)"}
    for col, k in enumerate(axes_moving):
        top, bottom = axes[0, col], axes[1, col]
        top.plot(run.time, run.com[:, k] - origin[k], color="tab:blue", lw=1.3, label="actual")
        top.plot(run.time, run.com_reference[:, k] - origin[k], color="tab:green", lw=1.6,
                 ls="--", label="desired")
        bottom.plot(run.time, run.com_velocity[:, k], color="tab:blue", lw=1.3, label="actual")
        bottom.plot(run.time, run.com_velocity_reference[:, k], color="tab:green", lw=1.6,
                    ls="--", label="desired")
        rmse = run.summary["com_rmse_axis_m"]["xyz"[k]]
        top.set_title(f"{names[k]} CoM position, RMSE {format_length(rmse)}", fontsize=9)
        bottom.set_title(f"{names[k]} CoM velocity, RMSE "
                         f"{format_length(run.summary['com_velocity_rmse_axis_mps']['xyz'[k]])}/s",
                         fontsize=9)
        top.set_ylabel("position − initial [m]")
        bottom.set_ylabel("velocity [m/s]")
        bottom.set_xlabel("time [s]")
        for ax in (top, bottom):
            if traj.ramp_duration > 0:
                ax.axvspan(traj.start_time, traj.start_time + traj.ramp_duration, color="0.9",
                           zorder=0, label="fade-in (not in RMSE)")
            ax.axvline(run.window[0], color="0.5", lw=0.6, ls=":")
            ax.grid(True, lw=0.4, alpha=0.6)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncol=len(labels))
    fig.suptitle(f"CoM tracking (cf. {m.paper_figure}): {m.frequency_hz} Hz sine, amplitude "
                 f"{m.amplitude} m (x, y, z)\nvertical RMSE: ours "
                 f"{format_length(run.summary['com_vertical_rmse_m'])}, paper "
                 f"{format_length(m.paper_rmse_m)}", fontsize=9)
    return save_figure(fig, path, dpi)


def write_tracking_outputs(run: TrackingRun, output_dir) -> list[Path]:
    """fig6.png, summary.json and log.npz (the balance log) into ``output_dir``."""
    out = output_folder(output_dir)
    return [plot_tracking(run, out / "fig6.png"), write_summary(run.summary, out),
            run.balance.log.save_npz(out / "log.npz")]
