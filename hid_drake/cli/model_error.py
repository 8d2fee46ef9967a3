"""``hid-drake model-error``: the push with a wrong controller model (Sect. III-C)."""

import sys
from pathlib import Path

from hid_drake.cli.scenario_options import (add_ideal_loop_option, add_push_body_option,
                                            add_robot_options, experiment_scenario,
                                            override_pairs, push_body_flag, scenario_overrides)
from hid_drake.cli.common import (
    EXIT_CODES,
    EXIT_FELL,
    EXIT_SURVIVED,
    HelpFormatter,
    Progress,
    UserError,
    finite,
    nonnegative,
    with_robot,
)


def register(sub) -> None:
    p = sub.add_parser(
        "model-error", help="the push with a wrong controller model (Sect. III-C)",
        description="A 100 N push from behind at the pelvis on the full chain (hydraulics, "
                    "the Eq. 15 loop, realistic sensors, the estimator; --ideal-loop: the "
                    "controller alone), once with a perfect model and once with the documented "
                    "model error, a model lighter than the robot as the paper's CAD model was "
                    "(hid_drake.model_error.ModelErrorConfig.documented: controller model "
                    "masses -10 %, inertias -13 %, pelvis/torso CoM 1 cm forward; simulated "
                    "joints with 2 N m s/rad + 1 N m unmodelled friction). Reports the predicted "
                    "vs measured CoP where a foot carries > 20 % of the weight (the paper: about "
                    "2 cm) and whether the balance holds. Writes summary.json and "
                    "model_error_cop.png.",
        epilog=EXIT_CODES, formatter_class=HelpFormatter)
    p.add_argument("--output-dir", default="hid_drake_output/model_error", metavar="DIR")
    p.add_argument("--short", action="store_true", help="2.1 s runs, push at 0.5 s (the tests)")
    p.add_argument("--push-force", type=nonnegative, default=100.0, metavar="N",
                   help="push magnitude in N")
    p.add_argument("--push-direction", type=finite, default=0.0, metavar="DEG",
                   help="direction of the push: 0 forward, 90 left")
    add_push_body_option(p)
    p.add_argument("--controller", choices=["hid", "baseline"], default="hid",
                   help="hid: the Table II hierarchy; baseline: Righetti & Schaal 2012 [8]")
    add_ideal_loop_option(p)
    add_robot_options(p)
    p.set_defaults(run=run, scenario_of=scenario_of,
                   run_variant=lambda args: with_robot(args, args.controller))


def _push(args):
    from hid_drake.experiments.model_error import default_push
    push = default_push(args.short)
    push.force, push.direction_deg = args.push_force, args.push_direction
    return push


def _controller(args):
    from hid_drake.diagrams.scenario import ControllerScenario
    return ControllerScenario(name=args.controller)


def _overrides(args) -> list:
    """--robot, --package, --push-body and --set (`scenario_overrides`), for both runs."""
    return scenario_overrides(args, push_body_flag(args))


def scenario_of(args):
    """The run with the model error (the run folder's manifest records it; the run with
    the perfect model differs in model_error)."""
    from hid_drake.experiments.model_error import model_error_scenarios
    return experiment_scenario(lambda: model_error_scenarios(
        pushes=[_push(args)], short=args.short, controller=_controller(args),
        ideal_loop=args.ideal_loop)["model_error"], args, _overrides(args))


def run(args) -> int:
    from hid_drake.experiments.model_error import run_model_error, write_outputs
    output_dir = Path(args.output_dir)
    if output_dir.exists() and not output_dir.is_dir():
        raise UserError(f"--output-dir {output_dir} exists and is not a folder")
    scenario_of(args)   # (a bad flag or field: one line, before anything runs)
    progress = Progress(sys.stderr)
    result = run_model_error(pushes=[_push(args)], short=args.short, controller=_controller(args),
                             ideal_loop=args.ideal_loop, progress=progress,
                             overrides=override_pairs(_overrides(args)))
    progress.done()
    write_outputs(result, output_dir)
    print(f"{'model':<14}{'survived':>9}{'max CoM dev [mm]':>18}{'loaded CoP err mean/p95/max [mm]':>34}")
    for label, entry in result.summary["runs"].items():
        e = entry["loaded_cop_prediction_error"]
        errors = "/".join("-" if e[k] is None else f"{1e3 * e[k]:.1f}" for k in ("mean_m", "p95_m", "max_m"))
        print(f"{label:<14}{str(entry['survived']):>9}{1e3 * entry['max_com_deviation_m']:>18.1f}{errors:>34}")
    print(f"paper: predicted vs measured CoP about 20 mm; outputs in {output_dir}")
    return EXIT_SURVIVED if result.summary["balance_holds_with_model_error"] else EXIT_FELL
