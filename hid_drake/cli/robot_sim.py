"""``hid-drake robot-sim``: the simulated robot of a scenario as a robot on LCM."""

import json
import sys

from hid_drake.cli.common import HelpFormatter, UserError, check_robot
from hid_drake.cli.lcm_options import (
    add_robot_options,
    add_wall_clock_options,
    lcm_url,
    run_realtime,
    scenario_for_lcm_command,
    wall_clock_config,
)


ROBOT_SIM_DESCRIPTION = """\
The simulated robot of the scenario as a robot on LCM (the stand-in for the
real one): publishes its sensors on HID_ROBOT_STATUS at 1 kHz and applies the
valve currents of HID_ROBOT_COMMAND in run mode; in its safe state (damp, off,
no command for 20 ms: the robot's own watchdog, or its own wall-clock deadline
fault) each valve holds its joint where it was (--safe-state zero: zero
current). It obeys one controller instance; another one only after the first
has been silent for 20 ms. Runs for --duration or until Ctrl-C at
--realtime-rate, then prints what it received.
"""



def register(sub) -> None:
    p = sub.add_parser("robot-sim", help="the simulated robot as a robot on LCM",
                       description=ROBOT_SIM_DESCRIPTION, formatter_class=HelpFormatter)
    p.add_argument("--lcm-url", type=lcm_url, required=True, metavar="URL",
                   help="the bus the controller listens on")
    add_robot_options(p, pushes=True)
    p.add_argument("--sensors", choices=["realistic", "ideal"],
                   help="the simulated sensors (default: the scenario's)")
    p.add_argument("--safe-state", choices=["hold", "zero"], default="hold",
                   help="the valves in the safe state: hold the joints, or zero current")
    add_wall_clock_options(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from pydrake.lcm import DrakeLcmParams
    from pydrake.systems.analysis import Simulator

    from hid_drake.diagrams.robot_stand_in import RobotStandInConfig, make_simulated_robot_stand_in
    from hid_drake.systems.lcm_codec import CommandInfo

    scenario = scenario_for_lcm_command(args)
    check_robot(scenario, args)
    config = RobotStandInConfig(lcm_buses={"default": DrakeLcmParams(lcm_url=args.lcm_url)},
                                wall_clock_deadline=wall_clock_config(args))
    if args.safe_state == "zero":
        config.hold_stiffness, config.hold_damping = [0.0], [0.0]
    try:
        robot = make_simulated_robot_stand_in(scenario, config=config)
    except ValueError as e:  # e.g. actuation ideal: no valves to command
        raise UserError(f"robot-sim: {e}") from None
    stand_in = robot.stand_in
    simulator = Simulator(stand_in)
    context = simulator.get_mutable_context()
    robot.set_initial_conditions(context)
    if not args.quiet:
        print(f"robot instance {stand_in.robot_id}: publishing {config.status_channel}, "
              f"listening to {config.command_channel} at {args.lcm_url}", file=sys.stderr,
              flush=True)
    run_realtime(simulator, args.duration, args.realtime_rate, args.quiet, context.get_time)
    info = stand_in.GetOutputPort("command_info").Eval(context)
    report = {name.lower(): float(info[index]) for name, index in
              CommandInfo.__members__.items()}
    report["base"] = base_pose_report(robot.station.plant, context)
    if stand_in.HasOutputPort("deadline_info"):
        from hid_drake.systems.wall_clock_deadline import deadline_statistics
        report["wall_clock"] = deadline_statistics(
            stand_in.GetOutputPort("deadline_info").Eval(context))
    print(json.dumps(report, indent=2))
    return 0


def base_pose_report(plant, root_context) -> dict:
    """Height [m] and tilt [deg] (angle of its z axis from the vertical) of the floating
    base at the end: did the robot stay up?"""
    import numpy as np
    (body,) = plant.GetFloatingBaseBodies()
    pose = plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(root_context),
                                     plant.get_body(body))
    z_axis = pose.rotation().matrix()[:, 2]
    return {"height_m": float(pose.translation()[2]),
            "tilt_deg": float(np.degrees(np.arccos(np.clip(z_axis[2], -1.0, 1.0))))}
