// Inverse dynamics (inverse_dynamics.hpp; docs/DYNAMICS.md): the static limit equals the
// statics, KDL's TreeIdSolver_RNE as an independent oracle with non-zero qd and qdd on
// branched trees (fixed root, loads, two supports with the floor's wrench), a two-link arm
// in closed form, the root's motion, and the ground reaction as the momentum balance.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <kdl/tree.hpp>
#include <kdl/treeidsolver_recursive_newton_euler.hpp>

#include "halfjoint/errors.hpp"
#include "halfjoint/inverse_dynamics.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/savitzky_golay.hpp"
#include "halfjoint/static_torques.hpp"
#include "test_support.hpp"
#include "torque_frame_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kG = 9.81;
constexpr double kPi = 3.14159265358979323846;

double max_abs_diff(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

Mat3 random_rotation(Rng& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

// A physical inertia: a solid box of random sides, randomly oriented.
Mat3 random_inertia(Rng& rng, double mass) {
  const double a = uniform(rng, 0.02, 0.3), b = uniform(rng, 0.02, 0.3),
               c = uniform(rng, 0.02, 0.3);
  const Mat3 Q = random_rotation(rng);
  const Eigen::Vector3d moments(b * b + c * c, a * a + c * c, a * a + b * b);
  return Q * (mass / 12.0 * moments).asDiagonal() * Q.transpose();
}

// Random trees where half of the bones get their own inertia (the others the rod default).
Skeleton random_dynamic_skeleton(Rng& rng, int bones, double branch) {
  Skeleton sk = random_skeleton(rng, {bones, branch});
  for (int b = 0; b < sk.bone_count(); ++b) {
    if (uniform(rng, 0, 1) < 0.5) sk.set_inertia(b, random_inertia(rng, sk.bone(b).mass));
  }
  return sk;
}

Eigen::VectorXd random_vector(Rng& rng, int n, double amplitude) {
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = uniform(rng, -amplitude, amplitude);
  return v;
}

Eigen::VectorXd static_muscle_torques(const Skeleton& sk, const Eigen::VectorXd& q,
                                      const LoadCase& lc) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::VectorXd tau(sk.dof_count());
  muscle_torques(sk, ws, lc, tau);
  return tau;
}

Eigen::VectorXd dynamic_torques(const Skeleton& sk, const Eigen::VectorXd& q,
                                const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                                const LoadCase& lc, const RootMotion& root = {},
                                DynamicsWorkspace* out = nullptr) {
  DynamicsWorkspace dws(sk);
  Eigen::VectorXd tau(sk.dof_count());
  inverse_dynamics(sk, q, qd, qdd, root, lc, dws, tau);
  if (out) *out = dws;
  return tau;
}

// ---- KDL tree (as in test_static_torques.cpp, now with rotational inertia) ------------
// Each bone gets a random body frame B_i at rest (origin at its head); a bone with k dofs
// becomes k KDL segments, the last one named like the bone and carrying the mass, its CoM
// and its inertia expressed in its tip frame B_i (the KDL pitfall of BLENDER.md).

KDL::Vector kdl(const Vec3& v) { return KDL::Vector(v.x(), v.y(), v.z()); }
KDL::Frame kdl(const Mat3& R, const Vec3& p) {
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    kdl(p));
}

