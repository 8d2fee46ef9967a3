"""``hid-drake robot-check``: what a robot YAML means, before simulating it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from hid_drake.cli import main
from hid_drake.robots import load_robot_description

MODELS = Path(load_robot_description("mini_biped").yaml_path).parent


def urdf_mass(urdf: str) -> float:
    """The sum of the URDF's <inertial><mass> values (an independent reading)."""
    return sum(float(m.get("value")) for m in ET.parse(urdf).getroot().iter("mass"))


def test_a_shipped_robot_is_described_and_can_stand(tmp_path, capsys):
    assert main(["robot-check", "sarcos_lower_body", "--output-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    description = load_robot_description("sarcos_lower_body")
    assert f"mass {urdf_mass(description.urdf):.2f} kg" in out
    assert "14 actuated joints" in out and "l_knee_flexion" in out
    assert "sole left_foot on frame 'l_sole': area 225 cm^2" in out   # 0.25 m x 0.09 m
    assert "PROBLEM" not in out
    figure = tmp_path / "robot_check_sarcos_lower_body.png"
    assert figure.stat().st_size > 10_000


def test_a_standing_pose_outside_the_soles_is_reported(tmp_path, capsys):
    """Soles configured as small pads ahead of the ankles: the standing CoM is behind
    them, which the command reports (exit code 1) instead of leaving it to a fall."""
    text = (MODELS / "mini_biped.yaml").read_text()
    pad = "    support_polygon: [[0.06, -0.03], [0.10, -0.03], [0.10, 0.03], [0.06, 0.03]]\n"
    text = text.replace("    body: l_foot\n", "    body: l_foot\n" + pad)
    text = text.replace("    body: r_foot\n", "    body: r_foot\n" + pad)
    text = text.replace("urdf: mini_biped/mini_biped.urdf", f"urdf: {MODELS / 'mini_biped/mini_biped.urdf'}")
    text = text.replace("  mini_biped: mini_biped ", f"  mini_biped: {MODELS / 'mini_biped'} ")
    path = tmp_path / "pads.yaml"
    path.write_text(text)
    assert main(["robot-check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "PROBLEM: the standing CoM is outside the support polygon" in out


def test_a_configuration_error_is_one_line_with_exit_code_2(tmp_path, capsys):
    text = (MODELS / "mini_biped.yaml").read_text().replace("l_knee: 0.5", "l_kneee: 0.5")
    text = text.replace("urdf: mini_biped/mini_biped.urdf", f"urdf: {MODELS / 'mini_biped/mini_biped.urdf'}")
    text = text.replace("  mini_biped: mini_biped ", f"  mini_biped: {MODELS / 'mini_biped'} ")
    path = tmp_path / "typo.yaml"
    path.write_text(text)
    assert main(["robot-check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "l_kneee" in err[0], err


def test_an_unknown_hierarchy_is_one_line_with_exit_code_2(capsys):
    assert main(["robot-check", "sarcos_lower_body", "--hierarchy", "table2_balanse"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--hierarchy table2_balanse" in err[0] and "table2_balance" in err[0], err


def test_what_was_derived_is_shown(capsys):
    """g1 (example-robot-data): the soles derived from its ankle spheres, its STL
    collision meshes dropped (counted in the URDF's XML here), its forward."""
    from hid_drake.robots import installed_package_folder
    if installed_package_folder("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install hid-drake[published-robots])")
    assert main(["robot-check", "g1"]) == 0
    out = capsys.readouterr().out
    root = ET.parse(load_robot_description("g1").urdf).getroot()
    stl = [m for c in root.iter("collision") for m in c.iter("mesh")
           if m.get("filename").lower().endswith(".stl")]
    assert f"collision: urdf, {len(stl)} collision mesh(es) Drake cannot use" in out
    assert ("(pose from the lowest points of left_ankle_roll_link's 4 spheres; polygon the hull "
            "of the lowest points of left_ankle_roll_link's 4 spheres)") in out
    assert "forward (push direction 0) at 0 deg from world +x" in out


def test_sole_width_is_the_narrowest_distance_between_parallel_supporting_lines():
    from hid_drake.cli.robot_check import sole_width
    assert sole_width([[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05], [-0.1, 0.05]]) == pytest.approx(0.1)
    # a right triangle with unit legs: its altitude onto the hypotenuse, 1/sqrt(2)
    assert sole_width([[0, 0], [1, 0], [0, 1]]) == pytest.approx(2 ** -0.5)


def test_standing_warnings_name_the_joints_and_soles():
    from hid_drake.cli.robot_check import standing_warnings
    square = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]
    strip = [[-0.1, -0.015], [0.1, -0.015], [0.1, 0.015], [-0.1, 0.015]]
    warnings = standing_warnings(
        ["a", "b", "c", "d"], [0.5, 0.85, 1.2, 0.79], [0.0, 0.98, -0.97, 0.5],
        [-1.0] * 4, [1.0] * 4, [("left", square), ("right", strip)])
    assert len(warnings) == 3, warnings
    assert warnings[0].endswith("needs more): b 85 %"), warnings[0]   # not a (50), d (79) nor
    #                                                   c (120 %: a PROBLEM line instead)
    assert "b +0.980 (0.020 below its upper limit +1.000)" in warnings[1]
    assert "c -0.970 (0.030 above its lower limit -1.000)" in warnings[1]
    assert "sole right is 30 mm wide" in warnings[2]
    assert standing_warnings(["a"], None, [0.0], [-1.0], [1.0], [("left", square)]) == []


def test_robot_check_warns_of_a_narrow_sole_and_a_joint_at_its_limit(tmp_path, capsys):
    """mini_biped with 3 cm wide soles and its left hip yaw 0.03 rad from the URDF's limit:
    it can stand (exit 0), but robot-check says what will fail early."""
    urdf = MODELS / "mini_biped/mini_biped.urdf"
    upper = float(ET.parse(urdf).getroot().find("joint[@name='l_hip_yaw']/limit").get("upper"))
    text = (MODELS / "mini_biped.yaml").read_text()
    strip = "    support_polygon: [[-0.08, -0.015], [0.12, -0.015], [0.12, 0.015], [-0.08, 0.015]]\n"
    text = text.replace("    body: l_foot\n", "    body: l_foot\n" + strip)
    text = text.replace("l_knee: 0.5", f"l_knee: 0.5\n    l_hip_yaw: {upper - 0.03}")
    text = text.replace("urdf: mini_biped/mini_biped.urdf", f"urdf: {urdf}")
    text = text.replace("  mini_biped: mini_biped ", f"  mini_biped: {MODELS / 'mini_biped'} ")
    path = tmp_path / "narrow.yaml"
    path.write_text(text)
    assert main(["robot-check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "WARNING: sole left_foot is 30 mm wide at its narrowest" in out
    assert "right_foot is" not in out                 # its 10 cm wide sole is fine
    assert f"l_hip_yaw {upper - 0.03:+.3f} (0.030 below its upper limit {upper:+.3f})" in out
    assert main(["robot-check", "mini_biped"]) == 0
    assert "WARNING" not in capsys.readouterr().out


def test_robot_check_warns_when_a_steps_weight_shift_needs_a_joint_beyond_its_limit(tmp_path, capsys):
    """mini_biped standing with its feet about 0.6 m apart (hip roll 0.35 rad outwards, the
    ankles rolled back so that the soles are flat): the CoM above one sole needs the other
    hip to roll further out, beyond the URDF's limit (0.5 rad: the 0.5 m its hip must
    move sideways alone is more than 0.15 rad of a 0.6 m leg)."""
    urdf = MODELS / "mini_biped/mini_biped.urdf"
    root = ET.parse(urdf).getroot()
    upper = {j: float(root.find(f"joint[@name='{j}']/limit").get("upper"))
             for j in ("l_hip_roll", "r_hip_roll")}
    text = (MODELS / "mini_biped.yaml").read_text()
    text = text.replace("l_knee: 0.5", "l_knee: 0.5\n    l_hip_roll: 0.35\n    r_hip_roll: -0.35\n"
                        "    l_ankle_roll: -0.35\n    r_ankle_roll: 0.35")
    text = text.replace("urdf: mini_biped/mini_biped.urdf", f"urdf: {urdf}")
    text = text.replace("  mini_biped: mini_biped ", f"  mini_biped: {MODELS / 'mini_biped'} ")
    path = tmp_path / "wide.yaml"
    path.write_text(text)
    assert main(["robot-check", str(path)]) == 0
    lines = [l for l in capsys.readouterr().out.splitlines() if "weight shift" in l]
    assert len(lines) == 2, lines
    for line, sole, hip in zip(lines, ("left_foot", "right_foot"), ("r_hip_roll", "l_hip_roll")):
        assert f"the CoM above sole {sole}" in line and hip in line, line
        value = abs(float(line.split(f"{hip} ")[1].split(" ")[0]))
        assert value > upper[hip], line


def test_weight_shift_warnings_only_beyond_the_tolerance():
    """A joint the shift does not move, left at its limit (the IK's 1e-9 past it), is no
    warning; 0.01 rad past it is, and so is a sole with no weight-shift pose at all."""
    from hid_drake.cli.robot_check import weight_shift_warnings
    lower, upper = {"hip": -1.0, "gripper": -1.0}, {"hip": 0.3, "gripper": 0.0}
    assert weight_shift_warnings({"left": {"hip": 0.2, "gripper": 1e-9}}, lower, upper) == []
    warnings = weight_shift_warnings({"left": {"hip": 0.31, "gripper": 0.0}, "right": None},
                                     lower, upper)
    assert len(warnings) == 2
    assert "sole left" in warnings[0] and "hip +0.310 (limits -1.000, +0.300)" in warnings[0]
    assert "gripper" not in warnings[0]
    assert "no pose puts the CoM above sole right" in warnings[1]
