#pragma once
// Strict-priority inverse kinematics (MODEL.md 5; Baerlocher & Boulic 2004) for one
// linearized step: any number of priority levels, joint limits by the clamping loop, the
// fatigue guards as inequality rows created on the fly, and a gradient-descent term in
// the last null space.
//
// Level i (MODEL.md 5):  dq_i = dq_{i-1} + (J_i P_{i-1})^{+lambda} (e_i - J_i dq_{i-1}),
//                        P_i  = P_{i-1} - (J_i P_{i-1})^+ (J_i P_{i-1}),
// the damped inverse for the step, the exact rank-thresholded inverse for the projector.
// P is never formed: P = D - B B^T with D the diagonal of free (unclamped) dofs and B an
// orthonormal basis of the row spaces of the levels solved so far, grown by the right
// singular vectors of J_i P_{i-1} above the rank threshold. Everything is computed in the
// coordinates of the free dofs (clamped columns are gathered out once per pass), so a pass
// with many clamped dofs is cheap. Both inverses come from the small m x m Gram matrix
// (J P)(J P)^T (m rows, usually <= 15), in one of three ways:
//   - full rank by a clear margin (a Cholesky bound on its smallest eigenvalue puts every
//     singular value where the eigen path would keep it): the damped step
//     (J P)^T (G + lambda^2 I)^-1 r and a Cholesky-QR basis of the same subspace, without
//     an eigen-decomposition (most levels of a humanoid);
//   - otherwise its eigen-decomposition V S^2 V^T: the right singular vectors are
//     (J P)^T V S^-1; directions whose squared singular values are too inaccurate for
//     the rank decision come from an SVD of (J P)^T V_small (a Gram-Schmidt QR and the SVD
//     of its small R);
//   - when the eigen-decomposition cannot decide (a singular value within 0.1 % of the
//     rank threshold, no clear gap), a JacobiSVD of the m x nf matrix, so rank decisions
//     are those of the SVD.
// All three give the same results up to rounding (tests: the JacobiSVD reference path and
// MODEL.md 5 written out with dense projectors). Nothing n x n is factorized or copied.
//
// Rounding noise decides nothing (a round-off change used to move the humanoid by tenths
// of a radian in one frame): the rank threshold is relative to the level's own scale
// |J D| (see rank_tolerance), a level with |J P| <= 1e-12 |J D| is skipped (no rank, no
// step), and a comfort direction |P grad C| <= 1e-8 |grad C| takes no step (its length
// |s|^2 / |R s|^2 would be noise over noise, capped to comfort_max_step).
//
// Inequalities (MODEL.md 5.1, 5.2), the clamping loop: solve; every free dof whose step
// leaves [lower, upper] is fixed at the bound (its column removed from every level, the
// levels' errors reduced by what the clamped motion already does, since e_i - J_i dq
// starts from dq = clamped motion); then every guard candidate whose row the step would
// raise (g . dq > 0) becomes an active row of the guard level, which sits above all user
// levels; re-solve until nothing new is violated. Sets only grow, so it terminates.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <vector>

namespace halfjoint {

// A thin JacobiSVD (U and V thin). Eigen 3.4.90+ (Eigen 5) takes the computation options as
// a template parameter and deprecates passing them to compute(); Eigen 3.3/3.4 only have
// the run-time form. ThinSvd::compute(m) computes the thin U and V with either.
#if EIGEN_VERSION_AT_LEAST(3, 4, 90)
struct ThinSvd : Eigen::JacobiSVD<Eigen::MatrixXd, Eigen::ComputeThinU | Eigen::ComputeThinV> {
  template <typename M>
  ThinSvd& compute(const Eigen::MatrixBase<M>& m) {
    JacobiSVD::compute(m);
    return *this;
  }
};
#else
struct ThinSvd : Eigen::JacobiSVD<Eigen::MatrixXd> {
  template <typename M>
  ThinSvd& compute(const Eigen::MatrixBase<M>& m) {
    JacobiSVD::compute(m, Eigen::ComputeThinU | Eigen::ComputeThinV);
    return *this;
  }
};
#endif

struct PrioritizedIkOptions {
  double damping = 0.05;  // lambda of the damped least-squares step
  // Singular values of J P <= this x |J D|_F (the level on the free dofs, before the
  // projection) are rank loss: J P carries rounding errors relative to |J D| (from J and
  // from the basis of the levels above), so a level whose rows lie in the span of the
  // levels above has no rank, however small its largest (noise) singular value.
  double rank_tolerance = 1e-8;
  // Comfort: gradient descent along s = -P grad C with the step length that minimizes the
  // Gauss-Newton model of C along s (C = |r|^2, grad C = 2 R^T r, R = comfort_jacobian),
  // alpha* = |s|^2 / (2 |R s|^2), times this gain in (0, 1] ...
  double comfort_gain = 0.5;
  double comfort_max_step = 0.05;  // ... and capped at this many radians per dof.
  // Solve every level by a JacobiSVD of the m x n level matrix (the reference the Gram
  // path is tested against; slower).
  bool reference_svd = false;
};

struct PrioritizedIkReport {
  int passes = 0;                  // solves done by the clamping loop
  int clamped = 0;                 // dofs fixed at a bound
  std::vector<int> active_guards;  // indices of active guard candidates, ascending
  std::vector<int> level_rank;     // rank of J_i P_{i-1} per user level (after clamping)
  double comfort_step = 0.0;       // max |dq_d| of the comfort step
};

class PrioritizedIk {
 public:
  // Sizes the solver for n dofs; levels and candidates are kept (cleared) for reuse.
  void resize(int n_dofs);
  int dof_count() const { return n_; }

