"""Record the controller's HQP level stacks on a closed-loop balance run.

    python tests/benchmarks/record_cascades.py OUT.npz [--hierarchies table2_balance,...]
        [--duration 1.0] [--every 25] [--sequence-start 560 --sequence-length 20]
    python tests/benchmarks/record_cascades.py OUT.npz --stepping --append
        [--hierarchies table1_stepping] [--every 25] [--sequence-length 20]

Writes the levels (A, a, B, b, weights) of every ``--every``-th tick plus one run of
consecutive ticks (a warm-start sequence) to an npz file, the format
`tests/hqp_reference.py` reads (``tests/data/recorded_cascades.npz`` was made with this
script: Tables II and III on a balance run, a 100 N push at t = 0.5 s that both survive,
the sequence around the push; Table I on one step of humanoid25 with ``--stepping``,
the sequence from 5 ticks after lift-off, in single support). All on the ideal loop.
``--append`` adds to the arrays already in OUT.
"""

from __future__ import annotations

import argparse
import contextlib

import numpy as np

from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    ControllerScenario,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
)
from hid_drake.experiments.balance import run_balance
from hid_drake.hqp import solver as solver_module

FIELDS = ("A", "a", "B", "b", "inequality_weights", "equality_weights")


@contextlib.contextmanager
def recorded_stacks():
    """The level stacks of every HierarchicalQpSolver.solve while the block runs."""
    stacks = []
    original = solver_module.HierarchicalQpSolver.solve

    def recording(self, levels, warm_start=None, validate=True, details=True):
        stacks.append([{f: getattr(lv, f) for f in FIELDS} | {"name": lv.name} for lv in levels])
        return original(self, levels, warm_start, validate, details)

    solver_module.HierarchicalQpSolver.solve = recording
    try:
        yield stacks
    finally:
        solver_module.HierarchicalQpSolver.solve = original


def record(hierarchy, duration, force, push_direction=0.0):
    with recorded_stacks() as stacks:
        scenario = Scenario(
            **IDEAL_LOOP, controller=ControllerScenario(hierarchy=hierarchy),
            experiment=ExperimentScenario(duration=duration, meshcat=False),
            disturbances=DisturbancesScenario(pushes=[PushScenario(
                start_time=0.5, duration=0.1, force=force, direction_deg=push_direction)]))
        run_balance(scenario)
    return stacks


def record_step(hierarchy):
    """The stacks of one step of humanoid25 (ideal loop), and the index of the first
    single-support tick (fewer decision variables: one contact's wrench less)."""
    from hid_drake.experiments.stepping import run_stepping
    with recorded_stacks() as stacks:
        run_stepping(num_steps=1, compare_formulations=False,
                     controller=ControllerScenario(hierarchy=hierarchy), **IDEAL_LOOP)
    sizes = [next(np.shape(lv[m])[1] for lv in levels for m in ("A", "B") if lv[m] is not None)
             for levels in stacks]
    lift_off = next(k for k, n in enumerate(sizes) if n < sizes[0])
    return stacks, lift_off


def to_arrays(prefix, stacks, out):
    out[f"{prefix}/count"] = np.array(len(stacks))
    for k, levels in enumerate(stacks):
        out[f"{prefix}/{k}/levels"] = np.array(len(levels))
        for j, lv in enumerate(levels):
            out[f"{prefix}/{k}/{j}/name"] = np.array(lv["name"])
            for f in FIELDS:
                if lv[f] is not None:
                    out[f"{prefix}/{k}/{j}/{f}"] = np.asarray(lv[f], float)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("--hierarchies", default="table2_balance,table3_tracking")
    p.add_argument("--forces", default="100,100",
                   help="push force per hierarchy (N): pushes the controller survives")
    p.add_argument("--duration", type=float, default=1.0)
    p.add_argument("--every", type=int, default=50)
    p.add_argument("--sequence-start", type=int, default=560)
    p.add_argument("--sequence-length", type=int, default=20)
    p.add_argument("--stepping", action="store_true",
                   help="record one step of humanoid25 instead of a balance run")
    p.add_argument("--append", action="store_true", help="keep the arrays already in OUT")
    args = p.parse_args()
    out = dict(np.load(args.out)) if args.append else {}
    for hierarchy, force in zip(args.hierarchies.split(","), args.forces.split(",")):
        if args.stepping:
            stacks, lift_off = record_step(hierarchy)
            s0 = lift_off + 5
        else:
            stacks = record(hierarchy, args.duration, float(force))
            s0 = args.sequence_start
        to_arrays(f"{hierarchy}/samples", stacks[::args.every], out)
        to_arrays(f"{hierarchy}/sequence", stacks[s0:s0 + args.sequence_length], out)
    np.savez_compressed(args.out, **out)
    print(f"wrote {args.out}: {len(out)} arrays")


if __name__ == "__main__":
    main()
