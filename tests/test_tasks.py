"""Tasks and constraints (hid_drake.tasks) against independent computations.

* Eq. 13 and Eq. 14 (the torque map of the decomposed layout) and Eq. 12
  against Drake's CalcInverseDynamics with the contact wrenches applied as
  external body forces;
* Eq. 2 against Drake's CalcSpatialAccelerationsFromVdot;
* CoP and friction rows against the CoP / tangential force computed directly
  from the sole-frame wrench, with the sole pose from Drake;
* the kinematic (Eq. 18) and force (Eq. 19) forms of the momentum and CoM
  tasks agree whenever Eq. 13 holds;
* the joint acceleration limit formula stops the joint at its limit.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.tree import MultibodyForces

from hid_drake.robots import standing_positions
from hid_drake.tasks import (
    ActuatedDynamics,
    CenterOfMass,
    CenterOfPressure,
    ContactConstraint,
    ContactWrenchRegularizer,
    FrictionCone,
    JointAccelerationLimits,
    Momentum,
    NewtonEuler,
    NormalForceLimit,
    Posture,
    TorqueLimits,
    rotation_error,
)

from task_problems import CONTACT_NAMES, make_problem  # noqa: E402


@pytest.fixture(scope="module")
def robot(make_whole_body_robot):
    return make_whole_body_robot("sarcos_lower_body")


def random_state(plant, description, rng, scale=0.2):
    q = standing_positions(plant, description)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    base = plant.GetBodyByName(description.floating_base_body)
    X = plant.EvalBodyPoseInWorld(context, base)
    rpy = RollPitchYaw(rng.uniform(-0.3, 0.3, 3))
    plant.SetFreeBodyPose(context, base, RigidTransform(rpy, X.translation() + rng.uniform(-0.1, 0.1, 3)))
    q = plant.GetPositions(context).copy()
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    finite = np.isfinite(lower) & np.isfinite(upper)
    q[finite] = np.clip(q[finite] + rng.uniform(-scale, scale, finite.sum()), lower[finite], upper[finite])
    v = rng.uniform(-1.0, 1.0, plant.num_velocities())
    return q, v


def inverse_dynamics_with_wrenches(plant, model, q, v, qdd, wrenches):
    """Drake's generalized force residual M qdd + C v − τ_g + D v − Σ Jᵀ λ (independent of Eq. 12-14).

    Each wrench [f; m] (world, at the contact frame origin) is applied to the
    contact frame's body with Body.AddInForce.
    """
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    forces = MultibodyForces(plant)
    for i, name in enumerate(CONTACT_NAMES):
        spec = [c for c in model.contact_names].index(name)
        frame = plant.GetFrameByName({"left_foot": "l_sole", "right_foot": "r_sole"}[name])
        f, m = wrenches[6 * i:6 * i + 3], wrenches[6 * i + 3:6 * i + 6]
        p_BoCo_B = frame.GetFixedPoseInBodyFrame().translation()
        X_WB = plant.EvalBodyPoseInWorld(context, frame.body())
        frame.body().AddInForce(context, X_WB.rotation().matrix() @ p_BoCo_B,
                                SpatialForce(m, f), plant.world_frame(), forces)
        del spec
    # Gravity enters through CalcInverseDynamics' force elements? No: add it explicitly.
    forces.mutable_generalized_forces()[:] += plant.CalcGravityGeneralizedForces(context)
    forces.mutable_generalized_forces()[:] -= model.joint_damping * v
    return plant.CalcInverseDynamics(context, qdd, forces)


def test_eq13_eq14_match_inverse_dynamics(robot):
    description, plant, model = robot
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, v = random_state(plant, description, rng)
        qdd = rng.normal(size=model.nv)
        wrenches = rng.normal(scale=[30, 30, 200, 5, 5, 2] * 2)
        tau_id = inverse_dynamics_with_wrenches(plant, model, q, v, qdd, wrenches)
        problem = make_problem(model, q, v)
        y = np.concatenate([qdd, wrenches])
        B, b = NewtonEuler().rows(problem)
        np.testing.assert_allclose(B @ y + b, tau_id[model.floating_base_rows], atol=1e-8, rtol=1e-9)
        T, t0 = problem.torque_map
        np.testing.assert_allclose(T @ y + t0, tau_id[model.actuated_rows], atol=1e-8, rtol=1e-9)
        # Full layout: Eq. 12 holds exactly at τ = the actuated rows of ID.
        full = make_problem(model, q, v, formulation="full")
        y_full = np.concatenate([qdd, wrenches, tau_id[model.actuated_rows]])
        B12, b12 = ActuatedDynamics().rows(full)
        np.testing.assert_allclose(B12 @ y_full + b12, 0.0, atol=1e-8)
        T_full, t0_full = full.torque_map
        np.testing.assert_allclose(T_full @ y_full + t0_full, tau_id[model.actuated_rows], atol=1e-12)
        assert not ActuatedDynamics().applies_to(problem.layout)


def test_contact_constraint_is_sole_spatial_acceleration(robot):
    description, plant, model = robot
    rng = np.random.default_rng(1)
    context = plant.CreateDefaultContext()
    for _ in range(5):
        q, v = random_state(plant, description, rng)
        qdd = rng.normal(size=model.nv)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        accelerations = plant.CalcSpatialAccelerationsFromVdot(context, qdd)
        expected = []
        for frame_name in ("l_sole", "r_sole"):
            body = plant.GetBodyByName(frame_name)
            A = accelerations[int(body.mobod_index())] if hasattr(body, "mobod_index") else \
                accelerations[int(body.index())]
            expected.append(np.concatenate([A.translational(), A.rotational()]))
        problem = make_problem(model, q, v)
        B, b = ContactConstraint().rows(problem)
        y = np.concatenate([qdd, np.zeros(12)])
        np.testing.assert_allclose(B @ y + b, np.concatenate(expected), atol=1e-9)


def sole_frame_wrench(plant, q, frame_name, f_W, m_W):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    R_WS = plant.CalcRelativeTransform(context, plant.world_frame(), plant.GetFrameByName(frame_name)).rotation()
    return R_WS.inverse() @ f_W, R_WS.inverse() @ m_W


def test_cop_and_friction_rows_against_direct_computation(robot):
    description, plant, model = robot
    rng = np.random.default_rng(2)
    q, v = random_state(plant, description, rng)   # tilted soles: the frame change matters
    problem = make_problem(model, q, v)
    margin, mu = 0.01, 0.6
    cop_task, friction_task = CenterOfPressure(margin=margin), FrictionCone(friction_coefficient=mu,
                                                                             min_normal_force=5.0)
    A_cop, a_cop = cop_task.rows(problem)
    A_fr, a_fr = friction_task.rows(problem)
    assert A_cop.shape[0] == 8 and A_fr.shape[0] == 10
    polygon = np.asarray(description.contact("left_foot").support_polygon)
    x_max, y_max = polygon[:, 0].max() - margin, polygon[:, 1].max() - margin
    agree_cop = agree_fr = 0
    for _ in range(400):
        wrench = rng.normal(scale=[60, 60, 150, 12, 6, 3] * 2) + [0, 0, 150, 0, 0, 0] * 2
        y = np.concatenate([np.zeros(model.nv), wrench])
        cop_ok = fr_ok = True
        for i, frame in enumerate(("l_sole", "r_sole")):
            f_S, m_S = sole_frame_wrench(plant, q, frame, wrench[6 * i:6 * i + 3], wrench[6 * i + 3:6 * i + 6])
            if f_S[2] <= 0:
                cop_ok = False
            else:
                cop = np.array([-m_S[1] / f_S[2], m_S[0] / f_S[2]])
                cop_ok &= abs(cop[0]) <= x_max and abs(cop[1]) <= y_max
            fr_ok &= abs(f_S[0]) <= mu * f_S[2] and abs(f_S[1]) <= mu * f_S[2] and f_S[2] >= 5.0
        agree_cop += bool(np.all(A_cop @ y + a_cop <= 1e-9)) == cop_ok
        agree_fr += bool(np.all(A_fr @ y + a_fr <= 1e-9)) == fr_ok
    assert agree_cop == 400 and agree_fr == 400


def test_torsional_friction_rows_against_direct_computation(robot):
    """|m_z| <= k f_z on the sole-frame wrench, at tilted soles (the frame change of
    the moment rows matters), both signs of m_z exercised."""
    description, plant, model = robot
    rng = np.random.default_rng(12)
    q, v = random_state(plant, description, rng)
    problem = make_problem(model, q, v)
    k, mu = 0.02, 0.6
    task = FrictionCone(friction_coefficient=mu, torsional_coefficient=k)
    A, a = task.rows(problem)
    assert A.shape[0] == 12
    agree, both_sides = 0, set()
    for _ in range(400):
        wrench = rng.normal(scale=[10, 10, 150, 12, 6, 4] * 2) + [0, 0, 150, 0, 0, 0] * 2
        y = np.concatenate([np.zeros(model.nv), wrench])
        ok = True
        for i, frame in enumerate(("l_sole", "r_sole")):
            f_S, m_S = sole_frame_wrench(plant, q, frame, wrench[6 * i:6 * i + 3], wrench[6 * i + 3:6 * i + 6])
            ok &= abs(f_S[0]) <= mu * f_S[2] and abs(f_S[1]) <= mu * f_S[2]
            ok &= abs(m_S[2]) <= k * f_S[2]
            if abs(m_S[2]) > k * f_S[2]:
                both_sides.add(np.sign(m_S[2]))
        agree += bool(np.all(A @ y + a <= 1e-9)) == ok
    assert agree == 400 and both_sides == {-1.0, 1.0}
    with pytest.raises(ValueError, match="torsional"):
        FrictionCone(torsional_coefficient=-0.1)


def _vertex_generators(polygon, mu):
    """(6, 4k): the sole-frame wrenches [f; p x f] of the friction pyramid's edges at
    every vertex p of ``polygon``."""
    rays = [np.concatenate([f, np.cross([x, y, 0.0], f)])
            for x, y in polygon for f in ([mu, mu, 1], [mu, -mu, 1], [-mu, mu, 1], [-mu, -mu, 1])]
    return np.array(rays, dtype=float).T


def _realisable(G, w):
    """Is w a non-negative combination of the columns of G (a linear program)?"""
    from scipy.optimize import linprog
    return linprog(np.zeros(G.shape[1]), A_eq=G, b_eq=w, bounds=(0, None),
                   method="highs").status == 0


def test_yaw_moment_rows_are_the_wrenches_of_four_corner_forces(robot):
    """FrictionCone.yaw_moment_bounds with the pyramid and CoP rows (no margin) admit
    exactly the sole wrenches that four corner forces, each in the pyramid of mu, sum
    to (checked by a linear program over the corner forces), on a tilted sole."""
    description, plant, model = robot
    rng = np.random.default_rng(21)
    q, v = random_state(plant, description, rng)   # tilted soles: the frame change matters
    problem = make_problem(model, q, v)
    mu = 0.5
    A, a = FrictionCone(friction_coefficient=mu, yaw_moment_bounds=True).rows(problem)
    A_cop, a_cop = CenterOfPressure(margin=0.0).rows(problem)
    assert A.shape[0] == 2 * (4 + 8)
    polygon = np.asarray(description.contact("left_foot").support_polygon)
    G = _vertex_generators(polygon, mu)
    counts = {True: 0, False: 0}
    for _ in range(300):
        # sole-frame wrenches near the cone's boundary: f_z = 100 N, CoP inside the sole
        w_S = np.array([*rng.uniform(-50, 50, 2), 100.0, 100 * rng.uniform(-0.045, 0.045),
                        -100 * rng.uniform(-0.125, 0.125), rng.normal(scale=3.0)])
        wrench = np.zeros(12)
        for i, frame in enumerate(("l_sole", "r_sole")):
            R_WS = sole_frame_wrench(plant, q, frame, np.eye(3), np.zeros(3))[0].T
            wrench[6 * i:6 * i + 3], wrench[6 * i + 3:6 * i + 6] = R_WS @ w_S[:3], R_WS @ w_S[3:]
        y = np.concatenate([np.zeros(model.nv), wrench])
        rows_ok = bool(np.all(A @ y + a <= 1e-9) and np.all(A_cop @ y + a_cop <= 1e-9))
        expected = _realisable(G, w_S)
        assert rows_ok == expected, w_S
        counts[expected] += 1
    assert min(counts.values()) > 50, counts


def _caron_rectangle_rows(lo, hi, mu):
    """The 8 yaw rows of Caron, Pham and Nakamura (ICRA 2015) for an axis-aligned
    rectangle [lo, hi], written from the paper's closed form about its centre."""
    (X, Y), (cx, cy) = (hi - lo) / 2.0, (hi + lo) / 2.0
    e = np.eye(6)
    fx, fy, fz = e[0], e[1], e[2]
    mx, my, mz = e[3] - cy * fz, e[4] + cx * fz, e[5] - cx * fy + cy * fx
    rows = []
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            rows.append(mz - mu * (X + Y) * fz + s1 * (Y * fx + mu * mx) + s2 * (X * fy + mu * my))
            rows.append(-mz - mu * (X + Y) * fz + s1 * (Y * fx - mu * mx) + s2 * (X * fy - mu * my))
    return np.array(rows)


