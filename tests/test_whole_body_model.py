"""Tests of hid_drake.model.WholeBodyModel against independent Drake computations.

Every quantity is compared with something the model does not use:
* H_G v, CoM, J_com, Jdot_v_com with Drake's momentum / CoM functions;
* Hdot_G v, Jdot_c v, Jdot_com v and H_G qdd + Hdot_G v with finite differences
  along trajectories integrated with plant.MapVelocityToQDot (RK4);
* M, N, Eq. 12-14 with CalcInverseDynamics + force elements + external body
  wrenches (shifted by hand from the contact frame to the body origin);
* Eq. 19 (and Eq. 12/13) with the contact forces and accelerations of a
  continuous plant touching a ground half-space.

Finite-difference formulation: for a trajectory q(t) with qdot = N(q) v(t) and
v(t) = v0 + t a, any velocity-level quantity y(t) = Y(q(t)) v(t) has
dy/dt(0) = Y a + Ydot v0. With a = 0 this isolates the bias term (Ydot v);
with random a it checks the full Eq. 18. The derivative is a Richardson
extrapolated central difference (O(h^4)) with h = 2e-3; q(+-h), q(+-h/2) come
from RK4 (4 substeps, local error O(h^5)).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
import pytest
from pydrake.geometry import HalfSpace
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    MultibodyPlant,
)
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces
from pydrake.systems.framework import DiagramBuilder

from hid_drake.model import WholeBodyModel, WholeBodyQuantities
from hid_drake.resources import add_models_package, models_dir

Contact = namedtuple("Contact", "name frame support_polygon")
SOLE = np.array([[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]])
CONTACTS = (Contact("left_foot", "l_sole", SOLE), Contact("right_foot", "r_sole", SOLE))
ROBOTS = ("sarcos_lower_body", "humanoid25")
KV = JacobianWrtVariable.kV


def _urdf(robot):
    path = models_dir() / f"{robot}.urdf"
    if not path.exists():
        pytest.skip(f"{path.name} not available yet")
    return str(path)


def _load(robot, plant):
    parser = Parser(plant)
    add_models_package(parser)
    return parser.AddModels(_urdf(robot))[0]


class Robot:
    def __init__(self, robot):
        self.plant = MultibodyPlant(0.0)
        self.instance = _load(robot, self.plant)
        self.plant.Finalize()
        self.model = WholeBodyModel(self.plant, CONTACTS)
        self.ctx = self.plant.CreateDefaultContext()  # independent of the model's

    def set(self, q, v):
        self.plant.SetPositions(self.ctx, q)
        self.plant.SetVelocities(self.ctx, v)


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return Robot(request.param)


@pytest.fixture(scope="module")
def biped():
    return Robot("sarcos_lower_body")


def random_state(model, rng, v_scale=1.0):
    plant = model.plant
    q = plant.GetPositions(plant.CreateDefaultContext())
    s = model.floating_joint.position_start()  # QuaternionFloatingJoint: [qw qx qy qz x y z]
    quat = rng.normal(size=4)
    q[s : s + 4] = quat / np.linalg.norm(quat)
    q[s + 4 : s + 7] = rng.normal(size=3)
    lo = np.maximum(model.joint_position_lower, -3.0)
    hi = np.minimum(model.joint_position_upper, 3.0)
    q[model.actuated_position_indices] = rng.uniform(lo, hi)
    v = v_scale * rng.normal(size=model.nv)
    return q, v


def drake_momentum(r, q, v):
    """Drake's centroidal momentum, reordered to [linear; angular]."""
    r.set(q, v)
    p_G = r.plant.CalcCenterOfMassPositionInWorld(r.ctx, [r.instance])
    L = r.plant.CalcSpatialMomentumInWorldAboutPoint(r.ctx, [r.instance], p_G)
    return np.concatenate([L.translational(), L.rotational()])


