"""Hierarchies as data (hid_drake.hierarchy) and the two formulations (Sect. II-C)."""

from __future__ import annotations

import numpy as np
import pytest

from hid_drake.hierarchy import PRESETS, Hierarchy, build_levels, load_hierarchy
from hid_drake.robots import load_robot_description, make_robot_plant, standing_state
from hid_drake.systems import HierarchicalInverseDynamicsController
from hid_drake.tasks import Momentum
from hid_drake.yaml_config import ConfigError
from task_problems import make_problem  # tests/ is on sys.path (rootdir-less test modules)


@pytest.fixture(scope="module")
def robot():
    from hid_drake.model import WholeBodyModel
    description = load_robot_description("sarcos_lower_body")
    plant, _ = make_robot_plant(description)
    return description, plant, WholeBodyModel(plant, description.contacts)


def level_sizes(levels):
    return [(lv.name, 0 if lv.B is None else lv.B.shape[0], 0 if lv.A is None else lv.A.shape[0])
            for lv in levels]


def test_all_presets_load():
    for name in PRESETS:
        hierarchy = load_hierarchy(name)
        assert hierarchy.levels and hierarchy.name == name


def test_table2_sizes_match_the_paper(robot):
    """Table II, decomposed layout, double support: 32 variables; level 1:
    6 + 12 equalities and 28 + 8 + 8 inequalities, plus the 2 x 8 yaw rows of
    the soles' contact wrench cones that the preset adds to the paper's friction
    cones (FrictionCone.yaw_moment_bounds); level 2: 6 + 20 + 12 equalities and
    28 inequalities."""
    description, plant, model = robot
    x = standing_state(plant, description)
    problem = make_problem(model, x[:plant.num_positions()], x[plant.num_positions():])
    levels = build_levels(load_hierarchy("table2_balance"), problem)
    assert problem.layout.size == 32
    assert level_sizes(levels) == [("physical_consistency", 18, 28 + 8 + 8 + 16), ("balance", 38, 28)]
    # Full layout: 46 variables and Eq. 12 (14 more equalities) joins level 1.
    full = make_problem(model, x[:plant.num_positions()], x[plant.num_positions():], formulation="full")
    levels_full = build_levels(load_hierarchy("table2_balance"), full)
    assert full.layout.size == 46
    assert level_sizes(levels_full) == [("physical_consistency", 32, 28 + 8 + 8 + 16), ("balance", 38, 28)]


def test_table3_sizes_match_the_paper(robot):
    description, plant, model = robot
    x = standing_state(plant, description)
    problem = make_problem(model, x[:plant.num_positions()], x[plant.num_positions():])
    levels = build_levels(load_hierarchy("table3_tracking"), problem)
    assert [s[1:] for s in level_sizes(levels)] == [(6, 0), (12, 28), (3, 8 + 8 + 28), (20, 0), (12, 0)]


def test_table1_drops_eq12_in_the_decomposed_layout():
    description = load_robot_description("humanoid25")
    plant, _ = make_robot_plant(description)
    from hid_drake.model import WholeBodyModel
    model = WholeBodyModel(plant, description.contacts)
    x = standing_state(plant, description)
    q, v = x[:plant.num_positions()], x[plant.num_positions():]
    decomposed = build_levels(load_hierarchy("table1_stepping"), make_problem(model, q, v))
    full = build_levels(load_hierarchy("table1_stepping"), make_problem(model, q, v, formulation="full"))
    assert len(full) == len(decomposed) + 1
    assert level_sizes(full)[0] == ("actuated_dynamics", 25, 0)
    # The reading of Table I: CoM 4, swing foot 5, posture 6, regularizer 7 (the YAML says
    # why); the swing-foot level has rows only in single support (an empty level is dropped).
    assert [s[0] for s in level_sizes(decomposed)] == [
        "physical_consistency", "contact_forces_and_joint_limits", "center_of_mass", "posture", "regularizer"]
    single = build_levels(load_hierarchy("table1_stepping"),
                          make_problem(model, q, v, contacts=("left_foot",)))
    sizes = {name: (neq, nin) for name, neq, nin in level_sizes(single)}
    assert sizes["swing_foot"] == (6, 0)
    assert sizes["regularizer"] == (6, 0)      # one regularized wrench
    # friction pyramid (4) + the sole's yaw rows (8) + its minimum normal force (1) + normal
    # force limit (1) per contact, 2 x 25 joint acceleration bounds
    assert sizes["contact_forces_and_joint_limits"] == (0, 14 + 50)


