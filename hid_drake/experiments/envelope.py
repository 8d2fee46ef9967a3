"""The push-survival envelope: the largest survivable impulse per direction (issue 10).

For each controller (the HID with the Table II hierarchy, and the baseline of
Righetti & Schaal 2012 [8]) and each of 8 horizontal directions (0 = a force
forward, +x; 90 = to the left), the largest force of a `EnvelopeSettings.push_duration`
(0.1 s) push at the pelvis that the robot survives is found by bisection on the
force; the impulse is force x duration. What counts as surviving is
``EnvelopeSettings.criterion`` (`trial_passed`):

- "standing" (default): ``summary["survived"]`` of `compute_balance_metrics`: upright
  (pelvis above 0.7 of its height, no sole tilted past 30 deg, CoM within 0.25 m
  horizontally), settled (torque errors and joint speeds back under
  `SETTLED_CRITERIA` within 1 s of the push's end, no sustained oscillation), no sole
  slid more than 1 cm nor tilted more than 5 deg, no torque pinned at its limit for
  more than 0.2 s (`FAILURE_LIMITS`), over a record that goes on ``settle_time`` after
  the push (a simulation failure is a fall): the push was absorbed with the feet in
  place and the robot came to rest;
- "recovered": standing, and the CoM back within the recovery tolerance (1 cm) by the
  end.

Falls are cut short by `fall_detector`.

The loop: every trial runs the full chain (hydraulics, the Eq. 15 loop, realistic
sensors, the estimator: `Scenario`'s defaults) unless the sweep's scenario fields
say otherwise (``**IDEAL_LOOP``: the controller alone, ideal torques, the true state,
ideal sensors).

Parallel and distributed runs
-----------------------------
The unit of work is the pure function `push_trial`: ``Scenario -> dict``
(a small JSON-able summary); it has no side effects, and the same scenario gives
the same summary. A sweep is rounds of bisection; in each round the midpoints of
every open bracket are mapped over `push_trial` at once, so the parallelism is
(controllers x directions) per round. ``map_fn(function, scenarios)`` is anything
that maps a function over a list and returns the results in order:

- default: ``concurrent.futures.ProcessPoolExecutor(workers).map`` (spawned
  processes; ``workers=1`` runs in this process with the built-in ``map``);
- Dask: ``client = dask.distributed.Client(address)`` then
  ``map_fn=lambda f, xs: client.gather(client.map(f, xs))`` (or
  ``client.get_executor().map``);
- Ray: ``from ray.util.multiprocessing import Pool`` then ``map_fn=Pool().map``
  (or ``map_fn=lambda f, xs: ray.get([ray.remote(f).remote(x) for x in xs])``).

Each worker needs ``hid_drake`` installed (the scenarios and summaries are plain
dataclasses and dicts, so they pickle).

On Dask with nothing lost (``engine``, a `hid_drake.experiments.sweep.DaskSweep`;
``hid-drake envelope`` uses it by default): the bisections are not run in rounds
but each (controller, direction) submits its next trial as soon as its previous
one finishes (the cells run side by side, none waits for the slowest of a
round); every trial is appended to the engine's results file as it finishes, a
resumed sweep reads back the trials already on file, and a worker lost mid-trial
is replaced by the scheduler. The bisection of a cell depends only on its own
trials, so the envelope is the same as with ``map_fn``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hid_drake.diagrams.scenario import (
    ControllerScenario,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
)
from hid_drake.experiments.outputs import output_folder, save_figure, write_summary

__all__ = ["DIRECTIONS_DEG", "SAGITTAL_DIRECTIONS_DEG", "CRITERIA", "EnvelopeSettings", "Bracket",
           "trial_passed",
           "push_scenario", "push_trial", "process_pool_map", "survival_envelope",
           "envelope_header",
           "plot_envelope", "write_envelope_outputs"]

DIRECTIONS_DEG = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
CRITERIA = ("standing", "recovered")
SAGITTAL_DIRECTIONS_DEG = (0.0, 180.0)


@dataclass(frozen=True)
class EnvelopeSettings:
    """force_max: the top of the bisection bracket [N] (checked first when
    ``check_force_max``; a direction that survives it is reported as ">=").
    iterations: bisection steps after that (resolution force_max / 2^iterations).
    push_start, push_duration [s]; settle_time [s]: how long the record goes on
    after the push (>= 1.5 s for survival to be judged by the balance metrics; the
    default 2 s leaves the settled verdict's window, 1 s, and a full second after it).
    criterion: "standing" or "recovered" (module docstring, `trial_passed`)."""
    force_max: float = 400.0
    iterations: int = 6
    check_force_max: bool = True
    push_start: float = 0.5
    push_duration: float = 0.1
    settle_time: float = 2.0
    body: str = ""        # the robot's floating-base body
    criterion: str = "standing"

    def validate(self) -> None:
        if self.criterion not in CRITERIA:
            raise ValueError(f"criterion must be one of {CRITERIA}, got {self.criterion!r}")
        for name in ("force_max", "push_duration", "settle_time"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if not (np.isfinite(self.push_start) and self.push_start >= 0):
            raise ValueError(f"push_start must be >= 0, got {self.push_start}")
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ValueError(f"iterations must be an integer >= 0, got {self.iterations}")


@dataclass
class Bracket:
    """The bisection state of one (controller, direction): ``survived`` [N] is the
    largest force survived so far, ``fell`` [N] the smallest that failed the criterion
    (made it fall, or with "recovered" also: not absorbed in place; None if none did:
    then ``survived`` is a lower bound only)."""
    controller: str
    direction_deg: float
    survived: float = 0.0
    fell: float | None = None
    trials: list = field(default_factory=list)

    def next_force(self, settings: EnvelopeSettings) -> float:
        top = settings.force_max if self.fell is None else self.fell
        return 0.5 * (self.survived + top)

    def record(self, force: float, summary: dict, criterion: str = "standing") -> None:
        self.trials.append({"force_n": force, **summary})
        if trial_passed(summary, criterion):
            self.survived = max(self.survived, force)
        else:
            self.fell = force if self.fell is None else min(self.fell, force)


def trial_passed(summary: dict, criterion: str = "standing") -> bool:
    """Whether a trial's summary counts as surviving under ``criterion`` (module docstring)."""
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    if not summary["survived"]:
        return False
    if criterion == "standing":
        return True
    return summary.get("recovery_time_s") is not None


def push_scenario(controller: str, direction_deg: float, force: float,
                  settings: EnvelopeSettings = EnvelopeSettings(), meshcat: bool = False,
                  overrides=(), **sections) -> Scenario:
    """The scenario of one trial: one push of ``force`` N in ``direction_deg`` (headless
    unless ``meshcat``; the full chain unless ``sections`` set actuation, estimator or
    sensors, e.g. ``**IDEAL_LOOP``: the scenario's sections and choices by keyword, each
    replacing the trial's own), then ``overrides`` ((field, text) pairs,
    `apply_overrides`: the command line's, e.g. ``robot.name``)."""
    from hid_drake.diagrams.overrides import apply_overrides
    push = PushScenario(start_time=settings.push_start, duration=settings.push_duration,
                        force=float(force), direction_deg=float(direction_deg), body=settings.body)
    own = {"controller": ControllerScenario(name=controller),
           "experiment": ExperimentScenario(
               duration=settings.push_start + settings.push_duration + settings.settle_time,
               meshcat=meshcat),
           "disturbances": DisturbancesScenario(pushes=[push])}
    return apply_overrides(Scenario(**{**own, **sections}), overrides)


#: The summary keys a trial returns.
TRIAL_KEYS = ("survived", "upright", "settled", "failures", "survival_judged", "stopped",
              "max_com_deviation_m",
              "recovery_time_s", "max_sole_slip_m", "min_cop_margin_m", "max_sole_tilt_deg",
              "controller_tick_ms", "wall_time_s", "simulated_time_s")


def push_trial(scenario: Scenario) -> dict:
    """The unit of work: simulate one scenario and return its summary (a JSON-able
    dict of `TRIAL_KEYS`). Pure: no side effects, same scenario -> same summary
    (apart from the timings). Falls end early (`fall_detector`)."""
    from hid_drake.experiments.balance import run_balance
    run = run_balance(scenario, stop_when_fallen=True)
    return {k: run.summary.get(k) for k in TRIAL_KEYS}


def process_pool_map(workers: int | None):
    """``map_fn`` over a ProcessPoolExecutor of ``workers`` spawned processes (None: one
    per core); ``workers=1``: the built-in map, in this process. Returns (map_fn,
    close)."""
    if workers == 1:
        return map, (lambda: None)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    return pool.map, pool.shutdown


def survival_envelope(controllers=("hid", "baseline"), directions_deg=DIRECTIONS_DEG,
                      settings: EnvelopeSettings = EnvelopeSettings(), workers: int | None = None,
                      map_fn=None, progress=None, trial=None, engine=None,
                      **scenario_fields) -> dict:
    """Bisect the largest survivable push for every (controller, direction).

    ``map_fn(trial, scenarios) -> summaries`` (in order) runs each round; by
    default a process pool of ``workers`` (see the module docstring for Dask and
    Ray). ``progress(done, total, text)`` is called after every trial (``total``
    is the planned number of trials; results arrive in order). Other ``Scenario`` fields (robot,
    formulation, ...) by keyword. ``trial`` replaces `push_trial` (a picklable
    function scenario -> dict with "survived"). ``engine``: a
    `hid_drake.experiments.sweep.DaskSweep` instead of ``map_fn`` (module
    docstring; ``progress`` then goes to the engine). Returns the envelope summary.
    """
    settings.validate()
    if not controllers or not directions_deg:
        raise ValueError("need at least one controller and one direction")
    trial = push_trial if trial is None else trial
    brackets = [Bracket(c, float(d)) for c in controllers for d in directions_deg]
    rounds = settings.iterations + (1 if settings.check_force_max else 0)
    total, done = rounds * len(brackets), 0
    if engine is not None:
        start = time.perf_counter()
        _bisect_on_engine(engine, brackets, rounds, settings, trial, scenario_fields)
        return _envelope_summary(brackets, settings, controllers, directions_deg,
                                 time.perf_counter() - start, scenario_fields)
    close = lambda: None  # noqa: E731
    if map_fn is None:
        map_fn, close = process_pool_map(workers)
    start = time.perf_counter()
    try:
        for r in range(rounds):
            if settings.check_force_max and r == 0:
                forces = [settings.force_max] * len(brackets)
            else:
                forces = [b.next_force(settings) for b in brackets]
            scenarios = [push_scenario(b.controller, b.direction_deg, f, settings,
                                       **scenario_fields) for b, f in zip(brackets, forces)]
            for bracket, force, summary in zip(brackets, forces, map_fn(trial, scenarios)):
                bracket.record(force, summary, settings.criterion)
                done += 1
                if progress is not None:
                    progress(done, total, f"round {r + 1}/{rounds}")
    finally:
        close()
    return _envelope_summary(brackets, settings, controllers, directions_deg,
                             time.perf_counter() - start, scenario_fields)


def envelope_header(controllers, directions_deg, settings: EnvelopeSettings, trial,
                    **scenario_fields) -> dict:
    """The results file's header of an envelope on a `DaskSweep` (what a resumed file
    must match)."""
    return {"experiment": "envelope", "controllers": list(controllers),
            "directions_deg": [float(d) for d in directions_deg], "settings": asdict(settings),
            "scenario_fields": dict(scenario_fields),
            "trial": f"{trial.__module__}.{trial.__qualname__}"}


def _bisect_on_engine(engine, brackets, rounds, settings, trial, scenario_fields) -> None:
    """Every bracket's ``rounds`` trials on ``engine``: a bracket's next force when its
    previous trial is in (`Bracket.next_force`)."""
    from hid_drake.experiments.sweep import Trial
    cells = {(b.controller, b.direction_deg): b for b in brackets}

    def trial_of(bracket, force):
        # the trial's number in its cell too: a cell that survives force_max tries it again
        key = (f"{bracket.controller} {bracket.direction_deg:g} deg #{len(bracket.trials) + 1} "
               f"{force:.17g} N")
        fields = {"controller": bracket.controller, "direction_deg": bracket.direction_deg,
                  "force_n": force}
        return Trial(key, fields, push_scenario(bracket.controller, bracket.direction_deg, force,
                                                settings, **scenario_fields))

    def follow_up(done, record):
        bracket = cells[(done.fields["controller"], done.fields["direction_deg"])]
        bracket.record(done.fields["force_n"], record["summary"], settings.criterion)
        if len(bracket.trials) < rounds:
            return [trial_of(bracket, bracket.next_force(settings))]
        return []

    first = [trial_of(b, settings.force_max if settings.check_force_max else b.next_force(settings))
             for b in brackets if rounds > 0]
    engine.run(first, trial, follow_up, total=rounds * len(brackets))


def _envelope_summary(brackets, settings, controllers, directions, wall, fields) -> dict:
    results = {c: {} for c in controllers}
    for b in brackets:
        results[b.controller][f"{b.direction_deg:g}"] = {
            "direction_deg": b.direction_deg,
            "max_survived_force_n": b.survived,
            "min_fallen_force_n": b.fell,
            "max_survived_impulse_ns": b.survived * settings.push_duration,
            "lower_bound_only": b.fell is None,
            "trials": b.trials,
        }
    ranking = {}
    if "hid" in results and "baseline" in results:
        for d in directions:
            key = f"{float(d):g}"
            ranking[key] = (results["hid"][key]["max_survived_force_n"]
                            - results["baseline"][key]["max_survived_force_n"])
    pushed = push_scenario(brackets[0].controller, brackets[0].direction_deg, settings.force_max,
                           settings, **fields).disturbances.pushes[0]   # (as the overrides left it)
    return {
        "experiment": "envelope",
        "settings": asdict(settings),
        "push_body": pushed.body or "floating-base body",
        "resolution_n": settings.force_max / 2 ** settings.iterations,
        "scenario_fields": dict(fields),
        "results": results,
        "hid_minus_baseline_force_n": ranking,
        "num_trials": sum(len(b.trials) for b in brackets),
        "wall_time_s": wall,
        "paper": "no numbers: the HID recovered from pushes under which [8] fell (Sect. IV-B)",
    }


def plot_envelope(summary: dict, path, dpi: int = 130) -> Path:
    """Polar plot of the largest survivable impulse [N s] per push direction, one closed
    line per controller; 0 deg (a push forward) at the top, 90 deg (to the left) on
    the left, as seen from above; the band reaches to the smallest impulse that made
    the robot fall (the bisection bracket)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    duration = summary["settings"]["push_duration"]
    fig = plt.figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)
    colors = {"hid": "tab:blue", "baseline": "tab:red"}
    labels = {"hid": "HID (Table II)", "baseline": "baseline [8]"}
    for controller, per_direction in summary["results"].items():
        entries = sorted(per_direction.values(), key=lambda e: e["direction_deg"])
        theta = np.radians([e["direction_deg"] for e in entries])
        low = np.array([e["max_survived_impulse_ns"] for e in entries])
        high = np.array([(e["min_fallen_force_n"] or e["max_survived_force_n"]) * duration
                         for e in entries])
        closed = lambda a: np.append(a, a[:1])  # noqa: E731
        color = colors.get(controller, None)
        ax.plot(closed(theta), closed(low), "o-", color=color, lw=1.6,
                label=labels.get(controller, controller))
        ax.fill_between(closed(theta), closed(low), closed(high), color=color, alpha=0.15)
        for e, t, r in zip(entries, theta, low):
            if e["lower_bound_only"]:
                ax.annotate("≥", (t, r), xytext=(4, 4), textcoords="offset points", color=color)
    ax.set_xticks(np.radians(DIRECTIONS_DEG))
    ax.set_xticklabels(["0° forward", "45°", "90° left", "135°", "180° backward", "225°",
                        "270° right", "315°"], fontsize=8)
    ax.set_rlabel_position(112)
    criterion = summary["settings"].get("criterion", "standing")
    ax.set_title(f"Largest impulse [N s] of a {duration:g} s push at the "
                 f"{summary.get('push_body') or summary['settings']['body']} the robot survives "
                 f"({criterion})\n"
                 f"(direction of the force, seen from above; "
                 f"band: bisection bracket, resolution {summary['resolution_n'] * duration:.2g}"
                 f" N s)", fontsize=9)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.12), fontsize=8)
    return save_figure(fig, path, dpi)


def write_envelope_outputs(summary: dict, output_dir) -> list[Path]:
    """envelope.png and summary.json into ``output_dir``."""
    out = output_folder(output_dir)
    return [plot_envelope(summary, out / "envelope.png"), write_summary(summary, out)]
