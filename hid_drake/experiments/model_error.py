"""The model-error experiment (the paper, Sect. IV-B).

The paper's controller ran on a CAD model without the hoses, the electronics and the
joint friction, and its predicted CoPs matched the ones the foot F/T sensors measured to
"about 2 cm". Here the same push is simulated twice on the full chain (hydraulics
behind the Eq. 15 loop, realistic sensors, the estimator; ``ideal_loop=True``: the
controller alone, `IDEAL_LOOP`): once with a perfect model, once with
`ModelErrorConfig.documented()`, a model lighter than the robot as the paper's was
(controller model: masses −10 %, inertias −13 % more, pelvis and torso CoM 1 cm
forward; simulated robot: 2 N m s/rad + 1 N m joint friction). The summary gives the
mean, p95 and max of the loaded-foot CoP prediction error beside the paper's ~2 cm.

The CoP comparison counts only the samples where the foot carries load: its true normal
force above ``load_fraction`` × the robot's weight (default 20 %), where a CoP is well
defined and what the paper's sensors report; a nearly unloaded foot's CoP is a ratio of
two small numbers.

`run_model_error` returns a `ModelErrorResult`; `write_outputs` writes ``summary.json``
and ``model_error_cop.png`` (CoP predicted vs measured per foot and axis, error histogram).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hid_drake.diagrams.overrides import apply_overrides
from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
)
from hid_drake.experiments.balance import BalanceRun, run_balance
from hid_drake.model_error import ModelErrorConfig
from hid_drake.experiments.outputs import output_folder, write_summary

__all__ = ["PAPER_COP_PREDICTION_ERROR_M", "DEFAULT_LOAD_FRACTION", "LoadedCopErrors",
           "ModelErrorResult", "loaded_cop_errors", "model_error_scenarios", "run_model_error", "write_outputs"]

#: The paper's predicted-vs-measured CoP agreement on the real robot ("about 2 cm").
PAPER_COP_PREDICTION_ERROR_M = 0.02
#: A foot counts as loaded above this fraction of the robot's weight.
DEFAULT_LOAD_FRACTION = 0.2
GRAVITY = 9.81


@dataclass
class LoadedCopErrors:
    """‖measured − predicted CoP‖ [m] on the loaded samples of each foot."""
    time: np.ndarray                              # (T,) s
    normal_force: dict[str, np.ndarray]           # foot -> (T,) N, true
    loaded: dict[str, np.ndarray]                 # foot -> (T,) bool
    error: dict[str, np.ndarray]                  # foot -> (T,) m, NaN where not loaded
    weight_n: float

    def all_errors(self) -> np.ndarray:
        values = [e[self.loaded[n]] for n, e in self.error.items()]
        return np.concatenate(values) if values else np.zeros(0)

    def summary(self) -> dict:
        def stats(e):
            if e.size == 0:
                return {"samples": 0, "mean_m": None, "median_m": None, "p95_m": None, "max_m": None}
            return {"samples": int(e.size), "mean_m": float(np.mean(e)), "median_m": float(np.median(e)),
                    "p95_m": float(np.percentile(e, 95)), "max_m": float(np.max(e))}
        out = stats(self.all_errors())
        out["per_foot"] = {n: stats(e[self.loaded[n]]) for n, e in self.error.items()}
        return out


@dataclass
class ModelErrorResult:
    runs: dict[str, BalanceRun]                   # "perfect_model", "model_error"
    cop_errors: dict[str, LoadedCopErrors]
    summary: dict = field(default_factory=dict)


def loaded_cop_errors(run: BalanceRun, load_fraction: float = DEFAULT_LOAD_FRACTION) -> LoadedCopErrors:
    """The CoP prediction errors of ``run`` where a foot's true normal force exceeds
    ``load_fraction`` × the simulated robot's weight (its true mass, ``CalcTotalMass``)."""
    if not (np.isfinite(load_fraction) and 0 < load_fraction < 1):
        raise ValueError(f"load_fraction must be in (0, 1), got {load_fraction}")
    sim, log = run.simulation, run.log
    plant = sim.plant
    mass = plant.CalcTotalMass(plant.CreateDefaultContext(), [sim.station.instance])
    weight = mass * GRAVITY
    normal_log = sim.loggers["foot_normal_forces"].FindLog(run.context)
    idx = np.clip(np.searchsorted(normal_log.sample_times(), log.time - 1e-9), 0, normal_log.num_samples() - 1)
    forces = normal_log.data().T[idx]
    normal, loaded, error = {}, {}, {}
    for i, name in enumerate(log.contact_names):
        normal[name] = forces[:, i]
        diff = log.cop_measured[name] - log.cop_predicted[name]
        ok = np.all(np.isfinite(diff), axis=1) & (forces[:, i] > load_fraction * weight)
        loaded[name] = ok
        e = np.full(len(log.time), np.nan)
        e[ok] = np.linalg.norm(diff[ok], axis=1)
        error[name] = e
    return LoadedCopErrors(log.time, normal, loaded, error, float(weight))


