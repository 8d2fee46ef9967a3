"""LCM message definitions: round trips, wire sizes, and the committed lcm-gen output is current."""

import copy
import filecmp
import struct
from pathlib import Path

import numpy as np
import pytest

from hid_drake.lcm import (
    CommandMode,
    lcmt_hydraulic_robot_command,
    lcmt_hydraulic_robot_status,
)
from hid_drake.lcm import regenerate

N_JOINTS = 14
N_FEET = 2
JOINT_NAMES = [f"{side}_joint_{i}_with_a_longish_name" for side in "lr" for i in range(7)]


def _random_status(rng) -> lcmt_hydraulic_robot_status:
    msg = lcmt_hydraulic_robot_status()
    msg.utime = int(rng.integers(0, 2**62))
    msg.sequence = int(rng.integers(1, 2**62))
    msg.command_sequence = int(rng.integers(1, 2**62))
    msg.robot_id = int(rng.integers(1, 2**63))
    msg.controller_id = int(rng.integers(1, 2**63))
    msg.command_utime = int(rng.integers(0, 2**62))
    msg.num_joints = N_JOINTS
    msg.joint_name = list(JOINT_NAMES)
    msg.joint_position = rng.normal(size=N_JOINTS).tolist()
    msg.joint_velocity = rng.normal(size=N_JOINTS).tolist()
    msg.load_cell_force = (1e3 * rng.normal(size=N_JOINTS)).tolist()
    q = rng.normal(size=4)
    msg.imu_orientation = (q / np.linalg.norm(q)).tolist()
    msg.imu_angular_velocity = rng.normal(size=3).tolist()
    msg.imu_linear_acceleration = rng.normal(size=3).tolist()
    msg.num_feet = N_FEET
    msg.foot_wrench = rng.normal(size=(N_FEET, 6)).tolist()
    return msg


def _random_command(rng, mode) -> lcmt_hydraulic_robot_command:
    msg = lcmt_hydraulic_robot_command()
    msg.utime = int(rng.integers(0, 2**62))
    msg.sequence = int(rng.integers(1, 2**62))
    msg.controller_id = int(rng.integers(1, 2**63))
    msg.robot_id = int(rng.integers(0, 2**63))
    msg.num_joints = N_JOINTS
    msg.valve_current = (10 * rng.normal(size=N_JOINTS)).tolist()
    msg.mode = int(mode)
    return msg


def _fields(msg) -> dict:
    """Every field as plain Python values (tuples/lists -> lists) for exact comparison."""
    def plain(v):
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v
    return {name: plain(getattr(msg, name)) for name in msg.__slots__}


STATUS_FIELDS = {"utime", "sequence", "command_sequence", "robot_id", "controller_id",
                 "command_utime", "num_joints", "joint_name",
                 "joint_position", "joint_velocity", "load_cell_force", "imu_orientation",
                 "imu_angular_velocity", "imu_linear_acceleration", "num_feet", "foot_wrench"}
COMMAND_FIELDS = {"utime", "sequence", "controller_id", "robot_id", "num_joints",
                  "valve_current", "mode"}


def test_status_round_trip_all_fields():
    rng = np.random.default_rng(1)
    for _ in range(5):
        msg = _random_status(rng)
        assert set(msg.__slots__) == STATUS_FIELDS  # a new field must be added here
        decoded = lcmt_hydraulic_robot_status.decode(msg.encode())
        assert _fields(decoded) == _fields(msg)  # doubles travel bit-exactly


@pytest.mark.parametrize("mode", list(CommandMode))
def test_command_round_trip_all_fields(mode):
    rng = np.random.default_rng(int(mode))
    msg = _random_command(rng, mode)
    assert set(msg.__slots__) == COMMAND_FIELDS
    decoded = lcmt_hydraulic_robot_command.decode(msg.encode())
    assert _fields(decoded) == _fields(msg)
    assert CommandMode(decoded.mode) is mode


def test_special_values_survive_the_wire():
    """NaN, inf and extreme integers are transported (the decoder, not the wire, rejects them)."""
    msg = _random_status(np.random.default_rng(2))
    msg.joint_velocity[3] = np.nan
    msg.load_cell_force[0] = -np.inf
    msg.utime = 2**63 - 1
    decoded = lcmt_hydraulic_robot_status.decode(msg.encode())
    assert np.isnan(decoded.joint_velocity[3]) and decoded.load_cell_force[0] == -np.inf
    assert decoded.utime == 2**63 - 1


