"""The stepping experiment (Table I, Fig. 3) in its short mode: one step of humanoid25
through the command line, with the full formulation timed beside the decomposed one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hid_drake.cli import main
from hid_drake.diagrams.scenario import (ControllerScenario, LegKinematicsEstimator, RobotScenario,
                                         SteppingScenario, StepTiming)
from hid_drake.experiments.stepping import default_steps, stepping_scenario
from hid_drake.experiments.outputs import latest_run_folder


@pytest.fixture(scope="module")
def one_step(tmp_path_factory):
    out = tmp_path_factory.mktemp("step")
    # the ideal loop, explicitly: these tests hold the controller's own landing, slip
    # and timing (the CLI's default, the full chain, lands harder: README)
    code = main(["step", "--steps", "1", "--ideal-loop", "--no-meshcat", "--quiet",
                 "--output-dir", str(out)])
    out = latest_run_folder(out)   # the run's own folder under --output-dir
    return code, out, json.loads((out / "summary.json").read_text())


@pytest.mark.slow  # the one_step run (a 25-DoF humanoid step, two controllers): ~130 s
def test_one_step_is_taken_and_lands_where_planned(one_step):
    code, out, s = one_step
    assert code == 0
    assert s["survived"] and s["steps_completed"] == s["steps_planned"] == 1
    assert s["controller_status_counts"]["OK"] == sum(s["controller_status_counts"].values())
    assert s["max_landing_error_m"] < 3e-3
    assert s["max_swing_tracking_rmse_m"] < 3e-3
    assert s["max_stance_slip_m"] < 1e-3          # the soles in contact stay put
    assert s["max_com_tracking_error_m"] < 5e-3
    # the landing foot takes its share of the weight without an impact: its peak normal
    # force, from touchdown to the end of the settle, between a third of the weight and
    # the 1.5 x body weight bound (the ideal loop has no estimator: no estimate drift)
    step = s["step_results"][0]
    assert 0.33 < step["touchdown_force_bw"] == s["max_touchdown_force_bw"] < 1.5
    assert "estimate_drift_m" not in s


@pytest.mark.slow  # the one_step run (a 25-DoF humanoid step, two controllers): ~130 s
def test_contact_switches_do_not_make_the_torques_jump(one_step):
    """The load ramps: at lift-off and touchdown the commanded torques change per tick no
    more than they do elsewhere in the run."""
    _, _, s = one_step
    assert s["max_torque_step_at_switch_nm"] <= max(5.0, s["max_torque_step_elsewhere_nm"])


@pytest.mark.slow  # the one_step run (a 25-DoF humanoid step, two controllers): ~130 s
def test_full_and_decomposed_formulations_agree_and_decomposed_is_not_slower(one_step):
    """Both controllers solve the same cascade on the same inputs each tick: the same
    torques; the decomposed one (25 variables fewer) is faster on most ticks of the same
    run (a sign test on interleaved ticks, robust to a loaded machine)."""
    _, out, s = one_step
    assert s["max_formulation_torque_difference_nm"] < 1e-5
    timing = s["timing"]
    assert timing["reduction"]["decomposed_faster_ticks_fraction"] > 0.5
    for name in ("full", "decomposed"):
        assert timing[name]["cpu_ms"]["single_support"]["ticks"] > 0
        assert timing[name]["cpu_ms"]["double_support"]["ticks"] > 0
    data = np.load(out / "timing.npz")
    assert data["cpu_ms_full"].shape == data["cpu_ms_decomposed"].shape == data["tick_time"].shape
    for name in ("fig3.png", "stepping.png", "log.npz"):
        assert (out / name).stat().st_size > 0


def test_default_steps_end_side_by_side():
    steps = default_steps(4, 0.1)
    assert [s.foot for s in steps] == ["right_foot", "left_foot", "right_foot", "left_foot"]
    assert [s.dx for s in steps] == [0.1, 0.2, 0.2, 0.1]
    for bad in (0, -2):
        with pytest.raises(ValueError, match="num_steps"):
            default_steps(bad)
    with pytest.raises(ValueError, match="step_length"):
        default_steps(2, 1.0)


def test_stepping_scenario_checks():
    scenario = stepping_scenario(2)
    assert scenario.robot.name == "humanoid25" and scenario.controller.hierarchy == "table1_stepping"
    assert (scenario.actuation.kind, scenario.estimator.kind) == ("hydraulic", "leg_kinematics")
    assert stepping_scenario(2, ideal_loop=True).actuation.kind == "ideal"
    assert scenario.experiment.duration == pytest.approx(scenario.references.stepping.end_time() + 0.5)
    scenario.validate()
    bad = stepping_scenario(1, controller=ControllerScenario(contact_state="estimated"),
                            estimator=LegKinematicsEstimator())
    with pytest.raises(ValueError, match="planned"):
        bad.validate()
    with pytest.raises(ValueError, match="swing_duration"):
        stepping_scenario(stepping=SteppingScenario(timing=StepTiming(swing_duration=-1.0))).validate()


def test_cli_rejects_bad_step_options(capsys, tmp_path):
    assert main(["step", "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
    assert main(["step", "--step-length", "0.5", "--no-meshcat", "--quiet",
                 "--output-dir", str(tmp_path)]) == 2
    assert "step_length" in capsys.readouterr().err


def test_stepping_plan_loads_from_a_scenario_yaml(tmp_path):
    from hid_drake.diagrams.scenario import load_scenario
    path = tmp_path / "walk.yaml"
    path.write_text("robot: {name: humanoid25}\ncontroller: {hierarchy: table1_stepping}\n"
                    "experiment: {duration: 8.0}\nreferences:\n  stepping:\n    steps:\n"
                    "      - {foot: left_foot, dx: 0.05, dy: 0.01}\n"
                    "    timing: {swing_duration: 0.6, step_height: 0.03}\n")
    stepping = load_scenario(path).references.stepping
    assert stepping.steps[0].foot == "left_foot" and stepping.steps[0].dy == 0.01
    assert stepping.timing.swing_duration == 0.6
    assert stepping.timing.settle_duration == 1.2          # a default kept
    path.write_text("references:\n  stepping:\n    timing: {swing_duration: -1.0}\n")
    with pytest.raises(ValueError, match="swing_duration"):
        load_scenario(path)


def test_feet_of_another_robot_alternate_right_first():
    from hid_drake.experiments.stepping import _feet_right_first
    assert _feet_right_first("mini_biped", {}) == ("right_foot", "left_foot")
    scenario = stepping_scenario(3, robot=RobotScenario(name="sarcos_lower_body", crouch=0.03))
    assert [s.foot for s in scenario.references.stepping.steps] == ["right_foot", "left_foot", "right_foot"]
    assert [s.dx for s in scenario.references.stepping.steps] == [0.1, 0.2, 0.1]
    with pytest.raises(ValueError, match="unknown robot"):
        stepping_scenario(1, robot=RobotScenario(name="no_such_robot"))
