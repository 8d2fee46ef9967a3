#include "hydraulics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hid_drake {
namespace {

void RequireSize(const Eigen::VectorXd& x, int n, const char* name) {
  if (x.size() != n) {
    throw std::invalid_argument(std::string("HydraulicStep: ") + name + " has " +
                                std::to_string(x.size()) + " entries, expected " +
                                std::to_string(n));
  }
  if (!x.allFinite()) throw std::invalid_argument(std::string("HydraulicStep: ") + name +
                                                  " is not finite");
}

inline double Clamp(double x, double low, double high) { return std::min(std::max(x, low), high); }

}  // namespace

HydraulicStep::HydraulicStep(const HydraulicJointArrays& joints, double period, int substeps,
                             const Eigen::MatrixXd& spool_mid, const Eigen::MatrixXd& spool_end,
                             bool velocity_implicit_output)
    : p_(joints), n_(static_cast<int>(joints.lever_arm.size())), substeps_(substeps),
      period_(period), spool_mid_(spool_mid), spool_end_(spool_end),
      implicit_output_(velocity_implicit_output) {
  if (n_ < 1) throw std::invalid_argument("HydraulicStep: no joints");
  if (!(period > 0 && std::isfinite(period))) throw std::invalid_argument("HydraulicStep: period must be > 0");
  if (substeps < 1) throw std::invalid_argument("HydraulicStep: substeps must be >= 1");
  const Eigen::VectorXd* arrays[] = {&p_.lever_arm, &p_.area_a, &p_.area_b, &p_.stroke,
                                     &p_.piston_offset, &p_.dead_volume, &p_.viscous_friction,
                                     &p_.coulomb_friction, &p_.coulomb_velocity, &p_.leakage,
                                     &p_.rated_current, &p_.flow_coefficient, &p_.null_leakage,
                                     &p_.transition_pressure};
  const char* names[] = {"lever_arm", "area_a", "area_b", "stroke", "piston_offset", "dead_volume",
                         "viscous_friction", "coulomb_friction", "coulomb_velocity", "leakage",
                         "rated_current", "flow_coefficient", "null_leakage", "transition_pressure"};
  for (int i = 0; i < 14; ++i) RequireSize(*arrays[i], n_, names[i]);
  if ((p_.rated_current.array() <= 0).any() || (p_.coulomb_velocity.array() <= 0).any() ||
      !(p_.bulk_modulus > 0) || !(p_.supply_pressure > p_.tank_pressure)) {
    throw std::invalid_argument("HydraulicStep: rated currents, Coulomb velocities and the bulk "
                                "modulus must be > 0, the supply above the tank pressure");
  }
  if (spool_mid_.rows() != 3 || spool_mid_.cols() != substeps * n_ || spool_end_.rows() != 3 ||
      spool_end_.cols() != 2 * n_ || !spool_mid_.allFinite() || !spool_end_.allFinite()) {
    throw std::invalid_argument("HydraulicStep: spool maps must be 3 x substeps*n and 3 x 2n, finite");
  }
}

double HydraulicStep::CompressibilityGain(int c, double q) const {
  const int j = c < n_ ? c : c - n_;
  const double x_p = Clamp(p_.piston_offset[j] + p_.lever_arm[j] * q, 0.0, p_.stroke[j]);
  // the swept volume A_a x_p of chamber a, A_b (L - x_p) of chamber b
  const double volume = c < n_ ? p_.dead_volume[j] + p_.area_a[j] * x_p
                               : (p_.dead_volume[j] + -p_.area_b[j] * x_p) + p_.area_b[j] * p_.stroke[j];
  return p_.bulk_modulus / volume;
}

