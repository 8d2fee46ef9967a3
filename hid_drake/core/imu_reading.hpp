// The IMU's orientation reading (hid_drake/systems/imu.py, ImuMeasurement).
#pragma once

namespace hid_drake {

// R_meas = exp([theta]x) R_bias R(q) as a unit quaternion [w, x, y, z] with w >= 0, from the
// ideal orientation q = [w, x, y, z] (normalised here; nonzero), the bias rotation R_bias
// (3 x 3 row-major) and the rotation-vector noise theta (3).
void PerturbedOrientation(const double* wxyz, const double* bias_rotation,
                          const double* rotation_noise, double* out_wxyz);

}  // namespace hid_drake
