"""The flags that change a scenario, and the one way they do it.

Every flag that changes a scenario becomes an override ``(field, text)``
(`scenario_overrides`), applied by `hid_drake.diagrams.overrides.set_field`:
``--robot NAME`` is ``robot.name=NAME``, ``--package N=DIR`` is ``robot.packages.N=DIR``,
``--duration 2`` is ``experiment.duration=2``, ``--actuation ideal`` is ``actuation=ideal``, and
``--set FIELD=VALUE`` (every command that builds a robot) sets any field. The
balance experiment's flags and the scenario they describe (`scenario_from_args`) are
shared by ``balance``, ``lcm-loopback``, ``hardware`` and ``robot-sim``; the
experiments that build their own scenarios (track, step, envelope, compare,
model-error) take the overrides and apply them to every scenario they build.
"""

from pathlib import Path

from hid_drake.yaml_config import closest

from hid_drake.cli.common import (
    EXIT_CODES,
    HelpFormatter,
    UserError,
    add_run_options,
    check_robot,
    stem,
    check_hierarchy,
    name_or_file,
    finite,
    nonnegative,
    package_option,
    positive,
)


BALANCE_DESCRIPTION = """\
The balance experiment of Sect. IV-B in simulation: the robot stands on flat
ground, is pushed horizontally at its floating base, and recovers. By default
the whole chain of the paper's robot runs: the controller gets what the robot
measures (encoders, pelvis IMU, foot F/T, load cells) through the state
estimator, and its torques go through the Eq. 15 torque loop to hydraulic
actuators (--ideal-loop: the controller alone; --actuation, --estimator,
--sensors change one part). The simulation
prints its progress (simulated time, real-time factor) on stderr, then a
summary on stdout, and writes Fig. 4-style plots, the torque tracking (Fig. 2)
and estimator error plots, summary.json and log.npz into --output-dir. With
Meshcat (the default) the run is recorded; open the printed URL to replay it:
Meshcat keeps serving after the run (--keep-meshcat).

The run is a scenario (diagrams/*.yaml; schema: Scenario in
hid_drake/diagrams/scenario.py); the flags below override the scenario's
values. Without --scenario: sarcos_lower_body, the Table II hierarchy, one
push of 100 N forward at t = 1 s for 0.1 s, 4 s simulated. Ctrl-C stops the
simulation and still writes what was logged.
"""


IDEAL_LOOP_HELP = ("the controller alone: ideal actuation (its torques straight into the "
                   "joints), the ground-truth state, ideal sensors (default: the full chain: "
                   "hydraulics behind the Eq. 15 loop, realistic sensors, the estimator)")


def add_ideal_loop_option(parser) -> None:
    """``--ideal-loop``: every command's one switch from the full chain to `IDEAL_LOOP`."""
    parser.add_argument("--ideal-loop", action="store_true", help=IDEAL_LOOP_HELP)


SET_HELP = ("set a scenario field (schema: Scenario in hid_drake/diagrams/scenario.py): a "
            "dotted path through its sections, list entries by index, a choice by its kind, e.g. "
            "--set environment.friction=0.5, --set disturbances.pushes.0.force=80, --set "
            "plant.time_step=0.0005, --set actuation=ideal, --set sensors.seed=3; repeatable, "
            "applied after the other flags")


def add_robot_options(p, robot_help: str | None = None, robot_default: str | None = None,
                      with_set: bool = True) -> None:
    """``--robot``, ``--package`` and (``with_set``) ``--set``: the flags of every command
    that builds a robot (`scenario_overrides`)."""
    p.add_argument("--robot", metavar="NAME|YAML", default=robot_default,
                   help=robot_help or "a shipped robot (see 'hid-drake robots') or your robot's "
                                      "YAML file (README: 'Your own robot'); default: the "
                                      "scenario's, sarcos_lower_body")
    p.add_argument("--package", action="append", type=package_option, default=[], metavar="NAME=DIR",
                   help="folder of the URDF package NAME (package://NAME/...); repeatable")
    if with_set:
        p.add_argument("--set", action="append", type=field_assignment, default=[],
                       dest="set_fields", metavar="FIELD=VALUE", help=SET_HELP)


