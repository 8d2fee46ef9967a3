"""Stepping with the 25-DoF humanoid and the timing of the decomposition (Table I, Fig. 3).

The paper timed its solver on "a stepping task designed for a 25 DoFs humanoid robot
to run in simulation" (Sect. III, Table I): the same run solved with the full
equations of motion (y = [q̈, λ, τ], Eq. 12 as priority 1) and with the decomposition
of Sect. II-C (y = [q̈, λ], τ from Eq. 14); Fig. 3 plots the time of every control
cycle with single support shaded, and the worst case drops by about 40 %.

Here ``humanoid25`` walks forward on flat ground: a `StepSequencer` plan (weight
shift, swing with the swing-foot task, touchdown and load transfer; the normal force
ramps make the contact switches smooth) is followed by the HID controller with the
``table1_stepping`` hierarchy (its YAML documents the reading of Table I's
priorities). The controller in the loop uses the decomposed formulation; a second
controller with the full formulation runs beside it on exactly the same inputs every
tick (``build_simulation(shadow_formulation="full")``), its torques unused: the two
are timed on the same states, in the same ticks, interleaved (thread CPU time and
wall clock, `TickProfiler`).

Metrics (`stepping_metrics`): per step the landing error of the foot against the
plan, the swing-foot tracking RMSE, the slip of every sole while it is planned in
contact, the largest per-tick change of the commanded torques at the contact
switches against the largest elsewhere, the CoM tracking error; the survival checks
are the balance run's with the stance soles' slip in place of every sole's and the
settled verdict judged after each step's swing (`settling_after_steps`); `timing_summary`:
per formulation and support phase the median, p99 and max time per tick and the
reductions (worst case = 1 − max decomposed / max full; also at the p99 and the
median, which a shared machine measures more reliably than a single maximum).

The loop: the full chain by default (the robot's hydraulics behind the Eq. 15 loop,
realistic sensors, the estimator); ``ideal_loop=True`` runs `IDEAL_LOOP` (the HID's
torques straight into the joints, the true state, ideal sensors: the controller alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hid_drake.diagrams.scenario import (IDEAL_LOOP, ControllerScenario, DisturbancesScenario,
                                         ExperimentScenario, ReferencesScenario, RobotScenario,
                                         Scenario, Step, SteppingScenario)
from hid_drake.diagrams.simulation import build_simulation
from hid_drake.experiments.balance import BalanceRun, run_balance
from hid_drake.experiments.tracking import tick_statistics
from hid_drake.experiments.outputs import format_reduction, output_folder, save_figure, write_summary

__all__ = ["PAPER_WORST_CASE_REDUCTION", "default_steps", "stepping_scenario", "SteppingRun",
           "run_stepping", "stepping_metrics", "settling_after_steps", "timing_summary", "plot_fig3",
           "plot_stepping",
           "write_stepping_outputs"]

#: Fig. 3: "Looking at the worst case ... we can drop computation time by 40%".
PAPER_WORST_CASE_REDUCTION = 0.40
#: Ticks either side of a contact switch counted as "at the switch".
SWITCH_WINDOW_TICKS = 3
#: Settled time simulated after the last step (s).
FINAL_STAND_S = 0.5


def default_steps(num_steps: int = 4, step_length: float = 0.1,
                  feet: tuple = ("right_foot", "left_foot")) -> list[Step]:
    """``num_steps`` steps forward, alternating ``feet`` (first foot first): the first
    and the last step are half steps (``step_length``), those between pass the other
    foot by one (2 ``step_length``), so the feet end side by side."""
    if num_steps < 1:
        raise ValueError(f"num_steps must be >= 1, got {num_steps}")
    if not (np.isfinite(step_length) and abs(step_length) <= 0.3):
        raise ValueError(f"step_length must be a number in [-0.3, 0.3] m, got {step_length}")
    if len(feet) != 2:
        raise ValueError(f"default_steps alternates two feet, got {feet}")
    return [Step(feet[i % 2], step_length if i in (0, num_steps - 1) else 2 * step_length, 0.0)
            for i in range(num_steps)]


def stepping_scenario(num_steps: int = 4, step_length: float = 0.1, ideal_loop: bool = False,
                      stepping: SteppingScenario | None = None, meshcat: bool = False,
                      overrides=(), **sections) -> Scenario:
    """The `Scenario` of the stepping run: humanoid25 (or ``robot=RobotScenario(...)``:
    its two contacts alternate, the right one, at the lower y in the standing pose,
    first), ``table1_stepping``, the plan of `default_steps` (or ``stepping``), no push,
    logged every control tick (the torque-jump metric needs every command); the full
    chain, or `IDEAL_LOOP` with ``ideal_loop``. ``sections``: the scenario's sections and
    choices by keyword, each replacing the experiment's own; then ``overrides`` ((field,
    text) pairs, `apply_overrides`: the command line's)."""
    from hid_drake.diagrams.overrides import apply_overrides
    robot = sections.get("robot", RobotScenario(name="humanoid25"))
    if stepping is None:
        feet = _feet_right_first(robot.name, robot.packages)
        stepping = SteppingScenario(steps=default_steps(num_steps, step_length, feet))
    controller = sections.get("controller", ControllerScenario(hierarchy="table1_stepping"))
    own = {"robot": robot, "controller": controller,
           "references": ReferencesScenario(stepping=stepping),
           "disturbances": DisturbancesScenario(pushes=[]),
           "experiment": ExperimentScenario(duration=stepping.end_time() + FINAL_STAND_S,
                                            log_period=controller.period, meshcat=meshcat),
           **(IDEAL_LOOP if ideal_loop else {})}
    return apply_overrides(Scenario(**{**own, **sections}), overrides)


