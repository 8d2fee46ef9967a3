// See cascade.hpp. The numbered comments follow hid_drake/hqp/__init__.py.
#include "cascade.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <limits>

namespace hid_drake {
namespace {

// The numerical rank of a column-pivoted Householder QR, with the cascade's rule for every
// factorization: |R_ii| > tolerance * max(|R_00|, 1) (pivoting makes |R_ii| non-increasing).
int QrRank(const Eigen::ColPivHouseholderQR<MatrixXd>& qr, double tolerance) {
  const MatrixXd& R = qr.matrixQR();
  const int d = static_cast<int>(std::min(R.rows(), R.cols()));
  if (d == 0) return 0;
  const double threshold = tolerance * std::max(std::abs(R(0, 0)), 1.0);
  int rank = 0;
  while (rank < d && std::abs(R(rank, rank)) > threshold) ++rank;
  return rank;
}

// Rows of M selected by mask, into out (resized).
template <typename In>
void SelectRows(const In& M, const VectorXb& mask, MatrixXd& out) {
  out.resize(mask.count(), M.cols());
  for (int i = 0, j = 0; i < mask.size(); ++i)
    if (mask(i)) out.row(j++) = M.row(i);
}

}  // namespace

Cascade::Cascade(int num_variables, const CascadeOptions& options)
    : n_(num_variables), options_(options) {}

// The level's QP in the rotated nullspace basis (Eqs. 8, 10, 11), from two QRs instead of
// an SVD: the column-pivoted QR (W B Z)' P = Q R gives the rank r and W B Z Q = P [R1' 0]
// (R1: the first r rows of R); the QR R1' = Q2 T (T: r x r, upper triangular) then gives
// ||W B Z Q p + w0||^2 = ||u + g||^2 + ||w0||^2 - ||g||^2 with u = T p_1, g = Q2' P' w0.
// The level's coordinates are x = [u (r); p_2 (flat); v (slacks)] with the basis
// Zr = [Z Q_1 T^-1, Z Q_2]: the Hessian is 2 on u and on v, 0 on the flat coordinates
// (whose columns Z Q_2 stay orthonormal, the nullspace that Eq. 9 shrinks).
// Rows [V A Zr, -I] x <= -(V A y + V a) (own) and [C Zr, 0] x <= max(bound - C y, 0)
// (carried, never tighter than at x = 0, so x = (0, max(own, 0)) is always feasible).
// Carried rows with no component left in the nullspace always hold and are dropped.
void Cascade::BuildLevelQp(const LevelRows& L, int own_offset, bool top, LevelQp& qp) {
  const int z = static_cast<int>(Z_.cols());
  const int m = static_cast<int>(L.VA.rows());
  const int k = static_cast<int>(L.WB.rows());
  qp.h.setZero(z + m);
  qp.b.setZero(z + m);
  qp.h.tail(m).setConstant(2.0);
  qp.constant = 0.0;
  qp.rank = 0;
  qp.T.resize(0, 0);
  if (k) {
    const VectorXd w0 = L.WB * y_ + L.Wb;
    const MatrixXd WBZt = top ? MatrixXd(L.WB.transpose()) : MatrixXd((L.WB * Z_).transpose());
    const Eigen::ColPivHouseholderQR<MatrixXd> qr(WBZt);
    const int rank = QrRank(qr, options_.rank_tolerance);
    if (top) Zr_ = qr.householderQ(); else Zr_.noalias() = Z_ * qr.householderQ();
    if (rank) {
      const MatrixXd R1t = qr.matrixQR().topRows(rank).triangularView<Eigen::Upper>().transpose();
      const Eigen::HouseholderQR<MatrixXd> qr2(R1t);  // k x rank, k >= rank
      const VectorXd w0p = qr.colsPermutation().transpose() * w0;
      const VectorXd g = (qr2.householderQ().transpose() * w0p).head(rank);
      const auto T = qr2.matrixQR().topLeftCorner(rank, rank).triangularView<Eigen::Upper>();
      auto ranked = Zr_.leftCols(rank);
      T.solveInPlace<Eigen::OnTheRight>(ranked);
      qp.T = T;
      qp.h.head(rank).setConstant(2.0);
      qp.b.head(rank) = 2.0 * g;
    }
    qp.constant = w0.squaredNorm();
    qp.rank = rank;
  } else {
    Zr_ = Z_;
  }
  const int mc_all = static_cast<int>(carried_.rows());
  keep_.clear();
  MatrixXd Cz;
  if (mc_all) {
    Cz.noalias() = carried_ * Zr_;
    const double scale = 1e-12 * (1.0 + carried_.cwiseAbs().maxCoeff());
    for (int i = 0; i < mc_all; ++i)
      if (Cz.row(i).squaredNorm() > scale * scale) keep_.push_back(i);
  }
  const int mc = static_cast<int>(keep_.size());
  qp.A.setZero(m + mc, z + m);
  qp.c.resize(m + mc);
  qp.row_ids.resize(m + mc);
  rows_y_.resize(m + mc, n_);
  if (m) {
    qp.A.topLeftCorner(m, z).noalias() = L.VA * Zr_;
    for (int i = 0; i < m; ++i) qp.A(i, z + i) = -1.0;
    qp.c.head(m) = -(L.VA * y_ + L.Va);
    for (int i = 0; i < m; ++i) qp.row_ids(i) = own_offset + i;
    rows_y_.topRows(m) = L.VA;
  }
  for (int j = 0; j < mc; ++j) {
    const int i = keep_[j];
    qp.A.row(m + j).head(z) = Cz.row(i);
    qp.c(m + j) = std::max(bound_(i) - carried_.row(i).dot(y_), 0.0);
    qp.row_ids(m + j) = carried_ids_(i);
    rows_y_.row(m + j) = carried_.row(i);
  }
  qp.num_p = z;
  qp.num_v = m;
}

// The level QP with the rows W held as equalities, solved exactly. The flat coordinates
// (h = 0) take the value nearest to `reference` (nullptr: zero, the minimum-norm point) that
// satisfies the rows: with A_W = [A_r, A_f] and the column-pivoted QR A_f P = U R (U = [U1 U2],
// U1 spanning the flat columns' range), the ranked part solves the QP under
// U2' A_r x_r = U2' c_W (Schur complement, diagonal Hessian), and x_f = f0 + the
// minimum-norm d with U1' A_f d = U1' (c_W - A_r x_r - A_f f0) (a second QR of R1');
// lam = U2 mu. Returns false when the rows are dependent or inconsistent.
bool Cascade::Eqp(const LevelQp& qp, const VectorXb& W, const VectorXd* reference,
                  VectorXd& x, VectorXd& lam) {
  const int nx = static_cast<int>(qp.h.size());
  const int rank = qp.rank, num_p = qp.num_p;
  const int nf = num_p - rank;
  const int nr = nx - nf;
  // ranked coordinates: [0, rank) and [num_p, nx); flat: [rank, num_p)
  auto ranked_index = [&](int i) { return i < rank ? i : i + nf; };
  VectorXd hr_inv(nr), xr0(nr);
  for (int i = 0; i < nr; ++i) {
    const int j = ranked_index(i);
    hr_inv(i) = 1.0 / qp.h(j);
    xr0(i) = -hr_inv(i) * qp.b(j);
  }
  x.setZero(nx);
  if (reference && nf) x.segment(rank, nf) = reference->segment(rank, nf);
  const int k = static_cast<int>(W.count());
  if (k == 0) {
    for (int i = 0; i < nr; ++i) x(ranked_index(i)) = xr0(i);
    lam.resize(0);
    return true;
  }
  MatrixXd A;
  SelectRows(qp.A, W, A);
  VectorXd c(k);
  for (int i = 0, j = 0; i < W.size(); ++i)
    if (W(i)) c(j++) = qp.c(i);
  MatrixXd Ar(k, nr);
  Ar.leftCols(rank) = A.leftCols(rank);
  Ar.rightCols(nr - rank) = A.rightCols(nr - rank);
  MatrixXd U;
  Eigen::ColPivHouseholderQR<MatrixXd> qr_f;
  int rank_f = 0;
  if (nf) {
    qr_f.compute(A.middleCols(rank, nf));
    // a working-row combination whose flat component is this small is left to the ranked
    // coordinates: meeting it with the flat ones takes 1/|R_ii| times its residual (with
    // 1e-8 the Table III preset fell under a 100 N push)
    rank_f = QrRank(qr_f, 1e-7);
    U = qr_f.householderQ();
  } else {
    U.setIdentity(k, k);
  }
  VectorXd xr;
  if (k - rank_f > 0) {
    const auto U2 = U.rightCols(k - rank_f);
    const MatrixXd Ar2 = U2.transpose() * Ar;
    const MatrixXd AH = Ar2 * hr_inv.asDiagonal();
    const MatrixXd S = AH * Ar2.transpose();
    Eigen::LLT<MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) return false;
    const VectorXd mu = llt.solve(-(U2.transpose() * c - Ar2 * xr0));
    xr = xr0 - hr_inv.cwiseProduct(Ar2.transpose() * mu);
    lam = U2 * mu;
  } else {
    xr = xr0;
    lam.setZero(k);
  }
  for (int i = 0; i < nr; ++i) x(ranked_index(i)) = xr(i);
  if (rank_f) {
    VectorXd rhs = c - Ar * xr;
    if (reference) rhs -= A.middleCols(rank, nf) * x.segment(rank, nf);
    // R1 P' d = U1' rhs with R1 = T3' Q3' (QR of R1'): d = P Q3 T3'^-1 U1' rhs
    const MatrixXd R1t = qr_f.matrixQR().topRows(rank_f).triangularView<Eigen::Upper>().transpose();
    const Eigen::HouseholderQR<MatrixXd> qr3(R1t);  // nf x rank_f
    VectorXd permuted = VectorXd::Zero(nf);
    permuted.head(rank_f) = qr3.matrixQR().topLeftCorner(rank_f, rank_f)
        .triangularView<Eigen::Upper>().transpose().solve(U.leftCols(rank_f).transpose() * rhs);
    permuted.applyOnTheLeft(qr3.householderQ());
    const VectorXd d = qr_f.colsPermutation() * permuted;
    x.segment(rank, nf) += d;
  }
  if (!x.allFinite() || !lam.allFinite()) return false;
  // dependent or inconsistent working rows leave the point off its working set
  const VectorXd err = A * x - c;
  for (int i = 0; i < k; ++i)
    if (std::abs(err(i)) > 1e-7 * (1.0 + std::abs(c(i)))) return false;
  return true;
}

