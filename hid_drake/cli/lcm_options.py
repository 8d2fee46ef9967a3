"""What the commands over LCM (``hardware``, ``robot-sim``, ``lcm-loopback``) share: URL
types, the robot options, the scenario of their flags, the real-time loop."""

import argparse
import math
import sys
import time

from hid_drake.cli.common import Progress, finite, nonnegative, package_option, positive
from hid_drake.cli.scenario_options import scenario_from_args


def lcm_url(text):
    if "://" not in text:
        raise argparse.ArgumentTypeError(f"expected an LCM URL such as udpm://239.255.76.67:7667"
                                         f"?ttl=0 or memq://, got {text!r}")
    return text


def memq_url(text):
    url = lcm_url(text)
    if not url.startswith("memq://"):
        raise argparse.ArgumentTypeError(f"the loopback runs in one process: needs a memq:// "
                                         f"URL, got {text!r}")
    return url


def add_robot_options(p, pushes: bool) -> None:
    p.add_argument("--scenario", metavar="NAME|YAML",
                   help="a shipped scenario or a scenario YAML file; the flags override it")
    p.add_argument("--robot", metavar="NAME|YAML", help="a shipped robot or your robot's YAML")
    p.add_argument("--package", action="append", type=package_option, default=[], metavar="NAME=DIR",
                   help="folder of the URDF package NAME (package://NAME/...); repeatable")
    if pushes:
        p.add_argument("--push-force", type=nonnegative, metavar="N",
                       help="push magnitude in N; 0 = no push (default: the scenario's)")
        p.add_argument("--push-duration", type=positive, metavar="S", help="push duration in s")
        p.add_argument("--push-direction", type=finite, metavar="DEG",
                       help="push direction in degrees: 0 forward, 90 left")
        p.add_argument("--push-time", type=nonnegative, metavar="S", help="push start time in s")
    p.add_argument("--duration", type=positive, metavar="S",
                   help="run this long (s); default: until Ctrl-C")
    p.add_argument("--realtime-rate", type=positive, default=1.0, metavar="RATE",
                   help="target real-time rate (a robot runs at 1)")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def scenario_for_lcm_command(args):
    """scenario_from_args for the commands without all of balance's flags."""
    for name in ("controller", "hierarchy", "formulation", "push_force", "push_duration",
                 "push_direction", "push_time", "actuation", "estimator", "sensors"):
        if not hasattr(args, name):
            setattr(args, name, None)
    run_duration = args.duration
    args.duration = None  # the scenario keeps its own duration (checked against its pushes)
    args.no_meshcat = True
    scenario = scenario_from_args(args)
    args.duration = run_duration
    if run_duration is not None:
        scenario.experiment.duration = run_duration
    return scenario


def print_lcm_line(stats) -> None:
    latency = stats["end_to_end_latency_ms"]
    text = (f"lcm: {stats['status_messages']} statuses, {stats['command_messages']} commands; "
            f"dropped {stats['statuses']['dropped']}, rejected {stats['statuses']['rejected']}, "
            f"safe-mode entries {stats['safe_mode_entries']}")
    if latency.get("median") is not None:
        text += f"; latency median {latency['median']:.2f} ms, p99 {latency['p99']:.2f} ms"
    print(text)


def add_wall_clock_options(p) -> None:
    p.add_argument("--no-wall-clock-deadline", action="store_true",
                   help="do not measure the ticks against the wall clock (by default a tick "
                        "gap over 2x the period / --realtime-rate is an overrun, and "
                        "--max-overruns in a row or one gap over --max-tick-gap is a fault)")
    p.add_argument("--max-overruns", type=positive_integer, default=10, metavar="N",
                   help="consecutive overruns that are a deadline fault")
    p.add_argument("--max-tick-gap", type=positive, default=0.020, metavar="S",
                   help="one wall-clock gap between ticks longer than this is a deadline fault")


def positive_integer(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def wall_clock_config(args):
    """The WallClockDeadlineConfig of the flags of add_wall_clock_options."""
    from hid_drake.systems.wall_clock_deadline import WallClockDeadlineConfig
    return WallClockDeadlineConfig(enabled=not args.no_wall_clock_deadline,
                                   realtime_rate=args.realtime_rate,
                                   max_consecutive_overruns=args.max_overruns,
                                   max_gap=args.max_tick_gap)


class TransitionPrinter:
    """Prints each supervisor transition when it happens (called after every step):
    ``supervisor: t = 0.021 s (wall 12:00:01.234): run -> damp (status_timeout)``."""

    def __init__(self, station, root_context, stream=None):
        from hid_drake.systems.safety_supervisor import SupervisorStatus
        self._status = station.GetOutputPort("supervisor_status")
        self._transitions = station.GetOutputPort("transitions")
        self._context = station.GetMyContextFromRoot(root_context)
        self._count_index = int(SupervisorStatus.TRANSITION_COUNT)
        self._stream = stream
        self.printed = 0

    def __call__(self):
        count = int(self._status.Eval(self._context)[self._count_index])
        if count == self.printed:
            return
        transitions = self._transitions.Eval(self._context)
        for t in transitions[len(transitions) - (count - self.printed):]:
            wall = time.strftime("%H:%M:%S", time.localtime())
            print(f"supervisor: t = {t.time:.3f} s (wall {wall}): {t.from_mode.name.lower()} "
                  f"-> {t.to_mode.name.lower()} ({t.reason.name.lower()})",
                  file=self._stream or sys.stderr, flush=True)
        self.printed = count


def run_realtime(simulator, duration, rate, quiet, context_time, after_step=None):
    """AdvanceTo(duration or forever) at ``rate``; Ctrl-C stops it.  True if interrupted.

    ``after_step``: called after every simulator step (e.g. a TransitionPrinter)."""
    from pydrake.systems.framework import EventStatus
    simulator.set_target_realtime_rate(rate)
    progress = None if quiet else Progress(sys.stderr)
    start, last = time.perf_counter(), [time.perf_counter()]

    def monitor(root_context):
        if after_step is not None:
            after_step()
        if progress is not None:
            now = time.perf_counter()
            if now - last[0] >= 1.0:
                last[0] = now
                progress(root_context.get_time(), duration or math.inf, now - start)
        return EventStatus.Succeeded()

    if progress is not None or after_step is not None:
        simulator.set_monitor(monitor)
    interrupted = False
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration if duration is not None else math.inf)
    except KeyboardInterrupt:
        interrupted = True
    if progress is not None:
        progress.done()
    print(f"stopped at t = {context_time():.3f} s" + (" (Ctrl-C)" if interrupted else ""),
          file=sys.stderr)
    return interrupted
