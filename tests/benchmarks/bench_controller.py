"""Controller tick time: closed loop and replayed states, both formulations.

    python tests/benchmarks/bench_controller.py [--duration 2] [--hierarchy table2_balance]
        [--robot sarcos_lower_body]

1. Closed loop: the balance experiment (100 N x 0.1 s push at t = 0.5 s); the
   controller's `TickProfiler` records each update's wall-clock and thread CPU
   time (CPU time is what the code controls on a shared machine).
2. Replay: the logged robot states fed to a fresh controller context one by one
   (``CalcForcedUnrestrictedUpdate``: the periodic update's body, warm start carried
   in the context), interleaving the two formulations so that machine load hits
   both alike; then the stages of one tick timed alone at the same states (model
   update, the compiled task rows, the QP cascade with the tick's warm start), and
   the same tasks' Python rows with the cascade on those levels.
Run it when nothing else runs on the machine; it prints figures, it asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import sys
from pathlib import Path

import numpy as np

from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    ControllerScenario,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    RobotScenario,
    Scenario,
)
from hid_drake.diagrams.simulation import build_simulation
from hid_drake.experiments.balance import simulate
from hid_drake.hierarchy import build_levels

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from numpy_cascade_oracle import HierarchicalQpSolver as NumpyCascade  # noqa: E402
from hid_drake.tasks import TaskProblem


def stats_ms(seconds) -> str:
    t = np.asarray(seconds) * 1e3
    return (f"median {np.median(t):6.3f}  p99 {np.percentile(t, 99):6.3f}  "
            f"max {t.max():6.3f} ms  (n={t.size})")


def closed_loop(hierarchy, formulation, duration, robot):
    scenario = Scenario(
        **IDEAL_LOOP, robot=RobotScenario(name=robot),
        controller=ControllerScenario(hierarchy=hierarchy, formulation=formulation),
        experiment=ExperimentScenario(duration=duration, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.5, duration=0.1,
                                                               force=100.0)]))
    sim = build_simulation(scenario)
    start = time.perf_counter()
    context = simulate(sim)
    wall = time.perf_counter() - start
    prof = sim.controller.profiler
    return sim, context, prof.wall_times(), prof.cpu_times(), duration / wall


def replay(sims, samples):
    """Interleaved replay of each simulation's logged states through its controller."""
    out = {}
    handles = {}
    oracles = {}
    stages = {}
    for name, (sim, context) in sims.items():
        controller = sim.controller
        log = sim.loggers["robot_state"].FindLog(context)
        X = log.data().T[:: max(1, log.num_samples() // samples)]
        ctx = controller.CreateDefaultContext()
        controller.GetInputPort("com_reference").FixValue(ctx, sim.com_reference)
        controller.GetInputPort("estimated_state").FixValue(ctx, X[0])
        controller.ExecuteInitializationEvents(ctx)
        handles[name] = (controller, ctx, X)
        out[name] = {k: [] for k in ("wall", "cpu", "model", "rows", "hqp", "rows_python",
                                     "hqp_python_levels", "hqp_numpy")}
    count = min(len(h[2]) for h in handles.values())
    for i in range(count):
        for name, (controller, ctx, X) in handles.items():
            x = X[i]
            ctx.SetTime(1e-3 * (i + 1))
            controller.GetInputPort("estimated_state").FixValue(ctx, x)
            updated = ctx.Clone()
            w0, c0 = time.perf_counter(), time.thread_time()
            controller.CalcForcedUnrestrictedUpdate(ctx, updated.get_mutable_state())
            out[name]["wall"].append(time.perf_counter() - w0)
            out[name]["cpu"].append(time.thread_time() - c0)
            # the stages of the same tick, alone (same warm start as the tick had), by a
            # solve object of the same configuration: the model update, the compiled rows
            # and the cascade on them (the tick's path), then the Python rows of the same
            # tasks and the cascade on those levels, and the numpy cascade on them
            warm = ctx.get_abstract_state(0).get_value()
            inverse_dynamics = stages.setdefault(name, controller.inverse_dynamics())
            model = controller.whole_body_model
            nq = model.nq
            q, v = x[:nq], x[nq:]
            seed = None if warm is None else warm.warm_start
            c0 = time.thread_time()
            qty = model.compute(q, v)
            c1 = time.thread_time()
            layout = inverse_dynamics.layout(controller.contact_names)
            R, p = inverse_dynamics.base_pose(qty.q)
            refs = controller.default_references(sim_com(controller, ctx), q)
            problem = TaskProblem(qty, model, layout, refs, p, R)
            writer, names, structure = inverse_dynamics.row_writer(problem)
            writer.write(*inverse_dynamics._tick_arrays(problem))
            c2 = time.thread_time()
            solver = inverse_dynamics.qp_solver(layout.active_contacts)
            solver.solve_written(writer, names, structure, seed)
            c3 = time.thread_time()
            levels = build_levels(controller.hierarchy, problem)
            c4 = time.thread_time()
            solver.solve(levels, seed, validate=False, details=False)
            c5 = time.thread_time()
            # the numpy cascade the core was ported from, on the same levels (cold: its
            # working sets are its own)
            oracle = oracles.setdefault((name, layout.size), NumpyCascade(layout.size))
            oracle.solve(levels, validate=False)
            c6 = time.thread_time()
            out[name]["model"].append(c1 - c0)
            out[name]["rows"].append(c2 - c1)
            out[name]["hqp"].append(c3 - c2)
            out[name]["rows_python"].append(c4 - c3)
            out[name]["hqp_python_levels"].append(c5 - c4)
            out[name]["hqp_numpy"].append(c6 - c5)
            ctx.SetTimeStateAndParametersFrom(updated)
    return out


def sim_com(controller, ctx):
    return controller.GetInputPort("com_reference").Eval(ctx)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--hierarchy", default="table2_balance")
    parser.add_argument("--robot", default="sarcos_lower_body")
    parser.add_argument("--samples", type=int, default=600)
    args = parser.parse_args()
    print(f"robot {args.robot}, hierarchy {args.hierarchy}, push 100 N x 0.1 s at t = 0.5 s, "
          f"{args.duration} s simulated\n")
    sims = {}
    print("closed loop (controller TickProfiler):")
    for formulation in ("full", "decomposed"):
        sim, context, wall, cpu, rtf = closed_loop(args.hierarchy, formulation, args.duration, args.robot)
        sims[formulation] = (sim, context)
        print(f"  {formulation:10s} wall {stats_ms(wall)}")
        print(f"  {'':10s} cpu  {stats_ms(cpu)}   real-time factor {rtf:.2f}")
    print("\nreplayed states, interleaved (thread CPU time unless 'wall'):")
    rep = replay(sims, args.samples)
    for name, t in rep.items():
        print(f"  {name:10s} tick wall {stats_ms(t['wall'])}")
        print(f"  {'':10s} tick cpu  {stats_ms(t['cpu'])}")
        med = {k: np.median(v) * 1e3 for k, v in t.items()}
        print(f"  {'':10s} stages (median ms): model {med['model']:.3f}  rows (compiled, with "
              f"their inputs) {med['rows']:.3f}  cascade {med['hqp']:.3f}")
        print(f"  {'':10s} the same in Python: rows {med['rows_python']:.3f} "
              f"(compiled/Python {med['rows'] / med['rows_python']:.2f}), cascade on those levels "
              f"{med['hqp_python_levels']:.3f}, numpy cascade {med['hqp_numpy']:.3f} "
              f"(native/numpy {med['hqp_python_levels'] / med['hqp_numpy']:.2f})")
    full, dec = np.asarray(rep["full"]["cpu"]), np.asarray(rep["decomposed"]["cpu"])
    print(f"\ndecomposed / full (cpu): median {np.median(dec) / np.median(full):.2f}, "
          f"p99 {np.percentile(dec, 99) / np.percentile(full, 99):.2f} "
          f"(the paper: about 0.6 at the worst case)")


if __name__ == "__main__":
    main()
