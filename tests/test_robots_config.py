"""A user's own robot by configuration: a URDF as published plus one YAML.

The third shipped robot, mini_biped, is such a URDF (no transmissions, no sole
frames, package:// URIs of its own package, one .obj visual mesh). Expected
values come from the URDF text itself (parsed here with ElementTree) or from
the leg geometry by hand, never from the loader's output.
"""

import math
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

from pydrake.geometry import Sphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    RobotScenario,
    Scenario,
)
from hid_drake.experiments.balance import run_balance
from hid_drake.resources import models_dir
from hid_drake.robots import (
    PACKAGE_PATH_ENV,
    SOLE_POINT_RADIUS,
    add_robot,
    load_robot_description,
    make_robot_plant,
    standing_positions,
)

URDF = models_dir() / "mini_biped" / "mini_biped.urdf"
THIGH = SHANK = 0.30
HIP_DROP, ANKLE_TO_SOLE = 0.08, 0.06       # pelvis origin -> hip axes; ankle axes -> sole plane
FOOT_X, FOOT_Y = (-0.08, 0.12), 0.05       # sole extent in the foot frame


def urdf_tree():
    return ET.parse(URDF).getroot()


def yaml_data():
    data = yaml.safe_load((models_dir() / "mini_biped.yaml").read_text())
    data["urdf"] = str(URDF)
    data["packages"] = {"mini_biped": str(URDF.parent)}
    return data


def write(tmp_path, data, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def mini():
    d = load_robot_description("mini_biped")
    plant, mi = make_robot_plant(d)
    return d, plant, mi


def test_the_urdf_is_a_published_style_urdf():
    root = urdf_tree()
    assert root.find("transmission") is None
    assert not any("sole" in link.get("name") for link in root.iter("link"))
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert meshes == ["package://mini_biped/meshes/torso.obj"]


def test_actuators_from_yaml_with_urdf_effort_limits(mini):
    d, plant, mi = mini
    efforts = {j.get("name"): float(j.find("limit").get("effort"))
               for j in urdf_tree().iter("joint") if j.get("type") == "revolute"}
    assert len(efforts) == 12
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(mi)]
    assert {a.joint().name(): a.effort_limit() for a in actuators} == efforts
    assert all(a.name() == a.joint().name() for a in actuators)


def test_sole_frames_computed_from_the_foot_spheres(mini):
    d, plant, mi = mini
    context = plant.CreateDefaultContext()
    for contact, side in zip(d.contacts, "lr"):
        frame = plant.GetFrameByName(contact.frame)
        assert frame.body().name() == f"{side}_foot"
        X_FS = frame.CalcPose(context, plant.GetBodyByName(f"{side}_foot").body_frame())
        # centre of the four sphere bottoms, on the sole plane, axes of the foot
        np.testing.assert_allclose(X_FS.translation(), [np.mean(FOOT_X), 0.0, -ANKLE_TO_SOLE],
                                   atol=1e-12)
        np.testing.assert_allclose(X_FS.rotation().matrix(), np.eye(3), atol=1e-12)
        half = (FOOT_X[1] - FOOT_X[0]) / 2
        corners = {(sx * half, sy * FOOT_Y) for sx in (-1, 1) for sy in (-1, 1)}
        got = {tuple(np.round(p, 12)) for p in contact.support_polygon}
        assert got == corners
        x, y = contact.support_polygon.T
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0   # CCW


def test_standing_base_position_by_forward_kinematics(mini):
    """Pelvis level, hip -0.25, knee 0.5, ankle -0.25: the ankle is under the hip,
    the sole plane 0.6 cos(0.25) + 0.08 + 0.06 below the pelvis origin."""
    d, plant, _ = mini
    expected_z = HIP_DROP + (THIGH + SHANK) * math.cos(0.25) + ANKLE_TO_SOLE
    expected_x = -np.mean(FOOT_X)          # sole centres' midpoint at the origin
    np.testing.assert_allclose(d.standing_base_position, [expected_x, 0.0, expected_z], atol=1e-12)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, standing_positions(plant, d))
    for c in d.contacts:
        X_WS = plant.GetFrameByName(c.frame).CalcPoseInWorld(context)
        assert abs(X_WS.translation()[2]) < 1e-12
        assert X_WS.rotation().matrix()[2, 2] == pytest.approx(1.0, abs=1e-12)


