"""Sweeps of trials on Dask distributed: resumable, every finished trial on disk.

A sweep is a set of trials; a trial (`Trial`) is a key, the scenario fields that
make it what it is, and a scenario. The unit of work is a pure function
``trial_fn(scenario) -> dict`` (`hid_drake.experiments.envelope.push_trial` for the
balance runs: one simulation, a JSON-able summary); every random number in a
scenario comes from its own seeds (``sensors.seed``), so a trial's summary does
not depend on the worker, the machine or the order the trials ran in (apart from
the timings, `TIMING_KEYS`).

`DaskSweep` runs trials on a ``distributed.Client``: a user's cluster
(``scheduler="tcp://host:8786"``) or a ``LocalCluster`` of ``workers`` processes on
127.0.0.1 (its dashboard on 127.0.0.1 when asked for, else off), started when the
first trial is submitted. Nothing is lost:

- each finished trial is appended to the results file (`ResultsFile`, JSON lines:
  one header line describing the sweep, then one line per trial with its key,
  fields, summary, worker and wall time), flushed and fsynced as it arrives;
- ``resume=True`` reads the file back and does not run again any trial whose key is
  in it (a sweep stopped by Ctrl-C, a crash or a lost cluster continues where it
  stopped); a header that differs from the sweep's is an error, not a mix;
- a worker process that dies mid-trial is the scheduler's business: its trials are
  run again on another worker (Dask's ``distributed.scheduler.allowed-failures``,
  3 by default, before a trial is given up as ``KilledWorker``), and since a trial
  is pure the sweep ends with the same results as a run without the loss.

A trial's follow-ups (``follow_up(trial, record) -> [Trial, ...]``) are submitted as
soon as it finishes: the envelope's bisection is sequential per (controller,
direction) but the cells run side by side (`hid_drake.experiments.envelope`).
``progress(done, total, text)`` is called after every trial (text: its key and the
ETA).

The grid sweep of ``hid-drake sweep``: `parse_assignment` reads ``FIELD=V1,V2,...``
(FIELD a dotted path into `Scenario`, list entries by index:
``disturbances.pushes.0.force``, ``model_error.mass_scale``, ``environment.friction``),
`grid_trials` makes the cartesian product of the assignments over a base scenario, `run_grid` runs it and
`plot_sweep` draws a line plot (one swept field) or a heat map (two) of a summary
metric from the results file alone.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["TIMING_KEYS", "Trial", "ResultsFile", "DaskSweep", "deterministic",
           "parse_assignment", "grid_trials", "grid_header", "run_grid",
           "sweep_summary", "plot_sweep"]

#: Summary keys that measure the machine, not the robot (left out of comparisons).
TIMING_KEYS = ("wall_time_s", "controller_tick_ms", "controller_tick_cpu_ms", "realtime_factor")


def deterministic(summary: dict) -> dict:
    """``summary`` without `TIMING_KEYS`: what must not depend on where a trial ran."""
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


@dataclass(frozen=True)
class Trial:
    """One trial: ``key`` (unique in its sweep: what the results file and ``resume``
    know it by), ``fields`` (JSON-able: what makes it this trial) and the picklable
    ``scenario`` its trial function gets."""
    key: str
    fields: dict
    scenario: object


def _json_line(record: dict) -> str:
    from hid_drake.experiments.outputs import json_default
    return json.dumps(record, default=json_default, allow_nan=True, separators=(",", ":"))


class ResultsFile:
    """The JSON-lines results file of a sweep: line 1 ``{"header": {...}}`` (what the
    sweep is), then one record per finished trial ``{"key", "fields", "summary",
    "worker", "wall_time_s"}``.

    ``resume=False``: a new file (an existing one is kept as ``<name>.previous``);
    ``resume=True``: the existing file's records are `records` (its header must equal
    ``header``; a last line cut short by a crash is dropped). `append` writes one
    record, flushed and fsynced before it returns.
    """

    def __init__(self, path, header: dict, resume: bool = False):
        self.path = Path(path)
        self.header = json.loads(_json_line(header))  # as it reads back
        self.records: dict[str, dict] = {}
        if resume and self.path.exists():
            file_header, records, good_bytes = read_results(self.path, with_length=True)
            if file_header != self.header:
                differ = sorted(k for k in set(file_header) | set(self.header)
                                if file_header.get(k) != self.header.get(k))
                raise ValueError(f"{self.path}: written by another sweep (its {', '.join(differ)} "
                                 f"differ); resume it with the same options or use another file")
            self.records = {r["key"]: r for r in records}
            with open(self.path, "r+b") as f:  # drop a cut-off last line
                f.truncate(good_bytes)
            self._file = open(self.path, "a", encoding="utf-8")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.path.exists():
                os.replace(self.path, self.path.with_name(self.path.name + ".previous"))
            self._file = open(self.path, "w", encoding="utf-8")
            self._write({"header": self.header})

    def _write(self, record: dict) -> None:
        self._file.write(_json_line(record) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, record: dict) -> None:
        if record["key"] in self.records:
            raise ValueError(f"trial {record['key']!r} is already in {self.path}")
        self._write(record)
        self.records[record["key"]] = record

    def close(self) -> None:
        self._file.close()


def read_results(path, with_length: bool = False):
    """(header, records) of a results file (records in the order they finished). A last
    line without its newline (the process died while writing it) is dropped; any
    other unreadable line is a ValueError naming the file and line. ``with_length``:
    also the byte length of the readable part."""
    path = Path(path)
    data = path.read_bytes()
    lines = data.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    elif lines:
        lines.pop()  # cut off mid-write
    header, records, length = None, [], 0
    for number, line in enumerate(lines, start=1):
        try:
            entry = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{number}: not a JSON line ({e.msg})") from None
        if number == 1:
            if not isinstance(entry, dict) or "header" not in entry:
                raise ValueError(f"{path}:1: not a sweep results file (no header line)")
            header = entry["header"]
        elif not isinstance(entry, dict) or not {"key", "summary"} <= set(entry):
            raise ValueError(f"{path}:{number}: not a trial record (needs key and summary)")
        else:
            records.append(entry)
        length += len(line) + 1
    if header is None:
        raise ValueError(f"{path}: empty, not a sweep results file")
    return (header, records, length) if with_length else (header, records)


def _run_trial(trial_fn, scenario) -> dict:
    """On a worker: the trial, its wall time and where it ran."""
    start = time.perf_counter()
    summary = trial_fn(scenario)
    wall = time.perf_counter() - start
    try:
        from distributed import get_worker
        where = get_worker().address
    except (ImportError, ValueError):
        where = "client"
    return {"summary": summary, "worker": f"{where} pid {os.getpid()}", "wall_time_s": wall}


def open_client(scheduler: str | None = None, workers: int = 2, dashboard: str | None = None,
                log=None):
    """(client, cluster): a Client of the scheduler at ``scheduler``, or of a new
    LocalCluster of ``workers`` single-threaded processes on 127.0.0.1 (cluster
    returned to be closed). ``dashboard``: the LocalCluster's dashboard address
    (e.g. "127.0.0.1:8787"), None: no dashboard. The dashboard link goes to ``log``."""
    from distributed import Client, LocalCluster
    if scheduler:
        client, cluster = Client(scheduler), None
    else:
        if int(workers) != workers or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers}")
        if dashboard is not None and not str(dashboard).startswith(("127.0.0.1:", "localhost:")):
            raise ValueError(f"the dashboard listens on 127.0.0.1 or localhost only, "
                             f"got {dashboard!r}")
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=dashboard,
                               worker_dashboard_address=None)
        client = Client(cluster)
    if log is not None and (scheduler or dashboard is not None) and client.dashboard_link:
        print(f"dask dashboard: {client.dashboard_link}", file=log, flush=True)
    return client, cluster


class DaskSweep:
    """Runs trials on Dask, appending each finished one to ``results_path`` (module
    docstring).

    client: an existing ``distributed.Client`` (not closed here); else one of
        ``scheduler`` (an address) or a LocalCluster of ``workers`` processes, opened
        when the first trial is submitted (a resumed sweep with every trial on file
        starts no cluster) and closed by `close` (or ``with``).
    header: what the sweep is (JSON-able; written first, checked on resume).
    dashboard: the LocalCluster's dashboard address on 127.0.0.1, None: off.
    progress: ``progress(done, total, text)`` after every trial.

    After `run`: ``ran`` trials were simulated, ``resumed`` read from the file.
    """

    def __init__(self, results_path, header: dict, *, client=None, scheduler: str | None = None,
                 workers: int = 2, dashboard: str | None = None, resume: bool = False,
                 progress=None, log=sys.stderr):
        self.results = ResultsFile(results_path, header, resume)
        self._client, self._owns_client, self._cluster = client, client is None, None
        self.scheduler, self.workers, self.dashboard = scheduler, workers, dashboard
        self.progress, self.log = progress, log
        self.ran = self.resumed = 0

    @property
    def client(self):
        if self._client is None:
            self._client, self._cluster = open_client(self.scheduler, self.workers,
                                                      self.dashboard, self.log)
        return self._client

    def run(self, trials, trial_fn, follow_up=None, total: int | None = None) -> list[dict]:
        """Run ``trials`` (and their follow-ups) through ``trial_fn``; the records
        (`ResultsFile`) in the order they finished. A trial whose function raises
        ends the sweep with a RuntimeError naming it (what finished is on file)."""
        from distributed import as_completed
        queue = list(trials)
        total = len(queue) if total is None else total
        finished, seen, running = [], set(), {}
        started = time.perf_counter()
        ran_before = self.ran
        completed = None

        def finish(trial, record):
            finished.append(record)
            if self.progress is not None:
                ran = self.ran - ran_before
                left = max(total - len(finished), 0)
                eta = ((time.perf_counter() - started) / ran * left) if ran else float("nan")
                eta_text = f"ETA {eta:.0f} s" if math.isfinite(eta) else "ETA -"
                self.progress(len(finished), total, f"{trial.key}  {eta_text}")
            if follow_up is not None:
                queue.extend(follow_up(trial, record))

        try:
            while True:
                while queue:
                    trial = queue.pop(0)
                    if trial.key in seen:
                        raise ValueError(f"two trials with the key {trial.key!r}")
                    seen.add(trial.key)
                    saved = self.results.records.get(trial.key)
                    if saved is not None:
                        self.resumed += 1
                        finish(trial, saved)
                        continue
                    future = self.client.submit(_run_trial, trial_fn, trial.scenario, pure=False)
                    running[future] = trial
                    if completed is None:
                        completed = as_completed([future])
                    else:
                        completed.add(future)
                if not running:
                    break
                future = next(completed)
                trial = running.pop(future)
                try:
                    outcome = future.result()
                except Exception as e:
                    raise RuntimeError(f"trial {trial.key!r} failed: {type(e).__name__}: {e}") \
                        from e
                record = {"key": trial.key, "fields": trial.fields, **outcome}
                self.results.append(record)
                self.ran += 1
                finish(trial, json.loads(_json_line(record)))  # as it reads back
        finally:
            if running and self._client is not None:
                self._client.cancel(list(running))
        return finished

    def close(self) -> None:
        self.results.close()
        if self._owns_client and self._client is not None:
            self._client.close()
            if self._cluster is not None:
                self._cluster.close()
            self._client = self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --- the grid sweep over scenario fields ------------------------------------------


def parse_assignment(text: str) -> tuple[str, list[str]]:
    """``"FIELD=V1,V2,..."`` -> (FIELD, [V1, V2, ...]) (the values as text)."""
    field, sep, values = text.partition("=")
    field = field.strip()
    values = [v.strip() for v in values.split(",")]
    if not sep or not field or not all(values):
        raise ValueError(f"{text!r}: expected FIELD=VALUE[,VALUE...] "
                         f"(e.g. disturbances.pushes.0.force=60,90)")
    return field, values


def grid_trials(base, assignments) -> list[Trial]:
    """The cartesian product of ``assignments`` ([(field, [text, ...]), ...]) over a
    copy of the scenario ``base`` (headless), each trial checked
    (`hid_drake.diagrams.overrides.set_field`, then
    ``validate``: a ValueError naming the field and value); the key lists the fields
    and values, e.g. ``disturbances.pushes.0.force=60.0 environment.friction=0.8``."""
    fields = [f for f, _ in assignments]
    if len(set(fields)) != len(fields):
        raise ValueError(f"a field is set twice: {', '.join(fields)}")
    from hid_drake.diagrams.overrides import set_field
    trials = []
    for combination in itertools.product(*(values for _, values in assignments)):
        scenario = copy.deepcopy(base)
        scenario.experiment.meshcat = False
        chosen = {}
        for field, text in zip(fields, combination):
            chosen[field] = set_field(scenario, field, text)
        try:
            scenario.validate()
        except ValueError as e:
            setting = " ".join(f"{f}={t}" for f, t in zip(fields, combination))
            raise ValueError(f"{setting}: {e}") from None
        key = " ".join(f"{f}={v!r}" for f, v in chosen.items())
        trials.append(Trial(key, chosen, scenario))
    return trials


def grid_header(base, assignments, trial_name: str) -> dict:
    """The results file's header of a grid sweep: the base scenario (YAML), the
    assignments and the trial function's name."""
    from pydrake.common.yaml import yaml_dump_typed
    return {"experiment": "sweep", "trial": trial_name, "base_scenario": yaml_dump_typed(base),
            "assignments": [[f, list(v)] for f, v in assignments]}


