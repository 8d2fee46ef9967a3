"""The Dask sweep engine (hid_drake.experiments.sweep), hid-drake sweep and the envelope on
it: results independent of the workers, a killed worker replaced with nothing lost,
--resume running only the missing trials, one-line errors for bad --set fields.

The engine's bookkeeping is tested with stub trials (pure functions of their scenario,
which record when they start in a file, so that retries can be counted); one test runs a
real balance trial through the engine. Every cluster is a LocalCluster on 127.0.0.1.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import cloudpickle
import pytest

distributed = pytest.importorskip("distributed")

from hid_drake.cli import main as cli_main  # noqa: E402
from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
    load_scenario,
)
from hid_drake.experiments.envelope import (  # noqa: E402
    EnvelopeSettings,
    envelope_header,
    push_trial,
    survival_envelope,
)
from hid_drake.experiments.sweep import (  # noqa: E402
    DaskSweep,
    Trial,
    deterministic,
    grid_header,
    grid_trials,
    parse_assignment,
    plot_sweep,
    read_results,
    run_grid,
)

# Under pytest-xdist (--dist loadgroup) these tests stay on one worker: one Dask cluster
# serves them all.
pytestmark = pytest.mark.xdist_group("test_sweep")

# the stub trials below travel to the workers by value (the workers cannot import tests/)
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def stub_value(x: float) -> dict:
    """What a stub trial of x returns (computed here too, independently of any worker)."""
    return {"survived": x < 100.0, "value": x * 0.5 + 1.0, "wall_time_s": 0.0}


def slow_stub(scenario) -> dict:
    """A stub trial: scenario = (x, sleep [s], starts file); appends "x pid" to the file
    when it starts, then sleeps."""
    x, sleep, starts = scenario
    with open(starts, "a") as f:
        f.write(f"{x} {os.getpid()}\n")
    time.sleep(sleep)
    return stub_value(x)


def starts_of(path: Path) -> list[tuple[float, int]]:
    if not path.exists():
        return []
    lines = path.read_text().splitlines()
    return [(float(x), int(pid)) for x, pid in (line.split() for line in lines)]


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                       host="127.0.0.1", dashboard_address=None)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def stub_trials(xs, sleep, starts):
    return [Trial(f"x={x:g}", {"x": x}, (x, sleep, str(starts))) for x in xs]


def by_key(records) -> dict:
    return {r["key"]: deterministic(r["summary"]) for r in records}


def expected(xs) -> dict:
    return {f"x={x:g}": deterministic(stub_value(x)) for x in xs}


XS = [10.0, 50.0, 90.0, 130.0, 170.0, 210.0]


def test_results_do_not_depend_on_the_number_of_workers(client, tmp_path):
    """1 and 2 workers give the same results, as computed here; the file holds every
    trial once, with its worker, and the 2-worker run used both workers."""
    with distributed.LocalCluster(processes=True, n_workers=1, threads_per_worker=1,
                                  host="127.0.0.1", dashboard_address=None) as one, \
            distributed.Client(one) as client_one:
        with DaskSweep(tmp_path / "one.jsonl", {"x": "stub"}, client=client_one) as engine:
            records_one = engine.run(stub_trials(XS, 0.0, tmp_path / "s1"), slow_stub)
    with DaskSweep(tmp_path / "two.jsonl", {"x": "stub"}, client=client) as engine:
        records_two = engine.run(stub_trials(XS, 0.2, tmp_path / "s2"), slow_stub)
    assert by_key(records_one) == by_key(records_two) == expected(XS)
    header, on_file = read_results(tmp_path / "two.jsonl")
    assert header == {"x": "stub"}
    assert sorted(r["key"] for r in on_file) == sorted(expected(XS))
    assert by_key(on_file) == expected(XS)
    assert len({r["worker"] for r in on_file}) == 2
    assert all(r["wall_time_s"] >= 0.2 for r in on_file)


def test_a_killed_worker_is_replaced_and_the_results_are_the_same(client, tmp_path):
    """A worker process killed (SIGKILL) while trials run: the scheduler runs its
    trial again on a worker, the sweep completes, and the results equal an
    uninterrupted run's (here: the values computed independently)."""
    client.wait_for_workers(2)
    pids = client.run(os.getpid)
    starts = tmp_path / "starts"
    killed = {}

    def kill_once(done, total, text):
        if not killed:
            victim = starts_of(starts)[-1][1]  # the latest trial to start: mid-trial
            assert victim in pids.values()
            os.kill(victim, signal.SIGKILL)
            killed["pid"] = victim

    xs = [float(x) for x in range(0, 240, 30)]
    with DaskSweep(tmp_path / "r.jsonl", {"x": "stub"}, client=client,
                   progress=kill_once) as engine:
        records = engine.run(stub_trials(xs, 0.6, starts), slow_stub)
    assert by_key(records) == expected(xs)
    assert by_key(read_results(tmp_path / "r.jsonl")[1]) == expected(xs)
    started = starts_of(starts)
    # the killed worker had a trial running: it was started again, elsewhere
    lost = [x for x, pid in started if pid == killed["pid"]
            and not any(r["worker"].endswith(f"pid {pid}") and r["fields"]["x"] == x
                        for r in records)]
    assert lost, "the worker was killed between trials"
    assert all(sum(1 for y, _ in started if y == x) >= 2 for x in lost)
    assert all(not r["worker"].endswith(f"pid {killed['pid']}") or r["fields"]["x"] not in lost
               for r in records)
    client.wait_for_workers(2)  # the nanny restarted it
    assert killed["pid"] not in client.run(os.getpid).values()