def _feet_right_first(robot: str, packages: dict) -> tuple:
    """The robot's two contacts, the one at the lower y (the right foot) in its standing
    pose first; ValueError for a robot without exactly two."""
    from hid_drake.robots import load_robot_description, make_robot_plant, standing_state
    description = load_robot_description(robot, packages=packages)
    if len(description.contacts) != 2:
        raise ValueError(f"the stepping plan alternates two feet; robot {description.name!r} has "
                         f"{len(description.contacts)} contacts")
    plant, instance = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, standing_state(plant, description))
    y = [plant.GetFrameByName(c.frame, instance).CalcPoseInWorld(context).translation()[1]
         for c in description.contacts]
    names = [c.name for c in description.contacts]
    return tuple(names) if y[0] < y[1] else tuple(reversed(names))


@dataclass
class SteppingRun:
    """One stepping run: the balance run underneath, the summary and the per-tick times."""
    balance: BalanceRun
    summary: dict
    tick_time: np.ndarray          # (K,) simulated time of each controller tick [s]
    contacts_in_tick: np.ndarray   # (K,) planned contacts at each tick
    cpu_ms: dict                   # formulation -> (K,) thread CPU time per tick [ms]
    wall_ms: dict                  # formulation -> (K,) wall-clock time per tick [ms]
    single_support: list           # (lift-off, touchdown, foot) of every step


