// The per-frame loop (simulation.hpp): determinism, save/restore bit for bit, the fatigue
// guards on the paper's 2-dof arm, bad input, evaluate() without side effects, and a
// humanoid frame standing on two feet.
#include <gtest/gtest.h>

#include <cstring>

#include "halfjoint/errors.hpp"
#include "halfjoint/simulation.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Hand height task (one row: z of the hand's centre), a 4 kg load in the hand.
Simulation make_arm_simulation(bool guards, double target_z = -0.25) {
  SimulationOptions opt;
  opt.guards = guards;
  opt.comfort = false;  // the guard alone moves a held pose
  Simulation sim(make_arm(), std::nullopt, opt);
  LoadCase loads;
  loads.loads.push_back({2, Vec3(0, 0, -0.59), Vec3(0, 0, -4.0 * 9.81)});
  sim.set_loads(loads);
  sim.set_angles(Eigen::Vector2d(60 * kDeg, 60 * kDeg));
  Task reach;
  reach.bone = 2;
  reach.point = Vec3(0, 0, -0.59);
  reach.axes = {false, false, true};
  reach.target_position = Vec3(0, 0, target_z);
  sim.add_task(reach);
  return sim;
}

bool same_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(Simulation, IsDeterministic) {
  Simulation a = make_arm_simulation(true), b = make_arm_simulation(true);
  Eigen::VectorXd f(4);
  f << 0.7, 0.0, 0.3, 0.0;
  a.set_fatigue(f);
  b.set_fatigue(f);
  for (int i = 0; i < 100; ++i) {
    const SimulationFrame& fa = a.step(1.0 / 24, 0.5);
    const SimulationFrame& fb = b.step(1.0 / 24, 0.5);
    ASSERT_TRUE(same_bits(fa.angles, fb.angles)) << i;
    ASSERT_TRUE(same_bits(fa.fatigue, fb.fatigue)) << i;
  }
}

TEST(Simulation, RestoredStateReproducesTheRunBitForBit) {
  Simulation sim = make_arm_simulation(true);
  Eigen::VectorXd f(4);
  f << 0.65, 0.0, 0.2, 0.0;
  sim.set_fatigue(f);
  std::vector<Eigen::VectorXd> angles, fatigue;
  SimulationState saved;
  std::string bytes;
  for (int i = 0; i < 120; ++i) {
    if (i == 40) {
      saved = sim.save_state();
      bytes = sim.serialize_state();
    }
    const SimulationFrame& fr = sim.step(1.0 / 24, 1.0);
    angles.push_back(fr.angles);
    fatigue.push_back(fr.fatigue);
  }
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 0) {
      sim.restore_state(saved);
    } else {
      sim.deserialize_state(bytes);
    }
    for (int i = 40; i < 120; ++i) {
      const SimulationFrame& fr = sim.step(1.0 / 24, 1.0);
      ASSERT_TRUE(same_bits(fr.angles, angles[i])) << "pass " << pass << " frame " << i;
      ASSERT_TRUE(same_bits(fr.fatigue, fatigue[i])) << "pass " << pass << " frame " << i;
    }
  }
  EXPECT_THROW(sim.deserialize_state("garbage"), Error);
  EXPECT_THROW(sim.deserialize_state(bytes.substr(0, bytes.size() - 3)), Error);
}

TEST(Simulation, GuardLowersTheTiredHalfJointsTorqueWhileTheReachHolds) {
  Simulation on = make_arm_simulation(true), off = make_arm_simulation(false);
  // Settle without fatigue first (guards inactive below f_guard).
  for (int i = 0; i < 100; ++i) {
    on.step(1.0 / 24, 1e-3);
    off.step(1.0 / 24, 1e-3);
  }
  ASSERT_LT(on.last_frame().task_errors[0], 1e-3);
  const SimulationFrame& base = on.last_frame();
  // The half-joint with the largest normalized torque is the tired one.
  int tired = 0;
  base.normalized_torque.maxCoeff(&tired);
  const double tau0 = base.torque[tired];
  Eigen::VectorXd f = Eigen::VectorXd::Zero(4);
  f[tired] = 0.9;
  on.set_fatigue(f);
  off.set_fatigue(f);
  double tau_on = 0, tau_off = 0;
  bool guard_seen = false;
  for (int i = 0; i < 48; ++i) {
    const SimulationFrame& a = on.step(1.0 / 24, 1e-3);
    tau_on = a.torque[tired];
    guard_seen |= !a.active_guards.empty();
    EXPECT_LT(a.task_errors[0], 2e-3) << "frame " << i;
    tau_off = off.step(1.0 / 24, 1e-3).torque[tired];
  }
  EXPECT_TRUE(guard_seen);
  EXPECT_LT(tau_on, 0.95 * tau0);
  EXPECT_LT(tau_on, tau_off - 0.02 * tau0);
}

