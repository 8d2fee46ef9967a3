"""The built-in tasks' rows written by the compiled core (hid_drake/core/task_rows.cpp,
``_core.TaskRowWriter``) against the Python rows of the same tasks (`build_levels`,
each task's ``write_rows``, themselves tested against independent computations in
test_tasks.py): every preset hierarchy and one that sets every task parameter, both
layouts, every contact situation, perturbed states and references with swing feet and
force limits. Then the whole solve on both paths, and the native boundary's errors."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pytest

from hid_drake.hierarchy import PRESETS, Hierarchy, LevelSpec, TaskEntry, build_levels
from hid_drake.inverse_dynamics import HierarchicalInverseDynamics
from hid_drake.model import WholeBodyModel
from hid_drake.robots import standing_state
from hid_drake.tasks import (
    CenterOfMass,
    CenterOfPressure,
    ContactConstraint,
    ContactWrenchRegularizer,
    ControlReferences,
    FrictionCone,
    JointAccelerationLimits,
    Momentum,
    NewtonEuler,
    NormalForceLimit,
    Posture,
    SwingFoot,
    SwingFootReference,
    TorqueLimits,
)
from hid_drake.tasks.base import EQUALITY, Task


def every_parameter_hierarchy() -> Hierarchy:
    """Every built-in task with its non-default options (other forms, gains per axis,
    optional rows on, weights that are not 1)."""
    return Hierarchy("every_parameter", [
        LevelSpec("physics", [
            TaskEntry(NewtonEuler(), 2.0),
            TaskEntry(TorqueLimits(limit_fraction=0.8), 1.5),
            TaskEntry(ContactConstraint(velocity_gain=7.0), 3.0),
            TaskEntry(CenterOfPressure(margin=0.01), 0.5)]),
        LevelSpec("forces", [
            TaskEntry(FrictionCone(friction_coefficient=0.6, min_normal_force=5.0,
                                   torsional_coefficient=0.02, yaw_moment_bounds=True), 2.0),
            TaskEntry(NormalForceLimit(max_force_per_weight=1.7)),
            TaskEntry(JointAccelerationLimits(time_horizon=0.08, max_acceleration=40.0), 0.7)]),
        LevelSpec("motion", [
            TaskEntry(Momentum(form="force", kp_linear=[30.0, 35.0, 50.0], kd_linear=9.0,
                               kd_angular=[4.0, 5.0, 6.0], angular_weight=0.3, vertical_weight=4.0)),
            TaskEntry(CenterOfMass(form="kinematic", kp=[20.0, 21.0, 22.0], kd=[7.0, 8.0, 9.0]), 0.4),
            TaskEntry(SwingFoot(kp=[100.0, 110.0, 120.0, 50.0, 60.0, 70.0], kd=15.0), 1.3)]),
        LevelSpec("posture", [
            TaskEntry(Momentum(form="kinematic"), 0.2),
            TaskEntry(CenterOfMass(form="force"), 0.9),
            TaskEntry(Posture(kp_joint=25.0, kd_joint=7.0, kp_base_rotation=[30.0, 31.0, 32.0],
                              kd_base_rotation=8.0, kp_base_position=[3.0, 4.0, 5.0],
                              kd_base_position=6.0, base_weight=0.25), 0.6)]),
        LevelSpec("regularizer", [
            TaskEntry(ContactWrenchRegularizer(moment_weight=10.0, normal_weight=0.0), 0.01),
            TaskEntry(ContactWrenchRegularizer(normal_share=False), 0.02)]),
    ])


@dataclass
class Robot:
    description: object
    plant: object
    model: WholeBodyModel
    nominal: np.ndarray


@pytest.fixture(scope="module", params=["sarcos_lower_body", "humanoid25"])
def robot(request, make_whole_body_robot):
    description, plant, model = make_whole_body_robot(request.param)
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    nominal = np.array([description.standing_joint_positions[n] for n in names])
    return Robot(description, plant, model, nominal)


def random_tick(robot: Robot, rng, active):
    """A perturbed standing state and references: a tilted, moving base, joint offsets,
    CoM and base references off the state, swing references for some feet not in
    contact, force limits on some contacts."""
    plant, model = robot.plant, robot.model
    nq = plant.num_positions()
    x = standing_state(plant, robot.description)
    q, v = x[:nq].copy(), rng.normal(scale=0.3, size=plant.num_velocities())
    axis = rng.normal(size=3)
    angle = rng.uniform(0.0, 0.3)
    half = 0.5 * angle * axis / np.linalg.norm(axis)
    quaternion = np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * half / (0.5 * angle)])
    q[model.floating_joint.position_start():model.floating_joint.position_start() + 4] = quaternion
    q[model.actuated_position_indices] += rng.normal(scale=0.05, size=model.num_actuators)
    base_rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    base_rotation *= np.sign(np.linalg.det(base_rotation))
    swing = {}
    for name in model.contact_names:
        if name not in active and rng.uniform() < 0.7:
            rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            rotation *= np.sign(np.linalg.det(rotation))
            swing[name] = SwingFootReference(position=rng.normal(size=3), rotation=rotation,
                                             velocity=rng.normal(size=6),
                                             acceleration=rng.normal(size=6))
    limits = {name: float(rng.uniform(-50.0, 2000.0)) for name in active if rng.uniform() < 0.6}
    references = ControlReferences(
        com_position=rng.normal(scale=0.05, size=3) + [0.0, 0.0, 0.8],
        com_velocity=rng.normal(scale=0.1, size=3), com_acceleration=rng.normal(scale=0.5, size=3),
        joint_positions=robot.nominal + rng.normal(scale=0.05, size=model.num_actuators),
        base_rotation=base_rotation, base_position=rng.normal(scale=0.05, size=3) + [0, 0, 0.9],
        swing_feet=swing, normal_force_limits=limits)
    return q, v, references


def contact_subsets(names):
    return [subset for r in range(len(names) + 1) for subset in itertools.combinations(names, r)]


@pytest.mark.parametrize("formulation", ["decomposed", "full"])
@pytest.mark.parametrize("hierarchy", list(PRESETS) + ["every_parameter"])
def test_compiled_rows_equal_the_python_rows(robot, hierarchy, formulation):
    """Every level's weighted rows (V A, V a, W B, W b) and the torque map agree with the
    Python tasks' to 1e-12 relative, in every contact situation."""
    if hierarchy == "every_parameter":
        hierarchy = every_parameter_hierarchy()
    solve = HierarchicalInverseDynamics(robot.model, hierarchy, formulation)
    rng = np.random.default_rng(11)
    checked = 0
    for active in contact_subsets(robot.model.contact_names):
        for _ in range(2):
            q, v, references = random_tick(robot, rng, active)
            problem = solve.problem(q, v, references, active)
            levels = build_levels(solve.hierarchy, problem)
            writer, names, structure = solve.row_writer(problem)
            writer.write(*solve._tick_arrays(problem))
            assert writer.num_levels == len(levels)
            assert names == tuple(level.name for level in levels)
            assert structure[0] == problem.layout.size
            for r, level in enumerate(levels):
                name, VA, Va, WB, Wb = writer.level(r)
                assert name == level.name
                for native, python in ((VA, level.A), (Va, level.a), (WB, level.B), (Wb, level.b)):
                    python = np.zeros((0, problem.layout.size)) if python is None else python
                    python = python.reshape(native.shape) if python.size == native.size else python
                    assert native.shape == python.shape, (r, level.name)
                    scale = 1.0 + (np.abs(python).max() if python.size else 0.0)
                    np.testing.assert_allclose(native, python, rtol=0, atol=1e-12 * scale,
                                               err_msg=f"level {r} ({level.name})")
                checked += 1
            y = rng.normal(size=problem.layout.size)
            tau_python = problem.layout.split(y, problem.torque_map)[2]
            np.testing.assert_allclose(writer.torques(y), tau_python, rtol=1e-13, atol=1e-10)
    assert checked > 0


