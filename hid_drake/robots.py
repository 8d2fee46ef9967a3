"""Robot descriptions: which URDF, which contact frames, joint groups, standing pose.

A robot is a URDF plus a small YAML file (``models/<name>.yaml``) that holds the
configuration a controller needs but a URDF cannot express: the floating-base
body, the contact frames with their support polygons (in the order the
controller stacks contacts), the joint groups and a nominal standing pose.
Schema (all keys required)::

    name: sarcos_lower_body
    urdf: sarcos_lower_body.urdf          # relative to the YAML file's folder
    floating_base_body: pelvis
    contacts:
      - name: left_foot
        frame: l_sole
        support_polygon: [[x, y], ...]    # sole-frame corners (m), counter-clockwise
    standing_pose:
      base_position: [x, y, z]            # floating-base body origin in world
      base_rpy: [roll, pitch, yaw]
      joint_positions: {joint_name: value, ...}
    joint_groups:
      group_name: [joint_name, ...]

Shipped robots: ``sarcos_lower_body`` (14 actuated DoF, the paper's robot) and
``humanoid25`` (25 actuated DoF, for timing studies).  See ``models/README.md``.

The functions never assume Drake's ordering of generalized coordinates: poses
are written joint by joint (and the floating base through
``SetFreeBodyPose``) into a scratch context and read back with
``GetPositions``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from pydrake.geometry import (
    Box,
    HalfSpace,
    ProximityProperties,
    AddContactMaterial,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    MultibodyPlant,
)
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from hid_drake.resources import add_models_package, models_dir

__all__ = [
    "ContactSpec",
    "RobotDescription",
    "KNOWN_ROBOTS",
    "GROUND_CONTACT_PARAMETERS",
    "load_robot_description",
    "add_robot",
    "add_ground",
    "make_robot_plant",
    "standing_positions",
    "standing_state",
]

KNOWN_ROBOTS = ("sarcos_lower_body", "humanoid25")

# Proximity properties of the ground half-space.  They equal the sole
# spheres' values in the shipped URDFs (models/README.md, "Contact"), so the
# combined contact seen by Drake is: stiffness k/2 (series springs), Hunt-
# Crossley dissipation d (stiffness-weighted mean), SAP relaxation time 2*tau
# (sum), friction mu (2 mu1 mu2 / (mu1 + mu2)).
GROUND_CONTACT_PARAMETERS = {
    "point_contact_stiffness": 2.0e6,   # N/m
    "hunt_crossley_dissipation": 50.0,  # s/m
    "relaxation_time": 0.002,           # s
}


@dataclass(frozen=True)
class ContactSpec:
    """One contact of the robot with the environment.

    ``frame`` is the name of a frame of the robot model (the sole frame: origin
    at the sole centre on the sole plane, z along the sole normal pointing
    up, x forward); ``support_polygon`` is (k, 2), the corners in that frame's x-y
    plane, counter-clockwise.
    """

    name: str
    frame: str
    support_polygon: np.ndarray


@dataclass(frozen=True)
class RobotDescription:
    """A robot: its URDF (absolute path) and configuration from its YAML."""

    name: str
    urdf: str
    floating_base_body: str
    contacts: tuple[ContactSpec, ...]
    standing_base_position: np.ndarray
    standing_base_rpy: np.ndarray
    standing_joint_positions: dict[str, float]
    joint_groups: dict[str, tuple[str, ...]]
    yaml_path: str = field(default="", compare=False)

    def contact(self, name: str) -> ContactSpec:
        for c in self.contacts:
            if c.name == name:
                return c
        raise ValueError(
            f"robot '{self.name}' has no contact named '{name}'; "
            f"its contacts are {[c.name for c in self.contacts]}")

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts)


# --------------------------------------------------------------------- loading

def _require(mapping, key, where):
    if not isinstance(mapping, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(mapping).__name__}")
    if key not in mapping:
        raise ValueError(f"{where}: missing required key '{key}'")
    return mapping[key]


def _vector(value, n, where):
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected {n} numbers, got {value!r}") from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: expected {n} finite numbers, got {value!r}")
    return arr


def _polygon(value, where):
    try:
        poly = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected a list of [x, y] corners") from None
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3 \
            or not np.all(np.isfinite(poly)):
        raise ValueError(f"{where}: expected at least 3 finite [x, y] corners, "
                         f"got {value!r}")
    # signed area (shoelace) > 0  <=>  counter-clockwise
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    if area <= 0:
        raise ValueError(f"{where}: corners must be counter-clockwise with "
                         f"positive area (signed area {area:.3g})")
    poly.setflags(write=False)
    return poly


def _resolve_yaml(name_or_path: str) -> Path:
    name_or_path = str(name_or_path)
    if name_or_path in KNOWN_ROBOTS:
        return models_dir() / f"{name_or_path}.yaml"
    path = Path(name_or_path).expanduser()
    if path.suffix in (".yaml", ".yml") or path.parent != Path("."):
        if not path.is_file():
            raise ValueError(f"robot description file '{path}' does not exist")
        return path.resolve()
    raise ValueError(
        f"unknown robot '{name_or_path}': expected one of {list(KNOWN_ROBOTS)} "
        f"or a path to a robot description YAML file")


def load_robot_description(name_or_path: str) -> RobotDescription:
    """Load a shipped robot by name, or a user's robot from its YAML file.

    The YAML's ``urdf`` is relative to the YAML's folder (for shipped robots,
    ``models/``); the returned description holds its absolute path.  The URDF
    is parsed once to check that every joint and frame named in the YAML
    exists; any problem raises ``ValueError`` naming the offending item.
    """
    path = _resolve_yaml(name_or_path)
    where = str(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f"{where}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping at the top level")

    name = str(_require(data, "name", where))
    urdf_rel = str(_require(data, "urdf", where))
    urdf = (path.parent / urdf_rel).resolve()
    if not urdf.is_file():
        raise ValueError(f"{where}: urdf '{urdf_rel}' not found (looked for {urdf})")
    base = str(_require(data, "floating_base_body", where))

    contacts_raw = _require(data, "contacts", where)
    if not isinstance(contacts_raw, list) or not contacts_raw:
        raise ValueError(f"{where}: 'contacts' must be a non-empty list")
    contacts = []
    for i, c in enumerate(contacts_raw):
        cw = f"{where}: contacts[{i}]"
        cname = str(_require(c, "name", cw))
        cw = f"{where}: contact '{cname}'"
        frame = str(_require(c, "frame", cw))
        poly = _polygon(_require(c, "support_polygon", cw), f"{cw} support_polygon")
        contacts.append(ContactSpec(cname, frame, poly))
    names = [c.name for c in contacts]
    if len(set(names)) != len(names):
        raise ValueError(f"{where}: duplicate contact names in {names}")

    pose = _require(data, "standing_pose", where)
    pw = f"{where}: standing_pose"
    base_position = _vector(_require(pose, "base_position", pw), 3, f"{pw} base_position")
    base_rpy = _vector(_require(pose, "base_rpy", pw), 3, f"{pw} base_rpy")
    jp_raw = _require(pose, "joint_positions", pw)
    if not isinstance(jp_raw, dict):
        raise ValueError(f"{pw} joint_positions: expected a mapping joint -> value")
    joint_positions = {}
    for j, val in jp_raw.items():
        try:
            joint_positions[str(j)] = float(val)
        except (TypeError, ValueError):
            raise ValueError(f"{pw} joint_positions: joint '{j}' has non-numeric "
                             f"value {val!r}") from None
        if not np.isfinite(joint_positions[str(j)]):
            raise ValueError(f"{pw} joint_positions: joint '{j}' is not finite")
    base_position.setflags(write=False)
    base_rpy.setflags(write=False)

    groups_raw = _require(data, "joint_groups", where)
    if not isinstance(groups_raw, dict):
        raise ValueError(f"{where}: 'joint_groups' must map group -> [joints]")
    joint_groups = {}
    for g, joints in groups_raw.items():
        if not isinstance(joints, list):
            raise ValueError(f"{where}: joint group '{g}' must be a list of joint names")
        joint_groups[str(g)] = tuple(str(j) for j in joints)

    description = RobotDescription(
        name=name, urdf=str(urdf), floating_base_body=base,
        contacts=tuple(contacts), standing_base_position=base_position,
        standing_base_rpy=base_rpy, standing_joint_positions=joint_positions,
        joint_groups=joint_groups, yaml_path=str(path))
    _validate_against_urdf(description, where)
    return description


def _single_dof_joint(plant, name: str, mi, where: str):
    """The joint ``name`` of model instance ``mi``; ValueError unless it exists with one position."""
    if not plant.HasJointNamed(name, mi):
        raise ValueError(f"{where}: joint '{name}' does not exist in model instance "
                         f"'{plant.GetModelInstanceName(mi)}'")
    joint = plant.GetJointByName(name, mi)
    if joint.num_positions() != 1:
        raise ValueError(f"{where}: joint '{name}' has {joint.num_positions()} positions, expected 1")
    return joint


def _validate_against_urdf(d: RobotDescription, where: str) -> None:
    plant = MultibodyPlant(0.0)
    try:
        mi = add_robot(plant, d)
    except Exception as e:  # parser errors are RuntimeError in pydrake
        raise ValueError(f"{where}: could not parse urdf '{d.urdf}': {e}") from None
    if not plant.HasBodyNamed(d.floating_base_body, mi):
        raise ValueError(f"{where}: floating_base_body '{d.floating_base_body}' "
                         f"is not a link of {d.urdf}")
    for c in d.contacts:
        if not plant.HasFrameNamed(c.frame, mi):
            raise ValueError(f"{where}: contact '{c.name}': frame '{c.frame}' "
                             f"does not exist in {d.urdf}")
    for j, val in d.standing_joint_positions.items():
        joint = _single_dof_joint(plant, j, mi, f"{where}: standing_pose joint_positions ({d.urdf})")
        lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not lo <= val <= hi:
            raise ValueError(f"{where}: standing_pose joint_positions: joint '{j}' "
                             f"= {val} is outside its limits [{lo}, {hi}]")
    for g, joints in d.joint_groups.items():
        for j in joints:
            if not plant.HasJointNamed(j, mi):
                raise ValueError(f"{where}: joint group '{g}': joint '{j}' does "
                                 f"not exist in {d.urdf}")


# -------------------------------------------------------------- plant building

def scaled_mass_urdf(urdf_path: str, mass_scale: float) -> str:
    """The URDF text with every link mass and inertia multiplied by ``mass_scale``.

    Used to give a controller a wrong model of the robot (the paper's model
    errors: hoses, electronics and friction missing from the CAD model).
    """
    import xml.etree.ElementTree as ET
    if not (np.isfinite(mass_scale) and mass_scale > 0):
        raise ValueError(f"mass_scale must be a positive number, got {mass_scale}")
    tree = ET.parse(urdf_path)
    for inertial in tree.getroot().iter("inertial"):
        mass = inertial.find("mass")
        if mass is not None:
            mass.set("value", repr(float(mass.get("value")) * mass_scale))
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if inertia.get(key) is not None:
                    inertia.set(key, repr(float(inertia.get(key)) * mass_scale))
    return ET.tostring(tree.getroot(), encoding="unicode")


def add_robot(plant: MultibodyPlant, description: RobotDescription,
              model_instance_name: str | None = None,
              mass_scale: float = 1.0) -> ModelInstanceIndex:
    """Parse the robot's URDF into ``plant``; returns its model instance.

    Only parses (with ``package://hid_drake_models`` resolvable); the caller
    finalizes.  With ``model_instance_name`` the instance is renamed, e.g. to
    add the same robot twice. ``mass_scale`` ≠ 1 scales every link's mass and
    inertia (see `scaled_mass_urdf`).
    """
    parser = Parser(plant)
    add_models_package(parser)
    if model_instance_name is not None:
        if plant.HasModelInstanceNamed(model_instance_name):
            raise ValueError(f"the plant already has a model instance named "
                             f"'{model_instance_name}'")
        parser.SetAutoRenaming(True)
    if mass_scale == 1.0:
        instances = parser.AddModels(file_name=description.urdf)
    else:
        instances = parser.AddModelsFromString(scaled_mass_urdf(description.urdf, mass_scale), "urdf")
    if len(instances) != 1:
        raise ValueError(f"{description.urdf}: expected exactly one model, "
                         f"got {len(instances)}")
    mi = instances[0]
    if model_instance_name is not None:
        plant.RenameModelInstance(mi, model_instance_name)
    return mi


def add_ground(plant: MultibodyPlant, static_friction: float = 1.0,
               dynamic_friction: float = 1.0) -> None:
    """A ground half-space at z = 0 (collision + a thin visual slab).

    Proximity properties as ``GROUND_CONTACT_PARAMETERS`` (same values as the
    shipped soles).  The plant must be registered as a SceneGraph source.
    """
    if not plant.geometry_source_is_registered():
        raise ValueError("add_ground: the plant is not registered with a SceneGraph "
                         "(use AddMultibodyPlantSceneGraph or "
                         "RegisterAsSourceForSceneGraph first)")
    if not (0 <= dynamic_friction <= static_friction):
        raise ValueError(f"add_ground: need 0 <= dynamic_friction ({dynamic_friction}) "
                         f"<= static_friction ({static_friction})")
    p = GROUND_CONTACT_PARAMETERS
    props = ProximityProperties()
    AddContactMaterial(dissipation=p["hunt_crossley_dissipation"],
                       point_stiffness=p["point_contact_stiffness"],
                       friction=CoulombFriction(static_friction, dynamic_friction),
                       properties=props)
    props.AddProperty("material", "relaxation_time", p["relaxation_time"])
    X_WG = HalfSpace.MakePose(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    plant.RegisterCollisionGeometry(plant.world_body(), X_WG, HalfSpace(),
                                    "ground_collision", props)
    plant.RegisterVisualGeometry(plant.world_body(),
                                 RigidTransform([0.0, 0.0, -0.005]),
                                 Box(6.0, 6.0, 0.01), "ground_visual",
                                 np.array([0.55, 0.6, 0.55, 1.0]))


def make_robot_plant(description: RobotDescription, time_step: float = 0.0,
                     with_ground: bool = False
                     ) -> tuple[MultibodyPlant, ModelInstanceIndex]:
    """A finalized plant holding only this robot (and the ground if asked).

    Without ground the plant has no SceneGraph (no geometry; kinematics and
    dynamics only).  With ground it is built with its own SceneGraph in a
    DiagramBuilder that the returned plant keeps alive.
    """
    if with_ground:
        builder = DiagramBuilder()
        plant, _ = AddMultibodyPlantSceneGraph(builder, time_step)
        mi = add_robot(plant, description)
        add_ground(plant)
    else:
        plant = MultibodyPlant(time_step)
        mi = add_robot(plant, description)
    plant.Finalize()
    return plant, mi


# ---------------------------------------------------------------- standing pose

def _find_instance(plant, description, model_instance):
    if model_instance is not None:
        return model_instance
    if plant.HasModelInstanceNamed(description.name):
        return plant.GetModelInstanceByName(description.name)
    candidates = [ModelInstanceIndex(i) for i in range(plant.num_model_instances())
                  if plant.HasBodyNamed(description.floating_base_body,
                                        ModelInstanceIndex(i))]
    if len(candidates) == 1:
        return candidates[0]
    raise ValueError(
        f"cannot tell which model instance is robot '{description.name}' "
        f"({len(candidates)} instances have a body '{description.floating_base_body}'); "
        f"pass model_instance")


def standing_positions(plant: MultibodyPlant, description: RobotDescription,
                       model_instance: ModelInstanceIndex | None = None) -> np.ndarray:
    """Full q (plant.num_positions(),) with the robot in its standing pose.

    Other model instances (and robot joints not in the YAML) keep the plant's
    default positions.
    """
    if not plant.is_finalized():
        raise ValueError("standing_positions: the plant must be finalized")
    mi = _find_instance(plant, description, model_instance)
    context = plant.CreateDefaultContext()
    if not plant.HasBodyNamed(description.floating_base_body, mi):
        raise ValueError(f"standing_positions: model instance "
                         f"'{plant.GetModelInstanceName(mi)}' has no body "
                         f"'{description.floating_base_body}'")
    base = plant.GetBodyByName(description.floating_base_body, mi)
    if not base.is_floating_base_body():
        raise ValueError(f"standing_positions: '{description.floating_base_body}' "
                         f"is not a floating body in this plant")
    X_WB = RigidTransform(RollPitchYaw(description.standing_base_rpy),
                          description.standing_base_position)
    plant.SetFreeBodyPose(context, base, X_WB)
    q = plant.GetPositions(context).copy()
    for name, value in description.standing_joint_positions.items():
        q[_single_dof_joint(plant, name, mi, "standing_positions").position_start()] = value
    return q


def standing_state(plant: MultibodyPlant, description: RobotDescription,
                   model_instance: ModelInstanceIndex | None = None) -> np.ndarray:
    """[q_standing; v = 0], (plant.num_multibody_states(),)."""
    q = standing_positions(plant, description, model_instance)
    return np.concatenate([q, np.zeros(plant.num_velocities())])
