"""The push-survival envelope on the Dask engine against the process pool, timed in one
run on the same number of workers; then the Dask run again with a worker process killed
(SIGKILL) mid-sweep. Prints the wall times, their ratio and whether the three envelopes
(every cell's bracket and the forces it tried) are identical. Assert nothing.

    python tests/benchmarks/bench_sweep_engines.py --workers 2 --iterations 2

(the controller alone on the ideal loop, as `hid-drake envelope --ideal-loop`;
``--iterations`` below the CLI's default makes the bisection coarser: rounds =
iterations + 1 trials per (controller, direction)). Dask's workers start with
OMP_NUM_THREADS=1 (and MKL's and OpenBLAS's), the pool's with the machine's default: set
them to 1 for both to compare the engines alone.
"""

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

from hid_drake.diagrams.scenario import IDEAL_LOOP
from hid_drake.experiments.envelope import (DIRECTIONS_DEG, EnvelopeSettings, envelope_header,
                                            process_pool_map, push_trial, survival_envelope)
from hid_drake.experiments.sweep import DaskSweep, open_client


def cells(summary):
    return {(c, d): (e["max_survived_force_n"], e["min_fallen_force_n"],
                     [t["force_n"] for t in e["trials"]])
            for c, per in summary["results"].items() for d, e in per.items()}


def dask_envelope(settings, directions, workers, folder, kill_after=None):
    start = time.perf_counter()
    client, cluster = open_client(workers=workers)
    pids, killed = client.run(os.getpid), []

    def maybe_kill(done, total, text):
        if kill_after is not None and done == kill_after and not killed:
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)
            print(f"  killed worker pid {victim} after {done}/{total} trials", flush=True)

    header = envelope_header(("hid", "baseline"), directions, settings, push_trial, **IDEAL_LOOP)
    with DaskSweep(Path(folder) / "trials.jsonl", header, client=client,
                   progress=maybe_kill) as engine:
        summary = survival_envelope(("hid", "baseline"), directions, settings, engine=engine,
                                    **IDEAL_LOOP)
    client.close()
    cluster.close()
    return summary, time.perf_counter() - start, engine.ran


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--directions", type=int, default=8, help="the first N of the 8")
    parser.add_argument("--repeats", type=int, default=1,
                        help="runs of each engine, alternating which goes first")
    parser.add_argument("--no-kill", action="store_true", help="skip the killed-worker run")
    args = parser.parse_args()
    settings = EnvelopeSettings(iterations=args.iterations)
    directions = DIRECTIONS_DEG[:args.directions]
    trials = (args.iterations + 1) * 2 * len(directions)
    print(f"envelope: {len(directions)} directions x 2 controllers x {args.iterations + 1} "
          f"trials = {trials} trials, {args.workers} workers, ideal loop", flush=True)

    def run_pool():
        start = time.perf_counter()
        map_fn, close = process_pool_map(args.workers)
        try:
            summary = survival_envelope(("hid", "baseline"), directions, settings, map_fn=map_fn,
                                        **IDEAL_LOOP)
        finally:
            close()
        print(f"process pool:        {time.perf_counter() - start:7.1f} s", flush=True)
        return summary, time.perf_counter() - start

    def run_dask():
        with tempfile.TemporaryDirectory() as folder:
            summary, seconds, _ = dask_envelope(settings, directions, args.workers, folder)
        print(f"dask LocalCluster:   {seconds:7.1f} s", flush=True)
        return summary, seconds

    # on a shared machine the load drifts: the engines alternate (pool, dask, dask, pool, ...)
    pool_s = dask_s = 0.0
    for repeat in range(args.repeats):
        order = (run_pool, run_dask) if repeat % 2 == 0 else (run_dask, run_pool)
        for run in order:
            summary, seconds = run()
            if run is run_pool:
                pool, pool_s = summary, pool_s + seconds
            else:
                dask, dask_s = summary, dask_s + seconds
    print(f"total: pool {pool_s:.1f} s, dask {dask_s:.1f} s (dask / pool = {dask_s / pool_s:.2f})")
    print(f"same envelope:       {cells(dask) == cells(pool)}", flush=True)
    if args.no_kill:
        return
    with tempfile.TemporaryDirectory() as folder:
        killed, killed_s, ran = dask_envelope(settings, directions, args.workers, folder,
                                              kill_after=trials // 3)
    print(f"dask, worker killed: {killed_s:7.1f} s   ({ran} trials recorded)")
    print(f"same envelope:       {cells(killed) == cells(pool)}")


if __name__ == "__main__":
    sys.exit(main())
