#include "contact_wrench.hpp"

namespace hid_drake {

void SoleWrenches(size_t num_forces, const int* owner, const double* forces, const double* points,
                  const double* moments, size_t num_soles, const double* rotations,
                  const double* origins, double* out) {
  for (size_t s = 0; s < 6 * num_soles; ++s) out[s] = 0.0;
  // world-frame sums about each sole origin, in out's slots
  for (size_t i = 0; i < num_forces; ++i) {
    const size_t s = static_cast<size_t>(owner[i]);
    const double* f = forces + 3 * i;
    const double* m = moments + 3 * i;
    const double r[3] = {points[3 * i] - origins[3 * s], points[3 * i + 1] - origins[3 * s + 1],
                         points[3 * i + 2] - origins[3 * s + 2]};
    double* wrench = out + 6 * s;
    wrench[0] += f[0];
    wrench[1] += f[1];
    wrench[2] += f[2];
    wrench[3] += r[1] * f[2] - r[2] * f[1] + m[0];
    wrench[4] += r[2] * f[0] - r[0] * f[2] + m[1];
    wrench[5] += r[0] * f[1] - r[1] * f[0] + m[2];
  }
  // expressed in S: R_SW = R_WS^T
  for (size_t s = 0; s < num_soles; ++s) {
    const double* R = rotations + 9 * s;
    double* wrench = out + 6 * s;
    for (int part = 0; part < 2; ++part) {
      const double w[3] = {wrench[3 * part], wrench[3 * part + 1], wrench[3 * part + 2]};
      for (int row = 0; row < 3; ++row) {
        wrench[3 * part + row] = R[row] * w[0] + R[3 + row] * w[1] + R[6 + row] * w[2];
      }
    }
  }
}

}  // namespace hid_drake
