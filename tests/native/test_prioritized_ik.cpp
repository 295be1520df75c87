// Strict-priority IK (prioritized_ik.hpp) on linear problems, and through the simulation
// loop on random skeletons: priorities, the clamping loop, guards, convergence.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <vector>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/prioritized_ik.hpp"
#include "halfjoint/simulation.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

Eigen::MatrixXd random_matrix(Rng& rng, int r, int c) {
  Eigen::MatrixXd M(r, c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) M(i, j) = uniform(rng, -1, 1);
  return M;
}

Eigen::VectorXd random_vector(Rng& rng, int n) { return random_matrix(rng, n, 1); }

const Eigen::VectorXd kInf(int n, double sign) {
  return Eigen::VectorXd::Constant(n, sign * std::numeric_limits<double>::infinity());
}

// A chain with limits on every dof: random axes, lengths, masses.
Skeleton limited_chain(Rng& rng, int bones, double range) {
  Skeleton sk = random_skeleton(rng, chain_options(bones));
  Skeleton out;
  for (const Bone& b : sk.bones()) {
    BoneSpec s{b.name, b.parent, b.head, b.tail, {}, {}, b.mass, b.com};
    for (int d = b.first_dof; d < b.first_dof + b.dof_count; ++d) {
      s.axes.push_back(sk.dof(d).axis);
      const double lo = -uniform(rng, 0.1, range), hi = uniform(rng, 0.1, range);
      s.limits.emplace_back(lo, hi);
    }
    out.add_bone(s);
  }
  return out;
}

// A planar chain in the x-y plane rotating about z, unlimited, massless.
Skeleton planar_chain(int bones, double length) {
  Skeleton sk;
  for (int i = 0; i < bones; ++i) {
    sk.add_bone({"b" + std::to_string(i),
                 i - 1,
                 Vec3(i * length, 0, 0),
                 Vec3((i + 1) * length, 0, 0),
                 {Vec3::UnitZ()},
                 {},
                 0.0,
                 0.5});
  }
  return sk;
}

SimulationOptions ik_only() {
  SimulationOptions o;
  o.guards = false;
  o.comfort = false;
  o.v_max = 100.0;
  return o;
}

}  // namespace

TEST(PrioritizedIk, LowerLevelNeverDisturbsAHigherOneWhenTheyConflict) {
  Rng rng(1);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = uniform_int(rng, 3, 8);
    const int m1 = uniform_int(rng, 1, n - 1), m2 = n - m1 + uniform_int(rng, 1, 3);
    const Eigen::MatrixXd J1 = random_matrix(rng, m1, n), J2 = random_matrix(rng, m2, n);
    const Eigen::VectorXd e1 = random_vector(rng, m1), e2 = random_vector(rng, m2);
    PrioritizedIk ik;
    ik.resize(n);
    PrioritizedIkOptions opt;
    opt.damping = trial % 2 ? 0.0 : 0.05;
    Eigen::VectorXd alone(n), both(n);
    ik.add_level(m1);
    ik.jacobian(0) = J1;
    ik.error(0) = e1;
    ik.solve(kInf(n, -1), kInf(n, 1), opt, alone);
    ik.add_level(m2);
    ik.jacobian(1) = J2;
    ik.error(1) = e2;
    ik.solve(kInf(n, -1), kInf(n, 1), opt, both);
    EXPECT_LT((J1 * both - J1 * alone).norm(), 1e-10) << "trial " << trial;
    if (opt.damping == 0.0) {
      EXPECT_LT((J1 * both - e1).norm(), 1e-9);
    }
  }
}

TEST(PrioritizedIk, CompatibleLevelsAreAllMet) {
  Rng rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = uniform_int(rng, 6, 12);
    PrioritizedIk ik;
    ik.resize(n);
    std::vector<Eigen::MatrixXd> J;
    std::vector<Eigen::VectorXd> e;
    int rows = 0;
    for (int l = 0; l < 3; ++l) {
      const int m = uniform_int(rng, 1, 2);
      rows += m;
      J.push_back(random_matrix(rng, m, n));
      e.push_back(random_vector(rng, m));
      ik.add_level(m);
      ik.jacobian(l) = J.back();
      ik.error(l) = e.back();
    }
    ASSERT_LE(rows, n);
    PrioritizedIkOptions opt;
    opt.damping = 0.0;
    Eigen::VectorXd dq(n);
    PrioritizedIkReport report;
    ik.solve(kInf(n, -1), kInf(n, 1), opt, dq, &report);
    for (int l = 0; l < 3; ++l) EXPECT_LT((J[l] * dq - e[l]).norm(), 1e-9) << trial;
    EXPECT_EQ(report.clamped, 0);
  }
}

