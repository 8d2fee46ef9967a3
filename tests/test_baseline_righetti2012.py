"""The baseline of [8] (Righetti & Schaal 2012) has [8]'s structure: physical
constraints, then the outer loop's desired accelerations (CoM PD + posture PD) held
as hard above a cost on the contact forces; no momentum task."""

from hid_drake.hierarchy import load_hierarchy
from hid_drake.tasks import CenterOfMass, ContactWrenchRegularizer, Momentum, Posture


def test_baseline_levels_follow_righetti_schaal_2012():
    levels = load_hierarchy("baseline_righetti2012").levels
    kinds = [[type(entry.task).__name__ for entry in level.tasks] for level in levels]
    assert len(levels) == 3
    assert set(kinds[0]) == {"NewtonEuler", "ContactConstraint", "TorqueLimits", "CenterOfPressure",
                             "FrictionCone"}
    motion = {type(e.task): e.task for e in levels[1].tasks}
    assert CenterOfMass in motion and Posture in motion
    assert motion[CenterOfMass].form == "kinematic"       # the CoM feedback outer loop
    assert kinds[2] == ["ContactWrenchRegularizer"]        # the force cost, strictly below
    assert isinstance(levels[2].tasks[0].task, ContactWrenchRegularizer)
    assert not any(isinstance(e.task, Momentum) for level in levels for e in level.tasks)