def test_yaml_round_trip_and_user_file(tmp_path):
    from pydrake.common.yaml import yaml_dump_typed
    hierarchy = load_hierarchy("table2_balance")
    path = tmp_path / "mine.yaml"
    config = hierarchy.to_config()
    config.levels[1].tasks[1].kp_linear = [1.0, 2.0, 3.0]
    path.write_text(yaml_dump_typed(config))
    mine = load_hierarchy(str(path))
    momentum = mine.find(Momentum)[0].task
    np.testing.assert_array_equal(momentum._kp, [1.0, 2.0, 3.0])
    assert mine.task_names() == hierarchy.task_names()


@pytest.mark.parametrize("text, match", [
    ("name: a\n", "levels: a hierarchy needs a non-empty 'levels' list"),
    ("levels: []\n", "levels: a hierarchy needs a non-empty 'levels' list"),
    ("levels:\n  - {name: a, tasks: []}\n", r"levels\[0\].tasks: level 'a' has no tasks"),
    ("levels:\n  - tasks: [!teleport {}]\n", r"levels\[0\].tasks\[0\]: unknown tag '!teleport'"),
    ("levels:\n  - tasks: [!momentum {kp: 3}]\n", r"unknown key 'kp' in levels\[0\].tasks\[0\]; valid: "),
    ("levels:\n  - tasks: [!friction_cone {friction_coefficient: -1}]\n",
     r"levels\[0\].tasks\[0\].friction_coefficient: friction_cone: "),
    ("levels:\n  - tasks: [!posture {weight: 0}]\n", r"levels\[0\].tasks\[0\].weight: weight must be "
                                                     "a positive number, got 0.0"),
    ("levels:\n  - {name: a, extra: 1, tasks: [!posture {}]}\n",
     r"unknown key 'extra' in levels\[0\]; valid: name, tasks"),
    ("levels:\n  - tasks: [{kp_joint: 1}]\n", r"levels\[0\].tasks\[0\]: needs a tag saying which it is"),
    ("levels:\n  - tasks: [!posture {kp_joint: abc}]\n", r"levels\[0\].tasks\[0\].kp_joint: expected a number"),
])
def test_bad_hierarchies_raise_with_the_location(text, match):
    with pytest.raises(ConfigError, match=match):
        Hierarchy.from_yaml(data=text)


def test_a_gain_is_one_number_or_a_list_and_an_integer_is_a_number():
    hierarchy = Hierarchy.from_yaml(data="levels:\n  - tasks: [!posture {kp_joint: 20, kd_joint: [1, 2.5]}]\n")
    posture = hierarchy.levels[0].tasks[0].task
    assert posture.kp_joint == 20.0 and isinstance(posture.kp_joint, float)
    assert posture.kd_joint == [1.0, 2.5]


def test_an_older_hierarchy_file_names_the_tag_that_replaced_type(tmp_path):
    path = tmp_path / "old.yaml"
    path.write_text("levels:\n  - tasks:\n      - !newton_euler {}\n      - {type: posture, kp_joint: 3}\n")
    with pytest.raises(ConfigError, match=r"old.yaml:4: levels\[0\].tasks\[1\]: a task's type is its tag "
                                          r"now: '- !posture \{...\}' \(was 'type: posture'\)"):
        load_hierarchy(str(path))


def test_unknown_preset_raises():
    with pytest.raises(ValueError, match="unknown hierarchy"):
        load_hierarchy("table4")