KDL::Tree kdl_tree(const Skeleton& sk, Rng& rng) {
  KDL::Tree tree("world");
  std::vector<KDL::Frame> body(sk.bone_count());
  for (int i = 0; i < sk.bone_count(); ++i) {
    const Bone& bone = sk.bone(i);
    const Mat3 Q = random_rotation(rng);
    body[i] = kdl(Q, bone.head);
    const KDL::Frame parent = bone.parent >= 0 ? body[bone.parent] : KDL::Frame::Identity();
    const std::string hook = bone.parent >= 0 ? sk.bone(bone.parent).name : "world";
    const Vec3 com_rest = bone.head + bone.com * (bone.tail - bone.head);
    const Mat3 I = Q.transpose() * rest_inertia(bone) * Q;  // in B_i's axes
    const KDL::RigidBodyInertia inertia(
        bone.mass, body[i].Inverse(kdl(com_rest)),
        KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
    if (bone.dof_count == 0) {
      EXPECT_TRUE(tree.addSegment(KDL::Segment(bone.name, KDL::Joint(KDL::Joint::None),
                                               parent.Inverse() * body[i], inertia),
                                  hook));
      continue;
    }
    std::string previous = hook;
    for (int j = 0; j < bone.dof_count; ++j) {
      const Vec3 axis = sk.dof(bone.first_dof + j).axis;
      const bool last = j + 1 == bone.dof_count;
      const std::string name = last ? bone.name : bone.name + "." + std::to_string(j);
      const KDL::RigidBodyInertia mass = last ? inertia : KDL::RigidBodyInertia::Zero();
      if (j == 0) {
        const KDL::Joint joint(name + "_joint", parent.Inverse(kdl(bone.head)),
                               parent.M.Inverse(kdl(axis)), KDL::Joint::RotAxis);
        EXPECT_TRUE(
            tree.addSegment(KDL::Segment(name, joint, parent.Inverse() * body[i], mass), previous));
      } else {
        const KDL::Joint joint(name + "_joint", KDL::Vector::Zero(), body[i].M.Inverse(kdl(axis)),
                               KDL::Joint::RotAxis);
        EXPECT_TRUE(
            tree.addSegment(KDL::Segment(name, joint, KDL::Frame::Identity(), mass), previous));
      }
      previous = name;
    }
  }
  return tree;
}

KDL::JntArray kdl_array(const Eigen::VectorXd& v) {
  KDL::JntArray out(v.size());
  for (Eigen::Index d = 0; d < v.size(); ++d) out(d) = v[d];
  return out;
}
Eigen::VectorXd eig(const KDL::JntArray& a) {
  Eigen::VectorXd out(a.rows());
  for (unsigned i = 0; i < a.rows(); ++i) out[i] = a(i);
  return out;
}

// Tip frame of a segment at pose q, walked up to the root (test_static_torques.cpp says
// why not TreeFkSolverPos_recursive).
KDL::Frame tree_frame(const KDL::Tree& tree, const KDL::JntArray& q, const std::string& name) {
  KDL::Frame frame = KDL::Frame::Identity();
  for (auto it = tree.getSegment(name); it != tree.getRootSegment(); it = it->second.parent) {
    const KDL::TreeElement& element = it->second;
    const bool moves = element.segment.getJoint().getType() != KDL::Joint::None;
    frame = element.segment.pose(moves ? q(element.q_nr) : 0.0) * frame;
  }
  return frame;
}

// The wrench (force f at point p; moment m about the armature origin added) as KDL wants
// it for a segment: in its tip frame, about its origin. KDL's f_ext acts on the segment.
KDL::Wrench local_wrench(const KDL::Frame& frame, const Vec3& p, const Vec3& f,
                         const Vec3& couple = Vec3::Zero()) {
  return frame.Inverse() * KDL::Wrench(kdl(f), kdl(p.cross(f) + couple));
}

KDL::WrenchMap zero_wrenches(const KDL::Tree& tree) {
  KDL::WrenchMap f_ext;
  for (const auto& [name, element] : tree.getSegments()) {
    if (name != "world") f_ext[name] = KDL::Wrench::Zero();
  }
  return f_ext;
}

Eigen::VectorXd kdl_torques(const KDL::Tree& tree, const Eigen::VectorXd& q,
                            const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                            const KDL::WrenchMap& f_ext, const Vec3& gravity) {
  KDL::TreeIdSolver_RNE rne(tree, kdl(gravity));
  KDL::JntArray tau(q.size());
  EXPECT_GE(rne.CartToJnt(kdl_array(q), kdl_array(qd), kdl_array(qdd), f_ext, tau), 0);
  return eig(tau);
}

// Two links in the vertical XZ plane along +X at rest, hinged about -Y so that positive
// angles raise them (Z up); rods with the slender-rod inertia default.
Skeleton vertical_arm(double l1, double l2, double m1, double m2, double c1, double c2) {
  Skeleton sk;
  sk.add_bone({"upper_arm", -1, Vec3::Zero(), Vec3(l1, 0, 0), {-Vec3::UnitY()}, {}, m1, c1});
  sk.add_bone({"forearm", 0, Vec3(l1, 0, 0), Vec3(l1 + l2, 0, 0), {-Vec3::UnitY()}, {}, m2, c2});
  return sk;
}

}  // namespace

