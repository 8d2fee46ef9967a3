"""The scenario of a run: one typed, YAML-loadable description, in small sections.

A `Scenario` says everything that `hid_drake.diagrams.station` and
`hid_drake.diagrams.simulation` build, in sections composed in it: ``robot``,
``plant`` (Drake's `MultibodyPlantConfig`), ``environment`` (scene, friction),
``actuation``, ``sensors``, ``estimator``, ``controller``, ``references`` (CoM offset,
trajectory, stepping plan), ``disturbances`` (pushes), ``model_error``, ``hardware``
and ``experiment`` (duration, logging, Meshcat, Drake's `SimulatorConfig` and
`VisualizationConfig`). A field is reached by its dotted path, e.g.
``experiment.duration``, ``plant.time_step``, ``disturbances.pushes.0.force``.

Where there is a choice, the section holds one of its variants (a tagged union, in
YAML a ``!Tag``; an untagged mapping is the first, default variant):

- ``actuation``: `HydraulicActuation` (default: servo valves and cylinders,
  `HydraulicActuator`, driven by the Eq. 15 torque loop, `JointTorqueController`)
  or `IdealActuation` (the controller's torques go straight into the plant);
  YAML ``actuation: !IdealActuation {}``.
- ``estimator``: `LegKinematicsEstimator` (default), `PaperEstimator` (Sect. III-C),
  both a `StateEstimatorConfig`, or `GroundTruthEstimator` (the controller reads
  the station's ``true_state``: for studies and for the tests of the controller alone).
- ``sensors``: `RealisticSensors` (default: a `RobotSensorsConfig`, noise, bias and
  quantisation as configured) or `IdealSensors` (no noise, bias or resolution and
  the true joint velocity; only the sample period and the IMU's mounting).

Each variant has a ``kind`` (its short name, e.g. "ideal"; `ACTUATIONS`, `ESTIMATORS`,
`SENSOR_KINDS` map the names to the classes), which the command line and
`hid_drake.diagrams.overrides.set_field` accept for the field (``actuation=ideal``).

`load_scenario` reads YAML with ``yaml_load_typed`` on top of a defaults scenario (as
``LoadScenario`` of the manipulation course), checked first by `hid_drake.yaml_config`
(every error one line with file:line and the closest key; the keys of older files,
`REMOVED_SCENARIO_KEYS`, name their new key). `hid_drake.diagrams.overrides.set_field`
changes one dotted field from text: the one way the command line (``--set``, and every
flag that changes the scenario) and the sweeps override a scenario.
"""

# No "from __future__ import annotations": yaml_load_typed reads the dataclass
# field types, which must then be real types.
import copy
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Optional

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from hid_drake.diagrams.choices import (ACTUATIONS, CHOICES, ESTIMATORS, IDEAL_LOOP,
                                        SENSOR_KINDS, Actuation, Estimator,
                                        GroundTruthEstimator, HydraulicActuation,
                                        IdealActuation, IdealSensors, LegKinematicsEstimator,
                                        PaperEstimator, RealisticSensors, Sensors)
from hid_drake.diagrams.hardware import HardwareStationConfig
from hid_drake.diagrams.scenes import SCENES
from hid_drake.model_error import ModelErrorConfig
from hid_drake.systems.sensors import RobotSensorsConfig
from hid_drake.systems.state_estimator import StateEstimatorConfig
from hid_drake.systems.step_sequencer import Step, StepTiming

__all__ = [
    "CONTROLLER_HIERARCHIES",
    "ACTUATIONS",
    "ESTIMATORS",
    "SENSOR_KINDS",
    "CONTROLLER_CONTACT_STATES",
    "CHOICES",
    "IDEAL_LOOP",
    "HydraulicActuation",
    "IdealActuation",
    "RealisticSensors",
    "IdealSensors",
    "LegKinematicsEstimator",
    "PaperEstimator",
    "GroundTruthEstimator",
    "PushScenario",
    "ComTrajectoryScenario",
    "Step",
    "StepTiming",
    "SteppingScenario",
    "RobotScenario",
    "EnvironmentScenario",
    "ControllerScenario",
    "ReferencesScenario",
    "DisturbancesScenario",
    "HardwareScenario",
    "ExperimentScenario",
    "Scenario",
    "load_scenario",
    "scenario_file",
    "MOVED_SCENARIO_KEYS",
    "REMOVED_SCENARIO_KEYS",
]

