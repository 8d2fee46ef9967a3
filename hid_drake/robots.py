"""Robot descriptions: a URDF as published, plus one YAML file of configuration.

A robot is a URDF plus a YAML file (shipped ones: ``models/<name>.yaml``) that
holds what a controller needs but the URDF may not express. The URDF is used
as it is: actuators, sole frames, package paths and contact points that it
lacks are configuration, added by `add_robot` before ``Finalize``. Schema
(keys marked * are required)::

    name: my_biped                     # *
    urdf: my_biped/robot.urdf          # * relative to the YAML file's folder
    packages: {my_biped: my_biped}     # package:// names -> folders (relative
                                       #   to the YAML's folder); see below
    floating_base_body: pelvis         # *
    actuators:                         # omit if the URDF has <transmission>s
      all_joints: true                 # every 1-DoF joint, or list `joints:`
      joints: [l_hip_pitch, ...]
      effort_limits: {l_knee: 80.0}    # N m, override the URDF <limit effort>
      default_effort_limit: 50.0       # N m, for joints whose URDF has none
    collision: urdf                    # or sole_points (see below)
    contacts:                          # * in the order the controller stacks them
      - name: left_foot                # *
        frame: l_sole                  # a frame of the URDF, or the name of the
                                       #   frame to add on `body`
        body: l_foot                   # add the sole frame on this body ...
        pose: {xyz: [x, y, z], rpy: [r, p, y]}  # ... at this pose in the body frame;
                                       #   omitted: from the body's collision points
        support_polygon: [[x, y], ...] # sole-frame corners (m), counter-clockwise;
                                       #   omitted: from the sole collision geometry
    standing_pose:                     # *
      joint_positions: {joint: value}  # * rad (m); joints left out stay at 0
      base_rpy: [0, 0, 0]              # floating-base orientation (default level)
      base_position: [x, y, z]         # optional override, checked (see below)

What the loader does and checks (every problem is one ``ValueError`` naming
the YAML file and the key):

- **Packages.** ``package://NAME/...`` URIs resolve through, in this order,
  the ``packages`` argument of `load_robot_description` (the CLI's
  ``--package NAME=DIR``), the environment variable ``HID_DRAKE_PACKAGE_PATH``
  (``NAME=DIR`` entries separated by ``:``), the YAML's ``packages`` and the
  shipped ``hid_drake_models``. A URI naming any other package is an error
  naming the package, before Drake parses anything.
- **Actuators.** With ``actuators``, a ``JointActuator`` named like its joint
  is added for every listed joint that has none yet (a URDF with
  transmissions keeps its own). Its effort limit is ``effort_limits[joint]``,
  else the URDF joint's ``<limit effort>`` (if > 0), else
  ``default_effort_limit``, else an error.
- **Sole frames.** A contact with ``body`` gets a ``FixedOffsetFrame`` named
  ``frame`` (default ``<name>_sole``) on that body. Without ``pose`` it is
  placed at the centre of the body's lowest collision points (spheres: their
  bottoms; boxes: their corners; within 1 mm of the lowest), axes parallel to
  the body frame. Without ``support_polygon`` the polygon is the convex hull
  of those points in the sole frame (they must lie in its x-y plane).
- **Collision geometry.** ``collision: urdf`` keeps the URDF's collision
  geometry; a collision mesh Drake cannot use (point contact needs its convex
  hull, which Drake computes for .obj, .vtk and .gltf only, so e.g. STL fails)
  is an error naming the file and this option. ``collision: sole_points``
  drops all of the URDF's collision geometry and puts a 5 mm sphere above each
  support-polygon corner of each contact (its bottom on the corner), the
  contact model of the shipped robots; it needs ``support_polygon``.
  Visual meshes Drake's Meshcat cannot show (anything but .obj, .gltf, .dae)
  are loaded and listed in ``RobotDescription.unshown_visual_meshes``.
- **Standing pose.** The joint values must be within limits. The floating-base
  position is computed by forward kinematics so that the sole origins lie on
  z = 0 and their midpoint is at the world origin (x = y = 0); the soles must
  then be flat (tilt < 0.5 deg) and at one height (within 1 mm), else the
  joint values are rejected. A ``base_position`` in the YAML is accepted only
  within 1 mm of that result.

Shipped robots: ``sarcos_lower_body`` (14 actuated DoF, the paper's robot),
``humanoid25`` (25 DoF, for timing studies) and ``mini_biped`` (12 DoF, a
URDF without transmissions or sole frames configured by its YAML alone).
See ``models/README.md``.

The functions never assume Drake's ordering of generalized coordinates: poses
are written joint by joint (and the floating base through
``SetFreeBodyPose``) into a scratch context and read back with
``GetPositions``.
"""