def test_base_position_override_is_checked(tmp_path, mini):
    d, _, _ = mini
    data = yaml_data()
    data["standing_pose"]["base_position"] = (d.standing_base_position + [0, 0, 0.0005]).tolist()
    assert load_robot_description(write(tmp_path, data)).standing_base_position[2] == \
        pytest.approx(d.standing_base_position[2] + 0.0005)
    data["standing_pose"]["base_position"] = [0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="standing_pose.base_position.*soles on the ground"):
        load_robot_description(write(tmp_path, data))


def test_tilted_soles_are_rejected(tmp_path):
    data = yaml_data()
    data["standing_pose"]["joint_positions"]["l_ankle_pitch"] = 0.0
    with pytest.raises(ValueError, match="left_foot.*tilted 14.3"):
        load_robot_description(write(tmp_path, data))


def test_missing_package_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.delenv(PACKAGE_PATH_ENV, raising=False)
    data = yaml_data()
    del data["packages"]
    path = write(tmp_path, data)
    with pytest.raises(ValueError, match=r"package 'mini_biped' \(package://mini_biped/meshes/"
                                         r"torso.obj\).*--package mini_biped=.*HID_DRAKE_PACKAGE_PATH"):
        load_robot_description(path)
    # the same YAML with the package from the environment or the argument
    monkeypatch.setenv(PACKAGE_PATH_ENV, f"mini_biped={URDF.parent}")
    assert load_robot_description(path).package_paths["mini_biped"] == str(URDF.parent)
    monkeypatch.delenv(PACKAGE_PATH_ENV)
    d = load_robot_description(path, packages={"mini_biped": str(URDF.parent)})
    assert make_robot_plant(d)[0].num_actuators() == 12


def test_package_folder_must_exist(tmp_path):
    data = yaml_data()
    data["packages"] = {"mini_biped": str(tmp_path / "nowhere")}
    with pytest.raises(ValueError, match="packages: package 'mini_biped'.*not a folder"):
        load_robot_description(write(tmp_path, data))


def test_effort_limits_override_and_default(tmp_path):
    text = URDF.read_text().replace('effort="60"', 'effort="0"')   # the ankle rolls lose theirs
    (tmp_path / "bot.urdf").write_text(text)
    data = yaml_data()
    data["urdf"] = "bot.urdf"
    data["actuators"] = {"all_joints": True, "effort_limits": {"l_knee": 99.0}}
    with pytest.raises(ValueError, match="'l_ankle_roll' has no effort limit.*default_effort_limit"):
        load_robot_description(write(tmp_path, data))
    data["actuators"]["default_effort_limit"] = 42.0
    plant, mi = make_robot_plant(load_robot_description(write(tmp_path, data)))
    limits = {plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i).effort_limit()
              for i in plant.GetJointActuatorIndices(mi)}
    assert limits["l_knee"] == 99.0 and limits["r_knee"] == 150.0
    assert limits["l_ankle_roll"] == limits["r_ankle_roll"] == 42.0


def test_actuator_joint_list_and_unknown_joint(tmp_path):
    data = yaml_data()
    data["actuators"] = {"joints": ["l_knee", "l_hip_pich"]}
    with pytest.raises(ValueError, match="'l_hip_pich'.*did you mean 'l_hip_pitch'"):
        load_robot_description(write(tmp_path, data))
    data["actuators"] = {"joints": ["l_knee", "r_knee"]}
    d = load_robot_description(write(tmp_path, data))
    plant, mi = make_robot_plant(d)
    assert [plant.get_joint_actuator(i).joint().name()
            for i in plant.GetJointActuatorIndices(mi)] == ["l_knee", "r_knee"]


def test_urdf_with_transmissions_keeps_its_actuators(tmp_path):
    data = yaml.safe_load((models_dir() / "sarcos_lower_body.yaml").read_text())
    data["urdf"] = str(models_dir() / data["urdf"])
    data["actuators"] = {"all_joints": True}
    plant, _ = make_robot_plant(load_robot_description(write(tmp_path, data)))
    assert plant.num_actuators() == 14
    assert sorted(plant.get_joint_actuator(i).effort_limit()
                  for i in plant.GetJointActuatorIndices())[0] == 100.0   # the URDF's ankles


