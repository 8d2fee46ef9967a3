"""Robot descriptions: a URDF as published, plus one YAML file of configuration.

A robot is a URDF plus a YAML file (shipped ones: ``models/<name>.yaml``) that
holds what a controller needs but the URDF may not express. The URDF is used
as it is: actuators, sole frames, package paths and contact points that it
lacks are configuration, added by `add_robot` before ``Finalize``. Schema
(keys marked * are required)::

    name: my_biped                     # *
    urdf: my_biped/robot.urdf          # * relative to the YAML file's folder, or
                                       #   package://NAME/path (an installed package)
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
                                       #   omitted: from the body's collision primitives
        support_polygon: [[x, y], ...] # sole-frame corners (m), counter-clockwise;
                                       #   omitted: from the collision primitives
    standing_pose:                     # *
      joint_positions: {joint: value}  # * rad (m); joints left out stay at 0
      base_rpy: [0, 0, 0]              # floating-base orientation (default level)
      base_position: [x, y, z]         # optional override, checked (see below)
    task_parameters:                   # this robot's task parameters per preset:
      table2_balance:                  #   preset hierarchy ->
        posture: {kp_joint: 40.0}      #   task type (a hierarchy tag) -> numbers

What the loader does and checks (every problem is one ``ValueError`` naming
the YAML file and the key):

- **Packages.** ``package://NAME/...`` URIs resolve through, in this order,
  the ``packages`` argument of `load_robot_description` (the CLI's
  ``--package NAME=DIR``), ``HID_DRAKE_PACKAGE_PATH`` (``NAME=DIR`` entries
  separated by ``:``), the YAML's ``packages``, the shipped ``hid_drake_models``
  and, for the ``urdf`` key, a package a pip wheel installed
  (`installed_package_folder`, e.g. ``example-robot-data``). Any other package
  is an error naming it and the URDF's file and line, before Drake parses.
- **The URDF text** Drake gets is cleaned in memory (`hid_drake.robot_urdf`:
  ``<mimic>`` on fixed joints dropped, ``package:///`` read as ``package://``,
  unusable collision meshes dropped); Drake's parse errors name the URDF's
  file and line.
- **Actuators.** With ``actuators``, a ``JointActuator`` named like its joint
  is added for every listed joint that has none yet (a URDF with
  transmissions keeps its own). Its effort limit is ``effort_limits[joint]``,
  else the URDF joint's ``<limit effort>`` (if > 0), else
  ``default_effort_limit``, else an error.
- **Sole frames** (`hid_drake.robot_soles`). A contact with ``body`` gets a
  ``FixedOffsetFrame`` named ``frame`` (default ``<name>_sole``) on that body,
  at ``pose`` or at the centre of the body's lowest collision primitives; the
  polygon is ``support_polygon`` or the hull of those points.
- **Collision geometry.** ``collision: urdf`` keeps the URDF's collision
  geometry except meshes Drake cannot use for point contact (it needs their
  convex hull, computed for .obj, .vtk and .gltf only): those (e.g. STL, .dae)
  are dropped and listed in ``RobotDescription.dropped_collision_meshes``.
  ``collision: sole_points`` drops all of it and puts a 5 mm sphere above each
  support-polygon corner of each contact (its bottom on the corner), the
  contact model of the shipped robots. Visual meshes Drake's Meshcat cannot
  show are loaded and listed in ``RobotDescription.unshown_visual_meshes``.
- **Standing pose.** The joint values must be within limits. The floating-base
  position is computed by forward kinematics so that the sole origins lie on
  z = 0 and their midpoint is at the world origin (x = y = 0); the soles must
  then be flat (tilt < 0.5 deg) and at one height (within 1 mm), else the
  joint values are rejected. A ``base_position`` in the YAML is accepted only
  within 1 mm of that result. The robot's forward is the mean x axis of its
  sole frames there (``standing_heading_deg``; push direction 0).
- **Task parameters.** ``task_parameters`` sets parameters of a preset hierarchy's
  tasks for this robot (`RobotDescription.robot_hierarchy`: every task of that type
  when the controller runs that preset), e.g. stiffer posture gains for a robot with
  light limbs; an unknown preset, task type or parameter, or a value the task
  refuses, is an error naming ``task_parameters.PRESET.TYPE.PARAMETER``.

Shipped robots: see ``models/README.md`` (``hid-drake robots`` lists them).

The functions never assume Drake's ordering of generalized coordinates: poses
are written joint by joint (and the floating base through
``SetFreeBodyPose``) into a scratch context and read back with
``GetPositions``.
"""