import dataclasses
import logging
import math
import os
import xml.etree.ElementTree as ET
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from pydrake.geometry import (
    AddContactMaterial,
    Box,
    HalfSpace,
    ProximityProperties,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    MultibodyPlant,
)
from pydrake.multibody.tree import FixedOffsetFrame, JointActuatorIndex, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from hid_drake.model_error import model_error_urdf, scale_urdf_inertial
from hid_drake.resources import MODELS_PACKAGE_NAME, models_dir
from hid_drake.yaml_config import ConfigError, closest, load_yaml_config

__all__ = [
    "ContactSpec",
    "RobotDescription",
    "KNOWN_ROBOTS",
    "GROUND_CONTACT_PARAMETERS",
    "PACKAGE_PATH_ENV",
    "SOLE_POINT_RADIUS",
    "shipped_robots",
    "load_robot_description",
    "add_robot",
    "add_ground",
    "make_robot_plant",
    "standing_positions",
    "standing_state",
]

#: Environment variable with extra package folders: ``NAME=DIR`` entries separated by ``os.pathsep``.
PACKAGE_PATH_ENV = "HID_DRAKE_PACKAGE_PATH"

#: Radius of the contact spheres that ``collision: sole_points`` puts on the sole corners (m).
SOLE_POINT_RADIUS = 0.005

#: Mesh formats Drake can take the convex hull of (point contact with a collision mesh).
CONVEX_HULL_MESH_SUFFIXES = (".obj", ".vtk", ".gltf")
#: Mesh formats Drake's Meshcat can show.
MESHCAT_MESH_SUFFIXES = (".obj", ".gltf", ".dae")

FLAT_SOLE_TOLERANCE_DEG = 0.5
SOLE_HEIGHT_TOLERANCE_M = 1e-3
BASE_POSITION_TOLERANCE_M = 1e-3
LOWEST_POINTS_TOLERANCE_M = 1e-3


def shipped_robots() -> tuple[str, ...]:
    """Names of the robots shipped in ``models/``: each ``<name>.yaml`` with a top-level
    ``urdf:`` key (the folder also holds companion files such as
    ``<name>_hydraulics.yaml``, which are not robot descriptions)."""
    return tuple(sorted(p.stem for p in models_dir().glob("*.yaml")
                        if re.search(r"^urdf\s*:", p.read_text(), re.MULTILINE)))


KNOWN_ROBOTS = shipped_robots()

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
SOLE_POINT_FRICTION = 1.0


# ------------------------------------------------------------------ the schema

@dataclass
class PoseConfig:
    """A pose in a parent frame: translation (m) and roll-pitch-yaw (rad)."""
    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class ContactConfig:
    name: str = ""
    frame: str = ""
    body: str = ""
    pose: Optional[PoseConfig] = None
    support_polygon: Optional[list[list[float]]] = None


@dataclass
class ActuatorsConfig:
    all_joints: bool = False
    joints: list[str] = field(default_factory=list)
    effort_limits: dict[str, float] = field(default_factory=dict)
    default_effort_limit: Optional[float] = None


@dataclass
class StandingPoseConfig:
    joint_positions: dict[str, float] = field(default_factory=dict)
    base_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_position: Optional[list[float]] = None


@dataclass
class RobotConfig:
    """The robot YAML file's schema (see the module docstring)."""
    name: str = ""
    urdf: str = ""
    packages: dict[str, str] = field(default_factory=dict)
    floating_base_body: str = ""
    actuators: Optional[ActuatorsConfig] = None
    collision: str = "urdf"
    contacts: list[ContactConfig] = field(default_factory=list)
    standing_pose: Optional[StandingPoseConfig] = None


_REMOVED_KEYS = {
    "joint_groups": "joint groups were removed from the schema: nothing used them",
}
COLLISION_MODES = ("urdf", "sole_points")


# ---------------------------------------------------------------- descriptions

@dataclass(frozen=True)
class ContactSpec:
    """One contact of the robot with the environment.

    ``frame`` is the name of a frame of the robot model (the sole frame: origin
    at the sole centre on the sole plane, z along the sole normal pointing
    up, x forward); ``support_polygon`` is (k, 2), the corners in that frame's x-y
    plane, counter-clockwise. When ``body`` is set, `add_robot` adds ``frame``
    as a ``FixedOffsetFrame`` at ``pose_in_body`` (X_BF) on that body.
    """

    name: str
    frame: str
    support_polygon: np.ndarray
    body: str = ""
    pose_in_body: Optional[RigidTransform] = field(default=None, compare=False)