TEST(PrioritizedIk, ClampingLoopKeepsEveryDofInsideItsBounds) {
  Rng rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 2, 10);
    PrioritizedIk ik;
    ik.resize(n);
    const int levels = uniform_int(rng, 1, 3);
    for (int l = 0; l < levels; ++l) {
      const int m = uniform_int(rng, 1, n);
      ik.add_level(m);
      ik.jacobian(l) = random_matrix(rng, m, n);
      ik.error(l) = 3.0 * random_vector(rng, m);
    }
    Eigen::VectorXd lo(n), hi(n), dq(n);
    for (int d = 0; d < n; ++d) {
      lo[d] = -uniform(rng, 0.0, 0.3);
      hi[d] = uniform(rng, 0.0, 0.3);
    }
    if (trial % 3 == 0) {
      ik.set_comfort(random_vector(rng, n), random_matrix(rng, n, n));
    }
    PrioritizedIkReport report;
    ik.solve(lo, hi, PrioritizedIkOptions{}, dq, &report);
    for (int d = 0; d < n; ++d) {
      EXPECT_GE(dq[d], lo[d] - 1e-12);
      EXPECT_LE(dq[d], hi[d] + 1e-12);
    }
    EXPECT_LE(report.passes, n + 1);
  }
}

TEST(PrioritizedIk, ClampedMotionIsCompensatedByTheFreeDofs) {
  // Two dofs move a 1-D task equally; the first is blocked at 0.1: the second must do the
  // rest of the task (the error is reduced by what the clamped motion already does).
  PrioritizedIk ik;
  ik.resize(2);
  ik.add_level(1);
  ik.jacobian(0) << 1.0, 1.0;
  ik.error(0) << 1.0;
  Eigen::Vector2d lo(-1, -1), hi(0.1, 5), dq;
  PrioritizedIkOptions opt;
  opt.damping = 0.0;
  ik.solve(lo, hi, opt, dq);
  EXPECT_NEAR(dq[0], 0.1, 1e-15);
  EXPECT_NEAR(dq[1], 0.9, 1e-12);
}

TEST(PrioritizedIk, GuardRowIsCreatedOnlyWhenTheStepWouldRaiseItsTorque) {
  // Task: move x by 1 with 2 dofs (x = q0 + q1). Guard on "torque" g = (1, 0): the task's
  // minimum-norm step raises it, so the guard row g dq = -0.1 is added and outranks the task.
  PrioritizedIk ik;
  ik.resize(2);
  ik.add_level(1);
  ik.jacobian(0) << 1.0, 1.0;
  ik.error(0) << 1.0;
  ik.add_guard_candidate(Eigen::RowVector2d(1.0, 0.0), -0.1, 0.0);
  ik.add_guard_candidate(Eigen::RowVector2d(0.0, -1.0), -0.1,
                         0.0);  // lowered by the step: stays off
  PrioritizedIkOptions opt;
  opt.damping = 0.0;
  Eigen::Vector2d dq;
  PrioritizedIkReport report;
  ik.solve(kInf(2, -1), kInf(2, 1), opt, dq, &report);
  ASSERT_EQ(report.active_guards, std::vector<int>{0});
  EXPECT_NEAR(dq[0], -0.1, 1e-12);
  EXPECT_NEAR(dq[0] + dq[1], 1.0, 1e-12);  // the task is still met through the other dof
}

TEST(PrioritizedIk, ComfortStaysInTheLastNullSpace) {
  Rng rng(4);
  const int n = 6;
  PrioritizedIk ik;
  ik.resize(n);
  const Eigen::MatrixXd J = random_matrix(rng, 3, n);
  const Eigen::VectorXd e = random_vector(rng, 3);
  ik.add_level(3);
  ik.jacobian(0) = J;
  ik.error(0) = e;
  Eigen::VectorXd without(n), with(n);
  ik.solve(kInf(n, -1), kInf(n, 1), PrioritizedIkOptions{}, without);
  ik.set_comfort(random_vector(rng, n), random_matrix(rng, n, n));
  PrioritizedIkReport report;
  ik.solve(kInf(n, -1), kInf(n, 1), PrioritizedIkOptions{}, with, &report);
  EXPECT_GT(report.comfort_step, 0.0);
  EXPECT_LT((J * with - J * without).norm(), 1e-12);
}

