"""The ``hid-drake`` command line: ``balance``, ``robots``, and over LCM ``hardware``,
``robot-sim`` and ``lcm-loopback``.

Every user error (a bad flag value, a missing or broken file, an unknown key)
is reported as one line on stderr naming the flag or the file and key, with
exit code 2, before anything is simulated. ``main(argv)`` returns the exit
code instead of exiting, so tests call it directly.
"""

import argparse
import json
import logging
import math
import sys
import tempfile
import time
from pathlib import Path

EXIT_SURVIVED, EXIT_FELL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

DESCRIPTION = """\
Hierarchical inverse dynamics control of a torque-controlled biped on Drake
(Herzog et al., ICRA 2014).

  hid-drake balance   the balance experiment of Sect. IV-B in simulation: the
                      robot stands, is pushed at the pelvis, and recovers.
  hid-drake track     the CoM tracking experiment of Sect. IV-C (Table III, Fig. 6)
  hid-drake step      stepping with the 25-DoF humanoid, full vs decomposed timing
                      (Table I, Fig. 3)
  hid-drake envelope  the push-survival envelope of the HID and the baseline [8]
  hid-drake compare   the strict cascade against one weighted QP (Sect. V-B)
  hid-drake model-error  the push with a wrong controller model (Sect. III-C)
  hid-drake report    the latest summaries under a folder as one markdown table
  hid-drake robots    list the shipped robots (or use your own: --robot FILE.yaml)

over LCM (README: 'Deployment'):
  hid-drake hardware      the controller against a robot (--lcm-url URL)
  hid-drake robot-sim     the simulated robot as a robot on LCM (--lcm-url URL)
  hid-drake lcm-loopback  the balance experiment through LCM in one process (memq://)
"""

BALANCE_DESCRIPTION = """\
The balance experiment of Sect. IV-B in simulation: the robot stands on flat
ground, is pushed horizontally at its floating base, and recovers. By default
the whole chain of the paper's robot runs: the controller gets what the robot
measures (encoders, pelvis IMU, foot F/T, load cells) through the state
estimator, and its torques go through the Eq. 15 torque loop to hydraulic
actuators (--actuation, --estimator, --sensors change that). The simulation
prints its progress (simulated time, real-time factor) on stderr, then a
summary on stdout, and writes Fig. 4-style plots, the torque tracking (Fig. 2)
and estimator error plots, summary.json and log.npz into --output-dir. With
Meshcat (the default) the run is recorded; open the printed URL to replay it.
In a terminal the command waits for Enter before it closes Meshcat (the
recording ends with the process).

The run is a scenario (diagrams/*.yaml; schema: BalanceScenario in
hid_drake/diagrams/scenario.py); the flags below override the scenario's
values. Without --scenario: sarcos_lower_body, the Table II hierarchy, one
push of 100 N forward at t = 1 s for 0.1 s, 4 s simulated. Ctrl-C stops the
simulation and still writes what was logged.
"""

EXIT_CODES = """\
exit codes:
  0    the robot stood (summary.json "survived": true)
  1    the robot fell, or the simulation failed (e.g. a push so large that
       the state overflows; summary.json "stopped" says when and why)
  2    a user error: bad option, missing or invalid file (nothing simulated)
  130  interrupted by Ctrl-C (what was logged is written)

environment:
  HID_DRAKE_PACKAGE_PATH  NAME=DIR[:NAME=DIR...] folders of URDF packages
                          (package://NAME/...), like --package
"""

class UserError(Exception):
    """A mistake of the user's: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage block) and do not exit."""

    def error(self, message):
        raise UserError(f"{message} (see '{self.prog} --help')")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    pass


