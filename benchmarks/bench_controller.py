"""Controller time per tick (model update + every level), full vs decomposed.

Runs the same push scenario (Table II hierarchy, 14-DoF biped, 100 N for
0.1 s) once per formulation in one process, reads each tick's wall-clock
time from the controller's diagnostics (``tick_time``: the whole body of the
controller's periodic update), and then replays the logged states through
the controller, as one Drake discrete update and stage by stage, to say
where the whole tick goes:

    drake      the LeafSystem dispatch around ``_update`` (event, state copy):
               Drake-measured update time minus the tick_time diagnostic
    inputs     port Evals, contact state, references, base pose
    model      ``WholeBodyModel.compute``
    rows       ``build_levels`` (every task writing its rows into the levels)
    validate   the solver's per-tick input check of those levels (the
               controller's trusted path: finiteness only)
    hqp        the rest of ``HierarchicalQpSolver.solve`` (svd: its SVDs)
    split      τ from Eq. (14) (the torque map T y + t₀)
    diag       ``_write_solution_diagnostics``
    glue       tick_time minus the stages above (the rest of ``_update``)

    python benchmarks/bench_controller.py [--duration 2.0] [--hierarchy table2_balance]

Targets (the paper's 1 kHz budget): Table II median ≤ 0.4 ms, max ≤ 1.0 ms.
A speed change must keep the per-tick results: ``benchmarks/replay_check.py``
records them on replayed states (``--record``) and compares (``--check``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hid_drake.diagrams.simulation import BalanceScenario, PushScenario, build_simulation
from hid_drake.experiments.balance import simulate
from hid_drake.hierarchy import build_levels
from hid_drake.hqp import solver as hqp_solver_module
from hid_drake.hqp.level import trusted_level
from hid_drake.tasks import TaskProblem

_perf = time.perf_counter
STAGES = ("drake", "inputs", "model", "rows", "validate", "hqp", "split", "diag", "glue")


def stats_ms(seconds) -> str:
    ms = np.asarray(seconds) * 1e3
    return f"median {np.median(ms):7.3f}  p99 {np.percentile(ms, 99):7.3f}  max {np.max(ms):7.3f}"


class _SvdTimer:
    """Counts the time of ``np.linalg.svd`` calls made by the HQP solver module."""

    def __init__(self):
        self.total = 0.0
        self._svd = np.linalg.svd

    def __call__(self, *args, **kwargs):
        t0 = _perf()
        out = self._svd(*args, **kwargs)
        self.total += _perf() - t0
        return out


def _validate(solver, levels):
    """The controller's per-tick check of its levels (``solve(validate=False)``:
    finiteness only)."""
    n = solver.num_variables
    return [trusted_level(lv, i, n) for i, lv in enumerate(levels)]


def breakdown(sim, context, samples: int = 400):
    """Per-stage time at logged states: one Drake discrete update of the
    controller (through its ports), then each stage alone at the same state."""
    controller = sim.controller
    model = controller.whole_body_model
    log = sim.loggers["robot_state"].FindLog(context)
    X = log.data().T[:: max(1, log.num_samples() // samples)]
    nq = model.nq
    ctx = controller.CreateDefaultContext()
    state_port = controller.GetInputPort("estimated_state")
    controller.GetInputPort("com_reference").FixValue(ctx, sim.com_reference)
    diag_index = controller._diag_index
    layout_d = controller.diagnostics_layout
    svd_timer = _SvdTimer()
    times = {name: [] for name in STAGES + ("tick", "update", "svd")}
    for i, x in enumerate(X):
        ctx.SetTime(1e-3 * (i + 1))
        state_port.FixValue(ctx, x)
        # the whole tick as the simulator runs it
        t0 = _perf()
        dstate = controller.EvalUniquePeriodicDiscreteUpdate(ctx)
        t_update = _perf() - t0
        tick = float(dstate.get_vector(diag_index).GetAtIndex(layout_d["tick_time"].start))
        # the same tick, stage by stage
        t0 = _perf()
        xs = controller.get_input_port(0).Eval(ctx)
        com = controller.get_input_port(1).Eval(ctx)
        active = controller._active_contacts(ctx)
        q, v = xs[:nq], xs[nq:]
        R, p = controller._base_pose(q)
        refs = controller.default_references(com, q)
        refs.swing_feet = controller._swing_references(ctx, active)
        t1 = _perf()
        qty = model.compute(q, v)
        t2 = _perf()
        layout = controller._layout(active)
        problem = TaskProblem(qty, model, layout, refs, p, R)
        levels = build_levels(controller.hierarchy, problem)
        t3 = _perf()
        solver = controller._solver_for(layout)
        _validate(solver, levels)
        t4 = _perf()
        hqp_solver_module.np.linalg.svd = svd_timer
        svd_timer.total = 0.0
        try:
            t_s0 = _perf()
            result = solver.solve(levels, validate=False)
            t5 = _perf()
        finally:
            hqp_solver_module.np.linalg.svd = svd_timer._svd
        qdd, wrenches = result.y[layout.qdd], result.y[layout.wrench]
        if not layout.is_full:  # as the controller: Eq. (14) with the problem's torque map
            # (computed once per tick, by TorqueLimits while writing its rows)
            T, t0_ = problem.torque_map
            tau = T @ result.y + t0_
        t6 = _perf()
        diag = np.zeros(layout_d.size)
        controller._write_solution_diagnostics(diag, layout, result, qdd, wrenches, qty)
        t7 = _perf()
        stages = dict(inputs=t1 - t0, model=t2 - t1, rows=t3 - t2, validate=t4 - t3,
                      hqp=max(0.0, (t5 - t_s0) - (t4 - t3)), split=t6 - t5, diag=t7 - t6)
        stages["drake"] = t_update - tick
        stages["glue"] = tick - sum(stages[k] for k in ("inputs", "model", "rows", "validate",
                                                        "hqp", "split", "diag"))
        for name, value in stages.items():
            times[name].append(value)
        times["tick"].append(tick)
        times["update"].append(t_update)
        times["svd"].append(svd_timer.total)
    return {name: np.asarray(value) for name, value in times.items()}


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
    print("\nwhere the time goes (replayed states, warm; medians in ms):")
    for formulation, (_, _, t) in rows.items():
        print(f"{formulation:12s} drake update {np.median(t['update']) * 1e3:6.3f} = "
              f"tick {np.median(t['tick']) * 1e3:6.3f} + dispatch")
        print(f"{'':12s} " + "  ".join(f"{k} {np.median(t[k]) * 1e3:5.3f}" for k in STAGES[:5]))
        print(f"{'':12s} " + "  ".join(f"{k} {np.median(t[k]) * 1e3:5.3f}" for k in STAGES[5:])
              + f"   (hqp svd {np.median(t['svd']) * 1e3:5.3f})")
        total = sum(np.median(t[k]) for k in STAGES)
        print(f"{'':12s} sum of stage medians {total * 1e3:6.3f}")
    full, dec = np.median(rows["full"][0]), np.median(rows["decomposed"][0])
    worst_full, worst_dec = np.max(rows["full"][0]), np.max(rows["decomposed"][0])
    print(f"\ndecomposed / full: median {dec / full:.2f}, max {worst_dec / worst_full:.2f} "
          f"(the paper: about 0.6 at the worst case)")


if __name__ == "__main__":
    main()