def integrate(r, q0, v0, a, t, substeps=4):
    """q(t) for qdot = N(q) (v0 + s a), RK4 (t may be negative)."""
    plant, ctx = r.plant, r.ctx

    def qdot(q, s):
        plant.SetPositions(ctx, q)
        return plant.MapVelocityToQDot(ctx, v0 + s * a)

    q = np.array(q0, dtype=float)
    dt = t / substeps
    s = 0.0
    for _ in range(substeps):
        k1 = qdot(q, s)
        k2 = qdot(q + 0.5 * dt * k1, s + 0.5 * dt)
        k3 = qdot(q + 0.5 * dt * k2, s + 0.5 * dt)
        k4 = qdot(q + dt * k3, s + dt)
        q = q + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        s += dt
    return q


def fd_rate(r, q0, v0, a, fn, h=2e-3):
    """d/dt fn(q(t), v(t)) at t = 0, Richardson-extrapolated central difference."""

    def central(hh):
        fp = fn(integrate(r, q0, v0, a, hh), v0 + hh * a)
        fm = fn(integrate(r, q0, v0, a, -hh), v0 - hh * a)
        return (fp - fm) / (2 * hh)

    return (4 * central(h / 2) - central(h)) / 3


def rel_err(x, y):
    return np.max(np.abs(x - y)) / max(1.0, np.max(np.abs(y)))


# --------------------------------------------------------------------------- API
def test_layout_and_limits_from_plant(biped):
    m, plant = biped.model, biped.plant
    assert (m.nq, m.nv, m.num_actuators) == (21, 20, 14)
    B = m.actuation_matrix
    np.testing.assert_array_equal(B, plant.MakeActuationMatrix())
    np.testing.assert_array_equal(B[m.actuated_rows], np.eye(14))
    names = plant.GetVelocityNames()
    suffixes = [names[i].rsplit("_", 1)[1] for i in m.floating_base_rows]
    assert suffixes == ["wx", "wy", "wz", "vx", "vy", "vz"]  # Drake order [w; v]
    assert set(m.floating_base_rows) | set(m.actuated_rows) == set(range(20))
    # l_hip_flexion in the URDF: limit lower=-0.6 upper=2 effort=200 velocity=6.
    k = [plant.get_joint_actuator(a).joint().name() for a in plant.GetJointActuatorIndices()].index(
        "l_hip_flexion"
    )
    assert m.joint_position_lower[k] == -0.6 and m.joint_position_upper[k] == 2.0
    assert m.torque_limit[k] == 200.0 and m.joint_velocity_limit[k] == 6.0
    pos_names = plant.GetPositionNames()
    assert pos_names[m.actuated_position_indices[k]].endswith("l_hip_flexion_q")
    assert m.total_mass == pytest.approx(plant.CalcTotalMass(biped.ctx, [biped.instance]))
    np.testing.assert_array_equal(m.gravity_vector, [0, 0, -9.81])
    assert m.contact_names == ("left_foot", "right_foot")


def test_quantities_are_new_immutable_objects(biped):
    rng = np.random.default_rng(1)
    q, v = random_state(biped.model, rng)
    a = biped.model.compute(q, v)
    q_before = q.copy()
    q[8] += 0.3  # the caller's array may change later ...
    b = biped.model.compute(q, v)
    np.testing.assert_array_equal(a.q, q_before)  # ... without touching old results
    assert a is not b and not np.allclose(a.M, b.M)
    with pytest.raises(Exception):
        a.M[0, 0] = 1.0
    with pytest.raises(Exception):
        a.H_G = None
    with pytest.raises(Exception):
        a.contacts["left_foot"].J[0, 0] = 1.0
    assert isinstance(a, WholeBodyQuantities)
    # every array held is read-only (views of read-only arrays included)
    arrays = [getattr(a, f) for f in WholeBodyQuantities.__dataclass_fields__]
    for kin in a.contacts.values():
        arrays += [getattr(kin, f) for f in type(kin).__dataclass_fields__]
    arrays = [x for x in arrays if isinstance(x, np.ndarray)]
    assert len(arrays) > 20 and not any(x.flags.writeable for x in arrays)


