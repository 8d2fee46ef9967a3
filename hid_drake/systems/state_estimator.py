"""Floating-base state estimation from the robot's sensors (Herzog et al., ICRA 2014, Sect. III).

The controller needs the full state [q; v] of its plant model, but the robot measures only
joint positions and velocities, the pelvis IMU (gyro, accelerometer and an AHRS
orientation) and the foot F/T sensors.  The floating base's pose and velocity must be
estimated.  Two estimators:

``kind = "paper"`` (Sect. III-C: "We just integrated the acceleration readings to get the
base velocity and position, using a decay term to damp velocities"; the orientation and
angular velocity are the IMU's AHRS orientation and raw gyro, as on the paper's robot):

    a_k = R_WS f_S,k + g − ω × (ω × p_BS)          world-frame base acceleration
    v_k = exp(−Δt / τ_d) v_{k−1} + Δt a_k           (exact step of v̇ = a − v / τ_d)
    p_k = p_{k−1} + Δt v_k

The decay bounds the velocity error from accelerometer bias and gravity leakage through
orientation error (steady state |b| τ_d) but also bleeds off true velocity; the position
is never corrected, so it drifts.

``kind = "leg_kinematics"`` (the default).  Orientation: the attitude filter of
`hid_drake.systems.attitude_filter` (Mahony et al. 2008's explicit complementary filter
with gyro-bias estimation): the gyro integrated, corrected in roll and pitch by the
accelerometer's gravity direction with the base's acceleration removed as the legs see
it, and in yaw by the orientation of each stance foot, latched at its touch-down,
through the leg kinematics; the angular velocity is R̂ (ω_gyro − b̂).  The gravity
direction: the velocity fusion below integrates R̂ f + g and the legs correct it every
tick; a tilt error θ of R̂ makes that integrated acceleration wrong by |g| θ × e_z, which
the legs' corrections take out again.  Their rate, low-passed (c̄, time constant
``acceleration_filter_time_constant``), so measures the tilt: f̄ = R̂ᵀ(−g − c̄) is the
specific force the accelerometer would read with the base at rest, the attitude filter's
gravity measurement while a foot stands and |c̄| ≤ ``accelerometer_gate`` (above it the
legs and the accelerometer disagree: a support that accelerates the feet, a slipping
foot).  Unlike the accelerometer's own reading, f̄ holds while the base accelerates
(steps, pushes) and averages the actuators' vibration (on the full chain the pelvis
vibrates at ~0.15 m/s², so a per-sample gate on | |f| − |g| | left the roll-pitch loop
open most of the time and the turn-on gyro bias tilted the estimate by ~1° over four
steps).  The AHRS orientation of the IMU is not used (only to start without a
known initial state).  Position and velocity, with that orientation: a complementary
filter in the spirit of the stack-of-tasks base estimator (Flayols et al., Humanoids 2017)
fusing the IMU with the leg kinematics of the feet in contact (the sole-velocity-is-zero
measurement of Bloesch et al. 2012, without their EKF):

    v⁻ = v_{k−1} + Δt a_k                              inertial prediction
    v_kin,i = −(ω_f × r_i + R̂ J_i,q q̇_j)              sole i at rest (J_i v = 0; the sole
                                                         Jacobian's base-linear block is I,
                                                         checked at construction)
    w⁻ = α w_{k−1} + (1 − α) v⁻                        the estimate through the joint-
    δ = (1 − e^{−Δt/τ_v}) (mean_stance v_kin,i − w⁻)      velocity filter, α = e^{−Δt/τ_f}
    v_k = v⁻ + δ,   w_k = w⁻ + (1 − α) δ
    p⁻ = p_{k−1} + Δt v_k
    p_kin,i = p_i^latched − r_i(q)                     r_i: sole position relative to the
                                                         base origin, world frame
    p_k = p⁻ + (1 − e^{−Δt/τ_p}) (mean_stance p_kin,i − p⁻)

i.e. the accelerometer gives the high-frequency part, the legs the low-frequency part
(time constants τ_v, τ_p).  The joint velocities q̇_j come from filtered differentiation
(a first-order low-pass of time constant τ_f, `JointEncoders`), so v_kin lags the true
velocity by ~τ_f; comparing it with the estimate passed through the same filter (w, and
ω_f = the gyro through it) instead of with v itself removes the lag bias τ_f a of a plain
blend (in the 100 N push test: 30 -> 4.5 mm/s maximum error).  τ_f =
``joint_velocity_filter_time_constant`` must equal the sensors' (0 for measured or ideal
joint velocities: then w = v⁻ and ω_f = ω).  p_i^latched is the sole position estimated
at touch-down (p⁻ + r_i at the tick foot i enters contact), so the base position is
anchored to the stance feet.  With no foot in contact both fall back to inertial
integration (status ``NO_STANCE_FOOT``).

Standing calibration (leg_kinematics with a known ``initial_state``: the robot standing
still at it): the first ``standing_calibration_time`` of readings (0.5 s) calibrate the
IMU: the mean gyro reading starts the gyro-bias estimate (the rotation the uncalibrated
gyro integrated meanwhile is taken back out), and the mean of f − R_0ᵀ(−g) is the
accelerometer's bias, subtracted from f from then on.  Without it, an accelerometer bias
b_a tilts any levelling by |b_a| / |g| (0.15° for the IMU's 2-3 mg), and the base
position through the legs by ~0.8 m times that; meanwhile no accelerometer correction is
made.  A mean gyro reading beyond ``max_gyro_bias``, an accelerometer bias above
``accelerometer_gate`` or gyro readings spread over 0.02 rad/s say the robot was not
standing still: nothing is calibrated.

Contact (both kinds, the ``contact_state`` output): from each foot's F/T normal force f_z
(sole frame) with hysteresis: contact begins when f_z > contact_force_on and ends when
f_z < contact_force_off; in between it keeps its previous value.

Assumptions (leg_kinematics):
- the sole origin of a foot in contact does not move (no slip, no rolling about the
  sole origin); a foot that slips biases the velocity towards the foot's velocity,
- flat ground is NOT needed: the anchor is the 3-D sole position latched at touch-down;
  the height of the world origin is set once, at initialisation,
- a stance foot does not turn about the vertical either: its yaw latched at touch-down
  measures the base's yaw through the legs (its roll and pitch are not used, so a foot
  that rolls flat or a tilting support does not tilt the estimate); a sole whose yaw
  rate (gyro + legs) exceeds ``sole_turn_rate`` is re-latched instead (a turning
  support, a slipping foot); the feet do not accelerate in the world while their
  kinematics level the accelerometer (a support accelerating them by a below
  ``accelerometer_gate`` tilts the estimate by up to a/|g|; above it the levelling
  stops),
- the kinematic model (link lengths, joint zero offsets) is exact; mass errors do not
  matter (only kinematics are used),
- the angular-acceleration term α × p_BS of the lever arm from the IMU to the base origin
  is neglected (zero for the default IMU at the pelvis origin),
- a latched foot position (yaw) carries the position (yaw) error of the touch-down tick
  (leg odometry drifts only through touch-downs).

Timing: the update runs every ``update_period`` T at t = k T and the outputs read the state
(sample and hold).  With Drake's default discrete plant (sampled output ports) the plant
steps before the discrete updates of the same time, so the update at t_k reads the
readings of x_{k+1} and a controller updating at t_{k+1} uses that estimate: one tick of
latency, as on the robot (read, estimate, compute, send).  Every update is taken to read a
new sample (Δt = T); the initialization event reads sample 0 (with that plant: the state
before the first step, zero contact force and zero acceleration).  With a plant without
sampled ports the update at t = 0 reads sample 0 a second time (one extra Δt of
integration at rest).  The accelerometer integration v_{k+1} = v_k + Δt a with the
sample of x_{k+1} matches the sampled plant's acceleration ((v_{k+1} − v_k) / h)
exactly, and is backward Euler for a real accelerometer.
"""

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, ValueProducer