// A level whose rows lie in the span of a level above has J P = 0 up to rounding: it gets
// no rank (the rank threshold is relative to |J D|, not to the noise of J P), so the comfort
// term keeps the whole null space of the level above. Both solver paths agree.
TEST(PrioritizedIk, LevelInTheSpanOfTheLevelsAboveHasNoRank) {
  Rng rng(11);
  const int n = 9;
  for (int trial = 0; trial < 20; ++trial) {
    PrioritizedIk ik;
    ik.resize(n);
    const Eigen::MatrixXd J0 = random_matrix(rng, 4, n);
    ik.add_level(4);
    ik.jacobian(0) = J0;
    ik.error(0) = random_vector(rng, 4);
    ik.add_level(3);
    ik.jacobian(1) = random_matrix(rng, 3, 4) * J0;
    ik.error(1) = random_vector(rng, 3);
    const Eigen::VectorXd g = random_vector(rng, n);
    const Eigen::MatrixXd R = random_matrix(rng, n, n);
    ik.set_comfort(g, R);
    for (const bool reference : {false, true}) {
      for (const double damping : {0.05, 0.0}) {
        PrioritizedIkOptions o;
        o.reference_svd = reference;
        o.damping = damping;
        o.comfort_max_step = 1e9;  // the exact Gauss-Newton step, uncapped
        Eigen::VectorXd dq(n);
        PrioritizedIkReport report;
        ik.solve(kInf(n, -1), kInf(n, 1), o, dq, &report);
        EXPECT_EQ(report.level_rank, (std::vector<int>{4, 0})) << trial;
        // Exact reference: the level-0 step plus comfort along -(I - J0^+ J0) g.
        const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(n, n) -
                                  J0.completeOrthogonalDecomposition().pseudoInverse() * J0;
        const Eigen::VectorXd s = -P * g;
        const double alpha = o.comfort_gain * s.squaredNorm() / (2.0 * (R * s).squaredNorm());
        Eigen::VectorXd without(n);
        ik.set_comfort(Eigen::VectorXd::Zero(n), R);
        ik.solve(kInf(n, -1), kInf(n, 1), o, without);
        ik.set_comfort(g, R);
        EXPECT_LT((dq - without - alpha * s).cwiseAbs().maxCoeff(), 1e-9) << trial;
        EXPECT_NEAR(report.comfort_step, alpha * s.cwiseAbs().maxCoeff(), 1e-9) << trial;
      }
    }
  }
}

// With as many independent rows as dofs there is no null space left: the projected comfort
// gradient is rounding noise and takes no step (its step length would be noise / noise).
TEST(PrioritizedIk, ComfortWithoutANullSpaceTakesNoStep) {
  Rng rng(12);
  const int n = 5;
  for (int trial = 0; trial < 20; ++trial) {
    PrioritizedIk ik;
    ik.resize(n);
    const Eigen::MatrixXd J = random_matrix(rng, n, n);
    const Eigen::VectorXd e = 0.1 * random_vector(rng, n);
    ik.add_level(n);
    ik.jacobian(0) = J;
    ik.error(0) = e;
    Eigen::VectorXd without(n), with(n);
    ik.solve(kInf(n, -1), kInf(n, 1), PrioritizedIkOptions{}, without);
    ik.set_comfort(random_vector(rng, n), random_matrix(rng, n, n));
    PrioritizedIkReport report;
    ik.solve(kInf(n, -1), kInf(n, 1), PrioritizedIkOptions{}, with, &report);
    EXPECT_EQ(report.comfort_step, 0.0) << trial;
    EXPECT_TRUE(with == without) << trial;
  }
}

TEST(PrioritizedIkSimulation, JointLimitsAreNeverExceededForRandomTargets) {
  Rng rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = limited_chain(rng, uniform_int(rng, 2, 6), 1.5);
    SimulationOptions opt = ik_only();
    opt.comfort = trial % 2 == 0;
    Simulation sim(sk, std::nullopt, opt);
    Task t;
    t.bone = sk.bone_count() - 1;
    t.point = sk.bone(t.bone).tail;
    t.target_position = sk.bone(0).head + 2.0 * random_unit_vector(rng);
    sim.add_task(t);
    for (int frame = 0; frame < 40; ++frame) {
      if (frame % 10 == 0) {
        sim.set_position_target(0, sk.bone(0).head + uniform(rng, 0, 2) * random_unit_vector(rng));
      }
      const SimulationFrame& f = sim.step(1.0 / 24, 1.0 / 24);
      for (int d = 0; d < sk.dof_count(); ++d) {
        ASSERT_GE(f.angles[d], sk.dof(d).q_min - 1e-12) << "trial " << trial << " dof " << d;
        ASSERT_LE(f.angles[d], sk.dof(d).q_max + 1e-12) << "trial " << trial << " dof " << d;
      }
    }
  }
}

