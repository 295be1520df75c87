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
// A comfort direction |P grad C| <= this x |grad C| is rounding noise, or so nearly taken by
// the levels above that its step (capped by comfort_max_step) would buy nothing.
constexpr double kComfortNoise = 1e-8;
// A direction of J P with singular value >= this x |J D|_F is orthogonal to the basis of
// the levels above to ~eps / this (append_block).
constexpr double kWellConditioned = 1e-3;
// A level with |J P|_F <= this x |J D|_F is zero up to rounding: no rank and no step.
constexpr double kZeroLevel = 1e-12;

// Whether the Gram eigen-decomposition of a level decides its rank as an SVD would, and how
// many of its smallest eigenvalues (p) must be resolved by an SVD of (J P)^T V_small.
// The eigenvalues carry an absolute error ~ m eps lmax: the p smallest (kGramSmall,
// kGramAccurate) need a clear gap above them (kGramGap), and no singular value may sit
// within 0.1 % of the rank threshold.
bool gram_decides_rank(const Eigen::VectorXd& ev, double lmax, double thr2, double lambda2,
                       int* small_count) {
  const int m = static_cast<int>(ev.size());
  int p = 0;
  while (p < m && (ev[p] < kGramSmall * lmax || ev[p] + lambda2 < kGramAccurate * lmax)) ++p;
  *small_count = p;
  if (p > 0 && ev[p] < kGramGap * lmax) return false;
  for (int i = p; i < m; ++i) {
    if (std::abs(ev[i] - thr2) <= 2e-3 * thr2) return false;
  }
  return true;
}

void size_level_storage(Eigen::MatrixXd& J, Eigen::VectorXd& e, int rows, int n) {
  if (J.rows() != rows || J.cols() != n) J.resize(rows, n);
  if (e.size() != rows) e.resize(rows);
}

}  // namespace

