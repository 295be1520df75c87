// Analytic muscle-torque Jacobian (torque_gradient.hpp) against central finite differences
// of muscle_torques() (static_torques.hpp), with loads fixed to bones and 0, 1 or 2
// supports (the two-support share t(q) included).
#include <gtest/gtest.h>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/torque_gradient.hpp"
#include "test_support.hpp"
#include "torque_frame_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

// A load case whose points are given in rest coordinates, carried to pose q.
struct RestLoadCase {
  std::vector<PointLoad> loads;   // point: rest armature space
  std::vector<Support> supports;  // point: rest armature space
  Vec3 gravity = Vec3(0, 0, -9.81);
  SupportSplit split = SupportSplit::Resultant;

  LoadCase at(const Workspace& ws) const {
    LoadCase lc;
    lc.gravity = gravity;
    lc.split = split;
    for (const PointLoad& l : loads)
      lc.loads.push_back({l.bone, transform_point(ws, l.bone, l.point), l.force});
    for (const Support& s : supports)
      lc.supports.push_back({s.bone, transform_point(ws, s.bone, s.point)});
    return lc;
  }
};

Eigen::VectorXd torques_at(const Skeleton& sk, const RestLoadCase& rlc, const Eigen::VectorXd& q) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::VectorXd tau(sk.dof_count());
  muscle_torques(sk, ws, rlc.at(ws), tau);
  return tau;
}

Eigen::MatrixXd numeric_gradient(const Skeleton& sk, const RestLoadCase& rlc,
                                 const Eigen::VectorXd& q, double h = 1e-6) {
  Eigen::MatrixXd G(sk.dof_count(), sk.dof_count());
  for (int e = 0; e < sk.dof_count(); ++e) {
    Eigen::VectorXd qp = q, qm = q;
    qp[e] += h;
    qm[e] -= h;
    G.col(e) = (torques_at(sk, rlc, qp) - torques_at(sk, rlc, qm)) / (2 * h);
  }
  return G;
}

RestLoadCase random_loads(Rng& rng, const Skeleton& sk, int n_loads, int n_supports) {
  RestLoadCase rlc;
  Workspace rest(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), rest);
  for (int k = 0; k < n_loads; ++k) {
    const int b = uniform_int(rng, 0, sk.bone_count() - 1);
    rlc.loads.push_back({b, random_point_on(rng, rest, b), 20.0 * random_unit_vector(rng)});
  }
  for (int k = 0; k < n_supports; ++k) {
    const int b = uniform_int(rng, 0, sk.bone_count() - 1);
    rlc.supports.push_back({b, random_point_on(rng, rest, b)});
  }
  return rlc;
}

// Returns the largest absolute difference relative to the gradient's scale.
double compare(const Skeleton& sk, const RestLoadCase& rlc, const Eigen::VectorXd& q,
               double* t_interior = nullptr) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  const LoadCase lc = rlc.at(ws);
  if (t_interior && lc.supports.size() == 2) {
    *t_interior = support_shares(sk, ws, lc)[1];
  }
  Eigen::MatrixXd G(sk.dof_count(), sk.dof_count());
  TorqueGradientScratch scratch;
  Eigen::VectorXd tau;
  muscle_torque_gradient(sk, ws, lc, G, scratch, &tau);
  Eigen::VectorXd tau_ref(sk.dof_count());
  muscle_torques(sk, ws, lc, tau_ref);
  EXPECT_LT((tau - tau_ref).cwiseAbs().maxCoeff(), 1e-9 * (1 + tau_ref.cwiseAbs().maxCoeff()));
  const Eigen::MatrixXd N = numeric_gradient(sk, rlc, q);
  return (G - N).cwiseAbs().maxCoeff() / (1.0 + N.cwiseAbs().maxCoeff());
}

}  // namespace

TEST(TorqueGradient, WeightsOnlyMatchesFiniteDifferences) {
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 1, 10);
    const Skeleton sk = random_skeleton(rng, opt);
    const RestLoadCase rlc;
    EXPECT_LT(compare(sk, rlc, random_pose(rng, sk)), 1e-6) << "trial " << trial;
  }
}

TEST(TorqueGradient, PointLoadsMatchFiniteDifferences) {
  Rng rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 2, 10);
    const Skeleton sk = random_skeleton(rng, opt);
    const RestLoadCase rlc = random_loads(rng, sk, 3, 0);
    EXPECT_LT(compare(sk, rlc, random_pose(rng, sk)), 1e-6) << "trial " << trial;
  }
}

TEST(TorqueGradient, OneSupportMatchesFiniteDifferences) {
  Rng rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 2, 10);
    const Skeleton sk = random_skeleton(rng, opt);
    const RestLoadCase rlc = random_loads(rng, sk, 2, 1);
    EXPECT_LT(compare(sk, rlc, random_pose(rng, sk)), 1e-6) << "trial " << trial;
  }
}

TEST(TorqueGradient, TwoSupportsMatchFiniteDifferencesIncludingTheShare) {
  // Both split rules of MODEL.md 2: t from the vertical resultant of weights and loads
  // (the loads' points move with their bones), and from the segments' centre of mass.
  for (const SupportSplitEntry& rule : kSupportSplits) {
    Rng rng(14);
    int interior = 0;
    for (int trial = 0; trial < 60; ++trial) {
      RandomSkeletonOptions opt;
      opt.bones = uniform_int(rng, 3, 10);
      const Skeleton sk = random_skeleton(rng, opt);
      RestLoadCase rlc = random_loads(rng, sk, 2, 2);
      rlc.split = rule.value;
      double t = 0.0;
      const double err = compare(sk, rlc, random_pose(rng, sk), &t);
      EXPECT_LT(err, 1e-6) << rule.name << " trial " << trial << " t " << t;
      if (t > 1e-3 && t < 1 - 1e-3) ++interior;
    }
    EXPECT_GT(interior, 5) << rule.name << ": too few cases exercise d t / d q";
  }
}