def add_push_body_option(p) -> None:
    """``--push-body LINK``: the link the push acts on (`push_body_flag`)."""
    p.add_argument("--push-body", metavar="LINK",
                   help="the link the push acts on (default: the scenario's, else the robot's "
                        "floating-base body)")


def push_body_flag(args) -> dict:
    """``--push-body`` as a flag of `scenario_overrides`: the first push's body (the one
    push of balance, model-error and every envelope trial)."""
    return {"disturbances.pushes.0.body": ("--push-body", getattr(args, "push_body", None))}


def field_assignment(text: str) -> tuple[str, str]:
    """``--set FIELD=VALUE`` as (FIELD, VALUE)."""
    import argparse
    field, sep, value = text.partition("=")
    if not sep or not field.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected FIELD=VALUE "
                                         f"(e.g. environment.friction=0.5)")
    return field.strip(), value.strip()


def scenario_overrides(args, flags: dict | None = None) -> list[tuple[str, str, str]]:
    """The overrides ``(field, text, flag)`` of the flags, in order: ``--robot``,
    ``--package``, then ``flags`` (dotted field -> (flag, value or None): the command's
    own flags), then every ``--set``."""
    overrides = []
    if getattr(args, "robot", None):
        overrides.append(("robot.name", str(args.robot), "--robot"))
    for name, folder in getattr(args, "package", None) or []:
        overrides.append((f"robot.packages.{name}", str(Path(folder).expanduser().resolve()),
                          "--package"))
    for field, (flag, value) in (flags or {}).items():
        if value is not None:
            overrides.append((field, value if isinstance(value, str) else repr(value), flag))
    for field, text in getattr(args, "set_fields", None) or []:
        overrides.append((field, text, "--set"))
    return overrides


def override_pairs(overrides) -> list[tuple[str, str]]:
    """The ``(field, text)`` of `scenario_overrides` (what the experiments take)."""
    return [(field, text) for field, text, _ in overrides]


def apply_flag_overrides(scenario, overrides):
    """`set_field` for each override of `scenario_overrides`; a `UserError` naming the
    flag. Returns ``scenario`` (changed in place; `checked` validates it)."""
    from hid_drake.diagrams.overrides import set_field
    for field, text, flag in overrides:
        try:
            set_field(scenario, field, text)
        except ValueError as e:
            raise UserError(f"{flag} {field}={text}: {e}" if flag == "--set" else f"{flag} {text}: {e}") \
                from None
    return scenario


def experiment_scenario(build, args, overrides=None):
    """The scenario an experiment command runs: ``build()`` (the experiment's own
    scenario, without the overrides; a ValueError is the user's), then the overrides
    (default: `scenario_overrides`; a `UserError` naming the flag), `checked`. The
    experiment applies the same overrides last, so this is the scenario it runs."""
    try:
        scenario = build()
    except ValueError as e:
        raise UserError(str(e)) from None
    return checked(apply_flag_overrides(scenario, scenario_overrides(args) if overrides is None
                                        else overrides), args)


def checked(scenario, args):
    """``scenario`` after its ``validate`` and a look at its robot (`check_robot`) and the
    bodies its pushes act on (`check_push_bodies`): a `UserError` naming the flag
    otherwise."""
    try:
        scenario.validate()
    except ValueError as e:
        raise UserError(str(e)) from None
    check_push_bodies(scenario, check_robot(scenario, args), args)
    return scenario


def check_push_bodies(scenario, description, args) -> None:
    """Every push's body is a body of the robot ("": its floating base): a `UserError`
    naming ``--push-body`` (or the field) and the closest body otherwise."""
    from hid_drake.robot_soles import body_names
    from hid_drake.robots import make_robot_plant
    named = [(i, p.body) for i, p in enumerate(scenario.disturbances.pushes) if p.body]
    if not named:
        return
    bodies = body_names(*make_robot_plant(description))
    for i, body in named:
        if body not in bodies:
            flag = "--push-body" if getattr(args, "push_body", None) == body else \
                f"disturbances.pushes[{i}].body"
            raise UserError(f"{flag} {body}: not a body of {description.name}"
                            f"{closest(body, bodies)}")