TEST(Simulation, SpeedLimitHoldsPerFrame) {
  Simulation sim = make_arm_simulation(false, -0.5);
  Eigen::VectorXd q = sim.angles();
  const double dt = 1.0 / 24;
  for (int i = 0; i < 30; ++i) {
    const SimulationFrame& f = sim.step(dt, dt);
    EXPECT_LE((f.angles - q).cwiseAbs().maxCoeff(), sim.options().v_max * dt + 1e-12);
    q = f.angles;
  }
}

TEST(Simulation, EvaluateHasNoSideEffects) {
  Simulation sim = make_arm_simulation(true);
  Eigen::VectorXd f(4);
  f << 0.5, 0.1, 0.2, 0.0;
  sim.set_fatigue(f);
  for (int i = 0; i < 10; ++i) sim.step(1.0 / 24, 1.0);
  const std::string before = sim.serialize_state();
  const SimulationFrame& e = sim.evaluate();
  EXPECT_EQ(sim.serialize_state(), before);
  EXPECT_EQ(e.iterations, 0);
  for (int h = 0; h < 4; ++h) EXPECT_EQ(e.fatigue[h], sim.fatigue()[h]);
  EXPECT_GT(e.st0.minCoeff(), 0.0);
}

TEST(Simulation, RejectsBadInput) {
  Simulation sim = make_arm_simulation(true);
  Task t;
  t.bone = 7;
  EXPECT_THROW(sim.add_task(t), Error);  // bone out of range
  t.bone = 2;
  t.target_position = Vec3(std::nan(""), 0, 0);
  EXPECT_THROW(sim.add_task(t), Error);  // NaN target
  t.target_position = Vec3::Zero();
  t.axes = {false, false, false};
  EXPECT_THROW(sim.add_task(t), Error);  // a level with no rows
  t.axes = {true, true, true};
  t.priority = 5;
  EXPECT_THROW(sim.add_task(t), Error);  // 3 rows on a 2-dof skeleton
  EXPECT_THROW(sim.set_position_target(0, Vec3(0, std::nan(""), 0)), Error);
  EXPECT_THROW(sim.set_position_target(9, Vec3::Zero()), Error);
  EXPECT_THROW(sim.set_orientation_target(0, Mat3::Identity()), Error);  // wrong kind
  EXPECT_THROW(sim.step(0.0, 1.0), Error);
  EXPECT_THROW(sim.step(1.0, -1.0), Error);
  EXPECT_THROW(sim.set_angles(Eigen::VectorXd::Zero(3)), Error);
  EXPECT_THROW(sim.set_fatigue(Eigen::VectorXd::Zero(3)), Error);
  EXPECT_THROW(sim.set_fatigue(Eigen::VectorXd::Constant(4, 1.5)), Error);
  Task com;
  com.kind = TaskKind::CenterOfMass;
  com.priority = 1;
  sim.add_task(com);  // no supports: the step says so
  EXPECT_THROW(sim.step(1.0 / 24, 1.0), Error);
  SimulationOptions bad;
  bad.f_guard = 1.0;
  EXPECT_THROW(Simulation(make_arm(), std::nullopt, bad), Error);
  bad = {};
  bad.v_max = 0.0;
  EXPECT_THROW(Simulation(make_arm(), std::nullopt, bad), Error);
}

TEST(Simulation, HumanoidFrameOnTwoFeet) {
  Humanoid h = make_humanoid();
  Simulation sim(h.skeleton);
  LoadCase loads;
  loads.loads.push_back({h.hand_l, h.grip_l, Vec3(0, 0, -30)});
  loads.supports.push_back({h.foot_l, h.sole_l});
  loads.supports.push_back({h.foot_r, h.sole_r});
  sim.set_loads(loads);
  Task hand;
  hand.bone = h.hand_l;
  hand.point = h.grip_l;
  hand.target_position = h.grip_l + Vec3(-0.2, -0.3, -0.3);
  hand.priority = 1;
  sim.add_task(hand);
  Task com;
  com.kind = TaskKind::CenterOfMass;
  com.priority = 0;
  sim.add_task(com);
  for (int i = 0; i < 60; ++i) {
    const SimulationFrame& f = sim.step(1.0 / 24, 1.0 / 24);
    for (int d = 0; d < h.skeleton.dof_count(); ++d) {
      ASSERT_GE(f.angles[d], h.skeleton.dof(d).q_min - 1e-12);
      ASSERT_LE(f.angles[d], h.skeleton.dof(d).q_max + 1e-12);
    }
  }
  EXPECT_LT(sim.last_frame().task_errors[1], 1e-2);  // CoM over the feet
  EXPECT_LT(sim.last_frame().task_errors[0], 1e-2);
}