@dataclass(frozen=True)
class ActuatorSpec:
    """A JointActuator that `add_robot` adds: on joint ``joint``, same name."""
    joint: str
    effort_limit: float


@dataclass(frozen=True)
class RobotDescription:
    """A robot: its URDF (absolute path) and configuration from its YAML.

    ``standing_base_position`` is computed by forward kinematics (see the
    module docstring), not read from the YAML.
    """

    name: str
    urdf: str
    floating_base_body: str
    contacts: tuple[ContactSpec, ...]
    standing_base_position: np.ndarray
    standing_base_rpy: np.ndarray
    standing_joint_positions: dict[str, float]
    yaml_path: str = field(default="", compare=False)
    package_paths: dict[str, str] = field(default_factory=dict, compare=False)
    added_actuators: tuple[ActuatorSpec, ...] = ()
    collision: str = "urdf"
    unshown_visual_meshes: tuple[str, ...] = field(default=(), compare=False)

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

def _vector(value, n, where, file):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where}: expected {n} finite numbers, got {value!r}", file)
    arr.setflags(write=False)
    return arr


def _polygon(value, where, file):
    poly = np.asarray(value, dtype=float) if value else np.zeros((0, 2))
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3 \
            or not np.all(np.isfinite(poly)):
        raise ConfigError(f"{where}: expected at least 3 finite [x, y] corners, "
                          f"got {value!r}", file)
    # signed area (shoelace) > 0  <=>  counter-clockwise
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    if area <= 0:
        raise ConfigError(f"{where}: corners must be counter-clockwise with "
                          f"positive area (signed area {area:.3g})", file)
    poly.setflags(write=False)
    return poly


