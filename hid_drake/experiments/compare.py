"""The strict cascade against one weighted QP (Sect. V-B).

The paper asks how its cascade of QPs compares with solving a single QP. Here
the same tasks (the Table III hierarchy by default, five priorities) run

- as the strict cascade (`hid_drake.hqp`, Eqs. 5-11), and
- as one weighted QP, soft priorities as TSID-style controllers use them
  (`weighted_hierarchy`): every task of priority i of L gets its weight times
  ``priority_ratio^(L - 1 - i)`` (1e3 per priority by default). With
  ``hard_constraints`` (the default) the physical constraints (Newton-Euler,
  Eq. 12 in the full layout, contact, torque, CoP, friction and joint
  acceleration limits) stay hard constraints of that QP, as in TSID; written
  for this solver that is a first level holding them and one weighted level
  holding every other task. Without it, everything is one soft level (the
  constraints too, weighted by their priority).

on the same scenarios (a 60 N push forward at the pelvis, and the forward_vertical
CoM tracking of Sect. IV-C), closed loop. Reported per
formulation: wall-clock and thread CPU time per tick (the controller's
`TickProfiler`), the closed-loop outcome (survived, CoM error), and, at every
`replay_stride`-th tick of the cascade's run, how much each task of the
hierarchy is violated by each formulation's solution at the SAME state: both
controllers solve at the logged state and reference (`replay_violations`), and
every task's rows of the original hierarchy are evaluated at each solution
y: equality tasks ||B y + b||, inequality tasks ||max(A y + a, 0)|| (in the task's
own units: N, N m, m/s^2, rad/s^2). The tasks are listed by priority, so the
violation of each higher-priority task by the weighted QP is read off directly.

The loop: both formulations run on the full chain by default (hydraulics, realistic
sensors, the estimator); ``ideal_loop=True`` runs both on `IDEAL_LOOP` (ideal torques,
the true state, ideal sensors). The replayed states are the true states of the run (on
the full chain the controller saw the estimate of them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hid_drake.hierarchy import Hierarchy, LevelSpec, TaskEntry, load_hierarchy
from hid_drake.tasks import (
    INEQUALITY,
    ActuatedDynamics,
    CenterOfPressure,
    ContactConstraint,
    FrictionCone,
    JointAccelerationLimits,
    NewtonEuler,
    TorqueLimits,
)
from hid_drake.experiments.outputs import output_folder, save_figure, write_summary

__all__ = ["CONSTRAINT_TYPES", "weighted_hierarchy", "task_problem", "task_violations", "replay_violations", "save_hierarchy",
           "comparison_cases", "compare_formulations", "plot_comparison", "write_comparison_outputs"]

#: Task types that a TSID-style weighted QP keeps as hard constraints.
CONSTRAINT_TYPES = (NewtonEuler, ActuatedDynamics, ContactConstraint, TorqueLimits,
                    CenterOfPressure, FrictionCone, JointAccelerationLimits)


def weighted_hierarchy(hierarchy, priority_ratio: float = 1e3,
                       hard_constraints: bool = True) -> Hierarchy:
    """The same tasks as one weighted QP (see the module docstring).

    A task of priority i (0-based, of L) keeps its weight times
    ``priority_ratio ** (L - 1 - i)``. With ``hard_constraints`` the tasks of
    `CONSTRAINT_TYPES` form a first level (hard constraints, their own weights),
    the others one weighted level; without, all tasks form one level.
    """
    hierarchy = load_hierarchy(hierarchy)
    if not (np.isfinite(priority_ratio) and priority_ratio >= 1):
        raise ValueError(f"priority_ratio must be a number >= 1, got {priority_ratio}")
    L = len(hierarchy.levels)
    hard, soft = [], []
    for i, level in enumerate(hierarchy.levels):
        scale = priority_ratio ** (L - 1 - i)
        for e in level.tasks:
            if hard_constraints and isinstance(e.task, CONSTRAINT_TYPES):
                hard.append(TaskEntry(e.task, e.weight, e.name))
            else:
                soft.append(TaskEntry(e.task, e.weight * scale, e.name))
    levels = []
    if hard:
        levels.append(LevelSpec("hard_constraints", hard))
    if soft:
        levels.append(LevelSpec("weighted_objective", soft))
    suffix = "weighted" if hard_constraints else "weighted_all_soft"
    return Hierarchy(f"{hierarchy.name}_{suffix}", levels)


def task_problem(controller, quantities, layout, references):
    """The TaskProblem the controller's solve built (base pose from q)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    from hid_drake.tasks import TaskProblem
    model = controller.whole_body_model
    start = model.floating_joint.position_start()
    quaternion = np.asarray(quantities.q[start:start + 4])
    R = RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion))).matrix()
    return TaskProblem(quantities, model, layout, references, quantities.q[start + 4:start + 7].copy(), R)


