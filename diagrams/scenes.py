"""What the robot stands on in the balance experiments (Sect. IV-B): the scenes.

The bodies are SDFormat models in ``models/scenes/`` (geometry, inertia, joints,
PD gains, contact parameters); this module places them, drives the moving ones
and gives the robot its standing pose on them.

- ``flat`` (or ""): the ground only.
- ``block``: the first contact (the left foot of the shipped robots) stands on
  ``block.sdf`` (`BLOCK_HEIGHT` high, welded under that sole), the other on the
  ground: non-coplanar feet. The standing pose is solved by inverse kinematics
  (`solve_standing_pose`); the controller's contacts, sole frames and support
  polygons stay the feet's.
- ``rolling_platform``: the feet stand on ``rolling_platform.sdf``, which
  translates (x, y) and rotates (yaw) under the robot with fast changes of
  direction (`PLATFORM`).
- ``balance_board_lateral`` / ``balance_board_sagittal``: the feet stand on
  ``balance_board.sdf``, whose slope is driven through +-9.5 deg (Fig. 5) about
  the world x axis (the robot's forward axis: motion in the lateral plane) or,
  welded turned by 90 deg, about the y axis (sagittal plane) (`BOARD`).

Prescribed motion (the choice and why): the platform and the board are bodies of
the simulated plant on prismatic / revolute joints, each joint driven by Drake's
implicit PD controller of its ``JointActuator`` (``drake:controller_gains`` in the
SDF), whose set point is the plant's desired-state input of the scene's model
instance, fed by a ``TrajectorySource`` of a shape-preserving cubic through the
scene's knots (so the desired velocity is the spline's exact derivative). The
discrete SAP plant integrates these PD forces implicitly, so very stiff gains are
stable and the body follows its set point within ~0.1 mm / ~1e-4 rad under the
robot's load, while the forces between the feet and the body remain those of the
contact simulation. The controller is not told that anything moves: as on the
real robot, it assumes stationary feet (Eq. 2) and the CoM reference stays fixed
in the world.

The scene surfaces have the ground's contact parameters and friction 1.0 (the
scenario's ``friction`` sets the ground's only). Moving supports are raised
(`MovingScene.support_height`) so that they never touch the ground; the robot's
standing pose is raised with them, and rotations pivot about an axis in the top
face through the feet's midpoint.

Used by ``diagrams/station.py`` (`add_simulated_robot`): `add_scene` (ONE call
before ``Finalize``) and `SceneHandle.connect` (after it: the set-point source,
and the plant port exported as the station's ``true_scene_state`` output for a
moving scene); and by ``diagrams/simulation.py`` (`build_simulation`):
`scene_robot_description` (the standing pose on the scene, and the crouch).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

__all__ = ["SCENES", "MOVING_SCENES", "BLOCK_HEIGHT", "PLATFORM", "BOARD", "MovingScene",
           "SceneHandle", "scene_file", "add_scene", "scene_robot_description", "scene_motion",
           "moving_intervals", "motion_trajectory", "solve_standing_pose"]

SCENES = ("flat", "block", "rolling_platform", "balance_board_lateral", "balance_board_sagittal")
MOVING_SCENES = ("rolling_platform", "balance_board_lateral", "balance_board_sagittal")

#: The height of ``models/scenes/block.sdf`` [m] (its top face is at this height).
BLOCK_HEIGHT = 0.05


@dataclass(frozen=True)
class MovingScene:
    """A support body of a model in ``models/scenes/`` on joints, driven through
    ``knots`` at ``times``.

    sdf: the file in models/scenes/; joints: its joint names, in the order of the
        knots' columns (and of the model instance's actuators);
    support_body: the link the feet stand on (link frame at its top-face centre);
    support_height: the weld height of the model's "origin" link [m] (its joint
        axes pass through (0, 0, support_height)); yaw_deg: the weld's yaw;
    times [s] (increasing, from 0) and knots (k, len(joints)) joint positions
        [m or rad]; the last two knots are equal so the set point holds after them.
    """
    sdf: str
    joints: tuple
    support_body: str
    support_height: float
    yaw_deg: float
    times: tuple
    knots: tuple


_DEG = np.pi / 180.0
#: The rolling platform: x reversals (+-3 cm), then y reversals (+-3 cm), then yaw
#: reversals (+-8 deg), then all three at once; each change of direction takes 0.4 s.
PLATFORM = MovingScene(
    sdf="rolling_platform.sdf", joints=("platform_x", "platform_y", "platform_yaw"),
    support_body="platform", support_height=0.1, yaw_deg=0.0,
    times=(0.0, 0.5, 0.9, 1.3, 1.7, 2.1, 2.5, 2.9, 3.3, 3.7, 4.1, 4.5, 4.9, 5.3, 5.7, 6.1, 6.5,
           7.0),
    knots=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
           (0.03, 0.0, 0.0), (-0.03, 0.0, 0.0), (0.0, 0.0, 0.0),
           (0.0, 0.03, 0.0), (0.0, -0.03, 0.0), (0.0, 0.0, 0.0),
           (0.0, 0.0, 8 * _DEG), (0.0, 0.0, -8 * _DEG), (0.0, 0.0, 0.0),
           (0.02, 0.02, 5 * _DEG), (-0.02, -0.02, -5 * _DEG), (0.02, -0.02, 5 * _DEG),
           (-0.02, 0.02, -5 * _DEG), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))

#: The balance board (Fig. 5): hold, tilt up to +9.5 deg, hold, down to -9.5 deg, hold,
#: back to level.
BOARD_TIMES = (0.0, 0.5, 2.0, 3.0, 5.0, 6.0, 7.5, 8.0)
BOARD_ANGLES_DEG = (0.0, 0.0, 9.5, 9.5, -9.5, -9.5, 0.0, 0.0)


def _board(yaw_deg: float) -> MovingScene:
    return MovingScene(sdf="balance_board.sdf", joints=("board_tilt",), support_body="board",
                       support_height=0.15, yaw_deg=yaw_deg, times=BOARD_TIMES,
                       knots=tuple((a * _DEG,) for a in BOARD_ANGLES_DEG))


#: lateral: the board's axis along the world x axis; sagittal: turned 90 deg (world y).
BOARD = {"balance_board_lateral": _board(0.0), "balance_board_sagittal": _board(90.0)}


def scene_motion(name: str) -> MovingScene | None:
    """The `MovingScene` of a moving scene, None for the others."""
    _check_name(name)
    if name == "rolling_platform":
        return PLATFORM
    return BOARD.get(name)


def _check_name(name: str) -> None:
    if name not in ("",) + SCENES:
        raise ValueError(f"unknown scene {name!r}; scenes: {', '.join(SCENES)}")


def scene_file(sdf: str):
    """The path of a scene model in the shipped models/scenes/."""
    from hid_drake.resources import models_dir
    return models_dir() / "scenes" / sdf


def moving_intervals(name: str) -> list[tuple[float, float]]:
    """The (start, end) times [s] in which a moving scene's set point changes (the
    shaded intervals of Fig. 5); [] for static scenes."""
    motion = scene_motion(name)
    if motion is None:
        return []
    knots = np.asarray(motion.knots)
    intervals = []
    for k in range(len(motion.times) - 1):
        if np.any(knots[k + 1] != knots[k]):
            start, end = motion.times[k], motion.times[k + 1]
            if intervals and abs(intervals[-1][1] - start) < 1e-12:
                intervals[-1] = (intervals[-1][0], end)
            else:
                intervals.append((start, end))
    return intervals


def motion_trajectory(motion: MovingScene) -> PiecewisePolynomial:
    """The set-point trajectory: a shape-preserving cubic through the knots (C1, zero
    velocity at every reversal and at the ends)."""
    knots = np.asarray(motion.knots, dtype=float).T  # (joints, k)
    return PiecewisePolynomial.CubicShapePreserving(list(motion.times), knots,
                                                    zero_end_point_derivatives=True)


@dataclass
class SceneHandle:
    """What `add_scene` built: the scene's model instance and what `connect` needs
    after ``Finalize``."""
    name: str
    model_instance: object = None
    motion: MovingScene | None = None

    def connect(self, builder, plant) -> dict:
        """After ``plant.Finalize()``: the set-point source of a moving scene,
        connected to the plant's desired-state input of the scene's model
        instance (its actuators are in the order of ``motion.joints``, checked).
        Returns the station ports it adds: {"true_scene_state": the scene's [q; v]
        (ground truth, never for the controller)} for a moving scene, {} otherwise."""
        if self.motion is None:
            return {}
        names = [plant.get_joint_actuator(i).joint().name()
                 for i in plant.GetJointActuatorIndices(self.model_instance)]
        if tuple(names) != tuple(self.motion.joints):
            raise ValueError(f"scene {self.name}: actuators {names}, expected "
                             f"{list(self.motion.joints)}")
        source = builder.AddSystem(TrajectorySource(motion_trajectory(self.motion),
                                                    output_derivative_order=1))
        source.set_name(f"{self.name}_set_point")
        builder.Connect(source.get_output_port(),
                        plant.get_desired_state_input_port(self.model_instance))
        return {"true_scene_state": plant.get_state_output_port(self.model_instance)}


def _parse(plant, sdf: str):
    from pydrake.multibody.parsing import Parser
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    (instance,) = parser.AddModels(str(scene_file(sdf)))
    return instance


def add_scene(plant, name: str, description=None) -> SceneHandle:
    """Add the scene's model (models/scenes/*.sdf) to ``plant`` and weld it in place
    (before ``Finalize``; the plant should have a SceneGraph for the geometry to
    take part in contact). ``description`` (the robot: the block goes under its
    first contact's standing sole) is needed by "block" only."""
    _check_name(name)
    if name in ("", "flat"):
        return SceneHandle(name or "flat")
    world = plant.world_frame()
    if name == "block":
        if description is None:
            raise ValueError("add_scene('block') needs the robot description")
        x, y = _standing_sole_positions(description)[0][:2]
        instance = _parse(plant, "block.sdf")
        plant.WeldFrames(world, plant.GetFrameByName("block", instance),
                         RigidTransform([x, y, BLOCK_HEIGHT]))
        return SceneHandle(name, instance)
    motion = scene_motion(name)
    instance = _parse(plant, motion.sdf)
    plant.WeldFrames(world, plant.GetFrameByName("origin", instance),
                     RigidTransform(RollPitchYaw(0.0, 0.0, motion.yaw_deg * _DEG),
                                    [0.0, 0.0, motion.support_height]))
    return SceneHandle(name, instance, motion)


def support_poses(name: str, scene_states) -> list[RigidTransform]:
    """X_WS of the support body's top-face frame S at each scene state (rows [q; v] of
    the scene's model instance, as on ``true_scene_state``), from a plant holding the
    scene alone; for static scenes the identity (the feet stand on world-fixed
    surfaces)."""
    from pydrake.multibody.plant import MultibodyPlant
    states = np.atleast_2d(np.asarray(scene_states, dtype=float))
    motion = scene_motion(name)
    if motion is None:
        return [RigidTransform() for _ in states]
    plant = MultibodyPlant(0.0)
    add_scene(plant, name)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    body = plant.GetBodyByName(motion.support_body)
    poses = []
    for x in states:
        plant.SetPositionsAndVelocities(context, x)
        poses.append(body.EvalPoseInWorld(context))
    return poses


# ------------------------------------------------------------ standing on the scene

def _standing_sole_positions(description) -> np.ndarray:
    """(c, 3) sole origins in the robot's standing pose on flat ground."""
    from hid_drake.robots import make_robot_plant, standing_positions
    plant, _ = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, standing_positions(plant, description))
    return np.array([plant.GetFrameByName(c.frame).CalcPoseInWorld(context).translation()
                     for c in description.contacts])


