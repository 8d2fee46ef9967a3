"""``hid-drake step``: stepping with the 25-DoF humanoid, full vs decomposed timing (Table I, Fig. 3)."""


from hid_drake.cli.scenario_options import (
    add_ideal_loop_option,
    add_robot_options,
    apply_flag_overrides,
    experiment_scenario,
    override_pairs,
    scenario_overrides,
)
from hid_drake.cli.common import (
    EXIT_CODES,
    EXIT_FELL,
    EXIT_INTERRUPTED,
    EXIT_SURVIVED,
    HelpFormatter,
    add_run_options,
    check_robot,
    check_output_dir,
    finite,
    fmt,
    nonnegative,
    positive_int,
    run_experiment,
    stem,
    wait_for_meshcat,
)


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
torque steps at the contact switches. The full chain (hydraulics, realistic
sensors, the estimator) unless --ideal-loop (ideal torques, the true state).
Writes fig3.png, stepping.png, summary.json,
log.npz and timing.npz into --output-dir.
"""


def register(sub) -> None:
    p = sub.add_parser("step", help="stepping with the 25-DoF humanoid, full vs decomposed "
                                    "timing (Table I, Fig. 3)",
                       description=STEP_DESCRIPTION, epilog=EXIT_CODES,
                       formatter_class=HelpFormatter)
    p.add_argument("--steps", type=positive_int, default=4, metavar="N",
                   help="steps forward, right foot first (first and last are half steps)")
    add_robot_options(p, robot_default="humanoid25",
                      robot_help="a shipped robot or your robot's YAML (two feet; the "
                                 "hierarchy is table1_stepping)")
    p.add_argument("--crouch", type=nonnegative, default=0.0, metavar="M",
                   help="start with the CoM this much below the standing pose (a pose with "
                        "nearly straight knees, as sarcos_lower_body's, needs ~0.03 m: the "
                        "legs stretch when the feet are apart)")
    p.add_argument("--step-length", type=finite, default=0.1, metavar="M",
                   help="half-step length in m (the steps between are twice as long); "
                        "in [-0.3, 0.3]")
    add_ideal_loop_option(p)
    p.add_argument("--no-compare", action="store_true",
                   help="run the decomposed controller alone (no full-formulation twin)")
    add_run_options(p, "hid_drake_output/step", "the figures, summary.json, log.npz and timing.npz")
    p.set_defaults(run=run, scenario_of=scenario_of, run_variant=lambda args: stem(args.robot))


def _settings(args) -> dict:
    """The stepping scenario's settings from the flags (`stepping_scenario`'s keywords;
    the robot is a setting, not an override: the plan alternates its two feet)."""
    from hid_drake.diagrams.scenario import RobotScenario
    return {"ideal_loop": args.ideal_loop, "robot": RobotScenario(name=args.robot, crouch=args.crouch)}


def _overrides(args) -> list:
    return [o for o in scenario_overrides(args) if o[0] != "robot.name"]


def scenario_of(args):
    """The scenario this command runs (the run folder's manifest records it)."""
    from hid_drake.diagrams.scenario import Scenario
    from hid_drake.experiments.stepping import stepping_scenario
    robot = [o for o in scenario_overrides(args)
             if o[0] == "robot.name" or o[0].startswith("robot.packages.")]
    check_robot(apply_flag_overrides(Scenario(), robot), args)   # (the plan needs its feet)
    return experiment_scenario(lambda: stepping_scenario(
        args.steps, args.step_length, meshcat=not args.no_meshcat, **_settings(args)),
        args, _overrides(args))


def run(args) -> int:
    from hid_drake.experiments.stepping import (
        PAPER_WORST_CASE_REDUCTION,
        run_stepping,
        write_stepping_outputs,
    )
    output_dir = check_output_dir(args.output_dir)
    scenario_of(args)   # (a bad flag or field: one line, before anything is built)
    run, meshcat = run_experiment(args, lambda meshcat, progress: run_stepping(
        args.steps, args.step_length, meshcat=meshcat, progress=progress,
        realtime_rate=args.realtime_rate, compare_formulations=not args.no_compare,
        overrides=override_pairs(_overrides(args)), **_settings(args)))
    paths = write_stepping_outputs(run, output_dir)
    s = run.summary
    timing = s["timing"]
    print(f"stepping, {s['robot']}, Table I: {s['steps_completed']}/{s['steps_planned']} steps, "
          f"survived {s['survived']}")
    print(f"  landing error max {fmt(s['max_landing_error_m'], 1e3, 2)} mm, swing tracking RMSE max "
          f"{fmt(s['max_swing_tracking_rmse_m'], 1e3, 2)} mm, stance slip max "
          f"{fmt(s['max_stance_slip_m'], 1e3, 2)} mm")
    print(f"  torque step at the contact switches max {fmt(s['max_torque_step_at_switch_nm'], 1, 2)} "
          f"N m (elsewhere max {fmt(s['max_torque_step_elsewhere_nm'], 1, 2)}, p99 "
          f"{fmt(s['p99_torque_step_nm'], 1, 2)})")
    print(f"{'CPU time per tick [ms]':30s}{'median':>9s}{'p99':>9s}{'max':>9s}"
          f"{'single-support max':>20s}")
    for name in ("full", "decomposed"):
        if name in timing:
            a, single = timing[name]["cpu_ms"]["all"], timing[name]["cpu_ms"].get("single_support", {})
            print(f"{name:30s}{a['median']:>9.3f}{a['p99']:>9.3f}{a['max']:>9.3f}"
                  f"{fmt(single.get('max'), digits=3):>20s}")
    if "reduction" in timing:
        r = timing["reduction"]
        print(f"{'reduction by the decomposition':30s}{100 * r['median_cpu']:>8.0f}%{100 * r['p99_cpu']:>8.0f}%"
              f"{100 * r['worst_case_cpu']:>8.0f}%   (paper, worst case: "
              f"{100 * PAPER_WORST_CASE_REDUCTION:.0f} %)")
        print(f"  torques of the two formulations differ by at most "
              f"{s['max_formulation_torque_difference_nm']:.1e} N m")
    print("wrote: " + ", ".join(str(p) for p in paths))
    wait_for_meshcat(meshcat)
    if s["stopped"] and s["stopped"]["reason"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SURVIVED if s["survived"] and s["steps_completed"] == s["steps_planned"] else EXIT_FELL