def task_violations(hierarchy: Hierarchy, problem, y: np.ndarray) -> dict:
    """name -> violation of each task of ``hierarchy`` at ``y``: ||B y + b|| for an
    equality task, ||max(A y + a, 0)|| for an inequality task (unweighted rows)."""
    out = {}
    for level in hierarchy.levels:
        for e in level.tasks:
            if not e.task.applies_to(problem.layout):
                continue
            M, v = e.task.rows(problem)
            if M.shape[0] == 0:
                out[e.name] = 0.0
                continue
            r = M @ y + v
            if e.task.kind == INEQUALITY:
                r = np.maximum(r, 0.0)
            out[e.name] = float(np.linalg.norm(r))
    return out


def replay_violations(hierarchy, controllers: dict, states: np.ndarray,
                      com_references: np.ndarray) -> dict:
    """At each state x = [q; v] (rows of ``states``) with its CoM reference (9,), every
    controller in ``controllers`` (name -> HierarchicalInverseDynamicsController, same
    plant, same contacts) solves once, warm-started from its previous replay solve
    (as in the loop), and every task of ``hierarchy`` is evaluated at its solution.
    Returns name -> {task name -> (K,) violations, "solve_ms": (K,) wall times}."""
    hierarchy = load_hierarchy(hierarchy)
    results = {}
    for name, controller in controllers.items():
        nq = controller.whole_body_model.nq
        inverse_dynamics = controller.inverse_dynamics()  # its QP programs, built once
        per_task, solve_ms, warm = {}, [], None
        for x, com in zip(states, com_references):
            q, v = x[:nq], x[nq:]
            references = controller.default_references(com, q)
            start = time.perf_counter()
            solution = inverse_dynamics.solve(q, v, references, warm_start=warm)
            solve_ms.append((time.perf_counter() - start) * 1e3)
            warm = solution.warm_start
            problem = task_problem(controller, solution.quantities, solution.layout, references)
            for task, value in task_violations(hierarchy, problem, solution.hqp.y).items():
                per_task.setdefault(task, []).append(value)
        results[name] = {t: np.asarray(v) for t, v in per_task.items()}
        results[name]["solve_ms"] = np.asarray(solve_ms)
    return results


@dataclass
class ComparisonCase:
    """One scenario on which both formulations run."""
    name: str
    scenario: object   # Scenario


#: The push of the comparison: small enough that Table III's cascade survives it (it falls
#: at 80 N forward), so that both formulations are compared at standing states.
COMPARISON_PUSH_N = 60.0


def comparison_cases(short: bool, hierarchy: str, ideal_loop: bool = False, overrides=()):
    """The push and the tracking case (both on the full chain, or `IDEAL_LOOP`), each
    with ``overrides`` ((field, text) pairs, `apply_overrides`)."""
    from hid_drake.diagrams.overrides import apply_overrides
    from hid_drake.diagrams.scenario import (IDEAL_LOOP, ControllerScenario, DisturbancesScenario,
                                             ExperimentScenario, PushScenario, Scenario)
    from hid_drake.experiments.tracking import tracking_scenario
    loop = dict(IDEAL_LOOP) if ideal_loop else {}
    push = PushScenario(start_time=0.3 if short else 0.5, duration=0.1, force=COMPARISON_PUSH_N,
                        direction_deg=0.0)
    push = apply_overrides(Scenario(
        **loop, controller=ControllerScenario(hierarchy=hierarchy),
        experiment=ExperimentScenario(meshcat=False, duration=1.0 if short else 3.0),
        disturbances=DisturbancesScenario(pushes=[push])), overrides)
    push.validate()
    track = tracking_scenario("forward_vertical", controller=ControllerScenario(hierarchy=hierarchy),
                              ideal_loop=ideal_loop, overrides=overrides,
                              **({"duration": 1.5, "ramp_periods": 0.2} if short else
                                 {"periods": 1.0, "ramp_periods": 1.0}))
    return [ComparisonCase("push", push), ComparisonCase("tracking", track)]