def test_sole_frame_from_body_and_pose(tmp_path):
    data = yaml_data()
    data["contacts"][0] = {"name": "left_foot", "body": "l_foot", "frame": "l_sole",
                           "pose": {"xyz": [0.02, 0.0, -0.06], "rpy": [0.0, 0.0, 0.0]},
                           "support_polygon": [[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05],
                                               [0.1, -0.05]]}
    d = load_robot_description(write(tmp_path, data))
    plant, _ = make_robot_plant(d)
    frame = plant.GetFrameByName("l_sole")
    X = frame.CalcPose(plant.CreateDefaultContext(), plant.GetBodyByName("l_foot").body_frame())
    np.testing.assert_allclose(X.translation(), [0.02, 0.0, -0.06])
    # the same frame as the computed one on the other foot, mirrored
    np.testing.assert_allclose(d.standing_base_position,
                               load_robot_description("mini_biped").standing_base_position,
                               atol=1e-12)


def test_unknown_robot_key_and_frame_suggest_closest(tmp_path):
    data = yaml_data()
    data["contact"] = data.pop("contacts")
    with pytest.raises(ValueError, match=r"robot.yaml:\d+: unknown key 'contact'; did you mean "
                                         r"'contacts'"):
        load_robot_description(write(tmp_path, data))
    data = yaml_data()
    data["contacts"][0] = {"name": "left_foot", "body": "l_fot"}
    with pytest.raises(ValueError, match="contacts\\[0\\].*'l_fot'.*did you mean 'l_foot'"):
        load_robot_description(write(tmp_path, data))


def write_stl(path, size=0.02):
    """A binary STL tetrahedron."""
    v = np.array([[0, 0, 0], [size, 0, 0], [0, size, 0], [0, 0, size]], dtype=float)
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(faces)))
        for face in faces:
            f.write(struct.pack("<3f", 0, 0, 0))
            for i in face:
                f.write(struct.pack("<3f", *v[i]))
            f.write(b"\0\0")


def stl_robot(tmp_path):
    """mini_biped with STL collision meshes on the feet and an STL visual on the pelvis."""
    (tmp_path / "meshes").mkdir()
    write_stl(tmp_path / "meshes" / "foot.stl")
    root = urdf_tree()
    for link in root.iter("link"):
        if link.get("name").endswith("_foot"):
            for c in link.findall("collision"):
                link.remove(c)
            collision = ET.SubElement(link, "collision")
            geometry = ET.SubElement(collision, "geometry")
            ET.SubElement(geometry, "mesh", filename="package://my_stl_bot/meshes/foot.stl")
        if link.get("name") == "pelvis":
            visual = ET.SubElement(link, "visual")
            geometry = ET.SubElement(visual, "geometry")
            ET.SubElement(geometry, "mesh", filename="package://my_stl_bot/meshes/foot.stl")
    (tmp_path / "bot.urdf").write_text(ET.tostring(root, encoding="unicode"))
    data = yaml_data()
    data["urdf"] = "bot.urdf"
    data["packages"] = {"my_stl_bot": ".", "mini_biped": str(URDF.parent)}
    return data


def test_a_foot_with_only_an_stl_collision_mesh_is_a_clear_error(tmp_path):
    """Drake cannot use an STL for point contact, so it is dropped; a sole cannot be
    computed from it: the error names the mesh and what to give instead."""
    data = stl_robot(tmp_path)
    with pytest.raises(ValueError, match=r"robot.yaml:\d+: contacts\[0\] \(left_foot\): body "
                                         r"'l_foot' .*collision mesh package://my_stl_bot/meshes/"
                                         r"foot.stl is not used.*pose and support_polygon"):
        load_robot_description(write(tmp_path, data))