def _same_halfspaces(R1, R2):
    unit = lambda R: R / np.linalg.norm(R, axis=1, keepdims=True)
    U1, U2 = unit(R1), unit(R2)
    return (len(U1) == len(U2)
            and all(np.abs(U2 - r).max(axis=1).min() < 1e-9 for r in U1)
            and all(np.abs(U1 - r).max(axis=1).min() < 1e-9 for r in U2))


def test_yaw_moment_rows_of_a_rectangle_are_carons_closed_form():
    from hid_drake.tasks.physics import yaw_moment_rows
    mu = 0.5
    for lo, hi in (((-0.125, -0.045), (0.125, 0.045)), ((-0.05, -0.02), (0.2, 0.1))):
        lo, hi = np.array(lo), np.array(hi)
        polygon = [[hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [lo[0], lo[1]]]
        rows = yaw_moment_rows(polygon, mu)
        assert _same_halfspaces(rows, _caron_rectangle_rows(lo, hi, mu))
        assert np.allclose(np.abs(rows[:, 5]), 1.0)   # scaled like Caron's: unit m_z


@pytest.mark.parametrize("polygon", [
    [[0.125, 0.0], [0.0, 0.045], [-0.125, 0.0], [0.0, -0.045]],                  # diamond
    [[0.12, 0.0], [0.06, 0.05], [-0.08, 0.05], [-0.12, 0.0], [-0.08, -0.04], [0.06, -0.05]],
    [[0.1, -0.02], [0.14, 0.06], [-0.06, 0.1], [-0.1, 0.02]],                     # rotated
    [[0.15, 0.02], [0.02, 0.07], [0.0, -0.03]],                                  # off-centre
], ids=["diamond", "hexagon", "rotated_rectangle", "triangle"])
def test_contact_wrench_cone_rows_of_any_convex_polygon(polygon):
    """Pyramid + CoP (no margin) + yaw rows of any convex sole admit exactly the
    wrenches that its vertices' pyramid forces can sum to (a linear program)."""
    from hid_drake.tasks.physics import polygon_halfspaces, yaw_moment_rows
    mu = 0.5
    P = np.asarray(polygon, dtype=float)
    yaw = yaw_moment_rows(P, mu)
    normals, offsets = polygon_halfspaces(P)
    cop = np.zeros((len(offsets), 6))
    cop[:, 2], cop[:, 3], cop[:, 4] = -offsets, normals[:, 1], -normals[:, 0]
    pyramid = np.array([[1, 0, -mu, 0, 0, 0], [-1, 0, -mu, 0, 0, 0],
                        [0, 1, -mu, 0, 0, 0], [0, -1, -mu, 0, 0, 0]], dtype=float)
    R = np.vstack([pyramid, cop, yaw])
    G = _vertex_generators(P, mu)
    rng = np.random.default_rng(5)
    counts = {True: 0, False: 0}
    lo, hi = P.min(axis=0), P.max(axis=0)
    for _ in range(300):
        cop_point = rng.uniform(lo, hi)
        f = np.array([*rng.uniform(-0.5, 0.5, 2), 1.0])
        m = np.cross([*cop_point, 0.0], f) + [0.0, 0.0, rng.normal(scale=0.03)]
        w = np.concatenate([f, m])
        assert bool(np.all(R @ w <= 1e-12)) == _realisable(G, w), w
        counts[_realisable(G, w)] += 1
    assert min(counts.values()) > 30, counts


def test_momentum_and_com_forms_agree_when_newton_euler_holds(robot):
    description, plant, model = robot
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = random_state(plant, description, rng)
        problem = make_problem(model, q, v)
        qdd = rng.normal(size=model.nv)
        # Choose λ with Eq. 13 satisfied: B_λ λ = −(B_q qdd + b).
        B, b = NewtonEuler().rows(problem)
        wrench = np.linalg.lstsq(B[:, model.nv:], -(B[:, :model.nv] @ qdd + b), rcond=None)[0]
        y = np.concatenate([qdd, wrench])
        assert np.allclose(B @ y + b, 0.0, atol=1e-8)
        for make in (lambda form: Momentum(form=form), lambda form: CenterOfMass(form=form)):
            Bk, bk = make("kinematic").rows(problem)
            Bf, bf = make("force").rows(problem)
            np.testing.assert_allclose(Bk @ y + bk, Bf @ y + bf, atol=1e-7, rtol=1e-7)


def test_momentum_reference_is_eq17(robot):
    """ḣ_ref of Eq. (17) against Drake's CoM velocity and spatial momentum at a moving state."""
    description, plant, model = robot
    q, v = random_state(plant, description, np.random.default_rng(8))
    problem = make_problem(model, q, v)
    problem.references.com_velocity = np.array([0.1, -0.2, 0.05])
    problem.references.com_acceleration = np.array([0.3, 0.0, -0.1])
    kp, kd, kd_ang = np.array([10.0, 20.0, 30.0]), np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    task = Momentum(kp_linear=kp, kd_linear=kd, kd_angular=kd_ang)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    com_velocity = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
    L_G = plant.CalcSpatialMomentumInWorldAboutPoint(context, com).rotational()
    m = plant.CalcTotalMass(context)
    ref = problem.references
    expected = np.concatenate([
        m * (kp * (ref.com_position - com) + kd * (ref.com_velocity - com_velocity) + ref.com_acceleration),
        -kd_ang * L_G])
    np.testing.assert_allclose(task.momentum_rate_reference(problem), expected, rtol=1e-10, atol=1e-10)


def test_tasks_are_immutable():
    import dataclasses
    task = Momentum()
    with pytest.raises(dataclasses.FrozenInstanceError):
        task.kp_linear = 400.0


def _ride_the_bound(task, q0, v0, upper=1.0, lower=-1.0, dt=1e-3, steps=2000):
    """Integrate one joint that always accelerates at its q̈_max (semi-implicit Euler)."""
    from types import SimpleNamespace
    model = SimpleNamespace(actuated_position_indices=np.array([0]), actuated_rows=np.array([0]),
                            joint_position_upper=np.array([upper]), joint_position_lower=np.array([lower]))
    q, v, trace = q0, v0, []
    for _ in range(steps):
        problem = SimpleNamespace(model=model, quantities=SimpleNamespace(q=np.array([q]), v=np.array([v])))
        _, qdd_max = task.bounds(problem)
        v += dt * qdd_max[0]
        q += dt * v
        trace.append(q)
    return np.array(trace)


def test_joint_acceleration_limit_stops_at_the_limit():
    """A joint that rides its bound approaches the limit without passing it."""
    task = JointAccelerationLimits(time_horizon=0.05)
    omega = np.sqrt(2.0) / 0.05
    for q0, v0 in [(0.9, 0.0), (0.0, 0.0), (0.5, 0.9 * omega * 0.5), (-0.9, 3.0)]:
        trace = _ride_the_bound(task, q0, v0)
        assert trace.max() <= 1.0 + 1e-3, (q0, v0, trace.max() - 1.0)
        assert trace[-1] > 1.0 - 1e-3        # and it does get there
    # The old (under-damped) bound 2 (q_max − q − v h) / h² would overshoot from rest:
    h = 0.05
    q, v = 0.9, 0.0
    peak = q
    for _ in range(2000):
        v += 1e-3 * 2.0 * (1.0 - q - v * h) / h**2
        q += 1e-3 * v
        peak = max(peak, q)
    assert peak > 1.0 + 1e-3


def test_joint_acceleration_bounds_are_consistent(robot):
    description, plant, model = robot
    rng = np.random.default_rng(4)
    q, v = random_state(plant, description, rng)
    problem = make_problem(model, q, v)
    task = JointAccelerationLimits(time_horizon=0.05)
    qdd_min, qdd_max = task.bounds(problem)
    assert np.all(qdd_min < qdd_max)
    clipped = JointAccelerationLimits(time_horizon=0.05, max_acceleration=10.0)
    lo, hi = clipped.bounds(problem)
    assert np.all(lo <= hi) and np.all(np.abs(lo) <= 10) and np.all(np.abs(hi) <= 10)
    A, a = task.rows(problem)
    y = np.zeros(problem.layout.size)
    y[model.actuated_rows] = 0.5 * (qdd_min + qdd_max)
    assert np.all(A @ y + a < 0)
    y[model.actuated_rows[0]] = qdd_max[0] + 1.0
    assert (A @ y + a)[0] > 0


def test_torque_limit_rows(robot):
    description, plant, model = robot
    q, v = random_state(plant, description, np.random.default_rng(5))
    problem = make_problem(model, q, v, formulation="full")
    A, a = TorqueLimits(limit_fraction=0.5).rows(problem)
    y = np.zeros(problem.layout.size)
    y[problem.layout.tau] = 0.49 * model.torque_limit
    assert np.all(A @ y + a <= 0)
    y[problem.layout.tau][0] = 0.51 * model.torque_limit[0]
    y[problem.layout.tau.start] = 0.51 * model.torque_limit[0]
    assert (A @ y + a)[0] > 0


def test_rotation_error_sign_and_posture_restores(robot):
    R = RotationMatrix.MakeXRotation(0.1).matrix()
    np.testing.assert_allclose(rotation_error(np.eye(3), R), [-0.1, 0, 0], atol=1e-12)
    description, plant, model = robot
    q = standing_positions(plant, description)
    v = np.zeros(model.nv)
    problem = make_problem(model, q, v)
    problem.base_rotation = R
    posture = Posture(kp_joint=10.0, kd_joint=0.0, kp_base_rotation=5.0, kd_base_rotation=0.0)
    B, b = posture.rows(problem)
    # The posture rows hold for qdd = its PD reference: solve B y = −b for the qdd part.
    qdd = np.linalg.lstsq(B[:, :model.nv], -b, rcond=None)[0]
    np.testing.assert_allclose(qdd[model.floating_base_rows[0:3]], [-0.5, 0, 0], atol=1e-12)
    joint_error = -q[model.actuated_position_indices]
    np.testing.assert_allclose(qdd[model.actuated_rows], 10.0 * joint_error, atol=1e-12)


def test_normal_force_limit_rows_against_direct_computation(robot):
    """f_z (sole frame, from Drake's sole pose) <= the per-contact limit; a contact without
    a limit, or with a NaN one, is bounded by max_force_per_weight m g; negative limits are 0."""
    description, plant, model = robot
    rng = np.random.default_rng(5)
    q, v = random_state(plant, description, rng)   # tilted soles
    problem = make_problem(model, q, v)
    weight = model.total_mass * 9.81
    problem.references.normal_force_limits = {"left_foot": 120.0}
    task = NormalForceLimit(max_force_per_weight=2.0)
    A, a = task.rows(problem)
    assert A.shape == (2, problem.layout.size)
    for _ in range(300):
        wrench = rng.normal(scale=[60, 60, 300, 12, 6, 3] * 2) + [0, 0, 200, 0, 0, 0] * 2
        y = np.concatenate([np.zeros(model.nv), wrench])
        fz = [sole_frame_wrench(plant, q, frame, wrench[6 * i:6 * i + 3], wrench[6 * i + 3:6 * i + 6])[0][2]
              for i, frame in enumerate(("l_sole", "r_sole"))]
        np.testing.assert_allclose(A @ y + a, [fz[0] - 120.0, fz[1] - 2.0 * weight], atol=1e-9)
    problem.references.normal_force_limits = {"left_foot": -5.0, "right_foot": float("nan")}
    A, a = task.rows(problem)
    np.testing.assert_allclose(a, [0.0, -2.0 * weight])
    with pytest.raises(ValueError, match="max_force_per_weight"):
        NormalForceLimit(max_force_per_weight=0.0)


def test_wrench_regularizer_normal_weight_scales_the_normal_rows(robot):
    description, plant, model = robot
    q = standing_positions(plant, description)
    problem = make_problem(model, q, np.zeros(model.nv))
    task = ContactWrenchRegularizer(moment_weight=10.0, normal_weight=0.0)
    np.testing.assert_array_equal(task.row_weights(problem, 12), [1, 1, 0, 10, 10, 10] * 2)
    with pytest.raises(ValueError, match="normal_weight"):
        ContactWrenchRegularizer(normal_weight=-1.0)


def test_wrench_regularizer_targets_even_weight_share(robot):
    description, plant, model = robot
    q = standing_positions(plant, description)
    problem = make_problem(model, q, np.zeros(model.nv))
    B, b = ContactWrenchRegularizer().rows(problem)
    weight = model.total_mass * 9.81
    y = np.zeros(problem.layout.size)
    y[model.nv + 2] = y[model.nv + 8] = weight / 2   # soles level: world z = sole z
    np.testing.assert_allclose(B @ y + b, 0.0, atol=1e-9)


@pytest.mark.parametrize("bad", [
    lambda: CenterOfPressure(margin=-0.1),
    lambda: FrictionCone(friction_coefficient=0.0),
    lambda: FrictionCone(min_normal_force=-1.0),
    lambda: JointAccelerationLimits(time_horizon=0.0),
    lambda: TorqueLimits(limit_fraction=1.5),
    lambda: Momentum(form="dynamic"),
    lambda: Momentum(kp_linear=[1.0, 2.0]),
    lambda: CenterOfMass(kp=float("nan")),
    lambda: ContactConstraint(velocity_gain=float("inf")),
])
def test_bad_task_parameters_raise(bad):
    with pytest.raises(ValueError):
        bad()


def test_cop_margin_larger_than_sole_raises(robot):
    description, plant, model = robot
    q = standing_positions(plant, description)
    problem = make_problem(model, q, np.zeros(model.nv))
    with pytest.raises(ValueError, match="margin"):
        CenterOfPressure(margin=0.05).rows(problem)


def test_swing_foot_rows_against_drake_accelerations(robot):
    """Swing-foot PD rows: J q̈ + J̇ v − a_ref with J q̈ + J̇ v the sole's spatial
    acceleration from Drake and a_ref the PD on Drake's sole pose and velocity."""
    from hid_drake.tasks import SwingFoot, SwingFootReference
    description, plant, model = robot
    rng = np.random.default_rng(9)
    q, v = random_state(plant, description, rng)
    qdd = rng.normal(size=model.nv)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    sole = plant.GetBodyByName("r_sole")
    X = plant.EvalBodyPoseInWorld(context, sole)
    V = plant.EvalBodySpatialVelocityInWorld(context, sole)
    accelerations = plant.CalcSpatialAccelerationsFromVdot(context, qdd)
    A = accelerations[int(sole.mobod_index())] if hasattr(sole, "mobod_index") else accelerations[int(sole.index())]
    acceleration = np.concatenate([A.translational(), A.rotational()])
    velocity = np.concatenate([V.translational(), V.rotational()])
    target_p = X.translation() + [0.02, -0.01, 0.05]
    target_R = RotationMatrix.MakeZRotation(0.1).multiply(X.rotation()).matrix()
    problem = make_problem(model, q, v, contacts=("left_foot",))
    problem.references.swing_feet = {"right_foot": SwingFootReference(position=target_p, rotation=target_R)}
    task = SwingFoot(kp=100.0, kd=20.0)
    B, b = task.rows(problem)
    y = np.concatenate([qdd, rng.normal(size=6)])
    a_ref = 100.0 * np.concatenate([target_p - X.translation(), [0.0, 0.0, 0.1]]) - 20.0 * velocity
    np.testing.assert_allclose(B @ y + b, acceleration - a_ref, atol=1e-8)
