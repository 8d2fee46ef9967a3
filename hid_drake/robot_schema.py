"""The robot YAML's schema (the dataclasses `load_yaml_config` checks a robot YAML
against) and what loading one gives (`RobotDescription`). The keys are explained
in `hid_drake.robots`."""

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.math import RigidTransform

from hid_drake.hierarchy import PRESETS, Hierarchy, LevelSpec, TaskEntry
from hid_drake.tasks import TASK_TYPES
from hid_drake.yaml_config import ConfigError, closest

__all__ = ["PoseConfig", "ContactConfig", "ActuatorsConfig", "StandingPoseConfig", "RobotConfig",
           "COLLISION_MODES", "REMOVED_KEYS", "ContactSpec", "ActuatorSpec", "RobotDescription",
           "check_task_parameters"]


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
    #: preset hierarchy name -> task type (a hierarchy YAML's tag, e.g. posture) ->
    #: {parameter: number}: this robot's values of those task parameters when it runs
    #: that preset (a gain: the same for every axis or joint)
    task_parameters: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)


REMOVED_KEYS = {
    "joint_groups": "joint groups were removed from the schema: nothing used them",
}
COLLISION_MODES = ("urdf", "sole_points")


def check_task_parameters(task_parameters: dict, file) -> dict:
    """The YAML's ``task_parameters``, checked: each key a preset hierarchy
    (`hid_drake.hierarchy.PRESETS`), under it each key a task type of
    `hid_drake.tasks.TASK_TYPES`, each parameter one of that task's fields (not
    ``weight`` or ``name``: those belong to a hierarchy's entry), each value a finite
    number (the YAML schema) accepted by the task class (its defaults with these values).
    A `ConfigError` naming ``task_parameters.PRESET.TYPE.PARAMETER`` otherwise.
    Returns {preset: {type: {parameter: value}}}."""
    checked = {}
    for preset, tasks in task_parameters.items():
        if preset not in PRESETS:
            raise ConfigError(f"task_parameters.{preset}: not a preset hierarchy"
                              f"{closest(preset, PRESETS)}", file)
        checked[preset] = {}
        for task_type, parameters in tasks.items():
            where = f"task_parameters.{preset}.{task_type}"
            if task_type not in TASK_TYPES:
                raise ConfigError(f"{where}: not a task type{closest(task_type, TASK_TYPES)}", file)
            cls = TASK_TYPES[task_type]
            fields = [f.name for f in dataclasses.fields(cls)]
            for name, value in parameters.items():
                if name not in fields:
                    raise ConfigError(f"{where}.{name}: not a parameter of {task_type}"
                                      f"{closest(name, fields)}", file)
                if not math.isfinite(value):
                    raise ConfigError(f"{where}.{name}: expected a finite number, got {value!r}",
                                      file)
            try:
                cls(**parameters)
            except (TypeError, ValueError) as e:
                named = [n for n in parameters if n in str(e)]
                raise ConfigError(f"{where}{'.' + named[0] if named else ''}: {e}", file) from None
            checked[preset][task_type] = dict(parameters)
    return checked


# ---------------------------------------------------------------- descriptions

@dataclass(frozen=True)
class ContactSpec:
    """One contact of the robot with the environment.

    ``frame`` is the name of a frame of the robot model (the sole frame: origin
    at the sole centre on the sole plane, z along the sole normal pointing
    up, x forward); ``support_polygon`` is (k, 2), the corners in that frame's x-y
    plane, counter-clockwise. When ``body`` is set, `add_robot` adds ``frame``
    as a ``FixedOffsetFrame`` at ``pose_in_body`` (X_BF) on that body.
    ``derived`` says where the loader took the sole frame and polygon from
    (the YAML, the URDF's frame, or which collision primitives), for
    ``hid-drake robot-check``.
    """

    name: str
    frame: str
    support_polygon: np.ndarray
    body: str = ""
    pose_in_body: Optional[RigidTransform] = field(default=None, compare=False)
    derived: str = field(default="", compare=False)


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
    #: collision meshes of the URDF that are not simulated (Drake cannot use them for point
    #: contact), "link: file"; with ``collision: sole_points`` every collision element is dropped
    dropped_collision_meshes: tuple[str, ...] = field(default=(), compare=False)
    #: what the loader changed in the URDF text so that Drake parses it (one line each)
    urdf_notes: tuple[str, ...] = field(default=(), compare=False)
    #: the robot's forward in its standing pose: the heading (deg, from world +x towards +y)
    #: of the mean of its sole frames' x axes; push direction 0 points along it
    standing_heading_deg: float = 0.0
    #: the YAML's ``task_parameters`` (checked): {preset: {task type: {parameter: value}}}
    task_parameters: dict = field(default_factory=dict)

    def robot_hierarchy(self, hierarchy: Hierarchy) -> Hierarchy:
        """``hierarchy`` with this robot's ``task_parameters`` for it (by its name, a
        preset's): every task of a type named there has those parameters set, the others
        keep the hierarchy's values; the hierarchy itself when the robot sets none."""
        tasks = self.task_parameters.get(hierarchy.name)
        if not tasks:
            return hierarchy
        by_class = {TASK_TYPES[t]: parameters for t, parameters in tasks.items()}

        def tuned(entry: TaskEntry) -> TaskEntry:
            parameters = by_class.get(type(entry.task))
            if parameters is None:
                return entry
            return TaskEntry(dataclasses.replace(entry.task, **parameters), entry.weight, entry.name)

        return Hierarchy(hierarchy.name, [LevelSpec(level.name, [tuned(e) for e in level.tasks])
                                          for level in hierarchy.levels])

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

