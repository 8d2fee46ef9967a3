"""HierarchicalInverseDynamics, the Drake-free solve of one tick (hid_drake/inverse_dynamics.py):
its torques against Drake's CalcInverseDynamics with the predicted wrenches applied, its
answer under any warm start and in any instance, and its errors."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.tree import MultibodyForces

from hid_drake.inverse_dynamics import HierarchicalInverseDynamics
from hid_drake.model import WholeBodyModel
from hid_drake.robots import load_robot_description, make_robot_plant, standing_state
from hid_drake.tasks import ControlReferences

SOLE_FRAMES = {"left_foot": "l_sole", "right_foot": "r_sole"}


@pytest.fixture(scope="module")
def robot():
    description = load_robot_description("sarcos_lower_body")
    plant, _ = make_robot_plant(description)
    model = WholeBodyModel(plant, description.contacts)
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    nominal = np.array([description.standing_joint_positions[n] for n in names])
    return description, plant, model, nominal


def references(plant, x, nominal, com_offset=(0.0, 0.0, 0.0)):
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    com = plant.CalcCenterOfMassPositionInWorld(context) + np.asarray(com_offset)
    nq = plant.num_positions()
    return ControlReferences(com_position=com, com_velocity=np.zeros(3), com_acceleration=np.zeros(3),
                             joint_positions=nominal, base_rotation=np.eye(3),
                             base_position=x[:nq][4:7].copy())


def perturbed_states(plant, description, rng, count):
    nq = plant.num_positions()
    for _ in range(count):
        x = standing_state(plant, description)
        x[nq:] = rng.normal(scale=0.2, size=plant.num_velocities())
        yield x


@pytest.mark.parametrize("formulation", ["decomposed", "full"])
def test_torques_match_drakes_inverse_dynamics(robot, formulation):
    """M q̈ + C v − τ_g + D v = Sᵀ τ + Σ Jᵀ λ with the solve's (τ, q̈, λ): Drake's
    CalcInverseDynamics with the predicted wrenches applied to the sole frames returns
    exactly [0 (floating base); τ]."""
    description, plant, model, nominal = robot
    solve = HierarchicalInverseDynamics(model, "table2_balance", formulation)
    nq = plant.num_positions()
    for x in perturbed_states(plant, description, np.random.default_rng(4), 3):
        q, v = x[:nq], x[nq:]
        solution = solve.solve(q, v, references(plant, x, nominal, (0.01, -0.01, 0.0)))
        assert solution.hqp.success, solution.hqp.status
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, x)
        forces = MultibodyForces(plant)
        for i, name in enumerate(solution.layout.active_contacts):
            frame = plant.GetFrameByName(SOLE_FRAMES[name])
            f, m = solution.contact_wrenches[6 * i:6 * i + 3], solution.contact_wrenches[6 * i + 3:6 * i + 6]
            X_WB = plant.EvalBodyPoseInWorld(context, frame.body())
            frame.body().AddInForce(context, X_WB.rotation().matrix() @ frame.GetFixedPoseInBodyFrame().translation(),
                                    SpatialForce(m, f), plant.world_frame(), forces)
        forces.mutable_generalized_forces()[:] += plant.CalcGravityGeneralizedForces(context)
        forces.mutable_generalized_forces()[:] -= model.joint_damping * v
        residual = plant.CalcInverseDynamics(context, solution.qdd, forces)
        expected = np.zeros(model.nv)
        expected[model.actuated_rows] = solution.tau
        scale = 1.0 + np.abs(solution.tau).max()
        np.testing.assert_allclose(residual, expected, atol=1e-6 * scale)


def test_same_answer_under_any_warm_start_and_in_any_instance(robot):
    """y is a function of (q, v, references) only: cold, warm-started from another
    state's working sets, and in a fresh instance, the torques agree to 1e-9 relative;
    two instances give bit-identical answers from the same arguments."""
    description, plant, model, nominal = robot
    first = HierarchicalInverseDynamics(model, "table2_balance")
    second = first.fresh()
    nq = plant.num_positions()
    states = list(perturbed_states(plant, description, np.random.default_rng(7), 4))
    warm = first.solve(states[-1][:nq], states[-1][nq:], references(plant, states[-1], nominal)).warm_start
    for x in states:
        q, v = x[:nq], x[nq:]
        refs = references(plant, x, nominal)
        cold = first.solve(q, v, refs)
        warmed = first.solve(q, v, refs, warm_start=warm)
        other = second.solve(q, v, refs)
        np.testing.assert_array_equal(cold.tau, other.tau)
        scale = 1.0 + np.abs(cold.tau).max()
        assert np.abs(warmed.tau - cold.tau).max() <= 1e-9 * scale
        warm = warmed.warm_start


def test_bad_input_is_a_value_error(robot):
    description, plant, model, nominal = robot
    solve = HierarchicalInverseDynamics(model, "table2_balance")
    x = standing_state(plant, description)
    nq = plant.num_positions()
    refs = references(plant, x, nominal)
    bad = x.copy()
    bad[nq + 3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        solve.solve(bad[:nq], bad[nq:], refs)
    with pytest.raises(ValueError, match="shape"):
        solve.solve(x[:nq - 1], x[nq:], refs)
    with pytest.raises(ValueError, match="formulation"):
        HierarchicalInverseDynamics(model, "table2_balance", "sparse")
    with pytest.raises(ValueError, match="hierarchy"):
        HierarchicalInverseDynamics(model, "no_such_preset")
    with pytest.raises(ValueError, match="rank_tolerance"):
        HierarchicalInverseDynamics(model, "table2_balance", solver_options={"rank_tolerance": -1.0})


def test_a_task_written_in_python_takes_its_place_in_the_hierarchy(robot):
    """A user's task (a Python Task subclass with num_rows/write_rows, no registry entry)
    as a priority between Table II's momentum and posture tasks: its row holds exactly
    (the levels above leave the base yaw free), and the higher levels' optima do not
    move (strict priorities): their costs with and without the new level agree."""
    from dataclasses import dataclass

    from hid_drake.hierarchy import Hierarchy, LevelSpec, TaskEntry, load_hierarchy
    from hid_drake.tasks import EQUALITY, Momentum, Posture, Task

    @dataclass(frozen=True)
    class PelvisYawAcceleration(Task):
        """ω̇_z of the floating base = a given value (1 equality row)."""
        kind = EQUALITY
        value: float = 0.3

        def num_rows(self, problem):
            return 1

        def write_rows(self, problem, B, b):
            column = problem.model.floating_base_rows[2]   # Drake's base order: [w; v]
            B[0, problem.layout.qdd.start + column] = 1.0
            b[0] = -self.value

    description, plant, model, nominal = robot
    table2 = load_hierarchy("table2_balance")
    physics, balance = table2.levels
    momentum = [e for e in balance.tasks if isinstance(e.task, Momentum)]
    others = [e for e in balance.tasks if not isinstance(e.task, (Momentum, Posture))]
    posture = [e for e in balance.tasks if isinstance(e.task, Posture)]

    def hierarchy(with_yaw):
        levels = [physics, LevelSpec("momentum", momentum + others)]
        if with_yaw:
            levels.append(LevelSpec("yaw", [TaskEntry(PelvisYawAcceleration())]))
        return Hierarchy("split", levels + [LevelSpec("posture", posture)])

    plain = HierarchicalInverseDynamics(model, hierarchy(False))
    with_task = HierarchicalInverseDynamics(model, hierarchy(True))
    nq = plant.num_positions()
    x = standing_state(plant, description)
    refs = references(plant, x, nominal)
    base = plain.solve(x[:nq], x[nq:], refs, details=True)
    solution = with_task.solve(x[:nq], x[nq:], refs, details=True)
    assert base.hqp.success and solution.hqp.success, solution.hqp.status
    for a, b in zip(base.hqp.levels[:2], solution.hqp.levels[:2]):
        assert abs(a.optimal_cost - b.optimal_cost) <= 1e-9 * (1.0 + abs(a.optimal_cost)), a.name
    yaw = model.floating_base_rows[2]
    assert abs(base.qdd[yaw] - 0.3) > 0.1            # the posture alone puts it elsewhere
    assert abs(solution.qdd[yaw] - 0.3) <= 1e-9, solution.qdd[yaw]
