#include "halfjoint/prioritized_ik.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "halfjoint/errors.hpp"

namespace halfjoint {
namespace {

// A step beyond a bound by less than this is not a violation (round-off of the solve).
constexpr double kBoundSlack = 1e-12;
// Eigenvalues of the level's Gram matrix below this x the largest are too inaccurate
// for the rank decision (singular value ratio 1e-6; default rank tolerance 1e-8) ...
constexpr double kGramSmall = 1e-12;
// ... so are those with s^2 + lambda^2 below this x the largest (the step coefficient
// 1 / (s^2 + lambda^2) would lose more than ~1e-10 relative; matters without damping) ...
constexpr double kGramAccurate = 1e-6;
// ... and the eigenvalues above those must be >= this x the largest (a clear gap).
constexpr double kGramGap = 1e-8;

void size_level_storage(Eigen::MatrixXd& J, Eigen::VectorXd& e, int rows, int n) {
  if (J.rows() != rows || J.cols() != n) J.resize(rows, n);
  if (e.size() != rows) e.resize(rows);
}

}  // namespace

void PrioritizedIk::resize(int n_dofs) {
  if (n_dofs < 0) throw Error("PrioritizedIk: negative dof count");
  n_ = n_dofs;
  clamped_.assign(n_, 0);
  clamp_value_.setZero(n_);
  basis_.setZero(n_, std::max(n_, 1));
  s_.setZero(n_);
  t_.setZero(n_);
  comfort_gradient_.setZero(n_);
  for (Level& l : levels_) l.rows = 0;
  clear();
}

void PrioritizedIk::clear() {
  level_count_ = 0;
  guard_count_ = 0;
  comfort_ = false;
}

int PrioritizedIk::add_level(int rows) {
  if (rows <= 0) throw Error("PrioritizedIk: a level needs at least one row");
  if (level_count_ == static_cast<int>(levels_.size())) levels_.emplace_back();
  Level& l = levels_[level_count_];
  l.rows = rows;
  size_level_storage(l.J, l.e, rows, n_);
  return level_count_++;
}

Eigen::Ref<Eigen::MatrixXd> PrioritizedIk::jacobian(int level) { return levels_.at(level).J; }
Eigen::Ref<Eigen::VectorXd> PrioritizedIk::error(int level) { return levels_.at(level).e; }

void PrioritizedIk::add_guard_candidate(const Eigen::Ref<const Eigen::RowVectorXd>& g, double b,
                                        double activation) {
  if (g.size() != n_) throw Error("PrioritizedIk: guard row has the wrong length");
  if (guard_count_ >= guard_rows_.cols() || guard_rows_.rows() != n_) {
    // Grows geometrically; the steady state reuses the capacity.
    const int capacity = std::max(2 * guard_count_, std::max(4, 2 * n_));
    Eigen::MatrixXd rows(n_, capacity);
    Eigen::VectorXd rhs(capacity), act(capacity), norm(capacity);
    // Keep the candidates so far (none after resize(), when the row length may change:
    // a 0-column block of another height is still a shape mismatch for Eigen).
    if (guard_count_ > 0) {
      rows.leftCols(guard_count_) = guard_rows_.leftCols(guard_count_);
      rhs.head(guard_count_) = guard_rhs_.head(guard_count_);
      act.head(guard_count_) = guard_activation_.head(guard_count_);
      norm.head(guard_count_) = guard_norm_.head(guard_count_);
    }
    guard_rows_.swap(rows);
    guard_rhs_.swap(rhs);
    guard_activation_.swap(act);
    guard_norm_.swap(norm);
  }
  guard_rows_.col(guard_count_) = g.transpose();
  guard_rhs_[guard_count_] = b;
  guard_activation_[guard_count_] = activation;
  guard_norm_[guard_count_] = g.norm();
  ++guard_count_;
}

void PrioritizedIk::set_comfort(const Eigen::Ref<const Eigen::VectorXd>& gradient,
                                const Eigen::Ref<const Eigen::MatrixXd>& residual_jacobian) {
  if (gradient.size() != n_ || residual_jacobian.cols() != n_) {
    throw Error("PrioritizedIk: comfort gradient has the wrong length");
  }
  comfort_ = true;
  comfort_gradient_ = gradient;
  comfort_jacobian_ = residual_jacobian;
  comfort_matrix_ = nullptr;
  if (Rs_.size() != residual_jacobian.rows()) Rs_.resize(residual_jacobian.rows());
}

void PrioritizedIk::set_comfort(const Eigen::Ref<const Eigen::VectorXd>& gradient,
                                const Eigen::Ref<const Eigen::VectorXd>& row_weights,
                                const Eigen::MatrixXd& matrix) {
  if (gradient.size() != n_ || matrix.cols() != n_ || row_weights.size() != matrix.rows()) {
    throw Error("PrioritizedIk: comfort gradient has the wrong length");
  }
  comfort_ = true;
  comfort_gradient_ = gradient;
  comfort_weights_ = row_weights;
  comfort_matrix_ = &matrix;
  if (Rs_.size() != matrix.rows()) Rs_.resize(matrix.rows());
}

bool PrioritizedIk::append_basis(Eigen::Ref<Eigen::VectorXd> b) {
  for (int d = 0; d < n_; ++d) {
    if (clamped_[d]) b[d] = 0.0;
  }
  // One Gram-Schmidt pass keeps B orthonormal against round-off.
  if (basis_count_ > 0) {
    t_.head(basis_count_).noalias() = basis_.leftCols(basis_count_).transpose() * b;
    b.noalias() -= basis_.leftCols(basis_count_) * t_.head(basis_count_);
  }
  const double norm = b.norm();
  if (!(norm > 0.5)) return false;
  basis_.col(basis_count_) = b / norm;
  ++basis_count_;
  return true;
}

void PrioritizedIk::solve_level(Level& level, const PrioritizedIkOptions& options,
                                Eigen::Ref<Eigen::VectorXd> dq, int* rank) {
  const int m = level.rows;
  const int k = basis_count_;
  // (J P)^T = (J D - (J B) B^T)^T; B has zero rows at clamped dofs, so J B = J D B.
  if (level.At.rows() != n_ || level.At.cols() != m) level.At.resize(n_, m);
  level.At = level.J.transpose();
  for (int d = 0; d < n_; ++d) {
    if (clamped_[d]) level.At.row(d).setZero();
  }
  if (k > 0) {
    if (level.JB.rows() != m || level.JB.cols() != k) level.JB.resize(m, k);
    level.JB.noalias() = level.J * basis_.leftCols(k);
    level.At.noalias() -= basis_.leftCols(k) * level.JB.transpose();
  }
  // Residual of this level after the levels above (and the clamped motion).
  if (level.r.size() != m) level.r.resize(m);
  level.r = level.e;
  level.r.noalias() -= level.J * dq;

  // (J P)(J P)^T = V S^2 V^T, eigenvalues ascending.
  if (level.G.rows() != m) level.G.resize(m, m);
  level.G.noalias() = level.At.transpose() * level.At;
  if (!options.reference_svd && level.G.diagonal().maxCoeff() == 0.0) {
    if (rank) *rank = 0;  // J P = 0 (e.g. every dof it moves is clamped): no step, no rank
    return;
  }
  level.eig.compute(level.G, Eigen::ComputeEigenvectors);
  const auto& ev = level.eig.eigenvalues();
  const double lmax = level.eig.info() == Eigen::Success ? ev[m - 1] : 0.0;
  const double tol2 = options.rank_tolerance * options.rank_tolerance;
  // The eigenvalues carry an absolute error ~ m eps lmax. The p smallest (see
  // kGramSmall, kGramAccurate) are resolved by an SVD of (J P)^T V_small (n x p), which is as
  // accurate as the SVD of the whole level; that needs a clear gap above them.
  bool gram = !options.reference_svd && std::isfinite(lmax) && lmax > 1e-280;
  int p = 0;
  if (gram) {
    const double lambda2 = options.damping * options.damping;
    while (p < m && (ev[p] < kGramSmall * lmax || ev[p] + lambda2 < kGramAccurate * lmax)) ++p;
    if (p > 0 && ev[p] < kGramGap * lmax) gram = false;
    for (int i = p; i < m && gram; ++i) {
      if (std::abs(ev[i] - tol2 * lmax) <= 2e-3 * tol2 * lmax) gram = false;
    }
  }
  if (!gram) {
    solve_level_svd(level, options, dq, rank);
    return;
  }
  const auto& V = level.eig.eigenvectors();
  if (level.tmp.size() != m) level.tmp.resize(m);
  level.tmp.noalias() = V.transpose() * level.r;
  const double lambda2 = options.damping * options.damping;
  const double smax = std::sqrt(lmax);
  const double threshold = options.rank_tolerance * smax;
  if (level.U.rows() != n_ || level.U.cols() != m) level.U.resize(n_, m);
  level.U.noalias() = level.At * V;  // column i: s_i u_i
  // Step along u_i with the damped coefficient s / (s^2 + lambda^2):
  // (J P)^T v_i (v_i . r) / (s_i^2 + lambda^2).
  for (int i = p; i < m; ++i) level.tmp[i] *= 1.0 / (ev[i] + lambda2);
  dq.noalias() += level.U.rightCols(m - p) * level.tmp.tail(m - p);
  int r = 0;
  // Exact rank-thresholded inverse for the projector: the directions join B, largest
  // singular value first (the SVD's order).
  for (int i = m - 1; i >= p && basis_count_ < n_; --i) {
    const double s = std::sqrt(ev[i]);
    if (!(s > threshold)) continue;
    auto u = level.U.col(i);
    u /= s;
    if (append_basis(u)) ++r;
  }
  if (p > 0) {
    // The small singular values: (J P)^T V_small = Us S W^T.
    level.svd.compute(level.U.leftCols(p));
    const auto& sigma = level.svd.singularValues();
    const auto& Us = level.svd.matrixU();
    const auto& W = level.svd.matrixV();
    const int pp = static_cast<int>(sigma.size());
    if (level.y.size() != pp) level.y.resize(pp);
    level.y.noalias() = W.transpose() * level.tmp.head(p);
    for (int i = 0; i < pp; ++i) {
      const double s = sigma[i];
      const bool keep = s > threshold && s > 1e-300;
      level.y[i] *= (keep || lambda2 > 0.0) && s > 0.0 ? s / (s * s + lambda2) : 0.0;
    }
    dq.noalias() += Us * level.y;
    for (int i = 0; i < pp && basis_count_ < n_; ++i) {
      const double s = sigma[i];
      if (!(s > threshold && s > 1e-300)) continue;
      auto b = basis_.col(basis_count_);
      b = Us.col(i);
      if (append_basis(b)) ++r;
    }
  }
  if (rank) *rank = r;
}

void PrioritizedIk::solve_level_svd(Level& level, const PrioritizedIkOptions& options,
                                    Eigen::Ref<Eigen::VectorXd> dq, int* rank) {
  level.svd.compute(level.At);
  const auto& sigma = level.svd.singularValues();
  const auto& U = level.svd.matrixU();  // n x m': right singular vectors of J P
  const auto& V = level.svd.matrixV();  // m x m': left singular vectors of J P
  const int mm = static_cast<int>(sigma.size());
  if (level.tmp.size() != mm) level.tmp.resize(mm);
  level.tmp.noalias() = V.transpose() * level.r;
  const double lambda2 = options.damping * options.damping;
  const double threshold = options.rank_tolerance * (mm > 0 ? sigma[0] : 0.0);
  int r = 0;
  for (int i = 0; i < mm; ++i) {
    const double s = sigma[i];
    // Damped inverse for the step. Without damping, directions below the rank threshold
    // are numerically in the null space of the levels above and are dropped.
    const bool keep = s > threshold && s > 1e-300;
    level.tmp[i] *= (keep || lambda2 > 0.0) && s > 0.0 ? s / (s * s + lambda2) : 0.0;
    // Exact rank-thresholded inverse for the projector: the direction joins B.
    if (keep && basis_count_ < n_) {
      auto b = basis_.col(basis_count_);
      b = U.col(i);
      if (append_basis(b)) ++r;
    }
  }
  dq.noalias() += U * level.tmp;
  if (rank) *rank = r;
}

void PrioritizedIk::solve_levels(const PrioritizedIkOptions& options,
                                 Eigen::Ref<Eigen::VectorXd> dq, PrioritizedIkReport* report) {
  dq.setZero();
  for (int d = 0; d < n_; ++d) {
    if (clamped_[d]) dq[d] = clamp_value_[d];
  }
  basis_count_ = 0;
  // MODEL.md 5.2: the guard level sits just below the joint limits (which are handled by
  // the clamped set) and above every user level.
  int active = 0;
  for (int c = 0; c < guard_count_; ++c) active += guard_active_[c];
  if (active > 0) {
    guard_level_.rows = active;
    size_level_storage(guard_level_.J, guard_level_.e, active, n_);
    int row = 0;
    for (int c = 0; c < guard_count_; ++c) {
      if (!guard_active_[c]) continue;
      guard_level_.J.row(row) = guard_rows_.col(c).transpose();
      guard_level_.e[row] = guard_rhs_[c];
      ++row;
    }
    solve_level(guard_level_, options, dq, nullptr);
  }
  if (report) report->level_rank.assign(level_count_, 0);
  for (int i = 0; i < level_count_; ++i) {
    int rank = 0;
    solve_level(levels_[i], options, dq, &rank);
    if (report) report->level_rank[i] = rank;
  }
  // MODEL.md 5.4: comfort in the last null space, s = -P grad C = -(D g - B B^T g).
  if (report) report->comfort_step = 0.0;
  if (comfort_) {
    s_ = comfort_gradient_;
    for (int d = 0; d < n_; ++d) {
      if (clamped_[d]) s_[d] = 0.0;
    }
    if (basis_count_ > 0) {
      t_.head(basis_count_).noalias() = basis_.leftCols(basis_count_).transpose() * s_;
      s_.noalias() -= basis_.leftCols(basis_count_) * t_.head(basis_count_);
    }
    s_ = -s_;
    const double s2 = s_.squaredNorm();
    if (comfort_matrix_) {
      Rs_.noalias() = *comfort_matrix_ * s_;
      Rs_.array() *= comfort_weights_.array();
    } else {
      Rs_.noalias() = comfort_jacobian_ * s_;
    }
    const double curvature = 2.0 * Rs_.squaredNorm();
    if (s2 > 0.0 && curvature > 0.0) {
      double alpha = options.comfort_gain * s2 / curvature;
      const double biggest = alpha * s_.cwiseAbs().maxCoeff();
      if (biggest > options.comfort_max_step) alpha *= options.comfort_max_step / biggest;
      dq.noalias() += alpha * s_;
      if (report) report->comfort_step = alpha * s_.cwiseAbs().maxCoeff();
    }
  }
}

void PrioritizedIk::solve(const Eigen::Ref<const Eigen::VectorXd>& lower,
                          const Eigen::Ref<const Eigen::VectorXd>& upper,
                          const PrioritizedIkOptions& options, Eigen::Ref<Eigen::VectorXd> dq,
                          PrioritizedIkReport* report) {
  if (lower.size() != n_ || upper.size() != n_ || dq.size() != n_) {
    throw Error("PrioritizedIk::solve: bounds and step need " + std::to_string(n_) + " values");
  }
  std::fill(clamped_.begin(), clamped_.end(), 0);
  guard_active_.assign(guard_count_, 0);
  int passes = 0, clamped = 0;
  // Each pass that changes something adds a clamped dof or an active guard, so n + guards
  // + 1 passes always suffice.
  const int max_passes = n_ + guard_count_ + 1;
  while (passes < max_passes) {
    ++passes;
    solve_levels(options, dq, report);
    bool changed = false;
    for (int d = 0; d < n_; ++d) {
      if (clamped_[d]) continue;
      if (dq[d] < lower[d] - kBoundSlack) {
        clamped_[d] = 1;
        clamp_value_[d] = lower[d];
        changed = true;
      } else if (dq[d] > upper[d] + kBoundSlack) {
        clamped_[d] = 1;
        clamp_value_[d] = upper[d];
        changed = true;
      }
    }
    if (!changed) {
      // MODEL.md 5.2: a guard row is created when the step would raise its torque (above
      // its activation level).
      for (int c = 0; c < guard_count_; ++c) {
        if (guard_active_[c]) continue;
        const double rise = guard_rows_.col(c).dot(dq) - guard_activation_[c];
        if (rise > 1e-12 * (1.0 + guard_norm_[c])) {
          guard_active_[c] = 1;
          changed = true;
        }
      }
    }
    if (!changed) break;
  }
  // Clamped dofs sit exactly at their bound (the final pass started from those values).
  for (int d = 0; d < n_; ++d) {
    if (clamped_[d]) {
      dq[d] = clamp_value_[d];
      ++clamped;
    }
  }
  if (report) {
    report->passes = passes;
    report->clamped = clamped;
    report->active_guards.clear();
    for (int c = 0; c < guard_count_; ++c) {
      if (guard_active_[c]) report->active_guards.push_back(c);
    }
  }
}

}  // namespace halfjoint