void HydraulicStep::Advance(const double* state, const double* valve_current, const double* q,
                            const double* v, double* next) const {
  const int n = n_;
  const double h = period_ / substeps_;
  const double p_s = p_.supply_pressure, p_t = p_.tank_pressure;
  for (int j = 0; j < n; ++j) {
    const double current = std::isfinite(valve_current[j]) ? valve_current[j] : 0.0;
    const double u = Clamp(current * (1.0 / p_.rated_current[j]), -1.0, 1.0);
    const double s = state[j], s_dot = state[n + j];
    const double x_dot = p_.lever_arm[j] * v[j];
    const double two_g = 2.0 * p_.null_leakage[j];
    const double delta_sq = p_.transition_pressure[j] * p_.transition_pressure[j];
    for (int side = 0; side < 2; ++side) {        // chamber a (side 0), b (side 1)
      const int c = side * n + j;
      const double sign = side == 0 ? 1.0 : -1.0;  // a opens to supply for s > 0, b to tank
      const double area = side == 0 ? p_.area_a[j] : p_.area_b[j];
      const double h_gain = h * CompressibilityGain(c, q[j]);
      double p = state[2 * n + c];
      const double p_other = state[2 * n + (side == 0 ? n + j : j)];
      // constant over the period: piston displacement, cross-piston leakage (explicit),
      // the null-leakage supply term
      const double constant_flow = -sign * area * x_dot - p_.leakage[j] * (p - p_other) +
                                   p_.null_leakage[j] * (p_s + p_t);
      for (int k = 0; k < substeps_; ++k) {
        const int col = k * n + j;
        const double s_mid = spool_mid_(0, col) * s + spool_mid_(1, col) * s_dot +
                             spool_mid_(2, col) * u;
        const double opening = sign * s_mid;
        const double open_in = p_.flow_coefficient[j] * std::max(opening, 0.0);
        const double open_out = p_.flow_coefficient[j] * std::max(-opening, 0.0);
        // g(dp) = dp (dp^2 + delta^2)^(-1/4) across the supply and tank orifices, and g'
        const double dp_in = p_s - p, dp_out = p - p_t;
        const double w_in = dp_in * dp_in + delta_sq, w_out = dp_out * dp_out + delta_sq;
        const double root_in = std::pow(w_in, -0.25), root_out = std::pow(w_out, -0.25);
        const double g_in = dp_in * root_in, g_out = dp_out * root_out;
        const double dg_in = (0.5 * dp_in * dp_in + delta_sq) * root_in / w_in;
        const double dg_out = (0.5 * dp_out * dp_out + delta_sq) * root_out / w_out;
        const double flow = open_in * g_in - open_out * g_out - two_g * p + constant_flow;
        // h J < 0 always (the 1e-30 keeps the phi(0) = 1 limit away)
        const double hj = -h_gain * ((open_in * dg_in + open_out * dg_out) + (two_g + 1e-30));
        p = Clamp(p + (std::expm1(hj) / hj) * (h_gain * flow), p_t, p_s);
      }
      next[2 * n + c] = p;
    }
    next[j] = spool_end_(0, j) * s + spool_end_(1, j) * s_dot + spool_end_(2, j) * u;
    next[n + j] = spool_end_(0, n + j) * s + spool_end_(1, n + j) * s_dot + spool_end_(2, n + j) * u;
  }
}

void HydraulicStep::Outputs(const double* state, const double* q, const double* v,
                            double* out) const {
  const int n = n_;
  for (int j = 0; j < n; ++j) {
    const double x_dot = p_.lever_arm[j] * v[j];
    double p_a = state[2 * n + j], p_b = state[3 * n + j];
    if (implicit_output_) {
      p_a = Clamp(p_a - period_ * CompressibilityGain(j, q[j]) * p_.area_a[j] * x_dot,
                  p_.tank_pressure, p_.supply_pressure);
      p_b = Clamp(p_b + period_ * CompressibilityGain(n + j, q[j]) * p_.area_b[j] * x_dot,
                  p_.tank_pressure, p_.supply_pressure);
    }
    const double friction = p_.viscous_friction[j] * x_dot +
                            p_.coulomb_friction[j] * std::tanh(x_dot / p_.coulomb_velocity[j]);
    const double force = p_a * p_.area_a[j] - p_b * p_.area_b[j] - friction;
    out[j] = p_.lever_arm[j] * force;
    out[n + j] = force;
    out[2 * n + j] = p_a;
    out[3 * n + j] = p_b;
  }
}

}  // namespace hid_drake