@pytest.mark.parametrize("decoded", [False, True])
def test_deep_copies_are_equal_and_independent(decoded):
    """The messages' own __deepcopy__ (Drake deep-copies Value[object] messages)."""
    rng = np.random.default_rng(5)
    status, command = _random_status(rng), _random_command(rng, CommandMode.DAMP)
    if decoded:  # decode gives tuples
        status = lcmt_hydraulic_robot_status.decode(status.encode())
        command = lcmt_hydraulic_robot_command.decode(command.encode())
    for msg in (status, command):
        clone = copy.deepcopy(msg)
        assert type(clone) is type(msg) and clone is not msg
        assert _fields(clone) == _fields(msg)
        assert clone.encode() == msg.encode()
    clone = copy.deepcopy(status)
    for name in ("joint_position", "foot_wrench"):
        original = _fields(status)[name]
        value = getattr(clone, name)
        if isinstance(value, list):
            value.append(0.0)
        if isinstance(value[0], list):
            value[0][0] = 123.0
        assert _fields(status)[name] == original


def test_mode_constants():
    assert [int(m) for m in (CommandMode.OFF, CommandMode.DAMP, CommandMode.RUN)] == [0, 1, 2]
    assert lcmt_hydraulic_robot_command.MODE_DAMP == CommandMode.DAMP


def _lcm_string_size(s: str) -> int:
    return 4 + len(s.encode()) + 1  # int32 length (incl. NUL), bytes, NUL


def test_wire_sizes_follow_the_lcm_format():
    """Encoded sizes from the LCM wire format: 8-byte fingerprint, big-endian scalars."""
    rng = np.random.default_rng(3)
    status = _random_status(rng)
    expected_status = (8 + 6 * 8 + 4 + sum(_lcm_string_size(s) for s in JOINT_NAMES)
                       + 3 * N_JOINTS * 8 + 10 * 8 + 4 + N_FEET * 6 * 8)
    assert len(status.encode()) == expected_status
    command = _random_command(rng, CommandMode.RUN)
    assert len(command.encode()) == 8 + 4 * 8 + 4 + N_JOINTS * 8 + 1
    # the payload is big-endian: the first field after the fingerprint is utime
    assert struct.unpack(">q", command.encode()[8:16])[0] == command.utime
    # both fit a single Ethernet frame (1500 bytes) at 1 kHz
    assert expected_status < 1400


def test_types_are_distinguished_by_fingerprint():
    command = _random_command(np.random.default_rng(4), CommandMode.RUN)
    with pytest.raises(ValueError):
        lcmt_hydraulic_robot_status.decode(command.encode())


def _tree(root: Path) -> dict:
    return {p.relative_to(root): p for p in sorted(root.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts}


def test_generated_code_is_current(tmp_path):
    """lcm-gen on the shipped .lcm files reproduces the committed package byte for byte."""
    fresh = regenerate.generate(tmp_path)
    committed = regenerate.LCM_DIR / regenerate.GENERATED_PACKAGE
    fresh_files, committed_files = _tree(fresh), _tree(committed)
    assert sorted(fresh_files) == sorted(committed_files), (
        "generated file set differs: run `python -m hid_drake.lcm.regenerate`")
    for rel, path in fresh_files.items():
        assert filecmp.cmp(path, committed_files[rel], shallow=False), (
            f"{rel} is out of date: run `python -m hid_drake.lcm.regenerate`")


def test_generate_refuses_a_non_empty_target(tmp_path):
    regenerate.generate(tmp_path)
    with pytest.raises(FileExistsError):
        regenerate.generate(tmp_path)


def test_lcm_gen_comes_from_the_pip_package():
    import lcm

    exe = Path(regenerate.lcm_gen_executable())
    assert exe.is_file()
    assert exe.resolve() == (Path(lcm.LCM_BIN_DIR) / "lcm-gen").resolve()


def test_definitions_ship_with_the_distribution():
    """The installed package holds the .lcm files and their generated code (the wheel
    takes whole package folders: pyproject.toml, [tool.scikit-build] wheel.packages)."""
    import importlib.resources
    import hid_drake.lcm.hid_drake_lcmt as generated
    shipped = {p.name for p in importlib.resources.files("hid_drake.lcm").iterdir()}
    assert {"lcmt_hydraulic_robot_status.lcm", "lcmt_hydraulic_robot_command.lcm"} <= shipped
    assert hasattr(generated, "lcmt_hydraulic_robot_status")
    names = {p.name for p in regenerate.lcm_definition_files()}
    assert names == {"lcmt_hydraulic_robot_status.lcm", "lcmt_hydraulic_robot_command.lcm",
                     "lcmt_hydraulic_robot_reset.lcm"}
    assert names <= shipped