def _convex_hull_ccw(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of (N, 2) points."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) < 3:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _resolve_yaml(name_or_path: str) -> Path:
    name_or_path = str(name_or_path)
    shipped = shipped_robots()
    if name_or_path in shipped:
        return models_dir() / f"{name_or_path}.yaml"
    path = Path(name_or_path).expanduser()
    if path.suffix in (".yaml", ".yml") or path.parent != Path("."):
        if not path.exists():
            raise ConfigError("robot description file not found (it does not exist)", path)
        return path.resolve()
    raise ValueError(
        f"unknown robot '{name_or_path}'{closest(name_or_path, shipped)} "
        f"(shipped robots: {', '.join(shipped)}; or give a path to a robot YAML file)")


def packages_from_environment() -> dict[str, str]:
    """``HID_DRAKE_PACKAGE_PATH``: ``NAME=DIR`` entries separated by ``os.pathsep``."""
    text = os.environ.get(PACKAGE_PATH_ENV, "")
    packages = {}
    for entry in filter(None, text.split(os.pathsep)):
        name, sep, folder = entry.partition("=")
        if not sep or not name or not folder:
            raise ValueError(f"environment variable {PACKAGE_PATH_ENV}: entry {entry!r} is not NAME=DIR")
        packages[name] = folder
    return packages


def _urdf_facts(urdf: Path, file) -> dict:
    """What the loader needs from the URDF text before Drake parses it."""
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as e:
        raise ConfigError(f"urdf '{urdf}' is not valid XML: {e}", file) from None
    uris = []
    for element in root.iter():
        for value in element.attrib.values():
            if value.startswith("package://"):
                uris.append(value)
    collision_meshes = [m.get("filename", "") for c in root.iter("collision")
                        for m in c.iter("mesh")]
    visual_meshes = [m.get("filename", "") for v in root.iter("visual") for m in v.iter("mesh")]
    efforts = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            try:
                efforts[joint.get("name")] = float(limit.get("effort"))
            except ValueError:
                pass
    return dict(uris=uris, collision_meshes=collision_meshes, visual_meshes=visual_meshes,
                efforts=efforts)


def load_robot_description(name_or_path: str, packages: dict | None = None) -> RobotDescription:
    """Load a shipped robot by name, or a user's robot from its YAML file.

    ``packages`` maps extra package names to folders (they take precedence over
    ``HID_DRAKE_PACKAGE_PATH`` and the YAML's ``packages``). The URDF is parsed
    to check every name in the YAML and to compute the sole frames, support
    polygons and standing base position where the YAML leaves them out; any
    problem raises ``ValueError`` naming the file and key.
    """
    path = _resolve_yaml(name_or_path)
    file = str(path)
    config = load_yaml_config(path, RobotConfig, "robot description", removed=_REMOVED_KEYS)
    for key in ("name", "urdf", "floating_base_body"):
        if not getattr(config, key):
            raise ConfigError(f"missing required key '{key}'", file)
    if not config.contacts:
        raise ConfigError("missing required key 'contacts' (a non-empty list)", file)
    if config.standing_pose is None:
        raise ConfigError("missing required key 'standing_pose'", file)
    if config.collision not in COLLISION_MODES:
        raise ConfigError(f"collision: expected one of {list(COLLISION_MODES)}, got "
                          f"'{config.collision}'{closest(config.collision, COLLISION_MODES)}", file)

    urdf = (path.parent / config.urdf).resolve()
    if not urdf.is_file():
        raise ConfigError(f"urdf: file '{config.urdf}' not found (looked for {urdf})", file)

    package_paths = {MODELS_PACKAGE_NAME: str(models_dir())}
    for source, mapping in (("packages", config.packages),
                            (PACKAGE_PATH_ENV, packages_from_environment()),
                            ("--package", packages or {})):
        for name, folder in mapping.items():
            folder_path = (path.parent / Path(folder).expanduser()).resolve()
            if not folder_path.is_dir():
                raise ConfigError(f"{source}: package '{name}' maps to '{folder}', which is "
                                  f"not a folder (looked for {folder_path})", file)
            package_paths[str(name)] = str(folder_path)

    facts = _urdf_facts(urdf, file)
    for uri in facts["uris"]:
        package = uri[len("package://"):].split("/", 1)[0]
        if package not in package_paths:
            raise ConfigError(
                f"urdf '{urdf.name}' refers to package '{package}' ({uri}), which is not "
                f"mapped: add 'packages: {{{package}: <folder>}}' to the robot YAML, pass "
                f"--package {package}=<folder>, or set {PACKAGE_PATH_ENV}", file)
    if config.collision == "urdf":
        for mesh in facts["collision_meshes"]:
            if Path(mesh).suffix.lower() not in CONVEX_HULL_MESH_SUFFIXES:
                raise ConfigError(
                    f"urdf '{urdf.name}' has a collision mesh '{mesh}' that Drake cannot use "
                    f"(point contact needs its convex hull, computed for "
                    f"{', '.join(CONVEX_HULL_MESH_SUFFIXES)} only): set 'collision: sole_points' "
                    f"to replace the URDF's collision geometry by points on the soles, or "
                    f"convert the mesh", file)
    unshown = tuple(m for m in facts["visual_meshes"]
                    if Path(m).suffix.lower() not in MESHCAT_MESH_SUFFIXES)

    pose = config.standing_pose
    joint_positions = {}
    for joint, value in pose.joint_positions.items():
        if not math.isfinite(value):
            raise ConfigError(f"standing_pose.joint_positions.{joint}: not a finite number", file)
        joint_positions[str(joint)] = float(value)
    base_rpy = _vector(pose.base_rpy, 3, "standing_pose.base_rpy", file)
    base_position_override = None
    if pose.base_position is not None:
        base_position_override = _vector(pose.base_position, 3, "standing_pose.base_position", file)

    draft = RobotDescription(
        name=config.name, urdf=str(urdf), floating_base_body=config.floating_base_body,
        contacts=(), standing_base_position=np.zeros(3), standing_base_rpy=base_rpy,
        standing_joint_positions=joint_positions, yaml_path=file,
        package_paths=package_paths, collision=config.collision,
        unshown_visual_meshes=unshown)

    # Parse the URDF as it is (with SceneGraph, for its collision geometry).
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    try:
        mi = _parse(plant, draft)
    except (RuntimeError, ValueError) as e:  # parser errors are RuntimeError in pydrake
        raise ConfigError(f"urdf '{urdf}': Drake could not parse it: {e}", file) from None
    if not plant.HasBodyNamed(config.floating_base_body, mi):
        raise ConfigError(f"floating_base_body: '{config.floating_base_body}' is not a link of "
                          f"{urdf.name}{closest(config.floating_base_body, _body_names(plant, mi))}",
                          file)

    contacts = tuple(_contact_spec(plant, scene_graph, mi, c, i, config.collision, file)
                     for i, c in enumerate(config.contacts))
    names = [c.name for c in contacts]
    if len(set(names)) != len(names):
        raise ConfigError(f"contacts: duplicate contact names in {names}", file)
    frames = [c.frame for c in contacts]
    if len(set(frames)) != len(frames):
        raise ConfigError(f"contacts: two contacts use the same frame in {frames}", file)
    actuators = _actuator_specs(plant, mi, config.actuators, facts["efforts"], file)

    description = dataclasses.replace(draft, contacts=contacts, added_actuators=actuators)
    finished = MultibodyPlant(0.0)
    mi = add_robot(finished, description)
    finished.Finalize()
    _check_joint_positions(finished, mi, description, file)
    base_position = _standing_base_position(finished, mi, description, file)
    if base_position_override is not None:
        error = np.linalg.norm(base_position_override - base_position)
        if error > BASE_POSITION_TOLERANCE_M:
            raise ConfigError(
                f"standing_pose.base_position {list(base_position_override)} does not put the "
                f"soles on the ground: forward kinematics gives {np.round(base_position, 6).tolist()} "
                f"({error * 1e3:.1f} mm away); remove the key to use the computed one", file)
        base_position = base_position_override
    base_position = np.array(base_position, dtype=float)
    base_position.setflags(write=False)
    return dataclasses.replace(description, standing_base_position=base_position)


def _body_names(plant, mi):
    return [plant.get_body(b).name() for b in plant.GetBodyIndices(mi)]


def _joint_names(plant, mi):
    return [plant.get_joint(j).name() for j in plant.GetJointIndices(mi)]


def _lowest_collision_points(plant, scene_graph, body, file, where) -> np.ndarray:
    """(N, 3) candidate support points of ``body``'s collision geometry, body frame."""
    inspector = scene_graph.model_inspector()
    points = []
    for g in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(g)
        X_BG = inspector.GetPoseInFrame(g)
        if isinstance(shape, Sphere):
            points.append(X_BG.translation() - [0.0, 0.0, shape.radius()])
        elif isinstance(shape, Box):
            half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
            signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            points.extend(X_BG.multiply((signs * half).T).T)
        else:
            raise ConfigError(
                f"{where}: body '{body.name()}' has collision geometry of type "
                f"{type(shape).__name__}, from which no sole can be computed (spheres and boxes "
                f"only): give the contact's pose and support_polygon", file)
    if not points:
        raise ConfigError(f"{where}: body '{body.name()}' has no collision geometry to compute "
                          f"the sole from: give the contact's pose and support_polygon", file)
    return np.array(points)


def _contact_spec(plant, scene_graph, mi, c: ContactConfig, i: int, collision: str, file):
    if not c.name:
        raise ConfigError(f"contacts[{i}]: missing required key 'name'", file)
    where = f"contacts[{i}] ({c.name})"
    polygon = None
    if c.support_polygon is not None:
        polygon = _polygon(c.support_polygon, f"{where}.support_polygon", file)
    elif collision == "sole_points":
        raise ConfigError(f"{where}: missing key 'support_polygon' (needed with "
                          f"'collision: sole_points', which puts contact points on its corners)",
                          file)
    if c.body:
        frame_name = c.frame or f"{c.name}_sole"
        if not plant.HasBodyNamed(c.body, mi):
            raise ConfigError(f"{where}.body: '{c.body}' is not a link of the URDF"
                              f"{closest(c.body, _body_names(plant, mi))}", file)
        if plant.HasFrameNamed(frame_name, mi):
            raise ConfigError(f"{where}.frame: the URDF already has a frame '{frame_name}'; "
                              f"name the new sole frame differently or drop 'body'", file)
        body = plant.GetBodyByName(c.body, mi)
        if c.pose is not None:
            X_BS = RigidTransform(RollPitchYaw(_vector(c.pose.rpy, 3, f"{where}.pose.rpy", file)),
                                  _vector(c.pose.xyz, 3, f"{where}.pose.xyz", file))
            lowest_B = None
        else:
            if collision == "sole_points":
                raise ConfigError(f"{where}: missing key 'pose' (with 'collision: sole_points' "
                                  f"the URDF's collision points are dropped, so the sole frame "
                                  f"cannot be computed from them)", file)
            points = _lowest_collision_points(plant, scene_graph, body, file, where)
            z_min = points[:, 2].min()
            lowest_B = points[points[:, 2] < z_min + LOWEST_POINTS_TOLERANCE_M]
            centre = (lowest_B[:, :2].min(axis=0) + lowest_B[:, :2].max(axis=0)) / 2
            X_BS = RigidTransform([centre[0], centre[1], z_min])
    else:
        if c.pose is not None:
            raise ConfigError(f"{where}.pose: a pose needs 'body' (the link the new sole frame "
                              f"is fixed to)", file)
        if not c.frame:
            raise ConfigError(f"{where}: give 'frame' (a frame of the URDF) or 'body' (to add "
                              f"a sole frame)", file)
        if not plant.HasFrameNamed(c.frame, mi):
            frames = [plant.get_frame(f).name() for f in plant.GetFrameIndices(mi)]
            raise ConfigError(f"{where}.frame: '{c.frame}' does not exist in the URDF"
                              f"{closest(c.frame, frames)} (or give 'body' and 'pose' to add it)",
                              file)
        frame_name = c.frame
        frame = plant.GetFrameByName(c.frame, mi)
        body, X_BS, lowest_B = frame.body(), frame.GetFixedPoseInBodyFrame(), None
    if polygon is None:
        if lowest_B is None:
            lowest_B = _lowest_collision_points(plant, scene_graph, body, file, where)
        points_S = X_BS.inverse().multiply(lowest_B.T).T
        z_min = points_S[:, 2].min()
        sole = points_S[points_S[:, 2] < z_min + LOWEST_POINTS_TOLERANCE_M]
        if np.max(np.abs(sole[:, 2])) > LOWEST_POINTS_TOLERANCE_M:
            raise ConfigError(f"{where}: the lowest collision points of '{body.name()}' are "
                              f"{z_min * 1e3:.1f} mm from the sole frame's x-y plane; fix the "
                              f"pose or give support_polygon", file)
        hull = _convex_hull_ccw(sole[:, :2])
        polygon = _polygon(hull.tolist(), f"{where} (support polygon from the collision "
                           f"geometry of '{body.name()}')", file)
    return ContactSpec(c.name, frame_name, polygon, body=c.body,
                       pose_in_body=X_BS if c.body else None)


def _actuator_specs(plant, mi, config: ActuatorsConfig | None, efforts: dict, file):
    if config is None:
        return ()
    actuated = {plant.get_joint_actuator(JointActuatorIndex(k)).joint().name()
                for k in range(plant.num_actuators())
                if plant.get_joint_actuator(JointActuatorIndex(k)).model_instance() == mi}
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(mi)]
    one_dof = [j.name() for j in joints if j.num_velocities() == 1]
    if config.all_joints and config.joints:
        raise ConfigError("actuators: give either 'all_joints: true' or a 'joints' list, not both",
                          file)
    if config.all_joints:
        chosen = one_dof
    else:
        if not config.joints:
            raise ConfigError("actuators: give 'all_joints: true' or a 'joints' list", file)
        for j in config.joints:
            if j not in one_dof:
                raise ConfigError(f"actuators.joints: '{j}' is not a 1-DoF joint of the URDF"
                                  f"{closest(j, one_dof)}", file,
                                  key=f"actuators.joints[{config.joints.index(j)}]")
        chosen = list(dict.fromkeys(config.joints))
    for j, value in config.effort_limits.items():
        if j not in chosen and j not in actuated:
            raise ConfigError(f"actuators.effort_limits: '{j}' is not an actuated joint"
                              f"{closest(j, chosen)}", file, key=f"actuators.effort_limits.{j}")
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"actuators.effort_limits.{j}: must be a positive number, got {value}",
                              file)
        if j in actuated:
            raise ConfigError(f"actuators.effort_limits.{j}: the URDF's transmission already "
                              f"sets this joint's actuator and its effort limit", file)
    default = config.default_effort_limit
    if default is not None and not (math.isfinite(default) and default > 0):
        raise ConfigError(f"actuators.default_effort_limit: must be a positive number, got {default}",
                          file)
    specs = []
    for j in chosen:
        if j in actuated:
            continue
        limit = config.effort_limits.get(j)
        if limit is None and efforts.get(j, 0.0) > 0:
            limit = efforts[j]
        if limit is None:
            limit = default
        if limit is None:
            raise ConfigError(f"actuators: joint '{j}' has no effort limit in the URDF: give "
                              f"actuators.effort_limits.{j} or actuators.default_effort_limit", file)
        specs.append(ActuatorSpec(j, float(limit)))
    return tuple(specs)


