"""Settings and status codes of the `StateEstimator` (hid_drake.systems.state_estimator)."""

import enum
import math
from dataclasses import dataclass

from pydrake.common.yaml import yaml_load_typed

__all__ = ["EstimatorStatus", "ESTIMATOR_KINDS", "StateEstimatorConfig", "FusionGains", "load_estimator_config"]

ESTIMATOR_KINDS = ("leg_kinematics", "paper")


class EstimatorStatus(enum.IntEnum):
    """The ``estimator_status`` output.

    OK: the estimate was updated from valid readings.
    NO_STANCE_FOOT: leg_kinematics with no foot in contact: inertial integration only
        (position, velocity; the attitude from the gyro and the accelerometer).
    INVALID_INPUT: a reading was not finite (or the IMU quaternion's norm was off by more
        than ``max_quaternion_norm_error``): every state, the estimate included, holds its
        last value.
    """
    OK = 0
    NO_STANCE_FOOT = 1
    INVALID_INPUT = 2


@dataclass
class StateEstimatorConfig:
    """Settings of `StateEstimator` (YAML-loadable with `load_estimator_config`).

    kind: "leg_kinematics" (default) or "paper".
    update_period: s (1 kHz, the robot's control rate).
    contact_force_on / contact_force_off: N, f_z thresholds of the contact hysteresis
        (on > off).  Defaults: 40 N / 15 N, about 8 % / 3 % of the 51 kg robot's weight:
        far above the F/T noise (0.5 N), far below a standing foot's ~250 N.
    velocity_decay_time_constant: τ_d [s] of the paper's velocity decay (0.5 s: a 0.03
        m/s² accelerometer bias gives a 1.5 cm/s velocity error; a larger τ_d bleeds off
        less true velocity but drifts more).
    kinematic_velocity_time_constant: τ_v [s], leg_kinematics: below 1/τ_v the leg
        kinematics dominate the base velocity, above it the accelerometer (30 ms averages
        the differentiated-encoder noise; an accelerometer bias b costs |b| τ_v).
    kinematic_position_time_constant: τ_p [s], leg_kinematics: how fast the base position
        follows the stance-foot anchor (50 ms).
    joint_velocity_filter_time_constant: τ_f [s], leg_kinematics: the time constant of
        the low-pass in the joint velocities (the sensors' ``joint_encoders.
        velocity_filter_time_constant`` with filtered differentiation, 4 ms by default;
        0 for measured or ideal velocities), matched by the velocity fusion.
    attitude_accelerometer_gain: k_a [1/s], leg_kinematics' attitude filter
        (`hid_drake.systems.attitude_filter`): the pull of the accelerometer's gravity
        direction, with the base's acceleration as the legs see it removed, on roll and
        pitch (2 /s).
    attitude_kinematic_gain: k_k [1/s]: the pull of the stance feet's latched
        orientations on yaw (10 /s).
    gyro_bias_gain: k_b [1/s]: the bias estimate's gain (0.5 /s: with k_a = 2 /s a
        critically damped 1 rad/s roll-pitch loop).
    max_gyro_bias: rad/s, the clamp of each bias component (0.05 rad/s ≈ 3 °/s, ten
        times a MEMS gyro's turn-on bias).
    accelerometer_gate: m/s², the levelling is skipped while the legs' velocity
        corrections, low-passed with ``acceleration_filter_time_constant``, exceed it
        (0.1 m/s², a 0.6° tilt: the legs and the accelerometer disagree, a support
        accelerating the feet or a slipping foot); also the largest accelerometer bias
        the standing calibration accepts.
    acceleration_filter_time_constant: s, that low-pass (50 ms: the per-tick kinematic
        corrections average out), also of the soles' yaw rates.
    sole_turn_rate: rad/s, a stance sole whose yaw rate (the gyro's through the legs,
        low-passed) exceeds it turns with its support or slips: its latched yaw is
        re-latched and not used (0.05 rad/s ≈ 3 °/s, above the joint-velocity noise).
    standing_calibration_time: s, leg_kinematics with a known initial state: the first
        readings, this long, calibrate the gyro's and the accelerometer's biases with the
        robot standing still at that state (0.5 s: over 0.25 s the robot's first settling on its
        soles, a mean acceleration of ~0.02 m/s², still tilted the calibration by 0.1°;
        0: no calibration).
    max_quaternion_norm_error: an IMU quaternion with | |q| − 1 | above this is invalid.
    """
    kind: str = "leg_kinematics"
    update_period: float = 1e-3
    contact_force_on: float = 40.0
    contact_force_off: float = 15.0
    velocity_decay_time_constant: float = 0.5
    kinematic_velocity_time_constant: float = 0.03
    kinematic_position_time_constant: float = 0.05
    joint_velocity_filter_time_constant: float = 0.004
    attitude_accelerometer_gain: float = 2.0
    attitude_kinematic_gain: float = 10.0
    gyro_bias_gain: float = 0.5
    max_gyro_bias: float = 0.05
    accelerometer_gate: float = 0.1
    acceleration_filter_time_constant: float = 0.05
    sole_turn_rate: float = 0.05
    standing_calibration_time: float = 0.5
    max_quaternion_norm_error: float = 0.1

    def validate(self) -> None:
        if self.kind not in ESTIMATOR_KINDS:
            raise ValueError(f"estimator kind must be one of {ESTIMATOR_KINDS}, got {self.kind!r}")
        for name in ("update_period", "velocity_decay_time_constant", "kinematic_velocity_time_constant",
                     "kinematic_position_time_constant", "max_quaternion_norm_error", "contact_force_on",
                     "max_gyro_bias", "acceleration_filter_time_constant", "sole_turn_rate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"estimator.{name} must be a finite number > 0, got {value!r}")
        for name in ("joint_velocity_filter_time_constant", "attitude_accelerometer_gain",
                     "attitude_kinematic_gain", "gyro_bias_gain", "accelerometer_gate",
                     "standing_calibration_time"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"estimator.{name} must be a finite number >= 0, got {value!r}")
        off = self.contact_force_off
        if not (isinstance(off, (int, float)) and math.isfinite(off) and 0 <= off < self.contact_force_on):
            raise ValueError(f"estimator.contact_force_off must be in [0, contact_force_on = "
                             f"{self.contact_force_on}), got {off!r}")


def load_estimator_config(filename=None, data: str | None = None) -> StateEstimatorConfig:
    """A validated `StateEstimatorConfig` from a YAML file or string (unknown keys are errors)."""
    if (filename is None) == (data is None):
        raise ValueError("load_estimator_config: give exactly one of filename or data")
    kwargs = {"filename": str(filename)} if filename is not None else {"data": data}
    config = yaml_load_typed(schema=StateEstimatorConfig, **kwargs)
    config.validate()
    return config


@dataclass(frozen=True)
class FusionGains:
    """The per-update coefficients of the position/velocity fusion for Δt = T (constants
    of the configuration)."""
    decay: float            # e^{−T/τ_d}
    velocity_blend: float   # 1 − e^{−T/τ_v}
    position_blend: float   # 1 − e^{−T/τ_p}
    lag: float              # α = e^{−T/τ_f} (0 without a joint-velocity filter)
    acceleration_blend: float  # 1 − e^{−T/τ_a}, the low-pass of the estimated acceleration

    @staticmethod
    def of(config: StateEstimatorConfig) -> "FusionGains":
        T = config.update_period
        tau_f = config.joint_velocity_filter_time_constant
        return FusionGains(math.exp(-T / config.velocity_decay_time_constant),
                           1.0 - math.exp(-T / config.kinematic_velocity_time_constant),
                           1.0 - math.exp(-T / config.kinematic_position_time_constant),
                           math.exp(-T / tau_f) if tau_f > 0 else 0.0,
                           1.0 - math.exp(-T / config.acceleration_filter_time_constant))
