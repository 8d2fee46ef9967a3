"""Controller time per tick (model update + every level), full vs decomposed.

Runs the same push scenario (Table II hierarchy, 14-DoF biped, 100 N for
0.1 s) once per formulation in one process, reads each tick's wall-clock
time from the controller's diagnostics, and then replays the logged states
through the controller's pieces to say what dominates: the whole-body model
update, writing the task rows, and the hierarchical QP solve.

    python benchmarks/bench_controller.py [--duration 2.0] [--hierarchy table2_balance]

Targets (the paper's 1 kHz budget): Table II median ≤ 0.4 ms, max ≤ 1.0 ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hid_drake.diagrams.simulation import BalanceScenario, PushScenario, build_simulation
from hid_drake.experiments.balance import simulate
from hid_drake.hierarchy import build_levels
from hid_drake.tasks import TaskProblem


def stats_ms(seconds) -> str:
    ms = np.asarray(seconds) * 1e3
    return f"median {np.median(ms):7.3f}  p99 {np.percentile(ms, 99):7.3f}  max {np.max(ms):7.3f}"


def breakdown(sim, context, samples: int = 300):
    """Median time of each stage at logged states (same controller, warm)."""
    controller = sim.controller
    model = controller.whole_body_model
    log = sim.loggers["robot_state"].FindLog(context)
    X = log.data().T[:: max(1, log.num_samples() // samples)]
    nq = model.nq
    t_model, t_rows, t_solve = [], [], []
    for x in X:
        q, v = x[:nq], x[nq:]
        t0 = time.perf_counter()
        qty = model.compute(q, v)
        t1 = time.perf_counter()
        layout = controller._layout(controller.contact_names)
        R, p = controller._base_pose(qty.q)
        refs = controller.default_references(sim.com_reference)
        refs.base_position = p
        levels = build_levels(controller.hierarchy, TaskProblem(qty, model, layout, refs, p, R))
        t2 = time.perf_counter()
        controller._solver_for(layout).solve(levels)
        t3 = time.perf_counter()
        t_model.append(t1 - t0), t_rows.append(t2 - t1), t_solve.append(t3 - t2)
    return t_model, t_rows, t_solve


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--hierarchy", default="table2_balance")
    args = parser.parse_args()
    print(f"hierarchy {args.hierarchy}, push 100 N x 0.1 s at t = 0.5 s, {args.duration} s simulated\n")
    rows = {}
    for formulation in ("full", "decomposed"):
        scenario = BalanceScenario(
            hierarchy=args.hierarchy, formulation=formulation, duration=args.duration, meshcat=False,
            pushes=[PushScenario(start_time=0.5, duration=0.1, force=100.0)])
        sim = build_simulation(scenario)
        context = simulate(sim)
        diag_log = sim.loggers["diagnostics"].FindLog(context)
        layout = sim.controller.diagnostics_layout
        ticks = diag_log.data()[layout["tick_time"]].ravel()[1:]
        solves = diag_log.data()[layout["solve_time"]].ravel()[1:]
        rows[formulation] = (ticks, solves, breakdown(sim, context))
    print(f"{'':12s} {'closed-loop tick (ms)':48s}")
    for formulation, (ticks, solves, _) in rows.items():
        print(f"{formulation:12s} tick   {stats_ms(ticks)}")
        print(f"{'':12s} solve  {stats_ms(solves)}")
    print("\nwhere the time goes (replayed states, warm):")
    for formulation, (_, _, (tm, tr, ts)) in rows.items():
        print(f"{formulation:12s} model {np.median(tm) * 1e3:6.3f} ms   task rows {np.median(tr) * 1e3:6.3f} ms"
              f"   hqp solve {np.median(ts) * 1e3:6.3f} ms")
    full, dec = np.median(rows["full"][0]), np.median(rows["decomposed"][0])
    worst_full, worst_dec = np.max(rows["full"][0]), np.max(rows["decomposed"][0])
    print(f"\ndecomposed / full: median {dec / full:.2f}, max {worst_dec / worst_full:.2f} "
          f"(the paper: about 0.6 at the worst case)")


if __name__ == "__main__":
    main()
