"""The HQP cascade alone, on recorded closed-loop cascades (tests/data/recorded_cascades.npz).

    python tests/benchmarks/bench_hqp.py [--repeat 5]

For Tables I, II and III: per-cascade thread CPU time with the working sets carried from
tick to tick (the controller's case: the recorded consecutive ticks during the push) and
cold (no warm start), the active-set iterations, how many levels needed the fallback, and
the largest difference between the warm and the cold answer. Run it when nothing else runs
on the machine; it prints figures, it asserts nothing.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the data loader
from hqp_reference import HIERARCHIES, load_stacks  # noqa: E402

from hid_drake.hqp import HierarchicalQpSolver  # noqa: E402


def stats_ms(seconds) -> str:
    t = np.asarray(seconds) * 1e3
    return f"median {np.median(t):6.3f}  p99 {np.percentile(t, 99):6.3f}  max {t.max():6.3f} ms"


def run(hierarchy, repeat):
    out = {}
    for part in ("sequence", "samples"):
        stacks = load_stacks(hierarchy, part)
        solvers = {}   # per number of variables (Table I: double and single support)
        warm_t, cold_t, iters_w, iters_c, fallbacks, diff = [], [], 0, 0, 0, 0.0
        for _ in range(repeat):
            warm = None
            for levels in stacks:
                n = next(lv.B if lv.B is not None else lv.A for lv in levels).shape[1]
                solver = solvers.setdefault(n, HierarchicalQpSolver(n))
                t0 = time.thread_time()
                w = solver.solve(levels, warm)
                t1 = time.thread_time()
                c = solver.solve(levels)
                t2 = time.thread_time()
                warm = w.warm_start
                warm_t.append(t1 - t0)
                cold_t.append(t2 - t1)
                iters_w += sum(lv.iterations or 0 for lv in w.levels)
                iters_c += sum(lv.iterations or 0 for lv in c.levels)
                fallbacks += sum(lv.status == "solved_fallback" for lv in w.levels + c.levels)
                diff = max(diff, np.abs(w.y - c.y).max() / (1 + np.abs(c.y).max()))
        out[part] = (warm_t, cold_t, iters_w / len(warm_t), iters_c / len(cold_t), fallbacks, diff)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    for hierarchy in HIERARCHIES:
        for part, (warm, cold, iw, ic, fb, diff) in run(hierarchy, args.repeat).items():
            label = "consecutive ticks, warm" if part == "sequence" else "spread samples, warm"
            print(f"{hierarchy:16s} {label:26s} {stats_ms(warm)}  ({iw:.1f} iterations)")
            print(f"{'':16s} {'cold':26s} {stats_ms(cold)}  ({ic:.1f} iterations)")
            print(f"{'':16s} fallbacks {fb}, max |y_warm - y_cold| / (1 + |y|) = {diff:.1e}")


if __name__ == "__main__":
    main()