// Primal active-set method (see HierarchicalQpSolver._active_set in the numpy oracle).
bool Cascade::ActiveSet(const LevelQp& qp, const VectorXb* seed, VectorXd& x, VectorXb& W,
                        VectorXd& lam, int& iterations) {
  const MatrixXd& A = qp.A;
  const VectorXd& c = qp.c;
  const int rows = static_cast<int>(A.rows());
  const int nx = static_cast<int>(qp.h.size());
  const double kkt = options_.kkt_tolerance;
  const VectorXd tol_feasible = kkt * (1.0 + c.array().abs());
  auto feasible = [&](const VectorXd& point) {
    const VectorXd r = A * point - c;
    for (int i = 0; i < rows; ++i)
      if (r(i) > tol_feasible(i)) return false;
    return true;
  };
  auto lam_ok = [&](const VectorXd& l) {
    return l.size() == 0 || l.minCoeff() >= -kkt * (1.0 + l.cwiseAbs().maxCoeff());
  };
  VectorXd target, multipliers;
  bool have_x = false;
  if (seed && rows) {
    W = *seed;
    if (Eqp(qp, W, nullptr, target, multipliers) && feasible(target)) {
      if (lam_ok(multipliers)) {
        x = target;
        lam = multipliers;
        iterations = 1;
        return true;  // the previous working set is still optimal
      }
      x = target;
      have_x = true;
    }
  }
  if (!have_x) {
    // the always-feasible start, with the seed rows that are active there
    x.setZero(nx);
    for (int i = 0; i < qp.num_v; ++i) x(qp.num_p + i) = std::max(-c(i), 0.0);
    W.setConstant(rows, false);
    if (seed && rows) {
      const VectorXd r = A * x - c;
      for (int i = 0; i < rows; ++i) W(i) = (*seed)(i) && std::abs(r(i)) <= tol_feasible(i);
    }
  }
  const VectorXd row_norms = A.rowwise().norm();
  for (int iteration = 1; iteration <= options_.max_iterations; ++iteration) {
    iterations = iteration;
    bool solved = Eqp(qp, W, &x, target, multipliers);
    if (!solved && iteration == 1 && W.any()) {
      W.setConstant(false);  // seeded rows that are dependent here: start from none
      solved = Eqp(qp, W, &x, target, multipliers);
    }
    if (!solved) return false;
    const VectorXd d = target - x;
    const VectorXd moving = A * d;
    const VectorXd room = c - A * x;
    // a step of rounding-error length (x already the minimiser on W) moves towards nothing
    const double length = d.norm();
    double step = 1.0;
    int block = -1;
    if (length > 1e-12 * (1.0 + x.norm())) {
      double best = std::numeric_limits<double>::infinity();
      for (int i = 0; i < rows; ++i) {
        if (W(i) || !(moving(i) > 1e-8 * row_norms(i) * length)) continue;
        const double ratio = std::max(room(i), 0.0) / moving(i);
        if (ratio < best) { best = ratio; block = i; }  // first minimum: Bland's rule
      }
      if (block >= 0 && best < 1.0) step = best; else block = -1;
    }
    x += step * d;
    if (block >= 0) {
      W(block) = true;
      continue;
    }
    // at the minimiser on W: optimal unless a multiplier is negative
    if (multipliers.size()) {
      int j;
      const double most_negative = multipliers.minCoeff(&j);
      if (most_negative < -kkt * (1.0 + multipliers.cwiseAbs().maxCoeff())) {
        for (int i = 0, count = 0; i < rows; ++i)
          if (W(i) && count++ == j) { W(i) = false; break; }
        continue;
      }
    }
    if (!feasible(x)) return false;
    lam = multipliers;
    // the flat coordinates at their minimum-norm value on the final working set
    if (Eqp(qp, W, nullptr, target, multipliers) && feasible(target)) {
      x = target;
      lam = multipliers;
    }
    return true;
  }
  return false;
}

