// The prioritized IK at the humanoid's size against MODEL.md 5 written out densely: n x n
// projectors P_i = P_{i-1} - (J_i P_{i-1})^+ (J_i P_{i-1}) from full SVDs, the damped step,
// the comfort term in the last null space and the clamping loop, with none of the solver's
// machinery (no basis, no Gram matrices, no free-dof coordinates). The problems are the real
// ones: every IK iteration of the 90-dof humanoid reaching with four goals over the centre
// of mass (levels of 2, 6 and 6 rows, guard candidates from the torque gradient of fatigued
// half-joints, comfort from the muscle torques, joint limits and the frame's velocity box),
// taken from the simulation as it runs. These tests pin the solver's results, not its
// arithmetic: any faster solve must give the same steps within 1e-9.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "halfjoint/prioritized_ik.hpp"
#include "halfjoint/simulation.hpp"
#include "test_support.hpp"

namespace halfjoint {
namespace {

struct DenseProblem {
  std::vector<Eigen::MatrixXd> J;  // user levels, in priority order
  std::vector<Eigen::VectorXd> e;
  std::vector<Eigen::VectorXd> guard_row;
  std::vector<double> guard_rhs, guard_activation;
  bool comfort = false;
  Eigen::VectorXd comfort_gradient;
  Eigen::MatrixXd comfort_R;
  Eigen::VectorXd lower, upper;
};

DenseProblem problem_of(const Simulation& sim) {
  const PrioritizedIk& ik = sim.last_ik_problem();
  DenseProblem p;
  for (int l = 0; l < ik.level_count(); ++l) {
    p.J.emplace_back(ik.jacobian(l));
    p.e.emplace_back(ik.error(l));
  }
  for (int c = 0; c < ik.guard_candidate_count(); ++c) {
    p.guard_row.emplace_back(ik.guard_row(c));
    p.guard_rhs.push_back(ik.guard_rhs(c));
    p.guard_activation.push_back(ik.guard_activation(c));
  }
  p.comfort = ik.has_comfort();
  if (p.comfort) {
    p.comfort_gradient = ik.comfort_gradient();
    p.comfort_R = ik.comfort_residual_jacobian();
  }
  p.lower = sim.last_ik_lower();
  p.upper = sim.last_ik_upper();
  return p;
}

struct DenseResult {
  Eigen::VectorXd dq;
  int passes = 0;
  std::vector<int> active_guards;
  std::vector<int> clamped;
};

// One level of MODEL.md 5.1 on the dense projector P: the damped step along J P's singular
// directions and P minus the directions above the rank threshold (rank_tolerance x |J D|_F,
// |J D| the level on the free dofs; a level with |J P| <= 1e-12 |J D| is zero). D, the
// diagonal of the free dofs, is applied to every direction: in exact arithmetic they lie in
// the range of P, which is within D's, and without it the rounding noise of a level that
// barely touches the free dofs (|J D| ~ 1e-17) would move clamped dofs.
void dense_level(const Eigen::MatrixXd& J, const Eigen::VectorXd& e, const Eigen::MatrixXd& D,
                 const PrioritizedIkOptions& o, Eigen::MatrixXd& P, Eigen::VectorXd& dq) {
  const double scale = (J * D).norm();
  const Eigen::MatrixXd JP = J * P;
  if (!(JP.norm() > 1e-12 * scale)) return;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(JP, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd r = e - J * dq;
  const double lambda2 = o.damping * o.damping;
  const double threshold = o.rank_tolerance * scale;
  for (int i = 0; i < svd.singularValues().size(); ++i) {
    const double s = svd.singularValues()[i];
    const Eigen::VectorXd v = D * svd.matrixV().col(i);
    const double ur = svd.matrixU().col(i).dot(r);
    if (s > threshold || (lambda2 > 0.0 && s > 0.0)) dq += s / (s * s + lambda2) * ur * v;
    if (s > threshold) P -= v * v.transpose();
  }
}

DenseResult dense_solve(const DenseProblem& p, const PrioritizedIkOptions& o) {
  const int n = static_cast<int>(p.lower.size());
  const int guards = static_cast<int>(p.guard_row.size());
  std::vector<char> clamped(n, 0), active(guards, 0);
  Eigen::VectorXd clamp_value = Eigen::VectorXd::Zero(n);
  DenseResult out;
  for (out.passes = 1; out.passes <= n + guards + 1; ++out.passes) {
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd dq = Eigen::VectorXd::Zero(n);
    for (int d = 0; d < n; ++d) {
      if (clamped[d]) {
        dq[d] = clamp_value[d];
      } else {
        D(d, d) = 1.0;
      }
    }
    Eigen::MatrixXd P = D;
    // MODEL.md 5.2: the active guard rows are one level above every user level.
    std::vector<int> rows;
    for (int c = 0; c < guards; ++c) {
      if (active[c]) rows.push_back(c);
    }
    if (!rows.empty()) {
      Eigen::MatrixXd G(rows.size(), n);
      Eigen::VectorXd b(rows.size());
      for (size_t k = 0; k < rows.size(); ++k) {
        G.row(static_cast<int>(k)) = p.guard_row[rows[k]].transpose();
        b[static_cast<int>(k)] = p.guard_rhs[rows[k]];
      }
      dense_level(G, b, D, o, P, dq);
    }
    for (size_t l = 0; l < p.J.size(); ++l) dense_level(p.J[l], p.e[l], D, o, P, dq);
    // MODEL.md 5.4: s = -P grad C, alpha = gain |s|^2 / (2 |R s|^2), capped per dof.
    if (p.comfort) {
      const Eigen::VectorXd s = -P * p.comfort_gradient;
      const double curvature = 2.0 * (p.comfort_R * s).squaredNorm();
      if (s.squaredNorm() > 1e-16 * p.comfort_gradient.squaredNorm() && curvature > 0.0) {
        double alpha = o.comfort_gain * s.squaredNorm() / curvature;
        const double biggest = alpha * s.cwiseAbs().maxCoeff();
        if (biggest > o.comfort_max_step) alpha *= o.comfort_max_step / biggest;
        dq += alpha * s;
      }
    }
    bool changed = false;
    for (int d = 0; d < n; ++d) {
      if (clamped[d]) continue;
      if (dq[d] < p.lower[d] - 1e-12 || dq[d] > p.upper[d] + 1e-12) {
        clamped[d] = 1;
        clamp_value[d] = dq[d] < p.lower[d] ? p.lower[d] : p.upper[d];
        changed = true;
      }
    }
    if (!changed) {
      for (int c = 0; c < guards; ++c) {
        const double rise = p.guard_row[c].dot(dq) - p.guard_activation[c];
        if (!active[c] && rise > 1e-12 * (1.0 + p.guard_row[c].norm())) {
          active[c] = 1;
          changed = true;
        }
      }
    }
    if (!changed) {
      for (int d = 0; d < n; ++d) {
        if (clamped[d]) {
          dq[d] = clamp_value[d];
          out.clamped.push_back(d);
        }
      }
      for (int c = 0; c < guards; ++c) {
        if (active[c]) out.active_guards.push_back(c);
      }
      out.dq = dq;
      return out;
    }
  }
  ADD_FAILURE() << "the dense clamping loop did not terminate";
  return out;
}

// Runs the humanoid with at most `iterations` IK steps a frame from the same start, and
// compares the solver on the last iteration's problem of every frame with the dense
// reference. Returns the largest difference of dq.
double compare_over_frames(int iterations, int frames, int* solves_with_guards,
                           int* solves_with_clamps, int* max_passes) {
  SimulationOptions o;
  o.max_iterations = iterations;
  o.tolerance = 1e-300;  // every frame takes all its iterations (as the benchmark)
  const test::Humanoid h = test::make_humanoid();
  Simulation sim = test::humanoid_reach_simulation(h, o);
  double worst = 0.0;
  for (int frame = 0; frame < frames; ++frame) {
    sim.step(1.0 / 24, 1.0 / 24);
    const DenseProblem p = problem_of(sim);
    PrioritizedIk ik = sim.last_ik_problem();  // a copy: the simulation's stays as it was
    Eigen::VectorXd dq(p.lower.size());
    PrioritizedIkReport report;
    ik.solve(p.lower, p.upper, o.ik, dq, &report);
    const DenseResult ref = dense_solve(p, o.ik);
    EXPECT_EQ(report.passes, ref.passes) << "frame " << frame;
    EXPECT_EQ(report.active_guards, ref.active_guards) << "frame " << frame;
    EXPECT_EQ(report.clamped, static_cast<int>(ref.clamped.size())) << "frame " << frame;
    const double diff = (dq - ref.dq).cwiseAbs().maxCoeff();
    EXPECT_LT(diff, 1e-9) << "frame " << frame << ", |dq| " << dq.cwiseAbs().maxCoeff();
    worst = std::max(worst, diff);
    *solves_with_guards += ref.active_guards.empty() ? 0 : 1;
    *solves_with_clamps += ref.clamped.empty() ? 0 : 1;
    *max_passes = std::max(*max_passes, ref.passes);
  }
  return worst;
}

// The first IK iteration of each frame (the guard rows' right-hand sides come from the
// frame's start) and the tenth (the benchmark's clamp-heavy late iterations).
TEST(PrioritizedIkDenseReference, HumanoidSolvesEqualMODEL5WrittenOut) {
  for (const int iterations : {1, 10}) {
    int guards = 0, clamps = 0, passes = 0;
    const int frames = 40;
    const double worst = compare_over_frames(iterations, frames, &guards, &clamps, &passes);
    // The problems exercise what they should: fatigued half-joints' guard rows, joint
    // limits and several clamping passes.
    EXPECT_GT(guards, frames / 4) << iterations;
    EXPECT_GT(clamps, frames / 4) << iterations;
    EXPECT_GE(passes, 4) << iterations;
    RecordProperty("worst_dq_difference_" + std::to_string(iterations), std::to_string(worst));
  }
}

}  // namespace
}  // namespace halfjoint