def _single_dof_joint(plant, name: str, mi, where: str):
    """The joint ``name`` of model instance ``mi``; ValueError unless it exists with one position."""
    if not plant.HasJointNamed(name, mi):
        raise ValueError(f"{where}: joint '{name}' does not exist in model instance "
                         f"'{plant.GetModelInstanceName(mi)}'{closest(name, _joint_names(plant, mi))}")
    joint = plant.GetJointByName(name, mi)
    if joint.num_positions() != 1:
        raise ValueError(f"{where}: joint '{name}' has {joint.num_positions()} positions, expected 1")
    return joint


def _check_joint_positions(plant, mi, d: RobotDescription, file) -> None:
    for j, val in d.standing_joint_positions.items():
        try:
            joint = _single_dof_joint(plant, j, mi, "standing_pose.joint_positions")
        except ValueError as e:
            raise ConfigError(str(e), file, key=f"standing_pose.joint_positions.{j}") from None
        lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not lo <= val <= hi:
            raise ConfigError(f"standing_pose.joint_positions.{j}: {val} is outside the joint's "
                              f"limits [{lo}, {hi}]", file)


def _standing_base_position(plant, mi, d: RobotDescription, file) -> np.ndarray:
    """The base position that puts the sole origins on z = 0, their midpoint at x = y = 0."""
    base = plant.GetBodyByName(d.floating_base_body, mi)
    if not base.is_floating_base_body():
        raise ConfigError(f"floating_base_body: '{d.floating_base_body}' is not the root of the "
                          f"URDF's tree (Drake gives a floating joint only to a root link)", file)
    context = plant.CreateDefaultContext()
    _write_pose(plant, context, mi, base, d, np.zeros(3))
    soles = np.array([plant.GetFrameByName(c.frame, mi).CalcPoseInWorld(context).translation()
                      for c in d.contacts])
    for c in d.contacts:
        R = plant.GetFrameByName(c.frame, mi).CalcPoseInWorld(context).rotation().matrix()
        tilt = math.degrees(math.acos(np.clip(R[2, 2], -1.0, 1.0)))
        if tilt > FLAT_SOLE_TOLERANCE_DEG:
            raise ConfigError(f"standing_pose: in this pose the sole frame '{c.frame}' of contact "
                              f"'{c.name}' is tilted {tilt:.2f} deg from level; change "
                              f"standing_pose.joint_positions (or base_rpy) so the soles are flat",
                              file)
    spread = np.ptp(soles[:, 2])
    if spread > SOLE_HEIGHT_TOLERANCE_M:
        raise ConfigError(f"standing_pose: in this pose the sole origins are at heights that differ "
                          f"by {spread * 1e3:.1f} mm; change standing_pose.joint_positions so all "
                          f"soles are on the ground", file)
    midpoint = soles.mean(axis=0)
    return -np.array([midpoint[0], midpoint[1], midpoint[2]])