// Eq. 9 after a level: rows held active with a positive multiplier (every violated own row
// among them) bind every optimum, so the lower levels move in their nullspace; the other own
// rows are carried as V(Ay + a) <= v* + tol, tol = slack_tolerance (1 + |V a|).
void Cascade::Carry(const LevelRows& L, const LevelQp& qp, const VectorXd& multipliers) {
  const int m = static_cast<int>(L.VA.rows());
  const int total = static_cast<int>(multipliers.size());
  const VectorXd residual = L.VA * y_ + L.Va;
  const VectorXd tol = options_.slack_tolerance * (1.0 + L.Va.array().abs());
  const double mmax = total ? multipliers.cwiseAbs().maxCoeff() : 0.0;
  VectorXb binding(total);
  for (int i = 0; i < total; ++i)
    binding(i) = multipliers(i) > options_.kkt_tolerance * (1.0 + mmax);
  for (int i = 0; i < m; ++i) binding(i) = binding(i) || residual(i) > tol(i);
  MatrixXd Z = Zr_.rightCols(Zr_.cols() - qp.rank);
  if (binding.any() && Z.cols()) {
    MatrixXd R;
    SelectRows(rows_y_, binding, R);
    // the nullspace of R Z: with the column-pivoted QR (R Z)' P = Q R', Q's last
    // columns past the rank
    const Eigen::ColPivHouseholderQR<MatrixXd> qr((R * Z).transpose());
    const int rank = QrRank(qr, options_.rank_tolerance);
    const MatrixXd ZQ = Z * qr.householderQ();
    Z = ZQ.rightCols(Z.cols() - rank);
  }
  Z_ = std::move(Z);
  // carried rows that stay carried, then the own rows that did not bind
  const int mc = total - m;
  int count = 0;
  for (int j = 0; j < mc; ++j) count += !binding(m + j);
  for (int i = 0; i < m; ++i) count += !binding(i);
  MatrixXd carried(count, n_);
  VectorXd bound(count), slack_tolerance(count);
  VectorXi ids(count);
  int row = 0;
  for (int j = 0; j < mc; ++j) {
    if (binding(m + j)) continue;
    const int i = keep_[j];
    carried.row(row) = carried_.row(i);
    bound(row) = bound_(i);
    slack_tolerance(row) = carried_tolerance_(i);
    ids(row) = carried_ids_(i);
    ++row;
  }
  for (int i = 0; i < m; ++i) {
    if (binding(i)) continue;
    carried.row(row) = L.VA.row(i);
    bound(row) = std::max(residual(i), 0.0) + tol(i) - L.Va(i);
    slack_tolerance(row) = tol(i);
    ids(row) = qp.row_ids(i);
    ++row;
  }
  carried_ = std::move(carried);
  bound_ = std::move(bound);
  carried_tolerance_ = std::move(slack_tolerance);
  carried_ids_ = std::move(ids);
}