from hid_drake.systems.attitude_filter import (
    AttitudeGains,
    attitude_update,
    cross as _cross,
    quaternion_product,
    rotation_exp,
)
from hid_drake.systems.state_estimator_config import (
    ESTIMATOR_KINDS,
    EstimatorStatus,
    FusionGains,
    StateEstimatorConfig,
    load_estimator_config,
)
from hid_drake.systems.state_estimator_layout import estimator_layout

#: rad/s, the largest spread of the gyro (three axes) standing still: noise 5.4e-3; a push 0.05-0.2
_STILL_GYRO_STD = 0.02

__all__ = ["EstimatorStatus", "ESTIMATOR_KINDS", "StateEstimatorConfig", "load_estimator_config",
           "StateEstimator", "quaternion_product"]


@dataclass(frozen=True)
class _Readings:
    """One sample's readings, turned into base-frame quantities (the ``readings`` cache entry)."""
    valid: bool
    joint_positions: np.ndarray = None
    joint_velocities: np.ndarray = None
    quaternion_WB: np.ndarray = None       # wxyz of the base in world, the IMU's AHRS channel
    gyro_B: np.ndarray = None              # the gyro reading ω_WS, expressed in B
    specific_force_B: np.ndarray = None    # the accelerometer reading f_S, expressed in B
    normal_forces: np.ndarray = None       # f_z per contact (sole frame)