def _write_pose(plant, context, mi, base, d: RobotDescription, base_position) -> None:
    """Write the standing pose (base at ``base_position``) into ``context``, joint by joint."""
    plant.SetFreeBodyPose(context, base, RigidTransform(RollPitchYaw(d.standing_base_rpy),
                                                        base_position))
    q = plant.GetPositions(context).copy()
    for name, value in d.standing_joint_positions.items():
        q[_single_dof_joint(plant, name, mi, "standing_positions").position_start()] = value
    plant.SetPositions(context, q)


# -------------------------------------------------------------- plant building

def scaled_mass_urdf(urdf_path: str, mass_scale: float) -> str:
    """The URDF text with every link mass and inertia multiplied by ``mass_scale``.

    Used to give a controller a wrong model of the robot (the paper's model
    errors: hoses, electronics and friction missing from the CAD model).
    """
    if not (np.isfinite(mass_scale) and mass_scale > 0):
        raise ValueError(f"mass_scale must be a positive number, got {mass_scale}")
    return _urdf_text(Path(urdf_path), mass_scale, strip_collision=False)


def _urdf_text(urdf: Path, mass_scale: float, strip_collision: bool) -> str:
    """The URDF as text for ``AddModelsFromString``: masses scaled, collision
    elements removed if asked, relative mesh file names made absolute."""
    tree = ET.parse(urdf)
    root = tree.getroot()
    if mass_scale != 1.0:
        for inertial in root.iter("inertial"):
            scale_urdf_inertial(inertial, mass_scale)
    if strip_collision:
        for link in root.iter("link"):
            for collision in link.findall("collision"):
                link.remove(collision)
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((urdf.parent / name).resolve()))
    return ET.tostring(root, encoding="unicode")