void PrioritizedIk::resize(int n_dofs) {
  if (n_dofs < 0) throw Error("PrioritizedIk: negative dof count");
  n_ = n_dofs;
  clamped_.assign(n_, 0);
  free_.reserve(n_);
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

Eigen::Ref<const Eigen::VectorXd> PrioritizedIk::guard_row(int c) const {
  if (c < 0 || c >= guard_count_)
    throw Error("PrioritizedIk: no guard candidate " + std::to_string(c));
  return guard_rows_.col(c);
}

double PrioritizedIk::guard_rhs(int c) const {
  guard_row(c);  // the index check
  return guard_rhs_[c];
}

double PrioritizedIk::guard_activation(int c) const {
  guard_row(c);
  return guard_activation_[c];
}

Eigen::MatrixXd PrioritizedIk::comfort_residual_jacobian() const {
  if (!comfort_matrix_) return comfort_jacobian_;
  return comfort_weights_.asDiagonal() * (*comfort_matrix_);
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

int PrioritizedIk::append_block(Eigen::Ref<Eigen::MatrixXd> W, int well) {
  // The columns of W (unit directions of one level, in the coordinates of the free dofs,
  // largest singular value first) join B in turn, each after one Gram-Schmidt pass against
  // B (which keeps B orthonormal against round-off); a column whose norm falls to 0.5 or
  // below is dependent and is dropped. (One block pass B^T W for the whole level costs more
  // than these matrix-vector products at these sizes: Eigen's small-gemm overhead.)
  // The first `well` columns are (J P)^T v / s with s >= kWellConditioned |J D|: P already
  // removed the basis of the levels above from them (to ~eps / kWellConditioned), so their
  // pass runs only against the directions of this level appended before them.
  const int nf = static_cast<int>(free_.size());
  const int r = static_cast<int>(W.cols());
  const int k0 = basis_count_;
  int added = 0;
  for (int j = 0; j < r && basis_count_ < nf; ++j) {
    auto b = W.col(j);
    const int first = j < well ? k0 : 0;
    const int k = basis_count_ - first;
    if (k > 0) {
      const auto B = basis_.block(0, first, nf, k);
      t_.head(k).noalias() = B.transpose() * b;
      b.noalias() -= B * t_.head(k);
    }
    const double norm = b.norm();
    if (!(norm > 0.5)) continue;
    basis_.col(basis_count_).head(nf) = b / norm;
    ++basis_count_;
    ++added;
  }
  return added;
}

void PrioritizedIk::add_free_step(const Eigen::Ref<const Eigen::VectorXd>& step,
                                  Eigen::Ref<Eigen::VectorXd> dq) const {
  const int nf = static_cast<int>(free_.size());
  for (int i = 0; i < nf; ++i) dq[free_[i]] += step[i];
}

// Pass 0 of a level: its rows on the free dofs, transposed, into level.At (nf x m, one
// contiguous column per row) and its residual e - J dq after the levels above (and the
// clamped motion). The guard level reads its active candidates straight from guard_rows_
// (a column each), user levels their Jacobian.
void PrioritizedIk::gather_level(Level& level, Eigen::Ref<const Eigen::VectorXd> dq) {
  const int m = level.rows;
  const int nf = static_cast<int>(free_.size());
  if (level.At.rows() != n_ || level.At.cols() != m) level.At.resize(n_, m);
  if (level.r.size() != m) level.r.resize(m);
  for (int j = 0; j < m; ++j) {
    auto a = level.At.col(j);
    if (level.guard) {
      const int c = active_guard_rows_[j];
      const auto g = guard_rows_.col(c);
      for (int i = 0; i < nf; ++i) a[i] = g[free_[i]];
      level.r[j] = guard_rhs_[c] - g.dot(dq);
    } else {
      for (int i = 0; i < nf; ++i) a[i] = level.J(j, free_[i]);
    }
  }
  if (!level.guard) {
    level.r = level.e;
    level.r.noalias() -= level.J * dq;
  }
}

// Pass 1: the level's scale |J D|_F, its projection (J P)^T and the Gram matrix
// (J P)(J P)^T. Everything is in the coordinates of the free dofs: clamped columns are
// removed from every level (P = D - B B^T, B is zero at clamped dofs), and
// (J P)^T = (J D - (J B) B^T)^T = (J D)^T - B (J D B)^T.
void PrioritizedIk::project_level(Level& level) {
  const int m = level.rows;
  const int k = basis_count_;
  const int nf = static_cast<int>(free_.size());
  auto At = level.At.topRows(nf);
  // Rank threshold: rank_tolerance x |J D|_F, the level's own scale before the projection.
  // J P carries the rounding errors of J D and of the basis of the levels above, which are
  // relative to |J D|, not to the largest singular value of J P: a level whose rows lie
  // (almost) in the span of the levels above has only such values, and they are no rank.
  level.scale = At.norm();
  // Column by column, t = B^T a and a -= B t: two matrix-vector products on contiguous
  // columns. (Eigen's blocked product J B and B (J B)^T packs both operands first, which
  // costs more than the arithmetic at m <= 15 rows and k <= 30 basis columns.)
  if (k > 0) {
    const auto B = basis_.topLeftCorner(nf, k);
    auto t = t_.head(k);
    for (int j = 0; j < m; ++j) {
      auto a = At.col(j);
      t.noalias() = B.transpose() * a;
      a.noalias() -= B * t;
    }
  }
  // (J P)(J P)^T = V S^2 V^T, one dot product of two columns per entry of its lower half.
  if (level.G.rows() != m) level.G.resize(m, m);
  for (int j = 0; j < m; ++j) {
    for (int i = j; i < m; ++i) level.G(i, j) = level.G(j, i) = At.col(i).dot(At.col(j));
  }
}

// Pass 2, the common case: a level of full rank by a clear margin needs no
// eigen-decomposition (the costliest part of a level at these sizes). With G = L L^T,
// lambda_min(G) = 1 / |G^-1|_2 >= 1 / |L^-1|_F^2 and lambda_max <= tr G. When that bound
// puts every eigenvalue where gram_decides_rank would accept it with p = 0 (above
// kGramSmall and kGramAccurate of tr G, singular values 0.2 % above the rank threshold,
// clear of the band in which gram_decides_rank defers to the SVD) and every
// singular value at or above kWellConditioned |J D|, the eigen path would keep all m
// directions, so the same results follow without it:
//   step = sum_i u_i s_i / (s_i^2 + lambda^2) (v_i . r) = (J P)^T (G + lambda^2 I)^-1 r,
//   basis += an orthonormal basis of the range of (J P)^T: Q = (J P)^T L^-T (Cholesky QR;
//   append_block's Gram-Schmidt pass within the level restores the orthogonality it loses,
//   ~eps kappa^2 <= eps / kGramAccurate), in another order but the same subspace, which
//   is all P depends on. Returns false, with nothing changed, when the bound does not hold.
bool PrioritizedIk::full_rank_step(Level& level, double thr2, double lambda2,
                                   Eigen::Ref<Eigen::VectorXd> dq) {
  const int m = level.rows;
  const int nf = static_cast<int>(free_.size());
  if (m > nf - basis_count_) return false;  // the range of (J P)^T has at most nf - k dims
  level.llt.compute(level.G);
  if (level.llt.info() != Eigen::Success) return false;
  level.Linv.setIdentity(m, m);
  level.llt.matrixL().solveInPlace(level.Linv);
  const double lmin = 1.0 / level.Linv.squaredNorm();
  const double trace = level.G.trace();
  const bool clear = std::isfinite(lmin) && lmin >= kGramSmall * trace &&
                     lmin + lambda2 >= kGramAccurate * trace && lmin > 1.004 * thr2 &&
                     lmin >= kWellConditioned * kWellConditioned * level.scale * level.scale;
  if (!clear) return false;
  auto At = level.At.topRows(nf);
  // The damped step.
  if (level.tmp.size() != m) level.tmp.resize(m);
  if (lambda2 > 0.0) {
    level.Gd = level.G;
    level.Gd.diagonal().array() += lambda2;
    level.llt_damped.compute(level.Gd);
    if (level.llt_damped.info() != Eigen::Success) return false;
    level.tmp = level.llt_damped.solve(level.r);
  } else {
    level.tmp = level.llt.solve(level.r);
  }
  auto step = level.step.head(nf);
  step.noalias() = At * level.tmp;
  add_free_step(step, dq);
  // The basis directions: Q = (J P)^T L^-T, column j from columns 0..j of (J P)^T.
  if (level.W.rows() != n_ || level.W.cols() != m) level.W.resize(n_, m);
  auto Q = level.W.topLeftCorner(nf, m);
  for (int j = 0; j < m; ++j) {
    Q.col(j).noalias() = At.leftCols(j + 1) * level.Linv.row(j).head(j + 1).transpose();
  }
  append_block(Q, m);
  return true;
}

// Pass 2 (the Gram path): the damped step along the eigen-directions of G at or above the
// p smallest, then those above the rank threshold join the basis, largest singular value
// first (the SVD's order). Returns the directions added.
int PrioritizedIk::gram_step(Level& level, int p, double threshold, double lambda2,
                             Eigen::Ref<Eigen::VectorXd> dq) {
  const int m = level.rows;
  const int nf = static_cast<int>(free_.size());
  const auto& ev = level.eig.eigenvalues();
  const auto& V = level.eig.eigenvectors();
  auto At = level.At.topRows(nf);
  auto step = level.step.head(nf);
  if (level.tmp.size() != m) level.tmp.resize(m);
  level.tmp.noalias() = V.transpose() * level.r;
  if (level.U.rows() != n_ || level.U.cols() != m) level.U.resize(n_, m);
  auto U = level.U.topRows(nf);
  for (int i = 0; i < m; ++i) U.col(i).noalias() = At * V.col(i);  // s_i u_i
  // Step along u_i with the damped coefficient s / (s^2 + lambda^2):
  // (J P)^T v_i (v_i . r) / (s_i^2 + lambda^2).
  for (int i = p; i < m; ++i) level.tmp[i] *= 1.0 / (ev[i] + lambda2);
  step.noalias() = U.rightCols(m - p) * level.tmp.tail(m - p);
  add_free_step(step, dq);
  // Exact rank-thresholded inverse for the projector.
  if (level.W.rows() != n_ || level.W.cols() != m) level.W.resize(n_, m);
  int c = 0, well = 0;
  for (int i = m - 1; i >= p; --i) {
    const double s = std::sqrt(ev[i]);
    if (!(s > threshold)) continue;
    if (c == well && s >= kWellConditioned * level.scale) ++well;
    level.W.col(c++).head(nf) = U.col(i) / s;
  }
  return append_block(level.W.topLeftCorner(nf, c), well);
}

// Pass 3 (the Gram path, p > 0): the p smallest eigenvalues are too inaccurate to use, so
// their directions come from the SVD (J P)^T V_small = Us S W^T: the damped step along
// them, and those above the rank threshold join the basis. Returns the directions added.
int PrioritizedIk::small_singular_step(Level& level, int p, double threshold, double lambda2,
                                       Eigen::Ref<Eigen::VectorXd> dq) {
  const int nf = static_cast<int>(free_.size());
  const int m = level.rows;
  auto X = level.U.topRows(nf).leftCols(p);  // (J P)^T V_small: columns s_i u_i
  auto step = level.step.head(nf);
  // X = Q R by classical Gram-Schmidt with a second pass (the second restores the
  // orthogonality the first loses however small the columns are), then the SVD of the
  // p x p R: X = (Q Ur) S W^T. The singular values are those of X up to rounding of |X|,
  // as a JacobiSVD of X would give them, for a fraction of its cost (its Householder QR of
  // the nf x p X and the thin U formed from the reflectors).
  if (level.Q.rows() != n_ || level.Q.cols() != m) level.Q.resize(n_, m);
  auto Q = level.Q.topRows(nf);
  if (level.R.rows() != p) level.R.resize(p, p);
  level.R.setZero();
  for (int j = 0; j < p; ++j) {
    auto q = Q.col(j);
    q = X.col(j);
    bool dependent = false;
    if (j > 0) {
      const auto Qj = Q.leftCols(j);
      auto t = t_.head(j);
      double before_second = 0.0;
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) before_second = q.norm();
        t.noalias() = Qj.transpose() * q;
        q.noalias() -= Qj * t;
        level.R.col(j).head(j) += t;
      }
      // Kahan's test: a second pass that removes half of what the first left means the
      // column lies in the span of the ones before (to rounding; always so once p > nf).
      dependent = q.norm() < 0.5 * before_second;
    }
    const double norm = q.norm();
    if (norm > 0.0 && !dependent) {
      level.R(j, j) = norm;
      q /= norm;
    } else {
      q.setZero();
    }
  }
  level.svd.compute(level.R);
  const auto& sigma = level.svd.singularValues();
  const auto& W = level.svd.matrixV();
  if (level.Us.rows() != n_ || level.Us.cols() != m) level.Us.resize(n_, m);
  auto Us = level.Us.topRows(nf).leftCols(p);
  Us.noalias() = Q.leftCols(p) * level.svd.matrixU();
  if (level.y.size() != p) level.y.resize(p);
  level.y.noalias() = W.transpose() * level.tmp.head(p);
  for (int i = 0; i < p; ++i) {
    const double s = sigma[i];
    const bool keep = s > threshold && s > 1e-300;
    level.y[i] *= (keep || lambda2 > 0.0) && s > 0.0 ? s / (s * s + lambda2) : 0.0;
  }
  step.noalias() = Us * level.y;
  add_free_step(step, dq);
  int c = 0;
  for (int i = 0; i < p; ++i) {
    const double s = sigma[i];
    if (s > threshold && s > 1e-300) level.W.col(c++).head(nf) = Us.col(i);
  }
  return append_block(level.W.topLeftCorner(nf, c), 0);
}

