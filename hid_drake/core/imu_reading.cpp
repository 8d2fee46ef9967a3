#include "imu_reading.hpp"

#include <Eigen/Geometry>

namespace hid_drake {

void PerturbedOrientation(const double* wxyz, const double* bias_rotation,
                          const double* rotation_noise, double* out_wxyz) {
  const Eigen::Quaterniond ideal = Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized();
  const Eigen::Matrix3d bias = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(bias_rotation);
  const Eigen::Vector3d theta(rotation_noise[0], rotation_noise[1], rotation_noise[2]);
  const double angle = theta.norm();
  const Eigen::Matrix3d noise =
      angle > 0 ? Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  Eigen::Quaterniond measured(Eigen::Matrix3d(noise * bias * ideal.toRotationMatrix()));
  measured.normalize();
  const double sign = measured.w() >= 0 ? 1.0 : -1.0;
  out_wxyz[0] = sign * measured.w();
  out_wxyz[1] = sign * measured.x();
  out_wxyz[2] = sign * measured.y();
  out_wxyz[3] = sign * measured.z();
}

}  // namespace hid_drake
