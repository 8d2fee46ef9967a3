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