// One level (MODEL.md 5.1): project it onto the null space of the levels above, decide
// its rank from the eigen-decomposition of its Gram matrix where that is accurate (else
// the SVD of solve_level_svd), step, and add its directions to the basis.
void PrioritizedIk::solve_level(Level& level, const PrioritizedIkOptions& options,
                                Eigen::Ref<Eigen::VectorXd> dq, int* rank) {
  const int m = level.rows;
  const int nf = static_cast<int>(free_.size());
  if (nf == 0) {  // every dof clamped: J P = 0
    if (rank) *rank = 0;
    return;
  }
  gather_level(level, dq);
  project_level(level);
  const double zero = kZeroLevel * level.scale;
  if (!options.reference_svd && !(level.G.trace() > zero * zero)) {
    // J P = 0 up to rounding (every dof it moves is clamped, or its rows lie in the span of
    // the levels above): no rank, and the damped step would be < 1e-12 |r| / lambda^2.
    if (rank) *rank = 0;
    return;
  }
  if (level.step.size() != n_) level.step.resize(n_);
  const double threshold = options.rank_tolerance * level.scale;
  const double thr2 = threshold * threshold;
  const double lambda2 = options.damping * options.damping;
  if (!options.reference_svd && full_rank_step(level, thr2, lambda2, dq)) {
    if (rank) *rank = m;
    return;
  }
  // Eigenvalues ascending.
  level.eig.compute(level.G, Eigen::ComputeEigenvectors);
  const auto& ev = level.eig.eigenvalues();
  const double lmax = level.eig.info() == Eigen::Success ? ev[m - 1] : 0.0;
  int p = 0;
  const bool gram = !options.reference_svd && std::isfinite(lmax) && lmax > 1e-280 &&
                    gram_decides_rank(ev, lmax, thr2, lambda2, &p);
  if (!gram) {
    solve_level_svd(level, options, dq, rank);
    return;
  }
  int r = gram_step(level, p, threshold, lambda2, dq);
  if (p > 0) r += small_singular_step(level, p, threshold, lambda2, dq);
  if (rank) *rank = r;
}