TEST(PrioritizedIkSimulation, ReachableTargetsConverge) {
  Rng rng(6);
  int converged = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Skeleton sk = limited_chain(rng, uniform_int(rng, 3, 6), 1.2);
    while (sk.dof_count() < 4) sk = limited_chain(rng, uniform_int(rng, 3, 6), 1.2);
    Simulation sim(sk, std::nullopt, ik_only());
    // A target that some pose inside the limits reaches.
    Eigen::VectorXd q(sk.dof_count());
    for (int d = 0; d < sk.dof_count(); ++d) {
      q[d] = uniform(rng, sk.dof(d).q_min, sk.dof(d).q_max) * 0.8;
    }
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    Task t;
    t.bone = sk.bone_count() - 1;
    t.point = sk.bone(t.bone).tail;
    t.target_position = ws.tail[t.bone];
    sim.add_task(t);
    double err = 1.0;
    for (int frame = 0; frame < 200 && err > 1e-3; ++frame) {
      err = sim.step(1.0 / 24, 1.0 / 24).task_errors[0];
    }
    converged += err <= 1e-3;
  }
  // Joint limits can trap a local method in a few cases; the large majority converge.
  EXPECT_GE(converged, 18);
}

TEST(PrioritizedIkSimulation, UnreachableTargetEndsAtTheClosestPointWithoutJitter) {
  const Skeleton sk = planar_chain(3, 0.3);
  Simulation sim(sk, std::nullopt, ik_only());
  Eigen::VectorXd q0(3);
  q0 << 0.4, -0.6, 0.5;
  sim.set_angles(q0);
  Task t;
  t.bone = 2;
  t.point = sk.bone(2).tail;
  t.target_position = Vec3(1.2, 1.5, 0.0);  // 1.92 m away, reach 0.9 m
  sim.add_task(t);
  Eigen::VectorXd previous = sim.angles();
  double change = 0.0;
  for (int frame = 0; frame < 400; ++frame) {
    const SimulationFrame& f = sim.step(1.0 / 24, 1.0 / 24);
    change = (f.angles - previous).cwiseAbs().maxCoeff();
    previous = f.angles;
  }
  EXPECT_LT(change, 1e-6);
  const Vec3 closest = 0.9 * t.target_position.normalized();
  EXPECT_NEAR(sim.last_frame().task_errors[0], (t.target_position - closest).norm(), 1e-3);
}

TEST(PrioritizedIkSimulation, HigherPriorityTaskHoldsWhenALowerOneConflicts) {
  // Planar 3-link chain: level 0 puts the tip on a reachable point, level 1 asks the
  // middle joint to go somewhere incompatible. The tip must still converge.
  const Skeleton sk = planar_chain(3, 0.3);
  Simulation sim(sk, std::nullopt, ik_only());
  sim.set_angles(Eigen::Vector3d(0.3, 0.3, 0.3));
  Task tip;
  tip.bone = 2;
  tip.point = sk.bone(2).tail;
  tip.target_position = Vec3(0.5, 0.4, 0.0);
  tip.priority = 0;
  Task mid;
  mid.bone = 1;
  mid.point = sk.bone(1).tail;
  mid.target_position = Vec3(-0.5, -0.5, 0.0);
  mid.priority = 1;
  sim.add_task(tip);
  sim.add_task(mid);
  for (int frame = 0; frame < 200; ++frame) sim.step(1.0 / 24, 1.0 / 24);
  EXPECT_LT(sim.last_frame().task_errors[0], 1e-3);
  EXPECT_GT(sim.last_frame().task_errors[1], 0.1);  // it could not be met
}

