"""The robot's sensors (Herzog et al., ICRA 2014, Sect. III-A) for the simulated station.

The Sarcos lower body measures: a position sensor at every joint, a load cell on every
hydraulic piston, a 6-axis force/torque sensor in each foot, and an IMU on the pelvis
"from which we measure angular velocities, linear accelerations and the orientation of
the robot in an inertial frame".  This module turns the ideal signals of the simulated
plant into those readings, with configurable noise, bias and quantisation:

    reading = Q(ideal + bias + std * n_k),   Q(x) = resolution * round(x / resolution)

(no rounding when ``resolution == 0``).  The IMU is Drake's own ``Accelerometer`` and
``Gyroscope`` (pydrake.systems.sensors) on the pelvis plus `ImuOrientationSensor`, joined
and corrupted by `ImuMeasurement` into the station's 10-vector ``imu`` port.

Noise lives in the Context: every noisy system has a numeric parameter ``noise seed``
(default: the config's ``seed``; change it with `set_sensor_noise_seed`) and a sample
counter k in its discrete state; the noise of sample k is drawn from a counter-based
generator (numpy's Philox keyed by the seed, counter = (0, k, stream, 0)), so a reading is
a pure function of (seed, k, input, stored sample): the same seed gives bit-identical
readings in any run, clone or re-built diagram; another seed gives other noise.  Each
sensor kind draws from its own ``stream`` so their noises are independent.  (Drake's
``RandomSource`` was not used: its default seed is a per-process counter and pydrake leaf
systems cannot override ``SetRandomParameters``, so a per-system seed parameter is the
explicit alternative.)

Sensor timing: every reading is sampled every ``sample_period`` (1 kHz, the robot's control
rate) and reads the plant state as it is when evaluated (no latency of its own; the
one-tick latency of the real loop, read -> estimate -> compute -> send, is in the
estimator, whose output reads its state).  Drake's default discrete plant
(``use_sampled_output_ports = True``) steps in an unrestricted update, before the
discrete updates of the same time: a controller or estimator updating at t_k already sees
x_{k+1} (and the contact results and accelerations of that step), and a logger at t_{k+1}
sees the same x_{k+1}.  The sensors therefore advance their sample counter (and the
joint-velocity filter its memory) in the plant's own update stage (`sensor_update_kind`):
a consumer at t_k and a logger at t_{k+1} see the same sample of the same plant state.

The accelerometer on that discrete plant: ``body_spatial_accelerations`` is sampled at each
step, i.e. with the plant at x_{k+1} it reports (v_{k+1} − v_k) / h, the acceleration that
produced the current state, and zero before the first step (so at t = 0 an accelerometer
reads "at rest", +g up).  Integrating it with v_{k+1} = v_k + h a reproduces the plant's
velocity exactly.

Default noise levels (``RobotSensorsConfig()``), and why (the paper names no sensor
models; these are typical of the hardware class of such a robot):

- IMU: a MEMS AHRS of the Microstrain 3DM-GX3-25 class.  Gyro noise density 0.03 °/s/√Hz
  over a 500 Hz bandwidth (1 kHz sampling) -> 0.67 °/s ≈ 0.012 rad/s per sample; residual
  bias after turn-on calibration ~0.03–0.09 °/s -> (1.5, −1.0, 0.5) mrad/s; 16-bit over
  ±300 °/s -> 1.6e-4 rad/s resolution.  Accelerometer noise density 80 µg/√Hz -> 1.8 mg ≈
  0.018 m/s²; residual bias 2–3 mg -> (0.02, −0.015, 0.03) m/s²; 16-bit over ±5 g ->
  1.5e-3 m/s².  Orientation (the AHRS's own estimate): noise 0.1° ≈ 1.7e-3 rad per axis,
  constant attitude error (0.001, −0.001, 0.002) rad roll-pitch-yaw (spec ±0.5° static).
- Joint position: a 16-bit absolute sensor, resolution 2π/2¹⁶ ≈ 9.6e-5 rad, electrical
  noise 5e-5 rad (about half an LSB, it dithers the quantiser); no zero-offset error by
  default (set ``position_bias`` to study calibration errors).
- Joint velocity: the paper only says the position sensor is at the joint (no velocity
  sensor is mentioned), so the default is filtered differentiation of the quantised
  position: a first-order low-pass, time constant 4 ms (≈ 40 Hz), on the difference
  quotient.  With the noise above its output noise is ≈ 0.013 rad/s (formula in
  `JointEncoders`).  ``velocity_source: measured`` gives the true velocity plus noise
  (0.01 rad/s default) instead, as a tachometer would.
- Load cells: ~±10 kN piston load cells (the largest hip/knee torques need a few kN at a
  5 cm moment arm); noise 2 N (0.02 % of full scale), 16-bit -> 0.3 N resolution, tared
  (bias 0).
- Foot F/T: an ATI Mini45 class 6-axis sensor: noise 0.5 N / 0.02 N m, resolution 0.25 N /
  0.005 N m, tared at start (bias 0).

``RobotSensorsConfig.ideal()`` (and any config whose numbers are all zero) gives ideal
sensors: readings equal the ideal signals.
"""


