"""The choices of a scenario (`hid_drake.diagrams.scenario`): one dataclass per variant.

Each choice is a tagged union (in YAML a ``!Tag``; an untagged mapping is the first,
default variant), each variant with its own parameters and a ``kind`` (its short name,
e.g. "ideal"), which the command line and `hid_drake.diagrams.overrides.set_field`
accept for the field (``actuation=ideal``): `ACTUATIONS`, `SENSOR_KINDS` and
`ESTIMATORS` map the names to the classes, `CHOICES` the scenario's fields to them.
"""

# No "from __future__ import annotations": yaml_load_typed reads the dataclass
# field types, which must then be real types.
import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar, Union

from hid_drake.systems.sensors import RobotSensorsConfig
from hid_drake.systems.state_estimator import StateEstimatorConfig

__all__ = [
    "HydraulicActuation",
    "IdealActuation",
    "RealisticSensors",
    "IdealSensors",
    "LegKinematicsEstimator",
    "PaperEstimator",
    "GroundTruthEstimator",
    "Actuation",
    "Sensors",
    "Estimator",
    "ACTUATIONS",
    "SENSOR_KINDS",
    "ESTIMATORS",
    "CHOICES",
    "IDEAL_LOOP",
]


@dataclass
class HydraulicActuation:
    """Servo valves and cylinders (`HydraulicActuator`) behind the Eq. 15 torque loop
    (`JointTorqueController`).

    hydraulics: a hydraulics YAML (schema: `hid_drake.systems.hydraulic_actuator.
        HydraulicsConfig`) or a shipped robot's name; empty = the robot's own,
        ``<robot YAML name>_hydraulics.yaml`` beside its YAML (shipped:
        ``models/sarcos_lower_body_hydraulics.yaml``, ``models/humanoid25_hydraulics.yaml``).
    substeps: pressure sub-steps per plant step (`HydraulicActuator`).
    anti_windup: the Eq. 15 loop's integral clamping (`JointTorqueController`).
    start_with_standing_torques: the chamber pressures at t = 0 already hold the
        controller's first torque command (`HydraulicActuator.set_joint_torque`);
        false = the zero-force equilibrium (the robot then sags ~2 mm at the start).
    """
    kind: ClassVar[str] = "hydraulic"
    hydraulics: str = ""
    substeps: int = 4
    anti_windup: bool = True
    start_with_standing_torques: bool = True

    def validate(self) -> None:
        if isinstance(self.substeps, bool) or int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"actuation.substeps must be a positive integer, got {self.substeps!r}")


@dataclass
class IdealActuation:
    """The controller's torques go straight into the plant (no actuator dynamics)."""
    kind: ClassVar[str] = "ideal"

    def validate(self) -> None:
        pass


@dataclass
class RealisticSensors(RobotSensorsConfig):
    """The robot's sensors with noise, bias and quantisation: a `RobotSensorsConfig`
    (its fields, realistic defaults)."""
    kind: ClassVar[str] = "realistic"

    def robot_sensors_config(self) -> RobotSensorsConfig:
        """The sensors the station simulates (this config itself)."""
        return self


@dataclass
class IdealSensors:
    """Exact readings: no noise, bias or quantisation, the true joint velocity
    (`RobotSensorsConfig.ideal`), sampled every ``sample_period`` s, the IMU in
    ``imu_body`` (empty = the floating base) at ``imu_position_in_body`` (m) and
    ``imu_rpy_in_body`` (rad)."""
    kind: ClassVar[str] = "ideal"
    sample_period: float = 1e-3
    imu_body: str = ""
    imu_position_in_body: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    imu_rpy_in_body: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def robot_sensors_config(self) -> RobotSensorsConfig:
        """The ideal `RobotSensorsConfig` with this sample period and IMU mounting."""
        config = RobotSensorsConfig.ideal(sample_period=self.sample_period)
        config.imu = dataclasses.replace(config.imu, body=self.imu_body,
                                         position_in_body=list(self.imu_position_in_body),
                                         rpy_in_body=list(self.imu_rpy_in_body))
        return config

    def validate(self) -> None:
        config = self.robot_sensors_config()
        config.validate()
        config.imu.pose_in_body()   # (checks the mounting vectors)


@dataclass
class LegKinematicsEstimator(StateEstimatorConfig):
    """The IMU fused with the stance legs' kinematics (`StateEstimator`, kind
    leg_kinematics): a `StateEstimatorConfig`."""
    kind: str = "leg_kinematics"


@dataclass
class PaperEstimator(StateEstimatorConfig):
    """The paper's estimator (Sect. III-C: the integrated accelerometer with a decay,
    `StateEstimator`, kind paper): a `StateEstimatorConfig`."""
    kind: str = "paper"


@dataclass
class GroundTruthEstimator:
    """No estimator: the controller reads the station's ``true_state``."""
    kind: ClassVar[str] = "ground_truth"


Actuation = Union[HydraulicActuation, IdealActuation]
Sensors = Union[RealisticSensors, IdealSensors]
Estimator = Union[LegKinematicsEstimator, PaperEstimator, GroundTruthEstimator]

#: The variants of each choice by their ``kind`` (the command line's names).
ACTUATIONS = {c.kind: c for c in (HydraulicActuation, IdealActuation)}
SENSOR_KINDS = {c.kind: c for c in (RealisticSensors, IdealSensors)}
ESTIMATORS = {"leg_kinematics": LegKinematicsEstimator, "paper": PaperEstimator,
              "ground_truth": GroundTruthEstimator}
CHOICES = {"actuation": ACTUATIONS, "sensors": SENSOR_KINDS, "estimator": ESTIMATORS}

#: The loop before the station existed: ideal torques, true state, ideal sensors.
#: ``Scenario(**IDEAL_LOOP, ...)`` (studies of the controller alone; each scenario
#: gets its own copies).
IDEAL_LOOP = {"actuation": IdealActuation(), "estimator": GroundTruthEstimator(),
              "sensors": IdealSensors()}
