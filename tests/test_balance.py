"""Closed-loop balance experiments (Sect. IV-B) in simulation.

Ground truth comes from the simulated plant (CoM, momentum, sole poses) and
its contact results (measured CoPs), never from the controller's own
predictions. The long runs are marked slow (`pytest -m "not slow"` skips them).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hid_drake.cli import main as cli_main
from hid_drake.diagrams.scenario import (IDEAL_LOOP, ControllerScenario, DisturbancesScenario,
                                         EnvironmentScenario, ExperimentScenario, HydraulicActuation,
                                         LegKinematicsEstimator, PushScenario, RealisticSensors,
                                         Scenario, load_scenario, scenario_file)
from hid_drake.experiments.balance import run_balance
from hid_drake.experiments.outputs import latest_run_folder


def run(duration, pushes=(), controller=None, environment=None, **choices):
    """The controller alone: ideal torques, true state (IDEAL_LOOP; ``choices`` replace
    them); the full chain of the robot (hydraulics, sensors, estimator) is tested in
    test_station.py. Headless, ``duration`` s, ``pushes``."""
    return run_balance(Scenario(
        **{**IDEAL_LOOP, **choices}, controller=controller or ControllerScenario(),
        environment=environment or EnvironmentScenario(),
        disturbances=DisturbancesScenario(pushes=list(pushes)),
        experiment=ExperimentScenario(duration=duration, meshcat=False)))


def only_ok_ticks(summary) -> bool:
    counts = summary["controller_status_counts"]
    return counts["OK"] > 0 and all(n == 0 for k, n in counts.items() if k != "OK")


def test_short_stand_holds_com_and_soles():
    result = run(duration=1.0)
    s = result.summary
    assert only_ok_ticks(s), s["controller_status_counts"]
    assert s["survived"]
    assert s["max_com_deviation_m"] < 0.005
    assert s["max_sole_slip_m"] < 0.002 and s["max_sole_tilt_deg"] < 1.0
    assert s["min_cop_margin_m"] > 0.0
    assert s["max_abs_torque_ratio"] <= 1.0


def test_cli_writes_summary_and_figures(tmp_path):
    code = cli_main(["balance", "--no-meshcat", "--duration", "0.4", "--push-time", "0.1",
                     "--push-force", "50", "--output-dir", str(tmp_path)])
    assert code == 0
    tmp_path = latest_run_folder(tmp_path)   # the run's own folder under --output-dir
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("survived", "max_com_deviation_m", "recovery_time_s", "min_cop_margin_m",
                "max_sole_slip_m", "max_sole_tilt_deg", "max_abs_torque_ratio", "controller_tick_ms"):
        assert key in summary
    assert set(summary["controller_tick_ms"]) == {"median", "p99", "max"}
    for name in ("fig4.png", "fig4_timeseries.png", "fig4_cops.png", "log.npz"):
        assert (tmp_path / name).stat().st_size > 1000


def test_ideal_loop_flag_and_scenes_default_to_the_full_chain():
    """--ideal-loop is the controller alone; flags given with it win; a scene runs the
    full chain unless asked (it used to default to the ideal loop)."""
    from hid_drake import cli
    from hid_drake.cli.scenario_options import scenario_from_args
    parser = cli.build_parser()
    ideal = scenario_from_args(parser.parse_args(["balance", "--no-meshcat", "--ideal-loop"]))
    assert {k: getattr(ideal, k) for k in IDEAL_LOOP} == IDEAL_LOOP
    mixed = scenario_from_args(parser.parse_args(["balance", "--no-meshcat", "--ideal-loop",
                                                  "--actuation", "hydraulic"]))
    assert (mixed.actuation.kind, mixed.estimator.kind, mixed.sensors.kind) == ("hydraulic", "ground_truth", "ideal")
    scene = scenario_from_args(parser.parse_args(["balance", "--no-meshcat", "--scene", "block"]))
    assert (scene.actuation.kind, scene.estimator.kind, scene.sensors.kind) == ("hydraulic", "leg_kinematics", "realistic")
    for command in (["track"], ["step"], ["envelope"], ["compare"], ["model-error"]):
        assert parser.parse_args(command + ["--ideal-loop"]).ideal_loop is True
        assert parser.parse_args(command).ideal_loop is False


def test_cli_rejects_bad_options(tmp_path, capsys):
    assert cli_main(["balance", "--no-meshcat", "--duration", "-1", "--output-dir", str(tmp_path)]) == 2
    assert "duration" in capsys.readouterr().err


def test_shipped_scenarios_load():
    for name in ("balance_push", "balance_constant_push"):
        scenario = load_scenario(scenario_file(name))
        assert scenario.disturbances.pushes


def test_ground_friction_below_the_controllers_lets_a_sole_slip_and_the_summary_says_so():
    """The controller plans forces inside μ = 0.5 pyramids; the default ground (0.8, with
    the soles' 1.0: 0.89 in contact) holds a 150 N forward push without a slip. A ground
    of 0.1 (0.18 in contact, below the controller's 0.5) cannot: the same push makes the
    soles slide (measured from the simulated plant's sole poses), and the summary reports
    it as a failure, not as survived. The ideal loop, explicitly: the contact is the
    plant's either way, and it keeps the fast tier fast."""
    assert Scenario().environment.friction == 0.8
    push = [PushScenario(start_time=0.3, duration=0.1, force=150.0, direction_deg=0.0)]
    grip = run(duration=1.0, pushes=push).summary
    slip = run(duration=1.0, pushes=push, environment=EnvironmentScenario(friction=0.05))
    s, log = slip.summary, slip.log
    assert grip["max_sole_slip_m"] < 1e-3 and grip["survival_checks"]["sole_slip_1cm"]
    moved = max(np.max(np.linalg.norm(p[:, :2] - p[0, :2], axis=1)) for p in log.sole_position.values())
    assert moved > 0.01
    assert s["max_sole_slip_m"] == pytest.approx(moved)
    assert s["survival_checks"]["sole_slip_1cm"] is False and s["survived"] is False
    assert any("slid" in failure for failure in s["failures"])


@pytest.mark.slow
def test_stands_still_for_10_s():
    result = run(duration=10.0)
    s = result.summary
    assert s["survived"] and s["max_com_deviation_m"] < 0.005
    assert s["max_sole_slip_m"] < 0.002 and s["max_sole_tilt_deg"] < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("direction_deg", [0.0, 180.0, 90.0, 270.0])
def test_recovers_from_impulsive_pushes(direction_deg):
    """100 N for 0.1 s at the pelvis from each side: back within 1 cm of the
    CoM target within 2 s, momentum damped, soles neither slip nor tilt,
    CoPs inside the soles."""
    result = run(duration=3.0, pushes=[PushScenario(start_time=0.5, duration=0.1, force=100.0,
                                                    direction_deg=direction_deg)])
    s = result.summary
    assert s["survived"]
    assert s["recovery_time_s"] is not None and s["recovery_time_s"] < 2.0
    assert s["max_sole_slip_m"] < 0.002 and s["max_sole_tilt_deg"] < 1.0
    # Inside the soles; a point contact's reported point sits mid-penetration,
    # so a CoP at an edge may read a few micrometres outside it.
    assert s["min_cop_margin_m"] > -1e-4
    assert only_ok_ticks(s), s["controller_status_counts"]
    # The controller's predicted CoPs match the simulated ones (the paper: within
    # 2 cm, for its sagittal pushes; a lateral push nearly unloads one foot, whose
    # CoP is then ill-defined — 12 cm apart at a few newtons).
    if direction_deg in (0.0, 180.0):
        assert s["max_cop_prediction_error_m"] < 0.02
    log = result.log
    late = log.time > 2.5
    assert np.max(np.abs(log.momentum[late, 0:3])) < 0.5    # kg m/s, from ~5 during the push
    assert np.max(np.abs(log.momentum[late, 3:6])) < 0.2    # kg m^2/s


FULL_CHAIN = {"actuation": HydraulicActuation(), "estimator": LegKinematicsEstimator(),
              "sensors": RealisticSensors()}


@pytest.mark.slow
@pytest.mark.parametrize("loop, direction_deg", [("ideal", 45.0 * k) for k in range(8)]
                         + [("full_chain", 45.0), ("full_chain", 315.0)])
def test_no_sole_slides_under_a_100_n_push_from_any_side(loop, direction_deg):
    """100 N for 0.1 s at the pelvis from the 8 directions 0, 45, ..., 315 deg: no sole
    moves more than 1 mm and the robot stands (a record long enough to judge it).
    Without the yaw rows of the soles' contact wrench cones (FrictionCone.
    yaw_moment_bounds) the diagonal pushes pivoted the unloaded foot about the corner
    that carried its CoP: 3.1 mm (45 deg) and 7.5 mm (135 deg) in the ideal loop; on
    the full chain (the robot's hydraulics, sensors and estimator) 1.2 / 1.1 mm at
    45 / 315 deg, its two worst directions (the others were under 0.25 mm)."""
    push = [PushScenario(start_time=0.5, duration=0.1, force=100.0, direction_deg=direction_deg)]
    s = run(duration=2.1, pushes=push, **(FULL_CHAIN if loop == "full_chain" else {})).summary
    assert s["survived"] and s["survival_judged"], s["survival_checks"]
    assert only_ok_ticks(s), s["controller_status_counts"]
    assert s["max_sole_slip_m"] <= 1e-3, s["max_sole_slip_m"]
    assert s["max_sole_tilt_deg"] < 1.0


@pytest.mark.slow
def test_full_chain_210_n_push_settles_without_a_knee_limit_cycle():
    """210 N for 0.1 s at t = 1 s from behind on the full chain (hydraulics, the Eq. 15
    loop, realistic sensors, the estimator): the push straightens both knees onto their
    limit (the piston 2 mm from its end stop). When the Eq. 15 loop took the station's
    4 ms low-passed joint velocity for its K ẋ_piston term, the knee loops then went into
    a 144 Hz limit cycle that lasted to the end of the run (applied torque std 49 N m
    against 8 N m commanded over the last second) while the old checks called it
    survived; this test failed then (not settled: torque error RMS 75 N m). Checked against the truth: the
    applied torque and the true joint velocities of the log, not the metrics alone."""
    push = [PushScenario(start_time=1.0, duration=0.1, force=210.0, direction_deg=0.0)]
    result = run(duration=3.5, pushes=push, **FULL_CHAIN)
    s, log = result.summary, result.log
    assert s["upright"] and s["survival_judged"]
    assert s["settled"] is True and s["survived"], s["failures"]
    last = log.time >= log.time[-1] - 1.0
    error = log.joint_torque[last] - log.joint_torque_command[last]
    knees = [log.joint_names.index(n) for n in ("l_knee_flexion", "r_knee_flexion")]
    assert np.max(np.std(error[:, knees], axis=0)) < 2.0
    assert np.max(np.std(log.joint_torque[last][:, knees], axis=0)) < 5.0
    assert s["max_sole_slip_m"] < 2e-3


@pytest.mark.slow
def test_constant_push_gives_way_and_stands():
    push = PushScenario(start_time=0.5, duration=3.0, force=30.0, direction_deg=90.0)
    result = run(duration=5.0, pushes=[push])
    s = result.summary
    assert s["survived"] and s["max_sole_slip_m"] < 0.002 and s["min_cop_margin_m"] > 0.0
    log = result.log
    error = log.com - log.com_reference
    during = (log.time > 2.5) & (log.time < 3.5)
    after = log.time > 4.5
    # It yields in the push direction (PD on the CoM, no integral: ~F / (m kp)) ...
    assert 0.005 < np.mean(error[during, 1]) < 0.05
    # ... and comes back when the push ends.
    assert np.max(np.abs(error[after, 1])) < 0.005


@pytest.mark.slow
def test_hid_survives_a_push_that_the_baseline_does_not():
    """The paper's comparison with the inverse dynamics controller of [8]
    (one QP, joint-space posture PD, no momentum task): 210 N for 0.1 s at
    the pelvis from behind. The HID recovers; the baseline falls."""
    push = [PushScenario(start_time=0.5, duration=0.1, force=210.0, direction_deg=0.0)]
    hid = run(duration=3.0, pushes=push).summary
    baseline = run(duration=3.0, pushes=push, controller=ControllerScenario(name="baseline")).summary
    assert hid["survived"], hid
    assert hid["recovery_time_s"] is not None and hid["recovery_time_s"] < 2.0
    assert hid["max_sole_tilt_deg"] < 1.0 and hid["max_sole_slip_m"] < 0.002
    assert not baseline["survived"], baseline


@pytest.mark.slow
def test_lateral_push_outcome_does_not_depend_on_solver_options():
    """The 150 N lateral push at t = 0.5 s that used to fall or recover depending on
    which solve path ran: the default algorithm and a 100x tighter KKT tolerance give
    the same trajectory, and solving every level by the Clarabel fallback (one
    active-set iteration allowed) gives the same outcome within Clarabel's accuracy."""
    from hid_drake.diagrams.simulation import build_simulation
    scenario = Scenario(**IDEAL_LOOP, experiment=ExperimentScenario(duration=2.5, meshcat=False),
                        disturbances=DisturbancesScenario(pushes=[PushScenario(
                            start_time=0.5, duration=0.1, force=150.0, direction_deg=90.0)]))
    runs = {name: run_balance(scenario, sim=build_simulation(scenario, solver_options=options))
            for name, options in (("default", {}), ("tight", {"kkt_tolerance": 1e-11}),
                                  ("fallback", {"max_iterations": 1}))}
    for name, r in runs.items():
        assert r.summary["survived"], name
        assert only_ok_ticks(r.summary), (name, r.summary["controller_status_counts"])
    com = {name: r.log.com for name, r in runs.items()}
    np.testing.assert_allclose(com["tight"], com["default"], atol=1e-7)  # 0.1 um
    assert np.abs(com["fallback"] - com["default"]).max() < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("direction", [0.0, 135.0])
def test_table3_preset_recovers_from_a_100_n_push(direction):
    """The Table III (tracking, five priorities) preset stands and recovers from a 100 N
    x 0.1 s push, every tick solved. (It fell with kd = 12 1/s, and again when the
    cascade met near-flat working-row combinations with 1e8x flat moves.)"""
    r = run(controller=ControllerScenario(hierarchy="table3_tracking"), duration=2.0, pushes=[
        PushScenario(start_time=0.5, duration=0.1, force=100.0, direction_deg=direction)])
    s = r.summary
    assert s["survived"] and only_ok_ticks(s), (s["max_com_deviation_m"], s["controller_status_counts"])
    assert s["max_com_deviation_m"] < 0.03 and s["recovery_time_s"] < 1.0
    assert s["max_sole_slip_m"] < 0.005