// ---- the static limit -----------------------------------------------------------------

TEST(InverseDynamicsStatic, StillPoseEqualsTheStaticTorques) {
  // qd = qdd = 0 and a still root: the statics of MODEL.md 2, with any loads, no, one or
  // two supports and either split rule, on random branched trees and the humanoid.
  Rng rng(51);
  double worst = 0.0;
  for (int trial = 0; trial < 150; ++trial) {
    const Skeleton sk = random_dynamic_skeleton(rng, uniform_int(rng, 2, 16), 0.5);
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    LoadCase lc;
    lc.split = trial % 2 ? SupportSplit::Resultant : SupportSplit::SegmentMass;
    for (int k = 0; k < uniform_int(rng, 0, 3); ++k) {
      const int b = uniform_int(rng, 0, sk.bone_count() - 1);
      lc.loads.push_back(
          {b, random_point_on(rng, ws, b), uniform(rng, 10, 100) * random_unit_vector(rng)});
    }
    for (int k = 0; k < trial % 3; ++k) {
      const int b = uniform_int(rng, 0, sk.bone_count() - 1);
      lc.supports.push_back({b, random_point_on(rng, ws, b)});
    }
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(sk.dof_count());
    const double diff =
        max_abs_diff(dynamic_torques(sk, q, zero, zero, lc), static_muscle_torques(sk, q, lc));
    EXPECT_LE(diff, 1e-12) << "trial " << trial;
    worst = std::max(worst, diff);
  }
  const Humanoid h = make_humanoid();
  const Eigen::VectorXd q = random_pose(rng, h.skeleton, 0.2);
  Workspace ws(h.skeleton);
  forward_kinematics(h.skeleton, q, ws);
  LoadCase lc;
  lc.loads = {{h.hand_l, transform_point(ws, h.hand_l, h.grip_l), Vec3(0, 0, -20 * kG)}};
  lc.supports = {{h.foot_l, transform_point(ws, h.foot_l, h.sole_l)},
                 {h.foot_r, transform_point(ws, h.foot_r, h.sole_r)}};
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(h.skeleton.dof_count());
  EXPECT_LE(max_abs_diff(dynamic_torques(h.skeleton, q, zero, zero, lc),
                         static_muscle_torques(h.skeleton, q, lc)),
            1e-12);
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", worst);
  RecordProperty("worst_static_difference", text);
}

// ---- KDL ------------------------------------------------------------------------------

TEST(InverseDynamicsKdl, BranchedTreesWithVelocitiesAccelerationsAndLoads) {
  Rng rng(52);
  for (int trial = 0; trial < 40; ++trial) {
    const Skeleton sk = random_dynamic_skeleton(rng, uniform_int(rng, 2, 14), 0.6);
    const KDL::Tree tree = kdl_tree(sk, rng);
    ASSERT_EQ(tree.getNrOfJoints(), static_cast<unsigned>(sk.dof_count()));
    const int n = sk.dof_count();
    const Eigen::VectorXd q = random_pose(rng, sk, 3.0);
    const Eigen::VectorXd qd = random_vector(rng, n, 4.0), qdd = random_vector(rng, n, 20.0);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    LoadCase lc;
    lc.gravity = Vec3(0, 0, -kG);
    KDL::WrenchMap f_ext = zero_wrenches(tree);
    for (int k = 0; k < 3; ++k) {
      const int b = uniform_int(rng, 0, sk.bone_count() - 1);
      lc.loads.push_back({b, random_point_on(rng, ws, b), 50.0 * random_unit_vector(rng)});
      const std::string& name = sk.bone(b).name;
      f_ext[name] = f_ext[name] + local_wrench(tree_frame(tree, kdl_array(q), name),
                                               lc.loads.back().point, lc.loads.back().force);
    }
    const Eigen::VectorXd ours = dynamic_torques(sk, q, qd, qdd, lc);
    const Eigen::VectorXd theirs = kdl_torques(tree, q, qd, qdd, f_ext, lc.gravity);
    EXPECT_LE(max_abs_diff(ours, theirs), 1e-9) << "trial " << trial;
    // The motion matters (not a static test in disguise).
    EXPECT_GT(max_abs_diff(ours, static_muscle_torques(sk, q, lc)), 1e-3) << "trial " << trial;
  }
}

