// The two-foot split of the ground reaction (MODEL.md 2; static_torques.hpp): t from the
// vertical resultant of all forces (default) or from the segments' centre of mass (the
// first core's rule, kept bit for bit), tipping reported when the point leaves the feet.
// Expected values are computed here by hand from the moment balance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/static_torques.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kG = 9.81;

// A figure standing with its feet wider than its hips, everything in the frontal plane
// y = 0 at q = 0 (Z up, +X is the figure's left): pelvis (root) at z 0.9 carrying a
// trunk, per side a thigh from the hip (+-0.1, 0, 0.9) to the knee (+-0.15, 0, 0.5), a
// shank to the ankle (+-0.2, 0, 0.1) and a foot out to (+-0.26, 0, 0); soles at
// (+-0.23, 0, 0). Every leg bone has a flexion (X) and a frontal-plane (Y) dof.
struct Stance {
  Skeleton sk;
  int trunk = -1;
  int thigh[2], shank[2], foot[2];  // [0] left (+X), [1] right
  Vec3 sole[2];
};

Stance splayed_stance() {
  Stance s;
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  const int pelvis =
      s.sk.add_bone({"pelvis", -1, {0, 0, 0.9}, {0, 0, 1.0}, {X, Y, Z}, {}, 10.0, 0.5});
  s.trunk = s.sk.add_bone({"trunk", pelvis, {0, 0, 1.0}, {0, 0, 1.6}, {X, Y}, {}, 36.0, 0.45});
  for (int i = 0; i < 2; ++i) {
    const double m = i == 0 ? 1.0 : -1.0;
    const std::string side = i == 0 ? ".L" : ".R";
    s.thigh[i] = s.sk.add_bone(
        {"thigh" + side, pelvis, {m * 0.1, 0, 0.9}, {m * 0.15, 0, 0.5}, {X, Y}, {}, 10.0, 0.43});
    s.shank[i] = s.sk.add_bone(
        {"shank" + side, s.thigh[i], {m * 0.15, 0, 0.5}, {m * 0.2, 0, 0.1}, {X, Y}, {}, 3.5, 0.44});
    s.foot[i] = s.sk.add_bone(
        {"foot" + side, s.shank[i], {m * 0.2, 0, 0.1}, {m * 0.26, 0, 0.0}, {X, Y}, {}, 1.0, 0.5});
    s.sole[i] = Vec3(m * 0.23, 0, 0);
  }
  return s;
}

int frontal_dof(const Skeleton& sk, int bone) { return sk.bone(bone).first_dof + 1; }

Eigen::VectorXd muscle_torques_at(const Skeleton& sk, const Eigen::VectorXd& q, const LoadCase& lc,
                                  Workspace* ws_out = nullptr) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::VectorXd tau(sk.dof_count());
  muscle_torques(sk, ws, lc, tau);
  if (ws_out) *ws_out = ws;
  return tau;
}

// The first core's load_torques, verbatim (before the split became an option): t from
// the centre of mass, the couple about p_t. SegmentMass must reproduce it bit for bit.
Eigen::VectorXd first_core_load_torques(const Skeleton& model, Workspace& ws,
                                        const LoadCase& load_case) {
  const int n = model.bone_count();
  Eigen::VectorXd tau_load(model.dof_count());
  Vec3 total_force = Vec3::Zero(), total_moment = Vec3::Zero();
  for (int b = 0; b < n; ++b) {
    const Vec3 weight = model.bone(b).mass * load_case.gravity;
    ws.subtree_force[b] = weight;
    ws.subtree_moment[b] = ws.com[b].cross(weight);
  }
  for (const PointLoad& load : load_case.loads) {
    ws.subtree_force[load.bone] += load.force;
    ws.subtree_moment[load.bone] += load.point.cross(load.force);
  }
  if (!load_case.supports.empty()) {
    for (int b = 0; b < n; ++b) {
      total_force += ws.subtree_force[b];
      total_moment += ws.subtree_moment[b];
    }
    std::vector<double> shares;
    const auto& s = load_case.supports;
    if (s.size() < 2) {
      shares.assign(s.size(), 1.0);
    } else {
      const Eigen::Vector2d a = s[0].point.head<2>();
      const Eigen::Vector2d ab = s[1].point.head<2>() - a;
      const Eigen::Vector2d ac = ws.center_of_mass.head<2>() - a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 1e-18 ? std::clamp(ab.dot(ac) / len2, 0.0, 1.0) : 0.5;
      shares = {1.0 - t, t};
    }
    Vec3 share_point = Vec3::Zero();
    for (size_t i = 0; i < s.size(); ++i) share_point += shares[i] * s[i].point;
    const Vec3 balancing_couple = -(total_moment - share_point.cross(total_force));
    for (size_t i = 0; i < s.size(); ++i) {
      const Vec3 reaction = -shares[i] * total_force;
      const Vec3 couple = shares[i] * balancing_couple;
      ws.subtree_force[s[i].bone] += reaction;
      ws.subtree_moment[s[i].bone] += s[i].point.cross(reaction) + couple;
    }
  }
  for (int b = n - 1; b >= 0; --b) {
    const int p = model.bone(b).parent;
    if (p >= 0) {
      ws.subtree_force[p] += ws.subtree_force[b];
      ws.subtree_moment[p] += ws.subtree_moment[b];
    }
  }
  for (int d = 0; d < model.dof_count(); ++d) {
    const int b = model.dof(d).bone;
    const Vec3 moment = ws.subtree_moment[b] - ws.origin[d].cross(ws.subtree_force[b]);
    tau_load[d] = ws.axis[d].dot(moment);
  }
  return tau_load;
}