def _number(text: str, flag_check, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or not flag_check(value):
        raise argparse.ArgumentTypeError(f"must be {what}, got {text}")
    return value


def _positive(text):
    return _number(text, lambda v: v > 0, "a positive number")


def _nonnegative(text):
    return _number(text, lambda v: v >= 0, "a number >= 0")


def _finite(text):
    return _number(text, lambda v: True, "a finite number")


def _package(text):
    name, sep, folder = text.partition("=")
    if not sep or not name or not folder:
        raise argparse.ArgumentTypeError(f"expected NAME=DIR, got {text!r}")
    return name, folder


def _balance_parser(sub, name="balance", help="simulated balance experiment under pushes "
                                                "(Sect. IV-B)", description=BALANCE_DESCRIPTION):
    p = sub.add_parser(name, help=help, description=description, epilog=EXIT_CODES,
                       formatter_class=_HelpFormatter)
    p.add_argument("--scenario", metavar="NAME|YAML",
                   help="a shipped scenario (balance_push, balance_constant_push) or a scenario "
                        "YAML file; the flags below override its values")
    p.add_argument("--robot", metavar="NAME|YAML",
                   help="a shipped robot (see 'hid-drake robots') or your robot's YAML file "
                        "(README: 'Your own robot'); default: the scenario's, sarcos_lower_body")
    p.add_argument("--scene", choices=["flat", "block", "rolling_platform",
                                       "balance_board_lateral", "balance_board_sagittal"],
                   help="what the robot stands on (diagrams/scenes.py): one foot on a block, a "
                        "rolling platform, a balance board tilting +-9.5 deg in the lateral or "
                        "sagittal plane (Fig. 5); without --scenario no push, the scene's "
                        "duration and the ideal loop (ideal actuation, ground_truth "
                        "estimator, ideal sensors: a study of the controller) unless given "
                        "(--actuation, --estimator, --sensors); writes fig5.png too "
                        "(default: flat)")
    p.add_argument("--package", action="append", type=_package, default=[], metavar="NAME=DIR",
                   help="folder of the URDF package NAME (package://NAME/...); repeatable")
    p.add_argument("--controller", choices=["hid", "baseline"],
                   help="hid: the Table II hierarchy; baseline: the one-QP inverse dynamics "
                        "controller of Righetti & Schaal 2012 [8] (default: the scenario's, hid)")
    p.add_argument("--hierarchy", metavar="NAME|YAML",
                   help="a hierarchy preset (table2_balance, baseline_righetti2012, ...) or a "
                        "hierarchy YAML file (default: the controller's)")
    p.add_argument("--formulation", choices=["full", "decomposed"],
                   help="full: y = [qdd, lambda, tau]; decomposed: tau eliminated by Eq. 14 "
                        "(default: the scenario's, decomposed)")
    p.add_argument("--duration", type=_positive, metavar="S",
                   help="simulated time in s (default: the scenario's, 4); survival is judged "
                        "only with >= 1.5 s after the last push")
    p.add_argument("--push-force", type=_nonnegative, metavar="N",
                   help="push magnitude in N, >= 0; 0 = no push (default: the scenario's, 100)")
    p.add_argument("--push-duration", type=_positive, metavar="S",
                   help="push duration in s (default: the scenario's, 0.1)")
    p.add_argument("--push-direction", type=_finite, metavar="DEG",
                   help="direction of the force in degrees: 0 forward, 90 left, 180 backward "
                        "(default: the scenario's, 0)")
    p.add_argument("--push-time", type=_nonnegative, metavar="S",
                   help="push start time in s, before --duration (default: the scenario's, 1)")
    p.add_argument("--actuation", choices=["hydraulic", "ideal"],
                   help="hydraulic: servo valves and cylinders driven by the Eq. 15 torque loop "
                        "(the robot's YAML needs its <name>_hydraulics.yaml); ideal: the "
                        "controller's torques go straight into the joints (default: the "
                        "scenario's, hydraulic)")
    p.add_argument("--estimator", choices=["leg_kinematics", "paper", "ground_truth"],
                   help="leg_kinematics: IMU fused with the stance legs' kinematics; paper: "
                        "integrated accelerometer with a decay (Sect. III-C); ground_truth: the "
                        "controller reads the simulated true state (default: the scenario's, "
                        "leg_kinematics)")
    p.add_argument("--sensors", choices=["realistic", "ideal"],
                   help="realistic: noise, bias and quantisation of the scenario's sensor_config; "
                        "ideal: exact readings (default: the scenario's, realistic)")
    p.add_argument("--realtime-rate", type=_nonnegative, metavar="RATE",
                   help="target real-time rate; 0 = as fast as possible (default: the scenario's "
                        "simulator_config.target_realtime_rate, 0)")
    p.add_argument("--output-dir", default="hid_drake_output", metavar="DIR",
                   help="where plots, summary.json and log.npz go (created; checked before "
                        "the run)")
    p.add_argument("--no-meshcat", action="store_true", help="run headless, no Meshcat")
    p.add_argument("--quiet", action="store_true", help="no progress output while simulating")
    return p


TRACK_DESCRIPTION = """\
The CoM tracking experiment of Sect. IV-C in simulation, with the five
priorities of Table III (table3_tracking): the CoM follows a sine about its
initial position, faded in from rest over --ramp-periods periods, then
--periods periods over which the RMSEs are taken. Motions (the paper's):
  forward_vertical  0.3 Hz, 0.02 m forward + 0.03 m vertical (paper RMSE 0.0058 m)
  vertical          0.25 Hz, 0.06 m vertical (paper RMSE 0.0094 m)
The robot starts crouched (forward_vertical 0.05 m, vertical 0.08 m lower CoM
than the standing pose) so that the crest does not need a stretched knee.
The run studies the controller: ideal torques, the true state and ideal sensors
(the ideal loop) unless --full-chain (hydraulic actuators behind the Eq. 15
torque loop, realistic sensors, the leg-kinematics estimator).
Writes fig6.png (desired vs actual position and velocity), summary.json
(com_rmse_m, com_velocity_rmse_mps, controller_tick_ms, survived, ...) and
log.npz into --output-dir, and prints our numbers next to the paper's.
"""


def _track_parser(sub) -> None:
    p = sub.add_parser("track", help="CoM tracking experiment (Sect. IV-C, Table III, Fig. 6)",
                       description=TRACK_DESCRIPTION, epilog=EXIT_CODES,
                       formatter_class=_HelpFormatter)
    p.add_argument("--motion", choices=["forward_vertical", "vertical"], default="vertical",
                   help="which of the paper's sines")
    p.add_argument("--periods", type=_positive, default=2.0, metavar="K",
                   help="periods of the sine after the fade-in (the RMSE window)")
    p.add_argument("--ramp-periods", type=_nonnegative, default=1.0, metavar="K",
                   help="periods over which the sine is faded in from rest")
    p.add_argument("--duration", type=_positive, metavar="S",
                   help="simulated time in s (overrides --periods)")
    p.add_argument("--crouch", type=_nonnegative, metavar="M",
                   help="start with the CoM this much below the standing pose (default: the "
                        "motion's, 0.05 or 0.08 m)")
    p.add_argument("--formulation", choices=["full", "decomposed"], default="decomposed",
                   help="full: y = [qdd, lambda, tau]; decomposed: tau eliminated by Eq. 14")
    p.add_argument("--hierarchy", metavar="NAME|YAML", default="table3_tracking",
                   help="a hierarchy preset or YAML file")
    p.add_argument("--full-chain", action="store_true",
                   help="run the full chain of the paper's robot (hydraulics, realistic "
                        "sensors, state estimator) instead of the ideal loop")
    p.add_argument("--realtime-rate", type=_nonnegative, default=0.0, metavar="RATE",
                   help="target real-time rate; 0 = as fast as possible")
    p.add_argument("--output-dir", default="hid_drake_output/track", metavar="DIR",
                   help="where fig6.png, summary.json and log.npz go")
    p.add_argument("--no-meshcat", action="store_true", help="run headless, no Meshcat")
    p.add_argument("--quiet", action="store_true", help="no progress output while simulating")


ENVELOPE_DESCRIPTION = """\
The push-survival envelope: for the HID (Table II) and the baseline of
Righetti & Schaal 2012 [8], the largest impulse (a 0.1 s push at the pelvis)
survived in each of 8 directions, found by bisection on the force in
[0, --force-max] N (--force-max itself tried first). The trials of a round run
in parallel (--workers processes); the unit of work is the pure function
hid_drake.experiments.envelope.push_trial (scenario -> summary), so the same
sweep runs on Dask or Ray by passing their map (see that module). Writes
envelope.png (polar plot) and summary.json into --output-dir.
"""


def _direction_list(text):
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated degrees, got {text!r}") \
            from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated degrees, got {text!r}")
    return values


def _integer_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum``."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value
    return parse


_positive_int = _integer_at_least(1)
_nonnegative_int = _integer_at_least(0)


def _envelope_parser(sub) -> None:
    import os
    p = sub.add_parser("envelope", help="push-survival envelope, HID vs baseline (8 directions)",
                       description=ENVELOPE_DESCRIPTION, formatter_class=_HelpFormatter)
    p.add_argument("--workers", type=_positive_int, default=os.cpu_count() or 1, metavar="N",
                   help="parallel simulation processes (1: in this process)")
    p.add_argument("--force-max", type=_positive, default=400.0, metavar="N",
                   help="top of the bisection bracket (N)")
    p.add_argument("--iterations", type=_nonnegative_int, default=6, metavar="K",
                   help="bisection steps (resolution force-max / 2^K)")
    p.add_argument("--directions", type=_direction_list, metavar="DEG,DEG,...",
                   default=[0, 45, 90, 135, 180, 225, 270, 315],
                   help="push directions (0 forward, 90 left)")
    p.add_argument("--controllers", choices=["both", "hid", "baseline"], default="both")
    p.add_argument("--full-chain", action="store_true",
                   help="every trial with the full chain (hydraulics, realistic sensors, the "
                        "leg-kinematics estimator) instead of the ideal loop")
    p.add_argument("--criterion", choices=["standing", "recovered"], default="standing",
                   help="standing: the robot did not fall; recovered: also the CoM back within "
                        "1 cm by the end and no sole slid > 1 cm or tilted > 5 deg")
    p.add_argument("--settle-time", type=_positive, default=1.5, metavar="S",
                   help="simulated time after the push (>= 1.5 s for judged survival)")
    p.add_argument("--output-dir", default="hid_drake_output/envelope", metavar="DIR",
                   help="where envelope.png and summary.json go")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