void PrioritizedIk::solve_level_svd(Level& level, const PrioritizedIkOptions& options,
                                    Eigen::Ref<Eigen::VectorXd> dq, int* rank) {
  const int nf = static_cast<int>(free_.size());
  level.svd.compute(level.At.topRows(nf));
  const auto& sigma = level.svd.singularValues();
  const auto& U = level.svd.matrixU();  // nf x m': right singular vectors of J P
  const auto& V = level.svd.matrixV();  // m x m': left singular vectors of J P
  const int mm = static_cast<int>(sigma.size());
  if (level.tmp.size() != mm) level.tmp.resize(mm);
  level.tmp.noalias() = V.transpose() * level.r;
  const double lambda2 = options.damping * options.damping;
  const double threshold = options.rank_tolerance * level.scale;
  if (level.W.rows() != n_ || level.W.cols() < mm) level.W.resize(n_, std::max(mm, level.rows));
  int c = 0;
  for (int i = 0; i < mm; ++i) {
    const double s = sigma[i];
    // Damped inverse for the step. Without damping, directions below the rank threshold
    // are numerically in the null space of the levels above and are dropped.
    const bool keep = s > threshold && s > 1e-300;
    level.tmp[i] *= (keep || lambda2 > 0.0) && s > 0.0 ? s / (s * s + lambda2) : 0.0;
    // Exact rank-thresholded inverse for the projector: the direction joins B.
    if (keep) level.W.col(c++).head(nf) = U.col(i);
  }
  const int r = append_block(level.W.topLeftCorner(nf, c), 0);
  if (level.step.size() != n_) level.step.resize(n_);
  auto step = level.step.head(nf);
  step.noalias() = U * level.tmp;
  add_free_step(step, dq);
  if (rank) *rank = r;
}

