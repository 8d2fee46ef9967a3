"""The ``hid-drake`` command line, through its entry point ``hid_drake.cli.main(argv)``.

Every user error: exit code 2, exactly one line on stderr naming the flag or
the file and key, and nothing simulated (the simulation entry points are
replaced by functions that fail the test if called). Then the behaviour of
real (short) runs: progress output, Ctrl-C, an overflowing push.
"""

import json
import time

import numpy as np
import pytest

from hid_drake import cli
from hid_drake.cli.common import Progress
from hid_drake.cli.scenario_options import scenario_from_args
from hid_drake.cli import main
from hid_drake.diagrams.scenario import load_scenario, scenario_file
from hid_drake.experiments import balance
from hid_drake.resources import models_dir


@pytest.fixture
def no_simulation(monkeypatch):
    """Any attempt to build or run a simulation fails the test."""
    def forbidden(*args, **kwargs):
        raise AssertionError("a simulation was started for a user error")
    monkeypatch.setattr(balance, "simulate", forbidden)
    monkeypatch.setattr("hid_drake.diagrams.simulation.build_simulation", forbidden)


def user_error(capsys, argv, *expected):
    """Run main(argv); assert exit 2, one stderr line containing every ``expected``."""
    start = time.perf_counter()
    code = main(argv)
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    for text in expected:
        assert text in lines[0], (text, lines[0])
    assert elapsed < 5.0   # nothing was simulated
    return lines[0]


def balance_args(tmp_path, *extra):
    return ["balance", "--no-meshcat", "--output-dir", str(tmp_path / "out"), *extra]


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# ------------------------------------------------------------- files and keys

def test_missing_scenario_file(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--scenario", str(tmp_path / "nope.yaml")),
               "--scenario", "file not found")


def test_unknown_scenario_name_suggests_shipped_one(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--scenario", "balance_pus"),
               "--scenario", "balance_push")


def test_unreadable_scenario_file(tmp_path, capsys, no_simulation):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"duration: \xff\xfe\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", str(path)),
               str(path), "cannot read")


def test_missing_hierarchy_file_says_file_not_found(tmp_path, capsys, no_simulation):
    line = user_error(capsys, balance_args(tmp_path, "--hierarchy", str(tmp_path / "mine.yaml")),
                      "--hierarchy", "file not found")
    assert "unknown hierarchy" not in line


def test_unknown_hierarchy_preset(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--hierarchy", "tabel2_balance"),
               "--hierarchy", "did you mean 'table2_balance'")


def test_hierarchy_yaml_syntax_error(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "h.yaml", "name: h\nlevels:\n  - {name: a, tasks: [\n")
    user_error(capsys, balance_args(tmp_path, "--hierarchy", path), "--hierarchy", f"{path}:")


