// The feet's ground-reaction wrenches from contact forces (hid_drake/systems/foot_wrench_sensor.py).
#pragma once

#include <cstddef>

namespace hid_drake {

// For k contact forces f_W (k x 3, row-major, on the foot `owner[i]`) applied at points p_W
// (k x 3) with extra moments m_W (k x 3, zero for point contacts), and c sole frames S with
// rotations R_WS (c x 3 x 3, row-major) and origins p_WS (c x 3): writes per sole
// [R_SW sum f; R_SW sum ((p - p_WS) x f + m)] into out (6c). owner[i] outside [0, c) is a
// programming error the caller excludes.
void SoleWrenches(size_t num_forces, const int* owner, const double* forces, const double* points,
                  const double* moments, size_t num_soles, const double* rotations,
                  const double* origins, double* out);

}  // namespace hid_drake
