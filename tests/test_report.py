"""hid-drake report: the latest summaries as one markdown table next to the paper's."""

from __future__ import annotations

import json
import os

from hid_drake.cli import main as cli_main
from hid_drake.experiments.report import collect_summaries, report_markdown


def _write(path, summary, mtime):
    path.mkdir(parents=True, exist_ok=True)
    (path / "summary.json").write_text(json.dumps(summary))
    os.utime(path / "summary.json", (mtime, mtime))


def _tracking(rmse):
    return {"experiment": "tracking", "motion": "vertical", "com_vertical_rmse_m": rmse,
            "com_rmse_m": rmse, "com_velocity_rmse_mps": 0.002, "survived": True,
            "controller_tick_ms": {"mean": 1.5, "sd": 0.2}, "controller_tick_cpu_ms": {"mean": 1.4}}


def test_latest_summary_of_each_kind_next_to_the_papers_numbers(tmp_path):
    _write(tmp_path / "old" / "track", _tracking(0.0123), 1000.0)
    _write(tmp_path / "new" / "track", _tracking(0.0042), 2000.0)
    _write(tmp_path / "push", {"survived": True, "max_com_deviation_m": 0.02,
                               "recovery_time_s": 0.8, "min_cop_margin_m": 0.01,
                               "max_cop_prediction_error_m": 0.015,
                               "mean_cop_prediction_error_m": 0.003, "max_sole_slip_m": 1e-4,
                               "controller_tick_ms": {"median": 0.5, "p99": 1.0},
                               "scenario": {"controller": "hid", "pushes": [
                                   {"force": 100.0, "direction_deg": 0.0, "duration": 0.1}]}},
           1500.0)
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "summary.json").write_text("{not json")
    found = collect_summaries(tmp_path)
    assert set(found) == {("tracking", "vertical"), ("balance", "flat, hid, 100 N at 0 deg for 0.1 s")}
    assert found[("tracking", "vertical")][1]["com_vertical_rmse_m"] == 0.0042
    text = report_markdown(tmp_path)
    assert "| tracking (vertical) | CoM position RMSE, vertical | 4.20 mm | 0.0094 m (Fig. 6a) |" in text
    assert "1.500 ms / 0.200 ms" in text and "0.9 ms mean, sd 0.045 ms" in text
    assert "15.00 mm / 3.00 mm | within 2 cm (Fig. 4)" in text
    assert "12.30 mm" not in text      # the older tracking run is not reported


def test_cli_report(tmp_path, capsys):
    _write(tmp_path / "t", _tracking(0.005), 1000.0)
    assert cli_main(["report", str(tmp_path)]) == 0
    assert "5.00 mm" in capsys.readouterr().out
    assert (tmp_path / "report.md").read_text().startswith("# hid_drake")
    assert cli_main(["report", str(tmp_path / "missing")]) == 2
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli_main(["report", str(empty)]) == 0
    assert "No summaries found" in capsys.readouterr().out


def test_stepping_summary_rows(tmp_path):
    cpu = {"median": 1.6, "p99": 2.1, "max": 3.0}
    _write(tmp_path / "step", {
        "experiment": "stepping", "robot": "humanoid25", "steps": [{}, {}], "survived": True,
        "steps_completed": 2, "steps_planned": 2, "max_landing_error_m": 7e-4,
        "max_stance_slip_m": 2e-4,
        "timing": {"full": {"cpu_ms": {"all": dict(cpu, max=5.0)}}, "decomposed": {"cpu_ms": {"all": cpu}},
                   "reduction": {"worst_case_cpu": 0.4, "p99_cpu": 0.125, "median_cpu": 0.1}}}, 1000.0)
    text = report_markdown(tmp_path)
    assert "| stepping (humanoid25, 2 steps) | steps completed / survived | 2/2 / True |" in text
    assert "40 % / 12 % / 10 % | about 40 % in the worst case" in text
    assert "1.600 ms / 2.100 ms / 5.000 ms" in text
