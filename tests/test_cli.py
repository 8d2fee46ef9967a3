"""The ``hid-drake`` command line, through its entry point ``hid_drake.cli.main(argv)``.

Every user error: exit code 2, exactly one line on stderr naming the flag or
the file and key, and nothing simulated (the simulation entry points are
replaced by functions that fail the test if called). Then the behaviour of
real (short) runs: progress output, Ctrl-C, an overflowing push.
"""

import json
import time
from pathlib import Path

import numpy as np
import pytest

from hid_drake import cli
from hid_drake.cli.common import Progress
from hid_drake.cli.scenario_options import scenario_from_args
from hid_drake.cli import main
from hid_drake.diagrams.scenario import load_scenario, scenario_file
from hid_drake.experiments import balance
from hid_drake.experiments.outputs import latest_run_folder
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
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    for text in expected:
        assert text in lines[0], (text, lines[0])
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
    path = write(tmp_path, "s.yaml", "robot: {name: sarcos_lower_body}\nexperiment:\n  duration: [4.0\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path), f"{path}:4:", "syntax")


def test_unknown_scenario_key_suggests_closest(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "robot: {name: sarcos_lower_body}\nexperiment:\n  durration: 3.0\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               f"{path}:3:", "'durration'", "did you mean 'duration'")


def test_unknown_push_key_suggests_closest(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "disturbances:\n  pushes:\n  - {start_time: 1.0, forse: 50.0}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               f"{path}:3:", "'forse'", "did you mean 'force'")


def test_non_numeric_value_in_file_names_key(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "disturbances:\n  pushes:\n  - {start_time: 1.0, force: lots}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               f"{path}:3:", "disturbances.pushes[0].force", "'lots'")


def test_non_numeric_flag_names_flag(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--duration", "four"), "--duration", "'four'")


def test_negative_push_force_flag(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--push-force", "-50"), "--push-force", ">= 0")


def test_negative_push_force_in_file(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "disturbances:\n  pushes:\n  - {start_time: 1.0, force: -50.0}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path), path, "disturbances.pushes[0].force")


def test_negative_realtime_rate(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--realtime-rate", "-1"), "--realtime-rate", ">= 0")


def test_push_after_the_end_of_the_run(tmp_path, capsys, no_simulation):
    user_error(capsys, balance_args(tmp_path, "--duration", "2", "--push-time", "3"),
               "--push-time", "after the run ends")


def test_push_in_file_after_the_end_of_the_run(tmp_path, capsys, no_simulation):
    path = write(tmp_path, "s.yaml", "experiment: {duration: 2.0}\ndisturbances:\n  pushes:\n"
                                     "  - {start_time: 2.5}\n")
    user_error(capsys, balance_args(tmp_path, "--scenario", path),
               "disturbances.pushes[0].start_time", "after the run ends")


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


def _robot_yaml_without_its_package(tmp_path):
    """mini_biped's YAML with its URDF by absolute path and no package map (the URDF's
    package:// URIs then need --package)."""
    text = (models_dir() / "mini_biped.yaml").read_text()
    text = text.replace("urdf: mini_biped/mini_biped.urdf",
                        f"urdf: {models_dir() / 'mini_biped' / 'mini_biped.urdf'}")
    text = text.replace("packages:\n  mini_biped: mini_biped", "packages: {}")
    return write(tmp_path, "robot.yaml", text)


def test_robot_yaml_with_unmapped_package(tmp_path, capsys, no_simulation):
    path = _robot_yaml_without_its_package(tmp_path)
    user_error(capsys, balance_args(tmp_path, "--robot", path),
               "--robot", path, "package 'mini_biped'", "--package")


def test_package_flag_maps_the_package(tmp_path, capsys, monkeypatch):
    """The same YAML with --package NAME=DIR gets past loading (to the simulation)."""
    path = _robot_yaml_without_its_package(tmp_path)

    class Reached(Exception):
        pass

    def build(scenario, meshcat=None):
        assert scenario.robot.packages == {"mini_biped": str(models_dir() / "mini_biped")}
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
    shipped.experiment.meshcat = False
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
    summary = json.loads((latest_run_folder(tmp_path / "out") / "summary.json").read_text())
    assert summary["survival_judged"] is False
    assert summary["recovery_time_s"] is None   # not judged: null, not 0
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
    out = latest_run_folder(tmp_path / "out")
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
    summary = json.loads((latest_run_folder(tmp_path / "out") / "summary.json").read_text())
    assert summary["survived"] is False
    assert summary["stopped"]["reason"] == "simulation_failed"
    assert 0.1 <= summary["stopped"]["time_s"] < 0.5
    assert "the robot fell" in captured.err


# ------------------------------------------------------------- run folders

@pytest.fixture
def fake_balance(monkeypatch):
    """hid-drake balance without a simulation: writes a summary.json (and one figure)
    into the folder it is given; exits 0, or what ``fake_balance.code`` says."""
    class Fake:
        code = 0
        raise_error = None
        folders = []

        def __call__(self, args, through_lcm=False):
            from hid_drake.cli.scenario_options import scenario_from_args
            scenario = scenario_from_args(args)
            if self.raise_error is not None:
                raise self.raise_error
            out = Path(args.output_dir)
            self.folders.append(out)
            (out / "summary.json").write_text(json.dumps({"experiment": "balance",
                                                          "duration": scenario.experiment.duration}))
            (out / "fig4.png").write_bytes(b"png")
            return self.code
    fake = Fake()
    monkeypatch.setattr("hid_drake.cli.balance.run_balance", fake)
    return fake


def test_each_run_writes_into_its_own_folder_with_a_manifest(tmp_path, capsys, fake_balance):
    import datetime
    from hid_drake.experiments.outputs import run_folders
    from pydrake.common.yaml import yaml_load_typed
    from hid_drake.diagrams.scenario import Scenario
    root = tmp_path / "D"
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)  # ms precision
    assert main(["balance", "--no-meshcat", "--duration", "2.5", "--output-dir", str(root)]) == 0
    assert main(["balance", "--no-meshcat", "--scene", "block", "--output-dir", str(root)]) == 0
    out = capsys.readouterr().out
    first, second = fake_balance.folders
    assert first != second and first.parent == second.parent == root
    assert first.name.startswith("balance-flat-") and second.name.startswith("balance-block-")
    assert f"run folder: {first}" in out and f"run folder: {second}" in out
    # each folder holds its own run only
    assert json.loads((first / "summary.json").read_text())["duration"] == 2.5
    assert sorted(p.name for p in first.iterdir()) == ["fig4.png", "manifest.json", "summary.json"]
    manifest = json.loads((first / "manifest.json").read_text())
    assert manifest["experiment"] == "balance" and manifest["variant"] == "flat"
    assert manifest["command_line"] == ["hid-drake", "balance", "--no-meshcat", "--duration",
                                        "2.5", "--output-dir", str(root)]
    assert manifest["exit_status"] == 0 and manifest["files"] == ["fig4.png", "summary.json"]
    assert manifest["options"]["duration"] == 2.5
    assert set(manifest) == {   # the keys the README documents
        "manifest_version", "experiment", "variant", "run", "command_line", "options",
        "hid_drake_version", "git_commit", "git_dirty", "installed_from", "scenario_yaml",
        "started_utc", "ended_utc", "wall_time_s", "exit_status", "exit_meaning", "files"}
    import hid_drake
    assert manifest["hid_drake_version"] == hid_drake.__version__
    started = datetime.datetime.fromisoformat(manifest["started_utc"])
    ended = datetime.datetime.fromisoformat(manifest["ended_utc"])
    assert before <= started <= ended
    # the scenario as run: loads back, with the flag's duration
    scenario = yaml_load_typed(schema=Scenario, data=manifest["scenario_yaml"])
    assert scenario.experiment.duration == 2.5 and scenario.disturbances.pushes[0].force == 100.0
    assert [m["variant"] for _, m in run_folders(root)] == ["flat", "block"]


def test_a_user_error_leaves_no_run_folder(tmp_path, capsys, fake_balance):
    root = tmp_path / "D"
    fake_balance.raise_error = cli.UserError("--hierarchy nope: unknown")
    user_error(capsys, ["balance", "--no-meshcat", "--output-dir", str(root)], "--hierarchy nope")
    assert list(root.iterdir()) == []


def test_a_crash_is_recorded_in_the_manifest(tmp_path, capsys, fake_balance):
    root = tmp_path / "D"
    fake_balance.raise_error = RuntimeError("boom")
    with pytest.raises(RuntimeError):
        main(["balance", "--no-meshcat", "--output-dir", str(root)])
    (folder,) = root.iterdir()
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["exit_status"] is None and manifest["exit_meaning"] == "crashed: RuntimeError: boom"


def test_a_fall_is_recorded_with_its_exit_status(tmp_path, capsys, fake_balance):
    fake_balance.code = 1
    assert main(["balance", "--no-meshcat", "--output-dir", str(tmp_path)]) == 1
    manifest = json.loads((fake_balance.folders[0] / "manifest.json").read_text())
    assert manifest["exit_status"] == 1 and "fell" in manifest["exit_meaning"]


def test_runs_in_the_same_second_get_distinct_folders(tmp_path):
    import datetime
    from hid_drake.experiments.outputs import new_run_folder
    now = datetime.datetime(2026, 12, 20, 1, 15, 2, tzinfo=datetime.timezone.utc)
    a = new_run_folder(tmp_path, "balance", "flat", now=now)
    b = new_run_folder(tmp_path, "balance", "flat", now=now)
    c = new_run_folder(tmp_path, "track", "a/b c", now=now)
    assert (a.name, b.name, c.name) == ("balance-flat-20261220-011502",
                                        "balance-flat-20261220-011502-2",
                                        "track-a_b_c-20261220-011502")


# ------------------------------------------------------- messages and help

def test_mistyped_option_and_command_get_suggestions(capsys):
    user_error(capsys, ["balance", "--hlep"], "unrecognized arguments: --hlep",
               "did you mean --help?")
    user_error(capsys, ["balance", "--push-forse", "3"], "did you mean --push-force?")
    user_error(capsys, ["stpe"], "invalid choice: 'stpe'", "did you mean 'step'?")
    user_error(capsys, ["--hlep"], "unrecognized arguments: --hlep", "did you mean --help?")
    line = user_error(capsys, ["balance", "--zzzzzz"], "unrecognized arguments")
    assert "did you mean" not in line


def test_a_system_exit_with_a_message_is_exit_2_and_printed(capsys, monkeypatch):
    def exit_with_message(args):
        raise SystemExit("the robot is not connected")
    monkeypatch.setattr("hid_drake.cli.robots.run", exit_with_message)
    parser_run = cli.build_parser().parse_args(["robots"]).run
    assert parser_run is exit_with_message
    user_error(capsys, ["robots"], "hid-drake: error: the robot is not connected")


def test_help_texts_speak_to_users(capsys):
    import re
    assert main(["--help"]) == 0
    top = capsys.readouterr().out
    usage = top.split("\n\n")[0]
    for name in cli.build_parser()._subparsers._group_actions[0].choices:
        assert name in usage, name
    for name in cli.build_parser()._subparsers._group_actions[0].choices:
        assert main([name, "--help"]) == 0
        text = capsys.readouterr().out
        assert "%%" not in text, name
        assert not re.search(r"issue \d", text), name
        assert "(default: None)" not in text, name
        assert "(default: False)" not in text, name
        for paragraph in text.split("\n  -"):
            assert paragraph.count("(default:") <= 1, (name, paragraph)


# ------------------------------------------------------- Meshcat after the run

def test_keep_meshcat_waits_the_given_time_or_until_ctrl_c(monkeypatch, capsys):
    from hid_drake.cli import common

    class FakeMeshcat:
        def web_url(self):
            return "http://localhost:7000"

    slept = []
    common.wait_for_meshcat(FakeMeshcat())
    common.keep_meshcat_up(5.0, sleep=slept.append)
    assert slept == [5.0] and "for 5 s" in capsys.readouterr().err
    common.keep_meshcat_up(5.0, sleep=slept.append)    # handed over once: no second wait
    assert slept == [5.0]

    monkeypatch.setattr("sys.stdin", type("NotATerminal", (), {"isatty": lambda self: False})())
    common.wait_for_meshcat(FakeMeshcat())
    common.keep_meshcat_up(None, sleep=slept.append)
    assert slept == [5.0, common.KEEP_MESHCAT_DEFAULT_S]

    monkeypatch.setattr("sys.stdin", type("Terminal", (), {"isatty": lambda self: True})())

    def ctrl_c(seconds):
        raise KeyboardInterrupt
    common.wait_for_meshcat(FakeMeshcat())
    common.keep_meshcat_up(None, sleep=ctrl_c)          # returns on Ctrl-C
    assert "Ctrl-C to quit" in capsys.readouterr().err
    common.wait_for_meshcat(None)
    common.keep_meshcat_up(None, sleep=ctrl_c)          # nothing to keep: no wait at all


def test_meshcat_page_is_served_after_the_run(tmp_path):
    """The run finishes (its manifest has an exit status), then the Meshcat page is
    fetched over HTTP from localhost: it is still served."""
    import os
    import re
    import subprocess
    import sys
    import urllib.request
    from pathlib import Path as P
    root = tmp_path / "D"
    worktree = P(cli.__file__).resolve().parents[2]
    process = subprocess.Popen(
        [sys.executable, "-m", "hid_drake.cli", "balance", "--duration", "0.2", "--push-force",
         "0", "--actuation", "ideal", "--estimator", "ground_truth", "--sensors", "ideal",
         "--keep-meshcat", "120", "--quiet", "--output-dir", str(root)],
        cwd=worktree, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        url, lines = None, []
        for line in process.stderr:
            lines.append(line)
            found = re.search(r"(http://localhost:\d+)", line)
            if found and "keeps serving" in line:
                url = found.group(1)
                break
        assert url is not None, "".join(lines)
        manifest = json.loads((latest_run_folder(root) / "manifest.json").read_text())
        assert manifest["exit_status"] == 0           # the run is over
        assert process.poll() is None                 # the process still serves
        with urllib.request.urlopen(url, timeout=30) as response:
            page = response.read().decode(errors="replace")
        assert response.status == 200 and "meshcat" in page.lower()
    finally:
        process.kill()
        process.wait(timeout=30)