def test_stl_collision_meshes_elsewhere_are_dropped(tmp_path):
    """The feet keep their spheres (the soles come from them); an STL collision mesh on
    the pelvis is dropped from the simulated robot and listed."""
    data = stl_robot(tmp_path)
    root = ET.parse(tmp_path / "bot.urdf").getroot()
    (tmp_path / "bot.urdf").write_text(ET.tostring(root, encoding="unicode"))
    feet = {link.get("name"): link for link in urdf_tree().iter("link") if link.get("name").endswith("_foot")}
    for link in root.iter("link"):
        if link.get("name") in feet:
            for c in link.findall("collision"):
                link.remove(c)
            link.extend(feet[link.get("name")].findall("collision"))
        if link.get("name") == "pelvis":
            collision = ET.SubElement(link, "collision")
            ET.SubElement(ET.SubElement(collision, "geometry"), "mesh",
                          filename="package://my_stl_bot/meshes/foot.stl")
    (tmp_path / "bot.urdf").write_text(ET.tostring(root, encoding="unicode"))
    d = load_robot_description(write(tmp_path, data))
    assert d.dropped_collision_meshes == ("pelvis: package://my_stl_bot/meshes/foot.stl",)
    np.testing.assert_allclose(d.contact("left_foot").support_polygon,
                               load_robot_description("mini_biped").contact("left_foot").support_polygon)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    add_robot(plant, d)
    plant.Finalize()
    shapes = [type(scene_graph.model_inspector().GetShape(g)).__name__
              for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName("pelvis"))]
    assert shapes == ["Box"]       # the URDF's pelvis box, not the STL


def test_stl_collision_replaced_by_sole_points(tmp_path):
    data = stl_robot(tmp_path)
    data["collision"] = "sole_points"
    polygon = [[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]]
    for contact, side in zip(data["contacts"], "lr"):
        contact.update(frame=f"{side}_sole", pose={"xyz": [0.02, 0.0, -0.06]},
                       support_polygon=polygon)
    d = load_robot_description(write(tmp_path, data))
    assert d.unshown_visual_meshes == ("package://my_stl_bot/meshes/foot.stl",)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    add_robot(plant, d)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, standing_positions(plant, d))
    colliding = {plant.get_body(b).name() for b in plant.GetBodyIndices(plant.GetModelInstanceByName("mini_biped"))
                 if plant.GetCollisionGeometriesForBody(plant.get_body(b))}
    assert colliding == {"l_foot", "r_foot"}       # the URDF's pelvis/torso boxes are gone too
    for side in "lr":
        foot = plant.GetBodyByName(f"{side}_foot")
        X_WF = foot.EvalPoseInWorld(context)
        bottoms = []
        for g in plant.GetCollisionGeometriesForBody(foot):
            shape = inspector.GetShape(g)
            assert isinstance(shape, Sphere) and shape.radius() == SOLE_POINT_RADIUS
            bottoms.append((X_WF @ inspector.GetPoseInFrame(g)).translation() - [0, 0, shape.radius()])
        bottoms = np.array(bottoms)
        np.testing.assert_allclose(bottoms[:, 2], 0.0, atol=1e-12)     # on the ground
        np.testing.assert_allclose(np.ptp(bottoms[:, :2], axis=0), [0.2, 0.1], atol=1e-12)


def mini_biped_push(direction_deg: float, duration: float):
    """The controller alone (`IDEAL_LOOP`) on the mini biped: 100 N for 0.1 s at 0.5 s in
    ``direction_deg``, ``duration`` s in all."""
    return run_balance(Scenario(
        robot=RobotScenario(name="mini_biped"), **IDEAL_LOOP,
        experiment=ExperimentScenario(meshcat=False, duration=duration),
        disturbances=DisturbancesScenario(pushes=[PushScenario(
            start_time=0.5, duration=0.1, force=100.0, direction_deg=direction_deg)])))


def test_mini_biped_balances_under_a_100_N_push():
    """Table II, 100 N for 0.1 s at the pelvis from behind: back within 1 cm of the
    CoM target within 2 s; soles neither slip nor tilt; every tick solved."""
    s = mini_biped_push(0.0, duration=2.2).summary
    assert s["survived"] and s["survival_judged"]
    assert s["recovery_time_s"] is not None and s["recovery_time_s"] < 1.5
    assert s["max_com_deviation_m"] > 0.01          # the push did move it
    assert s["max_sole_slip_m"] < 0.002 and s["max_sole_tilt_deg"] < 1.0
    assert s["min_cop_margin_m"] > -1e-4
    counts = s["controller_status_counts"]
    assert counts["OK"] > 0 and all(n == 0 for k, n in counts.items() if k != "OK")