COMPARE_DESCRIPTION = """\
The strict cascade against one weighted QP (Sect. V-B): the same tasks (the
Table III hierarchy by default) as the cascade and as one QP whose weights
encode the priorities (--priority-ratio per priority; the physical constraints
stay hard unless --soft-constraints), on a 60 N push and on forward_vertical
CoM tracking. Reports the controller time per tick (wall and CPU) and, at the
cascade's states, how much each task is violated by either formulation.
Writes compare.png and summary.json into --output-dir.
"""


def _compare_parser(sub) -> None:
    p = sub.add_parser("compare", help="strict cascade vs one weighted QP (Sect. V-B)",
                       description=COMPARE_DESCRIPTION, formatter_class=_HelpFormatter)
    p.add_argument("--hierarchy", metavar="NAME|YAML", default="table3_tracking",
                   help="the hierarchy compared (a preset or YAML file)")
    p.add_argument("--priority-ratio", type=_positive, default=1e3, metavar="R",
                   help="weight ratio between consecutive priorities in the weighted QP (>= 1)")
    p.add_argument("--soft-constraints", action="store_true",
                   help="the weighted QP holds the physical constraints as weighted rows too")
    p.add_argument("--replay-stride", type=_positive_int, default=20, metavar="K",
                   help="evaluate the task violations at every K-th logged state")
    p.add_argument("--short", action="store_true", help="brief runs (a quick look)")
    p.add_argument("--output-dir", default="hid_drake_output/compare", metavar="DIR",
                   help="where compare.png, summary.json and the weighted hierarchy go")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _report_parser(sub) -> None:
    p = sub.add_parser("report", help="our numbers next to the paper's (markdown)",
                       description="Collect the latest summary.json of every experiment under "
                                   "ROOT (recursively) into one markdown table of our numbers "
                                   "next to the paper's; print it and write it to --output.",
                       formatter_class=_HelpFormatter)
    p.add_argument("root", nargs="?", default="hid_drake_output", metavar="ROOT",
                   help="the output root to search")
    p.add_argument("--output", metavar="FILE", help="also write the report here "
                                                    "(default: ROOT/report.md)")


def _robots_parser(sub) -> None:
    sub.add_parser("robots", help="list the shipped robots",
                   description="List the robots shipped with hid_drake (models/*.yaml), with "
                               "their actuated joints, mass and contacts. A robot of your own "
                               "is a URDF plus one YAML file: see the README, 'Your own robot'.",
                   formatter_class=_HelpFormatter)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hid-drake", description=DESCRIPTION, epilog=EXIT_CODES,
                     formatter_class=_HelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True,
                                metavar="{balance,track,envelope,compare,report,model-error,robots,hardware,robot-sim,lcm-loopback}",
                                parser_class=_Parser)
    _balance_parser(sub)
    _track_parser(sub)
    _step_parser(sub)
    _envelope_parser(sub)
    _compare_parser(sub)
    _report_parser(sub)
    _robots_parser(sub)
    _lcm_parsers(sub)
    _model_error_parser(sub)
    return parser


# ------------------------------------------------------------------ checking

def _shipped_scenarios() -> list[str]:
    from hid_drake.resources import diagrams_dir
    return sorted(p.stem for p in diagrams_dir().glob("*.yaml"))


def _scenario_path(value: str) -> Path:
    from hid_drake.diagrams.scenario import scenario_file
    from hid_drake.yaml_config import closest
    shipped = _shipped_scenarios()
    if value in shipped:
        return scenario_file(value)
    path = Path(value).expanduser()
    if not path.exists():
        if path.suffix in (".yaml", ".yml") or path.parent != Path("."):
            raise UserError(f"--scenario {value}: file not found")
        raise UserError(f"--scenario {value}: no such file or shipped scenario"
                        f"{closest(value, shipped)}")
    return path


def _check_hierarchy(value: str, flag: str) -> None:
    """A preset name, or a hierarchy YAML file that exists and parses."""
    from hid_drake.hierarchy import PRESETS, load_hierarchy
    from hid_drake.yaml_config import ConfigError, closest, read_yaml_file
    if value in PRESETS:
        return
    path = Path(value).expanduser()
    if not path.exists():
        if path.suffix in (".yaml", ".yml") or path.parent != Path("."):
            raise UserError(f"{flag} {value}: file not found")
        raise UserError(f"{flag} {value}: unknown hierarchy preset{closest(value, PRESETS)} "
                        f"(or give a hierarchy YAML file)")
    try:
        read_yaml_file(path, "hierarchy")
        if path.suffix not in (".yaml", ".yml"):
            raise ConfigError("a hierarchy file must end in .yaml or .yml", path)
        load_hierarchy(str(path))
    except ValueError as e:
        raise UserError(f"{flag}: {e}") from None


def scenario_from_args(args):
    """The BalanceScenario that the flags describe (checked: raises UserError)."""
    from hid_drake.diagrams.scenario import BalanceScenario, PushScenario, load_scenario

    if args.scenario:
        path = _scenario_path(args.scenario)
        try:
            scenario = load_scenario(path)
        except ValueError as e:
            raise UserError(f"--scenario: {e}") from None
    else:
        scenario = BalanceScenario(pushes=[PushScenario(start_time=1.0, duration=0.1, force=100.0)])
    for flag, attr in (("robot", "robot"), ("controller", "controller"), ("hierarchy", "hierarchy"),
                       ("formulation", "formulation"), ("duration", "duration"),
                       ("actuation", "actuation"), ("estimator", "estimator"), ("sensors", "sensors")):
        value = getattr(args, flag)
        if value is not None:
            setattr(scenario, attr, value)
    if args.package:
        scenario.packages = {**scenario.packages,
                             **{name: str(Path(folder).expanduser().resolve())
                                for name, folder in args.package}}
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
    scene = getattr(args, "scene", None)   # (hardware and robot-sim have no --scene)
    if scene is not None:
        from hid_drake.experiments.scene_balance import default_scene_duration
        scenario.scene = "" if scene == "flat" else scene
        if not args.scenario and not any(v is not None for v in push_flags):
            scenario.pushes = []
        if not args.scenario and args.duration is None:
            scenario.duration = default_scene_duration(scene)
        if not args.scenario and scenario.scene and args.command == "balance":
            # the scene experiment studies the controller: IDEAL_LOOP unless asked otherwise
            # (not lcm-loopback: the LCM link carries valve commands, the full chain)
            from hid_drake.diagrams.scenario import IDEAL_LOOP
            for attr, value in IDEAL_LOOP.items():
                if getattr(args, attr) is None:
                    setattr(scenario, attr, value)
    for i, push in enumerate(scenario.pushes):
        if push.start_time >= scenario.duration:
            flag = "--push-time" if (args.push_time is not None and i == 0) else \
                f"pushes[{i}].start_time"
            raise UserError(f"{flag} {push.start_time:g}: the push starts after the run ends "
                            f"(--duration {scenario.duration:g})")
    scenario.meshcat = not args.no_meshcat
    try:
        scenario.validate()
    except ValueError as e:
        raise UserError(str(e)) from None
    _check_hierarchy(scenario.hierarchy_name, "--hierarchy" if args.hierarchy else
                     "scenario hierarchy")
    return scenario


