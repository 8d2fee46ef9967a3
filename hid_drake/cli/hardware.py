"""``hid-drake hardware``: the controller diagram against a robot over LCM."""

import json
import sys

from hid_drake.cli.common import EXIT_FELL, EXIT_SURVIVED, HelpFormatter, UserError, check_robot, positive
from hid_drake.cli.lcm_options import add_robot_options, lcm_url, run_realtime, scenario_for_lcm_command


HARDWARE_DESCRIPTION = """\
The controller diagram of the scenario (estimator -> HID -> Eq. 15 torque loop)
against a robot over LCM: waits up to --first-status-timeout for a well-formed
status on HID_ROBOT_STATUS, starts from it, and then runs at --realtime-rate,
sending valve currents on HID_ROBOT_COMMAND through the safety supervisor (off
before the first valid status, damp on a stale stream, a velocity runaway or a
bad command; latched: restart the command to leave it). Runs for --duration or
until Ctrl-C, then prints the link's statistics (JSON) on stdout. Exit code 0:
the supervisor never entered damp; 1: it did; 2: a user error, or no robot.
"""



def register(sub) -> None:
    p = sub.add_parser("hardware", help="the controller against a robot over LCM",
                       description=HARDWARE_DESCRIPTION, formatter_class=HelpFormatter)
    p.add_argument("--lcm-url", type=lcm_url, required=True, metavar="URL",
                   help="the robot's LCM bus, e.g. udpm://239.255.76.67:7667?ttl=1")
    add_robot_options(p, pushes=False)
    p.add_argument("--controller", choices=["hid", "baseline"],
                   help="hid or baseline (default: the scenario's)")
    p.add_argument("--hierarchy", metavar="NAME|YAML", help="a hierarchy preset or YAML")
    p.add_argument("--formulation", choices=["full", "decomposed"])
    p.add_argument("--estimator", choices=["leg_kinematics", "paper"],
                   help="the state estimator (default: the scenario's)")
    p.add_argument("--first-status-timeout", type=positive, default=5.0, metavar="S",
                   help="how long to wait for the robot's first status")
    p.set_defaults(run=run)


def run(args) -> int:
    from pydrake.systems.analysis import Simulator

    from hid_drake.diagrams.controller import build_hardware_diagram
    from hid_drake.experiments.lcm_loopback import LcmTrafficMonitor, lcm_statistics

    scenario = scenario_for_lcm_command(args)
    check_robot(scenario, args)
    config = scenario.hardware_station
    config.first_status_timeout = args.first_status_timeout
    try:
        diagram, station, _ = build_hardware_diagram(scenario, lcm=args.lcm_url)
    except ValueError as e:
        raise UserError(f"hardware: {e}") from None
    monitor = LcmTrafficMonitor(station.lcm, config.status_channel, config.command_channel)
    if not args.quiet:
        print(f"waiting for the robot's first status on {config.status_channel} at "
              f"{args.lcm_url} ...", file=sys.stderr, flush=True)
    try:
        first = station.wait_for_first_status()
    except TimeoutError as e:
        raise UserError(f"hardware: {e}; is the robot (or 'hid-drake robot-sim') running on "
                        f"this URL?") from None
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.set_initial_status(context, first)
    run_realtime(simulator, args.duration, args.realtime_rate, args.quiet, context.get_time)
    stats = lcm_statistics(station, context, monitor)
    print(json.dumps(stats, indent=2))
    return EXIT_SURVIVED if stats["safe_mode_entries"] == 0 else EXIT_FELL