def test_mini_biped_balances_under_a_lateral_100_N_push():
    s = mini_biped_push(90.0, duration=2.5).summary
    assert s["survived"] and s["survival_judged"], s
    assert s["recovery_time_s"] is not None and s["recovery_time_s"] < 2.0


def _line_of(path, text):
    """The 1-based line of the first line of ``path`` that contains ``text``."""
    lines = open(path).read().splitlines()
    return next(i + 1 for i, line in enumerate(lines) if text in line)


@pytest.mark.parametrize("edit, wrong, suggestion", [
    (lambda d: d["standing_pose"]["joint_positions"].update(l_kne=0.5), "l_kne", "l_knee"),
    (lambda d: d.update(actuators={"joints": ["l_knee", "l_hip_pich"]}), "l_hip_pich",
     "l_hip_pitch"),
    (lambda d: d["contacts"].__setitem__(0, {"name": "left_foot", "body": "l_fot"}), "l_fot",
     "l_foot"),
])
def test_a_misspelled_name_in_the_robot_yaml_names_file_and_line(tmp_path, edit, wrong,
                                                                  suggestion):
    data = yaml_data()
    edit(data)
    path = write(tmp_path, data)
    with pytest.raises(ValueError) as error:
        load_robot_description(path)
    message = str(error.value)
    assert message.startswith(f"{path}:{_line_of(path, wrong)}: "), message
    assert f"did you mean '{suggestion}'" in message


# ------------------------------------------------------------ parser robustness

COMMENT_HEADER = "<?xml version='1.0'?>\n" + "".join(f"<!-- comment line {i} -->\n" for i in range(40))


def write_urdf(tmp_path, root, name="bot.urdf"):
    """``root`` as a URDF file under 40 comment lines (the cleaned text Drake parses has
    none, so a line number that is not mapped back to the file is off by 40 or more)."""
    path = tmp_path / name
    ET.indent(root)
    path.write_text(COMMENT_HEADER + ET.tostring(root, encoding="unicode"))
    return path


def robot_with_urdf(tmp_path, root):
    data = yaml_data()
    data["urdf"] = str(write_urdf(tmp_path, root))
    return write(tmp_path, data)


def add_hand(root, joint_type="fixed", mimic=True):
    """A hand welded to the left foot by a joint that carries a <mimic> (a reduced
    model's gripper)."""
    hand = ET.SubElement(root, "link", name="l_hand")
    inertial = ET.SubElement(hand, "inertial")
    ET.SubElement(inertial, "mass", value="0.1")
    ET.SubElement(inertial, "inertia", ixx="1e-4", iyy="1e-4", izz="1e-4", ixy="0", ixz="0", iyz="0")
    joint = ET.SubElement(root, "joint", name="l_hand_joint", type=joint_type)
    ET.SubElement(joint, "parent", link="pelvis")
    ET.SubElement(joint, "child", link="l_hand")
    if mimic:
        ET.SubElement(joint, "mimic", joint="l_knee", multiplier="1", offset="0")
    return joint


def test_mimic_on_a_fixed_joint_is_dropped_with_a_note(tmp_path):
    """Drake's parser stops on a fixed joint with <mimic>; the loader drops the element
    (a fixed joint has nothing to mimic) and says so, with the line in the file."""
    root = urdf_tree()
    add_hand(root)
    path = robot_with_urdf(tmp_path, root)
    d = load_robot_description(path)
    line = _line_of(str(tmp_path / "bot.urdf"), "<mimic")
    assert d.urdf_notes == (f"bot.urdf:{line}: <mimic> of fixed joint 'l_hand_joint' dropped "
                            f"(Drake's parser stops on it)",)
    plant, mi = make_robot_plant(d)
    assert plant.GetJointByName("l_hand_joint", mi).type_name() == "weld"
    assert plant.num_actuators() == 12            # the hand adds no degree of freedom


def test_a_drake_parse_error_names_the_urdf_file_and_line(tmp_path):
    root = urdf_tree()
    add_hand(root, joint_type="revolut", mimic=False)
    path = robot_with_urdf(tmp_path, root)
    with pytest.raises(ValueError) as error:
        load_robot_description(path)
    message = str(error.value)
    urdf = tmp_path / "bot.urdf"
    line = _line_of(str(urdf), 'type="revolut"')
    assert f"{urdf}:{line}: error: Joint 'l_hand_joint' has " \
           f"unrecognized type: 'revolut'" in message, message
    assert message.startswith(f"{path}: ") and "\n" not in message