void PrioritizedIk::solve_levels(const PrioritizedIkOptions& options,
                                 Eigen::Ref<Eigen::VectorXd> dq, PrioritizedIkReport* report) {
  free_.clear();
  for (int d = 0; d < n_; ++d) {
    if (clamped_[d]) {
      dq[d] = clamp_value_[d];
    } else {
      dq[d] = 0.0;
      free_.push_back(d);
    }
  }
  const int nf = static_cast<int>(free_.size());
  basis_count_ = 0;
  // MODEL.md 5.2: the guard level sits just below the joint limits (which are handled by
  // the clamped set) and above every user level.
  int active = 0;
  for (int c = 0; c < guard_count_; ++c) active += guard_active_[c];
  if (active > 0) {
    guard_level_.rows = active;
    guard_level_.guard = true;
    active_guard_rows_.clear();
    for (int c = 0; c < guard_count_; ++c) {
      if (guard_active_[c]) active_guard_rows_.push_back(c);
    }
    solve_level(guard_level_, options, dq, nullptr);
  }
  if (report) report->level_rank.assign(level_count_, 0);
  for (int i = 0; i < level_count_; ++i) {
    int rank = 0;
    solve_level(levels_[i], options, dq, &rank);
    if (report) report->level_rank[i] = rank;
  }
  // MODEL.md 5.4: comfort in the last null space, s = -P grad C = -(D g - B B^T g), in the
  // coordinates of the free dofs.
  if (report) report->comfort_step = 0.0;
  if (comfort_ && nf > 0) {
    auto s = s_.head(nf);
    for (int i = 0; i < nf; ++i) s[i] = comfort_gradient_[free_[i]];
    if (basis_count_ > 0) {
      const auto B = basis_.topLeftCorner(nf, basis_count_);
      t_.head(basis_count_).noalias() = B.transpose() * s;
      s.noalias() -= B * t_.head(basis_count_);
    }
    s = -s;
    const double s2 = s.squaredNorm();
    // R s with s scattered to all dofs (0 at clamped ones): one matrix-vector product, which
    // keeps its partial sums in registers across columns (a sum of nf column updates
    // reloads and stores R s for each).
    const Eigen::MatrixXd& R = comfort_matrix_ ? *comfort_matrix_ : comfort_jacobian_;
    comfort_step_.setZero(n_);
    for (int i = 0; i < nf; ++i) comfort_step_[free_[i]] = s[i];
    Rs_.noalias() = R * comfort_step_;
    if (comfort_matrix_) Rs_.array() *= comfort_weights_.array();
    const double curvature = 2.0 * Rs_.squaredNorm();
    // A projected gradient at the rounding level of grad C (every direction it had is
    // taken by the levels above) is no direction: its step length |s|^2 / |R s|^2 would
    // be noise over noise.
    const double g2 = comfort_gradient_.squaredNorm();
    if (s2 > kComfortNoise * kComfortNoise * g2 && curvature > 0.0) {
      double alpha = options.comfort_gain * s2 / curvature;
      const double biggest = alpha * s.cwiseAbs().maxCoeff();
      if (biggest > options.comfort_max_step) alpha *= options.comfort_max_step / biggest;
      for (int i = 0; i < nf; ++i) dq[free_[i]] += alpha * s[i];
      if (report) report->comfort_step = alpha * s.cwiseAbs().maxCoeff();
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