def check_output_dir(value: str) -> Path:
    """Create ``value`` if needed and prove it writable (before any run)."""
    path = Path(value).expanduser()
    if path.exists() and not path.is_dir():
        raise UserError(f"--output-dir {value}: is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        raise UserError(f"--output-dir {value}: not writable ({e.strerror or e})") from None
    return path


# ------------------------------------------------------------------- running

class _DropDrakeInfo(logging.Filter):
    """Drops Drake's INFO records (e.g. "Meshcat listening ...", solver notes)."""

    def filter(self, record) -> bool:
        return record.levelno > logging.INFO


class _Progress:
    """One stderr line per call: simulated time and real-time factor (rewritten
    in place on a terminal)."""

    def __init__(self, stream):
        self.stream = stream
        self.tty = stream.isatty() if hasattr(stream, "isatty") else False
        self.printed = False

    def __call__(self, t, duration, wall):
        factor = t / wall if wall > 0 else float("nan")
        text = f"simulated {t:6.2f} / {duration:.2f} s   real-time factor {factor:4.2f}x"
        if self.tty:
            self.stream.write("\r" + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.printed = True

    def done(self):
        if self.tty and self.printed:
            self.stream.write("\n")
            self.stream.flush()


def run_balance_command(args, through_lcm: bool = False) -> int:
    from hid_drake.diagrams.simulation import build_simulation
    from hid_drake.experiments import balance
    from hid_drake.robots import load_robot_description

    scenario = scenario_from_args(args)
    try:
        description = load_robot_description(scenario.robot, packages=scenario.packages)
    except ValueError as e:
        flag = "--robot" if args.robot else "scenario robot"
        raise UserError(f"{flag} {scenario.robot}: {e}") from None
    output_dir = check_output_dir(args.output_dir)

    drake_logger = logging.getLogger("drake")
    quiet_drake = _DropDrakeInfo()
    drake_logger.addFilter(quiet_drake)
    try:
        meshcat = None
        if scenario.meshcat:
            from pydrake.geometry import Meshcat, MeshcatParams
            params = MeshcatParams()
            params.host = "localhost"
            meshcat = Meshcat(params)
        try:
            if through_lcm:
                sim, loopback, monitor = _build_loopback(scenario, meshcat, args.lcm_url)
            else:
                sim = build_simulation(scenario, meshcat=meshcat)
        except ValueError as e:  # the robot does not fit the hierarchy or the actuation
            raise UserError(f"{scenario.robot} with hierarchy {scenario.hierarchy_name}, actuation "
                            f"{scenario.actuation}: {e}") from None
        if meshcat is not None:
            print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr, flush=True)
        if description.unshown_visual_meshes:
            shown = ", ".join(description.unshown_visual_meshes[:2])
            print(f"note: Meshcat cannot show {len(description.unshown_visual_meshes)} visual "
                  f"mesh(es) of {description.name} ({shown}...): only .obj, .gltf and .dae are "
                  f"shown; convert them to see them", file=sys.stderr)
        progress = None if args.quiet else _Progress(sys.stderr)
        run = balance.run_balance(scenario, meshcat=meshcat, realtime_rate=args.realtime_rate,
                                  progress=progress, sim=sim)
        if progress is not None:
            progress.done()
    finally:
        drake_logger.removeFilter(quiet_drake)
    if through_lcm:
        from hid_drake.experiments.lcm_loopback import lcm_statistics
        run.summary["lcm"] = lcm_statistics(loopback, run.context, monitor)
    if scenario.scene:
        from hid_drake.experiments.scene_balance import scene_metrics, write_scene_outputs
        run.summary.update(scene_metrics(run))
        paths = write_scene_outputs(run, output_dir)
    else:
        paths = balance.write_outputs(run, output_dir)
    s = run.summary
    tick = s["controller_tick_ms"]
    print(json.dumps({k: s[k] for k in (
        "survived", "survival_judged", "max_com_deviation_m", "recovery_time_s",
        "min_cop_margin_m", "max_sole_slip_m", "max_sole_tilt_deg", "max_abs_torque_ratio",
        "stopped", "max_sole_slip_on_support_m", "max_sole_tilt_on_support_deg",
        "feet_stationary") if k in s}, indent=2))
    failed = bool(s["stopped"]) and s["stopped"]["reason"] == "simulation_failed"
    if failed:
        print(f"note: the robot fell: the simulation failed at t = {s['stopped']['time_s']:.3f} s "
              f"({s['stopped']['message']})", file=sys.stderr)
    elif s["stopped"]:
        print(f"note: interrupted at t = {s['stopped']['time_s']:.3f} s; wrote what was logged",
              file=sys.stderr)
    if not s["survival_judged"] and not failed:
        print(f"note: survival not judged: the record ends {s['time_after_last_push_s']:.2f} s "
              f"after the last push (< 1.5 s); a longer --duration tells whether the robot "
              f"recovers", file=sys.stderr)
    if s["torque_tracking_rmse_nm"] is not None:
        worst = max(s["torque_tracking_rmse_nm"]["per_joint"].items(), key=lambda item: item[1])
        print(f"torque tracking (hydraulics): RMS error max {worst[1]:.2f} N m ({worst[0]})")
    if s["estimator_velocity_rmse_mps"] is not None:
        print(f"state estimator ({s['estimator']}): base velocity RMS error "
              f"{1e3 * s['estimator_velocity_rmse_mps']:.1f} mm/s, orientation max "
              f"{s['estimator_orientation_max_deg']:.2f} deg")
    if tick["median"] is not None:
        print(f"controller tick: median {tick['median']:.3f} ms, p99 {tick['p99']:.3f} ms, "
              f"max {tick['max']:.3f} ms; simulated {s['simulated_time_s']:.2f} s in "
              f"{run.wall_time_s:.1f} s")
    if through_lcm:
        _print_lcm_line(run.summary["lcm"])
    print("wrote: " + ", ".join(str(p) for p in paths))
    if meshcat is not None:
        if sys.stdin is not None and sys.stdin.isatty():
            input("Replay the recording in Meshcat; press Enter to quit. ")
        else:
            print(f"note: stdin is not a terminal, so the command does not wait: the Meshcat "
                  f"recording at {meshcat.web_url()} ends with the process", file=sys.stderr)
    if s["stopped"] and s["stopped"]["reason"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SURVIVED if s["survived"] else EXIT_FELL


def _open_meshcat(enabled: bool):
    if not enabled:
        return None
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr, flush=True)
    return meshcat


def _wait_for_meshcat(meshcat) -> None:
    if meshcat is None:
        return
    if sys.stdin is not None and sys.stdin.isatty():
        input("Replay the recording in Meshcat; press Enter to quit. ")
    else:
        print(f"note: stdin is not a terminal, so the command does not wait: the Meshcat "
              f"recording at {meshcat.web_url()} ends with the process", file=sys.stderr)


def _fmt(value, scale: float = 1.0, digits: int = 4) -> str:
    return "n/a" if value is None else f"{value * scale:.{digits}f}"


def _run_experiment(args, run):
    """``run(meshcat, progress)`` with Drake's INFO lines dropped, a Meshcat unless
    --no-meshcat and progress on stderr unless --quiet; a ValueError it raises is the
    user's (exit 2). Returns (its result, the Meshcat or None)."""
    drake_logger = logging.getLogger("drake")
    quiet_drake = _DropDrakeInfo()
    drake_logger.addFilter(quiet_drake)
    try:
        meshcat = _open_meshcat(not args.no_meshcat)
        progress = None if args.quiet else _Progress(sys.stderr)
        try:
            result = run(meshcat, progress)
        except ValueError as e:
            raise UserError(str(e)) from None
        if progress is not None:
            progress.done()
    finally:
        drake_logger.removeFilter(quiet_drake)
    return result, meshcat


def run_track_command(args) -> int:
    from hid_drake.experiments.tracking import TRACKING_MOTIONS, run_tracking, \
        write_tracking_outputs
    _check_hierarchy(args.hierarchy, "--hierarchy")
    output_dir = check_output_dir(args.output_dir)
    motion = TRACKING_MOTIONS[args.motion]
    fields = {"formulation": args.formulation, "hierarchy": args.hierarchy,
              "full_chain": args.full_chain}
    if args.crouch is not None:
        fields["crouch"] = args.crouch
    # a ValueError: e.g. no crouched pose, a hierarchy that does not fit
    run, meshcat = _run_experiment(args, lambda meshcat, progress: run_tracking(
        args.motion, periods=args.periods, ramp_periods=args.ramp_periods, duration=args.duration,
        meshcat=meshcat, progress=progress, realtime_rate=args.realtime_rate, **fields))
    paths = write_tracking_outputs(run, output_dir)
    s = run.summary
    tick, cpu = s["controller_tick_ms"], s["controller_tick_cpu_ms"]
    print(f"CoM tracking, {args.motion}: {motion.frequency_hz} Hz, amplitude {motion.amplitude} m; "
          f"RMSE window {s['evaluation_window_s'][0]:.2f}-{s['evaluation_window_s'][1]:.2f} s")
    print(f"{'':34s}{'ours':>12s}{'paper':>12s}")
    print(f"{'CoM position RMSE, vertical [mm]':34s}{_fmt(s['com_vertical_rmse_m'], 1e3, 2):>12s}"
          f"{motion.paper_rmse_m * 1e3:>12.2f}")
    print(f"{'CoM position RMSE, 3-D [mm]':34s}{_fmt(s['com_rmse_m'], 1e3, 2):>12s}{'':>12s}")
    print(f"{'CoM velocity RMSE, 3-D [mm/s]':34s}"
          f"{_fmt(s['com_velocity_rmse_mps'], 1e3, 2):>12s}{'':>12s}")
    print(f"{'controller tick, mean [ms]':34s}{_fmt(tick['mean'], digits=3):>12s}{0.9:>12.3f}")
    print(f"{'controller tick, sd [ms]':34s}{_fmt(tick['sd'], digits=3):>12s}{0.045:>12.3f}")
    print(f"{'controller tick CPU, mean [ms]':34s}{_fmt(cpu['mean'], digits=3):>12s}{'':>12s}")
    print(f"{'survived':34s}{str(s['survived']):>12s}{'True':>12s}")
    print("wrote: " + ", ".join(str(p) for p in paths))
    _wait_for_meshcat(meshcat)
    if s["stopped"] and s["stopped"]["reason"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SURVIVED if s["survived"] else EXIT_FELL


STEP_DESCRIPTION = """\
The stepping task of Table I with the 25-DoF humanoid (humanoid25) in
simulation, and the timing study of Sect. III (Fig. 3): the robot walks
--steps steps forward (weight shift, swing with the swing-foot task,
touchdown, load transfer), controlled by the table1_stepping hierarchy in the
decomposed formulation; a second controller with the full formulation solves
the same problem on the same inputs every tick, its torques unused, so both
are timed on the same run (thread CPU time and wall clock per tick). Reports
the worst-case, p99 and median reduction of the decomposition (paper: about
40 % in the worst case), the landing errors, the stance-foot slip and the
torque steps at the contact switches. The ideal loop (ideal torques, the true
state) unless --full-chain. Writes fig3.png, stepping.png, summary.json,
log.npz and timing.npz into --output-dir.
"""


def _step_parser(sub) -> None:
    p = sub.add_parser("step", help="stepping with the 25-DoF humanoid, full vs decomposed "
                                    "timing (Table I, Fig. 3)",
                       description=STEP_DESCRIPTION, epilog=EXIT_CODES,
                       formatter_class=_HelpFormatter)
    p.add_argument("--steps", type=_positive_int, default=4, metavar="N",
                   help="steps forward, right foot first (first and last are half steps)")
    p.add_argument("--robot", default="humanoid25", metavar="NAME|YAML",
                   help="a shipped robot or your robot's YAML (two feet; the hierarchy is "
                        "table1_stepping)")
    p.add_argument("--crouch", type=_nonnegative, default=0.0, metavar="M",
                   help="start with the CoM this much below the standing pose (a pose with "
                        "nearly straight knees, as sarcos_lower_body's, needs ~0.03 m: the "
                        "legs stretch when the feet are apart)")
    p.add_argument("--step-length", type=_finite, default=0.1, metavar="M",
                   help="half-step length in m (the steps between are twice as long); "
                        "in [-0.3, 0.3]")
    p.add_argument("--full-chain", action="store_true",
                   help="hydraulics, realistic sensors and the state estimator instead of the "
                        "ideal loop")
    p.add_argument("--no-compare", action="store_true",
                   help="run the decomposed controller alone (no full-formulation twin)")
    p.add_argument("--realtime-rate", type=_nonnegative, default=0.0, metavar="RATE",
                   help="target real-time rate; 0 = as fast as possible")
    p.add_argument("--output-dir", default="hid_drake_output/step", metavar="DIR",
                   help="where the figures, summary.json, log.npz and timing.npz go")
    p.add_argument("--no-meshcat", action="store_true", help="run headless, no Meshcat")
    p.add_argument("--quiet", action="store_true", help="no progress output while simulating")


def run_step_command(args) -> int:
    from hid_drake.experiments.stepping import (
        PAPER_WORST_CASE_REDUCTION,
        run_stepping,
        write_stepping_outputs,
    )
    output_dir = check_output_dir(args.output_dir)
    run, meshcat = _run_experiment(args, lambda meshcat, progress: run_stepping(
        args.steps, args.step_length, meshcat=meshcat, progress=progress,
        realtime_rate=args.realtime_rate, full_chain=args.full_chain,
        compare_formulations=not args.no_compare, robot=args.robot, crouch=args.crouch))
    paths = write_stepping_outputs(run, output_dir)
    s = run.summary
    timing = s["timing"]
    print(f"stepping, {s['robot']}, Table I: {s['steps_completed']}/{s['steps_planned']} steps, "
          f"survived {s['survived']}")
    print(f"  landing error max {_fmt(s['max_landing_error_m'], 1e3, 2)} mm, swing tracking RMSE max "
          f"{_fmt(s['max_swing_tracking_rmse_m'], 1e3, 2)} mm, stance slip max "
          f"{_fmt(s['max_stance_slip_m'], 1e3, 2)} mm")
    print(f"  torque step at the contact switches max {_fmt(s['max_torque_step_at_switch_nm'], 1, 2)} "
          f"N m (elsewhere max {_fmt(s['max_torque_step_elsewhere_nm'], 1, 2)}, p99 "
          f"{_fmt(s['p99_torque_step_nm'], 1, 2)})")
    print(f"{'CPU time per tick [ms]':30s}{'median':>9s}{'p99':>9s}{'max':>9s}"
          f"{'single-support max':>20s}")
    for name in ("full", "decomposed"):
        if name in timing:
            a, single = timing[name]["cpu_ms"]["all"], timing[name]["cpu_ms"].get("single_support", {})
            print(f"{name:30s}{a['median']:>9.3f}{a['p99']:>9.3f}{a['max']:>9.3f}"
                  f"{_fmt(single.get('max'), digits=3):>20s}")
    if "reduction" in timing:
        r = timing["reduction"]
        print(f"{'reduction by the decomposition':30s}{100 * r['median_cpu']:>8.0f}%{100 * r['p99_cpu']:>8.0f}%"
              f"{100 * r['worst_case_cpu']:>8.0f}%   (paper, worst case: "
              f"{100 * PAPER_WORST_CASE_REDUCTION:.0f} %)")
        print(f"  torques of the two formulations differ by at most "
              f"{s['max_formulation_torque_difference_nm']:.1e} N m")
    print("wrote: " + ", ".join(str(p) for p in paths))
    _wait_for_meshcat(meshcat)
    if s["stopped"] and s["stopped"]["reason"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SURVIVED if s["survived"] and s["steps_completed"] == s["steps_planned"] else EXIT_FELL


class _ProgressBar:
    """A text progress bar on a stream: ``[#####.....] 5/16 text  12 s``
    (rewritten in place on a terminal, one line per update otherwise)."""

    def __init__(self, stream, width: int = 30):
        import time
        self.stream, self.width, self.start = stream, width, time.perf_counter()
        self.tty = stream.isatty() if hasattr(stream, "isatty") else False

    def __call__(self, done: int, total: int, text: str = ""):
        import time
        filled = int(round(self.width * done / total)) if total else self.width
        line = (f"[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} {text}  "
                f"{time.perf_counter() - self.start:.0f} s")
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        self.stream.flush()

    def done(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def run_envelope_command(args) -> int:
    from hid_drake.experiments.envelope import EnvelopeSettings, survival_envelope, \
        write_envelope_outputs
    output_dir = check_output_dir(args.output_dir)
    settings = EnvelopeSettings(force_max=args.force_max, iterations=args.iterations,
                                settle_time=args.settle_time, criterion=args.criterion)
    controllers = ("hid", "baseline") if args.controllers == "both" else (args.controllers,)
    bar = None if args.quiet else _ProgressBar(sys.stderr)
    chain = {"actuation": "hydraulic", "estimator": "leg_kinematics",
             "sensors": "realistic"} if args.full_chain else {}
    summary = survival_envelope(controllers, args.directions, settings, workers=args.workers,
                                progress=bar, **chain)
    if bar is not None:
        bar.done()
    paths = write_envelope_outputs(summary, output_dir)
    duration = settings.push_duration
    print(f"largest survived {duration:g} s push [N] (impulse [N s]); resolution "
          f"{summary['resolution_n']:.1f} N; {summary['num_trials']} trials in "
          f"{summary['wall_time_s']:.0f} s with {args.workers} worker(s)")
    print(f"{'direction':>10s}" + "".join(f"{c:>20s}" for c in controllers))
    for d in args.directions:
        key = f"{float(d):g}"
        cells = []
        for c in controllers:
            e = summary["results"][c][key]
            mark = ">=" if e["lower_bound_only"] else ""
            cells.append(f"{mark}{e['max_survived_force_n']:.0f} ({e['max_survived_impulse_ns']:.1f})")
        print(f"{key + ' deg':>10s}" + "".join(f"{cell:>20s}" for cell in cells))
    print("wrote: " + ", ".join(str(p) for p in paths))
    return 0


def run_compare_command(args) -> int:
    from hid_drake.experiments.compare import compare_formulations, write_comparison_outputs
    _check_hierarchy(args.hierarchy, "--hierarchy")
    if args.priority_ratio < 1:
        raise UserError(f"--priority-ratio {args.priority_ratio:g}: must be >= 1")
    output_dir = check_output_dir(args.output_dir)
    bar = None if args.quiet else _ProgressBar(sys.stderr)
    summary = compare_formulations(args.hierarchy, args.priority_ratio,
                                   hard_constraints=not args.soft_constraints, short=args.short,
                                   replay_stride=args.replay_stride, progress=bar,
                                   work_dir=output_dir)
    if bar is not None:
        bar.done()
    paths = write_comparison_outputs(summary, output_dir)
    for case, c in summary["cases"].items():
        print(f"{case}: {'':26s}{'cascade':>12s}{'weighted':>12s}")
        for label, key in (("survived", "survived"), ("CoM RMSE [mm]", "com_rmse_m")):
            values = [c[f][key] for f in ("cascade", "weighted")]
            cells = [str(v) if isinstance(v, bool) else f"{v * 1e3:.3f}" for v in values]
            print(f"  {label:32s}" + "".join(f"{x:>12s}" for x in cells))
        for label, key in (("tick wall, mean [ms]", "controller_tick_ms"),
                           ("tick CPU, mean [ms]", "controller_tick_cpu_ms")):
            print(f"  {label:32s}" + "".join(f"{c[f][key]['mean']:>12.3f}"
                                             for f in ("cascade", "weighted")))
        print("  mean violation at the cascade's states (task units), by priority:")
        for task in summary["task_order"]:
            level = summary["task_levels"][task]
            print(f"    {task + ' (' + str(level) + ')':30s}" + "".join(
                f"{c[f]['task_violation_mean'].get(task, float('nan')):>12.2e}"
                for f in ("cascade", "weighted")))
    print("wrote: " + ", ".join(str(p) for p in paths))
    return 0


def run_report_command(args) -> int:
    from hid_drake.experiments.report import report_markdown
    root = Path(args.root).expanduser()
    if not root.is_dir():
        raise UserError(f"ROOT {args.root}: not a directory")
    text = report_markdown(args.root)
    output = Path(args.output).expanduser() if args.output else root / "report.md"
    try:
        output.write_text(text)
    except OSError as e:
        raise UserError(f"--output {output}: not writable ({e.strerror or e})") from None
    print(text, end="")
    print(f"wrote: {output}", file=sys.stderr)
    return 0


def run_robots_command(args) -> int:
    from hid_drake.robots import load_robot_description, make_robot_plant, shipped_robots
    for name in shipped_robots():
        d = load_robot_description(name)
        plant, _ = make_robot_plant(d)
        mass = plant.CalcTotalMass(plant.CreateDefaultContext())
        print(f"{name:20s} {plant.num_actuators():2d} actuated joints  {mass:5.1f} kg  "
              f"contacts: {', '.join(d.contact_names)}  ({d.yaml_path})")
    print("Your own robot: hid-drake balance --robot path/to/robot.yaml (README: 'Your own robot')")
    return 0


# ----------------------------------------------------------------------- over LCM

LOOPBACK_DESCRIPTION = """\
The balance experiment of 'hid-drake balance' with the robot behind LCM, in one
process: the simulated station runs inside a robot stand-in that publishes its
sensors and applies the valve currents it receives, and the controller reads
and commands it through the hardware station (status decoder, safety
supervisor, command encoder) over an in-process memq:// bus. Writes the same
plots, summary.json and log.npz as 'hid-drake balance'; summary.json adds
"lcm": messages, dropped, rejected, safe-mode entries, the supervisor's
transitions and the end-to-end latency (command published -> first status
naming it), median and p99.
"""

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

ROBOT_SIM_DESCRIPTION = """\
The simulated robot of the scenario as a robot on LCM (the stand-in for the
real one): publishes its sensors on HID_ROBOT_STATUS at 1 kHz and applies the
valve currents of HID_ROBOT_COMMAND in run or damp mode (zero current when
off, or when no command came for 20 ms: the robot's own watchdog). Runs for
--duration or until Ctrl-C at --realtime-rate, then prints what it received.
"""


def _lcm_url(text):
    if "://" not in text:
        raise argparse.ArgumentTypeError(f"expected an LCM URL such as udpm://239.255.76.67:7667"
                                         f"?ttl=0 or memq://, got {text!r}")
    return text


def _memq_url(text):
    url = _lcm_url(text)
    if not url.startswith("memq://"):
        raise argparse.ArgumentTypeError(f"the loopback runs in one process: needs a memq:// "
                                         f"URL, got {text!r}")
    return url


def _add_robot_options(p, pushes: bool) -> None:
    p.add_argument("--scenario", metavar="NAME|YAML",
                   help="a shipped scenario or a scenario YAML file; the flags override it")
    p.add_argument("--robot", metavar="NAME|YAML", help="a shipped robot or your robot's YAML")
    p.add_argument("--package", action="append", type=_package, default=[], metavar="NAME=DIR",
                   help="folder of the URDF package NAME (package://NAME/...); repeatable")
    if pushes:
        p.add_argument("--push-force", type=_nonnegative, metavar="N",
                       help="push magnitude in N; 0 = no push (default: the scenario's)")
        p.add_argument("--push-duration", type=_positive, metavar="S", help="push duration in s")
        p.add_argument("--push-direction", type=_finite, metavar="DEG",
                       help="push direction in degrees: 0 forward, 90 left")
        p.add_argument("--push-time", type=_nonnegative, metavar="S", help="push start time in s")
    p.add_argument("--duration", type=_positive, metavar="S",
                   help="run this long (s); default: until Ctrl-C")
    p.add_argument("--realtime-rate", type=_positive, default=1.0, metavar="RATE",
                   help="target real-time rate (a robot runs at 1)")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def _lcm_parsers(sub) -> None:
    loopback = _balance_parser(sub, "lcm-loopback",
                               help="the balance experiment through LCM in one process (memq://)",
                               description=LOOPBACK_DESCRIPTION)
    loopback.add_argument("--lcm-url", type=_memq_url, default="memq://hid_drake_loopback",
                          metavar="URL", help="the in-process bus")
    hardware = sub.add_parser("hardware", help="the controller against a robot over LCM",
                              description=HARDWARE_DESCRIPTION, formatter_class=_HelpFormatter)
    hardware.add_argument("--lcm-url", type=_lcm_url, required=True, metavar="URL",
                          help="the robot's LCM bus, e.g. udpm://239.255.76.67:7667?ttl=1")
    _add_robot_options(hardware, pushes=False)
    hardware.add_argument("--controller", choices=["hid", "baseline"],
                          help="hid or baseline (default: the scenario's)")
    hardware.add_argument("--hierarchy", metavar="NAME|YAML", help="a hierarchy preset or YAML")
    hardware.add_argument("--formulation", choices=["full", "decomposed"])
    hardware.add_argument("--estimator", choices=["leg_kinematics", "paper"],
                          help="the state estimator (default: the scenario's)")
    hardware.add_argument("--first-status-timeout", type=_positive, default=5.0, metavar="S",
                          help="how long to wait for the robot's first status")
    robot_sim = sub.add_parser("robot-sim", help="the simulated robot as a robot on LCM",
                               description=ROBOT_SIM_DESCRIPTION, formatter_class=_HelpFormatter)
    robot_sim.add_argument("--lcm-url", type=_lcm_url, required=True, metavar="URL",
                           help="the bus the controller listens on")
    _add_robot_options(robot_sim, pushes=True)
    robot_sim.add_argument("--sensors", choices=["realistic", "ideal"],
                           help="the simulated sensors (default: the scenario's)")


def _scenario_for_lcm_command(args):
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
        scenario.duration = run_duration
    return scenario


def _build_loopback(scenario, meshcat, lcm_url):
    from hid_drake.experiments.lcm_loopback import build_lcm_loopback_simulation
    return build_lcm_loopback_simulation(scenario, meshcat=meshcat, lcm_url=lcm_url)


def _print_lcm_line(stats) -> None:
    latency = stats["end_to_end_latency_ms"]
    text = (f"lcm: {stats['status_messages']} statuses, {stats['command_messages']} commands; "
            f"dropped {stats['statuses']['dropped']}, rejected {stats['statuses']['rejected']}, "
            f"safe-mode entries {stats['safe_mode_entries']}")
    if latency["median"] is not None:
        text += f"; latency median {latency['median']:.2f} ms, p99 {latency['p99']:.2f} ms"
    print(text)


def _run_realtime(simulator, duration, rate, quiet, context_time):
    """AdvanceTo(duration or forever) at ``rate``; Ctrl-C stops it.  True if interrupted."""
    from pydrake.systems.framework import EventStatus
    simulator.set_target_realtime_rate(rate)
    if not quiet:
        progress = _Progress(sys.stderr)
        start, last = time.perf_counter(), [time.perf_counter()]

        def monitor(root_context):
            now = time.perf_counter()
            if now - last[0] >= 1.0:
                last[0] = now
                progress(root_context.get_time(), duration or math.inf, now - start)
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)
    interrupted = False
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration if duration is not None else math.inf)
    except KeyboardInterrupt:
        interrupted = True
    if not quiet:
        progress.done()
    print(f"stopped at t = {context_time():.3f} s" + (" (Ctrl-C)" if interrupted else ""),
          file=sys.stderr)
    return interrupted


def _check_robot(scenario, args):
    from hid_drake.robots import load_robot_description
    try:
        return load_robot_description(scenario.robot, packages=scenario.packages)
    except ValueError as e:
        flag = "--robot" if args.robot else "scenario robot"
        raise UserError(f"{flag} {scenario.robot}: {e}") from None


def run_hardware_command(args) -> int:
    from pydrake.systems.analysis import Simulator

    from hid_drake.diagrams.controller import build_hardware_diagram
    from hid_drake.experiments.lcm_loopback import LcmTrafficMonitor, lcm_statistics

    scenario = _scenario_for_lcm_command(args)
    _check_robot(scenario, args)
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
    _run_realtime(simulator, args.duration, args.realtime_rate, args.quiet, context.get_time)
    stats = lcm_statistics(station, context, monitor)
    print(json.dumps(stats, indent=2))
    return EXIT_SURVIVED if stats["safe_mode_entries"] == 0 else EXIT_FELL


def run_robot_sim_command(args) -> int:
    from pydrake.lcm import DrakeLcmParams
    from pydrake.systems.analysis import Simulator

    from hid_drake.diagrams.robot_stand_in import RobotStandInConfig, make_simulated_robot_stand_in
    from hid_drake.systems.lcm_codec import CommandInfo

    scenario = _scenario_for_lcm_command(args)
    _check_robot(scenario, args)
    config = RobotStandInConfig(lcm_buses={"default": DrakeLcmParams(lcm_url=args.lcm_url)})
    try:
        robot = make_simulated_robot_stand_in(scenario, config=config)
    except ValueError as e:  # e.g. actuation ideal: no valves to command
        raise UserError(f"robot-sim: {e}") from None
    stand_in = robot.stand_in
    simulator = Simulator(stand_in)
    context = simulator.get_mutable_context()
    robot.set_initial_conditions(context)
    if not args.quiet:
        print(f"publishing {config.status_channel}, listening to {config.command_channel} at "
              f"{args.lcm_url}", file=sys.stderr, flush=True)
    _run_realtime(simulator, args.duration, args.realtime_rate, args.quiet, context.get_time)
    info = stand_in.GetOutputPort("command_info").Eval(context)
    print(json.dumps({name.lower(): float(info[index]) for name, index in
                      CommandInfo.__members__.items()}, indent=2))
    return 0


# ------------------------------------------------------------------ model error

def _model_error_parser(sub) -> None:
    p = sub.add_parser(
        "model-error", help="the push with a wrong controller model (issue 10, item 2)",
        description="A 100 N push from behind at the pelvis, controller alone (ideal torques, "
                    "true state), once with a perfect model and once with the documented model "
                    "error (hid_drake.model_error.ModelErrorConfig.documented: controller model "
                    "masses +10 %, inertias +15 %, pelvis/torso CoM 1 cm forward; simulated "
                    "joints with 2 N m s/rad + 1 N m unmodelled friction). Reports the predicted "
                    "vs measured CoP where a foot carries > 20 %% of the weight (the paper: about "
                    "2 cm) and whether the balance holds. Writes summary.json and "
                    "model_error_cop.png.",
        epilog=EXIT_CODES, formatter_class=_HelpFormatter)
    p.add_argument("--output-dir", default="hid_drake_output/model_error", metavar="DIR")
    p.add_argument("--short", action="store_true", help="1.5 s runs, push at 0.5 s (the tests)")
    p.add_argument("--push-force", type=_nonnegative, default=100.0, metavar="N")
    p.add_argument("--push-direction", type=_finite, default=0.0, metavar="DEG")
    p.add_argument("--controller", choices=["hid", "baseline"], default="hid")


def run_model_error_command(args) -> int:
    from hid_drake.experiments.model_error import default_push, run_model_error, write_outputs
    output_dir = Path(args.output_dir)
    if output_dir.exists() and not output_dir.is_dir():
        raise UserError(f"--output-dir {output_dir} exists and is not a folder")
    push = default_push(args.short)
    push.force, push.direction_deg = args.push_force, args.push_direction
    result = run_model_error(pushes=[push], short=args.short, controller=args.controller)
    write_outputs(result, output_dir)
    print(f"{'model':<14}{'survived':>9}{'max CoM dev [mm]':>18}{'loaded CoP err mean/p95/max [mm]':>34}")
    for label, entry in result.summary["runs"].items():
        e = entry["loaded_cop_prediction_error"]
        errors = "/".join("-" if e[k] is None else f"{1e3 * e[k]:.1f}" for k in ("mean_m", "p95_m", "max_m"))
        print(f"{label:<14}{str(entry['survived']):>9}{1e3 * entry['max_com_deviation_m']:>18.1f}{errors:>34}")
    print(f"paper: predicted vs measured CoP about 20 mm; outputs in {output_dir}")
    return EXIT_SURVIVED if result.summary["balance_holds_with_model_error"] else EXIT_FELL


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command == "balance":
            return run_balance_command(args)
        if args.command == "track":
            return run_track_command(args)
        if args.command == "step":
            return run_step_command(args)
        if args.command == "envelope":
            return run_envelope_command(args)
        if args.command == "compare":
            return run_compare_command(args)
        if args.command == "report":
            return run_report_command(args)
        if args.command == "lcm-loopback":
            return run_balance_command(args, through_lcm=True)
        if args.command == "hardware":
            return run_hardware_command(args)
        if args.command == "robot-sim":
            return run_robot_sim_command(args)
        if args.command == "model-error":
            return run_model_error_command(args)
        return run_robots_command(args)
    except SystemExit as e:  # --help
        return e.code if isinstance(e.code, int) else 0
    except UserError as e:
        print(f"hid-drake: error: {' '.join(str(e).split())}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # before the simulation started: nothing to write
        print("hid-drake: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
