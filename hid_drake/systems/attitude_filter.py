"""The base attitude filter of the leg-kinematics estimator: an explicit complementary
filter on SO(3) with gyro-bias estimation (Mahony, Hamel and Pflimlin, "Nonlinear
complementary filters on the special orthogonal group", IEEE TAC 2008, Eqs. 32-33),
with two kinds of direction measurement:

- the accelerometer's gravity direction (roll and pitch): at rest the specific force in
  the base frame is f_B = R_WBᵀ (−g), so u = f_B / |f_B| measures the world's up
  direction in B, predicted by û = R̂ᵀ e_z.  A horizontal acceleration a tilts u by
  a/|g|, so the caller gives f with the base's acceleration removed (the estimator:
  f̄ = R̂ᵀ(−g − c̄), c̄ the low-passed rate of the legs' velocity corrections) or switches
  this term off; it is also skipped while | |f| − |g| | exceeds the gate;
- the leg kinematics of every stance foot (yaw): a foot in contact keeps the
  orientation R_WF latched at touch-down, so with the joint readings
  R_meas,i = R_WF,i R_BF,i(q)ᵀ measures the base orientation; only the component of its
  error about the vertical is used: a foot that lands on an edge and rolls flat, or
  stands on a tilting board, would otherwise tilt the estimate with it.

One update, period Δt, gyro reading ω_y (base frame), bias estimate b̂:

    R⁻ = R̂_{k−1} exp([ω_y − b̂_{k−1}]× Δt)                            gyro integration
    σ  = k_a (u × û) + k_k ẑ ẑᵀ mean_i vee(Pa(R⁻ᵀ R_meas,i))          innovation (base frame)
    R̂_k = R⁻ exp([σ]× Δt),   b̂_k = sat(b̂_{k−1} − k_b σ Δt)            correction, bias

ẑ = û (the world vertical seen in B); Pa(M) = (M − Mᵀ)/2 and vee its axial vector (≈ the
rotation vector of R⁻ᵀ R_meas for small errors); sat clamps each bias component to
±``max_bias``.  Per axis the error e obeys ė = b̃ − k e, db̃/dt = −k_b k e: roll and
pitch with k = k_a = 2 /s and k_b = 0.5 /s a critically damped 1 rad/s loop (the
turn-on bias found in ~4 s), yaw with k = k_k = 10 /s.  An accelerometer bias b_a tilts the
estimate by |b_a| / |g| (as it tilts any accelerometer levelling: 2-3 mg, 0.15°), which
also cancels it from the estimated acceleration at rest.  Without a stance foot yaw
follows the gyro with the last bias estimate.
"""

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["AttitudeGains", "attitude_update", "rotation_exp", "rotation_error_vector", "quaternion_product",
           "cross"]


@dataclass(frozen=True)
class AttitudeGains:
    """Gains of `attitude_update`: accelerometer k_a and leg-kinematics (yaw) k_k [1/s],
    bias k_b [1/s], the bias clamp [rad/s] and the accelerometer gate [m/s²]."""
    accelerometer: float
    kinematics: float
    bias: float
    max_bias: float
    accelerometer_gate: float


def rotation_exp(rotation_vector: np.ndarray) -> np.ndarray:
    """exp([θ]×) (Rodrigues' formula), a 3x3 rotation matrix."""
    x, y, z = (float(v) for v in rotation_vector)
    angle_squared = x * x + y * y + z * z
    if angle_squared < 1e-16:   # second-order series: exact to double precision there
        a, b = 1.0, 0.5
    else:
        angle = math.sqrt(angle_squared)
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle_squared
    return np.array([[1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y],
                     [b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x],
                     [b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)]])


def rotation_error_vector(M: np.ndarray) -> np.ndarray:
    """vee(Pa(M)) = vee((M − Mᵀ)/2): sin(angle) times the axis of the rotation M."""
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def attitude_update(R_WB: np.ndarray, gyro_bias: np.ndarray, gyro_B: np.ndarray, specific_force_B: np.ndarray,
                    stance_orientations: np.ndarray, gains: AttitudeGains, dt: float,
                    gravity_magnitude: float, use_accelerometer: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """One filter update (module docstring): returns (R̂_k, b̂_k).

    R_WB: R̂_{k−1}; gyro_bias: b̂_{k−1} (base frame); gyro_B: the gyro reading ω_y in the
    base frame; specific_force_B: the accelerometer reading f in the base frame;
    stance_orientations: (m, 3, 3) the base orientations R_meas,i measured through the
    m stance feet (m = 0: none); dt: Δt [s]; gravity_magnitude: |g| [m/s²];
    use_accelerometer: False skips the accelerometer term (the base accelerates).  (R̂_k is a
    product of rotations, orthonormal to rounding; the caller stores it as a unit
    quaternion.)
    """
    R_predicted = R_WB @ rotation_exp((gyro_B - gyro_bias) * dt)
    innovation = np.zeros(3)
    fx, fy, fz = (float(v) for v in specific_force_B)
    force = math.sqrt(fx * fx + fy * fy + fz * fz)
    if (use_accelerometer and gains.accelerometer > 0 and force > 0
            and abs(force - gravity_magnitude) <= gains.accelerometer_gate):
        ux, uy, uz = R_predicted[2, 0], R_predicted[2, 1], R_predicted[2, 2]   # û = R⁻ᵀ e_z
        k = gains.accelerometer / force                                      # k_a (f / |f|) × û
        innovation += k * np.array([fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux])
    m = len(stance_orientations)
    if m:
        M = np.einsum("ji,mjk->mik", R_predicted, stance_orientations).sum(axis=0)   # Σ R⁻ᵀ R_meas,i
        up = R_predicted[2, :]                                               # ẑ = R⁻ᵀ e_z
        innovation += (gains.kinematics / m) * (rotation_error_vector(M) @ up) * up
    R_new = R_predicted @ rotation_exp(innovation * dt)
    bias = np.clip(gyro_bias - gains.bias * innovation * dt, -gains.max_bias, gains.max_bias)
    return R_new, bias


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of quaternions [w, x, y, z] (R(a ⊗ b) = R(a) R(b))."""
    aw, ax, ay, az = a.tolist()
    bw, bx, by, bz = b.tolist()
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for a (3,) and b (3,) or (m, 3) (numpy's cross costs ~15 µs per call)."""
    b = np.asarray(b)
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    ax, ay, az = float(a[0]), float(a[1]), float(a[2])
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)