# ---------------------------------------------------------------- momentum, CoM
def test_centroidal_momentum_matches_drake(robot):
    """H_G v == CalcSpatialMomentumInWorldAboutPoint(p_com), [lin; ang] (Eq. 16)."""
    rng = np.random.default_rng(2)
    plant, ctx, W = robot.plant, robot.ctx, robot.plant.world_frame()
    worst = 0.0
    for _ in range(25):
        q, v = random_state(robot.model, rng)
        Q = robot.model.compute(q, v)
        h = drake_momentum(robot, q, v)
        worst = max(worst, rel_err(Q.h, h))
        np.testing.assert_allclose(Q.H_G @ v, h, rtol=0, atol=1e-10 * max(1, np.abs(h).max()))
        np.testing.assert_allclose(
            Q.com, plant.CalcCenterOfMassPositionInWorld(ctx, [robot.instance]), atol=1e-12
        )
        np.testing.assert_allclose(
            Q.com_velocity,
            plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx, [robot.instance]),
            atol=1e-10,
        )
        np.testing.assert_allclose(
            Q.J_com,
            plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, [robot.instance], KV, W, W),
            atol=1e-12,
        )
        np.testing.assert_allclose(
            Q.Jdot_v_com,
            plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, [robot.instance], KV, W, W),
            atol=1e-10,
        )
    # column by column at one state: H_G e_k
    q, v = random_state(robot.model, rng)
    Q = robot.model.compute(q, v)
    for k in range(robot.model.nv):
        e = np.zeros(robot.model.nv)
        e[k] = 1.0
        np.testing.assert_allclose(Q.H_G[:, k], drake_momentum(robot, q, e), atol=1e-11)
    assert worst < 1e-12


def test_Hdot_G_v_and_bias_terms_match_finite_differences(robot):
    """At constant v (a = 0): d/dt h = Hdot_G v, d/dt V_WC = Jdot_c v,
    d/dt v_com = Jdot_com v — with h, V_WC, v_com from Drake, not the model."""
    rng = np.random.default_rng(3)
    plant, ctx = robot.plant, robot.ctx
    frames = [plant.GetFrameByName(c.frame) for c in CONTACTS]
    zero = np.zeros(robot.model.nv)

    def frame_velocities(q, v):
        robot.set(q, v)
        out = []
        for f in frames:
            V = f.CalcSpatialVelocityInWorld(ctx)
            out += [V.translational(), V.rotational()]
        return np.concatenate(out)

    def com_velocity(q, v):
        robot.set(q, v)
        return plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx, [robot.instance])

    for _ in range(4):
        q, v = random_state(robot.model, rng)
        Q = robot.model.compute(q, v)
        fd_h = fd_rate(robot, q, v, zero, lambda qq, vv: drake_momentum(robot, qq, vv))
        assert rel_err(Q.Hdot_G_v, fd_h) < 1e-8, (Q.Hdot_G_v, fd_h)
        fd_c = fd_rate(robot, q, v, zero, frame_velocities)
        assert rel_err(Q.stacked_contact_bias(), fd_c) < 1e-8
        fd_com = fd_rate(robot, q, v, zero, com_velocity)
        assert rel_err(Q.Jdot_v_com, fd_com) < 1e-8


def test_momentum_rate_eq18_along_trajectory_with_random_qdd(biped):
    """d/dt h along v(t) = v0 + t a equals H_G a + Hdot_G v0 (Eq. 18)."""
    rng = np.random.default_rng(4)
    for _ in range(4):
        q, v = random_state(biped.model, rng)
        a = 5.0 * rng.normal(size=biped.model.nv)
        Q = biped.model.compute(q, v)
        fd = fd_rate(biped, q, v, a, lambda qq, vv: drake_momentum(biped, qq, vv))
        assert rel_err(Q.H_G @ a + Q.Hdot_G_v, fd) < 1e-8