def run_stepping(num_steps: int = 4, step_length: float = 0.1, meshcat=None, progress=None,
                 realtime_rate: float | None = None, compare_formulations: bool = True,
                 **scenario_options) -> SteppingRun:
    """Simulate the stepping run, time both formulations and evaluate (module docstring).
    ``compare_formulations=False`` runs the controller in the loop alone; ``ideal_loop``,
    ``stepping``, ``overrides`` and the scenario's sections: `stepping_scenario`."""
    scenario = stepping_scenario(num_steps, step_length, meshcat=meshcat is not None,
                                 **scenario_options)
    other = "full" if scenario.controller.formulation == "decomposed" else "decomposed"
    sim = build_simulation(scenario, meshcat=meshcat,
                           shadow_formulation=other if compare_formulations else None)
    balance = run_balance(scenario, meshcat=meshcat, realtime_rate=realtime_rate,
                          progress=progress, sim=sim)
    profilers = {scenario.controller.formulation: sim.controller.profiler}
    if sim.shadow_controller is not None:
        profilers[other] = sim.shadow_controller.profiler
    tick_time = np.asarray(sim.controller.profiler.times)
    sequencer = sim.step_sequencer
    contacts = np.array([sequencer.evaluate(t)["contact_state"].sum() for t in tick_time])
    cpu = {name: p.cpu_times() * 1e3 for name, p in profilers.items()}
    wall = {name: p.wall_times() * 1e3 for name, p in profilers.items()}
    summary = dict(balance.summary)
    summary.update(stepping_metrics(balance))
    # the soles move on purpose: the slip check is the stance soles' (planned in contact);
    # the legs swing on purpose: the settled verdict is judged after each step's swing
    from hid_drake.experiments.metrics import FAILURE_LIMITS, unsettled_sentence, update_survival
    slip = summary["max_stance_slip_m"]
    summary["failure_details"]["sole_slip_1cm"] = (
        f"a stance sole slid {slip * 1e3:.1f} mm > {FAILURE_LIMITS['max_sole_slip_m'] * 1e3:g} mm")
    settle = settling_after_steps(balance)
    summary["settling"], summary["settled"] = settle, settle["settled"]
    summary["failure_details"]["settled"] = unsettled_sentence(settle, "swing")
    update_survival(summary, sole_slip_1cm=bool(slip <= FAILURE_LIMITS["max_sole_slip_m"]),
                    settled=settle["settled"])
    summary["timing"] = timing_summary(cpu, wall, contacts)
    summary.update({
        "experiment": "stepping", "robot": scenario.robot.name,
        "hierarchy": scenario.controller.hierarchy_name,
        "formulation_in_loop": scenario.controller.formulation,
        "steps": [{"foot": s.foot, "dx": s.dx, "dy": s.dy} for s in scenario.references.stepping.steps],
        "controller_tick_ms": tick_statistics(wall[scenario.controller.formulation] / 1e3),
        "controller_tick_cpu_ms": tick_statistics(cpu[scenario.controller.formulation] / 1e3),
        "paper": {"worst_case_reduction": PAPER_WORST_CASE_REDUCTION, "figure": "Fig. 3",
                  "variables_removed": balance.simulation.controller.whole_body_model.num_actuators},
    })
    return SteppingRun(balance, summary, tick_time, contacts, cpu, wall,
                       sequencer.single_support_intervals())


def settling_after_steps(run: BalanceRun) -> dict:
    """The `settling` verdict of a stepping run with each step's swing (lift-off to
    touchdown) as the disturbance: from 1 s after its touchdown to the next lift-off (the
    record's end after the last step) every joint tracks its torque and nothing
    oscillates (`SETTLED_CRITERIA`; the joint speeds are not checked: the CoM moves on
    purpose).  During the swing itself the hydraulic joints lag their fast commands
    without that being an oscillation."""
    from hid_drake.experiments.balance import true_joint_velocity
    from hid_drake.experiments.metrics import settling
    log = run.log
    swings = [(p.t_lift, p.t_touch - p.t_lift) for p in run.simulation.step_sequencer.planned_steps()]
    error = (log.joint_torque - log.joint_torque_command if log.joint_torque_command is not None
             else np.zeros_like(log.joint_torque))
    velocity = true_joint_velocity(run.simulation, run.context, log.time.size)
    return settling(log.time, error, velocity, log.joint_names, swings, log.torque_limit,
                    check_joint_speed=False)


def _phase_stats(ms: np.ndarray) -> dict:
    stats = tick_statistics(ms / 1e3)
    stats["ticks"] = int(ms.size)
    return stats


def timing_summary(cpu_ms: dict, wall_ms: dict, contacts_in_tick: np.ndarray) -> dict:
    """Per formulation: {cpu_ms, wall_ms} x {all, double_support, single_support}
    statistics, and with both formulations the reductions of the decomposed against the
    full one (1 − decomposed / full) of the max ("worst_case", the paper's 40 %), the p99
    and the median, in CPU time (and the worst case in wall-clock time)."""
    phases = {"all": np.ones(contacts_in_tick.shape, bool),
              "double_support": contacts_in_tick >= 2, "single_support": contacts_in_tick == 1}
    out = {}
    for name in cpu_ms:
        out[name] = {kind: {phase: _phase_stats(times[mask]) for phase, mask in phases.items()
                            if np.any(mask)}
                     for kind, times in (("cpu_ms", cpu_ms[name]), ("wall_ms", wall_ms[name]))}
    if {"full", "decomposed"} <= set(cpu_ms):
        full, dec = cpu_ms["full"], cpu_ms["decomposed"]
        out["reduction"] = {
            "worst_case_cpu": 1.0 - dec.max() / full.max(),
            "p99_cpu": 1.0 - np.percentile(dec, 99) / np.percentile(full, 99),
            "median_cpu": 1.0 - np.median(dec) / np.median(full),
            "worst_case_wall": 1.0 - wall_ms["decomposed"].max() / wall_ms["full"].max(),
            "decomposed_faster_ticks_fraction": float(np.mean(dec < full)),
        }
        for phase in ("double_support", "single_support"):
            mask = phases[phase]
            if np.any(mask):
                out["reduction"][f"worst_case_cpu_{phase}"] = 1.0 - dec[mask].max() / full[mask].max()
    return out