TEST(InverseDynamicsKdl, TwoSupportsActLikeTheFloorsWrenchOnTheFeet) {
  // With supports the floor supplies sum_b f_b (eq. D5), split between the feet; handed
  // to KDL as external wrenches on the feet, KDL's fixed-base torques must equal ours,
  // and the root carries nothing. Still trials check the static split (MODEL.md 2, both
  // rules) against KDL the same way.
  Rng rng(53);
  for (int trial = 0; trial < 30; ++trial) {
    const Skeleton sk = random_dynamic_skeleton(rng, uniform_int(rng, 3, 14), 0.6);
    const KDL::Tree tree = kdl_tree(sk, rng);
    const int n = sk.dof_count();
    const Eigen::VectorXd q = random_pose(rng, sk, 3.0);
    // Every third trial still (qd = qdd = 0): then KDL checks the statics' split itself.
    const bool still = trial % 3 == 0;
    const Eigen::VectorXd qd = still ? Eigen::VectorXd::Zero(n) : random_vector(rng, n, 3.0);
    const Eigen::VectorXd qdd = still ? Eigen::VectorXd::Zero(n) : random_vector(rng, n, 10.0);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    LoadCase lc;
    lc.split = trial % 2 ? SupportSplit::Resultant : SupportSplit::SegmentMass;
    lc.loads.push_back({0, random_point_on(rng, ws, 0), 30.0 * random_unit_vector(rng)});
    for (int k = 0; k < 2; ++k) {
      const int b = uniform_int(rng, 1, sk.bone_count() - 1);
      lc.supports.push_back({b, random_point_on(rng, ws, b)});
    }
    DynamicsWorkspace dws;
    const Eigen::VectorXd ours = dynamic_torques(sk, q, qd, qdd, lc, {}, &dws);
    KDL::WrenchMap f_ext = zero_wrenches(tree);
    const std::string& loaded = sk.bone(0).name;
    f_ext[loaded] = f_ext[loaded] + local_wrench(tree_frame(tree, kdl_array(q), loaded),
                                                 lc.loads[0].point, lc.loads[0].force);
    Vec3 p_t = Vec3::Zero();
    for (int i = 0; i < 2; ++i) p_t += dws.split.share[i] * lc.supports[i].point;
    const Vec3 couple = dws.ground_moment - p_t.cross(dws.ground_force);
    for (int i = 0; i < 2; ++i) {
      const Support& s = lc.supports[i];
      const std::string& name = sk.bone(s.bone).name;
      const double share = dws.split.share[i];
      f_ext[name] = f_ext[name] + local_wrench(tree_frame(tree, kdl_array(q), name), s.point,
                                               share * dws.ground_force, share * couple);
    }
    const Eigen::VectorXd theirs = kdl_torques(tree, q, qd, qdd, f_ext, lc.gravity);
    EXPECT_LE(max_abs_diff(ours, theirs), 1e-9) << "trial " << trial;
    for (int d = 0; d < sk.bone(0).dof_count; ++d) EXPECT_NEAR(ours[d], 0.0, 1e-9);
    if (still) {
      EXPECT_LE(max_abs_diff(theirs, static_muscle_torques(sk, q, lc)), 1e-9) << "trial " << trial;
    }
  }
}

// ---- closed forms ---------------------------------------------------------------------