def run_grid(engine: DaskSweep, trials, trial_fn) -> list[dict]:
    """The grid's records, in the order of ``trials``."""
    records = {r["key"]: r for r in engine.run(trials, trial_fn)}
    return [records[t.key] for t in trials]


def sweep_summary(header: dict, records) -> dict:
    """summary.json of a grid sweep: the swept fields and every trial's fields and
    summary (without timings), in order."""
    swept = [[f, v] for f, v in header["assignments"] if len(v) > 1]
    return {"experiment": "sweep", "swept_fields": swept,
            "fixed_fields": {f: v[0] for f, v in header["assignments"] if len(v) == 1},
            "num_trials": len(records),
            "num_survived": sum(bool(r["summary"].get("survived")) for r in records),
            "trials": [{"key": r["key"], "fields": r["fields"], **deterministic(r["summary"])}
                       for r in records],
            "wall_time_s_total": sum(r.get("wall_time_s") or 0.0 for r in records)}


def _metric_value(summary: dict, metric: str) -> float:
    value = summary.get(metric)
    if value is None:
        return float("nan")
    if isinstance(value, (bool, int, float)):
        return float(value)
    raise ValueError(f"metric {metric!r} is not a number (it is {type(value).__name__})")


def plot_sweep(results_path, path, metric: str = "max_com_deviation_m", dpi: int = 130) -> Path:
    """From the results file alone: ``metric`` of every trial against the swept field
    (a line plot) or the two swept fields (a heat map, each cell annotated); trials in
    which the robot fell are marked (a red x, a hatched cell). A file of another
    sweep or with 0 or more than 2 swept fields is a ValueError."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from hid_drake.experiments.outputs import save_figure

    header, records = read_results(results_path)
    if header.get("experiment") != "sweep":
        raise ValueError(f"{results_path}: not the results of 'hid-drake sweep'")
    swept = [(f, v) for f, v in header["assignments"] if len(v) > 1]
    if len(swept) not in (1, 2):
        raise ValueError(f"{results_path}: a plot needs 1 or 2 swept fields, got {len(swept)}")
    if records and metric not in records[0]["summary"]:
        from hid_drake.yaml_config import closest
        raise ValueError(f"metric {metric!r} is not in the trials' summaries"
                         f"{closest(metric, records[0]['summary'])}")
    by_values = {}
    for r in records:
        by_values[tuple(str(r["fields"][f]) for f, _ in swept)] = r["summary"]

    def cell(*values):
        """The summary of the trial with these values (as given on the command line)."""
        for key, summary in by_values.items():
            if all(_same_value(k, v) for k, v in zip(key, values)):
                return summary
        return None

    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    if len(swept) == 1:
        (field, values), = swept
        summaries = [cell(v) for v in values]
        try:
            x = [float(v) for v in values]
        except ValueError:
            x = list(range(len(values)))
            ax.set_xticks(x, values)
        y = [float("nan") if s is None else _metric_value(s, metric) for s in summaries]
        ax.plot(x, y, "o-", color="tab:blue", label=metric)
        fell = [i for i, s in enumerate(summaries) if s is not None and not s.get("survived")]
        if fell:
            ax.plot([x[i] for i in fell], [y[i] for i in fell], "x", color="tab:red", ms=10,
                    mew=2, label="fell")
        ax.set_xlabel(field)
        ax.set_ylabel(metric)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    else:
        (row_field, rows), (col_field, cols) = swept
        grid = np.full((len(rows), len(cols)), np.nan)
        for i, rv in enumerate(rows):
            for j, cv in enumerate(cols):
                s = cell(rv, cv)
                if s is not None:
                    grid[i, j] = _metric_value(s, metric)
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        fig.colorbar(image, ax=ax, label=metric)
        for i, rv in enumerate(rows):
            for j, cv in enumerate(cols):
                s = cell(rv, cv)
                if s is None:
                    continue
                if not s.get("survived"):
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                               hatch="xx", edgecolor="tab:red", lw=0))
                text = "n/a" if math.isnan(grid[i, j]) else f"{grid[i, j]:.3g}"
                ax.text(j, i, text + ("" if s.get("survived") else "\nfell"), ha="center",
                        va="center", fontsize=8, color="white")
        ax.set_xticks(range(len(cols)), cols)
        ax.set_yticks(range(len(rows)), rows)
        ax.set_xlabel(col_field)
        ax.set_ylabel(row_field)
    fixed = ", ".join(f"{f}={v[0]}" for f, v in header["assignments"] if len(v) == 1)
    ax.set_title(f"{metric} over {len(records)} trials" + (f"\n({fixed})" if fixed else ""),
                 fontsize=9)
    return save_figure(fig, path, dpi)


def _same_value(recorded: str, given: str) -> bool:
    """A field's recorded value (converted) against the text given on the command line."""
    if recorded == given:
        return True
    try:
        return float(recorded) == float(given)
    except ValueError:
        return False