def _sample(logger, context):
    log = logger.FindLog(context)
    return log.sample_times(), log.data().T


def _base_positions(plant, states: np.ndarray) -> np.ndarray:
    """(T, 3) floating-base origin positions of the rows of ``states`` ([q; v] of ``plant``)."""
    context = plant.CreateDefaultContext()
    base = plant.get_body(sorted(plant.GetFloatingBaseBodies(), key=int)[0])
    out = np.empty((len(states), 3))
    for k, x in enumerate(states):
        plant.SetPositionsAndVelocities(context, x)
        out[k] = plant.EvalBodyPoseInWorld(context, base).translation()
    return out


def _estimate_drift(sim, context) -> dict:
    """estimate_drift_m and max_estimate_error_m (`stepping_metrics`), every 10th sample."""
    t_true, true_states = _sample(sim.loggers["robot_state"], context)
    t_est, estimated = _sample(sim.loggers["estimated_state"], context)
    n = min(len(t_true), len(t_est))
    rows = np.r_[np.arange(0, n, 10), n - 1]
    error = (_base_positions(sim.controller.whole_body_model.plant, estimated[rows])
             - _base_positions(sim.plant, true_states[rows]))
    return {"estimate_drift_m": float(np.linalg.norm(error[-1, :2] - error[0, :2])),
            "max_estimate_error_m": float(np.max(np.linalg.norm(error, axis=1)))}


