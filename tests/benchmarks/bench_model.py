"""Benchmark of one full ``WholeBodyModel.compute(q, v)`` (all quantities).

Run:  python tests/benchmarks/bench_model.py [--calls 5000]

For each robot (sarcos_lower_body 14 DoF, humanoid25 25 DoF) it times
``compute`` over many varying random states (median, p99), then profiles a few
hundred calls to count the pybind (pydrake) calls per ``compute`` and to split
the time between Drake and the Python/numpy glue. Target for the 14-DoF
biped: <= 0.15 ms.
"""

from __future__ import annotations

import argparse
import os
import cProfile
import pstats
import time
from collections import namedtuple

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from hid_drake.model import WholeBodyModel
from hid_drake.resources import add_models_package, models_dir

Contact = namedtuple("Contact", "name frame support_polygon")
SOLE = np.array([[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]])
CONTACTS = (Contact("left_foot", "l_sole", SOLE), Contact("right_foot", "r_sole", SOLE))


def build(robot: str) -> WholeBodyModel:
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    add_models_package(parser)
    parser.AddModels(str(models_dir() / f"{robot}.urdf"))
    plant.Finalize()
    return WholeBodyModel(plant, CONTACTS)


def random_states(model: WholeBodyModel, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    q0 = model.plant.GetPositions(model.plant.CreateDefaultContext())
    s = model.floating_joint.position_start()
    lo = np.maximum(model.joint_position_lower, -3.0)
    hi = np.minimum(model.joint_position_upper, 3.0)
    states = []
    for _ in range(n):
        q = q0.copy()
        quat = rng.normal(size=4)
        q[s : s + 4] = quat / np.linalg.norm(quat)
        q[s + 4 : s + 7] = rng.normal(size=3)
        q[model.actuated_position_indices] = rng.uniform(lo, hi)
        states.append((q, rng.normal(size=model.nv)))
    return states


def drake_calls_only(model: WholeBodyModel, q, v) -> None:
    """The pybind calls ``compute`` makes, without any of its numpy glue."""
    plant, ctx = model.plant, model.context
    W = plant.world_frame()
    kV = JacobianWrtVariable.kV
    z3 = np.zeros(3)
    plant.SetPositionsAndVelocities(ctx, np.concatenate((q, v)))
    plant.CalcMassMatrix(ctx)
    plant.CalcBiasTerm(ctx)
    plant.CalcGravityGeneralizedForces(ctx)
    for _name, _frame_name, frame, _poly, _poly3 in model._contacts:
        plant.CalcJacobianSpatialVelocity(ctx, kV, frame, z3, W, W)
        plant.CalcBiasSpatialAcceleration(ctx, kV, frame, z3, W, W).get_coeffs()
        frame.CalcPoseInWorld(ctx).GetAsMatrix34()


def timed(fn, states):
    times = np.empty(len(states))
    for k, (q, v) in enumerate(states):
        t0 = time.perf_counter_ns()
        fn(q, v)
        times[k] = time.perf_counter_ns() - t0
    return times * 1e-6  # ms


def bench(robot: str, calls: int) -> None:
    model = build(robot)
    states = random_states(model, calls)
    for q, v in states[:200]:  # warm-up
        model.compute(q, v)
    compute = model.compute
    times = timed(compute, states)
    p50, p90, p99 = np.percentile(times, [50, 90, 99])
    print(
        f"{robot:18s} nv={model.nv:2d} n={model.num_actuators:2d} contacts={len(model.contact_names)}: "
        f"median {p50:.4f} ms, p90 {p90:.4f} ms, p99 {p99:.4f} ms, min {times.min():.4f} ms, "
        f"max {times.max():.3f} ms, {(times > 1.0).sum()} calls > 1 ms  ({calls} calls, varying states)"
    )
    d = timed(lambda q, v: drake_calls_only(model, q, v), states)
    print(
        f"  the same pybind calls alone: median {np.median(d):.4f} ms "
        f"({100 * np.median(d) / p50:.0f}% of compute; the rest is numpy/Python glue and validation)"
    )

    # Profile: pybind calls per compute and where the time goes.
    n_prof = 500
    prof = cProfile.Profile()
    prof.enable()
    for q, v in states[:n_prof]:
        compute(q, v)
    prof.disable()
    stats = pstats.Stats(prof).stats
    drake_calls, drake_time, rows = 0, 0.0, []
    total = 0.0
    for (file, _line, name), (_cc, ncalls, tottime, _ct, _callers) in stats.items():
        total += tottime
        if file == "~" and "pydrake" in name:
            drake_calls += ncalls
            drake_time += tottime
            rows.append((tottime, ncalls, name))
    print(
        f"  cProfile (inflates Python overhead): {drake_calls / n_prof:.0f} pybind calls per compute, "
        f"{1e6 * drake_time / n_prof:.1f} us in them of {1e6 * total / n_prof:.1f} us total; largest:"
    )
    for tottime, ncalls, name in sorted(rows, reverse=True)[:6]:
        print(f"    {1e6 * tottime / n_prof:6.1f} us  x{ncalls // n_prof}  {name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=5000)
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs "
          "(p99/max are sensitive to other processes preempting this one)")
    for robot in ("sarcos_lower_body", "humanoid25"):
        if not (models_dir() / f"{robot}.urdf").exists():
            print(f"{robot}: model not found, skipped")
            continue
        bench(robot, args.calls)


if __name__ == "__main__":
    main()