CONTROLLER_HIERARCHIES = {"hid": "table2_balance", "baseline": "baseline_righetti2012"}
CONTROLLER_CONTACT_STATES = ("planned", "estimated")


#: The flat keys of older scenario files, with the section key that holds them now.
MOVED_SCENARIO_KEYS = {
    "robot": "robot.name", "packages": "robot.packages", "crouch": "robot.crouch",
    "plant_config": "plant", "scene": "environment.scene", "friction": "environment.friction",
    "controller": "controller.name", "hierarchy": "controller.hierarchy",
    "formulation": "controller.formulation", "control_period": "controller.period",
    "controller_contact_state": "controller.contact_state",
    "com_offset": "references.com_offset", "com_trajectory": "references.com_trajectory",
    "stepping": "references.stepping", "pushes": "disturbances.pushes",
    "hardware": "hardware.enabled", "hardware_station": "hardware.station",
    "duration": "experiment.duration", "log_period": "experiment.log_period",
    "meshcat": "experiment.meshcat", "simulator_config": "experiment.simulator",
    "visualization": "experiment.visualization",
}

#: Keys of older scenario files, with where their value went.
REMOVED_SCENARIO_KEYS = {
    **{old: f"now {new}" for old, new in MOVED_SCENARIO_KEYS.items()},
    "time_step": "the plant's time step is now plant.time_step",
    "actuator_config": "the hydraulics' parameters are now those of actuation: "
                       "!HydraulicActuation {hydraulics: ..., substeps: ...}",
    "sensor_config": "the sensors' parameters are now those of sensors: "
                     "!RealisticSensors {seed: ..., imu: ...}",
    "estimator_config": "the estimator's parameters are now those of estimator: "
                        "!LegKinematicsEstimator {...} (or !PaperEstimator {...})",
    "model_mass_scale": "the controller model's mass scale is now model_error.mass_scale",
}


def default_plant_config() -> MultibodyPlantConfig:
    """A 1 ms discrete plant with SAP contact and sampled output ports (Drake's default):
    the hydraulic coupling needs the plant to step before the actuator's update
    (`hid_drake.systems.hydraulic_actuator`).

    SAP rather than TAMSI: measured on the balance run (100 N forward and lateral
    pushes), TAMSI's step is 0.13 ms cheaper and the CoM, recovery, slip and tilt
    metrics agree to three digits, but its regularised friction moves the measured
    CoPs: the prediction error grows from under 20 mm to 27.7 mm."""
    return MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap")


@dataclass
class PushScenario:
    """A horizontal push on a body ("": the robot's floating-base body): direction 0 =
    the robot's forward in its standing pose (its sole frames' x axes,
    `RobotDescription.standing_heading_deg`), 90 = its left."""
    start_time: float = 1.0
    duration: float = 0.1
    force: float = 100.0
    direction_deg: float = 0.0
    body: str = ""
    height: float = 0.0


@dataclass
class ComTrajectoryScenario:
    """A sinusoidal CoM reference about the initial CoM (Sect. IV-C; see
    `hid_drake.systems.com_trajectory.SinusoidalComTrajectory`): per-axis
    amplitude (m; x forward, y left, z up) and frequency (Hz), faded in over
    ramp_duration from start_time so that it starts at rest."""
    amplitude: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.03])
    frequency_hz: float = 0.3
    start_time: float = 0.5
    ramp_duration: float = 1.0

    def validate(self) -> None:
        if len(self.amplitude) != 3 or not all(np.isfinite(a) and a >= 0 for a in self.amplitude):
            raise ValueError(f"scenario.references.com_trajectory.amplitude needs 3 numbers >= 0 (m), "
                             f"got {self.amplitude}")
        if not (np.isfinite(self.frequency_hz) and self.frequency_hz > 0):
            raise ValueError(f"scenario.references.com_trajectory.frequency_hz must be > 0, "
                             f"got {self.frequency_hz}")
        for name in ("start_time", "ramp_duration"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"scenario.references.com_trajectory.{name} must be >= 0, got {value}")