TEST(TorqueGradient, TwoSupportsUnderAnyGravityDirection) {
  // "Vertical" for t is the gravity direction in armature space (a Y-up armature has
  // gravity along -y): d t / d q in the plane normal to it, for tilted gravity vectors.
  for (const SupportSplitEntry& rule : kSupportSplits) {
    Rng rng(16);
    int interior = 0;
    for (int trial = 0; trial < 40; ++trial) {
      RandomSkeletonOptions opt;
      opt.bones = uniform_int(rng, 3, 10);
      const Skeleton sk = random_skeleton(rng, opt);
      RestLoadCase rlc = random_loads(rng, sk, 2, 2);
      rlc.split = rule.value;
      rlc.gravity = trial % 2 ? Vec3(0, -9.81, 0) : Vec3(9.81 * random_unit_vector(rng));
      double t = 0.0;
      const double err = compare(sk, rlc, random_pose(rng, sk), &t);
      EXPECT_LT(err, 1e-6) << rule.name << " trial " << trial << " t " << t;
      if (t > 1e-3 && t < 1 - 1e-3) ++interior;
    }
    EXPECT_GT(interior, 5) << rule.name << ": too few cases exercise d t / d q";
  }
}

TEST(TorqueGradient, HumanoidStandingOnTwoFeetHoldingLoads) {
  Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  RestLoadCase rlc;
  rlc.loads.push_back({h.hand_l, h.grip_l, Vec3(0, 0, -40)});
  rlc.loads.push_back({h.hand_r, h.grip_r, Vec3(0, 0, -20)});
  rlc.supports.push_back({h.foot_l, h.sole_l});
  rlc.supports.push_back({h.foot_r, h.sole_r});
  Rng rng(15);
  double t = 0;
  const Eigen::VectorXd q = random_pose(rng, sk, 0.2);
  EXPECT_LT(compare(sk, rlc, q, &t), 1e-6);
  EXPECT_GT(t, 0.0);
  EXPECT_LT(t, 1.0);
}

TEST(TorqueGradient, HalfJointSplit) {
  Eigen::VectorXd tau(3);
  tau << 2.0, -1.0, 0.0;
  Eigen::MatrixXd G = Eigen::MatrixXd::Random(3, 3);
  Eigen::MatrixXd H(6, 3);
  half_joint_torque_gradient(tau, G, H);
  EXPECT_TRUE(H.row(0).isApprox(G.row(0)));
  EXPECT_TRUE(H.row(1).isZero());
  EXPECT_TRUE(H.row(2).isZero());
  EXPECT_TRUE(H.row(3).isApprox(-G.row(1)));
  EXPECT_TRUE(H.row(4).isZero() && H.row(5).isZero());
}

TEST(TorqueGradient, RejectsWrongShape) {
  Rng rng(3);
  const Skeleton sk = random_skeleton(rng);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), ws);
  center_of_mass(sk, ws);
  Eigen::MatrixXd G(1, 1);
  EXPECT_THROW(muscle_torque_gradient(sk, ws, LoadCase{}, G), Error);
}

// ---- Bones with a muscle-torque frame (MODEL.md 1.1): their rows are the frame's
// components of the joint moment; the frame turns with the bone's direction.

TEST(TorqueGradient, TorqueFramesMatchFiniteDifferences) {
  // Every three-dof bone of random branched trees gets a random frame; loads and 0, 1 or 2
  // supports (both split rules), so that every term of torque_frame_rows is exercised.
  Rng rng(17);
  int frames = 0, interior = 0;
  for (int trial = 0; trial < 90; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 3, 10);
    opt.min_dofs = 2;
    Skeleton sk = random_skeleton(rng, opt);
    frames += add_random_torque_frames(rng, sk);
    RestLoadCase rlc = random_loads(rng, sk, 2, trial % 3);
    rlc.split = trial % 2 ? SupportSplit::Resultant : SupportSplit::SegmentMass;
    double t = 0.0;
    const double err = compare(sk, rlc, random_pose(rng, sk), &t);
    EXPECT_LT(err, 1e-6) << "trial " << trial;
    if (trial % 3 == 2 && t > 1e-3 && t < 1 - 1e-3) ++interior;
  }
  EXPECT_GT(frames, 60);
  EXPECT_GT(interior, 5) << "too few cases exercise d t / d q";
}

TEST(TorqueGradient, HumanoidWithShoulderFramesStandingOnTwoFeet) {
  Humanoid h = make_humanoid();
  Skeleton& sk = h.skeleton;
  Rng rng(18);
  int frames = 0;
  for (const char* name : {"upper_arm.L", "upper_arm.R"}) {
    const int b = sk.bone_index(name);
    if (sk.bone(b).dof_count != 3) continue;
    sk.set_torque_frame(b, random_torque_frame(rng));
    ++frames;
  }
  ASSERT_EQ(frames, 2);
  RestLoadCase rlc;
  rlc.loads.push_back({h.hand_l, h.grip_l, Vec3(0, 0, -40)});
  rlc.supports.push_back({h.foot_l, h.sole_l});
  rlc.supports.push_back({h.foot_r, h.sole_r});
  EXPECT_LT(compare(sk, rlc, random_pose(rng, sk, 0.3)), 1e-6);
}