import math
from dataclasses import dataclass, field
import numpy as np
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.common.value import AbstractValue
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, Diagram, EventStatus, LeafSystem, ValueProducer
from pydrake.systems.sensors import Accelerometer, Gyroscope

from hid_drake.checks import scalar_or_n
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor

__all__ = [
    "ImuConfig",
    "JointEncoderConfig",
    "LoadCellConfig",
    "FootForceTorqueConfig",
    "RobotSensorsConfig",
    "load_sensors_config",
    "standard_normal_samples",
    "quantize",
    "NoisyVectorSensor",
    "JointEncoders",
    "ImuOrientationSensor",
    "ImuMeasurement",
    "add_robot_sensors",
    "set_sensor_noise_seed",
    "sensor_update_kind",
    "UPDATE_KINDS",
    "VELOCITY_SOURCES",
    "NOISE_STREAMS",
]

VELOCITY_SOURCES = ("filtered_differentiation", "measured")
# One independent noise stream per sensor kind (the Philox counter's third word).
NOISE_STREAMS = {"joint_encoders": 1, "imu": 2, "foot_force_torque": 3, "load_cells": 4}
_MAX_SEED = 2 ** 53  # seeds are held exactly in a double parameter


# ----------------------------------------------------------------------------- configs

def _zeros(n: int):
    return field(default_factory=lambda: [0.0] * n)


def _values(*v: float):
    return field(default_factory=lambda: list(v))


@dataclass
class ImuConfig:
    """The pelvis IMU: mounting and per-channel noise (units: rad, rad/s, m/s²).

    ``body`` empty = the robot's floating-base body.  ``position_in_body`` and
    ``rpy_in_body`` give the sensor frame S in that body (X_BS).  Noise stds are per
    sample and per axis; biases are constant vectors in S (gyro, accelerometer) or a
    constant attitude error (roll, pitch, yaw, applied on the world side:
    R_meas = R_noise R_bias R_WS, the error an AHRS filter makes).
    """
    body: str = ""
    position_in_body: list[float] = _zeros(3)
    rpy_in_body: list[float] = _zeros(3)
    orientation_noise_std: float = 1.7e-3
    orientation_bias_rpy: list[float] = _values(0.001, -0.001, 0.002)
    angular_velocity_noise_std: float = 0.012
    angular_velocity_bias: list[float] = _values(0.0015, -0.001, 0.0005)
    angular_velocity_resolution: float = 1.6e-4
    linear_acceleration_noise_std: float = 0.018
    linear_acceleration_bias: list[float] = _values(0.02, -0.015, 0.03)
    linear_acceleration_resolution: float = 1.5e-3

    def pose_in_body(self) -> RigidTransform:
        """X_BS, the IMU frame S in its body B."""
        _check_vector(self.position_in_body, 3, "imu.position_in_body")
        _check_vector(self.rpy_in_body, 3, "imu.rpy_in_body")
        return RigidTransform(RollPitchYaw(self.rpy_in_body), np.asarray(self.position_in_body, float))

    def validate(self) -> None:
        self.pose_in_body()
        for name in ("orientation_noise_std", "angular_velocity_noise_std",
                     "angular_velocity_resolution", "linear_acceleration_noise_std",
                     "linear_acceleration_resolution"):
            _check_nonnegative(getattr(self, name), f"imu.{name}")
        for name in ("orientation_bias_rpy", "angular_velocity_bias", "linear_acceleration_bias"):
            _check_vector(getattr(self, name), 3, f"imu.{name}")


@dataclass
class JointEncoderConfig:
    """Joint position sensors and the joint velocity they give (rad, rad/s, s).

    ``position_bias`` / ``velocity_bias``: one value for all joints or one per joint
    (actuator order).  ``velocity_source``: "filtered_differentiation" (default: the
    difference quotient of the quantised position through a first-order low-pass of time
    constant ``velocity_filter_time_constant``; 0 = the raw difference quotient) or
    "measured" (true velocity + ``velocity_bias`` + noise ``velocity_noise_std``).
    """
    position_noise_std: float = 5e-5
    position_bias: list[float] = _zeros(1)
    position_resolution: float = 2.0 * math.pi / 2 ** 16
    velocity_source: str = "filtered_differentiation"
    velocity_filter_time_constant: float = 0.004
    velocity_noise_std: float = 0.01
    velocity_bias: list[float] = _zeros(1)

    def velocity_lag_time_constant(self) -> float:
        """The low-pass time constant in the joint_velocity reading (0 unless filtered
        differentiation): what the estimator's joint_velocity_filter_time_constant must be."""
        return self.velocity_filter_time_constant if self.velocity_source == "filtered_differentiation" else 0.0

    def validate(self) -> None:
        for name in ("position_noise_std", "position_resolution", "velocity_filter_time_constant",
                     "velocity_noise_std"):
            _check_nonnegative(getattr(self, name), f"joint_encoders.{name}")
        if self.velocity_source not in VELOCITY_SOURCES:
            raise ValueError(f"joint_encoders.velocity_source must be one of {VELOCITY_SOURCES}, "
                             f"got {self.velocity_source!r}")