@dataclass
class SteppingScenario:
    """A timed stepping plan: the steps (`Step`: foot, dx, dy) and their timing
    (`StepTiming`: phase durations per step, swing height, load ramps), as
    `hid_drake.systems.step_sequencer.StepSequencer` follows them."""
    steps: list[Step] = field(default_factory=lambda: [Step("right_foot", 0.1, 0.0),
                                                      Step("left_foot", 0.2, 0.0)])
    timing: StepTiming = field(default_factory=StepTiming)

    def end_time(self) -> float:
        """When the last step has settled (s)."""
        return self.timing.start_time + len(self.steps) * self.timing.step_duration

    def validate(self) -> None:
        try:
            self.timing.validate()
        except ValueError as e:
            raise ValueError(f"scenario.references.stepping.timing: {e}") from None
        if not self.steps:
            raise ValueError("scenario.references.stepping.steps is empty")
        for i, step in enumerate(self.steps):
            if not (np.isfinite(step.dx) and np.isfinite(step.dy)):
                raise ValueError(f"scenario.references.stepping.steps[{i}]: dx and dy must be finite")


class _Section:
    """Equality and pickling for the scenario and its sections: field by field, Drake's
    configs (no ``__eq__`` of their own; pydrake's bound classes do not pickle) by their
    fields, pickled as YAML (``yaml_dump_typed``; doubles round-trip exactly)."""

    #: The fields holding Drake's configs, with their types.
    _DRAKE_CONFIGS: ClassVar[dict] = {}

    def __eq__(self, other) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    def __getstate__(self) -> dict:
        """For pickle (process pools, Dask, Ray): the fields, Drake's configs as YAML."""
        state = dict(self.__dict__)
        for name in self._DRAKE_CONFIGS:
            state[name] = yaml_dump_typed(state[name])
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        for name, schema in self._DRAKE_CONFIGS.items():
            state[name] = yaml_load_typed(schema=schema, data=state[name])
        self.__dict__.update(state)


@dataclass
class RobotScenario:
    """The robot. name: a shipped robot's name or a robot YAML path (hid_drake/robots.py);
    packages: package name -> folder, for its URDF's package:// URIs; crouch: the robot
    starts (and the posture task holds it) with its CoM this much (m) below the standing
    pose's, soles in place (by inverse kinematics; the tracking experiment needs the room
    to rise)."""
    name: str = "sarcos_lower_body"
    packages: dict[str, str] = field(default_factory=dict)
    crouch: float = 0.0


@dataclass
class EnvironmentScenario:
    """What the robot stands on.

    scene: "" or "flat" = the ground, "block", "rolling_platform", "balance_board_lateral",
        "balance_board_sagittal" (`hid_drake.diagrams.scenes`); a moving scene's state is
        the station's ``true_scene_state`` output (ground truth).
    friction: the ground's Coulomb friction coefficient (static = dynamic), default 0.8
        (dry rubber or a steel sole on concrete: ~0.6-0.9). Drake combines it with the
        sole spheres' 1.0 as 2 μ_g μ_s / (μ_g + μ_s): 0.89 at the default. The controller
        assumes μ = 0.5 (the hierarchy's friction_cone), below it, so that planned forces
        leave a margin; a ground whose combined μ is below the controller's lets a sole
        slip (the summary's ``sole_slip_1cm`` check).
    """
    scene: str = ""
    friction: float = 0.8