def test_package_uri_with_an_empty_package_name(tmp_path):
    """package:///NAME/... (a slash too many) is read as package://NAME/... and said;
    a URI with no package name at all is an error naming the URDF's file and line."""
    root = urdf_tree()
    for mesh in root.iter("mesh"):
        mesh.set("filename", mesh.get("filename").replace("package://", "package:///"))
    d = load_robot_description(robot_with_urdf(tmp_path, root))
    assert any("package:/// URIs (an empty package name) are read as package://mini_biped/"
               in note for note in d.urdf_notes), d.urdf_notes
    make_robot_plant(d)
    for mesh in root.iter("mesh"):
        mesh.set("filename", "package:///")
    path = robot_with_urdf(tmp_path, root)
    with pytest.raises(ValueError) as error:
        load_robot_description(path)
    urdf = tmp_path / "bot.urdf"
    assert f"{urdf}:{_line_of(str(urdf), 'package:///')}: 'package:///' has an empty package " \
           f"name" in str(error.value)


def test_an_empty_package_name_cannot_be_mapped(tmp_path):
    data = yaml_data()
    data["packages"][""] = str(URDF.parent)
    with pytest.raises(ValueError, match="packages: an empty package name cannot be mapped"):
        load_robot_description(write(tmp_path, data))


@pytest.mark.parametrize("case", ["mimic_on_revolute", "parse_error", "empty_package", "not_xml"])
def test_urdf_errors_are_one_line_with_exit_code_2(tmp_path, capsys, case):
    from hid_drake.cli import main
    root = urdf_tree()
    if case == "mimic_on_revolute":       # Drake's own check, kept: a revolute joint may mimic
        add_hand(root, joint_type="revolute").append(
            ET.fromstring('<limit lower="0" upper="1" effort="1" velocity="1"/>'))
        ET.SubElement(root.find("joint[@name='l_hand_joint']"), "axis", xyz="0 1 0")
        root.find("joint[@name='l_hand_joint']/mimic").set("joint", "no_such_joint")
    elif case == "parse_error":
        add_hand(root, joint_type="revolut", mimic=False)
    elif case == "empty_package":
        next(root.iter("mesh")).set("filename", "package:///")
    path = robot_with_urdf(tmp_path, root)
    if case == "not_xml":
        (tmp_path / "bot.urdf").write_text(COMMENT_HEADER + "<robot name='x'><link></robot>\n")
    assert main(["robot-check", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"hid-drake: error: {path}"), err
    assert f"{tmp_path / 'bot.urdf'}:" in err[0], err
    line = int(err[0].split(f"{tmp_path / 'bot.urdf'}:")[1].split(":")[0])
    assert line > 40, err                  # a line of the file, after its comment header


# ------------------------------------------------------- pushes relative to the robot

def backwards_base_robot(tmp_path):
    """mini_biped under a new root link 'base' whose x axis points backwards (welded to
    the pelvis turned by 180 deg about z), standing with that base level: the robot faces
    world -x, its left is world -y."""
    root = urdf_tree()
    base = ET.Element("link", name="base")
    inertial = ET.SubElement(base, "inertial")
    ET.SubElement(inertial, "mass", value="0.5")
    ET.SubElement(inertial, "inertia", ixx="1e-3", iyy="1e-3", izz="1e-3", ixy="0", ixz="0", iyz="0")
    root.insert(0, base)
    joint = ET.SubElement(root, "joint", name="base_to_pelvis", type="fixed")
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy=f"0 0 {math.pi}")
    ET.SubElement(joint, "parent", link="base")
    ET.SubElement(joint, "child", link="pelvis")
    data = yaml_data()
    data["urdf"] = str(write_urdf(tmp_path, root))
    data["floating_base_body"] = "base"
    return write(tmp_path, data)


@pytest.mark.parametrize("direction_deg, expected_world_direction", [
    (0.0, [-1.0, 0.0, 0.0]), (90.0, [0.0, -1.0, 0.0]), (180.0, [1.0, 0.0, 0.0])])