# ------------------------------------------------------------------- contacts
def test_contact_kinematics_against_poses(robot):
    """Pose from the body pose and the frame's fixed offset; J from finite
    differences of that pose; support polygon from CalcPointsPositions."""
    rng = np.random.default_rng(5)
    plant, ctx, W = robot.plant, robot.ctx, robot.plant.world_frame()
    q, v = random_state(robot.model, rng)
    Q = robot.model.compute(q, v)
    zero = np.zeros(robot.model.nv)
    for c in CONTACTS:
        frame = plant.GetFrameByName(c.frame)
        K = Q.contacts[c.name]

        def pose(qq):
            plant.SetPositions(ctx, qq)
            X = plant.EvalBodyPoseInWorld(ctx, frame.body()) @ frame.GetFixedPoseInBodyFrame()
            return X.translation(), X.rotation().matrix()

        p, R = pose(q)
        np.testing.assert_allclose(K.position, p, atol=1e-12)
        np.testing.assert_allclose(K.rotation, R, atol=1e-12)
        h = 1e-5
        (pp, Rp), (pm, Rm) = pose(integrate(robot, q, v, zero, h)), pose(integrate(robot, q, v, zero, -h))
        lin = (pp - pm) / (2 * h)
        dR = (Rp - Rm) / (2 * h) @ R.T  # = [w]x
        w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / 2
        np.testing.assert_allclose(K.J @ v, np.concatenate([lin, w]), atol=1e-7)
        pts = np.column_stack([c.support_polygon, np.zeros(len(c.support_polygon))]).T
        plant.SetPositions(ctx, q)
        np.testing.assert_allclose(
            K.support_polygon_world, plant.CalcPointsPositions(ctx, frame, pts, W).T, atol=1e-12
        )
        np.testing.assert_array_equal(K.support_polygon_local, c.support_polygon)
    J = Q.stacked_contact_jacobian()
    assert J.shape == (12, robot.model.nv)
    np.testing.assert_array_equal(Q.stacked_contact_jacobian(["right_foot"]), Q.contacts["right_foot"].J)
    np.testing.assert_array_equal(
        Q.stacked_contact_wrench_to_momentum_rate(["right_foot"]),
        Q.contact_wrench_to_momentum_rate[:, 6:12],
    )
    with pytest.raises(ValueError, match="unknown contact"):
        Q.stacked_contact_jacobian(["nose"])


# ------------------------------------------------------- equations of motion
def _force_element_forces(r):
    forces = MultibodyForces(r.plant)
    r.plant.CalcForceElementsContribution(r.ctx, forces)  # gravity + joint damping
    return forces


def _add_contact_wrenches(r, lam, forces):
    """Apply lambda_i = [f; m] at the contact-frame origins as body spatial
    forces at the body origins (Drake order [moment; force])."""
    for i, c in enumerate(CONTACTS):
        f, m = lam[6 * i : 6 * i + 3], lam[6 * i + 3 : 6 * i + 6]
        frame = r.plant.GetFrameByName(c.frame)
        p_C = frame.CalcPoseInWorld(r.ctx).translation()
        p_Bo = r.plant.EvalBodyPoseInWorld(r.ctx, frame.body()).translation()
        frame.body().AddInForceInWorld(r.ctx, SpatialForce(m + np.cross(p_C - p_Bo, f), f), forces)


def test_eq1_matches_inverse_dynamics(robot):
    """M qdd + N == CalcInverseDynamics with gravity and joint damping (Eq. 1
    with no contact); M == CalcMassMatrixViaInverseDynamics."""
    rng = np.random.default_rng(6)
    for _ in range(10):
        q, v = random_state(robot.model, rng)
        a = rng.normal(size=robot.model.nv)
        Q = robot.model.compute(q, v)
        robot.set(q, v)
        tau_id = robot.plant.CalcInverseDynamics(robot.ctx, a, _force_element_forces(robot))
        np.testing.assert_allclose(Q.M @ a + Q.N, tau_id, atol=1e-9 * np.abs(tau_id).max())
        np.testing.assert_allclose(
            Q.M, robot.plant.CalcMassMatrixViaInverseDynamics(robot.ctx), atol=1e-11
        )


