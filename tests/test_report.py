"""hid-drake report: every run folder (manifest.json) listed under its experiment with its
own numbers next to the paper's; folders without a manifest listed as unknown."""

from __future__ import annotations

import datetime
import json

import pytest

from hid_drake.cli import main as cli_main
from hid_drake.experiments.outputs import new_run_folder, write_manifest, write_summary
from hid_drake.experiments.outputs import format_length
from hid_drake.experiments.report import collect_runs, report_markdown

T0 = datetime.datetime(2026, 12, 20, 1, 0, 0, tzinfo=datetime.timezone.utc)


def _run(root, experiment, variant, summary, minute, exit_status=0):
    now = T0 + datetime.timedelta(minutes=minute)
    folder = new_run_folder(root, experiment, variant, now=now)
    write_manifest(folder, {"manifest_version": 1, "experiment": experiment, "variant": variant,
                            "command_line": ["hid-drake", experiment],
                            "started_utc": now.isoformat(), "exit_status": exit_status,
                            "exit_meaning": "completed"})
    if summary is not None:
        write_summary(summary, folder)
    return folder


def _tracking(rmse):
    return {"experiment": "tracking", "motion": "vertical", "com_vertical_rmse_m": rmse,
            "com_rmse_m": rmse, "com_velocity_rmse_mps": 0.002, "survived": True,
            "controller_tick_ms": {"mean": 1.5, "sd": 0.2}, "controller_tick_cpu_ms": {"mean": 1.4}}


def _balance(**extra):
    return {"experiment": "balance", "survived": True, "survival_judged": True,
            "max_com_deviation_m": 0.02, "recovery_time_s": 0.8, "min_cop_margin_m": 0.01,
            "max_cop_prediction_error_m": 0.015, "mean_cop_prediction_error_m": 0.003,
            "max_sole_slip_m": 1e-4, "controller_tick_ms": {"median": 0.5, "p99": 1.0},
            "actuation": "hydraulic", "estimator": "leg_kinematics",
            "scenario": {"controller": "hid", "robot": "sarcos_lower_body", "pushes": [
                {"force": 100.0, "direction_deg": 0.0, "duration": 0.1}]}, **extra}


def _model_error():
    run = {"survived": True, "max_com_deviation_m": 0.031, "recovery_time_s": 0.5,
           "loaded_cop_prediction_error": {"mean_m": 0.004, "p95_m": 0.011, "max_m": 0.019}}
    return {"paper_cop_prediction_error_m": 0.02, "runs": {"perfect_model": dict(run),
                                                            "model_error": dict(run)}}


def _section(text, title_start):
    """The text of the report's section whose title starts with ``title_start``."""
    parts = text.split("\n## ")
    (section,) = [p for p in parts if p.startswith(title_start)]
    return section


def test_every_run_listed_under_its_experiment_with_its_own_numbers(tmp_path):
    old = _run(tmp_path, "track", "vertical", _tracking(0.0123), 0)
    new = _run(tmp_path, "track", "vertical", _tracking(0.0042), 1)
    push = _run(tmp_path, "balance", "flat", _balance(), 2)
    model = _run(tmp_path, "model-error", "hid", _model_error(), 3)
    text = report_markdown(tmp_path)
    tracking = _section(text, "CoM tracking")
    # both tracking runs, each with its own value, the older first
    assert tracking.index(old.name) < tracking.index("12 mm") < tracking.index(new.name) \
        < tracking.index("4.2 mm")
    assert "| CoM position RMSE, vertical | 4.2 mm | 0.0094 m (Fig. 6a) |" in tracking
    assert "1.500 ms / 0.200 ms" in tracking and "0.9 ms mean, sd 0.045 ms" in tracking
    balance = _section(text, "balance (Sect. IV-B")
    assert push.name in balance and "15 mm / 3.0 mm | within 2 cm (Fig. 4)" in balance
    assert "100 N at 0 deg for 0.1 s" in balance
    assert "| max sole slip | 100 µm |" in balance
    # the model-error summary is reported as what it is, not as a balance run
    assert model.name not in balance
    errors = _section(text, "a wrong controller model")
    assert model.name in errors
    assert "| model_error: CoP prediction error on loaded feet, mean / p95 / max | " \
           "4.0 mm / 11 mm / 19 mm | within 2 cm (Fig. 4) |" in errors