def _parse(plant: MultibodyPlant, description: RobotDescription, mass_scale: float = 1.0,
           rename: bool = False, model_error=None) -> ModelInstanceIndex:
    parser = Parser(plant)
    package_map = parser.package_map()
    for name, folder in {MODELS_PACKAGE_NAME: str(models_dir()), **description.package_paths}.items():
        if package_map.Contains(name):
            if Path(package_map.GetPath(name)).resolve() != Path(folder).resolve():
                package_map.Remove(name)
                package_map.Add(name, folder)
        else:
            package_map.Add(name, folder)
    if rename:
        parser.SetAutoRenaming(True)
    strip = description.collision == "sole_points"
    inertial_error = model_error is not None and model_error.has_inertial_error
    if mass_scale == 1.0 and not strip and not inertial_error:
        instances = parser.AddModels(file_name=description.urdf)
    else:
        text = _urdf_text(Path(description.urdf), mass_scale, strip)
        if inertial_error:
            text = model_error_urdf(text, model_error)
        instances = parser.AddModelsFromString(text, "urdf")
    if len(instances) != 1:
        raise ValueError(f"{description.urdf}: expected exactly one model, got {len(instances)}")
    return instances[0]


def _contact_properties(static_friction: float, dynamic_friction: float) -> ProximityProperties:
    """Proximity properties of ``GROUND_CONTACT_PARAMETERS`` with this friction (the
    ground and the sole points)."""
    p = GROUND_CONTACT_PARAMETERS
    props = ProximityProperties()
    AddContactMaterial(dissipation=p["hunt_crossley_dissipation"],
                       point_stiffness=p["point_contact_stiffness"],
                       friction=CoulombFriction(static_friction, dynamic_friction),
                       properties=props)
    props.AddProperty("material", "relaxation_time", p["relaxation_time"])
    return props


