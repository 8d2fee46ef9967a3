// The hydraulic actuators' discrete update: servo valve + cylinder + lever arm per joint
// (the model and its discretisation are documented in hid_drake/systems/hydraulic_actuator.py).
//
// State per joint j of n: spool opening s_j (normalised to the rated opening), its rate,
// and the chamber pressures p_a,j, p_b,j; laid out [s (n); s' (n); p_a (n); p_b (n)].
// One Advance() is one period T of `substeps` pressure sub-steps (exponential-Euler on the
// linearised orifice flows, the spool's exact zero-order-hold maps precomputed in Python).
// No allocation after construction.
#pragma once

#include <Eigen/Dense>

namespace hid_drake {

// Per-joint parameters (each n entries, actuator order) and the shared supply.
struct HydraulicJointArrays {
  Eigen::VectorXd lever_arm, area_a, area_b, stroke, piston_offset, dead_volume;
  Eigen::VectorXd viscous_friction, coulomb_friction, coulomb_velocity, leakage;
  Eigen::VectorXd rated_current, flow_coefficient, null_leakage, transition_pressure;
  double supply_pressure = 0.0, tank_pressure = 0.0, bulk_modulus = 0.0;
};

class HydraulicStep {
 public:
  // spool_mid (3 x substeps*n, block k = columns k*n..): the mean spool opening over
  // sub-step k is spool_mid[0] s + spool_mid[1] s' + spool_mid[2] u (per joint);
  // spool_end (3 x 2n): [s; s'] at the period's end, the same way.
  // Throws std::invalid_argument on inconsistent sizes or non-positive figures.
  HydraulicStep(const HydraulicJointArrays& joints, double period, int substeps,
                const Eigen::MatrixXd& spool_mid, const Eigen::MatrixXd& spool_end,
                bool velocity_implicit_output);

  int num_joints() const { return n_; }

  // state (4n) -> next (4n) under valve currents [mA], joint positions and velocities (n).
  // Non-finite currents count as 0 mA (spool spring-centred); `next` may not alias `state`.
  void Advance(const double* state, const double* valve_current, const double* q,
               const double* v, double* next) const;

  // [tau; F; p_a; p_b] (4n) of a state at joint positions and velocities (n).
  void Outputs(const double* state, const double* q, const double* v, double* out) const;

 private:
  // beta / V of chamber c (a: c < n, b: c >= n) at joint position q_j
  double CompressibilityGain(int c, double q) const;

  HydraulicJointArrays p_;
  int n_, substeps_;
  double period_;
  Eigen::MatrixXd spool_mid_, spool_end_;
  bool implicit_output_;
};

}  // namespace hid_drake