def test_folders_without_a_manifest_are_listed_as_unknown(tmp_path):
    old = tmp_path / "hid_drake_output"
    old.mkdir()
    (old / "summary.json").write_text(json.dumps(_balance(max_com_deviation_m=0.0777)))
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "summary.json").write_text("{not json")
    known = _run(tmp_path, "balance", "flat", _balance(), 0)
    runs = collect_runs(tmp_path)
    assert [(r.folder.name, r.experiment) for r in runs] == [
        (known.name, "balance"), ("broken", None), ("hid_drake_output", None)]
    text = report_markdown(tmp_path)
    unknown = _section(text, "unknown folders")
    assert "hid_drake_output" in unknown and "broken" in unknown
    assert "78 mm" not in text          # no metrics guessed for an unknown folder
    assert "1 with a manifest, 2 unknown" in text


def test_a_run_that_was_not_judged_says_so_and_has_no_recovery_time(tmp_path):
    _run(tmp_path, "balance", "flat", _balance(survival_judged=False, time_after_last_push_s=0.3,
                                               recovery_time_s=0.0), 0)
    (folder,) = [r.folder for r in collect_runs(tmp_path)]
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["recovery_time_s"] is None           # written as null, not 0.0
    text = report_markdown(tmp_path)
    assert "not judged: the record ends 0.30 s after the last push (fallen: False)" in text
    assert "20 mm / n/a" in text


def test_a_run_without_a_push_has_no_recovery_time(tmp_path):
    summary = _balance(recovery_time_s=0.0)
    summary["scenario"]["pushes"] = []
    _run(tmp_path, "balance", "block", summary, 0)
    (folder,) = [r.folder for r in collect_runs(tmp_path)]
    assert json.loads((folder / "summary.json").read_text())["recovery_time_s"] is None
    assert "| max CoM deviation / recovery time | 20 mm / n/a |" in report_markdown(tmp_path)


def test_a_run_without_summary_and_a_failed_run(tmp_path):
    _run(tmp_path, "step", "humanoid25", None, 0, exit_status=None)
    text = report_markdown(tmp_path)
    assert "running, or stopped without finishing its manifest" in text
    assert "No summary.json in this folder." in text


@pytest.mark.parametrize("meters, text", [
    (0.0042, "4.2 mm"), (0.0123, "12 mm"), (0.123, "120 mm"), (5.8e-4, "580 µm"),
    (3.1e-7, "0.31 µm"), (0.0, "0 mm"), (-0.0042, "-4.2 mm"), (None, "n/a"),
    (float("nan"), "n/a"), (0.001, "1.0 mm"), (9.96e-4, "1000 µm")])
def test_lengths_with_two_significant_digits(meters, text):
    assert format_length(meters) == text


def test_cli_report(tmp_path, capsys):
    _run(tmp_path, "track", "vertical", _tracking(0.005), 0)
    assert cli_main(["report", str(tmp_path)]) == 0
    assert "5.0 mm" in capsys.readouterr().out
    assert (tmp_path / "report.md").read_text().startswith("# hid_drake")
    assert cli_main(["report", str(tmp_path / "missing")]) == 2
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli_main(["report", str(empty)]) == 0
    assert "No runs found" in capsys.readouterr().out


def test_stepping_summary_rows(tmp_path):
    cpu = {"median": 1.6, "p99": 2.1, "max": 3.0}
    _run(tmp_path, "step", "humanoid25", {
        "experiment": "stepping", "robot": "humanoid25", "steps": [{}, {}], "survived": True,
        "steps_completed": 2, "steps_planned": 2, "max_landing_error_m": 7e-4,
        "max_stance_slip_m": 2e-4,
        "timing": {"full": {"cpu_ms": {"all": dict(cpu, max=5.0)}}, "decomposed": {"cpu_ms": {"all": cpu}},
                   "reduction": {"worst_case_cpu": 0.4, "p99_cpu": 0.125, "median_cpu": 0.1}}}, 0)
    text = report_markdown(tmp_path)
    assert "humanoid25, 2 steps" in text
    assert "| steps completed / survived | 2/2 / True |" in text
    assert "40 % / 12 % / 10 % | about 40 % in the worst case" in text
    assert "1.600 ms / 2.100 ms / 5.000 ms" in text
