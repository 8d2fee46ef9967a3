"""The ``hid-drake`` command line.

    hid-drake balance [--no-meshcat] [--output-dir DIR] [--push-force N]
                      [--push-duration S] [--push-direction DEG] [--push-time S]
                      [--formulation full|decomposed] [--controller hid|baseline]
                      [--duration S] [--scenario YAML] [--hierarchy NAME|YAML]

``balance`` runs the balance experiment of Sect. IV-B in simulation: the
biped stands, is pushed at the pelvis, and recovers. It prints a summary
and writes Fig. 4-style plots, ``summary.json`` and ``log.npz`` into
``--output-dir``. With Meshcat (the default) the run is recorded and can be
replayed in the browser; in an interactive terminal the command waits for
Enter before it closes the Meshcat server.
"""

from __future__ import annotations

import argparse
import json
import sys


def _balance_parser(sub) -> None:
    p = sub.add_parser("balance", help="simulated balance experiment under pushes (Sect. IV-B)")
    p.add_argument("--scenario", help="scenario YAML (BalanceScenario); flags below override it")
    p.add_argument("--output-dir", default="hid_drake_output", help="where plots and summary.json go")
    p.add_argument("--no-meshcat", action="store_true", help="run headless")
    p.add_argument("--controller", choices=["hid", "baseline"], help="HID (Table II) or the one-QP baseline [8]")
    p.add_argument("--hierarchy", help="hierarchy preset name or YAML file")
    p.add_argument("--formulation", choices=["full", "decomposed"])
    p.add_argument("--duration", type=float, help="simulated time (s)")
    p.add_argument("--push-force", type=float, help="push magnitude (N); 0 = no push")
    p.add_argument("--push-duration", type=float, help="push duration (s)")
    p.add_argument("--push-direction", type=float, help="force direction (deg): 0 forward, 90 left")
    p.add_argument("--push-time", type=float, help="push start time (s)")
    p.add_argument("--realtime-rate", type=float, default=0.0, help="0 = as fast as possible")


def scenario_from_args(args):
    """The BalanceScenario that the flags describe."""
    from hid_drake.diagrams.simulation import BalanceScenario, PushScenario, load_scenario

    if args.scenario:
        scenario = load_scenario(args.scenario)
    else:
        scenario = BalanceScenario(pushes=[PushScenario(start_time=1.0, duration=0.1, force=100.0)])
    for flag, attr in (("controller", "controller"), ("hierarchy", "hierarchy"),
                       ("formulation", "formulation"), ("duration", "duration")):
        value = getattr(args, flag)
        if value is not None:
            setattr(scenario, attr, value)
    push_flags = (args.push_force, args.push_duration, args.push_direction, args.push_time)
    if any(v is not None for v in push_flags):
        if not scenario.pushes:
            scenario.pushes = [PushScenario()]
        push = scenario.pushes[0]
        if args.push_force is not None:
            push.force = args.push_force
        if args.push_duration is not None:
            push.duration = args.push_duration
        if args.push_direction is not None:
            push.direction_deg = args.push_direction
        if args.push_time is not None:
            push.start_time = args.push_time
        if push.force == 0.0:
            scenario.pushes = []
    scenario.meshcat = not args.no_meshcat
    scenario.validate()
    return scenario


def run_balance_command(args) -> int:
    from hid_drake.experiments.balance import run_balance, write_outputs

    scenario = scenario_from_args(args)
    meshcat = None
    if scenario.meshcat:
        from pydrake.geometry import Meshcat, MeshcatParams
        params = MeshcatParams()
        params.host = "localhost"
        meshcat = Meshcat(params)
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    run = run_balance(scenario, meshcat=meshcat, realtime_rate=args.realtime_rate)
    paths = write_outputs(run, args.output_dir)
    s = run.summary
    tick = s["controller_tick_ms"]
    print(json.dumps({k: s[k] for k in (
        "survived", "max_com_deviation_m", "recovery_time_s", "min_cop_margin_m",
        "max_sole_slip_m", "max_sole_tilt_deg", "max_abs_torque_ratio")}, indent=2))
    print(f"controller tick: median {tick['median']:.3f} ms, p99 {tick['p99']:.3f} ms, "
          f"max {tick['max']:.3f} ms; simulated {scenario.duration:.2f} s in {run.wall_time_s:.1f} s")
    print("wrote: " + ", ".join(str(p) for p in paths))
    if meshcat is not None and sys.stdin is not None and sys.stdin.isatty():
        input("Replay the recording in Meshcat; press Enter to quit. ")
    return 0 if s["survived"] else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hid-drake", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    _balance_parser(sub)
    args = parser.parse_args(argv)
    try:
        if args.command == "balance":
            return run_balance_command(args)
    except ValueError as e:
        print(f"hid-drake: error: {e}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