def test_resume_runs_only_the_missing_trials(client, tmp_path):
    """Ctrl-C after 3 trials (and a last line cut off mid-write): --resume runs only the
    trials not on file, and the results equal an uninterrupted run's."""
    results, starts = tmp_path / "r.jsonl", tmp_path / "starts"
    xs = [float(x) for x in range(0, 240, 30)]

    def interrupt_after_3(done, total, text):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        with DaskSweep(results, {"x": "stub"}, client=client,
                       progress=interrupt_after_3) as engine:
            engine.run(stub_trials(xs, 0.3, starts), slow_stub)
    done_first = [r["key"] for r in read_results(results)[1]]
    assert len(done_first) == 3
    with open(results, "a") as f:
        f.write('{"key":"x=999","summ')  # the process died while writing a line
    # (the resumed trials count their starts in another file: a cancelled trial of the
    # first run may still start late)
    starts_resumed = tmp_path / "starts_resumed"
    progress = []
    with DaskSweep(results, {"x": "stub"}, client=client, resume=True,
                   progress=lambda d, n, t: progress.append((d, n))) as engine:
        records = engine.run(stub_trials(xs, 0.05, starts_resumed), slow_stub)
    assert (engine.ran, engine.resumed) == (len(xs) - 3, 3)
    missing = sorted(x for x in xs if f"x={x:g}" not in done_first)
    assert sorted(x for x, _ in starts_of(starts_resumed)) == missing
    assert by_key(records) == expected(xs)
    header, on_file = read_results(results)
    assert by_key(on_file) == expected(xs) and len(on_file) == len(xs)
    assert progress[-1] == (len(xs), len(xs))
    # a file of another sweep is not mixed in
    with pytest.raises(ValueError, match="another sweep"):
        DaskSweep(results, {"x": "other"}, client=client, resume=True)


def test_a_trial_that_raises_ends_the_sweep_naming_it(client, tmp_path):
    def broken(scenario):
        if scenario == 2:
            raise ZeroDivisionError("no")
        return {"survived": True}

    with DaskSweep(tmp_path / "r.jsonl", {}, client=client) as engine:
        with pytest.raises(RuntimeError, match=r"'t2' failed: ZeroDivisionError"):
            engine.run([Trial(f"t{i}", {}, i) for i in range(4)], broken)
    with pytest.raises(ValueError, match="two trials with the key"):
        with DaskSweep(tmp_path / "d.jsonl", {}, client=client) as engine:
            engine.run([Trial("same", {}, 1), Trial("same", {}, 1)], broken)


# -- the envelope on the engine -------------------------------------------------------

THRESHOLDS = {("hid", 0.0): 237.0, ("hid", 90.0): 151.0, ("baseline", 0.0): 180.5,
              ("baseline", 90.0): 500.0}