def _sole_point_properties() -> ProximityProperties:
    return _contact_properties(SOLE_POINT_FRICTION, SOLE_POINT_FRICTION)


def add_robot(plant: MultibodyPlant, description: RobotDescription,
              model_instance_name: str | None = None,
              mass_scale: float = 1.0, model_error=None) -> ModelInstanceIndex:
    """Parse the robot's URDF into ``plant`` and add its configuration; returns
    its model instance.

    Adds what the YAML configures (sole ``FixedOffsetFrame`` s, actuators, and
    with ``collision: sole_points`` the sole contact spheres, if the plant has
    a SceneGraph); the caller finalizes. With ``model_instance_name`` the
    instance is renamed, e.g. to add the same robot twice. ``mass_scale`` ≠ 1
    scales every link's mass and inertia (see `scaled_mass_urdf`); ``model_error``
    (a `hid_drake.model_error.ModelErrorConfig`) applies its inertial errors
    (`hid_drake.model_error.model_error_urdf`; its friction is the station's).
    """
    if not (np.isfinite(mass_scale) and mass_scale > 0):
        raise ValueError(f"mass_scale must be a positive number, got {mass_scale}")
    if model_instance_name is not None and plant.HasModelInstanceNamed(model_instance_name):
        raise ValueError(f"the plant already has a model instance named '{model_instance_name}'")
    mi = _parse(plant, description, mass_scale, rename=model_instance_name is not None,
                model_error=model_error)
    if model_instance_name is not None:
        plant.RenameModelInstance(mi, model_instance_name)
    for c in description.contacts:
        if c.body:
            body = plant.GetBodyByName(c.body, mi)
            plant.AddFrame(FixedOffsetFrame(c.frame, body.body_frame(), c.pose_in_body, mi))
    for a in description.added_actuators:
        plant.AddJointActuator(a.joint, plant.GetJointByName(a.joint, mi), a.effort_limit)
    if description.collision == "sole_points" and plant.geometry_source_is_registered():
        props = _sole_point_properties()
        r = SOLE_POINT_RADIUS
        for c in description.contacts:
            frame = plant.GetFrameByName(c.frame, mi)
            X_BS = frame.GetFixedPoseInBodyFrame()
            for k, (x, y) in enumerate(c.support_polygon):
                plant.RegisterCollisionGeometry(
                    frame.body(), X_BS @ RigidTransform([x, y, r]), Sphere(r),
                    f"{c.name}_sole_point_{k}", props)
    return mi


class _DropDrakeMessage(logging.Filter):
    """Drops Drake log records that contain ``text`` (a known, harmless message)."""

    def __init__(self, text: str):
        super().__init__()
        self.text = text

    def filter(self, record) -> bool:
        return self.text not in record.getMessage()


#: Drake warns, when a context is made, that a rigid half space takes no part in
#: deformable contact. No deformable body is ever added here, so `add_ground`
#: (which registers the half space) installs this filter on the "drake" logger.
HALF_SPACE_WARNING = "half spaces are not currently supported for deformable contact"


def _drop_half_space_warning() -> None:
    logger = logging.getLogger("drake")
    if not any(isinstance(f, _DropDrakeMessage) and f.text == HALF_SPACE_WARNING
               for f in logger.filters):
        logger.addFilter(_DropDrakeMessage(HALF_SPACE_WARNING))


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
    props = _contact_properties(static_friction, dynamic_friction)
    X_WG = HalfSpace.MakePose(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    _drop_half_space_warning()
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
    _write_pose(plant, context, mi, base, description, description.standing_base_position)
    return plant.GetPositions(context).copy()


def standing_state(plant: MultibodyPlant, description: RobotDescription,
                   model_instance: ModelInstanceIndex | None = None) -> np.ndarray:
    """[q_standing; v = 0], (plant.num_multibody_states(),)."""
    q = standing_positions(plant, description, model_instance)
    return np.concatenate([q, np.zeros(plant.num_velocities())])