def test_damping_can_be_excluded(biped):
    model = WholeBodyModel(biped.plant, CONTACTS, include_joint_damping=False)
    assert not np.any(model.joint_damping)
    np.testing.assert_allclose(biped.model.joint_damping[biped.model.actuated_rows], 0.2)
    rng = np.random.default_rng(7)
    q, v = random_state(model, rng)
    a = rng.normal(size=model.nv)
    biped.set(q, v)
    forces = _force_element_forces(biped)
    forces.mutable_generalized_forces()[:] = 0.0  # drop damping, keep gravity
    tau_id = biped.plant.CalcInverseDynamics(biped.ctx, a, forces)
    Q = model.compute(q, v)
    np.testing.assert_allclose(Q.M @ a + Q.N, tau_id, atol=1e-9 * np.abs(tau_id).max())
    # damping never changes the momentum terms
    np.testing.assert_allclose(Q.Hdot_G_v, biped.model.compute(q, v).Hdot_G_v, atol=1e-12)


def test_eq12_13_14_with_contact_wrenches(robot):
    """tau of Eq. 14 == actuated rows of inverse dynamics with the wrenches
    applied as external forces; floating rows of it == Eq. 13 residual, ~0 when
    the floating-base accelerations are chosen to satisfy Eq. 13."""
    rng = np.random.default_rng(8)
    m = robot.model
    fb, ur = m.floating_base_rows, m.actuated_rows
    for _ in range(8):
        q, v = random_state(m, rng)
        a = rng.normal(size=m.nv)
        lam = 100.0 * rng.normal(size=12)
        Q = m.compute(q, v)
        Jc = Q.stacked_contact_jacobian()
        # Eq. 12/13 stacked == Eq. 1
        np.testing.assert_array_equal(Q.M_actuated, Q.M[ur])
        np.testing.assert_array_equal(Q.M_floating, Q.M[fb])
        np.testing.assert_array_equal(Q.N_actuated, Q.N[ur])
        np.testing.assert_array_equal(Q.N_floating, Q.N[fb])
        for solve_eq13 in (False, True):
            if solve_eq13:  # floating-base accelerations from Eq. 13
                rhs = Jc[:, fb].T @ lam - Q.N_floating - Q.M_floating[:, ur] @ a[ur]
                a[fb] = np.linalg.solve(Q.M_floating[:, fb], rhs)
            tau = Q.M_actuated @ a + Q.N_actuated - Jc[:, ur].T @ lam  # Eq. 14
            robot.set(q, v)
            forces = _force_element_forces(robot)
            _add_contact_wrenches(robot, lam, forces)
            tau_id = robot.plant.CalcInverseDynamics(robot.ctx, a, forces)
            scale = np.abs(tau_id).max()
            np.testing.assert_allclose(tau, tau_id[ur], atol=1e-9 * scale)
            residual13 = Q.M_floating @ a + Q.N_floating - Jc[:, fb].T @ lam
            np.testing.assert_allclose(tau_id[fb], residual13, atol=1e-9 * scale)
            joint_part = tau_id.copy()
            joint_part[fb] = 0.0
            np.testing.assert_allclose(m.actuation_matrix @ tau, joint_part, atol=1e-9 * scale)
            if solve_eq13:
                np.testing.assert_allclose(tau_id[fb], 0.0, atol=1e-9 * scale)


