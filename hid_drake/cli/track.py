"""``hid-drake track``: the CoM tracking experiment of Sect. IV-C (Table III, Fig. 6)."""


from hid_drake.cli.scenario_options import (
    add_ideal_loop_option,
    add_robot_options,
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
    check_hierarchy,
    check_output_dir,
    fmt,
    nonnegative,
    positive,
    run_experiment,
    wait_for_meshcat,
    with_robot,
)


TRACK_DESCRIPTION = """\
The CoM tracking experiment of Sect. IV-C in simulation, with the five
priorities of Table III (table3_tracking): the CoM follows a sine about its
initial position, faded in from rest over --ramp-periods periods, then
--periods periods over which the RMSEs are taken. Motions (the paper's):
  forward_vertical  0.3 Hz, 0.02 m forward + 0.03 m vertical (paper RMSE 0.0058 m)
  vertical          0.25 Hz, 0.06 m vertical (paper RMSE 0.0094 m)
The robot starts crouched (forward_vertical 0.05 m, vertical 0.08 m lower CoM
than the standing pose) so that the crest does not need a stretched knee.
The full chain of the paper's robot runs (hydraulic actuators behind the Eq. 15
torque loop, realistic sensors, the leg-kinematics estimator) unless --ideal-loop
(the controller alone: ideal torques, the true state, ideal sensors).
Writes fig6.png (desired vs actual position and velocity), summary.json
(com_rmse_m, com_velocity_rmse_mps, controller_tick_ms, survived, ...) and
log.npz into --output-dir, and prints our numbers next to the paper's.
"""


def register(sub) -> None:
    p = sub.add_parser("track", help="CoM tracking experiment (Sect. IV-C, Table III, Fig. 6)",
                       description=TRACK_DESCRIPTION, epilog=EXIT_CODES,
                       formatter_class=HelpFormatter)
    p.add_argument("--motion", choices=["forward_vertical", "vertical"], default="vertical",
                   help="which of the paper's sines")
    p.add_argument("--periods", type=positive, default=2.0, metavar="K",
                   help="periods of the sine after the fade-in (the RMSE window)")
    p.add_argument("--ramp-periods", type=nonnegative, default=1.0, metavar="K",
                   help="periods over which the sine is faded in from rest")
    p.add_argument("--duration", type=positive, metavar="S",
                   help="simulated time in s (overrides --periods)")
    p.add_argument("--crouch", type=nonnegative, metavar="M",
                   help="start with the CoM this much below the standing pose (default: the "
                        "motion's, 0.05 or 0.08 m)")
    p.add_argument("--formulation", choices=["full", "decomposed"], default="decomposed",
                   help="full: y = [qdd, lambda, tau]; decomposed: tau eliminated by Eq. 14")
    p.add_argument("--hierarchy", metavar="NAME|YAML", default="table3_tracking",
                   help="a hierarchy preset or YAML file")
    add_ideal_loop_option(p)
    add_robot_options(p)
    add_run_options(p, "hid_drake_output/track", "fig6.png, summary.json and log.npz")
    p.set_defaults(run=run, scenario_of=scenario_of, run_variant=lambda args: with_robot(
        args, args.motion + ("-ideal_loop" if args.ideal_loop else "")))


def _settings(args) -> dict:
    """The tracking motion's settings from the flags (`tracking_scenario`'s keywords)."""
    return {"ideal_loop": args.ideal_loop, "periods": args.periods,
            "ramp_periods": args.ramp_periods, "duration": args.duration}


def _overrides(args) -> list:
    """The scenario fields the flags set (`scenario_overrides`): --formulation,
    --hierarchy, --crouch, and --robot, --package, --set."""
    return scenario_overrides(args, {"controller.formulation": ("--formulation", args.formulation),
                                     "controller.hierarchy": ("--hierarchy", args.hierarchy),
                                     "robot.crouch": ("--crouch", args.crouch)})


def scenario_of(args):
    """The scenario this command runs (the run folder's manifest records it)."""
    from hid_drake.experiments.tracking import tracking_scenario
    return experiment_scenario(lambda: tracking_scenario(
        args.motion, meshcat=not args.no_meshcat, **_settings(args)), args, _overrides(args))


def run(args) -> int:
    from hid_drake.experiments.tracking import TRACKING_MOTIONS, run_tracking, \
        write_tracking_outputs
    check_hierarchy(args.hierarchy, "--hierarchy")
    output_dir = check_output_dir(args.output_dir)
    motion = TRACKING_MOTIONS[args.motion]
    scenario_of(args)   # (a bad flag or field: one line, before anything is built)
    # a ValueError: e.g. no crouched pose, a hierarchy that does not fit
    run, meshcat = run_experiment(args, lambda meshcat, progress: run_tracking(
        args.motion, meshcat=meshcat, progress=progress, realtime_rate=args.realtime_rate,
        overrides=override_pairs(_overrides(args)), **_settings(args)))
    paths = write_tracking_outputs(run, output_dir)
    s = run.summary
    tick, cpu = s["controller_tick_ms"], s["controller_tick_cpu_ms"]
    print(f"CoM tracking, {args.motion}: {motion.frequency_hz} Hz, amplitude {motion.amplitude} m; "
          f"RMSE window {s['evaluation_window_s'][0]:.2f}-{s['evaluation_window_s'][1]:.2f} s")
    print(f"{'':34s}{'ours':>12s}{'paper':>12s}")
    print(f"{'CoM position RMSE, vertical [mm]':34s}{fmt(s['com_vertical_rmse_m'], 1e3, 2):>12s}"
          f"{motion.paper_rmse_m * 1e3:>12.2f}")
    print(f"{'CoM position RMSE, 3-D [mm]':34s}{fmt(s['com_rmse_m'], 1e3, 2):>12s}{'':>12s}")
    print(f"{'CoM velocity RMSE, 3-D [mm/s]':34s}"
          f"{fmt(s['com_velocity_rmse_mps'], 1e3, 2):>12s}{'':>12s}")
    print(f"{'controller tick, mean [ms]':34s}{fmt(tick['mean'], digits=3):>12s}{0.9:>12.3f}")
    print(f"{'controller tick, sd [ms]':34s}{fmt(tick['sd'], digits=3):>12s}{0.045:>12.3f}")
    print(f"{'controller tick CPU, mean [ms]':34s}{fmt(cpu['mean'], digits=3):>12s}{'':>12s}")
    print(f"{'survived':34s}{str(s['survived']):>12s}{'True':>12s}")
    print("wrote: " + ", ".join(str(p) for p in paths))
    wait_for_meshcat(meshcat)
    if s["stopped"] and s["stopped"]["reason"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SURVIVED if s["survived"] else EXIT_FELL
