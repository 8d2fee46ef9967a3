"""The CoM tracking experiment (Sect. IV-C, Table III, Fig. 6).

The metrics are checked on signals with a known RMSE; the closed loop is
checked against the simulated plant's CoM (ground truth) and the reference
against the analytic sine.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hid_drake.cli import main as cli_main
from hid_drake.experiments.tracking import (
    TRACKING_MOTIONS,
    run_tracking,
    tick_statistics,
    tracking_metrics,
    tracking_scenario,
)
from hid_drake.diagrams.scenario import PaperEstimator
from hid_drake.experiments.outputs import latest_run_folder


def test_metrics_of_a_known_error():
    """An error a sin(w t) on z and b cos(w t) on x over whole periods:
    RMSE_z = a / sqrt 2, RMSE_x = b / sqrt 2, 3-D RMSE = sqrt((a^2 + b^2) / 2)."""
    t = np.linspace(0.0, 4.0, 40001)
    w = 2 * np.pi * 0.5
    a, b = 0.01, 0.004
    reference = np.column_stack([np.zeros_like(t), np.zeros_like(t), 0.8 + 0.03 * np.sin(w * t)])
    actual = reference + np.column_stack([b * np.cos(w * t), np.zeros_like(t), a * np.sin(w * t)])
    v_ref = np.zeros_like(reference)
    v = np.column_stack([np.zeros_like(t), np.zeros_like(t), a * w * np.cos(w * t)])
    m = tracking_metrics(t, actual, v, reference, v_ref, window=(0.0, 4.0))
    assert m["com_vertical_rmse_m"] == pytest.approx(a / np.sqrt(2), rel=1e-4)
    assert m["com_rmse_axis_m"]["x"] == pytest.approx(b / np.sqrt(2), rel=1e-4)
    assert m["com_rmse_m"] == pytest.approx(np.sqrt((a**2 + b**2) / 2), rel=1e-4)
    assert m["com_velocity_rmse_mps"] == pytest.approx(a * w / np.sqrt(2), rel=1e-4)
    # the window selects samples: the first half period only
    half = tracking_metrics(t, actual, v, reference, v_ref, window=(0.0, 1.0))
    assert half["evaluation_window_s"] == [0.0, 1.0]
    with pytest.raises(ValueError):
        tracking_metrics(t, actual, v, reference, v_ref, window=(5.0, 6.0))


def test_tick_statistics():
    s = tick_statistics([1e-3, 2e-3, 3e-3])
    assert s["mean"] == pytest.approx(2.0) and s["sd"] == pytest.approx(np.sqrt(2 / 3))
    assert tick_statistics([])["mean"] is None


def test_scenario_is_table3_with_the_papers_sine():
    for name, motion in TRACKING_MOTIONS.items():
        s = tracking_scenario(name, periods=2, ramp_periods=1)
        trajectory = s.references.com_trajectory
        assert s.controller.hierarchy_name == "table3_tracking" and not s.disturbances.pushes
        assert trajectory.amplitude == list(motion.amplitude)
        assert trajectory.frequency_hz == motion.frequency_hz
        assert s.experiment.duration == pytest.approx(trajectory.start_time + 3 / motion.frequency_hz)
        assert s.robot.crouch == motion.crouch_m
    with pytest.raises(ValueError):
        tracking_scenario("sideways")
    # the full chain unless the ideal loop is asked for
    full = tracking_scenario("vertical")
    assert (full.actuation.kind, full.estimator.kind, full.sensors.kind) == ("hydraulic", "leg_kinematics",
                                                              "realistic")
    ideal = tracking_scenario("vertical", ideal_loop=True)
    assert (ideal.actuation.kind, ideal.estimator.kind, ideal.sensors.kind) == ("ideal", "ground_truth", "ideal")
    assert tracking_scenario("vertical", ideal_loop=True, estimator=PaperEstimator()).actuation.kind == "ideal"


def test_short_tracking_run_through_the_cli(tmp_path):
    """forward_vertical, 2 s, the ideal loop (the controller alone, fast): the CoM (from
    the simulated plant) stays within 1 mm RMS of the sine, and the reference the
    controller got is the paper's sine (0.02 m forward, 0.03 m vertical, 0.3 Hz)."""
    code = cli_main(["track", "--motion", "forward_vertical", "--duration", "2.0",
                     "--ramp-periods", "0.3", "--ideal-loop", "--no-meshcat", "--quiet",
                     "--output-dir", str(tmp_path)])
    assert code == 0
    tmp_path = latest_run_folder(tmp_path)   # the run's own folder under --output-dir
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("com_rmse_m", "com_velocity_rmse_mps", "controller_tick_ms", "survived",
                "controller_tick_cpu_ms", "paper"):
        assert key in s
    assert s["survived"] and s["survival_judged"]
    assert s["com_rmse_m"] < 1e-3 and s["com_velocity_rmse_mps"] < 5e-3
    assert s["max_sole_slip_m"] < 1e-3 and s["min_cop_margin_m"] > -1e-4
    assert s["controller_status_counts"]["OK"] == 2000
    assert set(s["controller_tick_ms"]) >= {"mean", "sd", "median", "p99", "max"}
    assert (tmp_path / "fig6.png").stat().st_size > 1000
    # the logged reference against the analytic sine (after the 1 s fade-in: t >= 1.5 s)
    with np.load(tmp_path / "log.npz") as log:
        t, ref = log["time"], log["com_reference"]
    late = t >= 1.5
    w = 2 * np.pi * 0.3
    expected = ref[0] + np.outer(np.sin(w * (t[late] - 0.5)), [0.02, 0.0, 0.03])
    np.testing.assert_allclose(ref[late], expected, atol=1e-9)