// Hand computation of a frontal-plane (Y axis) muscle torque for a figure whose forces
// all lie in the plane y = 0 and are vertical: the Y component of (p - o) x (0, 0, f_z) is
// -(x_p - x_o) f_z, and tau_m = -tau_load = sum over the subtree's forces of (x_p - x_o) f_z.
struct VerticalForce {
  double x, fz;
};
double frontal_muscle_torque(double x_origin, const std::vector<VerticalForce>& forces) {
  double tau = 0.0;
  for (const VerticalForce& f : forces) tau += (f.x - x_origin) * f.fz;
  return tau;
}

}  // namespace

TEST(SupportSplit, EnumTableNamesEveryValueAndRejectsOthers) {
  EXPECT_EQ(parse_support_split("resultant"), SupportSplit::Resultant);
  EXPECT_EQ(parse_support_split("segment_mass"), SupportSplit::SegmentMass);
  for (const SupportSplitEntry& e : kSupportSplits) {
    EXPECT_EQ(parse_support_split(support_split_name(e.value)), e.value);
    EXPECT_GT(std::string(e.doc).size(), 20u);
  }
  try {
    parse_support_split("com");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("support_split"), std::string::npos) << what;
    EXPECT_NE(what.find("'com'"), std::string::npos) << what;
    EXPECT_NE(what.find("segment_mass"), std::string::npos) << what;
  }
  EXPECT_EQ(LoadCase{}.split, SupportSplit::Resultant);
  EXPECT_EQ(SimulationOptions{}.support_split, SupportSplit::Resultant);
}