// The humanoid of the IK benchmark (CoM, both hands, head and elbow on three levels, comfort,
// guards, 30 kg in the left hand, some tired half-joints): a start pose moved by 1e-13 rad
// gives the same first frames to 1e-6 (the guards switching on and off from frame to frame
// amplify a difference ~10x per frame later on). Decisions made on rounding
// noise (rank of a level spanned by the levels above, the sign of a zero torque, a comfort
// direction that is all noise) would make it diverge by tenths of a radian in one frame.
TEST(Simulation, HumanoidFramesAreInsensitiveToRoundOff) {
  Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  Simulation a = humanoid_reach_simulation(h), b = humanoid_reach_simulation(h);
  Rng rng(3);
  Eigen::VectorXd q(sk.dof_count());
  for (int d = 0; d < q.size(); ++d) q[d] = uniform(rng, -1e-13, 1e-13);
  b.set_angles(q);
  for (int i = 0; i < 5; ++i) {
    const SimulationFrame& fa = a.step(1.0 / 24, 1.0 / 24);
    const SimulationFrame& fb = b.step(1.0 / 24, 1.0 / 24);
    ASSERT_LT((fa.angles - fb.angles).cwiseAbs().maxCoeff(), 1e-6) << "frame " << i;
    ASSERT_EQ(fa.active_guards, fb.active_guards) << "frame " << i;
  }
}

// MODEL.md 7: per-half-joint fatigue models. The elbow half-joints (dof 1: 2 and 3) on the
// 3CC-r elbow flexor fit fatigue differently from the default; save/restore stays exact.
TEST(Simulation, PerHalfJointFatigueParameters) {
  Simulation base = make_arm_simulation(false);
  Simulation alt = make_arm_simulation(false);
  FatigueParams p = alt.options().fatigue;
  p.model = FatigueModelKind::ThreeCompartment;
  p.three_compartment = three_compartment_params("rakshit_elbow_flexor_male");
  alt.set_half_joint_fatigue(2, p);
  alt.set_half_joint_fatigue(3, p);
  EXPECT_EQ(alt.half_joint_fatigue(2).model, FatigueModelKind::ThreeCompartment);
  EXPECT_EQ(alt.half_joint_fatigue(0).model, FatigueModelKind::Paper);
  EXPECT_DOUBLE_EQ(alt.half_joint_fatigue(3).three_compartment.F, 0.01302);
  for (int i = 0; i < 60; ++i) {
    base.step(1.0 / 24, 1.0);
    alt.step(1.0 / 24, 1.0);
  }
  const auto fb = base.fatigue(), fa = alt.fatigue();
  EXPECT_DOUBLE_EQ(fa[0], fb[0]);  // the shoulder keeps the default model
  EXPECT_GT(std::abs(fa[2] - fb[2]) + std::abs(fa[3] - fb[3]), 1e-3);
  const SimulationState s = alt.save_state();
  const std::string bytes = alt.serialize_state();
  std::vector<Eigen::VectorXd> first;
  for (int i = 0; i < 10; ++i) first.push_back(alt.step(1.0 / 24, 1.0).fatigue);
  alt.restore_state(s);
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(same_bits(alt.step(1.0 / 24, 1.0).fatigue, first[i]));
  alt.deserialize_state(bytes);
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(same_bits(alt.step(1.0 / 24, 1.0).fatigue, first[i]));
  // Validation.
  EXPECT_THROW(alt.set_half_joint_fatigue(4, p), Error);
  EXPECT_THROW(alt.set_half_joint_fatigue(-1, p), Error);
  FatigueParams bad = p;
  bad.three_compartment.F = -1.0;
  EXPECT_THROW(alt.set_half_joint_fatigue(2, bad), Error);
}

// The Gram-matrix path of the prioritized IK agrees with the JacobiSVD reference.
TEST(PrioritizedIk, GramPathMatchesTheSvdReference) {
  Rng rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 3, 20);
    PrioritizedIk ik;
    ik.resize(n);
    const int levels = uniform_int(rng, 1, 4);
    for (int l = 0; l < levels; ++l) {
      const int m = uniform_int(rng, 1, std::min(n, 6));
      const int lv = ik.add_level(m);
      for (int i = 0; i < m; ++i)
        for (int j = 0; j < n; ++j) ik.jacobian(lv)(i, j) = uniform(rng, -1, 1);
      if (m > 1 && trial % 3 == 0)
        ik.jacobian(lv).row(m - 1) = ik.jacobian(lv).row(0);  // rank loss
      for (int i = 0; i < m; ++i) ik.error(lv)[i] = uniform(rng, -1, 1);
    }
    for (int g = 0; g < 3; ++g) {
      Eigen::RowVectorXd row(n);
      for (int j = 0; j < n; ++j) row[j] = uniform(rng, -1, 1);
      ik.add_guard_candidate(row, uniform(rng, -0.1, 0.1), 0.0);
    }
    const Eigen::VectorXd lo = Eigen::VectorXd::Constant(n, -0.5), hi = -lo;
    PrioritizedIkOptions fast, ref;
    ref.reference_svd = true;
    // Damped (as the Simulation uses it). Undamped, steps along singular values near the
    // rank threshold amplify round-off by up to 1e8 and both paths are equally arbitrary.
    if (trial % 2) fast.damping = ref.damping = 0.01;
    Eigen::VectorXd a(n), b(n);
    PrioritizedIkReport ra, rb;
    ik.solve(lo, hi, fast, a, &ra);
    ik.solve(lo, hi, ref, b, &rb);
    EXPECT_EQ(ra.passes, rb.passes) << trial;
    EXPECT_EQ(ra.level_rank, rb.level_rank) << trial;
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9) << trial;
  }
}