@dataclass(frozen=True)
class _FootKinematics:
    """Per contact, from the joint readings alone, in the base frame B: the sole position
    relative to the base origin r_B,i (c, 3), the sole velocity from the joint velocities
    u_B,i = J_i,q q̇ (c, 3), its angular velocity from the joint velocities ω_BF,i (c, 3)
    and the sole orientation R_BF,i (c, 3, 3)."""
    relative_positions: np.ndarray
    joint_velocities: np.ndarray
    orientations: np.ndarray
    angular_velocities: np.ndarray


class StateEstimator(LeafSystem):
    """Floating-base state estimator: sensor readings -> [q; v] of the controller's plant.

    See the module docstring for the two estimators (``kind`` "paper", Sect. III-C, and
    "leg_kinematics", the default) and their assumptions.

    Input ports:
      - ``joint_position`` (n) [rad], actuator order (plant.GetJointActuatorIndices()).
      - ``joint_velocity`` (n) [rad/s], actuator order.
      - ``imu`` (10): [quaternion wxyz of the IMU frame S in world (4); ω_WS in S (3)
        rad/s; specific force a − g at S in S (3) m/s²].
      - ``foot_wrenches`` (6 c): per contact [f (3) N; m (3) N m] in the sole frame.
    Output ports (all read discrete state, updated every ``update_period``):
      - ``estimated_state`` (nq + nv): [q; v] in the plant's own layout: the floating
        joint's quaternion (wxyz) and translation at its position start, its [ω_WB; v_WBo]
        (world frame) at its velocity start, each joint at its position/velocity start.
      - ``contact_state`` (c): 1 where contact i is in contact (F/T hysteresis), else 0.
      - ``estimator_status`` (1): `EstimatorStatus` of the last update.
      - ``gyro_bias_estimate`` (3) [rad/s]: b̂, the attitude filter's gyro-bias estimate
        in the base frame B (leg_kinematics; zero for paper).

    Args:
        plant: the controller's finalized MultibodyPlant (only its kinematics are used):
            one floating body on a quaternion floating joint, every other joint actuated
            with one dof.
        contacts: ContactSpec sequence (``name``, ``frame`` = the sole frame), the robot's
            contact order (that of ``foot_wrenches`` and ``contact_state``).
        config: `StateEstimatorConfig` (default: leg_kinematics, 1 kHz).
        imu_pose_in_base: X_BS, the IMU frame in the floating-base body (default identity).
        initial_state: the robot's known initial [q; v] (nq + nv).  Given: the first
            estimate takes its base position and base linear velocity, and (leg_kinematics)
            its base orientation; the joints and the angular velocity always come from the
            first reading.  Not given: the orientation is the IMU's AHRS reading, the
            world frame is put at the mean of the stance soles (x, y, z = 0), and the
            base velocity from the leg kinematics (paper: 0).
        initial_contact_state: (c,) contact flags of the first sample.  Not given: from
            the first F/T reading, f_z > (on + off) / 2.  (A discrete plant's sampled
            contact results are zero before its first step, so give this when starting
            from a known standing state.)

    Initialization: an initialization event computes the first estimate from the first
    reading (never zeros).  If that reading is invalid the output is ``initial_state``
    (or the plant's default state) with status INVALID_INPUT, and the first valid reading
    initializes.  The kinematic scratch context of ``plant`` lives in a cache entry of
    each Context (as Drake's InverseDynamics keeps its plant context), never on self.

    Raises ValueError at construction for a plant of another structure, unknown contact
    frames, a bad config, or an initial state/contact vector of the wrong size or not
    finite.
    """

    def __init__(self, plant: MultibodyPlant, contacts: Sequence, config: StateEstimatorConfig | None = None,
                 *, imu_pose_in_base: RigidTransform | None = None, initial_state=None,
                 initial_contact_state=None):
        super().__init__()
        config = StateEstimatorConfig() if config is None else config
        config.validate()
        if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
            raise ValueError("StateEstimator: plant must be a finalized MultibodyPlant")
        self._plant = plant
        self._config = config
        self._period = float(config.update_period)
        self._gains = FusionGains.of(config)
        self._attitude_gains = AttitudeGains(config.attitude_accelerometer_gain, config.attitude_kinematic_gain,
                                             config.gyro_bias_gain, config.max_gyro_bias,
                                             config.accelerometer_gate)
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        layout = estimator_layout(plant, contacts)
        self._base_body, self._floating_joint = layout.base_body, layout.floating_joint
        self._q_quaternion, self._q_base_position = layout.q_quaternion, layout.q_base_position
        self._v_base_angular, self._v_base_linear = layout.v_base_angular, layout.v_base_linear
        self._joint_q, self._joint_v = layout.joint_q, layout.joint_v
        # the same rows in x = [q; v]
        self._x_quaternion, self._x_base_position, self._x_joint_q = self._q_quaternion, self._q_base_position, self._joint_q
        nq = self._nq
        self._x_base_angular, self._x_base_linear = nq + self._v_base_angular, nq + self._v_base_linear
        self._x_joint_v = nq + self._joint_v
        self._contact_names, self._contact_frames = layout.contact_names, layout.contact_frames
        c, n = len(self._contact_frames), len(self._joint_q)
        self._gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        self._gravity_magnitude = float(np.linalg.norm(self._gravity))
        X_BS = RigidTransform() if imu_pose_in_base is None else imu_pose_in_base
        q_BS = X_BS.rotation().ToQuaternion().wxyz()
        # q_WB = q_WS ⊗ q_SB (None: S is aligned with B)
        self._q_SB = None if np.allclose(np.abs(q_BS[0]), 1.0, rtol=0.0, atol=1e-15) else \
            q_BS * np.array([1.0, -1.0, -1.0, -1.0])
        self._R_BS = X_BS.rotation().matrix()
        self._p_BS = np.asarray(X_BS.translation(), dtype=float)
        self._imu_offset = bool(np.any(self._p_BS != 0))

        default_context = plant.CreateDefaultContext()
        self._default_q = plant.GetPositions(default_context).copy()
        self._default_x = plant.GetPositionsAndVelocities(default_context).copy()
        self._initial_state = None
        if initial_state is not None:
            x0 = np.asarray(initial_state, dtype=float).reshape(-1)
            if x0.shape != (self._nq + self._nv,) or not np.all(np.isfinite(x0)):
                raise ValueError(f"StateEstimator: initial_state must be {self._nq + self._nv} finite values")
            self._initial_state = x0
        self._initial_contacts = None
        if initial_contact_state is not None:
            flags = np.asarray(initial_contact_state, dtype=float).reshape(-1)
            if flags.shape != (c,) or not np.all((flags == 0) | (flags == 1)):
                raise ValueError(f"StateEstimator: initial_contact_state must be {c} values, each 0 or 1")
            self._initial_contacts = flags

        self._joint_position_port = self.DeclareVectorInputPort("joint_position", n)
        self._joint_velocity_port = self.DeclareVectorInputPort("joint_velocity", n)
        self._imu_port = self.DeclareVectorInputPort("imu", 10)
        self._wrench_port = self.DeclareVectorInputPort("foot_wrenches", 6 * c)

        fallback = self._initial_state if self._initial_state is not None else self._default_x
        self._estimate_index = self.DeclareDiscreteState(BasicVector(fallback.copy()))
        self._contact_index = self.DeclareDiscreteState(
            BasicVector(self._initial_contacts.copy() if self._initial_contacts is not None else np.zeros(c)))
        self._status_index = self.DeclareDiscreteState(BasicVector([float(EstimatorStatus.INVALID_INPUT)]))
        self._bias_index = self.DeclareDiscreteState(BasicVector(np.zeros(3)))
        # [latched sole positions (3 c) world; latched sole orientations R_WF (9 c, row-major);
        #  ω_f (3); w (3); c̄, the low-passed rate of the legs' velocity corrections (3);
        #  low-passed yaw rate of each sole (c); initialized (0/1); the standing calibration's
        #  sums of gyro (3) and accelerometer (3), ticks (1), accelerometer bias (3), Σ|gyro|² (1)]
        self._internal_index = self.DeclareDiscreteState(BasicVector(np.zeros(13 * c + 21)))
        self._latched = slice(0, 3 * c)
        self._latched_orientation = slice(3 * c, 12 * c)
        self._lagged_omega = slice(12 * c, 12 * c + 3)
        self._lagged_velocity = slice(12 * c + 3, 12 * c + 6)
        self._velocity_innovation = slice(12 * c + 6, 12 * c + 9)
        self._sole_yaw_rates = slice(12 * c + 9, 13 * c + 9)
        self._initialized = 13 * c + 9
        self._gyro_sum = slice(13 * c + 10, 13 * c + 13)
        self._force_sum = slice(13 * c + 13, 13 * c + 16)
        self._calibration_count = 13 * c + 16
        self._accelerometer_bias = slice(13 * c + 17, 13 * c + 20)
        self._gyro_square_sum = 13 * c + 20
        # the standing calibration (leg_kinematics with a known initial state): its ticks
        # and the specific force at rest in the initial orientation, R_0ᵀ(−g)
        self._calibration_ticks = 0
        if self._initial_state is not None and config.kind == "leg_kinematics":
            self._calibration_ticks = int(round(config.standing_calibration_time / self._period))
            R_0 = RotationMatrix(Quaternion(self._initial_state[self._q_quaternion]
                                            / np.linalg.norm(self._initial_state[self._q_quaternion]))).matrix()
            self._resting_specific_force_B = R_0.T @ (-self._gravity)

        self._readings_cache = self.DeclareCacheEntry(
            "readings", ValueProducer(allocate=lambda: AbstractValue.Make(_Readings(False)),
                                      calc=self._calc_readings),
            prerequisites_of_calc={self.all_input_ports_ticket()})
        self._scratch_cache = self.DeclareCacheEntry(
            "kinematics plant context",
            ValueProducer(allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                          calc=self._calc_scratch_context),
            prerequisites_of_calc={self._readings_cache.ticket()})
        self._feet_cache = self.DeclareCacheEntry(
            "foot kinematics",
            ValueProducer(allocate=lambda: AbstractValue.Make(
                _FootKinematics(np.zeros((c, 3)), np.zeros((c, 3)), np.zeros((c, 3, 3)), np.zeros((c, 3)))),
                calc=self._calc_foot_kinematics),
            prerequisites_of_calc={self._scratch_cache.ticket()})

        self.DeclareStateOutputPort("estimated_state", self._estimate_index)
        self.DeclareStateOutputPort("contact_state", self._contact_index)
        self.DeclareStateOutputPort("estimator_status", self._status_index)
        self.DeclareStateOutputPort("gyro_bias_estimate", self._bias_index)
        self.DeclareInitializationDiscreteUpdateEvent(self._on_initialization)
        # Offset 0, as the plant and the controller (the same event times k T).
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._on_update)

    # ------------------------------------------------------------------ public
    @property
    def config(self) -> StateEstimatorConfig:
        return self._config

    @property
    def contact_names(self) -> tuple[str, ...]:
        return self._contact_names

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    # ------------------------------------------------------------ construction
    # ------------------------------------------------------------ cache entries
    def _calc_readings(self, context, value) -> None:
        qj = self._joint_position_port.Eval(context)
        vj = self._joint_velocity_port.Eval(context)
        imu = self._imu_port.Eval(context)
        wrenches = self._wrench_port.Eval(context)
        quaternion = imu[0:4]
        norm = math.sqrt(float(quaternion @ quaternion))
        finite = bool(np.isfinite(qj).all() and np.isfinite(vj).all() and np.isfinite(imu).all()
                      and np.isfinite(wrenches).all())
        if not finite or abs(norm - 1.0) > self._config.max_quaternion_norm_error:
            value.set_value(_Readings(False))
            return
        q_WS = quaternion / norm
        q_WB = q_WS if self._q_SB is None else quaternion_product(q_WS, self._q_SB)
        value.set_value(_Readings(True, qj.copy(), vj.copy(), q_WB, self._R_BS @ imu[4:7], self._R_BS @ imu[7:10],
                                  wrenches[2::6].copy()))

    def _calc_scratch_context(self, context, value) -> None:
        """The controller plant at the joint readings, the base at the world origin with
        the identity orientation and zero velocity (world frame = base frame: only the
        legs' kinematics relative to the base are needed).  Left unchanged for invalid
        readings (they are never used then)."""
        readings = self._readings_cache.Eval(context)
        if not readings.valid:
            return
        scratch = value.get_mutable_value()
        q = self._default_q.copy()
        q[self._q_quaternion] = (1.0, 0.0, 0.0, 0.0)
        q[self._q_base_position] = 0.0
        q[self._joint_q] = readings.joint_positions
        v = np.zeros(self._nv)
        v[self._joint_v] = readings.joint_velocities
        self._plant.SetPositionsAndVelocities(scratch, np.concatenate([q, v]))

    def _calc_foot_kinematics(self, context, value) -> None:
        """r_B,i, u_B,i and R_BF,i from the scratch context (the base at rest at the
        identity pose).  The sole velocity in the world is J_i,v v_base + ω × r_i + R u_B,i
        with J_i,v = I (checked at construction)."""
        scratch = self._scratch_cache.Eval(context)
        c = len(self._contact_frames)
        relative = np.empty((c, 3))
        joint_velocities = np.empty((c, 3))
        orientations = np.empty((c, 3, 3))
        angular = np.empty((c, 3))
        for i, frame in enumerate(self._contact_frames):  # one entry per foot, not per joint
            X_BF = frame.CalcPoseInWorld(scratch)
            relative[i] = X_BF.translation()
            orientations[i] = X_BF.rotation().matrix()
            V_BF = frame.CalcSpatialVelocityInWorld(scratch)
            joint_velocities[i], angular[i] = V_BF.translational(), V_BF.rotational()
        value.set_value(_FootKinematics(relative, joint_velocities, orientations, angular))

    # ------------------------------------------------------------------ events
    def _assemble(self, readings: _Readings, quaternion_WB, angular_velocity_W, base_position,
                  base_velocity) -> np.ndarray:
        x = np.empty(self._nq + self._nv)
        x[self._x_quaternion] = quaternion_WB
        x[self._x_base_position] = base_position
        x[self._x_joint_q] = readings.joint_positions
        x[self._x_base_angular] = angular_velocity_W
        x[self._x_base_linear] = base_velocity
        x[self._x_joint_v] = readings.joint_velocities
        return x

    def _acceleration_W(self, R_WB: np.ndarray, specific_force_B: np.ndarray, angular_velocity_W) -> np.ndarray:
        """a_WBo = R_WB f_B + g − ω × (ω × p_BoS) (the α × p_BoS term neglected)."""
        acceleration = R_WB @ specific_force_B + self._gravity
        if self._imu_offset:
            acceleration = acceleration - _cross(angular_velocity_W, _cross(angular_velocity_W, R_WB @ self._p_BS))
        return acceleration

    def _initialize_from(self, context, readings: _Readings, discrete_state) -> None:
        cfg = self._config
        if self._initial_contacts is not None:
            contact = self._initial_contacts.copy()
        else:
            contact = (readings.normal_forces > 0.5 * (cfg.contact_force_on + cfg.contact_force_off)).astype(float)
        feet = self._feet_cache.Eval(context)
        stance = contact > 0.5
        quaternion = readings.quaternion_WB
        if self._initial_state is not None and cfg.kind == "leg_kinematics":
            quaternion = self._initial_state[self._x_quaternion]
            quaternion = quaternion / np.linalg.norm(quaternion)
        R_WB = RotationMatrix(Quaternion(quaternion)).matrix()
        omega = R_WB @ readings.gyro_B
        relative = feet.relative_positions @ R_WB.T            # r_i in world
        if self._initial_state is not None:
            base_position = self._initial_state[self._x_base_position]
            base_velocity = self._initial_state[self._x_base_linear]
        else:
            anchor = stance if stance.any() else np.ones_like(stance)
            base_position = -relative[anchor].mean(axis=0)
            if cfg.kind == "leg_kinematics" and stance.any():
                base_velocity = self._kinematic_velocities(R_WB, omega, relative, feet)[stance].mean(axis=0)
            else:
                base_velocity = np.zeros(3)
        internal = discrete_state.get_mutable_value(self._internal_index)
        internal[self._latched] = (base_position + relative).ravel()
        internal[self._latched_orientation] = (R_WB @ feet.orientations).ravel()
        internal[self._lagged_omega] = omega
        internal[self._lagged_velocity] = base_velocity
        internal[self._velocity_innovation] = 0.0
        internal[self._sole_yaw_rates] = 0.0
        internal[self._gyro_sum] = internal[self._force_sum] = internal[self._accelerometer_bias] = 0.0
        internal[self._calibration_count] = 0.0
        internal[self._gyro_square_sum] = 0.0
        internal[self._initialized] = 1.0
        discrete_state.get_mutable_value(self._estimate_index)[:] = self._assemble(
            readings, quaternion, omega, base_position, base_velocity)
        discrete_state.get_mutable_value(self._bias_index)[:] = 0.0
        discrete_state.get_mutable_value(self._contact_index)[:] = contact
        discrete_state.get_mutable_value(self._status_index)[0] = float(EstimatorStatus.OK)

    @staticmethod
    def _kinematic_velocities(R_WB, omega_W, relative_W, feet: _FootKinematics) -> np.ndarray:
        """v_kin,i = −(ω × r_i + R_WB u_B,i) (c, 3): the base velocity that keeps sole i still."""
        return -(_cross(omega_W, relative_W) + feet.joint_velocities @ R_WB.T)

    def _calibrate(self, internal, readings: _Readings, R_WB, bias):
        """One tick of the standing calibration (module docstring): the readings summed; at
        its last tick the gyro bias is the mean gyro reading, the accelerometer bias the
        mean of f − R_0ᵀ(−g), and the rotation the uncalibrated gyro integrated meanwhile,
        b̂ N T about the base axes, is taken back out of R̂; a mean gyro reading beyond
        ±max_gyro_bias, an accelerometer bias above accelerometer_gate or gyro readings
        spread over _STILL_GYRO_STD (a push: the means of its acceleration and deceleration
        cancel, its rotation's spread does not) say the robot was not still: no calibration.
        Returns (R̂, b̂)."""
        internal[self._gyro_sum] += readings.gyro_B
        internal[self._gyro_square_sum] += float(readings.gyro_B @ readings.gyro_B)
        internal[self._force_sum] += readings.specific_force_B
        internal[self._calibration_count] += 1
        ticks = self._calibration_ticks
        if internal[self._calibration_count] < ticks:
            return R_WB, bias
        mean_gyro = internal[self._gyro_sum] / ticks
        accelerometer_bias = internal[self._force_sum] / ticks - self._resting_specific_force_B
        gyro_variance = internal[self._gyro_square_sum] / ticks - float(mean_gyro @ mean_gyro)
        if (np.any(np.abs(mean_gyro) > self._config.max_gyro_bias)
                or float(accelerometer_bias @ accelerometer_bias) > self._config.accelerometer_gate ** 2
                or gyro_variance > _STILL_GYRO_STD ** 2):
            return R_WB, bias   # it was not standing still at the initial state
        internal[self._accelerometer_bias] = accelerometer_bias
        internal[self._velocity_innovation] = 0.0   # the legs' corrections of that bias, now removed
        return R_WB @ rotation_exp(-mean_gyro * (ticks * self._period)), mean_gyro.copy()

    def _on_initialization(self, context, discrete_state):
        readings = self._readings_cache.Eval(context)
        if readings.valid:
            self._initialize_from(context, readings, discrete_state)
        else:
            discrete_state.get_mutable_value(self._status_index)[0] = float(EstimatorStatus.INVALID_INPUT)
        return EventStatus.Succeeded()

    def _on_update(self, context, discrete_state):
        readings = self._readings_cache.Eval(context)
        internal = discrete_state.get_mutable_value(self._internal_index)
        if not readings.valid:  # hold everything; the next valid tick integrates one period
            discrete_state.get_mutable_value(self._status_index)[0] = float(EstimatorStatus.INVALID_INPUT)
            return EventStatus.Succeeded()
        if internal[self._initialized] < 0.5:
            self._initialize_from(context, readings, discrete_state)
            return EventStatus.Succeeded()
        cfg = self._config
        dt = self._period  # every update reads a new sample (see the module docstring)
        previous_contact = context.get_discrete_state(self._contact_index).get_value()
        fz = readings.normal_forces
        contact = np.where(fz > cfg.contact_force_on, 1.0,
                           np.where(fz < cfg.contact_force_off, 0.0, previous_contact))
        x = context.get_discrete_state(self._estimate_index).get_value()
        position, velocity = x[self._x_base_position], x[self._x_base_linear]
        status = EstimatorStatus.OK
        gains = self._gains
        if cfg.kind == "paper":   # the IMU's orientation and raw gyro, as the paper used them
            quaternion = readings.quaternion_WB
            R_WB = RotationMatrix(Quaternion(quaternion)).matrix()
            omega = R_WB @ readings.gyro_B
            bias = np.zeros(3)
            velocity = gains.decay * velocity + dt * self._acceleration_W(R_WB, readings.specific_force_B, omega)
            position = position + dt * velocity
        else:
            stance = contact > 0.5
            feet = self._feet_cache.Eval(context)
            latched_orientation = internal[self._latched_orientation].reshape(-1, 3, 3)   # a view
            R_previous = RotationMatrix(Quaternion(x[self._x_quaternion])).matrix()
            # a sole turning about the vertical (gyro + legs: its low-passed yaw rate above
            # sole_turn_rate: a turning support, a slipping foot) is re-latched, not trusted
            bias_previous = context.get_discrete_state(self._bias_index).get_value()
            sole_rates = (feet.angular_velocities + (readings.gyro_B - bias_previous)) @ R_previous[2]
            yaw_rates = internal[self._sole_yaw_rates]
            yaw_rates += gains.acceleration_blend * (sole_rates - yaw_rates)
            turning = np.abs(yaw_rates) > cfg.sole_turn_rate
            held = stance & (previous_contact > 0.5) & ~turning   # feet whose latched yaw is valid
            measured = latched_orientation[held] @ feet.orientations[held].transpose(0, 2, 1)
            # roll and pitch: the accelerometer's gravity direction with the base's acceleration
            # removed as the legs see it, f̄ = R̂ᵀ(−g − c̄) (c̄: the low-passed rate of the legs'
            # velocity corrections), while there is a stance foot and |c̄| is below the gate
            innovation = internal[self._velocity_innovation]
            calibrating = internal[self._calibration_count] < self._calibration_ticks
            legs_agree = (not calibrating and bool(stance.any())
                          and float(innovation @ innovation) <= cfg.accelerometer_gate ** 2)
            gravity_B = R_previous.T @ (-self._gravity - innovation)
            R_WB, bias = attitude_update(R_previous, bias_previous, readings.gyro_B, gravity_B, measured,
                                         self._attitude_gains, dt, self._gravity_magnitude, legs_agree)
            if calibrating:
                R_WB, bias = self._calibrate(internal, readings, R_WB, bias_previous)
            specific_force_B = readings.specific_force_B - internal[self._accelerometer_bias]
            quaternion = RotationMatrix(R_WB).ToQuaternion().wxyz()
            omega = R_WB @ (readings.gyro_B - bias)
            velocity = velocity + dt * self._acceleration_W(R_WB, specific_force_B, omega)
            lag = gains.lag
            lagged_omega = lag * internal[self._lagged_omega] + (1.0 - lag) * omega
            lagged_velocity = lag * internal[self._lagged_velocity] + (1.0 - lag) * velocity
            count = int(np.count_nonzero(stance))
            relative = feet.relative_positions @ R_WB.T            # r_i in world
            if count:
                weights = stance / count   # the mean over the stance feet, as one product
                # v_kin,i with the lagged ω:  −(ω_f × r_i + R_WB u_B,i)
                v_kinematic = weights @ self._kinematic_velocities(R_WB, lagged_omega, relative, feet)
                correction = gains.velocity_blend * (v_kinematic - lagged_velocity)
                correction_rate = correction / dt
                velocity = velocity + correction
                lagged_velocity = lagged_velocity + (1.0 - lag) * correction
                position = position + dt * velocity
                latched = internal[self._latched].reshape(-1, 3)   # a view: writes go to the state
                touchdown = stance & (previous_contact < 0.5)
                if touchdown.any():
                    latched[touchdown] = position + relative[touchdown]
                relatch = touchdown | (stance & turning)
                if relatch.any():
                    latched_orientation[relatch] = R_WB @ feet.orientations[relatch]
                p_kinematic = weights @ (latched - relative)
                position = position + gains.position_blend * (p_kinematic - position)
            else:
                position = position + dt * velocity
                correction_rate = 0.0
                status = EstimatorStatus.NO_STANCE_FOOT
            internal[self._lagged_omega] = lagged_omega
            internal[self._lagged_velocity] = lagged_velocity
            innovation += gains.acceleration_blend * (correction_rate - innovation)   # a view: the state
        discrete_state.get_mutable_value(self._estimate_index)[:] = self._assemble(
            readings, quaternion, omega, position, velocity)
        discrete_state.get_mutable_value(self._bias_index)[:] = bias
        discrete_state.get_mutable_value(self._contact_index)[:] = contact
        discrete_state.get_mutable_value(self._status_index)[0] = float(status)
        return EventStatus.Succeeded()