def default_push(short: bool = False) -> PushScenario:
    """100 N for 0.1 s at the pelvis from behind (t = 1.0 s; 0.5 s in the short mode)."""
    return PushScenario(start_time=0.5 if short else 1.0, duration=0.1, force=100.0, direction_deg=0.0)


def model_error_scenarios(error: ModelErrorConfig | None = None,
                          pushes: list[PushScenario] | None = None, duration: float | None = None,
                          short: bool = False, ideal_loop: bool = False, overrides=(),
                          **sections) -> dict:
    """The two scenarios of `run_model_error` by label ("perfect_model", "model_error"),
    validated; ``sections``: the scenario's sections and choices by keyword (e.g.
    ``controller=ControllerScenario(name="baseline")``), each replacing the run's own."""
    error = ModelErrorConfig.documented() if error is None else error
    error.validate()
    pushes = [default_push(short)] if pushes is None else pushes
    duration = (2.1 if short else 3.0) if duration is None else duration
    loop = dict(IDEAL_LOOP) if ideal_loop else {}
    scenarios = {}
    for label, model_error in (("perfect_model", ModelErrorConfig()), ("model_error", error)):
        own = {"experiment": ExperimentScenario(duration=duration, meshcat=False),
               "disturbances": DisturbancesScenario(pushes=copy.deepcopy(pushes)), **loop}
        scenario = apply_overrides(Scenario(**{**own, **copy.deepcopy(sections)},
                                            model_error=model_error), overrides)
        scenario.validate()
        scenarios[label] = scenario
    return scenarios


def run_model_error(error: ModelErrorConfig | None = None, pushes: list[PushScenario] | None = None,
                    duration: float | None = None, short: bool = False,
                    load_fraction: float = DEFAULT_LOAD_FRACTION, progress=None, meshcat=None,
                    ideal_loop: bool = False, overrides=(), **sections) -> ModelErrorResult:
    """The push with a perfect model and with ``error`` (default `ModelErrorConfig.documented`),
    on the full chain (``ideal_loop``: `IDEAL_LOOP`, the controller alone). ``short``:
    2.1 s, push at 0.5 s (the tests; long enough to judge survival); else 3 s.
    ``meshcat``: the run with the model error is shown and recorded there.
    ``sections`` go to `Scenario` (`model_error_scenarios`), then ``overrides``
    ((field, text) pairs, `apply_overrides`: the command line's) to both runs."""
    runs, cop = {}, {}
    scenarios = model_error_scenarios(error, pushes, duration, short, ideal_loop, overrides,
                                      **sections)
    error = scenarios["model_error"].model_error   # (as run: an override may change it)
    for label, scenario in scenarios.items():
        shown = meshcat if label == "model_error" else None
        runs[label] = run_balance(scenario, progress=progress, meshcat=shown)
        cop[label] = loaded_cop_errors(runs[label], load_fraction)
    result = ModelErrorResult(runs, cop)
    result.summary = _summary(result, error, load_fraction)
    return result


