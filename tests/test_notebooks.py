"""Every notebook runs top to bottom (in its short test mode) and its metrics hold."""

from __future__ import annotations

import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def _summary(folder: Path, relative: str) -> dict:
    return json.loads((folder / relative).read_text())


def check_balance(folder):
    assert _summary(folder, "balance_output/summary.json")["survived"]


def check_tracking(folder):
    s = _summary(folder, "tracking_output/summary.json")
    # the full chain (the notebook's default): within the paper's 9.4 mm (vertical motion)
    assert s["survived"] and s["com_rmse_m"] < 9.4e-3


def check_envelope(folder):
    s = _summary(folder, "envelope_output/summary.json")
    assert (s["results"]["hid"]["0"]["max_survived_force_n"]
            > s["results"]["baseline"]["0"]["max_survived_force_n"])


def check_compare(folder):
    s = _summary(folder, "compare_output/summary.json")
    for case in s["cases"].values():
        assert case["cascade"]["survived"] and case["weighted"]["survived"]
        assert (case["cascade"]["task_violation_mean"]["center_of_mass"]
                < case["weighted"]["task_violation_mean"]["center_of_mass"])


def check_scenes(folder):
    for name in ("block", "rolling_platform", "balance_board_lateral", "balance_board_sagittal"):
        s = _summary(folder, f"scenes_output/{name}/summary.json")
        assert s["survived"] and s["feet_stationary"] and s["min_cop_margin_m"] > 0


def check_model_error(folder):
    s = _summary(folder, "model_error_output/summary.json")
    assert s["balance_holds_with_model_error"]
    assert s["loaded_cop_error_mean_m"] < 0.02      # the paper: about 2 cm


def check_stepping(folder):
    s = _summary(folder, "stepping_output/summary.json")
    assert s["survived"] and s["steps_completed"] == s["steps_planned"] == 1
    assert s["max_stance_slip_m"] < 1e-3


def check_sweep(folder):
    s = _summary(folder, "sweep_output/summary.json")
    assert s["num_trials"] == len(s["trials"]) == 4 and s["num_survived"] == 4
    assert all(t["simulated_time_s"] > 0.59 for t in s["trials"])
    assert (folder / "sweep_output" / "sweep.png").stat().st_size > 0


CHECKS = {"balance": check_balance, "tracking": check_tracking, "envelope": check_envelope,
          "compare": check_compare, "scenes": check_scenes, "stepping": check_stepping,
          "model_error": check_model_error, "sweep": check_sweep}


def test_there_are_notebooks():
    assert NOTEBOOKS
    assert {p.stem for p in NOTEBOOKS} == set(CHECKS)


#: Notebooks whose short mode takes ~10 s or more each (their experiment functions have
#: fast tests of their own in test_compare, test_envelope, test_scenes, test_stepping,
#: test_model_error): slow.
SLOW_NOTEBOOKS = {"compare", "envelope", "scenes", "stepping", "model_error", "sweep"}


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW_NOTEBOOKS
                                  else p for p in NOTEBOOKS], ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("HID_DRAKE_NOTEBOOK_TEST", "1")
    notebook = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code"), \
        "notebooks are saved without outputs"
    client = NotebookClient(notebook, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for cell in notebook.cells if cell.cell_type == "code"
              for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            if output.get("output_type") == "stream":
                # progress is one line updated in place (a display), not "\r" lines that
                # a saved notebook keeps as blank outputs
                assert "\r" not in output["text"], output["text"][:200]
                assert output["text"].strip(), "a blank output"
    CHECKS[path.stem](tmp_path)