@pytest.mark.parametrize("formulation", ["decomposed", "full"])
def test_the_solve_is_the_same_on_both_paths(robot, formulation):
    """The whole tick with compiled rows and with Python rows: the same torques,
    accelerations and wrenches (1e-9 relative), the same level statuses, except that a
    level the active-set method leaves to the fallback on one path may be solved by it on
    the other (and the levels below it then see other nullspaces): the rows agree to
    rounding, and on a degenerate level (the stepping preset's 30 N minimum normal force
    against torques at their limits, in single support) that rounding decides whether the
    active set finishes. Both give the same answer."""
    hierarchy = "table1_stepping" if robot.description.name == "humanoid25" else "table2_balance"
    native = HierarchicalInverseDynamics(robot.model, hierarchy, formulation)
    python = HierarchicalInverseDynamics(robot.model, hierarchy, formulation, native_rows=False)
    rng = np.random.default_rng(5)
    for active in contact_subsets(robot.model.contact_names)[1:]:
        q, v, references = random_tick(robot, rng, active)
        references.com_position = robot.model.compute(q, v).com + rng.normal(scale=0.01, size=3)
        a = native.solve(q, v, references, active)
        b = python.solve(q, v, references, active)
        # the statuses agree up to the first level either path left to the fallback (whose
        # interior-point answer then shapes the nullspaces below it); the answers agree
        statuses = (a.hqp.level_status, b.hqp.level_status)
        first = min([r for r in range(len(statuses[0]))
                     if "solved_fallback" in (statuses[0][r], statuses[1][r])] + [len(statuses[0])])
        assert statuses[0][:first] == statuses[1][:first], statuses
        for x, y in ((a.tau, b.tau), (a.qdd, b.qdd), (a.contact_wrenches, b.contact_wrenches)):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9 * (1.0 + np.abs(y).max()))
        assert a.hqp.warm_start.structure == b.hqp.warm_start.structure