// The shortcut for levels of full rank (no eigen-decomposition, full_rank_step) and the
// eigen and SVD paths must decide and step alike, also at the edges of the shortcut's
// acceptance: a singular value just above, at or just below the rank threshold, one where
// the Gram path stops resolving (s^2 + lambda^2 ~ 1e-6 s_max^2), one near kWellConditioned,
// exact rank loss, and rows of very different size. Levels J = U diag(s) V^T with chosen s
// under a random level above that acts on other dofs (so J P = J keeps the chosen s); the
// reference is the JacobiSVD path (reference_svd).
TEST(PrioritizedIk, FullRankShortcutAgreesWithTheSvdPathAtItsEdges) {
  Rng rng(21);
  const int n = 12;
  const double tol = PrioritizedIkOptions{}.rank_tolerance;
  // The third singular value of {1, 0.2, x} at f times the threshold tol |J|_F.
  auto at_threshold = [&](double f) {
    return std::vector<double>{1.0, 0.2, f * tol * std::sqrt(1.04)};
  };
  const std::vector<std::vector<double>> spectra = {
      {3.0, 1.0, 0.5},       // well conditioned
      at_threshold(1.01),    // just above the threshold
      at_threshold(1.0005),  // within 0.1 %: the SVD decides
      at_threshold(0.99),    // just below it
      {100.0, 0.1, 0.05},    // s^2 + lambda^2 near 1e-6 s_max^2
      {1.0, 1.0, 1.2e-3},    // near kWellConditioned
      {1.0, 0.5, 0.0},       // exact rank loss
      {300.0, 1.0, 0.003},   // guard-like rows of very different size
  };
  for (size_t k = 0; k < spectra.size(); ++k) {
    for (int trial = 0; trial < 10; ++trial) {
      const std::vector<double>& s = spectra[k];
      const int m = static_cast<int>(s.size());
      const Eigen::MatrixXd U = random_matrix(rng, m, m).householderQr().householderQ();
      const Eigen::MatrixXd Q = random_matrix(rng, n, n).householderQr().householderQ();
      const Eigen::MatrixXd V = Q.leftCols(m);  // the level's row space
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, n);
      for (int i = 0; i < m; ++i) J += s[i] * U.col(i) * V.col(i).transpose();
      PrioritizedIk ik;
      ik.resize(n);
      const int above = ik.add_level(2);
      ik.jacobian(above) = random_matrix(rng, 2, n - m) * Q.rightCols(n - m).transpose();
      ik.error(above) = random_vector(rng, 2);
      const int level = ik.add_level(m);
      ik.jacobian(level) = J;
      ik.error(level) = random_vector(rng, m);
      for (const double damping : {0.05, 0.0}) {
        PrioritizedIkOptions fast, ref;
        fast.damping = ref.damping = damping;
        ref.reference_svd = true;
        Eigen::VectorXd a(n), b(n);
        PrioritizedIkReport ra, rb;
        ik.solve(kInf(n, -1), kInf(n, 1), fast, a, &ra);
        ik.solve(kInf(n, -1), kInf(n, 1), ref, b, &rb);
        EXPECT_EQ(ra.level_rank, rb.level_rank) << "spectrum " << k << " trial " << trial;
        // Undamped, a step along a singular value near the threshold is ~1e8 long and both
        // paths are equally arbitrary in it (GramPathMatchesTheSvdReference): there only
        // the rank decision is compared.
        const bool amplifies = damping == 0.0 && (k >= 1 && k <= 3);
        if (!amplifies) {
          // Relative to the step: undamped along s = 1e-3 it is ~1e3 long.
          EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, b.norm()))
              << "spectrum " << k << " trial " << trial << " damping " << damping;
        }
      }
    }
  }
}

// The problem's read-only accessors return what was defined and refuse a candidate that
// does not exist, naming it.
TEST(PrioritizedIk, ProblemAccessorsReturnTheDefinitionAndNameABadCandidate) {
  Rng rng(22);
  const int n = 4;
  PrioritizedIk ik;
  ik.resize(n);
  const Eigen::RowVectorXd g = random_matrix(rng, 1, n);
  ik.add_guard_candidate(g, 0.25, -0.5);
  EXPECT_EQ(ik.guard_row(0), g.transpose());
  EXPECT_EQ(ik.guard_rhs(0), 0.25);
  EXPECT_EQ(ik.guard_activation(0), -0.5);
  EXPECT_FALSE(ik.has_comfort());
  const Eigen::VectorXd w = random_vector(rng, 3);
  const Eigen::MatrixXd M = random_matrix(rng, 3, n);
  ik.set_comfort(random_vector(rng, n), w, M);
  EXPECT_TRUE(ik.has_comfort());
  EXPECT_LT((ik.comfort_residual_jacobian() - w.asDiagonal() * M).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(error_of([&] { ik.guard_row(1); }), "PrioritizedIk: no guard candidate 1");
  EXPECT_EQ(error_of([&] { ik.guard_rhs(-1); }), "PrioritizedIk: no guard candidate -1");
}
