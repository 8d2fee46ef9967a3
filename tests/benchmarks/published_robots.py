"""The published humanoids of models/ (g1, talos, icub: example-robot-data) on the
full chain with ideal actuation (they have no hydraulics data): 60 N, 0.1 s pushes
from 8 directions, one CoM tracking run (Table III, vertical) and one stepping run
(Table I, 4 steps). Prints one line per run; asserts nothing (the README's table).

    python tests/benchmarks/published_robots.py --robot g1 --runs pushes track step
"""

import argparse
import json

from hid_drake.diagrams.scenario import (
    DisturbancesScenario,
    ExperimentScenario,
    IdealActuation,
    PushScenario,
    RobotScenario,
    Scenario,
)
from hid_drake.experiments.balance import run_balance
from hid_drake.experiments.stepping import run_stepping
from hid_drake.experiments.tracking import run_tracking


def verdict(s: dict) -> str:
    return (f"survived {s['survived']}, settled {s.get('settled')}, failures {s['failures']}, "
            f"sole slide max {s['max_sole_slip_m'] * 1e3:.3f} mm, tilt max "
            f"{s['max_sole_tilt_deg']:.2f} deg, |tau|/limit max {s['max_abs_torque_ratio']:.2f} "
            f"(at the limit {s['max_torque_at_limit_s']:.3f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", required=True)
    parser.add_argument("--runs", nargs="+", default=["pushes", "track", "step"],
                        choices=["pushes", "track", "step"])
    parser.add_argument("--force", type=float, default=60.0)
    parser.add_argument("--directions", type=float, nargs="+",
                        default=[0, 45, 90, 135, 180, 225, 270, 315])
    args = parser.parse_args()
    results = {}
    if "pushes" in args.runs:
        for direction in args.directions:
            s = run_balance(Scenario(
                robot=RobotScenario(name=args.robot), actuation=IdealActuation(),
                experiment=ExperimentScenario(meshcat=False, duration=3.0),
                disturbances=DisturbancesScenario(pushes=[PushScenario(
                    start_time=1.0, duration=0.1, force=args.force, direction_deg=direction)]))).summary
            results[f"push {direction:g}"] = s
            print(f"{args.robot} push {args.force:g} N at {direction:g} deg: {verdict(s)}", flush=True)
    if "track" in args.runs:
        s = run_tracking("vertical", actuation=IdealActuation(),
                         overrides=[("robot.name", args.robot)]).summary
        results["track"] = s
        print(f"{args.robot} track vertical: CoM RMSE {s['com_rmse_m'] * 1e3:.2f} mm; {verdict(s)}",
              flush=True)
    if "step" in args.runs:
        s = run_stepping(4, 0.1, robot=RobotScenario(name=args.robot), actuation=IdealActuation(),
                         compare_formulations=False).summary
        results["step"] = s
        print(f"{args.robot} step: {s['steps_completed']}/{s['steps_planned']} steps, landing error "
              f"max {s['max_landing_error_m'] * 1e3:.2f} mm, stance slip max "
              f"{s['max_stance_slip_m'] * 1e3:.2f} mm; {verdict(s)}", flush=True)
    with open(f"published_robots_{args.robot}.json", "w") as f:
        json.dump(results, f, indent=1, default=str)


if __name__ == "__main__":
    main()