TEST(InverseDynamicsAnalytic, TwoLinkArmMatchesTheTextbookEquations) {
  // Planar two-link arm in a vertical plane (angles from the horizontal, positive up),
  // rods of inertia I_i = m_i L_i^2 / 12 about their centres (the default):
  //   tau_1 = (I_1 + I_2 + m_1 c_1^2 + m_2 (l_1^2 + c_2^2 + 2 l_1 c_2 cos q_2)) qdd_1
  //         + (I_2 + m_2 (c_2^2 + l_1 c_2 cos q_2)) qdd_2
  //         - m_2 l_1 c_2 sin q_2 (2 qd_1 qd_2 + qd_2^2)
  //         + (m_1 c_1 + m_2 l_1) g cos q_1 + m_2 c_2 g cos(q_1 + q_2),
  //   tau_2 = (I_2 + m_2 (c_2^2 + l_1 c_2 cos q_2)) qdd_1 + (I_2 + m_2 c_2^2) qdd_2
  //         + m_2 l_1 c_2 sin q_2 qd_1^2 + m_2 c_2 g cos(q_1 + q_2)
  // (c_i: distance of link i's CoM from its joint).
  const double l1 = 0.30, l2 = 0.27, m1 = 2.0, m2 = 1.5, f1 = 0.55, f2 = 0.45;
  const Skeleton sk = vertical_arm(l1, l2, m1, m2, f1, f2);
  const double c1 = f1 * l1, c2 = f2 * l2, I1 = m1 * l1 * l1 / 12, I2 = m2 * l2 * l2 / 12;
  Rng rng(54);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q(2), qd(2), qdd(2);
    q << uniform(rng, -kPi, kPi), uniform(rng, -kPi, kPi);
    qd << uniform(rng, -6, 6), uniform(rng, -6, 6);
    qdd << uniform(rng, -30, 30), uniform(rng, -30, 30);
    const double cos2 = std::cos(q[1]), sin2 = std::sin(q[1]);
    const double m12 = I2 + m2 * (c2 * c2 + l1 * c2 * cos2);
    const double g1 =
        (m1 * c1 + m2 * l1) * kG * std::cos(q[0]) + m2 * c2 * kG * std::cos(q[0] + q[1]);
    const double g2 = m2 * c2 * kG * std::cos(q[0] + q[1]);
    const double tau1 =
        (I1 + I2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2 * l1 * c2 * cos2)) * qdd[0] +
        m12 * qdd[1] - m2 * l1 * c2 * sin2 * (2 * qd[0] * qd[1] + qd[1] * qd[1]) + g1;
    const double tau2 =
        m12 * qdd[0] + (I2 + m2 * c2 * c2) * qdd[1] + m2 * l1 * c2 * sin2 * qd[0] * qd[0] + g2;
    const Eigen::VectorXd tau = dynamic_torques(sk, q, qd, qdd, LoadCase{});
    EXPECT_NEAR(tau[0], tau1, 1e-10) << "trial " << trial;
    EXPECT_NEAR(tau[1], tau2, 1e-10) << "trial " << trial;
  }
}

TEST(InverseDynamicsAnalytic, PendulumSwingingAtAKnownRateFromSampledAngles) {
  // A rod pendulum (1.2 kg, 0.5 m, pivot at the origin) swinging q(t) = A sin(w t) about
  // the horizontal, sampled at 120 Hz as a clip would be: velocities and accelerations
  // from the Savitzky-Golay differentiator, then the torque against the closed form
  //   tau = (m L^2 / 3) qdd + m g (L / 2) cos q.
  const double m = 1.2, L = 0.5, A = 0.6, w = 2 * kPi * 1.5, dt = 1.0 / 120.0;
  const Skeleton sk = vertical_arm(L, 0.1, m, 0.0, 0.5, 0.5);
  const int frames = 240;
  Eigen::MatrixXd samples(frames, 2);
  for (int f = 0; f < frames; ++f) samples.row(f) << A * std::sin(w * f * dt), 0.0;
  const SmoothedSeries s = savitzky_golay(samples, dt, 9, 4);
  double worst_centred = 0.0, worst = 0.0, peak = 0.0;
  for (int f = 0; f < frames; ++f) {
    const double t = f * dt, q = A * std::sin(w * t), qdd = -A * w * w * std::sin(w * t);
    const double expected = m * L * L / 3 * qdd + m * kG * L / 2 * std::cos(q);
    const Eigen::VectorXd tau =
        dynamic_torques(sk, s.value.row(f).transpose(), s.velocity.row(f).transpose(),
                        s.acceleration.row(f).transpose(), LoadCase{});
    const double error = std::abs(tau[0] - expected);
    worst = std::max(worst, error);
    if (f >= 4 && f < frames - 4) worst_centred = std::max(worst_centred, error);
    peak = std::max(peak, std::abs(expected));
  }
  // The fit's truncation error at 120 Hz with a 9-sample quartic: centred fits within
  // 1e-4 of the peak torque; the off-centre fits of the first and last 4 frames
  // extrapolate, within 1 %.
  EXPECT_LT(worst_centred, 1e-4 * peak) << "worst " << worst_centred << " of " << peak;
  EXPECT_LT(worst, 1e-2 * peak) << "worst " << worst << " of " << peak;
}