def test_push_direction_is_relative_to_the_robots_forward(tmp_path, direction_deg,
                                                          expected_world_direction):
    """Direction 0 pushes along the robot's forward in its standing pose (its soles' x
    axes), not along its base's x axis or world +x; the push acts on the floating-base
    body unless the scenario names another."""
    from hid_drake.diagrams.station import add_simulated_robot
    path = backwards_base_robot(tmp_path)
    d = load_robot_description(path)
    assert abs(abs(d.standing_heading_deg) - 180.0) < 1e-9
    for body, expected_body in (("", "base"), ("l_foot", "l_foot")):
        scenario = Scenario(robot=RobotScenario(name=path), disturbances=DisturbancesScenario(
            pushes=[PushScenario(start_time=0.0, duration=1.0, force=60.0,
                                 direction_deg=direction_deg, body=body)]))
        builder = DiagramBuilder()
        plant, _, _, _ = add_simulated_robot(builder, scenario, d)
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        context.SetTime(0.5)
        push = diagram.GetSubsystemByName("push_disturbance")
        forces = push.GetOutputPort("applied_spatial_force").Eval(push.GetMyContextFromRoot(context))
        assert len(forces) == 1
        assert forces[0].body_index == plant.GetBodyByName(expected_body).index()
        np.testing.assert_allclose(forces[0].F_Bq_W.translational(),
                                   60.0 * np.array(expected_world_direction), atol=1e-9)


def test_an_unknown_push_body_names_the_closest(tmp_path):
    from hid_drake.diagrams.station import add_simulated_robot
    d = load_robot_description("mini_biped")
    scenario = Scenario(robot=RobotScenario(name="mini_biped"),
                        disturbances=DisturbancesScenario(pushes=[PushScenario(body="pelvs")]))
    with pytest.raises(ValueError, match="push body 'pelvs' is not a unique body of the plant; "
                                         "did you mean 'pelvis'"):
        add_simulated_robot(DiagramBuilder(), scenario, d)


# ------------------------------------------------------- soles from the URDF's primitives

def test_sole_points_with_the_soles_derived_from_the_foot_spheres(tmp_path):
    """collision: sole_points without pose or support_polygon: the sole comes from the
    foot's spheres (read before they are dropped), the contact points go on its corners."""
    data = yaml_data()
    data["collision"] = "sole_points"
    d = load_robot_description(write(tmp_path, data))
    for contact in d.contacts:
        np.testing.assert_allclose(contact.pose_in_body.translation(), [0.02, 0.0, -0.06], atol=1e-12)
        assert {tuple(np.round(c, 12)) for c in contact.support_polygon} == \
            {(x, y) for x in (-0.1, 0.1) for y in (-FOOT_Y, FOOT_Y)}
        assert "4 spheres" in contact.derived
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    add_robot(plant, d)
    plant.Finalize()
    shapes = [scene_graph.model_inspector().GetShape(g)
              for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName("l_foot"))]
    assert len(shapes) == 4 and all(s.radius() == SOLE_POINT_RADIUS for s in shapes)


def test_soles_from_cylinders_lying_across_the_foot(tmp_path):
    """A foot resting on two cylinders along y (heel and toe rollers, radius 0.02, 0.10 m
    long, axes at x = -0.07 and 0.11, 0.04 m below the foot origin): the lowest points
    are the two bottom lines, so the sole is the 0.18 x 0.10 m rectangle between them,
    0.06 m below the foot origin."""
    root = urdf_tree()
    for link in root.iter("link"):
        if link.get("name") in ("l_foot", "r_foot"):
            for c in link.findall("collision"):
                link.remove(c)
            for x in (-0.07, 0.11):
                collision = ET.SubElement(link, "collision")
                ET.SubElement(collision, "origin", xyz=f"{x} 0 -0.04", rpy=f"{math.pi / 2} 0 0")
                ET.SubElement(ET.SubElement(collision, "geometry"), "cylinder", radius="0.02",
                              length="0.10")
    d = load_robot_description(robot_with_urdf(tmp_path, root))
    left = d.contact("left_foot")
    np.testing.assert_allclose(left.pose_in_body.translation(), [0.02, 0.0, -0.06], atol=1e-12)
    assert {tuple(np.round(c, 9)) for c in left.support_polygon} == \
        {(x, y) for x in (-0.09, 0.09) for y in (-0.05, 0.05)}
    assert "2 cylinders" in left.derived