@pytest.mark.parametrize("hierarchy", ["table2_balance", "table3_tracking"])
def test_full_and_decomposed_give_the_same_solution(robot, hierarchy):
    """Sect. II-C: eliminating τ with Eq. (14) does not change the optimum."""
    description, plant, _ = robot
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    nominal = np.array([description.standing_joint_positions[n] for n in names])
    controllers = {f: HierarchicalInverseDynamicsController(
        plant, description.contacts, hierarchy, formulation=f, nominal_joint_positions=nominal)
        for f in ("full", "decomposed")}
    rng = np.random.default_rng(7)
    nq = plant.num_positions()
    for trial in range(4):
        x = standing_state(plant, description)
        x[nq:] = rng.normal(scale=0.1, size=plant.num_velocities())
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, x)
        com = plant.CalcCenterOfMassPositionInWorld(context)
        com_ref = np.concatenate([com + rng.uniform(-0.03, 0.03, 3), np.zeros(6)])
        out = {}
        for f, controller in controllers.items():
            refs = controller.default_references(com_ref)
            solution = controller.inverse_dynamics().solve(x[:nq], x[nq:], refs)
            assert solution.hqp.success, solution.hqp.status
            out[f] = (solution.tau, solution.qdd, solution.contact_wrenches)
        # Tolerances are the QP backend's accuracy on the weakly penalized
        # internal force between the feet (~1e-4 of the robot's weight).
        for a, b, what, tol in zip(out["full"], out["decomposed"], ("tau", "qdd", "wrench"),
                                   (0.05, 2e-3, 0.05)):
            np.testing.assert_allclose(a, b, atol=tol, err_msg=f"{hierarchy} trial {trial}: {what}")


def _perturbed_state(plant, description, rng):
    x = standing_state(plant, description).copy()
    nq = plant.num_positions()
    x[nq:] = 0.3 * rng.standard_normal(plant.num_velocities())
    x[7:nq] += 0.05 * rng.standard_normal(nq - 7)
    x[0:4] += 0.02 * rng.standard_normal(4)  # tilted base (normalized by the model)
    return x


def _weighted_rows(level):
    """(V A, V a, W B, W b) of a level (weights None = already weighted)."""
    out = []
    for M, v, w in ((level.A, level.a, level.inequality_weights),
                    (level.B, level.b, level.equality_weights)):
        if M is None:
            out += [None, None]
        elif w is None:
            out += [np.asarray(M), np.asarray(v)]
        else:
            out += [np.asarray(w)[:, None] * M, np.asarray(w) * v]
    return out


def _assert_levels_equal(fast, reference):
    assert [lv.name for lv in fast] == [lv.name for lv in reference]
    for a, b in zip(fast, reference):
        assert a.inequality_weights is None and a.equality_weights is None  # folded in
        for field, x, y in zip(("VA", "Va", "WB", "Wb"), _weighted_rows(a), _weighted_rows(b)):
            assert (x is None) == (y is None), field
            if x is not None:
                assert x.shape == y.shape, field
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * (1 + np.abs(y).max()))


def stacked_levels(hierarchy, problem):
    """Reference assembly: stack every task's rows() with its weights (no in-place writing)."""
    from hid_drake.hierarchy import _levels_spec
    from hid_drake.hqp import Level
    from hid_drake.tasks import EQUALITY
    levels = []
    for spec in _levels_spec(hierarchy, problem.layout):
        parts = {True: ([], [], []), False: ([], [], [])}
        for entry in spec.tasks:
            if not entry.task.applies_to(problem.layout):
                continue
            M, v = entry.task.rows(problem)
            if M.shape[0]:
                rows, vecs, weights = parts[entry.task.kind == EQUALITY]
                rows.append(M), vecs.append(v)
                weights.append(entry.weight * entry.task.row_weights(problem, M.shape[0]))
        (Ar, av, aw), (Br, bv, bw) = parts[False], parts[True]
        if not Ar and not Br:
            continue
        stack = lambda xs, f: f(xs) if xs else None  # noqa: E731
        levels.append(Level(A=stack(Ar, np.vstack), a=stack(av, np.concatenate),
                            B=stack(Br, np.vstack), b=stack(bv, np.concatenate),
                            inequality_weights=stack(aw, np.concatenate),
                            equality_weights=stack(bw, np.concatenate), name=spec.name))
    return levels