// The uniqueness step: min ||y + Z u||^2 under the carried rows. Z is orthonormal, so
// this level's W B Z = Z has all singular values 1: Zr = Z, h = 2, b = 2 Z' y.
int Cascade::MinimumNormStep(const Fallback& fallback) {
  const int z = static_cast<int>(Z_.cols());
  if (z == 0) return 0;
  LevelQp& qp = minnorm_qp_;
  Zr_ = Z_;
  const int mc_all = static_cast<int>(carried_.rows());
  keep_.clear();
  MatrixXd Cz;
  if (mc_all) {
    Cz.noalias() = carried_ * Z_;
    const double scale = 1e-12 * (1.0 + carried_.cwiseAbs().maxCoeff());
    for (int i = 0; i < mc_all; ++i)
      if (Cz.row(i).squaredNorm() > scale * scale) keep_.push_back(i);
  }
  const int mc = static_cast<int>(keep_.size());
  qp.h.setConstant(z, 2.0);
  qp.b = 2.0 * (Z_.transpose() * y_);
  qp.constant = y_.squaredNorm();
  qp.A.setZero(mc, z);
  qp.c.resize(mc);
  qp.row_ids.resize(mc);
  for (int j = 0; j < mc; ++j) {
    const int i = keep_[j];
    qp.A.row(j) = Cz.row(i);
    // the optimal slack itself, not its tolerance: this step may not use the room the
    // tolerance leaves a level's rows (no carried row ends worse than at v* or than now)
    qp.c(j) = std::max(bound_(i) - carried_tolerance_(i) - carried_.row(i).dot(y_), 0.0);
    qp.row_ids(j) = carried_ids_(i);
  }
  qp.num_p = z;
  qp.num_v = 0;
  qp.rank = z;
  qp.T.resize(0, 0);  // Z is orthonormal: u = p
  VectorXd x, lam;
  VectorXb W;
  int iterations = 0;
  const bool solved = options_.max_iterations > 0 ? ActiveSet(qp, nullptr, x, W, lam, iterations)
                                                  : false;
  if (!solved) {
    std::string message;
    if (!fallback || !fallback(qp, x, W, message)) return -1;  // y stays the last level's
  }
  y_ += Z_ * x;
  return iterations;
}