TEST(SupportSplit, LoadHeldToOneSideLoadsThatFootByTheMomentBalance) {
  // 20 kg held 0.3 m to the figure's left (+X) at chest height, fixed to the trunk. By the
  // moment balance about the floor: the vertical resultant of the 75 kg figure (centre of
  // mass on the midline x = 0 by symmetry) and the 20 kg load meets the floor at
  //   x_r = (75 * 0 + 20 * 0.3) / 95 = 0.063158 m,
  // and t along the left sole (x = 0.23) -> the right sole (x = -0.23) is
  //   t = (0.23 - x_r) / 0.46 = 0.36270,  shares (1 - t, t) = (0.6373, 0.3627).
  const Stance s = splayed_stance();
  const Skeleton& sk = s.sk;
  ASSERT_NEAR(sk.total_mass(), 75.0, 1e-12);
  const double m_load = 20.0, x_load = 0.3;
  LoadCase lc;
  lc.loads = {{s.trunk, Vec3(x_load, 0, 1.3), Vec3(0, 0, -m_load * kG)}};
  lc.supports = {{s.foot[0], s.sole[0]}, {s.foot[1], s.sole[1]}};
  const double x_r = (75.0 * 0.0 + m_load * x_load) / (75.0 + m_load);
  const double t_hand = (0.23 - x_r) / 0.46;

  Workspace ws;
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(sk.dof_count());
  const Eigen::VectorXd tau = muscle_torques_at(sk, q, lc, &ws);
  const SupportShares split = split_supports(sk, ws, lc);
  EXPECT_NEAR(split.t, t_hand, 1e-12);
  EXPECT_NEAR(split.t_unclamped, t_hand, 1e-12);
  EXPECT_FALSE(split.tipping);
  EXPECT_GT(split.share[0], split.share[1]) << "the load side (left) carries more";
  EXPECT_NEAR(split.floor_point.x(), x_r, 1e-12);

  // Each foot then carries the vertical force w_i * 95 kg * g at its sole and no couple
  // (the weights and the load are vertical and in the plane y = 0: their moment about
  // p_t, which lies under the resultant, is zero). The leg's frontal torques by hand:
  const double W = (75.0 + m_load) * kG;
  for (int i = 0; i < 2; ++i) {
    const double side = i == 0 ? 1.0 : -1.0;
    const double share = i == 0 ? 1.0 - t_hand : t_hand;
    const double x_hip = side * 0.1, x_knee = side * 0.15, x_ankle = side * 0.2;
    const VerticalForce thigh{side * (0.1 + 0.43 * 0.05), -10.0 * kG};
    const VerticalForce shank{side * (0.15 + 0.44 * 0.05), -3.5 * kG};
    const VerticalForce foot{side * (0.2 + 0.5 * 0.06), -1.0 * kG};
    const VerticalForce reaction{side * 0.23, share * W};
    const double hip = frontal_muscle_torque(x_hip, {thigh, shank, foot, reaction});
    const double knee = frontal_muscle_torque(x_knee, {shank, foot, reaction});
    const double ankle = frontal_muscle_torque(x_ankle, {foot, reaction});
    const std::string name = i == 0 ? "left" : "right";
    EXPECT_NEAR(tau[frontal_dof(sk, s.thigh[i])], hip, 1e-9) << name << " hip";
    EXPECT_NEAR(tau[frontal_dof(sk, s.shank[i])], knee, 1e-9) << name << " knee";
    EXPECT_NEAR(tau[frontal_dof(sk, s.foot[i])], ankle, 1e-9) << name << " ankle";
  }
  // Left and right differ by the share (mirror: compare magnitudes); the left leg, on the
  // load side, works harder at every frontal dof.
  for (const int* bones : {s.thigh, s.shank, s.foot}) {
    const double left = std::abs(tau[frontal_dof(sk, bones[0])]);
    const double right = std::abs(tau[frontal_dof(sk, bones[1])]);
    EXPECT_GT(left, right + 1.0) << sk.bone(bones[0]).name;
  }
}

TEST(SupportSplit, SegmentMassRuleGivesEqualFreeMomentsOfHalfTheLoadMoment) {
  // The first core's rule on the same scene: t from the segments' centre of mass (the
  // midline, t = 0.5), and the load's moment about p_t, 20 kg * g * 0.3 m = 58.86 N m,
  // shared as equal couples: every frontal dof of both legs gets 29.43 N m on top of the
  // even split (measured on this stance).
  const Stance s = splayed_stance();
  const Skeleton& sk = s.sk;
  LoadCase lc;
  lc.loads = {{s.trunk, Vec3(0.3, 0, 1.3), Vec3(0, 0, -20.0 * kG)}};
  lc.supports = {{s.foot[0], s.sole[0]}, {s.foot[1], s.sole[1]}};
  lc.split = SupportSplit::SegmentMass;
  Workspace ws;
  const Eigen::VectorXd tau = muscle_torques_at(sk, Eigen::VectorXd::Zero(sk.dof_count()), lc, &ws);
  const SupportShares split = split_supports(sk, ws, lc);
  EXPECT_NEAR(split.t, 0.5, 1e-12);
  LoadCase even = lc;  // the same split without the load's couple: the load on the midline
  even.loads[0].point.x() = 0.0;
  const Eigen::VectorXd tau_even =
      muscle_torques_at(sk, Eigen::VectorXd::Zero(sk.dof_count()), even);
  const double free_moment = 0.5 * 20.0 * kG * 0.3;
  ASSERT_NEAR(free_moment, 29.43, 1e-12);
  for (int i = 0; i < 2; ++i) {
    for (const int bone : {s.thigh[i], s.shank[i], s.foot[i]}) {
      // The couple's Y component is -29.43 (load torque), so the muscles add +29.43.
      EXPECT_NEAR(tau[frontal_dof(sk, bone)] - tau_even[frontal_dof(sk, bone)], free_moment, 1e-9)
          << sk.bone(bone).name;
    }
  }
}