def threshold_trial(scenario) -> dict:
    push = scenario.disturbances.pushes[0]
    return {"survived": push.force < THRESHOLDS[(scenario.controller.name, push.direction_deg)]}


def cells(summary):
    return {(c, d): (e["max_survived_force_n"], e["min_fallen_force_n"],
                     [t["force_n"] for t in e["trials"]])
            for c, per in summary["results"].items() for d, e in per.items()}


def test_the_envelope_on_dask_equals_the_rounds_and_resumes(client, tmp_path):
    """The bisections on the engine (each cell's next trial when its previous one is
    in) find the same brackets, trial by trial, as the rounds on the built-in map;
    interrupted and resumed, only the missing trials run."""
    settings = EnvelopeSettings(force_max=400.0, iterations=4)
    directions = (0.0, 90.0)
    reference = survival_envelope(("hid", "baseline"), directions, settings,
                                  map_fn=lambda f, xs: list(map(f, xs)), trial=threshold_trial)
    header = envelope_header(("hid", "baseline"), directions, settings, threshold_trial)
    results = tmp_path / "trials.jsonl"
    with DaskSweep(results, header, client=client) as engine:
        summary = survival_envelope(("hid", "baseline"), directions, settings, engine=engine,
                                    trial=threshold_trial)
    assert cells(summary) == cells(reference)
    assert summary["num_trials"] == engine.ran == 4 * 5
    assert len(read_results(results)[1]) == 20
    # every trial on file: the envelope (and its figure) from the file, no cluster needed
    with DaskSweep(results, header, scheduler="tcp://127.0.0.1:9", resume=True) as engine:
        again = survival_envelope(("hid", "baseline"), directions, settings, engine=engine,
                                  trial=threshold_trial)
    assert (engine.ran, engine.resumed) == (0, 20)
    assert cells(again) == cells(reference)

    partial = tmp_path / "partial.jsonl"

    def interrupt_after_7(done, total, text):
        if done == 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        with DaskSweep(partial, header, client=client, progress=interrupt_after_7) as engine:
            survival_envelope(("hid", "baseline"), directions, settings, engine=engine,
                              trial=threshold_trial)
    with DaskSweep(partial, header, client=client, resume=True) as engine:
        resumed = survival_envelope(("hid", "baseline"), directions, settings, engine=engine,
                                    trial=threshold_trial)
    assert (engine.resumed, engine.ran) == (7, 13)
    assert cells(resumed) == cells(reference)


def test_a_real_balance_trial_runs_the_same_on_a_worker(client, tmp_path):
    """One real (short, ideal-loop) balance trial on a worker gives the summary of the
    same trial run in this process."""
    scenario = Scenario(experiment=ExperimentScenario(duration=0.3, meshcat=False), **IDEAL_LOOP,
                        disturbances=DisturbancesScenario(
                            pushes=[PushScenario(start_time=0.1, duration=0.1, force=40.0)]))
    with DaskSweep(tmp_path / "r.jsonl", {"real": 1}, client=client) as engine:
        record, = engine.run([Trial("real", {}, scenario)], push_trial)
    here = json.loads(json.dumps(push_trial(scenario)))
    assert deterministic(record["summary"]) == deterministic(here)
    assert record["summary"]["simulated_time_s"] == pytest.approx(0.3)
    assert record["worker"].startswith("tcp://127.0.0.1:")


# -- the grid: fields, errors, plots ----------------------------------------------------

def test_grid_trials_set_typed_fields_on_copies():
    base = Scenario(experiment=ExperimentScenario(meshcat=True),
                    disturbances=DisturbancesScenario(pushes=[PushScenario(force=100.0)]))
    trials = grid_trials(base, [parse_assignment("disturbances.pushes.0.force=60,90"),
                                parse_assignment("environment.friction=0.5, 1"),
                                parse_assignment("sensors.seed=7"),
                                parse_assignment("plant.time_step=0.002")])
    assert [t.fields for t in trials] == [
        {"disturbances.pushes.0.force": f, "environment.friction": mu, "sensors.seed": 7,
         "plant.time_step": 0.002} for f in (60.0, 90.0) for mu in (0.5, 1.0)]
    assert len({t.key for t in trials}) == 4
    for t in trials:
        assert t.scenario.disturbances.pushes[0].force == t.fields["disturbances.pushes.0.force"]
        friction = t.scenario.environment.friction
        assert friction == t.fields["environment.friction"] and type(friction) is float
        assert t.scenario.sensors.seed == 7 and t.scenario.plant.time_step == 0.002
        assert t.scenario.experiment.meshcat is False
    assert (base.disturbances.pushes[0].force == 100.0
            and base.environment.friction == Scenario().environment.friction
            and base.experiment.meshcat is True)   # the base itself is left as it was