def test_cli_rejects_bad_tracking_options(tmp_path, capsys):
    assert cli_main(["track", "--motion", "sideways", "--output-dir", str(tmp_path)]) == 2
    assert "--motion" in capsys.readouterr().err
    assert cli_main(["track", "--periods", "-1", "--output-dir", str(tmp_path)]) == 2
    assert cli_main(["track", "--hierarchy", "nope", "--no-meshcat",
                     "--output-dir", str(tmp_path)]) == 2


@pytest.mark.slow
@pytest.mark.parametrize("motion", ["vertical", "forward_vertical"])
def test_full_tracking_runs_beat_the_papers_rmse(motion):
    """The paper's runs (one period of fade-in, two periods measured) on the full chain
    (hydraulics, the Eq. 15 loop, realistic sensors, the estimator) track within the
    robot's RMSE, settled (no oscillation) with the torques tracked; the ideal loop (the
    controller alone) tracks better still: the chain's own share of the error is
    measured, not assumed."""
    full = run_tracking(motion, periods=2.0, ramp_periods=1.0).summary
    ideal = run_tracking(motion, periods=2.0, ramp_periods=1.0, ideal_loop=True).summary
    paper = TRACKING_MOTIONS[motion].paper_rmse_m
    assert (full["actuation"], full["estimator"], full["sensors"]) == ("hydraulic", "leg_kinematics",
                                                                      "realistic")
    assert full["survived"] and full["settled"], full["failures"]
    assert full["com_vertical_rmse_m"] < paper
    assert full["torque_tracking_rmse_nm"]["max"] < 2.0
    assert full["controller_status_counts"]["DAMPING"] == 0
    assert ideal["survived"] and ideal["com_vertical_rmse_m"] < full["com_vertical_rmse_m"]
    print(f"{motion}: vertical RMSE full chain {full['com_vertical_rmse_m'] * 1e3:.2f} mm, "
          f"ideal loop {ideal['com_vertical_rmse_m'] * 1e3:.3f} mm, paper {paper * 1e3:.1f} mm")


@pytest.mark.slow
def test_tracking_with_the_full_chain(tmp_path):
    """The CLI's default, the full chain, on forward_vertical with a whole measured
    period (half a period of fade-in): the hydraulic robot with its sensors and estimator
    follows the sine within the paper's RMSE; the torque loop's tracking and the
    estimator's error are in the summary and small."""
    code = cli_main(["track", "--motion", "forward_vertical", "--periods", "1",
                     "--ramp-periods", "0.5", "--no-meshcat", "--quiet",
                     "--output-dir", str(tmp_path)])
    assert code == 0
    s = json.loads((latest_run_folder(tmp_path) / "summary.json").read_text())
    assert (s["actuation"], s["estimator"], s["sensors"]) == ("hydraulic", "leg_kinematics",
                                                             "realistic")
    window = s["evaluation_window_s"]
    assert window[1] - window[0] == pytest.approx(1 / 0.3, abs=0.01)
    assert s["survived"] and s["settled"]
    assert s["com_rmse_m"] < TRACKING_MOTIONS["forward_vertical"].paper_rmse_m
    assert 0 < s["torque_tracking_rmse_nm"]["max"] < 2.0
    assert 0 < s["estimator_velocity_rmse_mps"] < 0.01
