// Python bindings of the compiled core (nanobind): hid_drake._core.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <sstream>

#include "cascade.hpp"
#include "task_rows.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace hid_drake {
void BindSimulation(nb::module_& m);  // bindings_simulation.cpp
namespace {

using Matrix2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Vector1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mask1 = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

std::string Where(int r, const std::string& name) {
  std::ostringstream out;
  out << "level " << r << " ('" << name << "')";
  return out.str();
}

void CheckFinite(const double* data, size_t size, size_t row_length, const std::string& where,
                 const char* field) {
  for (size_t i = 0; i < size; ++i) {
    if (!std::isfinite(data[i])) {
      std::ostringstream out;
      out << where << ": " << field << " contains NaN or inf (row "
          << (row_length ? i / row_length : i) << ")";
      throw nb::value_error(out.str().c_str());
    }
  }
}

// The seeds of a solve: per level None or a bool array over the inequality rows of levels 0..r.
std::vector<VectorXb> SeedSets(nb::list seeds, size_t num_levels) {
  std::vector<VectorXb> seed_sets(num_levels);
  for (size_t r = 0; r < num_levels && r < seeds.size(); ++r) {
    Mask1 mask;
    if (!seeds[r].is_none() && nb::try_cast(seeds[r], mask)) {
      seed_sets[r].resize(mask.shape(0));
      for (size_t i = 0; i < mask.shape(0); ++i) seed_sets[r](i) = mask(i);
    }
  }
  return seed_sets;
}

// fallback: None or a callable (h, b, constant, A, c, num_p, num_v, rank, T) -> (x, active)
// or a message string (the level's MathematicalProgram, solved in Python).
Fallback MakeFallback(nb::object fallback) {
  Fallback callback;
  if (!fallback.is_none()) {
    callback = [fallback](const LevelQp& qp, VectorXd& x, VectorXb& active, std::string& message) {
      nb::object out = fallback(qp.h, qp.b, qp.constant, qp.A, qp.c, qp.num_p, qp.num_v, qp.rank, qp.T);
      if (nb::isinstance<nb::str>(out)) {
        message = nb::cast<std::string>(out);
        return false;
      }
      nb::tuple pair = nb::cast<nb::tuple>(out);
      x = nb::cast<VectorXd>(pair[0]);
      active = nb::cast<VectorXb>(pair[1]);
      return true;
    };
  }
  return callback;
}


using AnyArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
// a matrix in either memory order (pydrake returns Eigen's column-major matrices as they are)
using AnyLayoutMatrix = nb::ndarray<const double, nb::device::cpu>;  // checked as (nv, nv) below

// A task of one level from Python: (kind, name, num_rows, weights, params, sole_rows, sole_offsets)
TaskSpec TaskFromPython(nb::handle item) {
  nb::tuple t = nb::cast<nb::tuple>(item);
  if (t.size() != 7)
    throw nb::value_error("each task is (kind, name, num_rows, weights, params, sole_rows, sole_offsets)");
  TaskSpec task;
  const int kind = nb::cast<int>(t[0]);
  if (kind < 0 || kind > static_cast<int>(TaskKind::kContactWrenchRegularizer))
    throw nb::value_error("unknown task kind");
  task.kind = static_cast<TaskKind>(kind);
  task.name = nb::cast<std::string>(t[1]);
  task.num_rows = nb::cast<int>(t[2]);
  task.weights = nb::cast<VectorXd>(t[3]);
  task.params = nb::cast<VectorXd>(t[4]);
  for (nb::handle rows : nb::cast<nb::list>(t[5])) task.sole_rows.push_back(nb::cast<RowMatrixXd>(rows));
  for (nb::handle offsets : nb::cast<nb::list>(t[6])) task.sole_offsets.push_back(nb::cast<VectorXd>(offsets));
  return task;
}

// Checks that `array` holds `size` values and returns its data.
const double* Data(const AnyArray& array, size_t size, const char* name) {
  if (array.size() != size) {
    std::ostringstream out;
    out << "TaskRowWriter.write: " << name << " has " << array.size() << " values, expected " << size;
    throw nb::value_error(out.str().c_str());
  }
  return array.data();
}

// The solve of one cascade from Python: levels is a list of (name, VA, Va, WB, Wb); seeds a
// list (per level) of None or a bool array over the inequality rows of levels 0..r;
// fallback None or a callable (h, b, constant, A, c, num_p, num_v, rank, T) -> (x, active)
// or a message string.
int SolveFromPython(Cascade& cascade, nb::list levels, nb::list seeds, nb::object fallback) {
  const int n = cascade.num_variables();
  std::vector<LevelRows> rows;
  rows.reserve(levels.size());
  // the arrays stay referenced (a converted copy lives as long as its array object)
  std::vector<Matrix2> matrices;
  std::vector<Vector1> vectors;
  matrices.reserve(2 * levels.size());
  vectors.reserve(2 * levels.size());
  const std::vector<VectorXb> seed_sets = SeedSets(seeds, levels.size());
  for (size_t r = 0; r < levels.size(); ++r) {
    nb::tuple level = nb::cast<nb::tuple>(levels[r]);
    if (level.size() != 5) throw nb::value_error("each level is (name, VA, Va, WB, Wb)");
    const std::string name = nb::cast<std::string>(level[0]);
    const std::string where = Where(static_cast<int>(r), name);
    Matrix2 VA, WB;
    Vector1 Va, Wb;
    if (!nb::try_cast(level[1], VA) || !nb::try_cast(level[3], WB))
      throw nb::value_error((where + ": VA and WB must be C-contiguous 2-D float64 arrays").c_str());
    if (!nb::try_cast(level[2], Va) || !nb::try_cast(level[4], Wb))
      throw nb::value_error((where + ": Va and Wb must be 1-D float64 arrays").c_str());
    auto check_shape = [&](const Matrix2& M, const Vector1& v, const char* mname, const char* vname) {
      if (M.shape(1) != static_cast<size_t>(n) && M.shape(0) != 0) {
        std::ostringstream out;
        out << where << ": " << mname << " has " << M.shape(1) << " columns, expected num_variables=" << n;
        throw nb::value_error(out.str().c_str());
      }
      if (v.shape(0) != M.shape(0)) {
        std::ostringstream out;
        out << where << ": " << vname << " has " << v.shape(0) << " entries, expected " << M.shape(0)
            << " to match " << mname;
        throw nb::value_error(out.str().c_str());
      }
      CheckFinite(M.data(), M.size(), M.shape(1), where, mname);
      CheckFinite(v.data(), v.size(), 0, where, vname);
    };
    check_shape(VA, Va, "A", "a");
    check_shape(WB, Wb, "B", "b");
    matrices.push_back(VA);
    matrices.push_back(WB);
    vectors.push_back(Va);
    vectors.push_back(Wb);
    const Eigen::Index m = VA.shape(0), k = WB.shape(0);
    rows.push_back(LevelRows{
        Eigen::Map<const RowMatrixXd>(m ? VA.data() : nullptr, m, n),
        Eigen::Map<const VectorXd>(m ? Va.data() : nullptr, m),
        Eigen::Map<const RowMatrixXd>(k ? WB.data() : nullptr, k, n),
        Eigen::Map<const VectorXd>(k ? Wb.data() : nullptr, k)});
  }
  return cascade.Solve(rows, seed_sets, MakeFallback(fallback));
}

}  // namespace
}  // namespace hid_drake

