"""Published humanoids of the ``example-robot-data`` wheel (the ``published-robots``
and ``test`` extras), configured by one YAML each in models/ and loaded from the
installed package with their URDFs unmodified.

Expected values are read from the URDF XML here (ElementTree), never from the
loader: the total mass, the joints, the sole links' poses, and for g1 the four
collision spheres of each ankle roll link that its soles are derived from.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

from pydrake.math import RigidTransform, RollPitchYaw

from hid_drake.diagrams.scenario import (
    DisturbancesScenario,
    ExperimentScenario,
    IdealActuation,
    PushScenario,
    RobotScenario,
    Scenario,
)
from hid_drake.experiments.balance import run_balance
from hid_drake.resources import models_dir
from hid_drake.robots import installed_package_folder, load_robot_description, make_robot_plant

PACKAGE = installed_package_folder("example-robot-data")
pytestmark = pytest.mark.skipif(PACKAGE is None, reason="example-robot-data is not installed "
                                "(pip install hid-drake[published-robots])")

PUBLISHED = ("g1", "talos", "icub")


def urdf_root(robot: str) -> ET.Element:
    uri = yaml.safe_load((models_dir() / f"{robot}.yaml").read_text())["urdf"]
    return ET.parse(Path(PACKAGE) / uri.split("example-robot-data/", 1)[1]).getroot()


def origin(element) -> RigidTransform:
    o = element.find("origin")
    if o is None:
        return RigidTransform()
    xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
    return RigidTransform(RollPitchYaw(rpy), xyz)


@pytest.fixture(scope="module", params=PUBLISHED)
def robot(request):
    description = load_robot_description(request.param)
    plant, instance = make_robot_plant(description)
    return request.param, description, plant, instance


def test_the_urdf_is_the_installed_one(robot):
    name, description, _, _ = robot
    assert Path(description.urdf).is_relative_to(PACKAGE)
    assert not (models_dir() / Path(description.urdf).name).exists()     # not copied


def test_mass_and_joints_are_the_urdfs(robot):
    name, description, plant, instance = robot
    root = urdf_root(name)
    context = plant.CreateDefaultContext()
    assert plant.CalcTotalMass(context, [instance]) == pytest.approx(
        sum(float(m.get("value")) for m in root.iter("mass")), rel=1e-12)
    moving = {j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"}
    actuated = {plant.get_joint_actuator(a).joint().name() for a in plant.GetJointActuatorIndices()}
    assert actuated == moving
    assert plant.num_velocities() == len(moving) + 6


def test_the_soles(robot):
    """The sole frames: for talos and icub the URDF's sole links (their fixed joints'
    origins); for g1 derived from the four collision spheres of each ankle roll link:
    at the centre of their bottoms, the support polygon their hull."""
    name, description, plant, instance = robot
    root = urdf_root(name)
    context = plant.CreateDefaultContext()
    for contact in description.contacts:
        frame = plant.GetFrameByName(contact.frame, instance)
        if name == "g1":
            link = next(l for l in root.findall("link") if l.get("name") == contact.body)
            spheres = [(origin(c).translation(), float(c.find("geometry/sphere").get("radius")))
                       for c in link.findall("collision") if c.find("geometry/sphere") is not None]
            assert len(spheres) == 4
            bottoms = np.array([p - [0.0, 0.0, r] for p, r in spheres])
            centre = (bottoms.min(axis=0) + bottoms.max(axis=0)) / 2
            X_BS = frame.GetFixedPoseInBodyFrame()
            np.testing.assert_allclose(X_BS.translation(), centre, atol=1e-12)
            np.testing.assert_allclose(X_BS.rotation().matrix(), np.eye(3), atol=1e-12)
            corners = {tuple(np.round(b[:2] - centre[:2], 9)) for b in bottoms}
            assert {tuple(np.round(c, 9)) for c in contact.support_polygon} == corners
        else:
            joint = next(j for j in root.findall("joint")
                         if j.find("child").get("link") == contact.frame)
            parent = plant.GetBodyByName(joint.find("parent").get("link"), instance)
            X_PS = frame.CalcPose(context, parent.body_frame())
            expected = origin(joint)
            np.testing.assert_allclose(X_PS.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-9)
            yaml_polygon = yaml.safe_load((models_dir() / f"{name}.yaml").read_text())[
                "contacts"][description.contact_names.index(contact.name)]["support_polygon"]
            np.testing.assert_allclose(contact.support_polygon, yaml_polygon)


def test_talos_grippers_mimic_on_fixed_joints_are_dropped():
    """TALOS's reduced model welds its finger joints but keeps their <mimic>, which
    Drake's parser refuses: the loader drops them, one note each."""
    description = load_robot_description("talos")
    mimics = [j.get("name") for j in urdf_root("talos").findall("joint")
              if j.get("type") == "fixed" and j.find("mimic") is not None]
    assert len(mimics) == 12
    notes = [n for n in description.urdf_notes if "<mimic>" in n]
    assert sorted(n.split("'")[1] for n in notes) == sorted(mimics)


@pytest.mark.slow
@pytest.mark.parametrize("name, direction_deg", [("g1", 45.0), ("talos", 135.0), ("icub", 270.0)])
def test_a_published_robot_balances_a_60_N_push(name, direction_deg):
    """60 N for 0.1 s, full chain (sensors, estimator) with ideal actuation (no
    hydraulics data for these robots): stood and settled (so no sole tilted 5 deg and no
    torque stayed at its limit 0.2 s), and no sole slid 1 mm."""
    result = run_balance(Scenario(
        robot=RobotScenario(name=name), actuation=IdealActuation(),
        experiment=ExperimentScenario(meshcat=False, duration=2.5),
        disturbances=DisturbancesScenario(pushes=[PushScenario(
            start_time=0.5, duration=0.1, force=60.0, direction_deg=direction_deg)])))
    s = result.summary
    assert s["survived"] and s["settled"] and s["survival_judged"], s["failures"]
    assert s["max_com_deviation_m"] > 0.003          # the push did move it
    assert s["max_sole_slip_m"] < 1e-3


@pytest.mark.slow
def test_icub_settles_after_a_60_N_backward_push():
    """The push after which iCub, with the presets' posture gains, still moved a hip at
    1.1 rad/s a second later: with its YAML's task parameters it settles (full chain,
    ideal actuation), no sole slides 1 mm."""
    s = run_balance(Scenario(
        robot=RobotScenario(name="icub"), actuation=IdealActuation(),
        experiment=ExperimentScenario(meshcat=False, duration=2.5),
        disturbances=DisturbancesScenario(pushes=[PushScenario(
            start_time=0.5, duration=0.1, force=60.0, direction_deg=180.0)]))).summary
    assert s["survived"] and s["settled"] and s["survival_judged"], s["failures"]
    assert s["max_com_deviation_m"] > 0.003
    assert s["max_sole_slip_m"] < 1e-3


@pytest.mark.slow
def test_icub_steps_four_steps():
    """Table I's 4 steps of 0.1 m (the `step` command's plan) on the full chain with ideal
    actuation: every step made and landed within 2 cm of its foothold, no stance sole
    slid 1 cm, nothing failed (no fall, no torque pinned at its limit)."""
    from hid_drake.experiments.stepping import run_stepping
    s = run_stepping(4, 0.1, robot=RobotScenario(name="icub"), actuation=IdealActuation(),
                     compare_formulations=False).summary
    assert s["steps_completed"] == s["steps_planned"] == 4
    assert s["survived"], s["failures"]
    assert s["max_landing_error_m"] < 0.02
    assert s["max_stance_slip_m"] < 0.01