@dataclass
class ControllerScenario:
    """The HID controller.

    name: "hid" (Table II hierarchy) or "baseline" (one weighted QP, Righetti & Schaal 2012).
    hierarchy: a preset name or YAML path; empty = the controller's default (`hierarchy_name`).
    formulation: "decomposed" (Eq. 14) or "full".
    period: s, of the controller, the estimator and the Eq. 15 torque loop.
    contact_state: the contacts the controller enforces: "planned" (default: every
        contact, the plan of the balance experiment; a foot that unloads keeps its
        unilateral force and CoP constraints) or "estimated" (the estimator's F/T
        contact_state: a foot whose normal force drops below the estimator's
        ``contact_force_off`` is released, only damped; a lateral 100 N push unloads one
        foot that far, which then slips ~2 cm). The estimator always uses its own contact
        state for its leg kinematics.
    """
    name: str = "hid"
    hierarchy: str = ""
    formulation: str = "decomposed"
    period: float = 1e-3
    contact_state: str = "planned"

    @property
    def hierarchy_name(self) -> str:
        return self.hierarchy or CONTROLLER_HIERARCHIES[self.name]


@dataclass
class ReferencesScenario:
    """What the controller is asked to follow.

    com_offset: m, the constant CoM reference's offset from the initial CoM.
    com_trajectory: a moving CoM reference (`ComTrajectoryScenario`, the tracking
        experiment); None = constant at the initial CoM + com_offset.
    stepping: a stepping plan (`SteppingScenario`: the stepping experiment, Table I); the
        controller's contact_state, swing-foot references, normal force limits and CoM
        reference come from its `StepSequencer`. None = both feet stay.
    """
    com_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    com_trajectory: Optional[ComTrajectoryScenario] = None
    stepping: Optional[SteppingScenario] = None


@dataclass
class DisturbancesScenario:
    """What pushes the robot: ``pushes`` (`PushScenario`, one after another or together)."""
    pushes: list[PushScenario] = field(default_factory=list)


@dataclass(eq=False)
class HardwareScenario(_Section):
    """The robot over LCM. enabled: the station is the robot over LCM instead of the
    simulated one (``make_station`` of ``hid_drake.diagrams.station``; ``hid-drake
    hardware``); station: `HardwareStationConfig` of the LCM link (buses, channels, safety
    supervisor; also used by ``hid-drake lcm-loopback``)."""
    _DRAKE_CONFIGS: ClassVar[dict] = {"station": HardwareStationConfig}   # (its DrakeLcmParams)
    enabled: bool = False
    station: HardwareStationConfig = field(default_factory=HardwareStationConfig)


@dataclass(eq=False)
class ExperimentScenario(_Section):
    """How the run is made and recorded.

    duration: s, simulated time.
    log_period: s, of the signal loggers (the diagnostics: every control tick).
    meshcat: show the run in Meshcat (the CLI's ``--meshcat`` / ``--no-meshcat``).
    simulator: Drake's `SimulatorConfig` (``ApplySimulatorConfig``).
    visualization: Drake's `VisualizationConfig`, applied when a Meshcat is given; its
        publish_period also paces the CoM/CoP markers.
    """
    _DRAKE_CONFIGS: ClassVar[dict] = {"simulator": SimulatorConfig,
                                      "visualization": VisualizationConfig}
    duration: float = 4.0
    log_period: float = 2e-3
    meshcat: bool = True
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)


