"""The strict cascade against one weighted QP (Sect. V-B)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from hid_drake.cli import main as cli_main
from hid_drake.diagrams.controller import make_hid_controller
from hid_drake.diagrams.scenario import ControllerScenario, ExperimentScenario, Scenario
from hid_drake.experiments.compare import (
    compare_formulations,
    save_hierarchy,
    task_violations,
    weighted_hierarchy,
    task_problem,
)
from hid_drake.hierarchy import load_hierarchy
from hid_drake.robots import load_robot_description, make_robot_plant, standing_positions

CONSTRAINTS = {"newton_euler", "torque_limits", "contact_constraint", "center_of_pressure",
               "friction_cone", "joint_acceleration_limits"}


def _preset_levels(name):
    import importlib.resources
    text = (importlib.resources.files("hid_drake") / "hierarchies" / f"{name}.yaml").read_text()
    levels = dict((k.value, v) for k, v in yaml.compose(text).value)["levels"]
    return [[task.tag.lstrip("!") for task in dict((k.value, v) for k, v in level.value)["tasks"].value]
            for level in levels.value]


def test_weighted_hierarchy_encodes_the_priorities_in_the_weights(tmp_path):
    """Table III read independently from its YAML: a task of priority i of 5 gets
    1e3^(4 - i); the physical constraints form the hard first level."""
    levels = _preset_levels("table3_tracking")
    weighted = weighted_hierarchy("table3_tracking", priority_ratio=1e3)
    hard, soft = weighted.levels
    assert {e.name for e in hard.tasks} == CONSTRAINTS
    expected = {t: 1e3 ** (len(levels) - 1 - i) for i, level in enumerate(levels) for t in level
                if t not in CONSTRAINTS}
    assert {e.name: e.weight for e in soft.tasks} == pytest.approx(expected)
    # all soft: one level, Newton-Euler (priority 1 of 5) weighted 1e12
    (single,) = weighted_hierarchy("table3_tracking", 1e3, hard_constraints=False).levels
    assert {e.name: e.weight for e in single.tasks}["newton_euler"] == pytest.approx(1e12)
    # written as YAML it loads back the same
    path = save_hierarchy(weighted, tmp_path / "w.yaml")
    assert load_hierarchy(str(path)).to_dict() == weighted.to_dict()
    with pytest.raises(ValueError):
        weighted_hierarchy("table3_tracking", priority_ratio=0.5)


def test_newton_euler_violation_against_drake():
    """At a perturbed solution y the Newton-Euler violation equals the base rows of
    M qdd + C v - tau_g - sum J_i^T lambda_i computed with Drake's own functions."""
    scenario = Scenario(controller=ControllerScenario(hierarchy="table3_tracking"),
                        experiment=ExperimentScenario(meshcat=False))
    description = load_robot_description(scenario.robot.name)
    controller = make_hid_controller(scenario, description)
    plant, _ = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    q = standing_positions(plant, description)
    v = 0.1 * rng.standard_normal(plant.num_velocities())
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    com = np.concatenate([plant.CalcCenterOfMassPositionInWorld(context), np.zeros(6)])
    references = controller.default_references(com, q)
    solution = controller.inverse_dynamics().solve(q, v, references)
    layout, result, quantities = solution.layout, solution.hqp, solution.quantities
    y = result.y + 0.5 * rng.standard_normal(result.y.size)
    problem = task_problem(controller, quantities, layout, references)
    violation = task_violations(controller.hierarchy, problem, y)["newton_euler"]

    qdd, wrenches = y[layout.qdd], y[layout.wrench]
    generalized = plant.CalcMassMatrix(context) @ qdd + plant.CalcBiasTerm(context) \
        - plant.CalcGravityGeneralizedForces(context)
    for i, c in enumerate(description.contacts):
        from pydrake.multibody.tree import JacobianWrtVariable
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV,
                                              plant.GetFrameByName(c.frame), np.zeros(3),
                                              plant.world_frame(), plant.world_frame())
        f, m = wrenches[6 * i:6 * i + 3], wrenches[6 * i + 3:6 * i + 6]
        generalized -= J[3:].T @ f + J[:3].T @ m
    base = plant.GetBodyByName(description.floating_base_body).floating_velocities_start_in_v()
    expected = np.linalg.norm(generalized[base:base + 6])
    assert violation == pytest.approx(expected, rel=1e-9)
    assert expected > 1.0  # the perturbation really violates it


@pytest.mark.slow  # four closed-loop runs and their replays: ~100 s
def test_short_comparison_cascade_is_strict_weighted_is_soft():
    """The ideal loop, explicitly: the two formulations alone (the CLI's default is
    the full chain)."""
    summary = compare_formulations(short=True, replay_stride=25, ideal_loop=True)
    assert summary["loop"] == "ideal_loop"
    for case in ("push", "tracking"):
        c = summary["cases"][case]
        for label in ("cascade", "weighted"):
            assert c[label]["survived"], (case, label)
            assert c[label]["controller_tick_ms"]["mean"] > 0
            assert c[label]["controller_tick_cpu_ms"]["mean"] > 0
            # the hard physics holds in both
            assert c[label]["task_violation_max"]["newton_euler"] < 1e-6
            assert c[label]["task_violation_max"]["contact_constraint"] < 1e-6
        # the cascade meets its priority-3 CoM task exactly; the weighted QP trades a
        # little of it for the lower priorities (posture, regularizer)
        cascade, weighted = c["cascade"]["task_violation_mean"], c["weighted"]["task_violation_mean"]
        assert cascade["center_of_mass"] < 1e-8
        assert weighted["center_of_mass"] > cascade["center_of_mass"]
        assert c["replay_ticks"] >= 10
    json.dumps({k: v for k, v in summary.items() if k != "series"})


def test_cli_rejects_bad_compare_options(tmp_path, capsys):
    assert cli_main(["compare", "--priority-ratio", "0.5", "--output-dir", str(tmp_path)]) == 2
    assert "--priority-ratio" in capsys.readouterr().err
    assert cli_main(["compare", "--hierarchy", "nope", "--output-dir", str(tmp_path)]) == 2