def _summary(result: ModelErrorResult, error: ModelErrorConfig, load_fraction: float) -> dict:
    keys = ("survived", "upright", "settled", "failures", "max_com_deviation_m", "recovery_time_s",
            "min_cop_margin_m", "max_sole_slip_m", "torque_tracking_rmse_nm",
            "estimator_velocity_rmse_mps")
    scenario = next(iter(result.runs.values())).scenario
    out = {"paper_cop_prediction_error_m": PAPER_COP_PREDICTION_ERROR_M,
           "loop": {"actuation": scenario.actuation.kind, "estimator": scenario.estimator.kind,
                    "sensors": scenario.sensors.kind},
           "load_fraction_of_weight": load_fraction,
           "model_error": {k: v for k, v in vars(error).items()},
           "runs": {}}
    for label, run in result.runs.items():
        entry = {k: run.summary.get(k) for k in keys}
        entry["loaded_cop_prediction_error"] = result.cop_errors[label].summary()
        entry["controller_status_counts"] = run.summary.get("controller_status_counts")
        entry["controller_tick_cpu_ms"] = run.summary.get("controller_tick_cpu_ms")
        entry["wall_time_s"] = run.summary.get("wall_time_s")
        out["runs"][label] = entry
    err = out["runs"]["model_error"]
    out["balance_holds_with_model_error"] = bool(err["survived"])
    out["loaded_cop_error_mean_m"] = err["loaded_cop_prediction_error"]["mean_m"]
    out["loaded_cop_error_p95_m"] = err["loaded_cop_prediction_error"]["p95_m"]
    out["loaded_cop_error_max_m"] = err["loaded_cop_prediction_error"]["max_m"]
    return out


def plot_cop_comparison(result: ModelErrorResult, path) -> Path:
    """CoP predicted (controller) vs measured (true contact) per foot and axis for the
    model-error run, loaded samples only, and the histogram of the loaded errors of both runs."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    run, cop = result.runs["model_error"], result.cop_errors["model_error"]
    names = run.log.contact_names
    fig, axes = plt.subplots(len(names) + 1, 2, figsize=(11, 3.0 * (len(names) + 1)))
    t = run.log.time
    for r, name in enumerate(names):
        mask = cop.loaded[name]
        for c, axis in enumerate("xy"):
            ax = axes[r, c]
            measured = np.where(mask, run.log.cop_measured[name][:, c], np.nan)
            predicted = np.where(mask, run.log.cop_predicted[name][:, c], np.nan)
            ax.plot(t, 100 * measured, label="measured (contact)")
            ax.plot(t, 100 * predicted, "--", label="predicted (controller)")
            for s, d, _ in run.log.pushes:
                ax.axvspan(s, s + d, color="0.85", zorder=0)
            ax.set_ylabel(f"{name} CoP {axis} [cm]")
            ax.set_xlabel("t [s]")
            if r == 0 and c == 0:   # above the panels, not over the traces
                ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=2)
    ax = axes[-1, 0]
    bins = np.linspace(0, max(0.03, max((e.all_errors().max() if e.all_errors().size else 0)
                                         for e in result.cop_errors.values())) * 100, 40)
    for label, e in result.cop_errors.items():
        ax.hist(100 * e.all_errors(), bins=bins, alpha=0.6, label=label)
    ax.axvline(100 * PAPER_COP_PREDICTION_ERROR_M, color="k", ls=":", label="paper ~2 cm")
    ax.set_xlabel("|CoP measured − predicted| on loaded feet [cm]")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    ax = axes[-1, 1]
    for name in names:
        ax.plot(t, cop.normal_force[name], label=name)
    ax.axhline(result.summary["load_fraction_of_weight"] * cop.weight_n, color="k", ls=":",
               label="load threshold")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("normal force [N]")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle("Model error: the controller's model lighter than the robot (masses, inertias, CoMs), "
                 "unmodelled joint friction")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def write_outputs(result: ModelErrorResult, output_dir) -> list[Path]:
    output_dir = output_folder(output_dir)
    return [plot_cop_comparison(result, output_dir / "model_error_cop.png"),
            write_summary(result.summary, output_dir)]