import dataclasses
import math
import re
import sys
from pathlib import Path

import numpy as np

from pydrake.geometry import AddContactMaterial, Box, HalfSpace, ProximityProperties, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, JointActuatorIndex, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from hid_drake.drake_log import drop_drake_message
from hid_drake.resources import MODELS_PACKAGE_NAME, models_dir
from hid_drake.robot_schema import (COLLISION_MODES, REMOVED_KEYS, ActuatorsConfig, ActuatorSpec,
                                    ContactSpec, RobotConfig, RobotDescription,
                                    check_task_parameters)
from hid_drake.robot_standing import (check_joint_positions, standing_base_position,
                                      standing_heading_deg, standing_positions, standing_state)
from hid_drake.robot_soles import body_names, contact_spec, vector
from hid_drake.robot_urdf import (MESHCAT_MESH_SUFFIXES, PACKAGE_PATH_ENV,
                                  packages_from_environment, parse_urdf, prepared_urdf)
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

#: Radius of the contact spheres that ``collision: sole_points`` puts on the sole corners (m).
SOLE_POINT_RADIUS = 0.005

BASE_POSITION_TOLERANCE_M = 1e-3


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


def installed_package_folder(name: str) -> Path | None:
    """The folder of a package that a pip wheel installs as ``cmeel.prefix/share/NAME``
    with a ``package.xml`` (cmeel wheels, e.g. ``example-robot-data``), on ``sys.path``."""
    for entry in sys.path:
        folder = Path(entry or ".") / "cmeel.prefix" / "share" / name
        if (folder / "package.xml").is_file():
            return folder.resolve()
    return None


