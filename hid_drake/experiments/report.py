"""``hid-drake report``: every run under an output root, listed under its experiment,
with our numbers next to the paper's (markdown).

A run is a folder with a ``manifest.json`` (`hid_drake.experiments.outputs`: written by
every ``hid-drake`` command that writes outputs); the manifest says which experiment
ran (``"experiment"``, the command) and how it ended, and the ``summary.json`` beside it
has the numbers. Nothing is guessed from file or folder names: a folder with a
``summary.json`` but no manifest (an older version's output, a copy) is listed as
unknown, without metrics.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from hid_drake.experiments.outputs import format_length, run_folders

__all__ = ["PAPER", "EXPERIMENT_TITLES", "Run", "collect_runs", "summary_rows", "report_markdown"]

#: What the paper reports (Herzog et al. 2014), by the metric it is compared with.
PAPER = {
    "tracking_rmse_vertical": {"vertical": "0.0094 m (Fig. 6a)",
                               "forward_vertical": "0.0058 m (Fig. 6b)"},
    "tracking_tick": "0.9 ms mean, sd 0.045 ms (Sect. IV-C, i7-2600)",
    "balance_tick": "about 0.4 ms (Sect. IV-B)",
    "cop_prediction": "within 2 cm (Fig. 4)",
    "cop_margin": "CoPs inside the support polygons",
    "balance_survival": "recovers; [8] fell under pushes the HID absorbed",
    "scene": "feet flat and stationary, CoPs inside with a margin (Sect. IV-B)",
    "envelope": "no numbers: the HID absorbed pushes under which [8] fell",
    "compare": "no numbers: 'a speed comparison would be very interesting' (Sect. V-B)",
    "stepping_reduction": "about 40 % in the worst case (Fig. 3, i7-2600)",
    "stepping": "25-DoF humanoid steps in simulation (Sect. III)",
}


#: The experiments (commands) in the order of the report, with their section titles.
EXPERIMENT_TITLES = {
    "balance": "balance (Sect. IV-B, Fig. 4; scenes: Fig. 5)",
    "lcm-loopback": "balance through LCM (one process)",
    "track": "CoM tracking (Sect. IV-C, Table III, Fig. 6)",
    "step": "stepping (Table I, Fig. 3)",
    "envelope": "push-survival envelope, HID vs [8]",
    "compare": "strict cascade vs one weighted QP (Sect. V-B)",
    "model-error": "a wrong controller model (Sect. III-C)",
}


@dataclass
class Run:
    """One run folder: its manifest (None: an unknown folder) and summary (None: none, or
    unreadable)."""
    folder: Path
    manifest: dict | None
    summary: dict | None

    @property
    def experiment(self) -> str | None:
        return None if self.manifest is None else self.manifest["experiment"]

    @property
    def status(self) -> str:
        if self.manifest is None:
            return "unknown: no manifest.json (an older version's output, or a copy)"
        code = self.manifest.get("exit_status")
        if code is None:
            return "running, or stopped without finishing its manifest"
        return f"exit {code}: {self.manifest.get('exit_meaning', '')}"


def _read_summary(folder: Path) -> dict | None:
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def collect_runs(root) -> list[Run]:
    """Every run folder under ``root`` (oldest first), then every folder that has a
    summary.json but no manifest (not inside a run folder) as an unknown one."""
    runs = [Run(folder, manifest, _read_summary(folder)) for folder, manifest in run_folders(root)]
    known = {run.folder.resolve() for run in runs}
    for path in sorted(Path(root).expanduser().rglob("summary.json")):
        folder = path.parent.resolve()
        if folder in known or any(parent in known for parent in folder.parents):
            continue
        runs.append(Run(path.parent, None, _read_summary(path.parent)))
    return runs


def _mm(value) -> str:
    return format_length(value)


def _ms(stats, key="mean") -> str:
    if not stats or stats.get(key) is None:
        return "n/a"
    return f"{stats[key]:.3f} ms"


def _variant(experiment: str, s: dict) -> str:
    """What the summary says this run was (shown next to the run's folder)."""
    if experiment == "track":
        return str(s.get("motion", ""))
    if experiment in ("balance", "lcm-loopback", "model-error"):
        scenario = s.get("scenario", {})
        pushes = scenario.get("pushes", [])
        push = ", ".join(f"{p['force']:g} N at {p['direction_deg']:g} deg for {p['duration']:g} s"
                         for p in pushes) or "no push"
        scene = s.get("scene") or scenario.get("scene") or "flat"
        if experiment == "model-error":
            return ""
        return (f"{scenario.get('robot', '')}, {scene}, {scenario.get('controller', 'hid')}, "
                f"{push}; {s.get('actuation', '?')} actuation, {s.get('estimator', '?')} estimator")
    if experiment == "step":
        return f"{s.get('robot', '')}, {len(s.get('steps', []))} steps"
    if experiment == "compare":
        return f"{s.get('hierarchy', '')}, " + \
            ("hard constraints" if s.get("hard_constraints", True) else "all soft")
    return ""


def summary_rows(experiment: str, s: dict) -> list[tuple[str, str, str]]:
    """(metric, ours, paper) rows of the summary ``s`` of a run of ``experiment`` (a
    command name of the manifest)."""
    rows = []
    if experiment == "track":
        rows.append(("CoM position RMSE, vertical", _mm(s.get("com_vertical_rmse_m")),
                     PAPER["tracking_rmse_vertical"].get(s.get("motion"), "")))
        rows.append(("CoM position RMSE, 3-D", _mm(s.get("com_rmse_m")), ""))
        rows.append(("CoM velocity RMSE, 3-D",
                     f"{s['com_velocity_rmse_mps'] * 1e3:.2f} mm/s"
                     if s.get("com_velocity_rmse_mps") is not None else "n/a", ""))
        tick, cpu = s.get("controller_tick_ms", {}), s.get("controller_tick_cpu_ms", {})
        rows.append(("controller tick (wall), mean / sd",
                     f"{_ms(tick)} / {_ms(tick, 'sd')}", PAPER["tracking_tick"]))
        rows.append(("controller tick (thread CPU), mean", _ms(cpu), ""))
        rows.append(("survived", str(s.get("survived")), "yes"))
    elif experiment in ("balance", "lcm-loopback"):
        survived = str(s.get("survived"))
        if s.get("survival_judged") is False:
            survived = (f"not judged: the record ends {s.get('time_after_last_push_s', 0):.2f} s "
                        f"after the last push (fallen: {not s.get('survived')})")
        rows.append(("survived", survived, PAPER["scene"]
                     if s.get("experiment") == "balance_scene" else PAPER["balance_survival"]))
        recovery = s.get("recovery_time_s")
        rows.append(("max CoM deviation / recovery time",
                     f"{_mm(s.get('max_com_deviation_m'))} / "
                     f"{'n/a' if recovery is None else f'{recovery:.2f} s'}", ""))
        rows.append(("min CoP margin to the sole edge", _mm(s.get("min_cop_margin_m")),
                     PAPER["cop_margin"]))
        rows.append(("CoP prediction error, max / mean (loaded feet)",
                     f"{_mm(s.get('max_cop_prediction_error_m'))} / "
                     f"{_mm(s.get('mean_cop_prediction_error_m'))}", PAPER["cop_prediction"]))
        slip = s.get("max_sole_slip_on_support_m", s.get("max_sole_slip_m"))
        rows.append(("max sole slip" + (" on its support"
                                              if "max_sole_slip_on_support_m" in s else ""),
                     _mm(slip), "no slip (soles fixed)"))
        rows.append(("controller tick (wall), median / p99",
                     f"{_ms(s.get('controller_tick_ms'), 'median')} / "
                     f"{_ms(s.get('controller_tick_ms'), 'p99')}", PAPER["balance_tick"]))
    elif experiment == "step":
        rows.append(("steps completed / survived",
                     f"{s.get('steps_completed')}/{s.get('steps_planned')} / {s.get('survived')}",
                     PAPER["stepping"]))
        rows.append(("landing error max / stance slip max",
                     f"{_mm(s.get('max_landing_error_m'))} / {_mm(s.get('max_stance_slip_m'))}", ""))
        timing = s.get("timing", {})
        for name in ("full", "decomposed"):
            cpu = timing.get(name, {}).get("cpu_ms", {}).get("all")
            if cpu:
                rows.append((f"{name} formulation, tick (thread CPU) median / p99 / max",
                             f"{_ms(cpu, 'median')} / {_ms(cpu, 'p99')} / {_ms(cpu, 'max')}", ""))
        r = timing.get("reduction")
        if r:
            rows.append(("reduction by the decomposition, worst case / p99 / median",
                         f"{100 * r['worst_case_cpu']:.0f} % / {100 * r['p99_cpu']:.0f} % / "
                         f"{100 * r['median_cpu']:.0f} %", PAPER["stepping_reduction"]))
    elif experiment == "envelope":
        results = s.get("results", {})
        duration = s.get("settings", {}).get("push_duration", 0.1)
        for direction in sorted({d for r in results.values() for d in r}, key=float):
            cells = []
            for controller, per_direction in sorted(results.items(), reverse=True):
                e = per_direction.get(direction)
                if e is not None:
                    mark = ">=" if e.get("lower_bound_only") else ""
                    cells.append(f"{controller} {mark}{e['max_survived_impulse_ns']:.1f} N s")
            rows.append((f"largest survived impulse ({duration:g} s push), "
                                f"{direction} deg", ", ".join(cells), PAPER["envelope"]))
    elif experiment == "compare":
        for case, c in s.get("cases", {}).items():
            cascade, weighted = c.get("cascade", {}), c.get("weighted", {})
            rows.append((f"{case}: tick (wall) mean, cascade / weighted",
                         f"{_ms(cascade.get('controller_tick_ms'))} / "
                         f"{_ms(weighted.get('controller_tick_ms'))}", PAPER["compare"]))
            rows.append((f"{case}: survived, cascade / weighted",
                         f"{cascade.get('survived')} / {weighted.get('survived')}", ""))
            quiet = []
            for task in s.get("task_order", []):
                vc = cascade.get("task_violation_mean", {}).get(task)
                vw = weighted.get("task_violation_mean", {}).get(task)
                if vc is None or vw is None:
                    continue
                if max(vc, vw) < 1e-9:
                    quiet.append(task)
                    continue
                level = s.get("task_levels", {}).get(task, "?")
                rows.append((f"{case}: mean violation of {task} (priority {level}), "
                                    f"cascade / weighted", f"{vc:.2e} / {vw:.2e}", ""))
            if quiet:
                rows.append((f"{case}: tasks violated by less than 1e-9 in both",
                             ", ".join(quiet), ""))
    elif experiment == "model-error":
        for label, run in s.get("runs", {}).items():
            e = run.get("loaded_cop_prediction_error", {})
            rows.append((f"{label}: survived / max CoM deviation",
                         f"{run.get('survived')} / {_mm(run.get('max_com_deviation_m'))}",
                         PAPER["balance_survival"] if label == "model_error" else ""))
            rows.append((f"{label}: CoP prediction error on loaded feet, mean / p95 / max",
                         " / ".join(_mm(e.get(k)) for k in ("mean_m", "p95_m", "max_m")),
                         PAPER["cop_prediction"]))
    return rows


def report_markdown(root) -> str:
    """The markdown report of every run under ``root``: one section per experiment, each
    run with its folder, what ran, how it ended and its metrics; unknown folders last."""
    runs = collect_runs(root)
    lines = ["# hid_drake: our numbers next to the paper's", "",
             f"Runs under `{root}`: {sum(r.manifest is not None for r in runs)} with a manifest, "
             f"{sum(r.manifest is None for r in runs)} unknown.", ""]
    if not runs:
        lines.append("No runs found: run `hid-drake balance`, `track`, `step`, `envelope`, "
                     "`compare` or `model-error` with `--output-dir` set to this folder first.")
        return "\n".join(lines) + "\n"
    experiments = list(EXPERIMENT_TITLES) + sorted(
        {r.experiment for r in runs if r.experiment is not None} - set(EXPERIMENT_TITLES))
    for experiment in experiments:
        mine = [r for r in runs if r.experiment == experiment]
        if not mine:
            continue
        lines += [f"## {EXPERIMENT_TITLES.get(experiment, experiment)}", ""]
        for run in mine:
            variant = "" if run.summary is None else _variant(experiment, run.summary)
            lines.append(f"### `{run.folder.name}`" + (f": {variant}" if variant else ""))
            lines += ["", f"{run.status}; started {run.manifest.get('started_utc')}; "
                          f"`{' '.join(run.manifest.get('command_line', []))}`", ""]
            if run.summary is None:
                lines += ["No summary.json in this folder.", ""]
                continue
            lines += ["| metric | ours | paper |", "|---|---|---|"]
            lines += [f"| {metric} | {ours} | {paper} |"
                      for metric, ours, paper in summary_rows(experiment, run.summary)]
            lines.append("")
    unknown = [r for r in runs if r.manifest is None]
    if unknown:
        lines += ["## unknown folders (no manifest.json: not reported)", ""]
        lines += [f"- `{r.folder}`" for r in unknown]
        lines.append("")
    return "\n".join(lines)
