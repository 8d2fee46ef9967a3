"""Equality check of the controller's per-tick results across code changes.

``--record FILE`` simulates the push scenario (Table II, both formulations), keeps
``--samples`` of the logged robot states, replays them in order through a fresh
controller (``controller.solve``, the per-tick path) and saves the states with every
result (y, tau, per-level cost / optimal cost / status).  ``--check FILE`` replays the
saved states through a fresh controller of the current code and compares:

    python benchmarks/replay_check.py --record /tmp/ref.npz      # on the old code
    python benchmarks/replay_check.py --check /tmp/ref.npz       # on the new code

It reports the largest relative difference (|a - b| / (1 + |b|)) of y and tau and the
number of bit-identical ticks, and fails above ``--tolerance`` (default 1e-9).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    ControllerScenario,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
)
from hid_drake.diagrams.simulation import build_simulation
from hid_drake.experiments.balance import simulate

FORMULATIONS = ("full", "decomposed")


def _scenario(formulation, duration, hierarchy):
    return Scenario(
        **IDEAL_LOOP, controller=ControllerScenario(hierarchy=hierarchy, formulation=formulation),
        experiment=ExperimentScenario(duration=duration, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.5, duration=0.1,
                                                               force=100.0)]))


def replay(formulation, states, hierarchy):
    """Results of a fresh controller on ``states`` (in order)."""
    sim = build_simulation(_scenario(formulation, 1.0, hierarchy))
    controller = sim.controller
    nq = controller.whole_body_model.nq
    inverse_dynamics = controller.inverse_dynamics()
    ys, taus, costs, opts = [], [], [], []
    for x in states:
        refs = controller.default_references(sim.com_reference)
        refs.base_position = x[:nq][controller._base_translation].copy()
        solution = inverse_dynamics.solve(x[:nq], x[nq:], refs, details=True)
        result = solution.hqp
        ys.append(result.y)
        taus.append(solution.tau)
        costs.append([lv.cost for lv in result.levels])
        opts.append([lv.optimal_cost for lv in result.levels])
    return dict(y=np.array(ys), tau=np.array(taus), cost=np.array(costs),
                optimal_cost=np.array(opts))


def record(path, duration, samples, hierarchy):
    data = {}
    for formulation in FORMULATIONS:
        sim = build_simulation(_scenario(formulation, duration, hierarchy))
        context = simulate(sim)
        log = sim.loggers["robot_state"].FindLog(context)
        X = log.data().T[:: max(1, log.num_samples() // samples)]
        data[f"{formulation}/states"] = X
        for key, value in replay(formulation, X, hierarchy).items():
            data[f"{formulation}/{key}"] = value
    np.savez(path, hierarchy=hierarchy, **data)
    counts = ", ".join(f"{f}: {len(data[f + '/states'])} states" for f in FORMULATIONS)
    print(f"recorded {counts} -> {path}")


def _rel(a, b):
    return float(np.max(np.abs(a - b) / (1.0 + np.abs(b)))) if a.size else 0.0


def check(path, tolerance):
    ref = np.load(path)
    hierarchy = str(ref["hierarchy"])
    ok = True
    for formulation in FORMULATIONS:
        out = replay(formulation, ref[f"{formulation}/states"], hierarchy)
        worst = {key: _rel(out[key], ref[f"{formulation}/{key}"]) for key in out}
        same = int(np.sum(np.all(out["y"] == ref[f"{formulation}/y"], axis=1)))
        print(f"{formulation:10s} {len(out['y'])} ticks, {same} bit-identical y; max rel diff "
              + "  ".join(f"{k} {v:.2e}" for k, v in worst.items()))
        ok &= worst["y"] <= tolerance and worst["tau"] <= tolerance
    print("OK" if ok else f"FAILED (tolerance {tolerance:g})")
    return ok


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--record", metavar="FILE")
    group.add_argument("--check", metavar="FILE")
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--hierarchy", default="table2_balance")
    parser.add_argument("--tolerance", type=float, default=1e-9)
    args = parser.parse_args()
    if args.record:
        record(args.record, args.duration, args.samples, args.hierarchy)
    elif not check(args.check, args.tolerance):
        sys.exit(1)


if __name__ == "__main__":
    main()
