"""The pelvis IMU of the simulated robot (Herzog et al., ICRA 2014, Sect. III-A: an IMU on
the pelvis "from which we measure angular velocities, linear accelerations and the
orientation of the robot in an inertial frame").

The ideal signals come from Drake's ``Accelerometer`` and ``Gyroscope``
(pydrake.systems.sensors) and `ImuOrientationSensor`; `ImuMeasurement` corrupts and joins
them into the station's 10-vector ``imu`` reading [quaternion wxyz; ω_S; f_S].

Default figures (``ImuConfig()``): an industrial MEMS IMU of the Analog Devices ADIS16470
class (datasheet, Rev. C, Table 1 "Specifications"):

- gyroscope angle random walk 0.34 °/√h -> noise density N_ω = 0.34 / 60 °/s/√Hz =
  9.9e-5 rad/s/√Hz; at 1 kHz one sample's white noise has std N_ω / √T = 3.1e-3 rad/s;
- gyroscope in-run bias stability 8 °/h = 3.9e-5 rad/s.  The datasheet gives no rate
  random walk; the bias is modelled as a random walk b_{k+1} = b_k + K √T n_k whose 1σ
  drift over 100 s equals that stability: K = 3.9e-5 / √100 = 3.9e-6 rad/s/√s
  (``angular_velocity_bias_random_walk``).  The turn-on bias b_0
  (``angular_velocity_bias``, (2.0, −1.5, 1.0) mrad/s ≈ (0.11, −0.09, 0.06) °/s) is the
  residual the estimator has to find: it is neither calibrated away nor known to it;
- accelerometer velocity random walk 0.037 m/s/√h -> noise density 6.2e-4 m/s²/√Hz,
  std 0.0195 m/s² per sample at 1 kHz; residual bias after calibration 2–3 mg (the
  in-run stability, 13 µg, is far below it) -> (0.02, −0.015, 0.03) m/s², constant;
- 32-bit output registers: 1 LSB = 0.1 °/s / 2¹⁶ = 2.7e-8 rad/s and 1.25 mg / 2¹⁶ =
  1.9e-7 m/s² (the resolutions), far below the noise;
- the ADIS16470 outputs no orientation.  The ``orientation`` channel is the output of an
  AHRS on the same sensors (as the Microstrain 3DM-GX class the Sarcos robots carried):
  noise 0.1° ≈ 1.7e-3 rad per axis, constant attitude error (0.001, −0.001, 0.002) rad.
  The paper's estimator uses it as the paper did; the default estimator does not (it
  estimates the orientation from the gyro, the accelerometer and the legs) and reads it
  only to start without a known initial state.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem

from hid_drake import _core
from hid_drake.systems.sensor_noise import (
    NOISE_STREAMS,
    Quantizer,
    SampledNoiseSystem,
    check_nonnegative,
    check_vector,
    standard_normal_samples,
)

__all__ = ["ImuConfig", "ImuOrientationSensor", "ImuMeasurement"]

_NO_ROTATION = np.zeros(3)   # the orientation noise of an IMU without it


def _values(*v: float):
    return field(default_factory=lambda: list(v))


@dataclass
class ImuConfig:
    """The pelvis IMU: mounting and per-channel noise (units: rad, rad/s, m/s²; the
    module docstring gives the defaults' datasheet figures).

    ``body`` empty = the robot's floating-base body.  ``position_in_body`` and
    ``rpy_in_body`` give the sensor frame S in that body (X_BS).  Noise stds are per
    sample and per axis.  ``angular_velocity_bias`` is the gyro bias at turn-on (in S),
    ``angular_velocity_bias_random_walk`` K [rad/s/√s] its random walk (0: constant);
    the accelerometer bias is constant (in S); the orientation error is a constant
    attitude error (roll, pitch, yaw, applied on the world side: R_meas = R_noise R_bias
    R_WS, the error an AHRS filter makes).
    """
    body: str = ""
    position_in_body: list[float] = _values(0.0, 0.0, 0.0)
    rpy_in_body: list[float] = _values(0.0, 0.0, 0.0)
    orientation_noise_std: float = 1.7e-3
    orientation_bias_rpy: list[float] = _values(0.001, -0.001, 0.002)
    angular_velocity_noise_std: float = 3.1e-3
    angular_velocity_bias: list[float] = _values(0.002, -0.0015, 0.001)
    angular_velocity_bias_random_walk: float = 3.9e-6
    angular_velocity_resolution: float = 2.7e-8
    linear_acceleration_noise_std: float = 0.0195
    linear_acceleration_bias: list[float] = _values(0.02, -0.015, 0.03)
    linear_acceleration_resolution: float = 1.9e-7

    def pose_in_body(self) -> RigidTransform:
        """X_BS, the IMU frame S in its body B."""
        check_vector(self.position_in_body, 3, "imu.position_in_body")
        check_vector(self.rpy_in_body, 3, "imu.rpy_in_body")
        return RigidTransform(RollPitchYaw(self.rpy_in_body), np.asarray(self.position_in_body, float))

    def validate(self) -> None:
        self.pose_in_body()
        for name in ("orientation_noise_std", "angular_velocity_noise_std", "angular_velocity_bias_random_walk",
                     "angular_velocity_resolution", "linear_acceleration_noise_std",
                     "linear_acceleration_resolution"):
            check_nonnegative(getattr(self, name), f"imu.{name}")
        for name in ("orientation_bias_rpy", "angular_velocity_bias", "linear_acceleration_bias"):
            check_vector(getattr(self, name), 3, f"imu.{name}")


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


class ImuMeasurement(SampledNoiseSystem):
    """The station's ``imu`` reading from the ideal IMU signals.

    Readings (sample k, frame S = the IMU frame):
      - orientation: R_meas = exp([σ_R n_k]x) R_bias R_WS, as a quaternion [w, x, y, z]
        with w >= 0 (R_bias from ``orientation_bias_rpy``; the error rotation is on the
        world side, as an AHRS attitude error),
      - angular velocity ω_S: Q(ω + b_ω,k + σ_ω n_k) [rad/s] (Drake's ``Gyroscope``), the
        bias a random walk b_ω,k+1 = b_ω,k + K √T m_k from b_ω,0 = ``angular_velocity_bias``
        (m_k from its own noise stream),
      - linear acceleration (specific force a − g, +9.81 up at rest) f_S:
        Q(f + b_f + σ_f n_k) [m/s²] (Drake's ``Accelerometer``).

    State: the sample counter k and the gyro bias b_ω,k (3, `gyro_bias`).

    Input ports:
      - ``orientation`` (4): ideal quaternion wxyz of S in world (`ImuOrientationSensor`).
      - ``angular_velocity`` (3): ideal ω_WS expressed in S (Gyroscope ``measurement``).
      - ``linear_acceleration`` (3): ideal specific force in S (Accelerometer ``measurement``).
    Output ports:
      - ``imu`` (10): [quaternion wxyz (4); angular velocity (3) rad/s; linear
        acceleration (3) m/s²].
    """

    def __init__(self, config: ImuConfig, sample_period: float = 1e-3, seed: int = 0,
                 stream: int = NOISE_STREAMS["imu"], update_kind: str = "discrete",
                 bias_walk_stream: int = NOISE_STREAMS["imu_gyro_bias_walk"]):
        super().__init__(sample_period, seed, stream, update_kind)
        config.validate()
        self._config = config
        self._R_bias_matrix = np.ascontiguousarray(RollPitchYaw(config.orientation_bias_rpy).ToRotationMatrix().matrix())
        self._has_bias_rotation = bool(np.any(np.asarray(config.orientation_bias_rpy) != 0))
        self._std = np.concatenate([np.full(3, config.orientation_noise_std),
                                    np.full(3, config.angular_velocity_noise_std),
                                    np.full(3, config.linear_acceleration_noise_std)])
        self._noisy = bool(np.any(self._std > 0))
        self._bias_walk_step = config.angular_velocity_bias_random_walk * math.sqrt(self.sample_period)
        self._bias_walk_stream = int(bias_walk_stream)
        self._f_bias = np.asarray(config.linear_acceleration_bias, float)
        self._quantize_rates = Quantizer(np.concatenate([np.full(3, config.angular_velocity_resolution),
                                                         np.full(3, config.linear_acceleration_resolution)]))
        self._gyro_bias_index = self.DeclareDiscreteState(BasicVector(np.asarray(config.angular_velocity_bias, float)))
        self._orientation = self.DeclareVectorInputPort("orientation", 4)
        self._angular_velocity = self.DeclareVectorInputPort("angular_velocity", 3)
        self._linear_acceleration = self.DeclareVectorInputPort("linear_acceleration", 3)
        self.DeclareVectorOutputPort("imu", 10, self._calc_imu, prerequisites_of_calc=self._reading_prerequisites())

    def gyro_bias(self, context) -> np.ndarray:
        """b_ω,k, the gyro bias of the sample the output shows (in S, rad/s)."""
        return context.get_discrete_state(self._gyro_bias_index).get_value().copy()

    def _store_sample(self, context, discrete_values) -> None:
        if self._bias_walk_step > 0:
            walk = standard_normal_samples(self.noise_seed(context), self._bias_walk_stream,
                                           self.sample_index(context), 3)
            discrete_values.get_mutable_vector(self._gyro_bias_index).SetFromVector(
                self.gyro_bias(context) + self._bias_walk_step * walk)

    def _calc_imu(self, context, output):
        wxyz = self._orientation.Eval(context)
        noise = self._normals(context, 9) * self._std if self._noisy else None
        reading = np.empty(10)
        if self._has_bias_rotation or (noise is not None and np.any(noise[0:3])):
            _core.perturbed_orientation(wxyz, self._R_bias_matrix,
                                        noise[0:3] if noise is not None else _NO_ROTATION, reading[0:4])
        else:
            reading[0:4] = wxyz if wxyz[0] >= 0 else -wxyz
        gyro_bias = context.get_discrete_state(self._gyro_bias_index).get_value()
        rates = np.concatenate([self._angular_velocity.Eval(context) + gyro_bias,
                                self._linear_acceleration.Eval(context) + self._f_bias])
        if noise is not None:
            rates = rates + noise[3:9]
        reading[4:10] = self._quantize_rates(rates)
        output.SetFromVector(reading)