def stepping_metrics(run: BalanceRun) -> dict:
    """The stepping criteria of one run (module docstring), SI units:

    steps: per step {foot, landing_error_m (horizontal, at the end of its settle),
      swing_tracking_rmse_m (sole position vs reference during the swing)};
    max_landing_error_m, max_swing_tracking_rmse_m;
    max_stance_slip_m: max over soles and over each interval in which the sole is
      planned in contact (from its first tick) of its horizontal displacement;
    max_torque_step_at_switch_nm: the largest |τ_k − τ_{k−1}| of any joint within
      `SWITCH_WINDOW_TICKS` ticks of a lift-off or touchdown; max_torque_step_elsewhere_nm
      and p99_torque_step_nm: the same away from the switches;
    max_com_tracking_error_m: max ||CoM − reference|| (after the first tick);
    per step touchdown_force_n / touchdown_force_bw: the largest true normal force on the
      landing foot from its touchdown to the end of its settle [N] and over the robot's
      weight m g; max_touchdown_force_bw the largest of them;
    estimate_drift_m (with an estimator): the horizontal drift of the estimated base
      position against the true one over the run, ||(p̂ − p)(end) − (p̂ − p)(0)||, and
      max_estimate_error_m the largest ||p̂ − p|| (3-D) over the run;
    max_formulation_torque_difference_nm: with a shadow controller, the largest
      |τ_full − τ_decomposed| (the two formulations solve the same cascade).
    """
    sim, context, log = run.simulation, run.context, run.log
    sequencer = sim.step_sequencer
    names = list(log.contact_names)
    timing = sequencer.timing
    t = log.time
    steps, slip = [], 0.0
    t_ref, swing_ref = _sample(sim.loggers["swing_foot_reference"], context)
    _, planned = _sample(sim.loggers["planned_contact_state"], context)
    targets = sequencer.planned_steps()
    ks_ref = np.clip(np.searchsorted(t, t_ref - 1e-9), 0, t.size - 1)   # log sample of each reference
    t_force, normal_forces = _sample(sim.loggers["foot_normal_forces"], context)
    model = sim.controller.whole_body_model.plant
    weight = model.CalcTotalMass(model.CreateDefaultContext()) * float(np.linalg.norm(
        model.gravity_field().gravity_vector()))
    for p in targets:
        i = names.index(p.foot)
        landing_window = (t_force >= p.t_touch - 1e-9) & (t_force <= p.t_end + 1e-9)
        touchdown_force = float(normal_forces[landing_window, i].max()) if landing_window.any() else float("nan")
        sole = log.sole_position[p.foot]
        k_end = min(np.searchsorted(t, p.t_end - 1e-9), t.size - 1)
        landing = float(np.linalg.norm(sole[k_end, :2] - p.target[:2]))
        swing = (t_ref >= p.t_lift) & (t_ref < p.t_touch)
        err = sole[ks_ref[swing]] - swing_ref[swing, 18 * i:18 * i + 3]
        rmse = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1)))) if err.size else float("nan")
        steps.append({"foot": p.foot, "landing_error_m": landing, "swing_tracking_rmse_m": rmse,
                      "touchdown_force_n": touchdown_force, "touchdown_force_bw": touchdown_force / weight,
                      "reached": bool(t[-1] >= p.t_end)})
    for i, name in enumerate(names):
        in_contact = planned[:, i] > 0.5
        edges = np.flatnonzero(np.diff(np.r_[0, in_contact.astype(int), 0]))
        for start, stop in zip(edges[::2], edges[1::2]):
            sole = log.sole_position[name][ks_ref[start:stop]]
            if sole.shape[0]:
                slip = max(slip, float(np.max(np.linalg.norm(sole[:, :2] - sole[0, :2], axis=1))))

    tau_t, tau = _sample(sim.loggers["joint_torque_command"], context)
    step = np.r_[0.0, np.max(np.abs(np.diff(tau, axis=0)), axis=1)] if tau.shape[0] > 1 else np.zeros(1)
    switches = [x for p in targets for x in (p.t_lift, p.t_touch)]
    near = np.zeros(tau_t.shape, bool)
    period = run.scenario.controller.period
    for s in switches:
        near |= np.abs(tau_t - s) <= (SWITCH_WINDOW_TICKS + 0.5) * period
    valid = tau_t > 1.5 * period   # the first command is the initialization's
    at_switch = step[near & valid]
    elsewhere = step[~near & valid]
    com_error = np.linalg.norm(log.com - log.com_reference, axis=1)
    out = {
        "steps_planned": len(targets),
        "steps_completed": int(sum(s["reached"] and s["landing_error_m"] < 0.02 for s in steps)),
        "step_results": steps,
        "max_landing_error_m": max(s["landing_error_m"] for s in steps),
        "max_swing_tracking_rmse_m": float(np.nanmax([s["swing_tracking_rmse_m"] for s in steps])),
        "max_stance_slip_m": slip,
        "max_touchdown_force_bw": float(np.nanmax([s["touchdown_force_bw"] for s in steps])),
        "max_torque_step_at_switch_nm": float(at_switch.max()) if at_switch.size else None,
        "max_torque_step_elsewhere_nm": float(elsewhere.max()) if elsewhere.size else None,
        "p99_torque_step_nm": float(np.percentile(step[valid], 99)) if np.any(valid) else None,
        "max_com_tracking_error_m": float(com_error[1:].max()) if com_error.size > 1 else 0.0,
        "step_timing_s": {"weight_shift": timing.weight_shift_duration,
                          "swing": timing.swing_duration, "settle": timing.settle_duration,
                          "load_transfer": timing.load_transfer_duration,
                          "step_height_m": timing.step_height},
    }
    if "estimated_state" in sim.loggers:
        out.update(_estimate_drift(sim, context))
    if "shadow_joint_torque_command" in sim.loggers:
        _, shadow = _sample(sim.loggers["shadow_joint_torque_command"], context)
        n = min(shadow.shape[0], tau.shape[0])
        out["max_formulation_torque_difference_nm"] = float(np.max(np.abs(shadow[1:n] - tau[1:n])))
    return out


def _shade_single_support(ax, intervals, label=True):
    for k, (t0, t1, _) in enumerate(intervals):
        ax.axvspan(t0, t1, color="0.85", zorder=0, label="single support" if label and k == 0 else None)