// ---- the root's motion ----------------------------------------------------------------

TEST(InverseDynamicsRoot, AcceleratingBaseIsGravityChanged) {
  // Einstein's elevator: a base accelerating by a (no rotation) is the same as gravity
  // g - a on a still base.
  Rng rng(55);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_dynamic_skeleton(rng, uniform_int(rng, 2, 12), 0.5);
    const int n = sk.dof_count();
    const Eigen::VectorXd q = random_pose(rng, sk), qd = random_vector(rng, n, 3),
                          qdd = random_vector(rng, n, 10);
    RootMotion root;
    root.linear_velocity = random_unit_vector(rng);  // a steady velocity changes nothing
    root.linear_acceleration = 5.0 * random_unit_vector(rng);
    LoadCase moving, still;
    still.gravity = moving.gravity - root.linear_acceleration;
    EXPECT_LE(max_abs_diff(dynamic_torques(sk, q, qd, qdd, moving, root),
                           dynamic_torques(sk, q, qd, qdd, still)),
              1e-10)
        << "trial " << trial;
  }
}

TEST(InverseDynamicsRoot, RotatingBaseIsAVirtualRootJoint) {
  // The armature frame turning about an axis u through its origin at rate w, w' equals
  // the same tree hung from an extra massless bone with one dof about u at q = 0,
  // qd = w, qdd = w'.
  Rng rng(56);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_dynamic_skeleton(rng, uniform_int(rng, 2, 10), 0.5);
    const Vec3 u = random_unit_vector(rng);
    Skeleton big;
    big.add_bone({"virtual", -1, Vec3::Zero(), Vec3(0, 0, 0.1), {u}, {}, 0.0, 0.5});
    for (int b = 0; b < sk.bone_count(); ++b) {
      const Bone& bone = sk.bone(b);
      BoneSpec spec{bone.name, bone.parent + 1, bone.head, bone.tail, {}, {}, bone.mass, bone.com};
      for (int d = bone.first_dof; d < bone.first_dof + bone.dof_count; ++d)
        spec.axes.push_back(sk.dof(d).axis);
      big.set_inertia(big.add_bone(spec), bone.inertia);
    }
    const int n = sk.dof_count();
    const Eigen::VectorXd q = random_pose(rng, sk), qd = random_vector(rng, n, 3),
                          qdd = random_vector(rng, n, 10);
    const double w = uniform(rng, -3, 3), wd = uniform(rng, -10, 10);
    Eigen::VectorXd qb(n + 1), qdb(n + 1), qddb(n + 1);
    qb << 0.0, q;
    qdb << w, qd;
    qddb << wd, qdd;
    RootMotion root;
    root.angular_velocity = w * u;
    root.angular_acceleration = wd * u;
    const Eigen::VectorXd tau = dynamic_torques(sk, q, qd, qdd, LoadCase{}, root);
    const Eigen::VectorXd tau_big = dynamic_torques(big, qb, qdb, qddb, LoadCase{});
    EXPECT_LE(max_abs_diff(tau, tau_big.tail(n)), 1e-10) << "trial " << trial;
  }
}

