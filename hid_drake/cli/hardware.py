"""``hid-drake hardware``: the controller diagram against a robot over LCM."""

import json
import sys

from hid_drake.cli.common import EXIT_FELL, EXIT_SURVIVED, HelpFormatter, UserError, check_robot, positive
from hid_drake.cli.lcm_options import (
    TransitionPrinter,
    add_robot_options,
    add_wall_clock_options,
    lcm_url,
    run_realtime,
    scenario_for_lcm_command,
    wall_clock_config,
)


HARDWARE_DESCRIPTION = """\
The controller diagram of the scenario (estimator -> HID -> Eq. 15 torque loop)
against a robot over LCM: waits up to --first-status-timeout for a well-formed
status on HID_ROBOT_STATUS, starts from it, and then runs at --realtime-rate,
sending valve currents on HID_ROBOT_COMMAND through the safety supervisor (off
before the first valid status and while the IMU tilts more than 30 deg; damp on
a stale stream, a restarted robot, a velocity runaway, a bad command, a robot
that stops acknowledging this controller's commands, a fall, a frozen encoder,
a stuck valve, an IMU or gyro that disagrees with leg odometry, or wall-clock tick
overruns). Damp is latched: 'python -m hid_drake.lcm.reset --lcm-url URL'
re-arms it when all is clear (after a robot restart it only locks onto the new
robot: restart this command to run it). Every supervisor transition is printed on stderr when it happens. Runs
for --duration or until Ctrl-C, then prints the link's statistics (JSON) on
stdout. Exit code 0: the supervisor never entered damp; 1: it did (stderr says
why); 2: a user error, or no robot.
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
    add_wall_clock_options(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from pydrake.systems.analysis import Simulator

    from hid_drake.diagrams.controller import build_hardware_diagram
    from hid_drake.experiments.lcm_loopback import LcmTrafficMonitor, lcm_statistics

    scenario = scenario_for_lcm_command(args)
    check_robot(scenario, args)
    config = scenario.hardware.station
    config.first_status_timeout = args.first_status_timeout
    config.wall_clock_deadline = wall_clock_config(args)
    try:
        diagram, station, _ = build_hardware_diagram(scenario, lcm=args.lcm_url)
    except ValueError as e:
        raise UserError(f"hardware: {e}") from None
    # two processes, two clocks: the message-clock latency is not one clock's
    monitor = LcmTrafficMonitor(station.lcm, config.status_channel, config.command_channel,
                                same_clock=False)
    if not args.quiet:
        print(f"controller instance {station.controller_id}; waiting for the robot's first "
              f"status on {config.status_channel} at {args.lcm_url} ...", file=sys.stderr,
              flush=True)
    try:
        first = station.wait_for_first_status()
    except TimeoutError as e:
        raise UserError(f"hardware: {e}; is the robot (or 'hid-drake robot-sim') running on "
                        f"this URL?") from None
    check_standing(scenario, first)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.set_initial_status(context, first)
    printer = TransitionPrinter(station, context)
    run_realtime(simulator, args.duration, args.realtime_rate, args.quiet, context.get_time,
                 after_step=printer)
    printer()
    stats = lcm_statistics(station, context, monitor)
    print(json.dumps(stats, indent=2))
    if stats["safe_mode_entries"] == 0:
        return EXIT_SURVIVED
    for line in damp_explanation(stats):
        print(f"hardware: {line}", file=sys.stderr)
    return EXIT_FELL


_REASONS = {
    "status_timeout": "no valid status from the robot for the status timeout (robot "
                      "stopped, network down, or every status rejected: see 'statuses')",
    "robot_replaced": "another robot instance publishes (a restarted robot): send a reset "
                      "to lock onto it",
    "velocity_limit": "a joint exceeded its velocity limit",
    "invalid_command": "the controller computed a non-finite valve current",
    "command_lag": "the robot stopped acknowledging this controller's commands (another "
                   "controller, or commands lost)",
    "deadline": "the control ticks overran the wall-clock budget (see 'wall_clock'; "
                "--realtime-rate, --max-overruns, --max-tick-gap)",
    "tilt": "the IMU tilted beyond the limit: the robot is falling",
    "sequence_gaps": "too many statuses missing",
    "frozen_encoder": "a joint's encoder did not move while its valve was driven hard (a "
                      "frozen or disconnected encoder; see supervisor_status)",
    "stuck_valve": "a valve's flow did not follow its current (encoder and load cell against "
                   "the valve law: a stuck or blocked valve; see 'faults' for the joint)",
    "imu_orientation_bias": "the IMU's vertical disagrees with the stance feet's leg odometry "
                            "(a biased IMU, or the robot not on level ground)",
    "gyro_bias": "the gyro disagrees with the stance feet's leg odometry (a biased gyro, or "
                 "feet rocking on their edges)",
    "unknown_fault": "the fault input carried an unknown code",
}


def check_standing(scenario, first) -> None:
    """UserError unless the first status shows a standing robot: its base at least
    DEFAULT_MIN_START_HEIGHT_FRACTION of the standing pose's height above its lowest sole
    (leg kinematics of the status).  The tilt is the supervisor's (no RUN beyond max_tilt)."""
    from hid_drake.diagrams.hardware import (
        DEFAULT_MIN_START_HEIGHT_FRACTION,
        base_height_above_soles,
    )
    from hid_drake.robots import load_robot_description
    description = load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
    height = base_height_above_soles(description, first)
    standing = base_height_above_soles(description)
    if not height >= DEFAULT_MIN_START_HEIGHT_FRACTION * standing:
        raise UserError(f"hardware: the robot is not standing: its base is {height:.3f} m above "
                        f"its lowest sole (standing: {standing:.3f} m, at least "
                        f"{DEFAULT_MIN_START_HEIGHT_FRACTION:.0%} needed); stand it up and "
                        f"start again")


def damp_explanation(stats) -> list[str]:
    """One line per entry into damp: when and why (for stderr)."""
    lines = []
    for t in stats["transitions"]:
        if t["to"] == "damp":
            lines.append(f"entered damp at t = {t['time_s']:.3f} s: {t['reason']}: "
                         f"{_REASONS.get(t['reason'], t['reason'])}")
    if stats["statuses"]["relocks"]:
        lines.append(f"relocked onto a new robot instance ({stats['robot_id']}); this "
                     f"controller's state is the old robot's, so it does not re-arm: restart "
                     f"'hid-drake hardware' (the robot accepts it in its safe state)")
    if stats["mode"] == "damp":
        lines.append("still in damp at the end (exit code 1)")
    return lines