class DoubledPosture(Posture):
    """A subclass of a built-in task with rows of its own: written in Python."""

    def write_rows(self, problem, B, b):
        super().write_rows(problem, B, b)
        B *= 2.0
        b *= 2.0


@dataclass(frozen=True)
class HoldBaseHeight(Task):
    """A task of one's own (one row: the base's vertical acceleration is zero)."""
    kind = EQUALITY

    def num_rows(self, problem):
        return 1

    def write_rows(self, problem, B, b):
        B[0, problem.model.floating_base_rows[5]] = 1.0


@pytest.mark.parametrize("own_task", [DoubledPosture(), HoldBaseHeight()])
def test_a_hierarchy_with_a_task_of_ones_own_is_written_in_python(robot, own_task):
    """A subclass that writes its own rows, or a new task: no compiled writer, and the
    solve still runs (on the Python rows), with the own task's rows in it."""
    base = HierarchicalInverseDynamics(robot.model, "table2_balance").hierarchy
    levels = list(base.levels[:-1]) + [LevelSpec("own", [TaskEntry(own_task)])] + [base.levels[-1]]
    solve = HierarchicalInverseDynamics(robot.model, Hierarchy("own", levels))
    rng = np.random.default_rng(2)
    active = robot.model.contact_names
    q, v, references = random_tick(robot, rng, active)
    problem = solve.problem(q, v, references, active)
    assert solve.row_writer(problem) is None
    solution = solve.solve(q, v, references, active)
    assert "own" in solution.hqp.level_names