@dataclass
class LoadCellConfig:
    """The piston load cells (N); ``bias`` one value for all or one per joint."""
    noise_std: float = 2.0
    bias: list[float] = _zeros(1)
    resolution: float = 0.3

    def validate(self) -> None:
        _check_nonnegative(self.noise_std, "load_cells.noise_std")
        _check_nonnegative(self.resolution, "load_cells.resolution")


@dataclass
class FootForceTorqueConfig:
    """The 6-axis foot sensors (N, N m), the same for every foot, in the sole frame."""
    force_noise_std: float = 0.5
    torque_noise_std: float = 0.02
    force_bias: list[float] = _zeros(3)
    torque_bias: list[float] = _zeros(3)
    force_resolution: float = 0.25
    torque_resolution: float = 0.005

    def validate(self) -> None:
        for name in ("force_noise_std", "torque_noise_std", "force_resolution", "torque_resolution"):
            _check_nonnegative(getattr(self, name), f"foot_force_torque.{name}")
        _check_vector(self.force_bias, 3, "foot_force_torque.force_bias")
        _check_vector(self.torque_bias, 3, "foot_force_torque.torque_bias")


@dataclass
class RobotSensorsConfig:
    """All sensors of the robot (YAML-loadable with `load_sensors_config`)."""
    seed: int = 0
    sample_period: float = 1e-3
    imu: ImuConfig = field(default_factory=ImuConfig)
    joint_encoders: JointEncoderConfig = field(default_factory=JointEncoderConfig)
    load_cells: LoadCellConfig = field(default_factory=LoadCellConfig)
    foot_force_torque: FootForceTorqueConfig = field(default_factory=FootForceTorqueConfig)

    @staticmethod
    def ideal(seed: int = 0, sample_period: float = 1e-3) -> "RobotSensorsConfig":
        """Noise-free, bias-free, unquantised sensors; the joint velocity is the true one."""
        return RobotSensorsConfig(
            seed=seed, sample_period=sample_period,
            imu=ImuConfig(orientation_noise_std=0.0, orientation_bias_rpy=[0.0] * 3,
                          angular_velocity_noise_std=0.0, angular_velocity_bias=[0.0] * 3,
                          angular_velocity_resolution=0.0, linear_acceleration_noise_std=0.0,
                          linear_acceleration_bias=[0.0] * 3, linear_acceleration_resolution=0.0),
            joint_encoders=JointEncoderConfig(position_noise_std=0.0, position_resolution=0.0,
                                              velocity_source="measured",
                                              velocity_filter_time_constant=0.0,
                                              velocity_noise_std=0.0),
            load_cells=LoadCellConfig(noise_std=0.0, resolution=0.0),
            foot_force_torque=FootForceTorqueConfig(force_noise_std=0.0, torque_noise_std=0.0,
                                                    force_resolution=0.0, torque_resolution=0.0))

    def validate(self) -> None:
        _check_seed(self.seed)
        if not (math.isfinite(self.sample_period) and self.sample_period > 0):
            raise ValueError(f"sensors.sample_period must be > 0, got {self.sample_period}")
        self.imu.validate()
        self.joint_encoders.validate()
        self.load_cells.validate()
        self.foot_force_torque.validate()


def load_sensors_config(filename=None, data: str | None = None) -> RobotSensorsConfig:
    """A validated `RobotSensorsConfig` from a YAML file or string (unknown keys are errors)."""
    if (filename is None) == (data is None):
        raise ValueError("load_sensors_config: give exactly one of filename or data")
    kwargs = {"filename": str(filename)} if filename is not None else {"data": data}
    config = yaml_load_typed(schema=RobotSensorsConfig, **kwargs)
    config.validate()
    return config