def add_balance_parser(sub, name="balance", help="simulated balance experiment under pushes "
                                                "(Sect. IV-B)", description=BALANCE_DESCRIPTION):
    p = sub.add_parser(name, help=help, description=description, epilog=EXIT_CODES,
                       formatter_class=HelpFormatter)
    p.add_argument("--scenario", metavar="NAME|YAML",
                   help="a shipped scenario (balance_push, balance_constant_push) or a scenario "
                        "YAML file; the flags below override its values")
    add_robot_options(p)
    p.add_argument("--scene", choices=["flat", "block", "rolling_platform",
                                       "balance_board_lateral", "balance_board_sagittal"],
                   help="what the robot stands on (diagrams/scenes.py): one foot on a block, a "
                        "rolling platform, a balance board tilting +-9.5 deg in the lateral or "
                        "sagittal plane (Fig. 5); without --scenario no push and the "
                        "scene's duration; writes fig5.png too (default: flat)")
    p.add_argument("--controller", choices=["hid", "baseline"],
                   help="hid: the Table II hierarchy; baseline: the one-QP inverse dynamics "
                        "controller of Righetti & Schaal 2012 [8] (default: the scenario's, hid)")
    p.add_argument("--hierarchy", metavar="NAME|YAML",
                   help="a hierarchy preset (table2_balance, baseline_righetti2012, ...) or a "
                        "hierarchy YAML file (default: the controller's)")
    p.add_argument("--formulation", choices=["full", "decomposed"],
                   help="full: y = [qdd, lambda, tau]; decomposed: tau eliminated by Eq. 14 "
                        "(default: the scenario's, decomposed)")
    p.add_argument("--duration", type=positive, metavar="S",
                   help="simulated time in s (default: the scenario's, 4); survival is judged "
                        "only with >= 1.5 s after the last push")
    p.add_argument("--push-force", type=nonnegative, metavar="N",
                   help="push magnitude in N, >= 0; 0 = no push (default: the scenario's, 100)")
    p.add_argument("--push-duration", type=positive, metavar="S",
                   help="push duration in s (default: the scenario's, 0.1)")
    p.add_argument("--push-direction", type=finite, metavar="DEG",
                   help="direction of the force in degrees from the robot's forward in its "
                        "standing pose (its soles' x axes): 0 forward, 90 left, 180 backward "
                        "(default: the scenario's, 0)")
    p.add_argument("--push-time", type=nonnegative, metavar="S",
                   help="push start time in s, before --duration (default: the scenario's, 1)")
    add_push_body_option(p)
    p.add_argument("--actuation", choices=["hydraulic", "ideal"],
                   help="hydraulic: servo valves and cylinders driven by the Eq. 15 torque loop "
                        "(the robot's YAML needs its <name>_hydraulics.yaml); ideal: the "
                        "controller's torques go straight into the joints (default: the "
                        "scenario's, hydraulic)")
    p.add_argument("--estimator", choices=["leg_kinematics", "paper", "ground_truth"],
                   help="leg_kinematics: orientation and gyro bias from the gyro, the "
                        "accelerometer and the stance feet, position and velocity from the IMU "
                        "fused with the stance legs' kinematics; paper: integrated accelerometer "
                        "with a decay (Sect. III-C), an open-loop estimator here: controlling "
                        "the full chain it falls; ground_truth: the controller reads the "
                        "simulated true state (default: the scenario's, leg_kinematics)")
    p.add_argument("--sensors", choices=["realistic", "ideal"],
                   help="realistic: noise, bias and quantisation of the scenario's sensors; "
                        "ideal: exact readings (default: the scenario's, realistic)")
    if name == "balance":   # (over LCM the link carries valve currents: the full chain)
        p.add_argument("--ideal-loop", action="store_true",
                       help=IDEAL_LOOP_HELP + "; --actuation, --estimator and --sensors "
                            "given as well win")
    add_run_options(p, "hid_drake_output",
                    "plots, summary.json and log.npz (created; checked before the run)",
                    realtime_help="0 = as fast as possible (default: the scenario's "
                                  "experiment.simulator.target_realtime_rate, 0)",
                    realtime_default=None)
    p.set_defaults(scenario_of=scenario_from_args, run_variant=balance_variant)
    return p