TEST(SupportSplit, SegmentMassReproducesTheFirstCoreBitForBit) {
  // Random trees, random loads and support pairs (interior, clamped and degenerate t).
  Rng rng(41);
  for (int trial = 0; trial < 200; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 2, 14), 0.5});
    Workspace ws(sk);
    forward_kinematics(sk, random_pose(rng, sk), ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    lc.split = SupportSplit::SegmentMass;
    for (int k = 0; k < uniform_int(rng, 0, 3); ++k) {
      const int b = uniform_int(rng, 0, sk.bone_count() - 1);
      lc.loads.push_back(
          {b, random_point_on(rng, ws, b), uniform(rng, 10, 100) * random_unit_vector(rng)});
    }
    const int n_supports = trial % 3;
    for (int k = 0; k < n_supports; ++k) {
      const int b = uniform_int(rng, 0, sk.bone_count() - 1);
      lc.supports.push_back({b, random_point_on(rng, ws, b)});
    }
    if (n_supports == 2 && trial % 5 == 0) lc.supports[1].point = lc.supports[0].point;
    Workspace ws_old = ws;
    const Eigen::VectorXd old_tau = first_core_load_torques(sk, ws_old, lc);
    Eigen::VectorXd tau(sk.dof_count());
    load_torques(sk, ws, lc, tau);
    for (int d = 0; d < sk.dof_count(); ++d) {
      EXPECT_EQ(tau[d], old_tau[d]) << "trial " << trial << " dof " << d;
    }
  }
}

TEST(SupportSplit, WithoutLoadsBothRulesAgree) {
  // Segment weights only: the vertical resultant is the centre of mass.
  Rng rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 3, 12), 0.5});
    Workspace ws(sk);
    forward_kinematics(sk, random_pose(rng, sk), ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    for (int k = 0; k < 2; ++k) {
      const int b = uniform_int(rng, 0, sk.bone_count() - 1);
      lc.supports.push_back({b, random_point_on(rng, ws, b)});
    }
    LoadCase old = lc;
    old.split = SupportSplit::SegmentMass;
    const SupportShares a = split_supports(sk, ws, lc), b = split_supports(sk, ws, old);
    EXPECT_NEAR(a.t_unclamped, b.t_unclamped, 1e-9 * (1 + std::abs(b.t_unclamped)));
    Eigen::VectorXd ta(sk.dof_count()), tb(sk.dof_count());
    load_torques(sk, ws, lc, ta);
    load_torques(sk, ws, old, tb);
    EXPECT_LT((ta - tb).cwiseAbs().maxCoeff(), 1e-8 * (1 + tb.cwiseAbs().maxCoeff()));
  }
}

