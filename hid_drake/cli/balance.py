"""``hid-drake balance``: the balance experiment of Sect. IV-B in simulation."""

import json
import logging
import sys

from hid_drake.cli.common import (
    EXIT_FELL,
    EXIT_INTERRUPTED,
    EXIT_SURVIVED,
    DropDrakeInfo,
    Progress,
    UserError,
    check_output_dir,
    check_robot,
    wait_for_meshcat,
)
from hid_drake.cli.lcm_options import print_lcm_line
from hid_drake.cli.scenario_options import add_balance_parser, scenario_from_args


def register(sub) -> None:
    add_balance_parser(sub).set_defaults(run=run)


def run(args) -> int:
    return run_balance(args)


def run_balance(args, through_lcm: bool = False) -> int:
    """The balance experiment of ``args``, in-process or (``through_lcm``) behind LCM."""
    from hid_drake.diagrams.simulation import build_simulation
    from hid_drake.experiments import balance

    scenario = scenario_from_args(args)
    description = check_robot(scenario, args)
    output_dir = check_output_dir(args.output_dir)

    drake_logger = logging.getLogger("drake")
    quiet_drake = DropDrakeInfo()
    drake_logger.addFilter(quiet_drake)
    try:
        meshcat = None
        if scenario.experiment.meshcat:
            from pydrake.geometry import Meshcat, MeshcatParams
            params = MeshcatParams()
            params.host = "localhost"
            meshcat = Meshcat(params)
        if not args.quiet:   # the diagram takes seconds to build: say so at once
            print("building the simulation (robot, controller, sensors) ...", file=sys.stderr,
                  flush=True)
        try:
            if through_lcm:
                from hid_drake.experiments.lcm_loopback import build_lcm_loopback_simulation
                sim, loopback, monitor = build_lcm_loopback_simulation(scenario, meshcat=meshcat,
                                                                       lcm_url=args.lcm_url)
            else:
                sim = build_simulation(scenario, meshcat=meshcat)
        except ValueError as e:  # the robot does not fit the hierarchy or the actuation
            raise UserError(f"{scenario.robot.name} with hierarchy "
                            f"{scenario.controller.hierarchy_name}, actuation "
                            f"{scenario.actuation.kind}: {e}") from None
        if meshcat is not None:
            print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr, flush=True)
        if description.unshown_visual_meshes:
            shown = ", ".join(description.unshown_visual_meshes[:2])
            print(f"note: Meshcat cannot show {len(description.unshown_visual_meshes)} visual "
                  f"mesh(es) of {description.name} ({shown}...): only .obj, .gltf and .dae are "
                  f"shown; convert them to see them", file=sys.stderr)
        progress = None if args.quiet else Progress(sys.stderr)
        run = balance.run_balance(scenario, meshcat=meshcat, realtime_rate=args.realtime_rate,
                                  progress=progress, sim=sim)
        if progress is not None:
            progress.done()
    finally:
        drake_logger.removeFilter(quiet_drake)
    if through_lcm:
        from hid_drake.experiments.lcm_loopback import lcm_statistics
        run.summary["lcm"] = lcm_statistics(loopback, run.context, monitor)
    if scenario.environment.scene:
        from hid_drake.experiments.scene_balance import (judge_soles_on_the_support, scene_metrics,
                                                         write_scene_outputs)
        judge_soles_on_the_support(run.summary, scene_metrics(run))
        paths = write_scene_outputs(run, output_dir)
    else:
        paths = balance.write_outputs(run, output_dir)
    s = run.summary
    tick = s["controller_tick_ms"]
    print(json.dumps({k: s[k] for k in (
        "survived", "upright", "settled", "failures", "survival_judged", "max_com_deviation_m", "recovery_time_s",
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
        after = "the last push" if scenario.disturbances.pushes else "its start (no push)"
        print(f"note: survival not judged: the record ends {s['time_after_last_push_s']:.2f} s "
              f"after {after} (< 1.5 s); a longer --duration tells whether the robot "
              f"stands", file=sys.stderr)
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
        print_lcm_line(run.summary["lcm"])
    print("wrote: " + ", ".join(str(p) for p in paths))
    wait_for_meshcat(meshcat)   # kept serving after the run (hid_drake.cli.main)
    if s["stopped"] and s["stopped"]["reason"] == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SURVIVED if s["survived"] else EXIT_FELL