def _urdf_path(value: str, yaml_path: Path, package_paths: dict, file) -> Path:
    """The YAML's ``urdf``: a file relative to the YAML, or ``package://NAME/path``
    (NAME mapped, or installed: `installed_package_folder`, then added to ``package_paths``)."""
    if value.startswith("package://"):
        name, _, rest = value[len("package://"):].partition("/")
        if name not in package_paths:
            folder = installed_package_folder(name)
            if folder is None:
                raise ConfigError(f"urdf: package '{name}' of {value} is neither mapped (the "
                                  f"YAML's packages, --package {name}=<folder>) nor installed by "
                                  f"a pip wheel (example-robot-data: pip install "
                                  f"hid-drake[published-robots])", file)
            package_paths[name] = str(folder)
        urdf = (Path(package_paths[name]) / rest).resolve()
    else:
        urdf = (yaml_path.parent / value).resolve()
    if not urdf.is_file():
        raise ConfigError(f"urdf: file '{value}' not found (looked for {urdf})", file)
    return urdf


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
    config = load_yaml_config(path, RobotConfig, "robot description", removed=REMOVED_KEYS)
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
    task_parameters = check_task_parameters(config.task_parameters, file)

    package_paths = {MODELS_PACKAGE_NAME: str(models_dir())}
    for source, mapping in (("packages", config.packages),
                            (PACKAGE_PATH_ENV, packages_from_environment()),
                            ("--package", packages or {})):
        for name, folder in mapping.items():
            if not str(name):
                raise ConfigError(f"{source}: an empty package name cannot be mapped (Drake's "
                                  f"package map needs a name; package:///NAME/... is read as "
                                  f"package://NAME/...)", file)
            folder_path = (path.parent / Path(folder).expanduser()).resolve()
            if not folder_path.is_dir():
                raise ConfigError(f"{source}: package '{name}' maps to '{folder}', which is "
                                  f"not a folder (looked for {folder_path})", file)
            package_paths[str(name)] = str(folder_path)
    urdf = _urdf_path(config.urdf, path, package_paths, file)

    pose = config.standing_pose
    joint_positions = {}
    for joint, value in pose.joint_positions.items():
        if not math.isfinite(value):
            raise ConfigError(f"standing_pose.joint_positions.{joint}: not a finite number", file)
        joint_positions[str(joint)] = float(value)
    base_rpy = vector(pose.base_rpy, 3, "standing_pose.base_rpy", file)
    base_position_override = None
    if pose.base_position is not None:
        base_position_override = vector(pose.base_position, 3, "standing_pose.base_position", file)

    # Parse the URDF with its usable collision primitives (the soles are computed from them).
    inspected = prepared_urdf(urdf, package_paths, "urdf", file=file)
    simulated = prepared_urdf(urdf, package_paths, config.collision, file=file)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    try:
        mi = parse_urdf(plant, inspected, package_paths)
    except ValueError as e:
        raise ConfigError(f"Drake could not parse the URDF: {e}", file) from None
    if not plant.HasBodyNamed(config.floating_base_body, mi):
        raise ConfigError(f"floating_base_body: '{config.floating_base_body}' is not a link of "
                          f"{urdf.name}{closest(config.floating_base_body, body_names(plant, mi))}",
                          file)
    draft = RobotDescription(
        name=config.name, urdf=str(urdf), floating_base_body=config.floating_base_body,
        contacts=(), standing_base_position=np.zeros(3), standing_base_rpy=base_rpy,
        standing_joint_positions=joint_positions, yaml_path=file,
        package_paths=package_paths, collision=config.collision,
        unshown_visual_meshes=tuple(m for m in simulated.visual_meshes
                                    if Path(m).suffix.lower() not in MESHCAT_MESH_SUFFIXES),
        dropped_collision_meshes=tuple(simulated.dropped_collision_meshes),
        urdf_notes=tuple(simulated.notes), task_parameters=task_parameters)

    contacts = tuple(contact_spec(plant, scene_graph, mi, c, i, file, inspected.dropped_collision_meshes)
                     for i, c in enumerate(config.contacts))
    names = [c.name for c in contacts]
    if len(set(names)) != len(names):
        raise ConfigError(f"contacts: duplicate contact names in {names}", file)
    frames = [c.frame for c in contacts]
    if len(set(frames)) != len(frames):
        raise ConfigError(f"contacts: two contacts use the same frame in {frames}", file)
    actuators = _actuator_specs(plant, mi, config.actuators, inspected.efforts, file)

    description = dataclasses.replace(draft, contacts=contacts, added_actuators=actuators)
    finished = MultibodyPlant(0.0)
    mi = add_robot(finished, description)
    finished.Finalize()
    check_joint_positions(finished, mi, description, file)
    base_position = standing_base_position(finished, mi, description, file)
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
    return dataclasses.replace(description, standing_base_position=base_position,
                               standing_heading_deg=standing_heading_deg(finished, mi, description))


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


# -------------------------------------------------------------- plant building

def scaled_mass_urdf(urdf_path: str, mass_scale: float) -> str:
    """The URDF text with every link mass and inertia multiplied by ``mass_scale``.

    Used to give a controller a wrong model of the robot (the paper's model
    errors: hoses, electronics and friction missing from the CAD model).
    """
    if not (np.isfinite(mass_scale) and mass_scale > 0):
        raise ValueError(f"mass_scale must be a positive number, got {mass_scale}")
    return prepared_urdf(Path(urdf_path), None, "all", mass_scale).text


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
    prepared = prepared_urdf(Path(description.urdf), description.package_paths,
                             description.collision, mass_scale)
    mi = parse_urdf(plant, prepared, description.package_paths,
                    rename=model_instance_name is not None, model_error=model_error)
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


#: Drake warns, when a context is made, that a rigid half space takes no part in
#: deformable contact. No deformable body is ever added here, so `add_ground`
#: (which registers the half space) installs this filter on the "drake" logger.
HALF_SPACE_WARNING = "half spaces are not currently supported for deformable contact"


def _drop_half_space_warning() -> None:
    drop_drake_message(HALF_SPACE_WARNING)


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