  // ---- problem definition, rebuilt before each solve without reallocating ----
  // Removes all levels, guard candidates and the comfort term.
  void clear();
  // Appends a level with `rows` rows (solved after the levels added before it); returns
  // its index. Fill jacobian(i) (rows x n) and error(i) (rows).
  int add_level(int rows);
  int level_count() const { return level_count_; }
  Eigen::Ref<Eigen::MatrixXd> jacobian(int level);
  Eigen::Ref<Eigen::VectorXd> error(int level);

  // Guard candidates: the row g (1 x n) and right-hand side b of a row that becomes the
  // equality g dq = b on the guard level when a step gives g dq > activation (b: the
  // inequality g dq <= b is violated; 0: the step would raise g dq).
  void add_guard_candidate(const Eigen::Ref<const Eigen::RowVectorXd>& g, double b,
                           double activation);
  int guard_candidate_count() const { return guard_count_; }

  // Comfort term: grad C (n) and R (rows x n) of the Gauss-Newton model, see options.
  void set_comfort(const Eigen::Ref<const Eigen::VectorXd>& gradient,
                   const Eigen::Ref<const Eigen::MatrixXd>& residual_jacobian);
  // The same with R = diag(row_weights) M, without copying M: `matrix` (rows x n) must
  // stay alive and unchanged until solve() returns.
  void set_comfort(const Eigen::Ref<const Eigen::VectorXd>& gradient,
                   const Eigen::Ref<const Eigen::VectorXd>& row_weights,
                   const Eigen::MatrixXd& matrix);

  // ---- the problem as defined, read-only (inspection, tests) ----
  Eigen::Ref<const Eigen::MatrixXd> jacobian(int level) const { return levels_.at(level).J; }
  Eigen::Ref<const Eigen::VectorXd> error(int level) const { return levels_.at(level).e; }
  // Guard candidate c: its row g (n), right-hand side b and activation level.
  Eigen::Ref<const Eigen::VectorXd> guard_row(int c) const;
  double guard_rhs(int c) const;
  double guard_activation(int c) const;
  bool has_comfort() const { return comfort_; }
  const Eigen::VectorXd& comfort_gradient() const { return comfort_gradient_; }
  // R of the comfort term's Gauss-Newton model (formed from the row weights if need be).
  Eigen::MatrixXd comfort_residual_jacobian() const;

  // One step: dq (n) with lower <= dq <= upper per dof (bounds on the step, e.g. joint
  // range minus the current angle; may be -inf/+inf). A bound pair that excludes 0 pulls
  // the dof back inside.
  void solve(const Eigen::Ref<const Eigen::VectorXd>& lower,
             const Eigen::Ref<const Eigen::VectorXd>& upper, const PrioritizedIkOptions& options,
             Eigen::Ref<Eigen::VectorXd> dq, PrioritizedIkReport* report = nullptr);