def test_scenario_yaml_syntax_error_names_file_and_line(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "robot: sarcos_lower_body\nduration: [4.0\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path), f"{path}:3:", "syntax")


def test_unknown_scenario_key_suggests_closest(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "robot: sarcos_lower_body\ndurration: 3.0\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               f"{path}:2:", "'durration'", "did you mean 'duration'")


def test_unknown_push_key_suggests_closest(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "pushes:\n  - {start_time: 1.0, forse: 50.0}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               f"{path}:2:", "'forse'", "did you mean 'force'")


def test_non_numeric_value_in_file_names_key(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "pushes:\n  - {start_time: 1.0, force: lots}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               f"{path}:2:", "pushes[0].force", "'lots'")


def test_non_numeric_flag_names_flag(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--duration", "four"), "--duration", "'four'")


def test_negative_push_force_flag(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--push-force", "-50"), "--push-force", ">= 0")


def test_negative_push_force_in_file(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "pushes:\n  - {start_time: 1.0, force: -50.0}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path), path, "pushes[0].force")


def test_negative_realtime_rate(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--realtime-rate", "-1"), "--realtime-rate", ">= 0")


def test_push_after_the_end_of_the_run(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--duration", "2", "--push-time", "3"),
               "--push-time", "after the run ends")


def test_push_in_file_after_the_end_of_the_run(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "duration: 2.0\npushes:\n  - {start_time: 2.5}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               "pushes[0].start_time", "after the run ends")


def test_output_dir_that_is_a_file(tmp_path, capsys, no_simulation):
    target = write(tmp_path, "taken", "a file\n")
    user_error(capsys, ["balance", "--no-meshcat", "--output-dir", target],
               "--output-dir", "is a file")


def test_output_dir_not_writable(tmp_path, capsys, no_simulation):
    # /proc refuses new folders even to root (chmod does not stop root).
    user_error(capsys, ["balance", "--no-meshcat", "--output-dir", "/proc/hid_drake_out"],
               "--output-dir", "not writable")


def test_unknown_robot_name(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--robot", "mini_bipd"),
               "--robot", "did you mean 'mini_biped'")


def test_robot_yaml_with_unmapped_package(tmp_path, capsys, no_simulation):
    text = (models_dir() / "mini_biped.yaml").read_text()
    text = text.replace("urdf: mini_biped/mini_biped.urdf",
                        f"urdf: {models_dir() / 'mini_biped' / 'mini_biped.urdf'}")
    text = text.replace("packages:\n  mini_biped: mini_biped", "packages: {}")
    path = write(tmp_path, "robot.yaml", text)
    user_error(capsys, balance_args(tmp_path, "--robot", path),
               "--robot", path, "package 'mini_biped'", "--package")


def test_package_flag_maps_the_package(tmp_path, capsys, monkeypatch):
    """The same YAML with --package NAME=DIR gets past loading (to the simulation)."""
    text = (models_dir() / "mini_biped.yaml").read_text()
    text = text.replace("urdf: mini_biped/mini_biped.urdf",
                        f"urdf: {models_dir() / 'mini_biped' / 'mini_biped.urdf'}")
    text = text.replace("packages:\n  mini_biped: mini_biped", "packages: {}")
    path = write(tmp_path, "robot.yaml", text)

    class Reached(Exception):
        pass

    def build(scenario, meshcat=None):
        assert scenario.packages == {"mini_biped": str(models_dir() / "mini_biped")}
        raise Reached

    monkeypatch.setattr("hid_drake.diagrams.simulation.build_simulation", build)
    with pytest.raises(Reached):
        main(balance_args(tmp_path, "--robot", path, "--package",
                          f"mini_biped={models_dir() / 'mini_biped'}"))


# --------------------------------------------------------------- the interface

def test_shipped_scenario_by_name():
    args = cli.build_parser().parse_args(["balance", "--scenario", "balance_constant_push",
                                          "--no-meshcat"])
    scenario = scenario_from_args(args)
    shipped = load_scenario(scenario_file("balance_constant_push"))
    shipped.meshcat = False
    assert scenario == shipped


def test_help_lists_every_option_defaults_and_exit_codes(capsys):
    assert main(["balance", "--help"]) == 0
    out = capsys.readouterr().out
    parser = cli.build_parser()
    balance_parser = parser._subparsers._group_actions[0].choices["balance"]
    for action in balance_parser._actions:
        for flag in action.option_strings:
            assert flag in out
        assert action.help, action.option_strings
    assert "(default: hid_drake_output)" in out
    for code in ("0 ", "1 ", "2 ", "130"):
        assert f"\n  {code}" in out
    assert "HID_DRAKE_PACKAGE_PATH" in out
    assert main(["--help"]) == 0
    assert "robots" in capsys.readouterr().out


def test_robots_lists_the_shipped_robots(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name, dof in (("sarcos_lower_body", 14), ("humanoid25", 25), ("mini_biped", 12)):
        (line,) = [l for l in out.splitlines() if l.startswith(name)]
        assert f"{dof} actuated joints" in line


# ---------------------------------------------------------------- real runs

def test_progress_and_short_run_flag(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(balance, "PROGRESS_PERIOD_S", 0.1)
    start = time.perf_counter()
    code = main(balance_args(tmp_path, "--duration", "0.5", "--push-time", "0.1",
                             "--push-force", "50"))
    wall = time.perf_counter() - start
    captured = capsys.readouterr()
    assert code == 0, captured.err
    progress = [l for l in captured.err.splitlines() if l.startswith("simulated")]
    assert 1 <= len(progress) <= wall / 0.1 + 1
    assert all("/ 0.50 s" in l and "real-time factor" in l for l in progress)
    simulated = [float(l.split()[1]) for l in progress]
    assert simulated == sorted(simulated) and 0 < simulated[-1] <= 0.5
    # 0.4 s after the push is too short to judge survival: flagged, not hidden
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["survival_judged"] is False
    assert summary["time_after_last_push_s"] == pytest.approx(0.5 - 0.2, abs=0.01)
    assert '"survival_judged": false' in captured.out
    assert "survival not judged" in captured.err
    # no warning spam: Drake's half-space warning and INFO lines are gone
    assert "WARNING" not in captured.err and "INFO" not in captured.err


def test_ctrl_c_stops_and_writes_what_was_logged(tmp_path, capsys, monkeypatch):
    """A KeyboardInterrupt raised inside the simulation loop (where Ctrl-C lands)."""
    monkeypatch.setattr(balance, "PROGRESS_PERIOD_S", 0.0)

    def interrupt_after_a_while(self, t, duration, wall):
        if t >= 0.3:
            raise KeyboardInterrupt

    monkeypatch.setattr(Progress, "__call__", interrupt_after_a_while)
    code = main(balance_args(tmp_path, "--duration", "3.0"))
    captured = capsys.readouterr()
    assert code == 130, captured.err
    out = tmp_path / "out"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"]["reason"] == "interrupted"
    assert 0.3 <= summary["simulated_time_s"] < 0.32
    with np.load(out / "log.npz") as log:
        assert 0.28 <= log["time"][-1] <= summary["simulated_time_s"]
    assert (out / "fig4.png").stat().st_size > 1000
    assert "interrupted" in captured.err


def test_overflowing_push_is_a_defined_failure(tmp_path, capsys):
    code = main(balance_args(tmp_path, "--duration", "0.5", "--push-time", "0.1",
                             "--push-force", "1e9"))
    captured = capsys.readouterr()
    assert code == 1, captured.err
    assert "Traceback" not in captured.err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["survived"] is False
    assert summary["stopped"]["reason"] == "simulation_failed"
    assert 0.1 <= summary["stopped"]["time_s"] < 0.5
    assert "the robot fell" in captured.err