def plot_fig3(run: SteppingRun, path, dpi: int = 130) -> Path:
    """Fig. 3: thread CPU time per control cycle of the full (blue) and the decomposed
    (red) formulation on the same run, their maxima dotted, single support shaded."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.8), layout="constrained")
    _shade_single_support(ax, run.single_support)
    colors = {"full": "tab:blue", "decomposed": "tab:red"}
    for name in ("full", "decomposed"):
        if name not in run.cpu_ms:
            continue
        ms = run.cpu_ms[name]
        ax.plot(run.tick_time, ms, color=colors[name], lw=0.5,
                label=f"{name} (median {np.median(ms):.2f} ms)")
        ax.axhline(ms.max(), color=colors[name], ls=":", lw=1.2, label=f"{name} max {ms.max():.2f} ms")
    red = run.summary["timing"].get("reduction")
    title = "Time per control cycle, stepping task of Table I (cf. Fig. 3)"
    if red:
        title += (f"\nthe decomposed formulation takes, against the full one: worst case "
                  f"{format_reduction(red['worst_case_cpu'])}, p99 {format_reduction(red['p99_cpu'])}, "
                  f"median {format_reduction(red['median_cpu'])}\n(the paper, worst case: about "
                  f"{format_reduction(PAPER_WORST_CASE_REDUCTION)})")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("thread CPU time per tick [ms]")
    top = max(ms.max() for ms in run.cpu_ms.values())
    ax.set_ylim(0, 1.25 * top)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, loc="outside lower center", ncol=3)
    ax.grid(True, lw=0.4, alpha=0.6)
    return save_figure(fig, path, dpi)


def plot_stepping(run: SteppingRun, path, dpi: int = 130) -> Path:
    """The run: CoM forward/lateral vs its reference, the soles' forward position and
    height, the measured normal forces with the planned limits; single support shaded."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sim, context, log = run.balance.simulation, run.balance.context, run.balance.log
    t = log.time
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 9), layout="constrained")
    for ax in axes:
        _shade_single_support(ax, run.single_support, label=ax is axes[0])
        ax.grid(True, lw=0.4, alpha=0.6)
    for k, (axis, color) in enumerate((("x", "tab:blue"), ("y", "tab:orange"))):
        axes[0].plot(t, log.com[:, k], color=color, lw=1.2, label=f"CoM {axis}")
        axes[0].plot(t, log.com_reference[:, k], color=color, lw=1.2, ls="--", label=f"desired {axis}")
    axes[0].set_ylabel("CoM [m]")
    colors = {"left_foot": "tab:green", "right_foot": "tab:purple"}
    for name, p in log.sole_position.items():
        axes[1].plot(t, p[:, 0], color=colors.get(name), lw=1.2, label=f"{name} x")
        axes[2].plot(t, 1e3 * p[:, 2], color=colors.get(name), lw=1.2, label=f"{name} z")
    axes[1].set_ylabel("sole forward [m]")
    axes[2].set_ylabel("sole height [mm]")
    tf, forces = _sample(sim.loggers["foot_normal_forces"], context)
    tl, limits = _sample(sim.loggers["normal_force_limit"], context)
    for i, name in enumerate(log.contact_names):
        axes[3].plot(tf, forces[:, i], color=colors.get(name), lw=1.2, label=f"{name} f_z")
        finite = np.where(np.isfinite(limits[:, i]), limits[:, i], np.nan)
        axes[3].plot(tl, finite, color=colors.get(name), lw=0.8, ls=":", label=f"{name} limit")
    axes[3].set_ylabel("normal force [N]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left", ncol=3)
    s = run.summary
    fig.suptitle(f"Stepping, {s['robot']}, Table I: {s['steps_completed']}/{s['steps_planned']} steps, "
                 f"landing error max {1e3 * s['max_landing_error_m']:.1f} mm, stance slip max "
                 f"{1e3 * s['max_stance_slip_m']:.2f} mm", fontsize=9)
    return save_figure(fig, path, dpi)


def write_stepping_outputs(run: SteppingRun, output_dir) -> list[Path]:
    """fig3.png, stepping.png, summary.json, log.npz (the balance log) and timing.npz
    (per-tick times of both formulations) into ``output_dir``."""
    out = output_folder(output_dir)
    paths = [plot_fig3(run, out / "fig3.png"), plot_stepping(run, out / "stepping.png"),
             write_summary(run.summary, out), run.balance.log.save_npz(out / "log.npz")]
    timing_path = out / "timing.npz"
    np.savez_compressed(timing_path, tick_time=run.tick_time, contacts=run.contacts_in_tick,
                        **{f"cpu_ms_{k}": v for k, v in run.cpu_ms.items()},
                        **{f"wall_ms_{k}": v for k, v in run.wall_ms.items()})
    paths.append(timing_path)
    return paths