@pytest.mark.parametrize("formulation", ["decomposed", "full"])
def test_in_place_levels_equal_the_stacked_reference(robot, formulation):
    """build_levels (tasks write into preallocated level matrices) == stacking every
    task's rows() in the test, for every preset, contact situation and task option."""
    from hid_drake.tasks import SwingFootReference, TaskProblem
    description, plant, model = robot
    rng = np.random.default_rng(3)
    extra = Hierarchy.from_yaml(data=(
        "levels:\n"
        "  - tasks: [!contact_constraint {velocity_gain: 2.0},\n"
        "            !friction_cone {min_normal_force: 5.0, weight: 3.0},\n"
        "            !torque_limits {limit_fraction: 0.5}]\n"
        "  - tasks: [!momentum {form: force, vertical_weight: 2.0, angular_weight: 0.5},\n"
        "            !center_of_mass {form: kinematic}, !center_of_mass {form: force},\n"
        "            !swing_foot {}, !joint_acceleration_limits {max_acceleration: 10.0},\n"
        "            !contact_wrench_regularizer {normal_share: false}]\n"))
    hierarchies = [load_hierarchy(name) for name in PRESETS] + [extra]
    nq = plant.num_positions()
    for contacts in [("left_foot", "right_foot"), ("right_foot",), ("left_foot",), ()]:
        for _ in range(3):
            x = _perturbed_state(plant, description, rng)
            base = make_problem(model, x[:nq], x[nq:], formulation=formulation, contacts=contacts)
            refs = base.references
            refs.joint_positions = 0.1 * rng.standard_normal(model.num_actuators)
            refs.base_position = base.base_position + 0.01
            refs.swing_feet = {"left_foot": SwingFootReference(
                position=np.array([0.0, 0.1, 0.05]), rotation=np.eye(3), velocity=np.ones(6))}
            for hierarchy in hierarchies:
                def problem():
                    return TaskProblem(base.quantities, model, base.layout, refs,
                                       base.base_position, base.base_rotation)
                fast = build_levels(hierarchy, problem())
                _assert_levels_equal(fast, stacked_levels(hierarchy, problem()))


def test_a_custom_task_writes_rows_and_overriding_rows_is_an_error(robot):
    """One row protocol: a task of one's own implements num_rows and write_rows;
    a class that overrides rows() is refused when the hierarchy is built."""
    from dataclasses import dataclass
    from hid_drake.hierarchy import LevelSpec, TaskEntry
    from hid_drake.tasks import NewtonEuler

    @dataclass(frozen=True)
    class Scaled(NewtonEuler):
        def write_rows(self, problem, B, b):
            super().write_rows(problem, B, b)
            B *= 2.0
            b *= 2.0

    description, plant, model = robot
    x = standing_state(plant, description)
    problem = make_problem(model, x[:plant.num_positions()], x[plant.num_positions():])
    level, = build_levels(Hierarchy("custom", [LevelSpec("l", [TaskEntry(Scaled())])]), problem)
    B, b = NewtonEuler().rows(problem)
    np.testing.assert_array_equal(level.B, 2.0 * B)
    np.testing.assert_array_equal(level.b, 2.0 * b)

    class RowsOnly(NewtonEuler):
        def rows(self, problem):
            return super().rows(problem)

    with pytest.raises(ValueError, match="write_rows"):
        TaskEntry(RowsOnly())


def test_duplicate_level_names_raise():
    with pytest.raises(ValueError, match="unique"):
        Hierarchy.from_yaml(data="levels:\n  - {name: a, tasks: [!posture {}]}\n"
                                 "  - {name: a, tasks: [!posture {}]}\n")


def _hierarchy_file(tmp_path, weight_text):
    text = (f"name: mine\n"
            f"levels:\n"
            f"  - name: physics\n"
            f"    tasks:\n"
            f"      - !newton_euler {{}}\n"
            f"  - name: motion\n"
            f"    tasks:\n"
            f"      - !posture {{}}\n"
            f"      - !momentum\n"
            f"        weight: {weight_text}\n")
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("weight_text, shown", [
    (".nan", "expected a number, got '.nan'"), ("-1.0", "weight must be a positive number, got -1.0"),
    ("0", "weight must be a positive number, got 0.0"), ("heavy", "expected a number, got 'heavy'")])
def test_a_bad_task_weight_names_file_line_and_key(tmp_path, weight_text, shown):
    path = _hierarchy_file(tmp_path, weight_text)
    weight_line = 10   # the file's 10th line holds the weight
    assert path.read_text().splitlines()[weight_line - 1].strip().startswith("weight:")
    with pytest.raises(ValueError) as error:
        load_hierarchy(str(path))
    message = str(error.value)
    assert message.startswith(f"{path}:{weight_line}: levels[1].tasks[1].weight: "), message
    assert shown in message


def test_an_unknown_task_type_in_a_file_names_its_line_and_the_closest_type(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text("levels:\n  - tasks:\n      - !newton_euler {}\n"
                    "      - !posturee {}\n")
    with pytest.raises(ValueError, match=r"typo.yaml:4: levels\[0\].tasks\[1\]: unknown tag '!posturee'; "
                                         r"did you mean '!posture'"):
        load_hierarchy(str(path))
