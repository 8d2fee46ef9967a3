"""``hid-drake robot-check ROBOT``: what a robot YAML means, before simulating it.

Loads the robot (a shipped name or a robot YAML), and prints its mass, degrees of
freedom, actuated joints with their effort limits, each sole's frame, polygon and
area, the standing pose (base height, CoM and its margin inside the support
polygon of both soles), and the torques the Table II controller commands to hold
that pose, as a fraction of each joint's effort limit. ``--output-dir`` adds a
top-view figure of the soles, their support polygon and the CoM.

Exit code 0 when the robot can stand as configured, 1 when it cannot (the CoM
outside the support polygon, a standing torque above its limit, no solution),
2 for a configuration error (one line naming the file, line and key).

WARNING lines (exit code unchanged) name what makes a robot that can stand fail
early (`standing_warnings`): a standing torque above 80 % of its effort limit (a
push or a step needs more), a standing joint within 0.05 rad of a position limit
(the weight shift of a step moves the hips and ankles), a sole whose polygon is
narrower than 4 cm in some direction (the centre of pressure has a few cm to move
in once the controller's 5 mm edge margin is off), and for a two-footed robot a
step's weight shift (the CoM above one sole, both soles flat, the base at its
standing orientation) that needs a joint beyond its limits (`weight_shift_warnings`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hid_drake.cli.common import HelpFormatter, UserError


def register(sub) -> None:
    p = sub.add_parser(
        "robot-check", help="show what a robot YAML means (mass, joints, soles, standing torques)",
        description=__doc__.split("\n\n", 1)[1], formatter_class=HelpFormatter)
    p.add_argument("robot", metavar="ROBOT",
                   help="a shipped robot (hid-drake robots) or a robot YAML file")
    p.add_argument("--hierarchy", default="table2_balance",
                   help="the hierarchy whose standing torques are shown (a preset or YAML)")
    p.add_argument("--output-dir", default=None, metavar="DIR",
                   help="also write robot_check_<robot>.png (top view of soles and CoM) there")
    p.set_defaults(run=run)


def _world_polygon(plant, context, frame_name, polygon):
    X_WF = plant.GetFrameByName(frame_name).CalcPoseInWorld(context)
    local = np.column_stack([polygon, np.zeros(len(polygon))])
    return X_WF, (X_WF.rotation().matrix() @ local.T).T + X_WF.translation()


def _margin(hull: np.ndarray, point: np.ndarray) -> float:
    """Signed distance of ``point`` inside the CCW polygon ``hull`` (negative: outside)."""
    from hid_drake.tasks.physics import polygon_halfspaces
    normals, offsets = polygon_halfspaces(hull)
    return float(np.min(offsets - normals @ point))


#: `standing_warnings`' thresholds.
WARN_TORQUE_FRACTION = 0.8
WARN_JOINT_LIMIT_MARGIN_RAD = 0.05
WARN_SOLE_WIDTH_M = 0.04
#: a weight-shift pose's joint counts as beyond a limit when more than this beyond it (the
#: IK solution of a joint the shift does not move, held at its limit, is a few 1e-9 off)
WEIGHT_SHIFT_TOLERANCE_RAD = 1e-3


def sole_width(polygon: np.ndarray) -> float:
    """The narrowest width of the convex polygon (k, 2): the smallest distance between two
    parallel lines that enclose it (attained with one line along an edge)."""
    P = np.asarray(polygon, dtype=float)
    widths = []
    for a, b in zip(P, np.roll(P, -1, axis=0)):
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
        widths.append(float(np.ptp((P - a) @ normal)))
    return min(widths)


def standing_warnings(joints, torque_fraction, positions, lower, upper, soles) -> list[str]:
    """What will make a robot that can stand fail early, one sentence each: standing
    torques above `WARN_TORQUE_FRACTION` of the effort limit (but within it: above is a
    problem), standing joint values within `WARN_JOINT_LIMIT_MARGIN_RAD` of a position
    limit, soles narrower than `WARN_SOLE_WIDTH_M` (`sole_width`). ``joints`` (n) names,
    ``torque_fraction`` (n) |τ|/limit or None, ``positions``/``lower``/``upper`` (n) the
    standing values and limits, ``soles`` [(name, polygon)]."""
    warnings = []
    if torque_fraction is not None:
        high = [f"{j} {100 * f:.0f} %" for j, f in zip(joints, torque_fraction)
                if WARN_TORQUE_FRACTION < f <= 1.0]
        if high:
            warnings.append(f"standing torques above {100 * WARN_TORQUE_FRACTION:.0f} % of the "
                            f"effort limit (a push or a step needs more): {', '.join(high)}")
    near = []
    for j, q, lo, hi in zip(joints, positions, lower, upper):
        if q - lo < WARN_JOINT_LIMIT_MARGIN_RAD:
            near.append(f"{j} {q:+.3f} ({q - lo:.3f} above its lower limit {lo:+.3f})")
        elif hi - q < WARN_JOINT_LIMIT_MARGIN_RAD:
            near.append(f"{j} {q:+.3f} ({hi - q:.3f} below its upper limit {hi:+.3f})")
    if near:
        warnings.append(f"standing joints within {WARN_JOINT_LIMIT_MARGIN_RAD} rad of a position "
                        f"limit (no room to move there): {', '.join(near)}")
    for name, polygon in soles:
        width = sole_width(polygon)
        if width < WARN_SOLE_WIDTH_M:
            warnings.append(f"sole {name} is {width * 1e3:.0f} mm wide at its narrowest (below "
                            f"{WARN_SOLE_WIDTH_M * 1e3:.0f} mm: little room for the centre of "
                            f"pressure in single support or under a push)")
    return warnings


def weight_shift_joints(plant, description, context) -> dict:
    """For each sole of a two-footed robot: the joint values that put the CoM above that
    sole's origin with both soles where they stand and flat and the floating base at its
    standing orientation (a step's weight shift), nearest the standing pose (Drake's
    `InverseKinematics` without joint limits, so that a pose beyond them is seen).
    {contact name: {joint: value} or None (no such pose)}; {} for another number of
    contacts."""
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
    from pydrake.solvers import Solve
    if len(description.contacts) != 2:
        return {}
    world = plant.world_frame()
    q0 = plant.GetPositions(context)
    base = plant.GetBodyByName(description.floating_base_body).body_frame()
    result = {}
    for over in description.contacts:
        ik = InverseKinematics(plant, with_joint_limits=False)
        for c in description.contacts:
            frame = plant.GetFrameByName(c.frame)
            X_WF = frame.CalcPoseInWorld(context)
            ik.AddPositionConstraint(frame, [0, 0, 0], world, X_WF.translation(), X_WF.translation())
            ik.AddOrientationConstraint(frame, RotationMatrix(), world, X_WF.rotation(), 0.0)
        ik.AddOrientationConstraint(base, RotationMatrix(), world,
                                    base.CalcPoseInWorld(context).rotation(), 0.0)
        prog = ik.get_mutable_prog()
        com = prog.NewContinuousVariables(3, "com")
        prog.AddConstraint(ComPositionConstraint(plant, None, world, ik.context()),
                           np.concatenate([ik.q(), com]))
        target = plant.GetFrameByName(over.frame).CalcPoseInWorld(context).translation()[:2]
        prog.AddBoundingBoxConstraint(target, target, com[:2])
        prog.AddQuadraticErrorCost(np.eye(q0.size), q0, ik.q())
        prog.SetInitialGuess(ik.q(), q0)
        solution = Solve(prog)
        if not solution.is_success():
            result[over.name] = None
            continue
        scratch = plant.CreateDefaultContext()
        plant.SetPositions(scratch, solution.GetSolution(ik.q()))
        result[over.name] = {plant.get_joint_actuator(i).joint().name():
                             float(plant.get_joint_actuator(i).joint().GetOnePosition(scratch))
                             for i in plant.GetJointActuatorIndices()}
    return result


def weight_shift_warnings(shifted: dict, lower: dict, upper: dict) -> list[str]:
    """One sentence per sole whose weight shift (`weight_shift_joints`) needs a joint
    more than `WEIGHT_SHIFT_TOLERANCE_RAD` beyond its position limits (``lower``/``upper``:
    joint -> limit) or has no pose."""
    warnings = []
    for sole, joints in shifted.items():
        if joints is None:
            warnings.append(f"no pose puts the CoM above sole {sole} with both soles flat "
                            f"(a step's weight shift): the robot cannot step as it stands")
            continue
        beyond = [f"{j} {q:+.3f} (limits {lower[j]:+.3f}, {upper[j]:+.3f})"
                  for j, q in joints.items()
                  if not lower[j] - WEIGHT_SHIFT_TOLERANCE_RAD <= q <= upper[j] + WEIGHT_SHIFT_TOLERANCE_RAD]
        if beyond:
            warnings.append(f"the CoM above sole {sole} with both soles flat (a step's weight "
                            f"shift) needs joints beyond their limits: {', '.join(beyond)}")
    return warnings


def check_robot(robot: str, hierarchy: str = "table2_balance") -> dict:
    """The facts `run` prints, as a dict (ValueError for a configuration error)."""
    from hid_drake.inverse_dynamics import HierarchicalInverseDynamics, check_hierarchy_against_model
    from hid_drake.hierarchy import load_hierarchy
    from hid_drake.model import WholeBodyModel
    from hid_drake.robot_soles import convex_hull_ccw
    from hid_drake.robots import load_robot_description, make_robot_plant, standing_state
    from hid_drake.tasks import ControlReferences

    description = load_robot_description(robot)
    plant, instance = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    x0 = standing_state(plant, description)
    plant.SetPositionsAndVelocities(context, x0)
    nq = plant.num_positions()
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    joints = [a.joint().name() for a in actuators]
    limits = np.array([a.effort_limit() for a in actuators])
    soles = []
    for contact in description.contacts:
        X_WF, world = _world_polygon(plant, context, contact.frame, np.asarray(contact.support_polygon))
        P = np.asarray(contact.support_polygon)
        area = 0.5 * float(np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]))
        soles.append({"name": contact.name, "frame": contact.frame, "polygon": P.tolist(),
                      "derived": contact.derived,
                      "area_m2": area, "origin_world": X_WF.translation().tolist(),
                      "normal_world": X_WF.rotation().matrix()[:, 2].tolist(),
                      "polygon_world": world})
    hull = convex_hull_ccw(np.vstack([s["polygon_world"][:, :2] for s in soles]))
    com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
    base = plant.GetBodyByName(description.floating_base_body, instance)
    facts = {
        "robot": description.name, "yaml": description.yaml_path, "urdf": description.urdf,
        "mass_kg": float(plant.CalcTotalMass(context, [instance])),
        "num_positions": nq, "num_velocities": plant.num_velocities(),
        "floating_base_body": base.name(),
        "actuated_joints": joints, "effort_limits": limits.tolist(),
        "soles": soles, "support_polygon": hull,
        "base_height_m": float(plant.EvalBodyPoseInWorld(context, base).translation()[2]),
        "com": com.tolist(), "com_margin_m": _margin(hull, com[:2]),
        "forward_heading_deg": description.standing_heading_deg,
        "collision": description.collision,
        "dropped_collision_meshes": list(description.dropped_collision_meshes),
        "urdf_notes": list(description.urdf_notes),
    }
    model = WholeBodyModel(plant, description.contacts)
    base_translation = model.floating_joint.position_start() + 4
    nominal = np.array([description.standing_joint_positions.get(j, 0.0) for j in joints])
    try:
        solve = HierarchicalInverseDynamics(model, description.robot_hierarchy(load_hierarchy(hierarchy)))
        check_hierarchy_against_model(solve.hierarchy, model, x0[base_translation:base_translation + 3])
        references = ControlReferences(
            com_position=com, com_velocity=np.zeros(3), com_acceleration=np.zeros(3),
            joint_positions=nominal, base_rotation=plant.EvalBodyPoseInWorld(context, base).rotation().matrix(),
            base_position=plant.EvalBodyPoseInWorld(context, base).translation())
        solution = solve.solve(x0[:nq], x0[nq:], references)
        facts["standing_solution"] = solution.hqp.status
        facts["standing_torques"] = solution.tau.tolist()
        with np.errstate(divide="ignore", invalid="ignore"):
            facts["standing_torque_fraction"] = (np.abs(solution.tau) / limits).tolist()
    except ValueError as e:
        facts["standing_solution"] = f"no solution: {e}"
    position = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    lower = {j.name(): float(j.position_lower_limits()[0]) for j in position}
    upper = {j.name(): float(j.position_upper_limits()[0]) for j in position}
    facts["warnings"] = standing_warnings(
        joints, facts.get("standing_torque_fraction"), nominal, [lower[j] for j in joints],
        [upper[j] for j in joints], [(c.name, c.support_polygon) for c in description.contacts])
    facts["warnings"] += weight_shift_warnings(weight_shift_joints(plant, description, context),
                                               lower, upper)
    return facts


def _figure(facts: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    for sole in facts["soles"]:
        P = np.vstack([sole["polygon_world"], sole["polygon_world"][:1]])
        ax.plot(P[:, 0], P[:, 1], "-", lw=1.5, label=f"{sole['name']} ({sole['frame']})")
        o = sole["origin_world"]
        ax.plot(o[0], o[1], "+", color="k")
    H = np.vstack([facts["support_polygon"], facts["support_polygon"][:1]])
    ax.plot(H[:, 0], H[:, 1], "--", color="0.5", lw=1, label="support polygon")
    com = facts["com"]
    ax.plot(com[0], com[1], "o", color="C3",
            label=f"CoM (margin {facts['com_margin_m'] * 1e3:.0f} mm)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, left)")
    ax.set_title(f"{facts['robot']}: soles in the standing pose (top view)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def run(args) -> int:
    from hid_drake.cli.common import check_hierarchy
    from hid_drake.robots import SOLE_POINT_RADIUS
    check_hierarchy(args.hierarchy, "--hierarchy")
    try:
        facts = check_robot(args.robot, args.hierarchy)
    except (ValueError, FileNotFoundError) as e:
        raise UserError(str(e).splitlines()[0]) from None
    print(f"robot {facts['robot']}: {facts['yaml'] or '(shipped)'}")
    print(f"  URDF {facts['urdf']}")
    print(f"  mass {facts['mass_kg']:.2f} kg, nq {facts['num_positions']}, nv {facts['num_velocities']}, "
          f"floating base '{facts['floating_base_body']}'")
    print(f"  {len(facts['actuated_joints'])} actuated joints (effort limit N m):")
    for joint, limit in zip(facts["actuated_joints"], facts["effort_limits"]):
        print(f"    {joint:28s} {limit:8.1f}")
    for note in facts["urdf_notes"]:
        print(f"  URDF cleaned: {note}")
    dropped = facts["dropped_collision_meshes"]
    if facts["collision"] == "sole_points":
        print(f"  collision: sole_points (the URDF's collision geometry replaced by "
              f"{SOLE_POINT_RADIUS * 1e3:.0f} mm spheres on the sole corners)")
    elif dropped:
        print(f"  collision: urdf, {len(dropped)} collision mesh(es) Drake cannot use for point "
              f"contact dropped (first: {dropped[0]})")
    for sole in facts["soles"]:
        corners = ", ".join(f"({x:+.3f}, {y:+.3f})" for x, y in sole["polygon"])
        o = sole["origin_world"]
        print(f"  sole {sole['name']} on frame '{sole['frame']}': area {sole['area_m2'] * 1e4:.0f} cm^2, "
              f"origin ({o[0]:+.3f}, {o[1]:+.3f}, {o[2]:+.4f}) m, polygon {corners}")
        print(f"    ({sole['derived']})")
    com = facts["com"]
    ok = True
    print(f"  standing: base height {facts['base_height_m']:.3f} m, CoM ({com[0]:+.3f}, {com[1]:+.3f}, "
          f"{com[2]:.3f}) m, {facts['com_margin_m'] * 1e3:.0f} mm inside the support polygon; "
          f"forward (push direction 0) at {round(facts['forward_heading_deg']) + 0:.0f} deg from world +x")
    if facts["com_margin_m"] <= 0:
        print("  PROBLEM: the standing CoM is outside the support polygon of the soles")
        ok = False
    if "standing_torques" in facts:
        fraction = np.asarray(facts["standing_torque_fraction"])
        worst = int(np.nanargmax(fraction))
        print(f"  standing torques ({args.hierarchy}): largest {100 * fraction[worst]:.0f} % of the "
              f"effort limit ({facts['actuated_joints'][worst]}); status {facts['standing_solution']}")
        over = [j for j, f in zip(facts["actuated_joints"], fraction) if not f <= 1.0]
        if over or facts["standing_solution"] != "success":
            print(f"  PROBLEM: cannot hold the standing pose within the limits: {over or facts['standing_solution']}")
            ok = False
    else:
        print(f"  PROBLEM: {facts['standing_solution']}")
        ok = False
    for warning in facts["warnings"]:
        print(f"  WARNING: {warning}")
    if args.output_dir:
        path = _figure(facts, Path(args.output_dir) / f"robot_check_{facts['robot']}.png")
        print(f"wrote {path}")
    return 0 if ok else 1
