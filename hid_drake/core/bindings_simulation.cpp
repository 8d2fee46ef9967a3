// Bindings of the simulated hardware's arithmetic (noise.hpp, hydraulics.hpp): part of
// hid_drake._core, registered by BindSimulation() from bindings.cpp.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/eigen/dense.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "contact_wrench.hpp"
#include "hydraulics.hpp"
#include "imu_reading.hpp"
#include "noise.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace hid_drake {
namespace {

using InVector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using OutVector = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using InRows3 = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using InRotations = nb::ndarray<const double, nb::shape<-1, 3, 3>, nb::c_contig, nb::device::cpu>;
using InIndices = nb::ndarray<const int, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

void RequireLength(size_t size, size_t expected, const char* who, const char* name) {
  if (size != expected) {
    throw nb::value_error((std::string(who) + ": " + name + " has " + std::to_string(size) +
                           " entries, expected " + std::to_string(expected)).c_str());
  }
}

}  // namespace

void BindSimulation(nb::module_& m) {
  m.def("philox4x64",
        [](uint64_t c0, uint64_t c1, uint64_t c2, uint64_t c3, uint64_t k0, uint64_t k1) {
          const uint64_t counter[4] = {c0, c1, c2, c3}, key[2] = {k0, k1};
          const PhiloxBlock block = Philox4x64(counter, key);
          return nb::make_tuple(block.word[0], block.word[1], block.word[2], block.word[3]);
        },
        "c0"_a, "c1"_a, "c2"_a, "c3"_a, "k0"_a, "k1"_a,
        "The Philox4x64-10 block of counter (c0..c3) under key (k0, k1): four 64-bit words.");
  m.def("standard_normals",
        [](uint64_t seed, uint64_t stream, uint64_t sample_index, OutVector out) {
          StandardNormals(seed, stream, sample_index, out.data(), out.shape(0));
        },
        "seed"_a, "stream"_a, "sample_index"_a, "out"_a.noconvert(),
        "Fill out with standard normal numbers of sample `sample_index` of noise `stream` under "
        "`seed` (Philox4x64-10 blocks of counters (j + 1, sample_index, stream, 0), Box-Muller).");

  m.def("sole_wrenches",
        [](InIndices owner, InRows3 forces, InRows3 points, InRows3 moments, InRotations rotations,
           InRows3 origins, OutVector out) {
          const size_t k = owner.shape(0), c = rotations.shape(0);
          RequireLength(forces.shape(0), k, "sole_wrenches", "forces");
          RequireLength(points.shape(0), k, "sole_wrenches", "points");
          RequireLength(moments.shape(0), k, "sole_wrenches", "moments");
          RequireLength(origins.shape(0), c, "sole_wrenches", "origins");
          RequireLength(out.shape(0), 6 * c, "sole_wrenches", "out");
          for (size_t i = 0; i < k; ++i) {
            if (owner(i) < 0 || static_cast<size_t>(owner(i)) >= c) {
              throw nb::value_error("sole_wrenches: an owner index is not a sole");
            }
          }
          SoleWrenches(k, owner.data(), forces.data(), points.data(), moments.data(), c,
                       rotations.data(), origins.data(), out.data());
        },
        "owner"_a, "forces"_a, "points"_a, "moments"_a, "rotations"_a, "origins"_a,
        "out"_a.noconvert(),
        "Per sole [R_SW sum f; R_SW sum ((p - p_WS) x f + m)] (6 per sole) into out.");

  m.def("perturbed_orientation",
        [](InVector wxyz, nb::ndarray<const double, nb::shape<3, 3>, nb::c_contig, nb::device::cpu> bias_rotation,
           InVector rotation_noise, OutVector out) {
          RequireLength(wxyz.shape(0), 4, "perturbed_orientation", "wxyz");
          RequireLength(rotation_noise.shape(0), 3, "perturbed_orientation", "rotation_noise");
          RequireLength(out.shape(0), 4, "perturbed_orientation", "out");
          const double norm_sq = wxyz(0) * wxyz(0) + wxyz(1) * wxyz(1) + wxyz(2) * wxyz(2) + wxyz(3) * wxyz(3);
          if (!(norm_sq > 0) || !std::isfinite(norm_sq)) {
            throw nb::value_error("perturbed_orientation: the quaternion must be finite and nonzero");
          }
          PerturbedOrientation(wxyz.data(), bias_rotation.data(), rotation_noise.data(), out.data());
        },
        "wxyz"_a, "bias_rotation"_a, "rotation_noise"_a, "out"_a.noconvert(),
        "exp([theta]x) R_bias R(q) as a quaternion [w, x, y, z], w >= 0, into out.");

  nb::class_<HydraulicJointArrays>(m, "HydraulicJointArrays",
                                   "Per-joint hydraulic parameters, actuator order (hydraulics.hpp).")
      .def(nb::init<>())
      .def_rw("lever_arm", &HydraulicJointArrays::lever_arm)
      .def_rw("area_a", &HydraulicJointArrays::area_a)
      .def_rw("area_b", &HydraulicJointArrays::area_b)
      .def_rw("stroke", &HydraulicJointArrays::stroke)
      .def_rw("piston_offset", &HydraulicJointArrays::piston_offset)
      .def_rw("dead_volume", &HydraulicJointArrays::dead_volume)
      .def_rw("viscous_friction", &HydraulicJointArrays::viscous_friction)
      .def_rw("coulomb_friction", &HydraulicJointArrays::coulomb_friction)
      .def_rw("coulomb_velocity", &HydraulicJointArrays::coulomb_velocity)
      .def_rw("leakage", &HydraulicJointArrays::leakage)
      .def_rw("rated_current", &HydraulicJointArrays::rated_current)
      .def_rw("flow_coefficient", &HydraulicJointArrays::flow_coefficient)
      .def_rw("null_leakage", &HydraulicJointArrays::null_leakage)
      .def_rw("transition_pressure", &HydraulicJointArrays::transition_pressure)
      .def_rw("supply_pressure", &HydraulicJointArrays::supply_pressure)
      .def_rw("tank_pressure", &HydraulicJointArrays::tank_pressure)
      .def_rw("bulk_modulus", &HydraulicJointArrays::bulk_modulus);

  nb::class_<HydraulicStep>(m, "HydraulicStep",
                            "One period of the hydraulic actuators' discrete update (hydraulics.hpp).")
      .def("__init__",
           [](HydraulicStep* self, const HydraulicJointArrays& joints, double period, int substeps,
              const Eigen::MatrixXd& spool_mid, const Eigen::MatrixXd& spool_end,
              bool velocity_implicit_output) {
             try {
               new (self) HydraulicStep(joints, period, substeps, spool_mid, spool_end,
                                        velocity_implicit_output);
             } catch (const std::invalid_argument& e) {
               throw nb::value_error(e.what());
             }
           },
           "joints"_a, "period"_a, "substeps"_a, "spool_mid"_a, "spool_end"_a,
           "velocity_implicit_output"_a)
      .def_prop_ro("num_joints", &HydraulicStep::num_joints)
      .def("advance",
           [](const HydraulicStep& step, InVector state, InVector valve_current, InVector q,
              InVector v, OutVector next) {
             const size_t n = step.num_joints();
             RequireLength(state.shape(0), 4 * n, "HydraulicStep.advance", "state");
             RequireLength(valve_current.shape(0), n, "HydraulicStep.advance", "valve_current");
             RequireLength(q.shape(0), n, "HydraulicStep.advance", "joint_position");
             RequireLength(v.shape(0), n, "HydraulicStep.advance", "joint_velocity");
             RequireLength(next.shape(0), 4 * n, "HydraulicStep.advance", "next");
             if (next.data() == state.data()) throw nb::value_error("HydraulicStep.advance: next aliases state");
             step.Advance(state.data(), valve_current.data(), q.data(), v.data(), next.data());
           },
           "state"_a, "valve_current"_a, "joint_position"_a, "joint_velocity"_a, "next"_a.noconvert(),
           "Write the state one period on into `next` (4n).")
      .def("outputs",
           [](const HydraulicStep& step, InVector state, InVector q, InVector v, OutVector out) {
             const size_t n = step.num_joints();
             RequireLength(state.shape(0), 4 * n, "HydraulicStep.outputs", "state");
             RequireLength(q.shape(0), n, "HydraulicStep.outputs", "joint_position");
             RequireLength(v.shape(0), n, "HydraulicStep.outputs", "joint_velocity");
             RequireLength(out.shape(0), 4 * n, "HydraulicStep.outputs", "out");
             step.Outputs(state.data(), q.data(), v.data(), out.data());
           },
           "state"_a, "joint_position"_a, "joint_velocity"_a, "out"_a.noconvert(),
           "Write [tau; F; p_a; p_b] (4n) of a state into `out`.");
}

}  // namespace hid_drake