def scene_robot_description(description, name: str, crouch: float = 0.0):
    """The robot description with its standing pose on the scene: raised by the
    support height (moving scenes), or solved with the first foot on the block
    (`solve_standing_pose`); unchanged on flat ground. ``crouch`` [m] > 0 lowers
    the standing CoM by that much (soles in place; `solve_standing_pose`)."""
    _check_name(name)
    if not (np.isfinite(crouch) and crouch >= 0):
        raise ValueError(f"crouch must be a number >= 0 (m), got {crouch}")
    raise_first = BLOCK_HEIGHT if name == "block" else 0.0
    if raise_first or crouch:
        description = solve_standing_pose(description, raise_first, crouch)
    motion = scene_motion(name)
    if motion is None:
        return description
    base = np.asarray(description.standing_base_position, dtype=float)
    return dataclasses.replace(description,
                               standing_base_position=base + [0.0, 0.0, motion.support_height])


def solve_standing_pose(description, first_sole_raise: float = 0.0, crouch: float = 0.0):
    """The description with a new standing pose, solved by Drake's InverseKinematics
    nearest (in joint space) to the flat standing pose: the first contact's sole raised
    by ``first_sole_raise`` [m] (one foot on the block), the other soles where they
    stand on flat ground, every sole flat with its standing yaw, the base orientation
    as in the standing pose, and the CoM horizontally where it is in the flat standing
    pose and ``crouch`` [m] lower. Raises ValueError if no such pose exists."""
    from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
    from pydrake.solvers import Solve
    from hid_drake.robots import make_robot_plant, standing_positions

    for what, value in (("first_sole_raise", first_sole_raise), ("crouch", crouch)):
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{what} must be a number >= 0 (m), got {value}")
    plant, instance = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    q0 = standing_positions(plant, description)
    plant.SetPositions(context, q0)
    com0 = plant.CalcCenterOfMassPositionInWorld(context, [instance])
    ik = InverseKinematics(plant, with_joint_limits=True)
    q = ik.q()
    world = plant.world_frame()
    for i, c in enumerate(description.contacts):
        frame = plant.GetFrameByName(c.frame, instance)
        X_WS = frame.CalcPoseInWorld(context)
        target = X_WS.translation() + ([0.0, 0.0, first_sole_raise] if i == 0 else 0.0)
        ik.AddPositionConstraint(frame, np.zeros(3), world, target, target)
        ik.AddOrientationConstraint(world, X_WS.rotation(), frame, RotationMatrix(), 1e-5)
    base = plant.GetBodyByName(description.floating_base_body, instance)
    ik.AddOrientationConstraint(world, base.EvalPoseInWorld(context).rotation(),
                                base.body_frame(), RotationMatrix(), 1e-5)
    prog = ik.get_mutable_prog()
    com_context = plant.CreateDefaultContext()
    com = prog.NewContinuousVariables(3, "com")
    # the plant holds the robot alone, so "every model instance" is the robot
    prog.AddConstraint(ComPositionConstraint(plant, None, world, com_context),
                       np.concatenate([q, com]))
    prog.AddBoundingBoxConstraint(com0[:2], com0[:2], com[:2])
    if crouch:
        prog.AddBoundingBoxConstraint(com0[2] - crouch, com0[2] - crouch, com[2])
    prog.AddQuadraticErrorCost(np.eye(len(q0)), q0, q)
    prog.SetInitialGuess(q, q0)
    prog.SetInitialGuess(com, com0)
    result = Solve(prog)
    if not result.is_success():
        raise ValueError(f"no standing pose of {description.name} with the first sole raised "
                         f"{first_sole_raise} m and the CoM {crouch} m lower "
                         f"({result.get_solution_result()})")
    targets = []
    for i, c in enumerate(description.contacts):
        X_WS = plant.GetFrameByName(c.frame, instance).CalcPoseInWorld(context)
        targets.append((plant.GetFrameByName(c.frame, instance),
                        X_WS.translation() + ([0.0, 0.0, first_sole_raise] if i == 0 else 0.0),
                        X_WS.rotation().matrix()))
    com_target = np.r_[com0[:2], com0[2] - crouch] if crouch else com0[:2]
    q_new = _polish_pose(plant, context, instance, result.GetSolution(q), targets, base,
                         base.EvalPoseInWorld(context).rotation().matrix(), com_target)
    plant.SetPositions(context, q_new)
    joints = dict(description.standing_joint_positions)
    for index in plant.GetJointActuatorIndices(instance):
        joint = plant.get_joint_actuator(index).joint()
        joints[joint.name()] = float(q_new[joint.position_start()])
    base_position = base.EvalPoseInWorld(context).translation().copy()
    return dataclasses.replace(description, standing_joint_positions=joints,
                               standing_base_position=base_position)