NB_MODULE(_core, m) {
  using namespace hid_drake;
  m.doc() = "The compiled core of hid_drake: the hierarchical QP cascade (Eqs. 5-11), the built-in "
            "tasks' rows, and the simulated hardware's arithmetic (sensor noise, hydraulics).";
  BindSimulation(m);
  // Cascades live inside Drake Contexts (pybind11-owned cache entries) that the interpreter
  // may not destroy before nanobind's shutdown check: its "leaked instances" warning would
  // then be printed at the exit of every script that still holds a diagram. The process is
  // ending; nothing leaks while it runs (the sanitizer test checks the core under ASan).
  nb::set_leak_warnings(false);

  nb::enum_<LevelStatus>(m, "LevelStatus")
      .value("solved", LevelStatus::kSolved)
      .value("solved_fallback", LevelStatus::kSolvedFallback)
      .value("trivial", LevelStatus::kTrivial)
      .value("determined", LevelStatus::kDetermined)
      .value("failed", LevelStatus::kFailed)
      .value("skipped", LevelStatus::kSkipped);

  nb::class_<LevelReport>(m, "LevelReport")
      .def_ro("status", &LevelReport::status)
      .def_ro("rank", &LevelReport::rank)
      .def_ro("nullspace_dim", &LevelReport::nullspace_dim)
      .def_ro("iterations", &LevelReport::iterations)
      .def_ro("cost", &LevelReport::cost)
      .def_ro("optimal_cost", &LevelReport::optimal_cost)
      .def_ro("inequality_slack", &LevelReport::inequality_slack)
      .def_ro("equality_residual", &LevelReport::equality_residual)
      .def_ro("x", &LevelReport::x)
      .def_ro("has_working_set", &LevelReport::has_working_set)
      .def_ro("working_set", &LevelReport::working_set)
      .def_ro("message", &LevelReport::message);


  nb::class_<TaskRowWriter>(m, "TaskRowWriter",
      "The rows of the built-in tasks of one hierarchy and contact situation (task_rows.hpp).")
      .def("__init__",
           [](TaskRowWriter* self, int nq, int nv, int n, int num_contacts, const VectorXi& actuated_rows,
              const VectorXi& floating_rows, const VectorXi& actuated_positions,
              const VectorXd& position_lower, const VectorXd& position_upper, double total_mass,
              const VectorXd& gravity, bool full_layout, std::vector<int> active, nb::list levels) {
             RobotData robot;
             robot.nq = nq; robot.nv = nv; robot.n = n; robot.num_contacts = num_contacts;
             robot.actuated_rows = actuated_rows; robot.floating_rows = floating_rows;
             robot.actuated_positions = actuated_positions;
             robot.position_lower = position_lower; robot.position_upper = position_upper;
             robot.total_mass = total_mass;
             if (gravity.size() != 3) throw nb::value_error("gravity must have 3 values");
             robot.gravity = gravity;
             std::vector<LevelSpec> specs;
             for (nb::handle item : levels) {
               nb::tuple level = nb::cast<nb::tuple>(item);
               if (level.size() != 3) throw nb::value_error("each level is (name, inequalities, equalities)");
               LevelSpec spec;
               spec.name = nb::cast<std::string>(level[0]);
               for (nb::handle t : nb::cast<nb::list>(level[1])) spec.inequalities.push_back(TaskFromPython(t));
               for (nb::handle t : nb::cast<nb::list>(level[2])) spec.equalities.push_back(TaskFromPython(t));
               specs.push_back(std::move(spec));
             }
             try {
               new (self) TaskRowWriter(std::move(robot), full_layout, std::move(active), std::move(specs));
             } catch (const std::invalid_argument& e) {
               throw nb::value_error(e.what());
             }
           },
           "nq"_a, "nv"_a, "n"_a, "num_contacts"_a, "actuated_rows"_a, "floating_rows"_a,
           "actuated_positions"_a, "position_lower"_a, "position_upper"_a, "total_mass"_a,
           "gravity"_a, "full_layout"_a, "active"_a, "levels"_a)
      .def_prop_ro("num_variables", &TaskRowWriter::num_variables)
      .def_prop_ro("num_levels", &TaskRowWriter::num_levels)
      .def("write",
           [](TaskRowWriter& w, const AnyLayoutMatrix& M, const AnyArray& N, const AnyArray& J,
              const AnyArray& Jdot_v, const AnyArray& R, const AnyArray& p, const AnyArray& H_G,
              const AnyArray& Hdot_G_v, const AnyArray& com, const AnyArray& q, const AnyArray& v,
              const AnyArray& base_R, const AnyArray& base_p, const AnyArray& com_reference,
              const AnyArray& joint_reference, const AnyArray& base_R_reference,
              const AnyArray& base_p_reference, const AnyArray& swing_reference,
              const AnyArray& normal_force_limits) {
             const RobotData& r = w.robot();
             const size_t nv = r.nv, C = r.num_contacts;
             TickData d;
             if (M.ndim() != 2 || M.shape(0) != nv || M.shape(1) != nv)
               throw nb::value_error("TaskRowWriter.write: M must be nv x nv");
             d.M = M.data();
             d.M_row_stride = M.stride(0);
             d.M_column_stride = M.stride(1);
             d.N = Data(N, nv, "N");
             d.J = Data(J, 6 * C * nv, "J");
             d.Jdot_v = Data(Jdot_v, 6 * C, "Jdot_v");
             d.R = Data(R, 9 * C, "R");
             d.p = Data(p, 3 * C, "p");
             d.H_G = Data(H_G, 6 * nv, "H_G");
             d.Hdot_G_v = Data(Hdot_G_v, 6, "Hdot_G_v");
             d.com = Data(com, 3, "com");
             d.q = Data(q, r.nq, "q");
             d.v = Data(v, nv, "v");
             d.base_R = Data(base_R, 9, "base_R");
             d.base_p = Data(base_p, 3, "base_p");
             d.com_reference = Data(com_reference, 9, "com_reference");
             d.joint_reference = Data(joint_reference, r.n, "joint_reference");
             d.base_R_reference = Data(base_R_reference, 9, "base_R_reference");
             d.base_p_reference = Data(base_p_reference, 3, "base_p_reference");
             d.swing_reference = Data(swing_reference, 25 * C, "swing_reference");
             d.normal_force_limits = Data(normal_force_limits, C, "normal_force_limits");
             try {
               w.Write(d);
             } catch (const std::invalid_argument& e) {
               throw nb::value_error(e.what());
             }
           },
           "M"_a, "N"_a, "J"_a, "Jdot_v"_a, "R"_a, "p"_a, "H_G"_a, "Hdot_G_v"_a, "com"_a, "q"_a,
           "v"_a, "base_R"_a, "base_p"_a, "com_reference"_a, "joint_reference"_a,
           "base_R_reference"_a, "base_p_reference"_a, "swing_reference"_a,
           "normal_force_limits"_a,
           "Writes every level's weighted rows at one state (ValueError naming the level and "
           "task for a non-finite row)")
      .def("level",
           [](const TaskRowWriter& w, int r) {
             if (r < 0 || r >= w.num_levels()) throw nb::index_error("no such level");
             const LevelRows& rows = w.rows()[r];
             return nb::make_tuple(w.levels()[r].name, RowMatrixXd(rows.VA), VectorXd(rows.Va),
                                   RowMatrixXd(rows.WB), VectorXd(rows.Wb));
           },
           "r"_a, "(name, VA, Va, WB, Wb) of level r as last written (copies)")
      .def("torques",
           [](const TaskRowWriter& w, const VectorXd& y) {
             if (y.size() != w.num_variables()) throw nb::value_error("y has the wrong size");
             VectorXd tau(w.robot().n);
             w.Torques(y, tau);
             return tau;
           },
           "y"_a, "tau = T y + t0 (Eq. 14) of the last written state");

  nb::class_<Cascade>(m, "Cascade")
      .def("__init__",
           [](Cascade* self, int n, double rank_tolerance, double slack_tolerance,
              double kkt_tolerance, int max_iterations, bool minimum_norm_step) {
             if (n <= 0) throw nb::value_error("num_variables must be positive");
             CascadeOptions o;
             o.rank_tolerance = rank_tolerance;
             o.slack_tolerance = slack_tolerance;
             o.kkt_tolerance = kkt_tolerance;
             o.max_iterations = max_iterations;
             o.minimum_norm_step = minimum_norm_step;
             new (self) Cascade(n, o);
           },
           "num_variables"_a, "rank_tolerance"_a = 1e-9, "slack_tolerance"_a = 1e-8,
           "kkt_tolerance"_a = 1e-9, "max_iterations"_a = 100, "minimum_norm_step"_a = true)
      .def_prop_ro("num_variables", &Cascade::num_variables)
      .def("solve", &SolveFromPython, "levels"_a, "seeds"_a, "fallback"_a.none(),
           "Solves the cascade; returns the failed level or -1.")
      .def("solve_written",
           [](Cascade& cascade, const TaskRowWriter& writer, nb::list seeds, nb::object fallback) {
             if (writer.num_variables() != cascade.num_variables())
               throw nb::value_error("solve_written: the writer's layout has another size");
             return cascade.Solve(writer.rows(), SeedSets(seeds, writer.rows().size()),
                                  MakeFallback(fallback));
           },
           "writer"_a, "seeds"_a, "fallback"_a.none(),
           "Solves the cascade on the rows a TaskRowWriter last wrote; the failed level or -1.")
      .def("solve_level_qp",
           [](Cascade& c, const VectorXd& h, const VectorXd& b, double constant,
              const MatrixXd& A, const VectorXd& cvec, int num_p, int num_v, int rank,
              nb::object seed) -> nb::object {
             if (h.size() != b.size() || A.cols() != h.size() || A.rows() != cvec.size() ||
                 num_p + num_v != h.size() || rank < 0 || rank > num_p)
               throw nb::value_error("solve_level_qp: inconsistent level QP shapes");
             LevelQp qp;
             qp.h = h; qp.b = b; qp.constant = constant; qp.A = A; qp.c = cvec;
             qp.num_p = num_p; qp.num_v = num_v; qp.rank = rank;
             qp.row_ids = VectorXi::LinSpaced(A.rows(), 0, static_cast<int>(A.rows()) - 1);
             VectorXb seed_rows;
             if (!seed.is_none()) {
               seed_rows = nb::cast<VectorXb>(seed);
               if (seed_rows.size() != A.rows())
                 throw nb::value_error("solve_level_qp: seed has the wrong size");
             }
             VectorXd x, lam;
             VectorXb W;
             int iterations = 0;
             const bool ok = c.SolveLevelQp(qp, seed.is_none() ? nullptr : &seed_rows, x, W, lam,
                                            iterations);
             if (!ok) return nb::make_tuple(nb::none(), nb::none(), nb::none(), iterations);
             return nb::make_tuple(x, W, lam, iterations);
           },
           "h"_a, "b"_a, "constant"_a, "A"_a, "c"_a, "num_p"_a, "num_v"_a, "rank"_a,
           "seed"_a.none())
      .def_prop_ro("y", [](const Cascade& c) { return c.y(); })
      .def_prop_ro("minimum_norm_iterations", &Cascade::minimum_norm_iterations)
      .def("report", [](const Cascade& c, int r) { return c.reports().at(r); }, "r"_a)
      .def("summary",
           [](const Cascade& c) {
             // what the control loop reads of every level, in one call: statuses, the
             // norms of the inequality slacks and equality residuals, the working sets
             const auto& reports = c.reports();
             nb::list statuses, working_sets;
             VectorXd slack_norms(reports.size()), residual_norms(reports.size());
             for (size_t r = 0; r < reports.size(); ++r) {
               const LevelReport& report = reports[r];
               statuses.append(report.status);
               slack_norms(r) = report.inequality_slack.norm();
               residual_norms(r) = report.equality_residual.norm();
               working_sets.append(report.has_working_set ? nb::cast(report.working_set)
                                                          : nb::none());
             }
             return nb::make_tuple(statuses, slack_norms, residual_norms, working_sets);
           },
           "(statuses, inequality slack norms, equality residual norms, working sets or None)"
           " of the last solve, per level")
      .def("level_qp",
           [](const Cascade& c, int r) {
             const LevelQp& qp = c.level_qp(r);
             return nb::make_tuple(qp.h, qp.b, qp.constant, qp.A, qp.c, qp.num_p, qp.num_v,
                                   qp.rank, qp.row_ids, qp.T);
           },
           "r"_a);
}