@dataclass(eq=False)
class Scenario(_Section):
    """Everything that defines one run (YAML-loadable), in sections:

    robot: `RobotScenario` (which robot, its packages, its starting crouch).
    plant: Drake's `MultibodyPlantConfig` of the simulated robot (``AddMultibodyPlant``;
        ``plant.time_step``).
    environment: `EnvironmentScenario` (the scene, the ground's friction).
    actuation, estimator, sensors: one variant each (module docstring; defaults
        `HydraulicActuation`, `LegKinematicsEstimator`, `RealisticSensors`, each with its
        parameters; `IDEAL_LOOP` is the ideal-torque, true-state loop).
    controller: `ControllerScenario` (the control law, its hierarchy and period).
    references: `ReferencesScenario` (the CoM offset, trajectory or stepping plan).
    disturbances: `DisturbancesScenario` (the pushes).
    model_error: `ModelErrorConfig` (default: none): wrong masses (its ``mass_scale``, the
        one mass scale of the controller's model), inertias and CoMs in the controller's
        model, unmodelled joint friction in the simulated robot (`hid_drake.model_error`).
    hardware: `HardwareScenario` (the robot over LCM and the link's settings).
    experiment: `ExperimentScenario` (duration, logging, Meshcat, Drake's simulator and
        visualization configs).
    """
    _DRAKE_CONFIGS: ClassVar[dict] = {"plant": MultibodyPlantConfig}
    robot: RobotScenario = field(default_factory=RobotScenario)
    plant: MultibodyPlantConfig = field(default_factory=default_plant_config)
    environment: EnvironmentScenario = field(default_factory=EnvironmentScenario)
    actuation: Actuation = field(default_factory=HydraulicActuation)
    estimator: Estimator = field(default_factory=LegKinematicsEstimator)
    sensors: Sensors = field(default_factory=RealisticSensors)
    controller: ControllerScenario = field(default_factory=ControllerScenario)
    references: ReferencesScenario = field(default_factory=ReferencesScenario)
    disturbances: DisturbancesScenario = field(default_factory=DisturbancesScenario)
    model_error: ModelErrorConfig = field(default_factory=ModelErrorConfig)
    hardware: HardwareScenario = field(default_factory=HardwareScenario)
    experiment: ExperimentScenario = field(default_factory=ExperimentScenario)

    def __post_init__(self) -> None:
        # Each scenario owns its variants (``**IDEAL_LOOP`` passes the same instances).
        for name in CHOICES:
            setattr(self, name, copy.deepcopy(getattr(self, name)))

    def validate(self) -> None:
        controller, references, experiment = self.controller, self.references, self.experiment
        if controller.name not in CONTROLLER_HIERARCHIES:
            raise ValueError(f"scenario.controller.name must be one of "
                             f"{sorted(CONTROLLER_HIERARCHIES)}, got {controller.name!r}")
        for name, variants in CHOICES.items():
            if not isinstance(getattr(self, name), tuple(variants.values())):
                raise ValueError(f"scenario.{name} must be one of "
                                 f"{', '.join(c.__name__ for c in variants.values())}, "
                                 f"got {getattr(self, name)!r}")
        if controller.contact_state not in CONTROLLER_CONTACT_STATES:
            raise ValueError(f"scenario.controller.contact_state must be one of "
                             f"{', '.join(CONTROLLER_CONTACT_STATES)}, got {controller.contact_state!r}")
        for path, value in (("controller.period", controller.period),
                            ("experiment.duration", experiment.duration),
                            ("experiment.log_period", experiment.log_period)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"scenario.{path} must be a positive number, got {value}")
        step = self.plant.time_step
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"scenario.plant.time_step must be > 0 (a discrete plant: the "
                             f"sensors sample it and the actuator steps with it), got {step}")
        if len(references.com_offset) != 3:
            raise ValueError("scenario.references.com_offset needs 3 values")
        if references.com_trajectory is not None:
            references.com_trajectory.validate()
        if references.stepping is not None:
            references.stepping.validate()
            if references.com_trajectory is not None:
                raise ValueError("scenario.references.stepping and scenario.references.com_trajectory "
                                 "both set: the CoM reference comes from one of them")
            if controller.contact_state != "planned":
                raise ValueError("scenario.references.stepping needs controller.contact_state "
                                 "'planned' (the plan says which foot is in contact)")
        if not (np.isfinite(self.robot.crouch) and self.robot.crouch >= 0):
            raise ValueError(f"scenario.robot.crouch must be a number >= 0 (m), got {self.robot.crouch}")
        scene, friction = self.environment.scene, self.environment.friction
        if scene not in ("",) + SCENES:
            raise ValueError(f"scenario.environment.scene must be one of {list(SCENES)}, got {scene!r}")
        if not (np.isfinite(friction) and friction > 0):
            raise ValueError(f"scenario.environment.friction must be a positive number, got {friction}")
        for i, p in enumerate(self.disturbances.pushes):
            where = f"scenario.disturbances.pushes[{i}]"
            for name in ("start_time", "duration", "force", "direction_deg", "height"):
                if not np.isfinite(getattr(p, name)):
                    raise ValueError(f"{where}.{name} must be a finite number, got {getattr(p, name)}")
            if p.force < 0:
                raise ValueError(f"{where}.force must be >= 0 (N; direction_deg sets the "
                                 f"direction), got {p.force}")
            if p.start_time < 0 or p.duration <= 0:
                raise ValueError(f"{where}: start_time must be >= 0 and duration > 0, "
                                 f"got {p.start_time} and {p.duration}")
            if p.start_time >= experiment.duration:
                raise ValueError(f"{where}.start_time ({p.start_time} s): the push starts after "
                                 f"the run ends (duration {experiment.duration} s)")
        for name, section in (("sensors", self.sensors), ("actuation", self.actuation),
                              ("hardware.station", self.hardware.station),
                              ("model_error", self.model_error)):
            try:
                section.validate()
            except ValueError as e:
                raise ValueError(f"scenario.{name}: {e}") from None
        if isinstance(self.estimator, StateEstimatorConfig):
            expected = {v: k for k, v in ESTIMATORS.items()}[type(self.estimator)]
            if self.estimator.kind != expected:
                raise ValueError(f"scenario.estimator.kind: {type(self.estimator).__name__} is kind "
                                 f"{expected!r}, got {self.estimator.kind!r} (the tag says the kind)")
            try:
                self.effective_estimator_config().validate()
            except ValueError as e:
                raise ValueError(f"scenario.estimator: {e}") from None
        if controller.contact_state == "estimated" and self.estimator.kind == "ground_truth":
            raise ValueError("scenario.controller.contact_state 'estimated' needs an estimator "
                             "(estimator is ground_truth)")

    def effective_sensor_config(self) -> RobotSensorsConfig:
        """The sensors the station simulates (``sensors.robot_sensors_config()``)."""
        return self.sensors.robot_sensors_config()

    def effective_estimator_config(self) -> StateEstimatorConfig:
        """The `StateEstimatorConfig` of ``estimator`` (its defaults, kind leg_kinematics,
        for ground_truth, where it is unused) with the joint-velocity lag of the sensors."""
        lag = self.effective_sensor_config().joint_encoders.velocity_lag_time_constant()
        estimator = self.estimator if isinstance(self.estimator, StateEstimatorConfig) else \
            StateEstimatorConfig()
        values = {f.name: getattr(estimator, f.name) for f in dataclasses.fields(StateEstimatorConfig)}
        return StateEstimatorConfig(**{**values, "joint_velocity_filter_time_constant": lag})