int Cascade::Solve(const std::vector<LevelRows>& levels, const std::vector<VectorXb>& seeds,
                   const Fallback& fallback) {
  const int L = static_cast<int>(levels.size());
  y_.setZero(n_);
  Z_.setIdentity(n_, n_);
  carried_.resize(0, n_);
  bound_.resize(0);
  carried_tolerance_.resize(0);
  carried_ids_.resize(0);
  qps_.resize(L);
  reports_.assign(L, LevelReport());
  std::vector<VectorXd> level_y(L);
  int failed = -1;
  int offset = 0;
  minnorm_iterations_ = 0;
  for (int r = 0; r < L; ++r) {
    const LevelRows& lv = levels[r];
    const int m = static_cast<int>(lv.VA.rows());
    LevelReport& report = reports_[r];
    const int own_offset = offset;
    offset += m;
    if (failed >= 0) { report.status = LevelStatus::kSkipped; continue; }
    if (Z_.cols() == 0) { report.status = LevelStatus::kDetermined; level_y[r] = y_; continue; }
    LevelQp& qp = qps_[r];
    BuildLevelQp(lv, own_offset, r == 0, qp);
    report.rank = qp.rank;
    const int rows = static_cast<int>(qp.A.rows());
    VectorXd x, lam;
    VectorXd multipliers = VectorXd::Zero(rows);
    VectorXb W;
    if (rows == 0 && qp.rank == 0) {
      x.setZero(qp.h.size());
      report.status = LevelStatus::kTrivial;
    } else {
      const VectorXb* seed = nullptr;
      VectorXb seed_rows;
      if (r < static_cast<int>(seeds.size()) && seeds[r].size() == offset) {
        seed_rows.resize(rows);
        for (int i = 0; i < rows; ++i) seed_rows(i) = seeds[r](qp.row_ids(i));
        seed = &seed_rows;
      }
      int iterations = 0;
      if (options_.max_iterations > 0 && ActiveSet(qp, seed, x, W, lam, iterations)) {
        report.status = LevelStatus::kSolved;
        for (int i = 0, j = 0; i < rows; ++i)
          if (W(i)) multipliers(i) = lam(j++);
      } else {
        std::string message;
        if (fallback && fallback(qp, x, W, message)) {
          report.status = LevelStatus::kSolvedFallback;
        } else {
          failed = r;
          report.status = LevelStatus::kFailed;
          report.message = fallback ? message : "active-set method failed, no fallback";
          report.iterations = iterations;
          continue;
        }
      }
      report.iterations = iterations;
      report.has_working_set = true;
      report.working_set.setConstant(offset, false);
      for (int i = 0; i < rows; ++i)
        if (W(i)) report.working_set(qp.row_ids(i)) = true;
    }
    y_ += Zr_.leftCols(qp.num_p) * x.head(qp.num_p);
    report.x = x;
    Carry(lv, qp, multipliers);
    report.nullspace_dim = static_cast<int>(Z_.cols());
    level_y[r] = y_;
  }
  if (failed < 0 && options_.minimum_norm_step) minnorm_iterations_ = MinimumNormStep(fallback);
  for (int r = 0; r < L; ++r) {
    const LevelRows& lv = levels[r];
    LevelReport& report = reports_[r];
    report.inequality_slack = (lv.VA * y_ + lv.Va).cwiseMax(0.0);
    report.equality_residual = lv.WB * y_ + lv.Wb;
    report.cost = report.inequality_slack.squaredNorm() + report.equality_residual.squaredNorm();
    if (level_y[r].size() == 0) {
      report.optimal_cost = std::numeric_limits<double>::quiet_NaN();
    } else {
      report.optimal_cost = (lv.VA * level_y[r] + lv.Va).cwiseMax(0.0).squaredNorm() +
                            (lv.WB * level_y[r] + lv.Wb).squaredNorm();
    }
  }
  return failed;
}

}  // namespace hid_drake