def test_non_finite_references_name_the_level_and_task(robot):
    """A NaN in a reference reaches the compiled rows: a ValueError naming the level
    and the task, never a crash and never a solve on NaN rows."""
    solve = HierarchicalInverseDynamics(robot.model, "table2_balance")
    rng = np.random.default_rng(3)
    active = robot.model.contact_names
    q, v, references = random_tick(robot, rng, active)
    references.joint_positions = references.joint_positions.copy()
    references.joint_positions[2] = np.nan
    with pytest.raises(ValueError, match=r"level \d+ \('\w+'\), task 'posture'"):
        solve.solve(q, v, references, active)
    references.joint_positions[2] = 0.0
    references.com_velocity = np.array([0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match=r"task 'momentum'"):
        solve.solve(q, v, references, active)


def written_tick(robot, formulation: str, seed: int):
    """A `random_tick` with every contact active, for the Table II hierarchy in
    ``formulation``: (its problem, its row writer, the tick's arrays as the writer takes
    them, in a list to change)."""
    solve = HierarchicalInverseDynamics(robot.model, "table2_balance", formulation)
    active = robot.model.contact_names
    q, v, references = random_tick(robot, np.random.default_rng(seed), active)
    problem = solve.problem(q, v, references, active)
    writer, _, _ = solve.row_writer(problem)
    return problem, writer, list(solve._tick_arrays(problem))


def test_the_writer_rejects_arrays_of_the_wrong_size(robot):
    """Sizes are checked at the native boundary: ValueError naming the argument."""
    problem, writer, arrays = written_tick(robot, "decomposed", seed=4)
    arrays[14] = arrays[14][:-1]  # joint_reference one short
    with pytest.raises(ValueError, match="joint_reference has"):
        writer.write(*arrays)
    with pytest.raises(ValueError, match="wrong size"):
        writer.torques(np.zeros(problem.layout.size + 1))


def test_the_writer_rejects_specs_that_do_not_fit_the_layout(robot):
    """A spec with the wrong row or parameter count for its kind (which would write out
    of bounds) is a ValueError at construction, naming the task."""
    from hid_drake import _core
    model = robot.model
    n = model.num_actuators

    def writer(task):
        return _core.TaskRowWriter(
            nq=model.nq, nv=model.nv, n=n, num_contacts=len(model.contact_names),
            actuated_rows=np.asarray(model.actuated_rows, dtype=np.int32),
            floating_rows=np.asarray(model.floating_base_rows, dtype=np.int32),
            actuated_positions=np.asarray(model.actuated_position_indices, dtype=np.int32),
            position_lower=np.asarray(model.joint_position_lower, dtype=float),
            position_upper=np.asarray(model.joint_position_upper, dtype=float),
            total_mass=model.total_mass, gravity=np.asarray(model.gravity_vector, dtype=float),
            full_layout=False, active=[0], levels=[("level", [task], [])])

    with pytest.raises(ValueError, match="'limits' needs %d parameters" % n):
        writer((2, "limits", 2 * n, np.ones(2 * n), np.ones(3), [], []))
    with pytest.raises(ValueError, match="'limits' writes %d rows" % (2 * n)):
        writer((2, "limits", 5, np.ones(5), np.ones(n), [], []))
    with pytest.raises(ValueError, match="sole rows for every active contact"):
        writer((4, "cop", 4, np.ones(4), np.zeros(0), [], []))
    with pytest.raises(ValueError, match="unknown task kind"):
        writer((42, "what", 1, np.ones(1), np.zeros(0), [], []))


def test_prepare_builds_the_writer_of_every_contact_situation(robot):
    """``prepare`` (the controller's initialization) builds every contact situation's
    writer, so no tick of a stepping run pays for one; they equal the ones a tick builds."""
    solve = HierarchicalInverseDynamics(robot.model, "table1_stepping")
    rng = np.random.default_rng(8)
    active = robot.model.contact_names
    q, v, references = random_tick(robot, rng, active)
    solve.solve(q, v, references, active, prepare=True)
    subsets = contact_subsets(robot.model.contact_names)
    assert set(solve._writers) == set(subsets)
    fresh = solve.fresh()
    for subset in subsets:
        problem = solve.problem(q, v, references, subset)
        prepared, lazy = solve.row_writer(problem), fresh.row_writer(problem)
        if lazy is None:
            assert prepared is None
            continue
        assert prepared[1:] == lazy[1:]      # level names and structure
        for writer in (prepared[0], lazy[0]):
            writer.write(*solve._tick_arrays(problem))
        for r in range(lazy[0].num_levels):
            for a, b in zip(prepared[0].level(r)[1:], lazy[0].level(r)[1:]):
                np.testing.assert_array_equal(a, b)


def test_the_mass_matrix_in_either_memory_order(robot):
    """pydrake hands M over column-major; the writer reads it through its strides, and a
    row-major copy gives the same rows."""
    _, writer, arrays = written_tick(robot, "full", seed=6)
    assert arrays[0].flags.f_contiguous and not arrays[0].flags.c_contiguous
    writer.write(*arrays)
    column_major = [writer.level(r) for r in range(writer.num_levels)]
    tau_column_major = writer.torques(np.ones(writer.num_variables))
    arrays[0] = np.ascontiguousarray(arrays[0])
    writer.write(*arrays)
    for r, level in enumerate(column_major):
        for a, b in zip(level[1:], writer.level(r)[1:]):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(writer.torques(np.ones(writer.num_variables)), tau_column_major)
    for bad in (arrays[0][:-1], arrays[0].ravel()):
        arrays[0] = bad
        with pytest.raises(ValueError, match="M must be nv x nv"):
            writer.write(*arrays)