# ------------------------------------------------------------ per-robot task parameters

def test_task_parameters_set_those_tasks_of_that_preset(tmp_path):
    """The YAML's task_parameters replace the parameters named, in every task of that type
    of that preset, and nothing else: compared with the presets' own YAML text read here."""
    import hid_drake.hierarchy
    from hid_drake.hierarchy import load_hierarchy
    presets = Path(hid_drake.hierarchy.__file__).parent / "hierarchies"
    data = yaml_data()
    data["task_parameters"] = {
        "table2_balance": {"posture": {"kp_joint": 40.0, "kd_joint": 12.0},
                           "friction_cone": {"min_normal_force": 30.0}},
        "table1_stepping": {"posture": {"kp_joint": 50.0}}}
    description = load_robot_description(write(tmp_path, data))
    table2 = (presets / "table2_balance.yaml").read_text()
    assert "!posture {weight: 1.0, kp_joint: 20.0, kd_joint: 6.0," in table2
    assert "min_normal_force: 0.0," in table2
    assert "!posture {kp_joint: 20.0, kd_joint: 6.0," in (presets / "table1_stepping.yaml").read_text()
    expected = {"table2_balance": {"posture": (40.0, 12.0), "friction_cone": 30.0},
                "table1_stepping": {"posture": (50.0, 6.0)}}
    for preset, changed in expected.items():
        plain = load_hierarchy(preset)
        tuned = description.robot_hierarchy(plain)
        assert tuned.task_names() == plain.task_names()
        for level, tuned_level in zip(plain.levels, tuned.levels):
            for entry, tuned_entry in zip(level.tasks, tuned_level.tasks):
                assert tuned_entry.weight == entry.weight
                if entry.name == "posture":
                    assert (tuned_entry.task.kp_joint, tuned_entry.task.kd_joint) == changed["posture"]
                    assert tuned_entry.task.kp_base_rotation == entry.task.kp_base_rotation == 30.0
                elif entry.name in changed:
                    assert tuned_entry.task.min_normal_force == 30.0 != entry.task.min_normal_force
                    assert tuned_entry.task.friction_coefficient == entry.task.friction_coefficient
                else:
                    assert tuned_entry.task is entry.task
    table3 = load_hierarchy("table3_tracking")
    assert description.robot_hierarchy(table3) is table3                  # none set for it
    assert load_robot_description("mini_biped").robot_hierarchy(table3) is table3


@pytest.mark.parametrize("parameters, key, message", [
    ({"table2_balanse": {"posture": {"kp_joint": 40.0}}}, "task_parameters.table2_balanse",
     "did you mean 'table2_balance'"),
    ({"posture": {"kp_joint": 40.0}}, "task_parameters.posture.kp_joint",   # the older form
     "expected a mapping"),
    ({"table2_balance": {"postur": {"kp_joint": 40.0}}}, "task_parameters.table2_balance.postur",
     "did you mean 'posture'"),
    ({"table2_balance": {"posture": {"kp_jiont": 40.0}}},
     "task_parameters.table2_balance.posture.kp_jiont", "did you mean 'kp_joint'"),
    ({"table2_balance": {"posture": {"weight": 2.0}}},
     "task_parameters.table2_balance.posture.weight", "not a parameter of posture"),
    ({"table2_balance": {"posture": {"kp_joint": float("nan")}}},
     "task_parameters.table2_balance.posture.kp_joint", "number"),
    ({"table2_balance": {"posture": {"kp_joint": [1.0, 2.0]}}},
     "task_parameters.table2_balance.posture.kp_joint", "number"),
    ({"table2_balance": {"friction_cone": {"friction_coefficient": -0.5}}},
     "task_parameters.table2_balance.friction_cone", "friction"),
])
def test_bad_task_parameters_are_one_line_naming_the_key(tmp_path, capsys, parameters, key,
                                                          message):
    from hid_drake.cli import main
    data = yaml_data()
    data["task_parameters"] = parameters
    path = write(tmp_path, data)
    with pytest.raises(ValueError) as error:
        load_robot_description(path)
    text = str(error.value)
    assert text.startswith(f"{path}:"), text
    assert f"{key}" in text and message in text, text
    assert main(["robot-check", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err