def _check_nonnegative(value, what: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{what} must be a finite number >= 0, got {value!r}")


def _check_vector(value, n: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be {n} finite numbers, got {value!r}")
    return arr


def _check_seed(seed) -> int:
    if isinstance(seed, float) and seed.is_integer():
        seed = int(seed)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or not 0 <= seed < _MAX_SEED:
        raise ValueError(f"noise seed must be an integer in [0, 2^53), got {seed!r}")
    return int(seed)


# ------------------------------------------------------------------------------ noise

def standard_normal_samples(seed: int, stream: int, sample_index: int, size: int) -> np.ndarray:
    """``size`` standard normal numbers for sample ``sample_index`` of noise ``stream``.

    Counter-based: numpy's Philox generator keyed by ``seed`` with counter
    (0, sample_index, stream, 0); drawing advances only the lowest counter word, so
    samples and streams never overlap and each draw is a pure function of its arguments.
    """
    generator = np.random.Generator(np.random.Philox(key=int(seed), counter=[0, int(sample_index), int(stream), 0]))
    return generator.standard_normal(size)


def quantize(x: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """resolution * round(x / resolution) per channel; channels with resolution 0 unchanged."""
    x = np.asarray(x, dtype=float)
    return _Quantizer(np.broadcast_to(np.asarray(resolution, dtype=float), x.shape))(x)


class _Quantizer:
    """`quantize` with a fixed per-channel resolution (the mask is worked out once)."""

    def __init__(self, resolution: np.ndarray):
        self._resolution = np.array(resolution, dtype=float)
        self._mask = self._resolution > 0
        self._all = bool(self._mask.all())
        self._none = not self._mask.any()
        self._masked_resolution = self._resolution[self._mask]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self._none:
            return np.array(x, dtype=float)
        if self._all:
            return self._resolution * np.round(x / self._resolution)
        out = np.array(x, dtype=float)
        out[self._mask] = self._masked_resolution * np.round(out[self._mask] / self._masked_resolution)
        return out


UPDATE_KINDS = ("discrete", "unrestricted")


def sensor_update_kind(plant) -> str:
    """The update stage in which a sensor sampling ``plant`` must advance its sample:
    "unrestricted" for a discrete plant with sampled output ports (Drake's default: its step
    is an unrestricted update, so the discrete updates at t_k already see x_{k+1}),
    "discrete" otherwise (a discrete plant without sampled ports steps in the discrete
    stage; a continuous plant does not step)."""
    return "unrestricted" if plant.time_step() > 0 and plant.has_sampled_output_ports() else "discrete"


class _SampledNoiseSystem(LeafSystem):
    """Base of the noisy sensors: a ``noise seed`` parameter and a sample counter.

    State: the index k of the sample the outputs show now (0 at the start).  A periodic
    update every ``sample_period`` (hook ``_store_sample``, then k <- k + 1) runs in the
    same stage as the plant's step (``update_kind``, see `sensor_update_kind`), so the
    reading that a consumer's discrete update sees, the reading a logger sees afterwards
    and the sample a stateful sensor stores are the same sample of the same plant state.
    """

    def __init__(self, sample_period: float, seed: int, stream: int, update_kind: str = "discrete"):
        super().__init__()
        if not (math.isfinite(sample_period) and sample_period > 0):
            raise ValueError(f"sample_period must be > 0, got {sample_period}")
        if update_kind not in UPDATE_KINDS:
            raise ValueError(f"update_kind must be one of {UPDATE_KINDS}, got {update_kind!r}")
        self._sample_period = float(sample_period)
        self._stream = int(stream)
        self._update_kind = update_kind
        self._seed_index = self.DeclareNumericParameter(BasicVector([float(_check_seed(seed))]))
        self._counter_index = self.DeclareDiscreteState(1)
        # Offset 0, as the plant's and the controller's updates (the same event times k T).
        if update_kind == "discrete":
            self.DeclarePeriodicDiscreteUpdateEvent(self._sample_period, 0.0, self._on_discrete_sample)
        else:
            self.DeclarePeriodicUnrestrictedUpdateEvent(self._sample_period, 0.0, self._on_unrestricted_sample)

    @property
    def sample_period(self) -> float:
        return self._sample_period

    @property
    def noise_stream(self) -> int:
        return self._stream

    @property
    def update_kind(self) -> str:
        return self._update_kind

    def noise_seed(self, context) -> int:
        return int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))

    def set_noise_seed(self, context, seed: int) -> None:
        """Set this system's noise seed in ``context`` (its own context)."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(_check_seed(seed)))

    def sample_index(self, context) -> int:
        """The index k of the sample the outputs show (the counter in the state)."""
        return int(context.get_discrete_state(self._counter_index).GetAtIndex(0))

    def _reading_prerequisites(self) -> set:
        """A reading depends on the inputs, the state (sample counter) and the seed, not on time."""
        return {self.all_input_ports_ticket(), self.xd_ticket(), self.all_parameters_ticket()}

    def _normals(self, context, size: int) -> np.ndarray:
        return standard_normal_samples(self.noise_seed(context), self._stream,
                                       self.sample_index(context), size)

    def _store_sample(self, context, discrete_values) -> None:
        """Hook: store what the sample k of ``context`` needs to keep (nothing by default)."""

    def _advance(self, context, discrete_values) -> None:
        self._store_sample(context, discrete_values)
        discrete_values.get_mutable_vector(self._counter_index).SetAtIndex(0, self.sample_index(context) + 1.0)

    def _on_discrete_sample(self, context, discrete_values):
        self._advance(context, discrete_values)
        return EventStatus.Succeeded()

    def _on_unrestricted_sample(self, context, state):
        self._advance(context, state.get_mutable_discrete_state())
        return EventStatus.Succeeded()


class NoisyVectorSensor(_SampledNoiseSystem):
    """A vector sensor: reading = Q(ideal + bias + std ⊙ n_k), sampled every sample_period.

    Used for the load cells (``piston_force`` -> ``load_cell_force``, N) and the foot F/T
    sensors (``ideal_foot_wrenches`` -> ``foot_wrenches``, [f (3) N; m (3) N m] per foot).

    Input ports:
      - ``<input_name>`` (size): the ideal signal.
    Output ports:
      - ``<output_name>`` (size): the reading, same units; a pure function of the input,
        the sample index k (state) and the ``noise seed`` parameter.

    ``noise_std``, ``bias``, ``resolution``: scalars or per-channel arrays (std, resolution
    >= 0).  All zero = the ideal signal passes through unchanged.  ``update_kind``: see
    `sensor_update_kind` (add_robot_sensors picks it from the plant).
    """

    def __init__(self, size: int, input_name: str, output_name: str, noise_std=0.0, bias=0.0,
                 resolution=0.0, sample_period: float = 1e-3, seed: int = 0, stream: int = 0,
                 update_kind: str = "discrete"):
        super().__init__(sample_period, seed, stream, update_kind)
        if int(size) < 1:
            raise ValueError(f"NoisyVectorSensor: size must be >= 1, got {size}")
        size = int(size)
        self._std = scalar_or_n(noise_std, size, f"{output_name} noise_std", nonnegative=True)
        self._bias = scalar_or_n(bias, size, f"{output_name} bias")
        self._quantize = _Quantizer(scalar_or_n(resolution, size, f"{output_name} resolution", nonnegative=True))
        self._noisy = bool(np.any(self._std > 0))
        self._input = self.DeclareVectorInputPort(input_name, size)
        self.DeclareVectorOutputPort(output_name, size, self._calc_reading,
                                     prerequisites_of_calc=self._reading_prerequisites())

    def reading(self, context, ideal: np.ndarray) -> np.ndarray:
        value = ideal + self._bias
        if self._noisy:
            value = value + self._std * self._normals(context, value.size)
        return self._quantize(value)

    def _calc_reading(self, context, output: BasicVector):
        output.SetFromVector(self.reading(context, self._input.Eval(context)))


class JointEncoders(_SampledNoiseSystem):
    """Joint position sensors and the joint velocity derived from them, actuator order.

    Position, per joint j:  q_m,k = Q(q_j(t_k) + b_q + σ_q n_k), resolution r_q.
    Velocity ("filtered_differentiation", the default; the Sarcos has a position sensor
    at each joint and the paper names no velocity sensor):

        v_raw,k = (q_m,k − q_m,k−1) / T,   v_m,k = α v_m,k−1 + (1 − α) v_raw,k,
        α = exp(−T / τ)   (τ = velocity_filter_time_constant; τ = 0: α = 0),

    a first-order low-pass of the difference quotient (lag ≈ τ).  With white position
    noise of std σ (σ² = σ_q² + r_q²/12 with quantisation) its output std is
    σ (1 − α)/T · sqrt(2 / (1 + α)).  On a discrete plant whose step equals T an exact
    position gives (q_k − q_{k−1})/T = v_k exactly (q_{k} = q_{k−1} + T v_k).
    ("measured": v_m,k = v_j(t_k) + b_v + σ_v n_k.)

    Input ports:
      - ``plant_state`` (plant.num_multibody_states()): [q; v] of the simulated plant.
    Output ports (sample k: the input now and the stored sample k − 1, so the reading is
    that of the plant state now, as the robot reads it at its tick):
      - ``joint_position`` (n) [rad]
      - ``joint_velocity`` (n) [rad/s]
    State: [q_m,k−1 (n); v_m,k−1 (n); stored (1)] and the sample counter k, updated every T
    in the plant's update stage (`sensor_update_kind`); an initialization event stores a
    virtual sample −1 = [q_m,0; 0] (the filter starts from rest).  Until a sample is stored
    (``stored`` = 0, the default state) the differentiated velocity reads 0, the value the
    initialization event gives it: so a consumer's own initialization event, which runs
    beside this one and reads the default state, sees the same first reading (not
    (q_m,0 − 0) / T).
    """

    def __init__(self, plant, config: JointEncoderConfig, model_instance=None,
                 sample_period: float = 1e-3, seed: int = 0, stream: int = NOISE_STREAMS["joint_encoders"]):
        super().__init__(sample_period, seed, stream, sensor_update_kind(plant))
        config.validate()
        if not plant.is_finalized():
            raise ValueError("JointEncoders: the plant must be finalized")
        actuators = (plant.GetJointActuatorIndices() if model_instance is None
                     else plant.GetJointActuatorIndices(model_instance))
        if not actuators:
            raise ValueError("JointEncoders: the plant has no joint actuators")
        joints = [plant.get_joint_actuator(a).joint() for a in actuators]
        for j in joints:
            if j.num_positions() != 1 or j.num_velocities() != 1:
                raise ValueError(f"JointEncoders: actuated joint {j.name()!r} must have one dof")
        n = len(joints)
        nq = plant.num_positions()
        self._joint_names = tuple(j.name() for j in joints)
        self._position_rows = np.array([j.position_start() for j in joints], dtype=int)
        self._velocity_rows = nq + np.array([j.velocity_start() for j in joints], dtype=int)
        self._n = n
        self._config = config
        self._q_std = scalar_or_n(config.position_noise_std, n, "position_noise_std", nonnegative=True)
        self._q_bias = scalar_or_n(config.position_bias, n, "joint_encoders.position_bias")
        self._quantize_position = _Quantizer(scalar_or_n(config.position_resolution, n, "position_resolution", nonnegative=True))
        self._v_std = scalar_or_n(config.velocity_noise_std, n, "velocity_noise_std", nonnegative=True)
        self._v_bias = scalar_or_n(config.velocity_bias, n, "joint_encoders.velocity_bias")
        self._differentiate = config.velocity_source == "filtered_differentiation"
        tau = config.velocity_filter_time_constant
        self._alpha = math.exp(-self._sample_period / tau) if tau > 0 else 0.0
        self._noisy = bool(np.any(self._q_std > 0) or (not self._differentiate and np.any(self._v_std > 0)))

        self._state_port = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._state_index = self.DeclareDiscreteState(2 * n + 1)
        self._measurement = self.DeclareCacheEntry(
            "joint measurement [q_m; v_m]", _value_producer(np.zeros(2 * n), self._calc_measurement),
            prerequisites_of_calc=self._reading_prerequisites())
        self.DeclareVectorOutputPort("joint_position", n, self._calc_position,
                                     prerequisites_of_calc={self._measurement.ticket()})
        self.DeclareVectorOutputPort("joint_velocity", n, self._calc_velocity,
                                     prerequisites_of_calc={self._measurement.ticket()})
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._joint_names

    @property
    def velocity_filter_coefficient(self) -> float:
        """α of the velocity low-pass (0 = raw difference quotient)."""
        return self._alpha

    def _calc_measurement(self, context, value):
        x = self._state_port.Eval(context)
        state = context.get_discrete_state(self._state_index).get_value()
        n = self._n
        noise = self._normals(context, 2 * n) if self._noisy else np.zeros(2 * n)
        q = self._quantize_position(x[self._position_rows] + self._q_bias + self._q_std * noise[:n])
        if self._differentiate and state[2 * n] < 0.5:   # no sample stored yet: at rest
            v = np.zeros(n)
        elif self._differentiate:
            raw = (q - state[:n]) / self._sample_period
            v = self._alpha * state[n:2 * n] + (1.0 - self._alpha) * raw
        else:
            v = x[self._velocity_rows] + self._v_bias + self._v_std * noise[n:]
        value.set_value(np.concatenate([q, v]))

    def _calc_position(self, context, output):
        output.SetFromVector(self._measurement.Eval(context)[:self._n])

    def _calc_velocity(self, context, output):
        output.SetFromVector(self._measurement.Eval(context)[self._n:])

    def _initialize(self, context, discrete_state):
        # A virtual sample −1 equal to sample 0 at rest: sample 0 reads velocity 0.
        start = self._measurement.Eval(context)   # velocity 0 when differentiating: nothing stored
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(np.append(start, 1.0))
        return EventStatus.Succeeded()

    def _store_sample(self, context, discrete_values) -> None:
        discrete_values.get_mutable_vector(self._state_index).SetFromVector(
            np.append(self._measurement.Eval(context), 1.0))


class ImuOrientationSensor(LeafSystem):
    """The ideal orientation reading of an IMU frame S fixed in a body B.

    Input ports:
      - ``body_poses`` (abstract list of RigidTransform): the plant's
        ``get_body_poses_output_port()``.
    Output ports:
      - ``orientation`` (4): the quaternion [w, x, y, z] of R_WS = R_WB R_BS, w >= 0.
    """

    def __init__(self, plant, body, X_BS: RigidTransform | None = None):
        super().__init__()
        self._body_index = int(body.index())
        self._R_BS = (X_BS or RigidTransform()).rotation()
        self._poses = self.DeclareAbstractInputPort("body_poses", plant.get_body_poses_output_port().Allocate())
        self.DeclareVectorOutputPort("orientation", 4, self._calc_orientation)

    def _calc_orientation(self, context, output):
        X_WB = self._poses.Eval(context)[self._body_index]
        wxyz = X_WB.rotation().multiply(self._R_BS).ToQuaternion().wxyz()
        output.SetFromVector(wxyz if wxyz[0] >= 0 else -wxyz)


class ImuMeasurement(_SampledNoiseSystem):
    """The station's ``imu`` reading from the ideal IMU signals.

    Readings (sample k, frame S = the IMU frame):
      - orientation: R_meas = exp([σ_R n_k]x) R_bias R_WS, as a quaternion [w, x, y, z]
        with w >= 0 (R_bias from ``orientation_bias_rpy``; the error rotation is on the
        world side, as an AHRS attitude error),
      - angular velocity ω_S: Q(ω + b_ω + σ_ω n_k) [rad/s] (Drake's ``Gyroscope``),
      - linear acceleration (specific force a − g, +9.81 up at rest) f_S:
        Q(f + b_f + σ_f n_k) [m/s²] (Drake's ``Accelerometer``).

    Input ports:
      - ``orientation`` (4): ideal quaternion wxyz of S in world (`ImuOrientationSensor`).
      - ``angular_velocity`` (3): ideal ω_WS expressed in S (Gyroscope ``measurement``).
      - ``linear_acceleration`` (3): ideal specific force in S (Accelerometer ``measurement``).
    Output ports:
      - ``imu`` (10): [quaternion wxyz (4); angular velocity (3) rad/s; linear
        acceleration (3) m/s²].
    """

    def __init__(self, config: ImuConfig, sample_period: float = 1e-3, seed: int = 0,
                 stream: int = NOISE_STREAMS["imu"], update_kind: str = "discrete"):
        super().__init__(sample_period, seed, stream, update_kind)
        config.validate()
        self._config = config
        self._R_bias = RollPitchYaw(config.orientation_bias_rpy).ToRotationMatrix()
        self._has_bias_rotation = bool(np.any(np.asarray(config.orientation_bias_rpy) != 0))
        self._std = np.concatenate([np.full(3, config.orientation_noise_std),
                                    np.full(3, config.angular_velocity_noise_std),
                                    np.full(3, config.linear_acceleration_noise_std)])
        self._noisy = bool(np.any(self._std > 0))
        self._w_bias = np.asarray(config.angular_velocity_bias, float)
        self._f_bias = np.asarray(config.linear_acceleration_bias, float)
        self._quantize_rates = _Quantizer(np.concatenate([np.full(3, config.angular_velocity_resolution),
                                                          np.full(3, config.linear_acceleration_resolution)]))
        self._orientation = self.DeclareVectorInputPort("orientation", 4)
        self._angular_velocity = self.DeclareVectorInputPort("angular_velocity", 3)
        self._linear_acceleration = self.DeclareVectorInputPort("linear_acceleration", 3)
        self.DeclareVectorOutputPort("imu", 10, self._calc_imu, prerequisites_of_calc=self._reading_prerequisites())

    def _calc_imu(self, context, output):
        wxyz = self._orientation.Eval(context)
        noise = self._normals(context, 9) * self._std if self._noisy else None
        if self._has_bias_rotation or (noise is not None and np.any(noise[0:3])):
            R = RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz)))
            if self._has_bias_rotation:
                R = self._R_bias.multiply(R)
            if noise is not None:
                R = _exp_rotation(noise[0:3]).multiply(R)
            wxyz = R.ToQuaternion().wxyz()
        wxyz = wxyz if wxyz[0] >= 0 else -wxyz
        rates = np.concatenate([self._angular_velocity.Eval(context) + self._w_bias,
                                self._linear_acceleration.Eval(context) + self._f_bias])
        if noise is not None:
            rates = rates + noise[3:9]
        output.SetFromVector(np.concatenate([wxyz, self._quantize_rates(rates)]))


def _exp_rotation(rotation_vector: np.ndarray) -> RotationMatrix:
    """exp([θ]x) as a RotationMatrix (axis-angle θ/|θ|, |θ|)."""
    angle = float(np.linalg.norm(rotation_vector))
    if angle == 0.0:
        return RotationMatrix()
    return RotationMatrix(AngleAxis(angle, rotation_vector / angle))


def _value_producer(model_value: np.ndarray, calc):
    return ValueProducer(allocate=lambda: AbstractValue.Make(model_value.copy()), calc=calc)


# --------------------------------------------------------------------- diagram helper

def add_robot_sensors(builder, plant, description, config: RobotSensorsConfig | None = None, *,
                      foot_wrenches=None, piston_force=None, model_instance=None,
                      name_prefix: str = "") -> dict:
    """Add the robot's sensors beside a simulated ``plant``; returns station port name -> OutputPort.

    Adds (names prefixed by ``name_prefix``): ``joint_encoders`` (`JointEncoders` on the
    plant state), the IMU (Drake ``Accelerometer`` and ``Gyroscope`` on the plant's
    body_poses / body_spatial_velocities / body_spatial_accelerations ports, an
    `ImuOrientationSensor`, and `ImuMeasurement`), ``foot_force_torque`` (a
    `NoisyVectorSensor` on the ideal foot wrenches: ``foot_wrenches`` if given — e.g. the
    station's existing `FootWrenchSensor` output — else a new `FootWrenchSensor`) and, if
    ``piston_force`` (the actuator's ideal force output, n) is given, ``load_cells``.

    Returns ``{"joint_position", "joint_velocity", "imu", "foot_wrenches"}`` (+
    ``"load_cell_force"``) -> OutputPort, the station interface names (see the common
    brief / DESIGN.md).  ``model_instance``: the robot's instance (default: that of
    ``description.floating_base_body``).
    """
    config = RobotSensorsConfig() if config is None else config
    config.validate()
    if not plant.is_finalized():
        raise ValueError("add_robot_sensors: the plant must be finalized")
    if model_instance is None:
        model_instance = plant.GetBodyByName(description.floating_base_body).model_instance()
    period, seed = config.sample_period, config.seed

    def add(system, name):
        system.set_name(f"{name_prefix}{name}")
        return builder.AddSystem(system)

    encoders = add(JointEncoders(plant, config.joint_encoders, model_instance, period, seed), "joint_encoders")
    builder.Connect(plant.get_state_output_port(), encoders.GetInputPort("plant_state"))

    imu_config = config.imu
    body = plant.GetBodyByName(imu_config.body or description.floating_base_body, model_instance)
    X_BS = imu_config.pose_in_body()
    gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
    accelerometer = add(Accelerometer(body, X_BS, gravity), "imu_accelerometer")
    gyroscope = add(Gyroscope(body, X_BS), "imu_gyroscope")
    orientation = add(ImuOrientationSensor(plant, body, X_BS), "imu_orientation")
    update_kind = sensor_update_kind(plant)
    imu = add(ImuMeasurement(imu_config, period, seed, update_kind=update_kind), "imu")
    builder.Connect(plant.get_body_poses_output_port(), accelerometer.get_body_poses_input_port())
    builder.Connect(plant.get_body_spatial_velocities_output_port(), accelerometer.get_body_velocities_input_port())
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    accelerometer.get_body_accelerations_input_port())
    builder.Connect(plant.get_body_poses_output_port(), gyroscope.get_body_poses_input_port())
    builder.Connect(plant.get_body_spatial_velocities_output_port(), gyroscope.get_body_velocities_input_port())
    builder.Connect(plant.get_body_poses_output_port(), orientation.GetInputPort("body_poses"))
    builder.Connect(orientation.GetOutputPort("orientation"), imu.GetInputPort("orientation"))
    builder.Connect(gyroscope.get_measurement_output_port(), imu.GetInputPort("angular_velocity"))
    builder.Connect(accelerometer.get_measurement_output_port(), imu.GetInputPort("linear_acceleration"))

    if foot_wrenches is None:
        wrench_sensor = add(FootWrenchSensor(plant, description.contacts, model_instance), "foot_wrench_sensor")
        builder.Connect(plant.get_contact_results_output_port(), wrench_sensor.GetInputPort("contact_results"))
        builder.Connect(plant.get_state_output_port(), wrench_sensor.GetInputPort("plant_state"))
        foot_wrenches = wrench_sensor.GetOutputPort("foot_wrenches")
    c = len(description.contacts)
    if foot_wrenches.size() != 6 * c:
        raise ValueError(f"add_robot_sensors: foot_wrenches has size {foot_wrenches.size()}, expected {6 * c}")
    ft = config.foot_force_torque
    ft_sensor = add(NoisyVectorSensor(
        6 * c, "ideal_foot_wrenches", "foot_wrenches",
        noise_std=np.tile(np.r_[np.full(3, ft.force_noise_std), np.full(3, ft.torque_noise_std)], c),
        bias=np.tile(np.r_[ft.force_bias, ft.torque_bias], c),
        resolution=np.tile(np.r_[np.full(3, ft.force_resolution), np.full(3, ft.torque_resolution)], c),
        sample_period=period, seed=seed, stream=NOISE_STREAMS["foot_force_torque"], update_kind=update_kind),
        "foot_force_torque")
    builder.Connect(foot_wrenches, ft_sensor.GetInputPort("ideal_foot_wrenches"))

    ports = {
        "joint_position": encoders.GetOutputPort("joint_position"),
        "joint_velocity": encoders.GetOutputPort("joint_velocity"),
        "imu": imu.GetOutputPort("imu"),
        "foot_wrenches": ft_sensor.GetOutputPort("foot_wrenches"),
    }
    if piston_force is not None:
        n = len(encoders.joint_names)
        if piston_force.size() != n:
            raise ValueError(f"add_robot_sensors: piston_force has size {piston_force.size()}, expected {n}")
        lc = config.load_cells
        load_cells = add(NoisyVectorSensor(n, "piston_force", "load_cell_force", lc.noise_std,
                                           scalar_or_n(lc.bias, n, "load_cells.bias"), lc.resolution,
                                           period, seed, NOISE_STREAMS["load_cells"], update_kind), "load_cells")
        builder.Connect(piston_force, load_cells.GetInputPort("piston_force"))
        ports["load_cell_force"] = load_cells.GetOutputPort("load_cell_force")
    return ports


def set_sensor_noise_seed(diagram: Diagram, root_context, seed: int) -> int:
    """Set the noise seed of every noisy sensor in ``diagram`` (nested diagrams too) in
    ``root_context``; returns how many systems were set."""
    seed = _check_seed(seed)
    count = 0
    for system in _leaf_systems(diagram):
        if isinstance(system, _SampledNoiseSystem):
            system.set_noise_seed(system.GetMyMutableContextFromRoot(root_context), seed)
            count += 1
    return count


def _leaf_systems(diagram: Diagram):
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from _leaf_systems(system)
        else:
            yield system