 private:
  struct Level {
    bool guard = false;  // the guard level: rows from guard_rows_ (active_guard_rows_), no J
    Eigen::MatrixXd J;   // rows x n
    Eigen::VectorXd e;   // rows
    Eigen::MatrixXd At;  // n x rows capacity; first nf rows: (J P)^T on the free dofs
    Eigen::MatrixXd G;   // rows x rows, (J P)(J P)^T
    Eigen::MatrixXd U;   // n x rows capacity; first nf rows: (J P)^T V
    Eigen::VectorXd r, tmp, y;
    Eigen::VectorXd step;   // n capacity: a step in free-dof coordinates
    Eigen::MatrixXd W;      // n x rows capacity: the level's directions joining the basis
    Eigen::MatrixXd Q, Us;  // n x rows capacity: small_singular_step's Q and Q Ur
    Eigen::MatrixXd R;      // p x p: its R
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig;
    Eigen::LLT<Eigen::MatrixXd> llt, llt_damped;  // full_rank_step: G and G + lambda^2 I
    Eigen::MatrixXd Linv, Gd;
    ThinSvd svd;
    int rows = 0;
    double scale = 0.0;  // |J D|_F of the current pass (rank threshold: rank_tolerance x it)
  };
  // One pass of all levels with the current clamped set and active guards.
  void solve_levels(const PrioritizedIkOptions& options, Eigen::Ref<Eigen::VectorXd> dq,
                    PrioritizedIkReport* report);
  void solve_level(Level& level, const PrioritizedIkOptions& options,
                   Eigen::Ref<Eigen::VectorXd> dq, int* rank);
  // The passes of solve_level: the level's rows on the free dofs and its residual; its
  // projection and Gram matrix; the step and
  // basis directions from the eigen-decomposition; those of the p smallest eigenvalues
  // from a small SVD (the .cpp says why).
  void gather_level(Level& level, Eigen::Ref<const Eigen::VectorXd> dq);
  void project_level(Level& level);
  // The step and basis directions of a level of full rank by a clear margin, without the
  // eigen-decomposition; false (nothing changed) when the margin is not certain.
  bool full_rank_step(Level& level, double thr2, double lambda2, Eigen::Ref<Eigen::VectorXd> dq);
  int gram_step(Level& level, int p, double threshold, double lambda2,
                Eigen::Ref<Eigen::VectorXd> dq);
  int small_singular_step(Level& level, int p, double threshold, double lambda2,
                          Eigen::Ref<Eigen::VectorXd> dq);
  // The JacobiSVD path of solve_level (level.At and level.r already formed).
  void solve_level_svd(Level& level, const PrioritizedIkOptions& options,
                       Eigen::Ref<Eigen::VectorXd> dq, int* rank);
  // Appends the columns of W (nf x r, free-dof coordinates, overwritten) to the basis
  // after one Gram-Schmidt pass, each if its norm stays > 0.5; returns how many it did.
  // The first `well` columns are well-conditioned directions of J P (see the .cpp).
  int append_block(Eigen::Ref<Eigen::MatrixXd> W, int well);
  // dq[free_[i]] += step[i].
  void add_free_step(const Eigen::Ref<const Eigen::VectorXd>& step,
                     Eigen::Ref<Eigen::VectorXd> dq) const;

  int n_ = 0;
  std::vector<Level> levels_;
  int level_count_ = 0;
  Level guard_level_;
  Eigen::MatrixXd guard_rows_;  // n x candidates: row c of the guards is column c (capacity grows)
  Eigen::VectorXd guard_rhs_, guard_activation_, guard_norm_;
  int guard_count_ = 0;
  std::vector<char> guard_active_;
  std::vector<int> active_guard_rows_;  // the guard level's rows: active candidates, ascending
  bool comfort_ = false;
  Eigen::VectorXd comfort_gradient_;
  Eigen::MatrixXd comfort_jacobian_;
  const Eigen::MatrixXd* comfort_matrix_ = nullptr;  // set_comfort with row weights
  Eigen::VectorXd comfort_weights_;
  // Active set and null-space basis.
  std::vector<char> clamped_;
  Eigen::VectorXd clamp_value_;
  Eigen::MatrixXd basis_;  // n x n capacity; B (nf x basis_count_) on the free dofs
  int basis_count_ = 0;
  Eigen::VectorXd s_, t_, Rs_;
  Eigen::VectorXd comfort_step_;  // n: the comfort direction on all dofs (0 at clamped ones)
  std::vector<int> free_;         // free (unclamped) dofs of the current pass, ascending
};

}  // namespace halfjoint
