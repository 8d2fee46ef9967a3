"""``hid-drake report``: the latest summary.json of every experiment under an output
root, as one markdown table of our numbers next to the paper's.

Each ``summary.json`` (written by ``hid-drake balance``, ``track``, ``step``,
``envelope``, ``compare``) says which experiment it is (``"experiment"``; a balance summary
without the key counts as "balance"). Runs of the same kind (same experiment and
variant: the tracking motion, the balance scene / controller / push, ...) are
represented by the most recently written one.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

__all__ = ["PAPER", "collect_summaries", "report_rows", "report_markdown"]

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


def _variant(summary: dict) -> tuple[str, str]:
    experiment = summary.get("experiment", "balance")
    if experiment == "tracking":
        return experiment, summary.get("motion", "")
    if experiment in ("balance", "balance_scene"):
        scenario = summary.get("scenario", {})
        pushes = scenario.get("pushes", [])
        push = ", ".join(f"{p['force']:g} N at {p['direction_deg']:g} deg for {p['duration']:g} s"
                         for p in pushes) or "no push"
        scene = summary.get("scene") or scenario.get("scene") or "flat"
        return experiment, f"{scene}, {scenario.get('controller', 'hid')}, {push}"
    if experiment == "stepping":
        return experiment, f"{summary.get('robot', '')}, {len(summary.get('steps', []))} steps"
    if experiment == "compare":
        return experiment, f"{summary.get('hierarchy', '')}, " + \
            ("hard constraints" if summary.get("hard_constraints", True) else "all soft")
    return experiment, ""


def collect_summaries(root) -> dict:
    """(experiment, variant) -> (path, summary) of the newest summary.json of each kind
    under ``root`` (searched recursively). Unreadable files are skipped."""
    found = {}
    for path in sorted(Path(root).expanduser().rglob("summary.json")):
        try:
            summary = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if not isinstance(summary, dict):
            continue
        key = _variant(summary)
        mtime = path.stat().st_mtime
        if key not in found or mtime > found[key][0]:
            found[key] = (mtime, path, summary)
    return {key: (path, summary) for key, (_, path, summary) in found.items()}


def _mm(value) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value * 1e3:.2f} mm"


def _ms(stats, key="mean") -> str:
    if not stats or stats.get(key) is None:
        return "n/a"
    return f"{stats[key]:.3f} ms"


def report_rows(summaries: dict) -> list[tuple[str, str, str, str]]:
    """(experiment, metric, ours, paper) rows from `collect_summaries`' result."""
    rows = []
    for (experiment, variant), (path, s) in sorted(summaries.items()):
        where = f"{experiment} ({variant})" if variant else experiment
        if experiment == "tracking":
            rows.append((where, "CoM position RMSE, vertical", _mm(s.get("com_vertical_rmse_m")),
                         PAPER["tracking_rmse_vertical"].get(variant, "")))
            rows.append((where, "CoM position RMSE, 3-D", _mm(s.get("com_rmse_m")), ""))
            rows.append((where, "CoM velocity RMSE, 3-D",
                         f"{s['com_velocity_rmse_mps'] * 1e3:.2f} mm/s"
                         if s.get("com_velocity_rmse_mps") is not None else "n/a", ""))
            tick, cpu = s.get("controller_tick_ms", {}), s.get("controller_tick_cpu_ms", {})
            rows.append((where, "controller tick (wall), mean / sd",
                         f"{_ms(tick)} / {_ms(tick, 'sd')}", PAPER["tracking_tick"]))
            rows.append((where, "controller tick (thread CPU), mean", _ms(cpu), ""))
            rows.append((where, "survived", str(s.get("survived")), "yes"))
        elif experiment in ("balance", "balance_scene"):
            rows.append((where, "survived", str(s.get("survived")), PAPER["balance_survival"]
                         if experiment == "balance" else PAPER["scene"]))
            recovery = s.get("recovery_time_s")
            rows.append((where, "max CoM deviation / recovery time",
                         f"{_mm(s.get('max_com_deviation_m'))} / "
                         f"{'n/a' if recovery is None else f'{recovery:.2f} s'}", ""))
            rows.append((where, "min CoP margin to the sole edge", _mm(s.get("min_cop_margin_m")),
                         PAPER["cop_margin"]))
            rows.append((where, "CoP prediction error, max / mean (loaded feet)",
                         f"{_mm(s.get('max_cop_prediction_error_m'))} / "
                         f"{_mm(s.get('mean_cop_prediction_error_m'))}", PAPER["cop_prediction"]))
            slip = s.get("max_sole_slip_on_support_m", s.get("max_sole_slip_m"))
            rows.append((where, "max sole slip" + (" on its support"
                                                  if "max_sole_slip_on_support_m" in s else ""),
                         _mm(slip), "no slip (soles fixed)"))
            rows.append((where, "controller tick (wall), median / p99",
                         f"{_ms(s.get('controller_tick_ms'), 'median')} / "
                         f"{_ms(s.get('controller_tick_ms'), 'p99')}", PAPER["balance_tick"]))
        elif experiment == "stepping":
            rows.append((where, "steps completed / survived",
                         f"{s.get('steps_completed')}/{s.get('steps_planned')} / {s.get('survived')}",
                         PAPER["stepping"]))
            rows.append((where, "landing error max / stance slip max",
                         f"{_mm(s.get('max_landing_error_m'))} / {_mm(s.get('max_stance_slip_m'))}", ""))
            timing = s.get("timing", {})
            for name in ("full", "decomposed"):
                cpu = timing.get(name, {}).get("cpu_ms", {}).get("all")
                if cpu:
                    rows.append((where, f"{name} formulation, tick (thread CPU) median / p99 / max",
                                 f"{_ms(cpu, 'median')} / {_ms(cpu, 'p99')} / {_ms(cpu, 'max')}", ""))
            r = timing.get("reduction")
            if r:
                rows.append((where, "reduction by the decomposition, worst case / p99 / median",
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
                rows.append((where, f"largest survived impulse ({duration:g} s push), "
                                    f"{direction} deg", ", ".join(cells), PAPER["envelope"]))
        elif experiment == "compare":
            for case, c in s.get("cases", {}).items():
                cascade, weighted = c.get("cascade", {}), c.get("weighted", {})
                rows.append((where, f"{case}: tick (wall) mean, cascade / weighted",
                             f"{_ms(cascade.get('controller_tick_ms'))} / "
                             f"{_ms(weighted.get('controller_tick_ms'))}", PAPER["compare"]))
                rows.append((where, f"{case}: survived, cascade / weighted",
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
                    rows.append((where, f"{case}: mean violation of {task} (priority {level}), "
                                        f"cascade / weighted", f"{vc:.2e} / {vw:.2e}", ""))
                if quiet:
                    rows.append((where, f"{case}: tasks violated by less than 1e-9 in both",
                                 ", ".join(quiet), ""))
    return rows


def report_markdown(root) -> str:
    """The markdown report of the latest summaries under ``root``."""
    summaries = collect_summaries(root)
    lines = ["# hid_drake: our numbers next to the paper's", "",
             f"Latest summary.json of each experiment under `{root}` "
             f"({len(summaries)} found).", ""]
    if not summaries:
        lines.append("No summaries found: run `hid-drake balance`, `track`, `envelope` or "
                     "`compare` with `--output-dir` under this folder first.")
        return "\n".join(lines) + "\n"
    lines += ["| experiment | metric | ours | paper |", "|---|---|---|---|"]
    for experiment, metric, ours, paper in report_rows(summaries):
        lines.append(f"| {experiment} | {metric} | {ours} | {paper} |")
    lines += ["", "Sources:", ""]
    for (experiment, variant), (path, _) in sorted(summaries.items()):
        lines.append(f"- {experiment}{' (' + variant + ')' if variant else ''}: `{path}`")
    return "\n".join(lines) + "\n"