TEST(SupportSplit, ResultantBeyondAFootReportsTippingAndClamps) {
  // 60 kg held 0.9 m to the left: x_r = 60 * 0.9 / 135 = 0.4 m, beyond the left sole
  // (0.23): t_unclamped = (0.23 - 0.4) / 0.46 = -0.3696, clamped to 0 (the left foot
  // carries everything) and reported as tipping. The segment-only rule does not see it.
  const Stance s = splayed_stance();
  const Skeleton& sk = s.sk;
  LoadCase lc;
  lc.loads = {{s.trunk, Vec3(0.9, 0, 1.3), Vec3(0, 0, -60.0 * kG)}};
  lc.supports = {{s.foot[0], s.sole[0]}, {s.foot[1], s.sole[1]}};
  Workspace ws;
  const Eigen::VectorXd tau = muscle_torques_at(sk, Eigen::VectorXd::Zero(sk.dof_count()), lc, &ws);
  const SupportShares split = split_supports(sk, ws, lc);
  EXPECT_NEAR(split.t_unclamped, (0.23 - 60.0 * 0.9 / 135.0) / 0.46, 1e-12);
  EXPECT_TRUE(split.tipping);
  EXPECT_EQ(split.t, 0.0);
  EXPECT_EQ(split.share[0], 1.0);
  EXPECT_EQ(split.share[1], 0.0);
  // Clamped: exactly the one-support case on the left foot.
  LoadCase left = lc;
  left.supports = {lc.supports[0]};
  EXPECT_LT((tau - muscle_torques_at(sk, Eigen::VectorXd::Zero(sk.dof_count()), left))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  LoadCase old = lc;
  old.split = SupportSplit::SegmentMass;
  EXPECT_FALSE(split_supports(sk, ws, old).tipping);
  // The mirror load tips the figure over the right foot: t_unclamped = 1.3696, t = 1.
  LoadCase mirror = lc;
  mirror.loads[0].point.x() = -0.9;
  const SupportShares tipped = split_supports(sk, ws, mirror);
  EXPECT_NEAR(tipped.t_unclamped, (0.23 + 60.0 * 0.9 / 135.0) / 0.46, 1e-12);
  EXPECT_TRUE(tipped.tipping);
  EXPECT_EQ(tipped.t, 1.0);
}

TEST(SupportSplit, FewerThanTwoSupportsHaveNoSplitPoint) {
  const Stance s = splayed_stance();
  Workspace ws(s.sk);
  forward_kinematics(s.sk, Eigen::VectorXd::Zero(s.sk.dof_count()), ws);
  center_of_mass(s.sk, ws);
  LoadCase lc;
  for (int n = 0; n < 2; ++n) {
    const SupportShares split = split_supports(s.sk, ws, lc);
    EXPECT_EQ(split.count, n);
    EXPECT_TRUE(std::isnan(split.t));
    EXPECT_TRUE(std::isnan(split.t_unclamped));
    EXPECT_FALSE(split.tipping);
    EXPECT_EQ(support_shares(s.sk, ws, lc).size(), static_cast<size_t>(n));
    lc.supports.push_back({s.foot[0], s.sole[0]});
  }
  // No vertical force at all (zero gravity, a horizontal push): even split, no tipping.
  LoadCase weightless;
  weightless.gravity = Vec3::Zero();
  weightless.loads = {{s.trunk, Vec3(0.3, 0, 1.3), Vec3(50, 0, 0)}};
  weightless.supports = {{s.foot[0], s.sole[0]}, {s.foot[1], s.sole[1]}};
  const SupportShares even = split_supports(s.sk, ws, weightless);
  EXPECT_EQ(even.t, 0.5);
  EXPECT_TRUE(even.degenerate);
  EXPECT_FALSE(even.tipping);
}

TEST(SupportSplit, SimulationReportsTheSplitAndTipping) {
  // The per-frame outputs (SimulationFrame) carry t, the unclamped t and the tipping flag;
  // the option selects the rule, whatever the LoadCase says.
  const Stance s = splayed_stance();
  LoadCase rest;
  rest.loads = {{s.trunk, Vec3(0.3, 0, 1.3), Vec3(0, 0, -20.0 * kG)}};
  rest.supports = {{s.foot[0], s.sole[0]}, {s.foot[1], s.sole[1]}};
  rest.split = SupportSplit::SegmentMass;  // ignored: the options decide
  Simulation resultant(s.sk);
  resultant.set_loads(rest);
  const SimulationFrame f = resultant.evaluate();
  const double t_hand = (0.23 - 20.0 * 0.3 / 95.0) / 0.46;
  EXPECT_NEAR(f.support_t, t_hand, 1e-12);
  EXPECT_NEAR(f.support_t_unclamped, t_hand, 1e-12);
  EXPECT_FALSE(f.tipping);
  LoadCase at_pose = rest;
  at_pose.split = SupportSplit::Resultant;
  const Eigen::VectorXd expected =
      muscle_torques_at(s.sk, Eigen::VectorXd::Zero(s.sk.dof_count()), at_pose);
  EXPECT_LT((f.muscle_torque - expected).cwiseAbs().maxCoeff(), 1e-12);

  SimulationOptions old_rule;
  old_rule.support_split = SupportSplit::SegmentMass;
  Simulation segment(s.sk, std::nullopt, old_rule);
  segment.set_loads(rest);
  EXPECT_NEAR(segment.evaluate().support_t, 0.5, 1e-12);

  LoadCase heavy = rest;
  heavy.loads[0] = {s.trunk, Vec3(0.9, 0, 1.3), Vec3(0, 0, -60.0 * kG)};
  resultant.set_loads(heavy);
  const SimulationFrame& tipped = resultant.evaluate();
  EXPECT_TRUE(tipped.tipping);
  EXPECT_EQ(tipped.support_t, 0.0);
  EXPECT_LT(tipped.support_t_unclamped, 0.0);

  Simulation none(s.sk);
  EXPECT_TRUE(std::isnan(none.evaluate().support_t));
  EXPECT_FALSE(none.last_frame().tipping);
}
