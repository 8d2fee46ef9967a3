"""What the robot stands on in the balance experiments (Sect. IV-B): the scenes.

- ``flat`` (or ""): the ground only.
- ``block``: the first contact (the left foot of the shipped robots) stands on a
  box `BLOCK.height` high, the other on the ground: non-coplanar feet. The
  standing pose is solved by inverse kinematics (`solve_standing_pose`);
  the controller's contacts, sole frames and support polygons stay the feet's.
- ``rolling_platform``: the feet stand on a platform that translates (x, y) and
  rotates (yaw) under the robot with fast changes of direction (`PLATFORM`).
- ``balance_board_lateral`` / ``balance_board_sagittal``: the feet stand on a board
  whose slope is driven through +-9.5 deg (Fig. 5) about the world x axis
  (the robot's forward axis: motion in the lateral plane) or the y axis (sagittal
  plane) (`BOARD`).

Prescribed motion (the choice and why): the platform and the board are bodies of
the simulated plant on prismatic / revolute joints, each joint driven by Drake's
implicit PD controller of its ``JointActuator`` (``set_controller_gains``), whose
set point is the plant's desired-state input of the scene's model instance, fed by a
``TrajectorySource`` of a shape-preserving cubic through the scene's knots (so the
desired velocity is the spline's exact derivative). The discrete SAP plant
integrates these PD forces implicitly, so very stiff gains are stable and the body
follows its trajectory within ~0.1 mm / ~1e-4 rad under the robot's load, while the
contact forces between feet and body remain those of the simulation (a kinematic
"mobilizer velocity" approach would have to bypass the contact solver). The
controller is not told that anything moves: as on the real robot, it assumes
stationary feet (Eq. 2) and the CoM reference stays fixed in the world.

The scene geometry has the ground's contact parameters (`GROUND_CONTACT_PARAMETERS`)
and the scenario's friction. Moving supports are raised (`support_height`) so
that they never touch the ground; the robot's standing pose is raised with them.

Used by ``diagrams/simulation.py``: `scene_robot_description` (the standing pose
on the scene), `add_scene` (ONE call before ``Finalize``) and
`SceneHandle.connect` (after it: the motion source, and the ``true_scene_state``
port of a moving scene).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import (
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

__all__ = ["SCENES", "MOVING_SCENES", "BLOCK", "PLATFORM", "BOARD", "BlockScene", "MovingScene",
           "SceneHandle", "add_scene", "scene_robot_description", "scene_motion",
           "moving_intervals", "support_pose_in_world", "solve_standing_pose"]

SCENES = ("flat", "block", "rolling_platform", "balance_board_lateral", "balance_board_sagittal")
MOVING_SCENES = ("rolling_platform", "balance_board_lateral", "balance_board_sagittal")

SCENE_MODEL_INSTANCE = "scene"
SCENE_COLOR = np.array([0.55, 0.45, 0.35, 1.0])


@dataclass(frozen=True)
class BlockScene:
    """A box under the first contact's standing sole position: ``height`` [m], footprint
    ``size_xy`` [m] centred on that sole (large enough for the sole, clear of the other
    foot)."""
    height: float = 0.05
    size_xy: tuple = (0.34, 0.12)


@dataclass(frozen=True)
class MovingScene:
    """A support body on joints, driven through ``knots`` at ``times``.

    joints: (name, kind, axis) with kind "prismatic" or "revolute", chained from
        the world in this order (the last one carries the support body); axes in
        the world frame at zero position, all through (0, 0, support_height).
    knots: (k, len(joints)) joint positions [m or rad] at ``times`` [s] (increasing,
        first at 0; the last two knots equal, so the trajectory holds after them).
    size: the support box [m]; its top face is at support_height, centred on the
        joint origin (the robot's feet midpoint), so rotations pivot in the sole plane.
    mass: the support body's mass [kg]; kp, kd: PD gains of every joint
        (N/m, N s/m or N m/rad, N m s/rad).
    """
    joints: tuple
    times: tuple
    knots: tuple
    size: tuple
    support_height: float
    mass: float
    kp: float
    kd: float


BLOCK = BlockScene()

_DEG = np.pi / 180.0
#: The rolling platform: x reversals (+-3 cm), then y reversals (+-3 cm), then yaw
#: reversals (+-8 deg), then all three at once; each change of direction takes 0.4 s.
PLATFORM = MovingScene(
    joints=(("platform_x", "prismatic", (1.0, 0.0, 0.0)),
            ("platform_y", "prismatic", (0.0, 1.0, 0.0)),
            ("platform_yaw", "revolute", (0.0, 0.0, 1.0))),
    times=(0.0, 0.5, 0.9, 1.3, 1.7, 2.1, 2.5, 2.9, 3.3, 3.7, 4.1, 4.5, 4.9, 5.3, 5.7, 6.1, 6.5,
           7.0),
    knots=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
           (0.03, 0.0, 0.0), (-0.03, 0.0, 0.0), (0.0, 0.0, 0.0),
           (0.0, 0.03, 0.0), (0.0, -0.03, 0.0), (0.0, 0.0, 0.0),
           (0.0, 0.0, 8 * _DEG), (0.0, 0.0, -8 * _DEG), (0.0, 0.0, 0.0),
           (0.02, 0.02, 5 * _DEG), (-0.02, -0.02, -5 * _DEG), (0.02, -0.02, 5 * _DEG),
           (-0.02, 0.02, -5 * _DEG), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    size=(0.8, 0.8, 0.05), support_height=0.1, mass=50.0, kp=2e6, kd=4e4)

#: The balance board (Fig. 5): hold, tilt up to +9.5 deg, hold, down to -9.5 deg, hold,
#: back to level. Its axis is set per scene (lateral: world x; sagittal: world y).
BOARD_TIMES = (0.0, 0.5, 2.0, 3.0, 5.0, 6.0, 7.5, 8.0)
BOARD_ANGLES_DEG = (0.0, 0.0, 9.5, 9.5, -9.5, -9.5, 0.0, 0.0)


def _board(axis) -> MovingScene:
    return MovingScene(joints=(("board_tilt", "revolute", axis),), times=BOARD_TIMES,
                       knots=tuple((a * _DEG,) for a in BOARD_ANGLES_DEG),
                       size=(0.7, 0.6, 0.03), support_height=0.15, mass=20.0, kp=2e5, kd=6e3)


BOARD = {"balance_board_lateral": _board((1.0, 0.0, 0.0)),
         "balance_board_sagittal": _board((0.0, 1.0, 0.0))}


def scene_motion(name: str) -> MovingScene | None:
    """The `MovingScene` of a moving scene, None for the others."""
    _check_name(name)
    if name == "rolling_platform":
        return PLATFORM
    return BOARD.get(name)


def _check_name(name: str) -> None:
    if name not in ("",) + SCENES:
        raise ValueError(f"unknown scene {name!r}; scenes: {', '.join(SCENES)}")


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


def _axis_rotation(axis, angle) -> RotationMatrix:
    from pydrake.common.eigen_geometry import AngleAxis
    return RotationMatrix(AngleAxis(angle, np.asarray(axis, dtype=float)))


def support_pose_in_world(name: str, scene_positions) -> RigidTransform:
    """X_WS of the support body's top-centre frame S (the frame the feet stand on)
    from the scene's joint positions (moving scenes), analytically: the chain of
    joint transforms through (0, 0, support_height)."""
    motion = scene_motion(name)
    if motion is None:
        return RigidTransform()
    q = np.asarray(scene_positions, dtype=float).reshape(-1)
    if q.shape != (len(motion.joints),):
        raise ValueError(f"scene {name!r} has {len(motion.joints)} joint positions, got {q.shape}")
    X = RigidTransform([0.0, 0.0, motion.support_height])
    for (_, kind, axis), value in zip(motion.joints, q):
        if kind == "prismatic":
            X = X @ RigidTransform(np.asarray(axis, dtype=float) * value)
        else:
            X = X @ RigidTransform(_axis_rotation(axis, value), np.zeros(3))
    return X


def _surface_properties(friction: float) -> ProximityProperties:
    from hid_drake.robots import GROUND_CONTACT_PARAMETERS
    p = GROUND_CONTACT_PARAMETERS
    props = ProximityProperties()
    AddContactMaterial(dissipation=p["hunt_crossley_dissipation"],
                       point_stiffness=p["point_contact_stiffness"],
                       friction=CoulombFriction(friction, friction), properties=props)
    props.AddProperty("material", "relaxation_time", p["relaxation_time"])
    return props


@dataclass
class SceneHandle:
    """What `add_scene` built: its model instance (moving scenes) and what
    `connect` needs after ``Finalize``."""
    name: str
    model_instance: object = None
    motion: MovingScene | None = None
    actuator_names: tuple = field(default_factory=tuple)

    def connect(self, builder, plant) -> dict:
        """After ``plant.Finalize()``: the set-point source of a moving scene,
        connected to the plant's desired-state input of the scene's model
        instance. Returns the station ports it adds: {"true_scene_state": the
        scene's [q; v] (ground truth, never for the controller)} for a moving
        scene, {} otherwise."""
        if self.motion is None:
            return {}
        source = builder.AddSystem(TrajectorySource(motion_trajectory(self.motion),
                                                    output_derivative_order=1))
        source.set_name(f"{self.name}_set_point")
        builder.Connect(source.get_output_port(),
                        plant.get_desired_state_input_port(self.model_instance))
        return {"true_scene_state": plant.get_state_output_port(self.model_instance)}


def add_scene(plant, name: str, description=None, friction: float = 1.0) -> SceneHandle:
    """Add the scene's bodies, joints, actuators and geometry to ``plant`` (before
    ``Finalize``; the plant needs a SceneGraph). ``description`` (the robot, for the
    block's place under the first contact) is needed by "block" only."""
    _check_name(name)
    if not (np.isfinite(friction) and friction > 0):
        raise ValueError(f"scene friction must be > 0, got {friction}")
    if name in ("", "flat"):
        return SceneHandle(name or "flat")
    if not plant.geometry_source_is_registered():
        raise ValueError("add_scene: the plant is not registered with a SceneGraph")
    props = _surface_properties(friction)
    if name == "block":
        if description is None:
            raise ValueError("add_scene('block') needs the robot description")
        x, y = _standing_sole_positions(description)[0][:2]
        box = Box(BLOCK.size_xy[0], BLOCK.size_xy[1], BLOCK.height)
        X_WB = RigidTransform([x, y, BLOCK.height / 2])
        plant.RegisterCollisionGeometry(plant.world_body(), X_WB, box, "block_collision", props)
        plant.RegisterVisualGeometry(plant.world_body(), X_WB, box, "block_visual", SCENE_COLOR)
        return SceneHandle(name)

    motion = scene_motion(name)
    instance = plant.AddModelInstance(SCENE_MODEL_INSTANCE)
    parent = plant.world_frame()
    X_parent = RigidTransform([0.0, 0.0, motion.support_height])
    names = []
    for k, (joint_name, kind, axis) in enumerate(motion.joints):
        last = k == len(motion.joints) - 1
        if last:
            sx, sy, sz = motion.size
            body = plant.AddRigidBody(f"{name}_support", instance,
                                      SpatialInertia.SolidBoxWithMass(motion.mass, sx, sy, sz))
            # body frame at the top-centre of the box: geometry below it
            X_BG = RigidTransform([0.0, 0.0, -sz / 2])
            plant.RegisterCollisionGeometry(body, X_BG, Box(sx, sy, sz), f"{name}_collision",
                                            props)
            plant.RegisterVisualGeometry(body, X_BG, Box(sx, sy, sz), f"{name}_visual",
                                         SCENE_COLOR)
        else:  # a light carriage between two joints of the chain
            body = plant.AddRigidBody(f"{joint_name}_carriage", instance,
                                      SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
        if kind == "prismatic":
            joint = PrismaticJoint(joint_name, parent if k else _offset(plant, parent, X_parent),
                                   body.body_frame(), axis)
        else:
            joint = RevoluteJoint(joint_name, parent if k else _offset(plant, parent, X_parent),
                                  body.body_frame(), axis)
        joint = plant.AddJoint(joint)
        actuator = plant.AddJointActuator(joint_name, joint)
        actuator.set_controller_gains(PdControllerGains(p=motion.kp, d=motion.kd))
        names.append(joint_name)
        parent = body.body_frame()
    return SceneHandle(name, instance, motion, tuple(names))


def _offset(plant, parent, X_PF):
    from pydrake.multibody.tree import FixedOffsetFrame
    return plant.AddFrame(FixedOffsetFrame("scene_joint_origin", parent, X_PF))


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
    raise_first = BLOCK.height if name == "block" else 0.0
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
        ik.AddOrientationConstraint(world, X_WS.rotation(), frame, RotationMatrix(), 1e-4)
    base = plant.GetBodyByName(description.floating_base_body, instance)
    ik.AddOrientationConstraint(world, base.EvalPoseInWorld(context).rotation(),
                                base.body_frame(), RotationMatrix(), 1e-4)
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
    q_new = result.GetSolution(q)
    plant.SetPositions(context, q_new)
    joints = dict(description.standing_joint_positions)
    for index in plant.GetJointActuatorIndices(instance):
        joint = plant.get_joint_actuator(index).joint()
        joints[joint.name()] = float(q_new[joint.position_start()])
    base_position = base.EvalPoseInWorld(context).translation().copy()
    return dataclasses.replace(description, standing_joint_positions=joints,
                               standing_base_position=base_position)