TEST(InverseDynamicsSupport, GroundReactionIsTheMomentumBalance) {
  // The floor's force is sum_b m_b a_cb - M g - sum of the loads (Newton for the whole
  // body), whatever the split; a still figure gets exactly its weight back.
  Rng rng(57);
  const Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  const int n = sk.dof_count();
  const Eigen::VectorXd q = random_pose(rng, sk, 0.2), qd = random_vector(rng, n, 2),
                        qdd = random_vector(rng, n, 8);
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  LoadCase lc;
  lc.loads = {{h.hand_r, transform_point(ws, h.hand_r, h.grip_r), Vec3(0, 0, -10 * kG)}};
  lc.supports = {{h.foot_l, transform_point(ws, h.foot_l, h.sole_l)},
                 {h.foot_r, transform_point(ws, h.foot_r, h.sole_r)}};
  RootMotion root;
  root.linear_acceleration = Vec3(0.5, -0.2, 1.0);
  DynamicsWorkspace dws;
  const Eigen::VectorXd tau = dynamic_torques(sk, q, qd, qdd, lc, root, &dws);
  Vec3 momentum_rate = Vec3::Zero();
  for (int b = 0; b < sk.bone_count(); ++b) {
    momentum_rate += sk.bone(b).mass * dws.com_acceleration[b];
  }
  const Vec3 expected = momentum_rate - sk.total_mass() * lc.gravity - lc.loads[0].force;
  EXPECT_LT((dws.ground_force - expected).norm(), 1e-9);
  for (int d = 0; d < sk.bone(h.pelvis).dof_count; ++d) EXPECT_NEAR(tau[d], 0.0, 1e-9);
  EXPECT_GT(dws.split.t, 0.0);
  EXPECT_LT(dws.split.t, 1.0);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  dynamic_torques(sk, q, zero, zero, lc, {}, &dws);
  EXPECT_LT((dws.ground_force - Vec3(0, 0, (sk.total_mass() + 10) * kG)).norm(), 1e-9);
}

TEST(InverseDynamicsSupport, RaisingAnArmFastLoadsThatSidesFoot) {
  // The resultant rule counts the segments' inertial forces -m a_c (eq. D6): raising the
  // right arm fast accelerates its mass upwards, the floor must push harder on the right,
  // and t (towards the second support, the right foot) grows from the still 0.5.
  const Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  const int n = sk.dof_count();
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  LoadCase lc;
  lc.supports = {{h.foot_l, transform_point(ws, h.foot_l, h.sole_l)},
                 {h.foot_r, transform_point(ws, h.foot_r, h.sole_r)}};
  DynamicsWorkspace still, lifting;
  dynamic_torques(sk, q, q, q, lc, {}, &still);
  EXPECT_NEAR(still.split.t, 0.5, 1e-9);
  // The right upper arm (T-pose along -X): the dof whose positive rotation lifts it (+Z).
  const int upper_r = sk.bone_index("upper_arm.R");
  int lift = -1;
  for (int d = sk.bone(upper_r).first_dof; d < sk.bone(upper_r).first_dof + 3; ++d) {
    const Vec3 v = ws.axis[d].cross(ws.tail[upper_r] - ws.origin[d]);
    if (v.z() > 0.2) lift = d;
  }
  ASSERT_GE(lift, 0);
  Eigen::VectorXd qdd = Eigen::VectorXd::Zero(n);
  qdd[lift] = 20.0;
  dynamic_torques(sk, q, q, qdd, lc, {}, &lifting);
  EXPECT_GT(lifting.split.t, still.split.t + 1e-3) << "right foot (second) carries more";
}

// ---- errors ---------------------------------------------------------------------------

TEST(InverseDynamicsErrors, NamesTheBadInput) {
  const Skeleton sk = vertical_arm(0.3, 0.3, 1, 1, 0.5, 0.5);
  DynamicsWorkspace dws(sk);
  Eigen::VectorXd tau(2), ok = Eigen::VectorXd::Zero(2), nan = ok;
  nan[1] = std::nan("");
  auto message = [&](auto&& fn) {
    try {
      fn();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] {
              inverse_dynamics(sk, Eigen::VectorXd::Zero(3), ok, ok, {}, {}, dws, tau);
            }).find("angles: expected 2"),
            std::string::npos);
  EXPECT_NE(message([&] {
              inverse_dynamics(sk, ok, nan, ok, {}, {}, dws, tau);
            }).find("velocities: dof 1 of bone 'forearm'"),
            std::string::npos);
  EXPECT_NE(
      message([&] { inverse_dynamics(sk, ok, ok, nan, {}, {}, dws, tau); }).find("accelerations"),
      std::string::npos);
  RootMotion bad;
  bad.linear_acceleration.x() = std::nan("");
  EXPECT_NE(
      message([&] { inverse_dynamics(sk, ok, ok, ok, bad, {}, dws, tau); }).find("root motion"),
      std::string::npos);
  LoadCase lc;
  lc.loads = {{7, Vec3::Zero(), Vec3::Zero()}};
  EXPECT_NE(message([&] { inverse_dynamics(sk, ok, ok, ok, {}, lc, dws, tau); }).find("load 0"),
            std::string::npos);
}