def _polish_pose(plant, context, instance, q, sole_targets, base, base_rotation, com_target,
                 iterations: int = 20, tolerance: float = 1e-12) -> np.ndarray:
    """Gauss-Newton on the pose equalities from the IK solution (whose solver stops at
    ~1e-6): sole positions and orientations, base orientation, CoM (x, y[, z]).
    Minimum-norm steps in v with Drake's Jacobians; q advanced with
    MapVelocityToQDot, the base quaternion renormalized. Converges to ~1e-12 m
    in a few steps, so the soles sit exactly on their surfaces at t = 0."""
    from pydrake.multibody.tree import JacobianWrtVariable
    from hid_drake.tasks.motion import rotation_error
    world = plant.world_frame()
    q = np.array(q, dtype=float)
    quaternion = slice(base.floating_positions_start(), base.floating_positions_start() + 4)
    for _ in range(iterations):
        plant.SetPositions(context, q)
        rows, residual = [], []
        for frame, p_target, R_target in sole_targets:
            X = frame.CalcPoseInWorld(context)
            J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                                  np.zeros(3), world, world)
            rows += [J[:3], J[3:]]
            residual += [rotation_error(R_target, X.rotation().matrix()),
                         p_target - X.translation()]
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, base.body_frame(),
                                              np.zeros(3), world, world)
        rows.append(J[:3])
        residual.append(rotation_error(base_rotation, base.EvalPoseInWorld(context).rotation().matrix()))
        J_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, [instance], JacobianWrtVariable.kV, world, world)
        k = len(com_target)
        rows.append(J_com[:k])
        residual.append(com_target - plant.CalcCenterOfMassPositionInWorld(context, [instance])[:k])
        A, r = np.vstack(rows), np.concatenate(residual)
        if np.max(np.abs(r)) < tolerance:
            break
        dv = np.linalg.lstsq(A, r, rcond=None)[0]
        q = q + plant.MapVelocityToQDot(context, dv)
        q[quaternion] /= np.linalg.norm(q[quaternion])
    return q