def balance_variant(args) -> str:
    """The run folder's variant: the scene or the scenario, the robot, the baseline."""
    parts = [args.scene or (stem(args.scenario) if args.scenario else "flat")]
    if args.robot:
        parts.append(stem(args.robot))
    if args.controller == "baseline":
        parts.append("baseline")
    return "-".join(parts)


def shipped_scenarios() -> list[str]:
    from hid_drake.resources import diagrams_dir
    return sorted(p.stem for p in diagrams_dir().glob("*.yaml"))


def scenario_path(value: str) -> Path:
    from hid_drake.diagrams.scenario import scenario_file
    path = name_or_file(value, "--scenario", shipped_scenarios(), "shipped scenario", "scenario")
    return scenario_file(value) if path is None else path


def scenario_from_args(args):
    """The `Scenario` that the flags describe: ``--scenario`` (or the default, one 100 N
    push), then the flags as overrides (`scenario_overrides`, `apply_flag_overrides`);
    checked (raises UserError)."""
    from hid_drake.diagrams.scenario import (DisturbancesScenario, PushScenario, Scenario,
                                             load_scenario)

    if args.scenario:
        path = scenario_path(args.scenario)
        try:
            scenario = load_scenario(path)
        except ValueError as e:
            raise UserError(f"--scenario: {e}") from None
    else:
        scenario = Scenario(disturbances=DisturbancesScenario(
            pushes=[PushScenario(start_time=1.0, duration=0.1, force=100.0)]))
    push_flags = {"disturbances.pushes.0.force": ("--push-force", args.push_force),
                  "disturbances.pushes.0.duration": ("--push-duration", args.push_duration),
                  "disturbances.pushes.0.direction_deg": ("--push-direction", args.push_direction),
                  "disturbances.pushes.0.start_time": ("--push-time", args.push_time),
                  **push_body_flag(args)}
    pushed = any(value is not None for _, value in push_flags.values())
    if pushed and not scenario.disturbances.pushes:
        scenario.disturbances.pushes = [PushScenario()]
    flags = {"controller.name": ("--controller", args.controller),
             "controller.hierarchy": ("--hierarchy", args.hierarchy),
             "controller.formulation": ("--formulation", args.formulation),
             "experiment.duration": ("--duration", args.duration), **push_flags}
    scene = getattr(args, "scene", None)   # (hardware and robot-sim have no --scene)
    if scene is not None:
        from hid_drake.experiments.scene_balance import default_scene_duration
        flags["environment.scene"] = ("--scene", "" if scene == "flat" else scene)
        if not args.scenario and not pushed:
            scenario.disturbances.pushes = []
        if not args.scenario and args.duration is None:
            flags["experiment.duration"] = ("--scene", default_scene_duration(scene))
    ideal_loop = getattr(args, "ideal_loop", False)   # (balance only: see add_balance_parser)
    for name, ideal in (("actuation", "ideal"), ("estimator", "ground_truth"), ("sensors", "ideal")):
        value = getattr(args, name)
        flags[name] = (f"--{name}", value) if value is not None or not ideal_loop else \
            ("--ideal-loop", ideal)
    flags["experiment.meshcat"] = ("--no-meshcat", "false" if args.no_meshcat else "true")
    apply_flag_overrides(scenario, scenario_overrides(args, flags))
    if pushed and args.push_force == 0.0:   # 0 N: no push
        scenario.disturbances.pushes = []
    for i, push in enumerate(scenario.disturbances.pushes):
        if push.start_time >= scenario.experiment.duration:
            flag = "--push-time" if (args.push_time is not None and i == 0) else \
                f"disturbances.pushes[{i}].start_time"
            raise UserError(f"{flag} {push.start_time:g}: the push starts after the run ends "
                            f"(--duration {scenario.experiment.duration:g})")
    checked(scenario, args)
    check_hierarchy(scenario.controller.hierarchy_name, "--hierarchy" if args.hierarchy else
                     "scenario hierarchy")
    return scenario
