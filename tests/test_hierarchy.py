"""Hierarchies as data (hid_drake.hierarchy) and the two formulations (Sect. II-C)."""

from __future__ import annotations

import numpy as np
import pytest

from hid_drake.hierarchy import PRESETS, Hierarchy, build_levels, load_hierarchy
from hid_drake.robots import load_robot_description, make_robot_plant, standing_state
from hid_drake.systems import HierarchicalInverseDynamicsController
from hid_drake.tasks import Momentum
from test_tasks import make_problem  # tests/ is on sys.path (rootdir-less test modules)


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
    6 + 12 equalities and 28 + 8 + 8 inequalities; level 2: 6 + 20 + 12
    equalities and 28 inequalities."""
    description, plant, model = robot
    x = standing_state(plant, description)
    problem = make_problem(model, x[:plant.num_positions()], x[plant.num_positions():])
    levels = build_levels(load_hierarchy("table2_balance"), problem)
    assert problem.layout.size == 32
    assert level_sizes(levels) == [("physical_consistency", 18, 44), ("balance", 38, 28)]
    # Full layout: 46 variables and Eq. 12 (14 more equalities) joins level 1.
    full = make_problem(model, x[:plant.num_positions()], x[plant.num_positions():], formulation="full")
    levels_full = build_levels(load_hierarchy("table2_balance"), full)
    assert full.layout.size == 46
    assert level_sizes(levels_full) == [("physical_consistency", 32, 44), ("balance", 38, 28)]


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
    # Single support: one contact fewer, the swing-foot task appears.
    single = build_levels(load_hierarchy("table1_stepping"),
                          make_problem(model, q, v, contacts=("left_foot",)))
    assert single[-1].B.shape[0] == 6 + 6  # swing foot + one regularized wrench


def test_yaml_round_trip_and_user_file(tmp_path):
    hierarchy = load_hierarchy("table2_balance")
    import yaml
    path = tmp_path / "mine.yaml"
    data = hierarchy.to_dict()
    data["levels"][1]["tasks"][1]["kp_linear"] = [1.0, 2.0, 3.0]
    path.write_text(yaml.safe_dump(data))
    mine = load_hierarchy(str(path))
    momentum = mine.find(Momentum)[0].task
    np.testing.assert_array_equal(momentum._kp, [1.0, 2.0, 3.0])
    assert mine.task_names() == hierarchy.task_names()


@pytest.mark.parametrize("data, match", [
    ({}, "levels"),
    ({"levels": []}, "levels"),
    ({"levels": [{"name": "a", "tasks": []}]}, "no tasks"),
    ({"levels": [{"name": "a", "tasks": [{"type": "teleport"}]}]}, "unknown task type"),
    ({"levels": [{"name": "a", "tasks": [{"type": "momentum", "kp": 3}]}]}, "unknown parameters"),
    ({"levels": [{"name": "a", "tasks": [{"type": "friction_cone", "friction_coefficient": -1}]}]},
     "friction_coefficient"),
    ({"levels": [{"name": "a", "tasks": [{"type": "posture", "weight": 0}]}]}, "weight"),
    ({"levels": [{"name": "a", "extra": 1, "tasks": [{"type": "posture"}]}]}, "unknown keys"),
])
def test_bad_hierarchies_raise_with_the_location(data, match):
    with pytest.raises(ValueError, match=match):
        Hierarchy.from_dict(data, source="test.yaml")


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
            tau, qdd, wrenches, layout, result, _ = controller.solve(x[:nq], x[nq:], refs)
            assert result.success, result.status
            out[f] = (tau, qdd, wrenches)
        # Tolerances are the QP backend's accuracy on the weakly penalized
        # internal force between the feet (~1e-4 of the robot's weight).
        for a, b, what, tol in zip(out["full"], out["decomposed"], ("tau", "qdd", "wrench"),
                                   (0.05, 2e-3, 0.05)):
            np.testing.assert_allclose(a, b, atol=tol, err_msg=f"{hierarchy} trial {trial}: {what}")