def _stats(values) -> dict:
    a = np.asarray(values, dtype=float)
    if not a.size:
        return {"mean": None, "sd": None, "median": None, "p99": None, "max": None}
    return {"mean": float(a.mean()), "sd": float(a.std()), "median": float(np.median(a)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def compare_formulations(hierarchy: str = "table3_tracking", priority_ratio: float = 1e3,
                         hard_constraints: bool = True, short: bool = False,
                         replay_stride: int = 20, progress=None, work_dir=None,
                         ideal_loop: bool = False, overrides=()) -> dict:
    """Run the push and the tracking case with the cascade and the weighted QP and
    compare them (see the module docstring). ``short``: brief runs (tests);
    ``ideal_loop``: both on `IDEAL_LOOP` (default: the full chain); ``overrides``:
    (field, text) pairs applied to both cases (`apply_overrides`: the command line's).
    ``progress(done, total, text)`` after every run. Returns the JSON-able summary
    (with the time series under "series" for the figure). The weighted hierarchy is
    written as YAML to ``work_dir`` (default: a temporary folder) and run from there.
    """
    import dataclasses
    import tempfile
    from hid_drake.experiments.balance import run_balance

    strict = load_hierarchy(hierarchy)
    weighted = weighted_hierarchy(strict, priority_ratio, hard_constraints)
    if int(replay_stride) < 1:
        raise ValueError(f"replay_stride must be >= 1, got {replay_stride}")
    cases = comparison_cases(short, hierarchy, ideal_loop, overrides)
    total, done = 2 * len(cases), 0
    summary = {"experiment": "compare", "hierarchy": strict.name,
               "weighted_hierarchy": weighted.to_dict(), "priority_ratio": priority_ratio,
               "hard_constraints": hard_constraints, "task_order": strict.task_names(),
               "loop": "ideal_loop" if ideal_loop else "full_chain",
               "task_levels": {e.name: i + 1 for i, level in enumerate(strict.levels)
                               for e in level.tasks},
               "cases": {}, "series": {}}
    with tempfile.TemporaryDirectory() as folder:
        weighted_path = save_hierarchy(weighted, Path(work_dir or folder) / f"{weighted.name}.yaml")
        for case in cases:
            runs = {}
            for label, name in (("cascade", hierarchy), ("weighted", str(weighted_path))):
                scenario = dataclasses.replace(case.scenario, controller=dataclasses.replace(
                    case.scenario.controller, hierarchy=name))
                runs[label] = run_balance(scenario)
                done += 1
                if progress is not None:
                    progress(done, total, f"{case.name} / {label}")
            summary["cases"][case.name], summary["series"][case.name] = _compare_case(
                strict, runs, replay_stride)
    return summary


def _compare_case(strict, runs, replay_stride):
    controllers = {label: run.simulation.controller for label, run in runs.items()}
    # replay at the cascade's states
    cascade = runs["cascade"]
    X = cascade.simulation.loggers["robot_state"].FindLog(cascade.context)
    R = cascade.simulation.loggers["com_reference"].FindLog(cascade.context)
    ticks = np.arange(0, X.num_samples(), max(1, int(replay_stride)))
    states = X.data().T[ticks]
    refs = R.data().T[np.clip(np.searchsorted(R.sample_times(), X.sample_times()[ticks] - 1e-9),
                              0, R.num_samples() - 1)]
    replay = replay_violations(strict, controllers, states, refs)
    case_summary = {}
    for label, run in runs.items():
        s = run.summary
        case_summary[label] = {
            "survived": s["survived"],
            "max_com_deviation_m": s["max_com_deviation_m"],
            "final_com_error_m": s["final_com_error_m"],
            "controller_tick_ms": _stats(run.simulation.controller.profiler.wall_times() * 1e3),
            "controller_tick_cpu_ms": _stats(run.simulation.controller.profiler.cpu_times() * 1e3),
            "controller_status_counts": s["controller_status_counts"],
            "replay_solve_ms": _stats(replay[label]["solve_ms"]),
            "task_violation_mean": {t: float(np.mean(replay[label][t]))
                                    for t in strict.task_names() if t in replay[label]},
            "task_violation_max": {t: float(np.max(replay[label][t]))
                                   for t in strict.task_names() if t in replay[label]},
        }
        error = np.linalg.norm(run.log.com - run.log.com_reference, axis=1)
        case_summary[label]["com_rmse_m"] = float(np.sqrt(np.mean(error**2)))
    case_summary["replay_ticks"] = int(len(ticks))
    case_summary["replay_times_s"] = X.sample_times()[ticks].tolist()
    series = {
        label: {"tick_time_s": runs[label].simulation.controller.profiler.times,
                "tick_wall_ms": (runs[label].simulation.controller.profiler.wall_times()
                                 * 1e3).tolist(),
                "violations": {t: replay[label][t].tolist() for t in strict.task_names()
                               if t in replay[label]}}
        for label in runs}
    return case_summary, series


def save_hierarchy(hierarchy: Hierarchy, path) -> Path:
    """Write ``hierarchy`` as a hierarchy YAML file (loadable by `load_hierarchy`)."""
    from pydrake.common.yaml import yaml_dump_typed
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml_dump_typed(hierarchy.to_config()))
    return path


def plot_comparison(summary: dict, path, dpi: int = 130) -> Path:
    """Per case: (top) controller time per tick of both formulations; (bottom) the
    violation of each task (by priority) under both, at the replayed states."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(summary["cases"])
    from hid_drake.experiments.plots import log_bars_with_floor
    fig, axes = plt.subplots(2, len(cases), figsize=(6.5 * len(cases), 7.5), squeeze=False,
                             layout="constrained")
    colors = {"cascade": "tab:blue", "weighted": "tab:orange"}
    tasks = summary["task_order"]
    levels = summary["task_levels"]
    for col, case in enumerate(cases):
        top, bottom = axes[0, col], axes[1, col]
        for label, series in summary["series"][case].items():
            t, ms = np.asarray(series["tick_time_s"]), np.asarray(series["tick_wall_ms"])
            top.plot(t, ms, lw=0.4, alpha=0.35, color=colors[label])
            window = min(50, max(1, len(ms)))
            smooth = np.convolve(ms, np.ones(window) / window, mode="same")
            top.plot(t, smooth, lw=1.5, color=colors[label],
                     label=f"{label}: mean {summary['cases'][case][label]['controller_tick_ms']['mean']:.2f}"
                           f" ms (line: 50-tick mean)")
        top.set_ylabel("controller tick [ms] (wall)")
        top.set_xlabel("time [s]")
        top.set_title(f"{case}: time per tick", fontsize=9)
        # below the axes: the tick traces fill the panel
        top.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2)
        x = np.arange(len(tasks))
        width = 0.38
        for k, label in enumerate(("cascade", "weighted")):
            means = [summary["cases"][case][label]["task_violation_mean"].get(t, np.nan)
                     for t in tasks]
            log_bars_with_floor(bottom, x + (k - 0.5) * width, means, width, floor=1e-12,
                                color=colors[label], label=label)
        bottom.set_yscale("log")
        bottom.set_xticks(x)
        bottom.set_xticklabels([f"{t}\n(priority {levels[t]})" for t in tasks], rotation=60,
                               ha="right", fontsize=7)
        bottom.set_ylabel("mean violation (task units)")
        bottom.set_title(f"{case}: violation of each task at the same states\n(hatched: "
                         f"below 1e-12, 0 included, drawn at 1e-12)", fontsize=9)
        bottom.legend(fontsize=7)
    fig.suptitle(f"Strict cascade vs one weighted QP ({summary['hierarchy']}, "
                 f"{summary['priority_ratio']:g} per priority, "
                 f"{'hard' if summary['hard_constraints'] else 'soft'} physical constraints)",
                 fontsize=10)
    return save_figure(fig, path, dpi)


def write_comparison_outputs(summary: dict, output_dir) -> list[Path]:
    """compare.png and summary.json (without the time series) into ``output_dir``."""
    out = output_folder(output_dir)
    return [plot_comparison(summary, out / "compare.png"),
            write_summary({k: v for k, v in summary.items() if k != "series"}, out)]