@pytest.mark.parametrize("setting, message", [
    ("disturbances.pushes.0.forse=1,2", "disturbances.pushes.0.forse: scenario.disturbances.pushes.0 "
                                        "has no field 'forse'; did you mean 'force'?"),
    ("environment.frction=0.5", "environment.frction: scenario.environment has no field 'frction'; "
                                "did you mean 'friction'?"),
    ("friction=0.5", "friction: scenario has no field 'friction' (now environment.friction)"),
    ("disturbances.pushes.1.force=10", "disturbances.pushes.1.force: scenario.disturbances.pushes is a "
                                       "list of 1; no entry '1'"),
    ("environment.friction=slippery", "environment.friction: expected a number, got 'slippery'"),
    ("environment.friction=-1", "environment.friction=-1: scenario.environment.friction must be a "
                                "positive number, got -1.0"),
    ("sensors.seed=1.5", "sensors.seed: expected an integer, got '1.5'"),
    ("disturbances.pushes=3", "disturbances.pushes: is a list, not one value"),
    ("environment.friction", "'environment.friction': expected FIELD=VALUE"),
])
def test_a_bad_set_is_a_one_line_error_naming_the_field(setting, message, tmp_path, capsys):
    code = cli_main(["sweep", "--set", setting, "--output-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("hid-drake: error: --set ")
    assert message in err
    assert not (tmp_path / "trials.jsonl").exists()


def test_sweep_cli_rejects_other_bad_options(tmp_path, capsys):
    def error(*argv):
        assert cli_main(["sweep", *argv, "--output-dir", str(tmp_path)]) == 2
        return capsys.readouterr().err
    assert "--set FIELD=VALUE" in error()
    assert "--metric max_com_deviaton_m" in error("--set", "environment.friction=1", "--metric",
                                                  "max_com_deviaton_m")
    assert "--resume" in error("--set", "environment.friction=1", "--resume")
    assert "--plot nothing.jsonl: file not found" in error("--plot", "nothing.jsonl")
    assert "127.0.0.1 or localhost only" in error("--set", "environment.friction=1", "--dashboard",
                                                  "0.0.0.0:8787")
    assert "--scenario" in error("--scenario", "no_such_scenario", "--set", "environment.friction=1")


def write_stub_grid(client, path, assignments, starts):
    """A grid of stub trials whose x is the sum of the swept values."""
    base = Scenario(disturbances=DisturbancesScenario(pushes=[PushScenario()]))
    trials = grid_trials(base, assignments)
    stubbed = [Trial(t.key, t.fields, (sum(v for v in t.fields.values()), 0.0, str(starts)))
               for t in trials]
    with DaskSweep(path, grid_header(base, assignments, "stub"), client=client) as engine:
        return run_grid(engine, stubbed, slow_stub)


def test_the_figures_come_from_the_results_file(client, tmp_path):
    """A heat map over two swept fields, a line plot over one, drawn from the file
    alone; a file with three swept fields or another experiment's is refused."""
    two = [parse_assignment("disturbances.pushes.0.force=60,90,120"),
           parse_assignment("disturbances.pushes.0.direction_deg=0,90")]
    records = write_stub_grid(client, tmp_path / "two.jsonl", two, tmp_path / "s")
    assert [r["fields"] for r in records] == [
        {"disturbances.pushes.0.force": f, "disturbances.pushes.0.direction_deg": d} for f in (60.0, 90.0, 120.0)
        for d in (0.0, 90.0)]
    assert plot_sweep(tmp_path / "two.jsonl", tmp_path / "heat.png", "value").stat().st_size > 0
    assert cli_main(["sweep", "--plot", str(tmp_path / "two.jsonl"), "--metric", "survived",
                     "--output-dir", str(tmp_path / "redrawn")]) == 0
    assert (tmp_path / "redrawn" / "sweep.png").stat().st_size > 0
    one = [parse_assignment("environment.friction=0.5,1.0"), parse_assignment("experiment.duration=2")]
    write_stub_grid(client, tmp_path / "one.jsonl", one, tmp_path / "s")
    assert plot_sweep(tmp_path / "one.jsonl", tmp_path / "line.png", "value").stat().st_size > 0
    three = two + [parse_assignment("environment.friction=0.5,1.0")]
    write_stub_grid(client, tmp_path / "three.jsonl", three, tmp_path / "s")
    with pytest.raises(ValueError, match="1 or 2 swept fields, got 3"):
        plot_sweep(tmp_path / "three.jsonl", tmp_path / "x.png")
    with pytest.raises(ValueError, match="'nope' is not in the trials' summaries"):
        plot_sweep(tmp_path / "two.jsonl", tmp_path / "x.png", "nope")
    envelope_file = tmp_path / "env.jsonl"
    with DaskSweep(envelope_file, {"experiment": "envelope"}, client=client):
        pass
    with pytest.raises(ValueError, match="not the results of 'hid-drake sweep'"):
        plot_sweep(envelope_file, tmp_path / "x.png")


@pytest.mark.slow
def test_sweep_cli_runs_the_full_chain_and_resumes(tmp_path, capsys):
    """hid-drake sweep end to end on its own LocalCluster: two short full-chain trials,
    the file, summary.json and the figure; --resume then runs nothing again."""
    argv = ["sweep", "--set", "experiment.duration=0.4", "--set", "disturbances.pushes.0.start_time=0.1",
            "--set", "disturbances.pushes.0.force=0,60", "--workers", "2", "--quiet",
            "--output-dir", str(tmp_path)]
    assert cli_main(argv) == 0
    out = capsys.readouterr().out
    assert "2 trials (2 run, 0 from the file)" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [t["fields"] for t in summary["trials"]] == [
        {"experiment.duration": 0.4, "disturbances.pushes.0.start_time": 0.1, "disturbances.pushes.0.force": f} for f in (0.0, 60.0)]
    assert all(t["simulated_time_s"] == pytest.approx(0.4) for t in summary["trials"])
    assert (tmp_path / "sweep.png").stat().st_size > 0
    header, records = read_results(tmp_path / "trials.jsonl")
    assert load_scenario(data=header["base_scenario"]).actuation.kind == "hydraulic"  # the full chain
    assert cli_main(argv + ["--resume"]) == 0
    assert "2 trials (0 run, 2 from the file)" in capsys.readouterr().out


def test_envelope_cli_checks_the_engine_options(tmp_path, capsys):
    def error(*argv):
        assert cli_main(["envelope", *argv, "--output-dir", str(tmp_path)]) == 2
        return capsys.readouterr().err
    assert "need --engine dask" in error("--engine", "process-pool", "--resume")
    assert "--resume" in error("--resume")  # nothing to resume
    assert "127.0.0.1 or localhost only" in error("--dashboard", "0.0.0.0:8787")
    assert not (tmp_path / "trials.jsonl").exists()


def test_the_results_file_keeps_an_old_sweep_and_names_a_broken_line(tmp_path):
    from hid_drake.experiments.sweep import ResultsFile
    path = tmp_path / "trials.jsonl"
    first = ResultsFile(path, {"sweep": 1})
    first.append({"key": "a", "fields": {}, "summary": {"survived": True}})
    first.close()
    old_text = path.read_text()
    ResultsFile(path, {"sweep": 2}).close()  # a new sweep without resume: the old one kept
    assert (tmp_path / "trials.jsonl.previous").read_text() == old_text
    assert read_results(path) == ({"sweep": 2}, [])
    path.write_text(old_text.replace('"key"', '"kee"') + '{"key":"b"}\n')
    with pytest.raises(ValueError, match=r"trials.jsonl:2: not a trial record"):
        read_results(path)
    path.write_text('{"sweep": 1}\n')
    with pytest.raises(ValueError, match=r"trials.jsonl:1: not a sweep results file"):
        read_results(path)