def _same(a, b) -> bool:
    """Equality that also compares Drake's serializable configs (``__fields__``) by value."""
    if isinstance(a, _Section):
        return a == b
    fields = getattr(type(a), "__fields__", None)
    if fields is not None and not dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def load_scenario(filename=None, *, data: str | None = None,
                  defaults: Optional[Scenario] = None) -> Scenario:
    """A `Scenario` from a YAML file ``filename`` (or the YAML text ``data``), as
    ``LoadScenario`` of the manipulation course: the keys given replace those of
    ``defaults`` (default: `Scenario()`; not changed), keys left out keep their values,
    also inside nested configs; a variant's tag (``actuation: !IdealActuation {}``)
    chooses a new variant, an untagged mapping changes the current one's fields.

    Unknown keys are errors; every problem is a ValueError (`ConfigError`) naming
    the file (and line and key where there is one; `hid_drake.yaml_config`).
    """
    from hid_drake.yaml_config import ConfigError, load_yaml_config
    if (filename is None) == (data is None):
        raise ValueError("load_scenario: give exactly one of filename or data")
    scenario = load_yaml_config(filename, Scenario, "scenario", removed=REMOVED_SCENARIO_KEYS,
                                data=data, defaults=defaults)
    scenario.__post_init__()
    try:
        scenario.validate()
    except ValueError as e:
        raise ConfigError(str(e), filename) from None
    return scenario


def scenario_file(name: str) -> Path:
    """A scenario shipped in ``hid_drake/diagrams`` (e.g. "balance_push")."""
    from hid_drake.resources import diagrams_dir
    return diagrams_dir() / f"{name}.yaml"
