"""Where the `StateEstimator` finds the robot's coordinates: the floating joint's and the
actuated joints' rows in x = [q; v] and the contact frames, read from the plant and checked
(the joint setters' layout, one floating body, every coordinate estimable, the base's
translational velocity moving each sole one to one)."""

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.multibody.tree import JacobianWrtVariable

__all__ = ["EstimatorLayout", "estimator_layout"]


@dataclass(frozen=True)
class EstimatorLayout:
    """Rows in q (``q_*``) and v (``v_*``) of the floating joint and of the actuated joints
    (actuator order), the base body and its floating joint, the contacts' names and frames."""
    base_body: object
    floating_joint: object
    q_quaternion: np.ndarray
    q_base_position: np.ndarray
    v_base_angular: np.ndarray
    v_base_linear: np.ndarray
    joint_q: np.ndarray
    joint_v: np.ndarray
    contact_names: tuple
    contact_frames: tuple


def estimator_layout(plant, contacts: Sequence) -> EstimatorLayout:
    """The layout of a finalized ``plant`` for the ``contacts`` (``name``, ``frame``);
    ValueError (text starting "StateEstimator:") for a plant the estimator cannot serve."""
    base, floating_joint, rows = _floating_and_actuated_rows(plant)
    names, frames = _contact_frames(plant, contacts)
    _check_base_translation_jacobian(plant, rows["q_quaternion"], rows["joint_q"], rows["v_base_linear"], frames)
    return EstimatorLayout(base, floating_joint, contact_names=names, contact_frames=frames, **rows)


def _floating_and_actuated_rows(plant):
    """(base body, floating joint, index arrays) from the joints' own starts, checked with the
    joint setters."""
    floating = sorted(plant.GetFloatingBaseBodies(), key=int)
    if len(floating) != 1:
        raise ValueError(f"StateEstimator: the plant needs exactly one floating body, found {len(floating)}")
    base = plant.get_body(floating[0])
    joints = [plant.get_joint(j) for j in plant.GetJointIndices()]
    floating_joint = next((j for j in joints if j.child_body().index() == base.index()
                           and j.num_positions() == 7 and j.num_velocities() == 6), None)
    if floating_joint is None or not hasattr(floating_joint, "get_quaternion"):
        raise ValueError(f"StateEstimator: body {base.name()!r} needs a quaternion floating joint")
    if floating_joint.frame_on_child().index() != base.body_frame().index():
        raise ValueError("StateEstimator: the floating joint must attach to the base body frame")
    nq, nv = plant.num_positions(), plant.num_velocities()
    q0, v0 = floating_joint.position_start(), floating_joint.velocity_start()
    rows = dict(q_quaternion=np.arange(q0, q0 + 4), q_base_position=np.arange(q0 + 4, q0 + 7),
                v_base_angular=np.arange(v0, v0 + 3), v_base_linear=np.arange(v0 + 3, v0 + 6))
    actuated = [plant.get_joint_actuator(a).joint() for a in plant.GetJointActuatorIndices()]
    for j in actuated:
        if j.num_positions() != 1 or j.num_velocities() != 1:
            raise ValueError(f"StateEstimator: actuated joint {j.name()!r} must have one dof")
    rows["joint_q"] = np.array([j.position_start() for j in actuated], dtype=int)
    rows["joint_v"] = np.array([j.velocity_start() for j in actuated], dtype=int)
    q_rows = np.concatenate([rows["q_quaternion"], rows["q_base_position"], rows["joint_q"]])
    v_rows = np.concatenate([rows["v_base_angular"], rows["v_base_linear"], rows["joint_v"]])
    if not (np.array_equal(np.sort(q_rows), np.arange(nq)) and np.array_equal(np.sort(v_rows), np.arange(nv))):
        raise ValueError("StateEstimator: every coordinate must belong to the floating joint or to one "
                         "actuated joint (unactuated joints cannot be estimated)")
    # Check the joint-local layout [qw qx qy qz x y z], [w; v] with the joint's setters.
    probe = plant.CreateDefaultContext()
    quaternion = np.array([0.5, 0.1, 0.7, 0.5]) / np.linalg.norm([0.5, 0.1, 0.7, 0.5])
    floating_joint.SetQuaternion(probe, Quaternion(quaternion))
    floating_joint.SetTranslation(probe, np.array([1.1, 2.2, 3.3]))
    floating_joint.set_angular_velocity(probe, np.array([4.4, 5.5, 6.6]))
    floating_joint.set_translational_velocity(probe, np.array([7.7, 8.8, 9.9]))
    q, v = plant.GetPositions(probe), plant.GetVelocities(probe)
    if not (np.allclose(q[rows["q_quaternion"]], quaternion) and np.allclose(q[rows["q_base_position"]], [1.1, 2.2, 3.3])
            and np.allclose(v[rows["v_base_angular"]], [4.4, 5.5, 6.6])
            and np.allclose(v[rows["v_base_linear"]], [7.7, 8.8, 9.9])):
        raise ValueError("StateEstimator: unexpected coordinate layout of the floating joint")
    return base, floating_joint, rows


def _contact_frames(plant, contacts) -> tuple:
    contacts = tuple(contacts)
    if not contacts:
        raise ValueError("StateEstimator: need at least one contact")
    names = [str(c.name) for c in contacts]
    if len(set(names)) != len(names):
        raise ValueError(f"StateEstimator: duplicate contact names {names}")
    frames = []
    for spec in contacts:
        if not plant.HasFrameNamed(str(spec.frame)):
            raise ValueError(f"StateEstimator: contact {spec.name!r}: no frame {spec.frame!r} in the plant")
        frames.append(plant.GetFrameByName(str(spec.frame)))
    return tuple(names), tuple(frames)


def _check_base_translation_jacobian(plant, q_quaternion, joint_q, v_base_linear, frames) -> None:
    """The leg-kinematics velocity uses J_i,v = I: every sole point moves with the base
    origin's translational velocity (world frame).  Checked at a non-trivial state."""
    probe = plant.CreateDefaultContext()
    rng = np.random.default_rng(1)
    q = plant.GetPositions(probe)
    quaternion = rng.normal(size=4)
    q[q_quaternion] = quaternion / np.linalg.norm(quaternion)
    q[joint_q] += rng.uniform(-0.3, 0.3, size=joint_q.size)
    plant.SetPositions(probe, q)
    world = plant.world_frame()
    for frame in frames:
        J = plant.CalcJacobianTranslationalVelocity(probe, JacobianWrtVariable.kV, frame,
                                                    np.zeros(3), world, world)
        if not np.allclose(J[:, v_base_linear], np.eye(3), atol=1e-12):
            raise ValueError("StateEstimator: the floating joint's translational velocity must move "
                             f"the sole {frame.name()!r} one to one (world-frame v_WBo)")