# ------------------------------------------------- Eq. 19 in simulated contact
def test_eq19_with_simulated_ground_contact():
    """Continuous plant (point contact) with a ground half-space: the contact
    forces reported by the plant, expressed as sole wrenches, give through
    Eq. 19 the same momentum rate as H_G vdot + Hdot_G v with the plant's
    vdot; and Eq. 12 / 13 hold with the applied torques."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    instance = _load("sarcos_lower_body", plant)
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "ground", CoulombFriction(0.8, 0.8)
    )
    plant.set_contact_model(ContactModel.kPoint)
    plant.Finalize()
    diagram = builder.Build()
    dctx = diagram.CreateDefaultContext()
    ctx = plant.GetMyMutableContextFromRoot(dctx)
    model = WholeBodyModel(plant, CONTACTS)
    rng = np.random.default_rng(9)
    W = plant.world_frame()
    sole_frames = [plant.GetFrameByName(c.frame) for c in CONTACTS]
    # the collision spheres sit on the foot links, the sole frames on links welded to them
    foot_bodies = [{int(b.index()) for b in plant.GetBodiesWeldedTo(f.body())} for f in sole_frames]

    for _ in range(3):
        q = plant.GetPositions(ctx)
        s = model.floating_joint.position_start()  # [qw qx qy qz x y z]
        quat = np.array([1.0, *(0.003 * rng.normal(size=3))])
        q[s : s + 4] = quat / np.linalg.norm(quat)
        q[s + 4 : s + 7] = [0.0, 0.0, 1.0]
        q[model.actuated_position_indices] = 0.003 * rng.normal(size=model.num_actuators)
        plant.SetPositions(ctx, q)
        corners = np.column_stack([SOLE, np.zeros(4)]).T
        lowest = min(plant.CalcPointsPositions(ctx, f, corners, W)[2].min() for f in sole_frames)
        q[s + 6] -= lowest + 0.004  # deepest sole corner 4 mm into the ground
        v = 0.2 * rng.normal(size=model.nv)
        tau = 20.0 * rng.normal(size=model.num_actuators)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        plant.get_actuation_input_port().FixValue(ctx, tau)

        vdot = plant.get_generalized_acceleration_output_port().Eval(ctx)
        results = plant.get_contact_results_output_port().Eval(ctx)
        assert results.num_hydroelastic_contacts() == 0
        lam = np.zeros(12)
        n_contacts = 0
        for k in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(k)
            f_on_B = info.contact_force()
            for body, sign in ((int(info.bodyA_index()), -1.0), (int(info.bodyB_index()), 1.0)):
                for i in (i for i, welded in enumerate(foot_bodies) if body in welded):
                    f = sign * f_on_B
                    p_C = sole_frames[i].CalcPoseInWorld(ctx).translation()
                    lam[6 * i : 6 * i + 3] += f
                    lam[6 * i + 3 : 6 * i + 6] += np.cross(info.contact_point() - p_C, f)
                    n_contacts += 1
        assert n_contacts >= 4 and lam[2] > 100.0 and lam[8] > 100.0  # both feet loaded

        Q = model.compute(plant.GetPositions(ctx), plant.GetVelocities(ctx))
        hdot_kin = Q.H_G @ vdot + Q.Hdot_G_v  # Eq. 18
        hdot_eq19 = Q.contact_wrench_to_momentum_rate @ lam + Q.gravity_wrench  # Eq. 19
        scale = np.abs(lam).max()
        np.testing.assert_allclose(hdot_kin, hdot_eq19, atol=1e-9 * scale)
        Jc = Q.stacked_contact_jacobian()
        fb, ur = model.floating_base_rows, model.actuated_rows
        np.testing.assert_allclose(
            Q.M_floating @ vdot + Q.N_floating, Jc[:, fb].T @ lam, atol=1e-9 * scale
        )  # Eq. 13
        np.testing.assert_allclose(
            Q.M_actuated @ vdot + Q.N_actuated, tau + Jc[:, ur].T @ lam, atol=1e-9 * scale
        )  # Eq. 12 (joint damping inside N, as the continuous plant applies it)
        # the paper's printed sign [x_cog - x_i]x would not match:
        E_paper = Q.contact_wrench_to_momentum_rate.copy()
        E_paper[3:6, 0:3] *= -1
        E_paper[3:6, 6:9] *= -1
        assert np.abs(E_paper @ lam + Q.gravity_wrench - hdot_kin).max() > 1e-3 * scale


# ------------------------------------------------------------------ bad input
def test_bad_state_raises(biped):
    m = biped.model
    q, v = random_state(m, np.random.default_rng(10))
    with pytest.raises(ValueError, match="q must have shape"):
        m.compute(q[:-1], v)
    with pytest.raises(ValueError, match="v must have shape"):
        m.compute(q, np.zeros(m.nv + 1))
    qn = q.copy()
    qn[9] = np.nan
    with pytest.raises(ValueError, match="finite"):
        m.compute(qn, v)
    vn = v.copy()
    vn[0] = np.inf
    with pytest.raises(ValueError, match="finite"):
        m.compute(q, vn)
    qz = q.copy()
    qz[0:4] = 0.0
    with pytest.raises(ValueError, match="quaternion"):
        m.compute(qz, v)
    qs = q.copy()
    qs[0:4] *= 1.01  # small drift is normalized
    np.testing.assert_allclose(m.compute(qs, v).M, m.compute(q, v).M, atol=1e-12)


def test_bad_construction_raises():
    plant = MultibodyPlant(0.0)
    _load("sarcos_lower_body", plant)
    with pytest.raises(ValueError, match="finalized"):
        WholeBodyModel(plant, CONTACTS)
    plant.Finalize()
    with pytest.raises(ValueError, match="frame"):
        WholeBodyModel(plant, [Contact("x", "no_such_frame", SOLE)])
    with pytest.raises(ValueError, match="counter-clockwise"):
        WholeBodyModel(plant, [Contact("x", "l_sole", SOLE[::-1])])
    with pytest.raises(ValueError, match="at least 3"):
        WholeBodyModel(plant, [Contact("x", "l_sole", SOLE[:2])])
    with pytest.raises(ValueError, match="convex"):
        arrow = [[0, 0], [0.2, 0], [0.1, 0.05], [0.2, 0.1], [0, 0.1]]  # CCW, one reflex vertex
        WholeBodyModel(plant, [Contact("x", "l_sole", arrow)])
    with pytest.raises(ValueError, match="duplicate"):
        WholeBodyModel(plant, [CONTACTS[0], CONTACTS[0]])
    with pytest.raises(ValueError, match="MultibodyPlant"):
        WholeBodyModel(object(), CONTACTS)
    # no floating body: pelvis welded to world
    welded = MultibodyPlant(0.0)
    _load("sarcos_lower_body", welded)
    welded.WeldFrames(welded.world_frame(), welded.GetFrameByName("pelvis"))
    welded.Finalize()
    with pytest.raises(ValueError, match="exactly one floating body"):
        WholeBodyModel(welded, CONTACTS)
    # two floating robots
    two = MultibodyPlant(0.0)
    parser = Parser(two)
    add_models_package(parser)
    parser.SetAutoRenaming(True)
    parser.AddModels(_urdf("sarcos_lower_body"))
    parser.AddModels(_urdf("sarcos_lower_body"))
    two.Finalize()
    with pytest.raises(ValueError, match="exactly one floating body"):
        WholeBodyModel(two, [])


# ------------------------------------------- with hid_drake.robots descriptions
@pytest.mark.parametrize("robot_name", ROBOTS)
@pytest.mark.parametrize("time_step", [0.0, 1e-3])
def test_with_robot_descriptions(robot_name, time_step):
    """The model accepts the shipped descriptions' ContactSpecs on plants built
    by hid_drake.robots (with ground + SceneGraph, continuous or discrete),
    and in the standing state the soles lie flat on the ground (z = 0)."""
    robots = pytest.importorskip("hid_drake.robots")
    description = robots.load_robot_description(robot_name)
    plant, instance = robots.make_robot_plant(description, time_step=time_step, with_ground=True)
    model = WholeBodyModel(plant, description.contacts)
    assert model.contact_names == description.contact_names
    x = robots.standing_state(plant, description)
    Q = model.compute(x[: plant.num_positions()], x[plant.num_positions() :])
    assert model.total_mass == pytest.approx(plant.CalcTotalMass(plant.CreateDefaultContext(), [instance]))
    for name in model.contact_names:
        np.testing.assert_allclose(Q.contacts[name].support_polygon_world[:, 2], 0.0, atol=2e-3)
    np.testing.assert_allclose(Q.h, 0.0, atol=1e-12)  # at rest
    np.testing.assert_allclose(Q.Hdot_G_v, 0.0, atol=1e-9)  # Hdot_G v vanishes with v