TEST(InverseDynamicsErrors, InertiaMustBePhysical) {
  Skeleton sk = vertical_arm(0.3, 0.3, 1, 1, 0.5, 0.5);
  Mat3 bad = Mat3::Zero();
  bad.diagonal() << 1.0, 0.1, 0.1;  // violates I2 + I3 >= I1
  EXPECT_THROW(sk.set_inertia(1, bad), Error);
  Mat3 skew = Mat3::Identity();
  skew(0, 1) = 0.5;
  EXPECT_THROW(sk.set_inertia(1, skew), Error);
  try {
    sk.set_inertia(1, -Mat3::Identity());
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bone 'forearm'"), std::string::npos) << e.what();
  }
  sk.set_inertia(1, 0.01 * Mat3::Identity());
  EXPECT_EQ(rest_inertia(sk.bone(1)), 0.01 * Mat3::Identity());
  sk.set_inertia(1, std::nullopt);  // back to the rod: m L^2 / 12 across, 0 along X
  const Mat3 rod = rest_inertia(sk.bone(1));
  EXPECT_NEAR(rod(0, 0), 0.0, 1e-15);
  EXPECT_NEAR(rod(1, 1), 0.09 / 12, 1e-15);
  EXPECT_NEAR(rod(2, 2), 0.09 / 12, 1e-15);
}

// ---- Muscle-torque frames (MODEL.md 1.1) -----------------------------------------------

TEST(InverseDynamicsTorqueFrame, FramesReadTheSameJointMomentAsTheDofAxes) {
  // The same motion with and without frames: a bone's joint moment M is what its dofs'
  // generalized forces a_d . M say (solved from them where the three axes span), and with a
  // frame the torques are e_k . M. Still poses must equal the statics with frames too.
  Rng rng(57);
  int checked = 0;
  for (int trial = 0; trial < 80; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 2, 10);
    opt.min_dofs = 2;
    const Skeleton plain = random_skeleton(rng, opt);
    Skeleton framed = plain;
    add_random_torque_frames(rng, framed);
    const int n = plain.dof_count();
    const Eigen::VectorXd q = random_pose(rng, plain);
    const Eigen::VectorXd qd = random_vector(rng, n, 2.0), qdd = random_vector(rng, n, 5.0);
    Workspace ws(plain);
    forward_kinematics(plain, q, ws);
    LoadCase lc;
    for (int k = 0; k < trial % 3; ++k) {
      const int b = uniform_int(rng, 0, plain.bone_count() - 1);
      lc.supports.push_back({b, random_point_on(rng, ws, b)});
    }
    const Eigen::VectorXd generalized = dynamic_torques(plain, q, qd, qdd, lc);
    DynamicsWorkspace dws(framed);
    const Eigen::VectorXd tau = dynamic_torques(framed, q, qd, qdd, lc, {}, &dws);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    EXPECT_LE(max_abs_diff(dynamic_torques(framed, q, zero, zero, lc),
                           static_muscle_torques(framed, q, lc)),
              1e-10)
        << "trial " << trial;
    for (int b = 0; b < framed.bone_count(); ++b) {
      const Bone& bone = framed.bone(b);
      const int d0 = bone.first_dof;
      if (!bone.torque_frame) {
        for (int d = d0; d < d0 + bone.dof_count; ++d) EXPECT_EQ(tau[d], generalized[d]);
        continue;
      }
      Mat3 A, E;
      for (int k = 0; k < 3; ++k) {
        A.col(k) = ws.axis[d0 + k];
        E.col(k) = dws.kinematics.torque_axis[d0 + k];
      }
      EXPECT_LT((E.transpose() * E - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-10);
      const Eigen::JacobiSVD<Mat3> svd(A);
      if (svd.singularValues()[2] < 0.2) continue;  // near the chain's gimbal lock
      const Vec3 M = A.transpose().fullPivLu().solve(Vec3(generalized.segment<3>(d0)));
      const Vec3 want = E.transpose() * M;
      EXPECT_LT((Vec3(tau.segment<3>(d0)) - want).norm(), 1e-9 * (1.0 + M.norm()))
          << "trial " << trial << " bone " << bone.name;
      ++checked;
    }
  }
  EXPECT_GT(checked, 40);
}
