// Static torques (static_torques.hpp; MODEL.md 2): closed forms by hand, the paper's
// Jacobian-transpose form, KDL as an independent oracle (chains and trees), supported
// bodies (one and two supports, re-rooting), the half-joint split and input validation.
#include <gtest/gtest.h>

#include <cmath>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/tree.hpp>
#include <kdl/treeidsolver_recursive_newton_euler.hpp>
#include <limits>
#include <map>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/static_torques.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kG = 9.81;
constexpr double kPi = 3.14159265358979323846;

template <class Fn>
void expect_error_naming(Fn&& fn, std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "no halfjoint::Error thrown";
  } catch (const Error& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "message '" << e.what() << "' does not name '" << part << "'";
    }
  }
}

double max_abs_diff(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

// FK + centre of mass + load torques in one call, as every caller must sequence them.
Eigen::VectorXd load_torques_at(const Skeleton& sk, const Eigen::VectorXd& q, const LoadCase& lc,
                                Workspace* ws_out = nullptr) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::VectorXd tau(sk.dof_count());
  load_torques(sk, ws, lc, tau);
  if (ws_out) *ws_out = ws;
  return tau;
}

// Random point loads (about a held 1-10 kg) on random bones at the current pose.
std::vector<PointLoad> random_loads(Rng& rng, const Skeleton& sk, const Workspace& ws, int n) {
  std::vector<PointLoad> loads;
  for (int k = 0; k < n; ++k) {
    const int b = uniform_int(rng, 0, sk.bone_count() - 1);
    loads.push_back(
        {b, random_point_on(rng, ws, b), uniform(rng, 10, 100) * random_unit_vector(rng)});
  }
  return loads;
}

// ---- KDL oracle ------------------------------------------------------------------------
// Each bone gets a body frame B_i at rest (origin at its head, a random orientation Q_i,
// so that KDL frames differ from armature space and the CoM really has to be expressed
// in the tip frame). A bone with k dofs becomes k KDL segments: the first one's joint is
// expressed in the parent's body frame and its f_tip carries B_parent to B_i; the others
// rotate in B_i with identity f_tip; the last one (named like the bone) carries the mass,
// its CoM given in its tip frame B_i. A bone without dofs is one fixed segment.

KDL::Vector kdl(const Vec3& v) { return KDL::Vector(v.x(), v.y(), v.z()); }
Vec3 eig(const KDL::Vector& v) { return Vec3(v.x(), v.y(), v.z()); }
KDL::Frame kdl(const Mat3& R, const Vec3& p) {
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    kdl(p));
}

struct KdlSegment {
  std::string hook;
  KDL::Segment segment;
};

std::vector<KdlSegment> kdl_segments(const Skeleton& sk, Rng& rng) {
  std::vector<KDL::Frame> body(sk.bone_count());
  std::vector<KdlSegment> out;
  for (int i = 0; i < sk.bone_count(); ++i) {
    const Bone& bone = sk.bone(i);
    std::normal_distribution<double> normal(0.0, 1.0);
    const Mat3 Q = Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
                       .normalized()
                       .toRotationMatrix();
    body[i] = kdl(Q, bone.head);
    const KDL::Frame parent = bone.parent >= 0 ? body[bone.parent] : KDL::Frame::Identity();
    const std::string hook = bone.parent >= 0 ? sk.bone(bone.parent).name : "world";
    const Vec3 com_rest = bone.head + bone.com * (bone.tail - bone.head);
    const KDL::RigidBodyInertia inertia(bone.mass, body[i].Inverse(kdl(com_rest)));
    if (bone.dof_count == 0) {
      out.push_back({hook, KDL::Segment(bone.name, KDL::Joint(KDL::Joint::None),
                                        parent.Inverse() * body[i], inertia)});
      continue;
    }
    std::string previous = hook;
    for (int j = 0; j < bone.dof_count; ++j) {
      const Vec3 axis = sk.dof(bone.first_dof + j).axis;
      const bool last = j + 1 == bone.dof_count;
      const std::string name = last ? bone.name : bone.name + "." + std::to_string(j);
      if (j == 0) {
        const KDL::Joint joint(name + "_joint", parent.Inverse(kdl(bone.head)),
                               parent.M.Inverse(kdl(axis)), KDL::Joint::RotAxis);
        out.push_back({previous, KDL::Segment(name, joint, parent.Inverse() * body[i],
                                              last ? inertia : KDL::RigidBodyInertia::Zero())});
      } else {
        const KDL::Joint joint(name + "_joint", KDL::Vector::Zero(), body[i].M.Inverse(kdl(axis)),
                               KDL::Joint::RotAxis);
        out.push_back({previous, KDL::Segment(name, joint, KDL::Frame::Identity(),
                                              last ? inertia : KDL::RigidBodyInertia::Zero())});
      }
      previous = name;
    }
  }
  return out;
}

KDL::JntArray kdl_q(const Eigen::VectorXd& q) {
  KDL::JntArray out(q.size());
  for (Eigen::Index d = 0; d < q.size(); ++d) out(d) = q[d];
  return out;
}

Eigen::VectorXd eig(const KDL::JntArray& a) {
  Eigen::VectorXd out(a.rows());
  for (unsigned i = 0; i < a.rows(); ++i) out[i] = a(i);
  return out;
}

// The wrench of a force f applied at armature-space point p, expressed as KDL wants it
// for segment `frame` (its tip frame at the current pose): in that frame, about its origin.
KDL::Wrench local_wrench(const KDL::Frame& frame, const Vec3& p, const Vec3& f) {
  return frame.Inverse() * KDL::Wrench(kdl(f), kdl(p.cross(f)));
}

// Tip frame of a tree segment at pose q, from the segments' own poses walked up to the
// root. KDL 1.5.1's TreeFkSolverPos_recursive disagreed with this walk (and with
// ChainFkSolverPos_recursive on getChain() of the same tree, same q_nr) for many bones of
// the random trees below; not investigated further, so it is not used.
KDL::Frame tree_frame(const KDL::Tree& tree, const KDL::JntArray& q, const std::string& name) {
  KDL::Frame frame = KDL::Frame::Identity();
  for (auto it = tree.getSegment(name); it != tree.getRootSegment(); it = it->second.parent) {
    const KDL::TreeElement& element = it->second;
    const bool moves = element.segment.getJoint().getType() != KDL::Joint::None;
    frame = element.segment.pose(moves ? q(element.q_nr) : 0.0) * frame;
  }
  return frame;
}

// Two links in the vertical XZ plane along +X at rest, hinged about -Y so that positive
// angles raise them (Z up).
Skeleton vertical_arm(double l1, double l2, double m1, double m2, double c1, double c2) {
  Skeleton sk;
  sk.add_bone({"upper_arm", -1, Vec3::Zero(), Vec3(l1, 0, 0), {-Vec3::UnitY()}, {}, m1, c1});
  sk.add_bone({"forearm", 0, Vec3(l1, 0, 0), Vec3(l1 + l2, 0, 0), {-Vec3::UnitY()}, {}, m2, c2});
  return sk;
}

// A standing "leg" given directly in its posed geometry (q = 0): pelvis (root) above the
// hip at (0, 0, 1), thigh forward to the knee at (0, -0.3, 0.6), shin back to the ankle at
// the origin, all dofs about +X. Masses 10, 8, 4 kg at the middle of each bone.
Skeleton standing_leg() {
  Skeleton sk;
  sk.add_bone({"pelvis", -1, Vec3(0, 0, 1), Vec3(0, 0.2, 1.2), {Vec3::UnitX()}, {}, 10.0, 0.5});
  sk.add_bone({"thigh", 0, Vec3(0, 0, 1), Vec3(0, -0.3, 0.6), {Vec3::UnitX()}, {}, 8.0, 0.5});
  sk.add_bone({"shin", 1, Vec3(0, -0.3, 0.6), Vec3(0, 0, 0), {Vec3::UnitX()}, {}, 4.0, 0.5});
  return sk;
}

// Pelvis (root, dofs X, Y, Z) carrying a 40 kg trunk that can lean (dofs X, Y) and two
// straight one-bone legs under the hips, feet at (+-0.1, 0, 0) (dofs X, Y). Dof indices:
// pelvis 0-2, trunk 3-4, leg.L 5-6, leg.R 7-8. Total mass 70 kg.
Skeleton two_legged() {
  Skeleton sk;
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  sk.add_bone({"pelvis", -1, Vec3(0, 0, 0.9), Vec3(0, 0, 1.0), {X, Y, Z}, {}, 10.0, 0.5});
  sk.add_bone({"trunk", 0, Vec3(0, 0, 1.0), Vec3(0, 0, 1.6), {X, Y}, {}, 40.0, 0.5});
  sk.add_bone({"leg.L", 0, Vec3(0.1, 0, 0.9), Vec3(0.1, 0, 0), {X, Y}, {}, 10.0, 0.45});
  sk.add_bone({"leg.R", 0, Vec3(-0.1, 0, 0.9), Vec3(-0.1, 0, 0), {X, Y}, {}, 10.0, 0.45});
  return sk;
}
constexpr int kLeanDof = 4;  // trunk about Y: tips its mass towards -X (negative) or +X
constexpr int kHipAbductionL = 6, kHipAbductionR = 8, kHipFlexionL = 5, kHipFlexionR = 7;
constexpr int kLeftFoot = 2, kRightFoot = 3;

}  // namespace

// ---- closed forms ----------------------------------------------------------------------

TEST(StaticTorquesAnalytic, TwoLinkPlanarArmWithHandLoad) {
  // Weights m g at horizontal distances x from each joint; a raising (positive) muscle
  // torque balances sum m g x (paper's elbow-and-shoulder example, by hand).
  const double l1 = 0.30, l2 = 0.27, m1 = 2.0, m2 = 1.5, c1 = 0.55, c2 = 0.45, load = 3.0;
  const double q1 = 0.5, q2 = 0.8;
  const Skeleton sk = vertical_arm(l1, l2, m1, m2, c1, c2);
  const double x_elbow = l1 * std::cos(q1);
  const double x_c1 = c1 * x_elbow;
  const double x_c2 = x_elbow + c2 * l2 * std::cos(q1 + q2);
  const double x_hand = x_elbow + l2 * std::cos(q1 + q2);
  const double z_hand = l1 * std::sin(q1) + l2 * std::sin(q1 + q2);

  LoadCase lc;
  lc.loads.push_back({1, Vec3(x_hand, 0, z_hand), Vec3(0, 0, -load * kG)});
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::Vector2d(q1, q2), ws);
  center_of_mass(sk, ws);
  ASSERT_LT((ws.tail[1] - Vec3(x_hand, 0, z_hand)).norm(), 1e-15);
  Eigen::VectorXd tau_m(2), tau_load(2);
  muscle_torques(sk, ws, lc, tau_m);
  load_torques(sk, ws, lc, tau_load);

  const double shoulder = kG * (m1 * x_c1 + m2 * x_c2 + load * x_hand);
  const double elbow = kG * (m2 * (x_c2 - x_elbow) + load * (x_hand - x_elbow));
  EXPECT_NEAR(tau_m[0], shoulder, 1e-12);
  EXPECT_NEAR(tau_m[1], elbow, 1e-12);
  EXPECT_GT(tau_m[1], 0.0);  // holding a weight forward needs elbow flexion
  EXPECT_NEAR(tau_load[0], -shoulder, 1e-12);
  EXPECT_NEAR(tau_load[1], -elbow, 1e-12);
}

TEST(StaticTorquesAnalytic, ArmStraightUpNeedsNoTorque) {
  // All weights on the vertical through the shoulder: zero moment arm.
  const Skeleton sk = vertical_arm(0.3, 0.3, 2.0, 1.5, 0.5, 0.5);
  LoadCase lc;
  lc.loads.push_back({1, Vec3(0, 0, 0.6), Vec3(0, 0, -30.0)});
  const Eigen::VectorXd tau = load_torques_at(sk, Eigen::Vector2d(kPi / 2, 0.0), lc);
  EXPECT_NEAR(tau[0], 0.0, 1e-12);
  EXPECT_NEAR(tau[1], 0.0, 1e-12);
}

TEST(StaticTorquesAnalytic, GravityArgumentIsUsed) {
  // Torques are linear in gravity for the weights alone: doubling g doubles them, zero g
  // leaves only the loads.
  Rng rng(11);
  const Skeleton sk = random_skeleton(rng, {8, 0.4});
  const Eigen::VectorXd q = random_pose(rng, sk);
  LoadCase lc;
  const Eigen::VectorXd base = load_torques_at(sk, q, lc);
  lc.gravity *= 2.0;
  EXPECT_LT(max_abs_diff(load_torques_at(sk, q, lc), 2.0 * base), 1e-10);
  lc.gravity = Vec3::Zero();
  EXPECT_LT(load_torques_at(sk, q, lc).cwiseAbs().maxCoeff(), 1e-15);
}

// ---- the paper's Jacobian-transpose form -----------------------------------------------

TEST(StaticTorquesJacobianForm, MomentFormEqualsJacobianTransposeOnRandomTrees) {
  // tau_load = sum_i J_i^T F_i + J_G^T P with P = M g (paper section 4, MODEL.md 2).
  Rng rng(12);
  for (int trial = 0; trial < 30; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 1, 14), trial % 3 ? 0.5 : 0.0});
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    lc.gravity = Vec3(uniform(rng, -1, 1), uniform(rng, -1, 1), -9.81);
    lc.loads = random_loads(rng, sk, ws, uniform_int(rng, 0, 4));
    Eigen::VectorXd tau(sk.dof_count());
    load_torques(sk, ws, lc, tau);

    Eigen::MatrixXd J(3, sk.dof_count());
    center_of_mass_jacobian(sk, ws, J);
    Eigen::VectorXd expected = J.transpose() * (sk.total_mass() * lc.gravity);
    for (const PointLoad& load : lc.loads) {
      point_jacobian(sk, ws, load.bone, load.point, J);
      expected += J.transpose() * load.force;
    }
    EXPECT_LT(max_abs_diff(tau, expected), 1e-9) << "trial " << trial;
  }
}

TEST(StaticTorquesJacobianForm, GroundReactionIsAWrenchOnTheSupportBone) {
  // With a support, the ground reaction enters like any external wrench on the support
  // bone: force R = -sum f at p_S (point Jacobian) and couple M_R about p_S (orientation
  // Jacobian), on top of the loads and the weights.
  Rng rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 2, 14), 0.5});
    Workspace ws(sk);
    forward_kinematics(sk, random_pose(rng, sk), ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    lc.loads = random_loads(rng, sk, ws, 2);
    // One support: its share is the whole reaction (two supports: see
    // TwoSupportsFeetUnderHipsNeedNoHipAbductionTorque).
    const int foot = uniform_int(rng, 0, sk.bone_count() - 1);
    lc.supports.push_back({foot, random_point_on(rng, ws, foot)});
    Eigen::VectorXd tau(sk.dof_count());
    load_torques(sk, ws, lc, tau);

    Vec3 force = sk.total_mass() * lc.gravity;
    Vec3 moment = sk.total_mass() * ws.center_of_mass.cross(lc.gravity);
    Eigen::MatrixXd J(3, sk.dof_count());
    center_of_mass_jacobian(sk, ws, J);
    Eigen::VectorXd expected = J.transpose() * (sk.total_mass() * lc.gravity);
    for (const PointLoad& load : lc.loads) {
      point_jacobian(sk, ws, load.bone, load.point, J);
      expected += J.transpose() * load.force;
      force += load.force;
      moment += load.point.cross(load.force);
    }
    const std::vector<double> shares = support_shares(sk, ws, lc);
    for (size_t i = 0; i < lc.supports.size(); ++i) {
      const Support& s = lc.supports[i];
      const Vec3 R = -shares[i] * force;
      const Vec3 M_R = -shares[i] * (moment - s.point.cross(force));  // about p_S
      point_jacobian(sk, ws, s.bone, s.point, J);
      expected += J.transpose() * R;
      orientation_jacobian(sk, ws, s.bone, J);
      expected += J.transpose() * M_R;
    }
    EXPECT_LT(max_abs_diff(tau, expected), 1e-9) << "trial " << trial;
  }
}

TEST(StaticTorquesJacobianForm, MuscleTorqueIsMinusLoadTorque) {
  Rng rng(14);
  const Skeleton sk = random_skeleton(rng, {10, 0.5});
  Workspace ws(sk);
  forward_kinematics(sk, random_pose(rng, sk), ws);
  center_of_mass(sk, ws);
  LoadCase lc;
  lc.loads = random_loads(rng, sk, ws, 3);
  lc.supports.push_back({5, ws.tail[5]});
  Eigen::VectorXd tau_load(sk.dof_count()), tau_m(sk.dof_count());
  load_torques(sk, ws, lc, tau_load);
  muscle_torques(sk, ws, lc, tau_m);
  EXPECT_EQ(max_abs_diff(tau_m, -tau_load), 0.0);
}

// ---- KDL oracle ------------------------------------------------------------------------

TEST(StaticTorquesKdl, RandomChainGravityMatchesJntToGravity) {
  // KDL returns the holding torque G(q) = -tau_load = the muscle torque.
  Rng rng(15);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt = chain_options(uniform_int(rng, 1, 10));
    const Skeleton sk = random_skeleton(rng, opt);
    KDL::Chain chain;
    for (const KdlSegment& s : kdl_segments(sk, rng)) chain.addSegment(s.segment);
    ASSERT_EQ(chain.getNrOfJoints(), static_cast<unsigned>(sk.dof_count()));

    const Eigen::VectorXd q = random_pose(rng, sk, 3.0);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    // The KDL chain must reproduce our geometry before its torques mean anything: the
    // tip frame of the chain's last segment sits at the last bone's head.
    KDL::ChainFkSolverPos_recursive fk(chain);
    KDL::Frame tip;
    ASSERT_GE(fk.JntToCart(kdl_q(q), tip), 0);
    EXPECT_LT((eig(tip.p) - ws.head.back()).norm(), 1e-12) << "trial " << trial;

    KDL::ChainDynParam dyn(chain, KDL::Vector(0, 0, -kG));
    KDL::JntArray G(sk.dof_count());
    ASSERT_GE(dyn.JntToGravity(kdl_q(q), G), 0);
    Eigen::VectorXd tau_m(sk.dof_count());
    muscle_torques(sk, ws, LoadCase{}, tau_m);
    EXPECT_LT(max_abs_diff(tau_m, eig(G)), 1e-9) << "trial " << trial;
  }
}

TEST(StaticTorquesKdl, RandomChainWithPointLoadsMatchesRecursiveNewtonEuler) {
  // External forces go to KDL as wrenches on the bone's last segment, in its tip frame
  // about its origin; velocities and accelerations are zero (statics).
  Rng rng(16);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_skeleton(rng, chain_options(uniform_int(rng, 1, 10)));
    const std::vector<KdlSegment> segments = kdl_segments(sk, rng);
    KDL::Chain chain;
    std::map<std::string, int> segment_index;
    for (const KdlSegment& s : segments) {
      segment_index[s.segment.getName()] = chain.getNrOfSegments();
      chain.addSegment(s.segment);
    }
    const Eigen::VectorXd q = random_pose(rng, sk, 3.0);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    lc.loads = random_loads(rng, sk, ws, 3);

    KDL::ChainFkSolverPos_recursive fk(chain);
    KDL::Wrenches f_ext(chain.getNrOfSegments(), KDL::Wrench::Zero());
    for (const PointLoad& load : lc.loads) {
      const int s = segment_index.at(sk.bone(load.bone).name);
      KDL::Frame frame;
      ASSERT_GE(fk.JntToCart(kdl_q(q), frame, s + 1), 0);
      f_ext[s] = f_ext[s] + local_wrench(frame, load.point, load.force);
    }
    KDL::ChainIdSolver_RNE rne(chain, KDL::Vector(0, 0, -kG));
    const KDL::JntArray zero(sk.dof_count());
    KDL::JntArray holding(sk.dof_count());
    ASSERT_GE(rne.CartToJnt(kdl_q(q), zero, zero, f_ext, holding), 0);
    Eigen::VectorXd tau_m(sk.dof_count());
    muscle_torques(sk, ws, lc, tau_m);
    EXPECT_LT(max_abs_diff(tau_m, eig(holding)), 1e-9) << "trial " << trial;
  }
}

TEST(StaticTorquesKdl, RandomTreeWithPointLoadsMatchesTreeRecursiveNewtonEuler) {
  Rng rng(17);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 2, 14), 0.6});
    KDL::Tree tree("world");
    for (const KdlSegment& s : kdl_segments(sk, rng))
      ASSERT_TRUE(tree.addSegment(s.segment, s.hook));
    ASSERT_EQ(tree.getNrOfJoints(), static_cast<unsigned>(sk.dof_count()));
    // Joint numbering follows insertion order, i.e. our dof order; check it anyway.
    for (int d = 0; d < sk.dof_count(); ++d) {
      const Bone& bone = sk.bone(sk.dof(d).bone);
      const int j = sk.dof(d).index;
      const std::string name =
          j + 1 == bone.dof_count ? bone.name : bone.name + "." + std::to_string(j);
      ASSERT_EQ(GetTreeElementQNr(tree.getSegment(name)->second), static_cast<unsigned>(d));
    }

    const Eigen::VectorXd q = random_pose(rng, sk, 3.0);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    lc.loads = random_loads(rng, sk, ws, 4);

    KDL::WrenchMap f_ext;
    for (const auto& [name, element] : tree.getSegments()) {
      if (name != "world") f_ext[name] = KDL::Wrench::Zero();
    }
    for (int b = 0; b < sk.bone_count(); ++b) {
      const KDL::Frame frame = tree_frame(tree, kdl_q(q), sk.bone(b).name);
      EXPECT_LT((eig(frame.p) - ws.head[b]).norm(), 1e-12) << "bone " << b;
    }
    for (const PointLoad& load : lc.loads) {
      const std::string& name = sk.bone(load.bone).name;
      const KDL::Frame frame = tree_frame(tree, kdl_q(q), name);
      f_ext[name] = f_ext[name] + local_wrench(frame, load.point, load.force);
    }
    KDL::TreeIdSolver_RNE rne(tree, KDL::Vector(0, 0, -kG));
    const KDL::JntArray zero(sk.dof_count());
    KDL::JntArray holding(sk.dof_count());
    ASSERT_GE(rne.CartToJnt(kdl_q(q), zero, zero, f_ext, holding), 0);
    Eigen::VectorXd tau_m(sk.dof_count());
    muscle_torques(sk, ws, lc, tau_m);
    EXPECT_LT(max_abs_diff(tau_m, eig(holding)), 1e-9) << "trial " << trial;
  }
}

// ---- supported bodies ------------------------------------------------------------------

TEST(StaticTorquesSupport, StandingLegByHand) {
  // Only the forces outside a supported subtree count, with the opposite sign (MODEL.md
  // 2). Knee (shin's dof, origin (0, -0.3, 0.6)): pelvis and thigh weights, lever arms
  // along y of 0.1 + 0.3 and -0.15 + 0.3: tau_load = g (10 * 0.4 + 8 * 0.15) = 5.2 g.
  // Hip (thigh's dof, origin (0, 0, 1)): the pelvis weight, arm 0.1: tau_load = 1.0 g.
  // The pelvis (root) dof carries the whole, balanced body: 0.
  const Skeleton sk = standing_leg();
  LoadCase lc;
  lc.supports.push_back({2, Vec3::Zero()});
  Eigen::VectorXd tau_m(3);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(3), ws);
  center_of_mass(sk, ws);
  muscle_torques(sk, ws, lc, tau_m);
  EXPECT_NEAR(tau_m[0], 0.0, 1e-12);
  EXPECT_NEAR(tau_m[1], -1.0 * kG, 1e-12);
  EXPECT_NEAR(tau_m[2], -5.2 * kG, 1e-12);

  // Without the support the root holds everything and the signs of the leg flip to
  // the hanging case: the knee then carries the shin, arm -0.15 -> tau_load = -0.6 g.
  lc.supports.clear();
  muscle_torques(sk, ws, lc, tau_m);
  EXPECT_NEAR(tau_m[2], 0.6 * kG, 1e-12);
}

TEST(StaticTorquesSupport, StandingLegWithCarriedLoad) {
  // A 5 kg backpack hung on the pelvis at y = 0.2 adds 5 g * (0.2 + 0.3) at the knee and
  // 5 g * 0.2 at the hip.
  const Skeleton sk = standing_leg();
  LoadCase lc;
  lc.supports.push_back({2, Vec3::Zero()});
  lc.loads.push_back({0, Vec3(0, 0.2, 1.1), Vec3(0, 0, -5.0 * kG)});
  const Eigen::VectorXd tau = load_torques_at(sk, Eigen::VectorXd::Zero(3), lc);
  EXPECT_NEAR(tau[0], 0.0, 1e-12);
  EXPECT_NEAR(tau[1], (1.0 + 1.0) * kG, 1e-12);
  EXPECT_NEAR(tau[2], (5.2 + 2.5) * kG, 1e-12);
}

TEST(StaticTorquesSupport, OneSupportZeroesRootDofsOnRandomTrees) {
  // The reaction balances the whole body, so a dof whose subtree is everything carries
  // nothing; dofs whose subtree lacks the support are untouched by it.
  Rng rng(18);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 2, 14), 0.5});
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    LoadCase lc;
    lc.loads = random_loads(rng, sk, ws, 2);
    const Eigen::VectorXd fixed = load_torques_at(sk, q, lc);
    const int foot = uniform_int(rng, 0, sk.bone_count() - 1);
    lc.supports.push_back({foot, random_point_on(rng, ws, foot)});
    const Eigen::VectorXd supported = load_torques_at(sk, q, lc);
    for (int d = 0; d < sk.dof_count(); ++d) {
      const int b = sk.dof(d).bone;
      if (b == 0) {
        EXPECT_NEAR(supported[d], 0.0, 1e-9) << "root dof " << d;
      } else if (!sk.in_subtree(b, foot)) {
        EXPECT_NEAR(supported[d], fixed[d], 1e-12) << "dof " << d;
      }
    }
  }
}

TEST(StaticTorquesSupport, SupportPointOnTheSameBoneDoesNotMatter) {
  // R and M_R together are the whole balancing wrench; moving the contact point along
  // the foot changes how it splits into force and couple, not the torques.
  Rng rng(19);
  for (int trial = 0; trial < 10; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 2, 12), 0.5});
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    const int foot = uniform_int(rng, 0, sk.bone_count() - 1);
    LoadCase a, b;
    a.loads = b.loads = random_loads(rng, sk, ws, 2);
    a.supports.push_back({foot, random_point_on(rng, ws, foot)});
    b.supports.push_back({foot, random_point_on(rng, ws, foot)});
    EXPECT_LT(max_abs_diff(load_torques_at(sk, q, a), load_torques_at(sk, q, b)), 1e-9);
  }
}

TEST(StaticTorquesSupport, SupportedChainEqualsChainReRootedAtTheSupport) {
  // Representation invariance (virtual work): a chain standing on its last bone must
  // give the same joint torques as the same bodies re-rooted at that bone and held by
  // the world there. In the re-rooted chain each joint turns the other way (parent and
  // child swap), so its torque has the opposite sign. Built at the current pose as the
  // re-rooted rest pose, so its axes are our current world axes.
  Rng rng(20);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = uniform_int(rng, 2, 9);
    RandomSkeletonOptions opt = chain_options(n);
    opt.min_dofs = 1;
    const Skeleton sk = random_skeleton(rng, opt);
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    LoadCase lc;
    lc.loads = random_loads(rng, sk, ws, 3);
    lc.supports.push_back({n - 1, random_point_on(rng, ws, n - 1)});
    const Eigen::VectorXd supported = load_torques_at(sk, q, lc);

    // Re-rooted: bone m holds body n-1-m; its head is the joint to its new parent
    // (the old child's head) and it turns about the old child's dofs.
    Skeleton rev;
    std::vector<int> body_of(n);
    for (int m = 0; m < n; ++m) {
      const int body = n - 1 - m;
      BoneSpec spec;
      spec.name = "r" + std::to_string(m);
      spec.parent = m - 1;
      spec.head = m == 0 ? lc.supports[0].point : ws.head[body + 1];
      if (m > 0) {
        const Bone& joint_bone = sk.bone(body + 1);
        for (int j = 0; j < joint_bone.dof_count; ++j) {
          spec.axes.push_back(ws.axis[joint_bone.first_dof + j]);
        }
      }
      // Mass at the same place: the tail mirrors the head through the centre of mass.
      spec.mass = sk.bone(body).mass;
      const Vec3 arm = ws.com[body] - spec.head;
      spec.com = arm.norm() > 1e-6 ? 0.5 : 0.0;
      spec.tail = arm.norm() > 1e-6 ? Vec3(spec.head + 2 * arm) : Vec3(spec.head + Vec3::UnitX());
      rev.add_bone(spec);
      body_of[m] = body;
    }
    LoadCase rev_lc;
    for (const PointLoad& load : lc.loads) {
      rev_lc.loads.push_back({n - 1 - load.bone, load.point, load.force});
    }
    const Eigen::VectorXd rerooted =
        load_torques_at(rev, Eigen::VectorXd::Zero(rev.dof_count()), rev_lc);

    for (int m = 1; m < n; ++m) {
      const Bone& joint_bone = sk.bone(body_of[m] + 1);
      for (int j = 0; j < joint_bone.dof_count; ++j) {
        EXPECT_NEAR(supported[joint_bone.first_dof + j], -rerooted[rev.bone(m).first_dof + j], 1e-9)
            << "trial " << trial << " joint of bone " << body_of[m] + 1 << " axis " << j;
      }
    }
    for (int d = 0; d < sk.bone(0).dof_count; ++d) EXPECT_NEAR(supported[d], 0.0, 1e-9);
  }
}

TEST(StaticTorquesSupport, TwoSupportsSymmetricFigureSharesHalf) {
  const Skeleton sk = two_legged();
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), ws);
  center_of_mass(sk, ws);
  LoadCase lc;
  lc.supports = {{kLeftFoot, Vec3(0.1, 0, 0)}, {kRightFoot, Vec3(-0.1, 0, 0)}};
  const std::vector<double> shares = support_shares(sk, ws, lc);
  ASSERT_EQ(shares.size(), 2u);
  EXPECT_NEAR(shares[0], 0.5, 1e-15);
  EXPECT_NEAR(shares[1], 0.5, 1e-15);
  Eigen::VectorXd tau(sk.dof_count());
  load_torques(sk, ws, lc, tau);
  // Mirror symmetry: equal flexion (X) torques, opposite abduction (Y) torques; the
  // pelvis carries the balanced whole.
  EXPECT_NEAR(tau[kHipFlexionL], tau[kHipFlexionR], 1e-12);
  EXPECT_NEAR(tau[kHipAbductionL], -tau[kHipAbductionR], 1e-12);
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(tau[d], 0.0, 1e-12) << "pelvis dof " << d;
}

TEST(StaticTorquesSupport, TwoSupportsFeetUnderHipsNeedNoHipAbductionTorque) {
  // Physics of the lever rule: t puts a share (1 - t, t) of the vertical reaction at
  // each foot, and those two forces already balance the weight's moment when the centre
  // of mass projects onto the segment between the feet; the couple left to share is
  // the one about p_t = (1 - t) p_0 + t p_1, zero here. Each straight leg stands under
  // its own hip and carries half of the upper body plus itself vertically, so no hip
  // abduction torque is needed. Sharing the couple M_R taken about each support's own
  // point instead (what static_torques.cpp does) moves each foot's share onto the
  // centre-of-mass line and gives each hip a spurious 0.5 * 70 kg * g * 0.1 m = 34.3 N m.
  const Skeleton sk = two_legged();
  LoadCase lc;
  lc.supports = {{kLeftFoot, Vec3(0.1, 0, 0)}, {kRightFoot, Vec3(-0.1, 0, 0)}};
  const Eigen::VectorXd tau = load_torques_at(sk, Eigen::VectorXd::Zero(sk.dof_count()), lc);
  EXPECT_NEAR(tau[kHipAbductionL], 0.0, 1e-9) << "left hip abduction";
  EXPECT_NEAR(tau[kHipAbductionR], 0.0, 1e-9) << "right hip abduction";
}

TEST(StaticTorquesSupport, TwoSupportsShareByFloorProjectionClampedToTheFeet) {
  // t is the floor projection of the centre of mass onto foot 0 -> foot 1, computed here
  // from the centre of mass directly. Leaning the trunk moves the mass sideways and
  // beyond the feet, covering the interior and both clamps; at a clamp all of the
  // reaction goes to one foot, exactly the one-support case.
  const Skeleton sk = two_legged();
  const Vec3 p0(0.1, 0.02, 0.0), p1(-0.1, -0.03, 0.0);
  int interior = 0, clamped_low = 0, clamped_high = 0;
  for (double lean : {-1.2, -0.6, -0.2, 0.0, 0.3, 0.7, 1.2}) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(sk.dof_count());
    q[kLeanDof] = lean;
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    const Vec3 c = center_of_mass(sk, ws);
    const Eigen::Vector2d ab = (p1 - p0).head<2>(), ac = (c - p0).head<2>();
    const double t_raw = ab.dot(ac) / ab.squaredNorm();
    const double t = std::clamp(t_raw, 0.0, 1.0);

    LoadCase both, first, second, swapped;
    both.supports = {{kLeftFoot, p0}, {kRightFoot, p1}};
    swapped.supports = {{kRightFoot, p1}, {kLeftFoot, p0}};
    first.supports = {{kLeftFoot, p0}};
    second.supports = {{kRightFoot, p1}};
    const std::vector<double> shares = support_shares(sk, ws, both);
    EXPECT_NEAR(shares[0], 1 - t, 1e-12) << "lean " << lean;
    EXPECT_NEAR(shares[1], t, 1e-12) << "lean " << lean;
    const Eigen::VectorXd tau = load_torques_at(sk, q, both);
    // Naming the feet the other way round swaps the shares, not the torques.
    EXPECT_LT(max_abs_diff(load_torques_at(sk, q, swapped), tau), 1e-9) << "lean " << lean;
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(tau[d], 0.0, 1e-9) << "pelvis dof " << d;
    if (t_raw <= 0) {
      ++clamped_low;
      EXPECT_EQ(shares[1], 0.0);
      EXPECT_LT(max_abs_diff(tau, load_torques_at(sk, q, first)), 1e-9) << "lean " << lean;
    } else if (t_raw >= 1) {
      ++clamped_high;
      EXPECT_EQ(shares[0], 0.0);
      EXPECT_LT(max_abs_diff(tau, load_torques_at(sk, q, second)), 1e-9) << "lean " << lean;
    } else {
      ++interior;
    }
  }
  EXPECT_GT(interior, 0);
  EXPECT_GT(clamped_low, 0);
  EXPECT_GT(clamped_high, 0);
}

TEST(StaticTorquesSupport, ClampedShareGivesEverythingToOneFoot) {
  // The centre of mass projects beyond foot 1: t clamps to 1 and foot 0 carries nothing,
  // so its leg hangs: its dofs see the fixed-root torques (only its own weight).
  const Skeleton sk = two_legged();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(sk.dof_count());
  q[kLeanDof] = -1.4;  // lean the trunk far towards -X, past the right foot
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  ASSERT_LT(ws.center_of_mass.x(), -0.1);
  LoadCase lc;
  lc.supports = {{kLeftFoot, Vec3(0.1, 0, 0)}, {kRightFoot, Vec3(-0.1, 0, 0)}};
  const std::vector<double> shares = support_shares(sk, ws, lc);
  EXPECT_EQ(shares[0], 0.0);
  EXPECT_EQ(shares[1], 1.0);
  Eigen::VectorXd tau(sk.dof_count());
  load_torques(sk, ws, lc, tau);
  const Eigen::VectorXd hanging = load_torques_at(sk, q, LoadCase{});
  EXPECT_NEAR(tau[kHipFlexionL], hanging[kHipFlexionL], 1e-12);
  EXPECT_NEAR(tau[kHipAbductionL], hanging[kHipAbductionL], 1e-12);
}

TEST(StaticTorquesSupport, CoincidentSupportPointsShareEqually) {
  // Degenerate floor segment: the core splits evenly rather than dividing by zero.
  const Skeleton sk = two_legged();
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), ws);
  center_of_mass(sk, ws);
  LoadCase lc;
  lc.supports = {{kLeftFoot, Vec3(0, 0, 0)}, {kRightFoot, Vec3(0, 0, 0)}};
  const std::vector<double> shares = support_shares(sk, ws, lc);
  EXPECT_EQ(shares[0], 0.5);
  EXPECT_EQ(shares[1], 0.5);
}

TEST(StaticTorquesSupport, StandingHumanoidIsInEquilibrium) {
  // The 50-bone humanoid on both feet with a load in each hand: the pelvis carries
  // nothing (the floor balances all), the upper body does not feel the floor, and
  // standing on one foot moves the whole reaction into that leg.
  const Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  Rng rng(21);
  Eigen::VectorXd q = random_pose(rng, sk, 0.1);
  q.head(3).setZero();  // pelvis upright: the feet stay near the floor
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  LoadCase lc;
  lc.loads = {{h.hand_l, transform_point(ws, h.hand_l, h.grip_l), Vec3(0, 0, -5 * kG)},
              {h.hand_r, transform_point(ws, h.hand_r, h.grip_r), Vec3(0, 0, -2 * kG)}};
  const Eigen::VectorXd fixed = load_torques_at(sk, q, lc);
  LoadCase left = lc, right = lc, both = lc;
  left.supports = {{h.foot_l, transform_point(ws, h.foot_l, h.sole_l)}};
  right.supports = {{h.foot_r, transform_point(ws, h.foot_r, h.sole_r)}};
  both.supports = {left.supports[0], right.supports[0]};
  const double t = support_shares(sk, ws, both)[1];
  EXPECT_GT(t, 0.0);
  EXPECT_LT(t, 1.0);
  const Eigen::VectorXd on_left = load_torques_at(sk, q, left);
  for (const LoadCase* lc_ptr : {&both, &left, &right}) {
    const Eigen::VectorXd standing = load_torques_at(sk, q, *lc_ptr);
    for (int d = 0; d < sk.dof_count(); ++d) {
      const int b = sk.dof(d).bone;
      const bool holds_foot = sk.in_subtree(b, h.foot_l) || sk.in_subtree(b, h.foot_r);
      if (b == h.pelvis) {
        EXPECT_NEAR(standing[d], 0.0, 1e-9) << "pelvis dof " << d;
      } else if (!holds_foot) {
        EXPECT_NEAR(standing[d], fixed[d], 1e-12) << sk.bone(b).name;
      }
    }
  }
  // On the left foot only, the right leg hangs: its torques are the fixed-root ones.
  for (int d = 0; d < sk.dof_count(); ++d) {
    const int b = sk.dof(d).bone;
    if (b != h.pelvis && sk.in_subtree(b, h.foot_r)) {
      EXPECT_NEAR(on_left[d], fixed[d], 1e-12) << sk.bone(b).name;
    }
  }
}

// ---- half-joint split ------------------------------------------------------------------

TEST(StaticTorquesHalfJoints, SplitsSignIntoPair) {
  Eigen::VectorXd tau(4);
  tau << 3.5, -2.0, 0.0, -0.0;
  Eigen::VectorXd h(8);
  split_half_joints(tau, h);
  Eigen::VectorXd expected(8);
  expected << 3.5, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0;
  EXPECT_EQ(max_abs_diff(h, expected), 0.0);
  EXPECT_EQ(half_joint_of(1, true), 2);
  EXPECT_EQ(half_joint_of(1, false), 3);
}

TEST(StaticTorquesHalfJoints, PairsAreNonNegativeExclusiveAndRecombine) {
  // No co-contraction: at most one of d+ / d- carries load and d+ - d- = tau_m[d].
  Rng rng(22);
  const Humanoid hum = make_humanoid();
  const Skeleton& sk = hum.skeleton;
  Workspace ws(sk);
  forward_kinematics(sk, random_pose(rng, sk, 0.5), ws);
  center_of_mass(sk, ws);
  Eigen::VectorXd tau_m(sk.dof_count()), h(sk.half_joint_count());
  muscle_torques(sk, ws, LoadCase{}, tau_m);
  split_half_joints(tau_m, h);
  for (int d = 0; d < sk.dof_count(); ++d) {
    const double up = h[half_joint_of(d, true)], down = h[half_joint_of(d, false)];
    EXPECT_GE(up, 0.0);
    EXPECT_GE(down, 0.0);
    EXPECT_EQ(up * down, 0.0);
    EXPECT_EQ(up - down, tau_m[d]);
  }
}

// ---- validation ------------------------------------------------------------------------

TEST(StaticTorquesErrors, RejectsLoadOnBadBone) {
  const Skeleton sk = standing_leg();
  for (int bad : {-1, 3}) {
    LoadCase lc;
    lc.loads.push_back({0, Vec3::Zero(), Vec3::Zero()});
    lc.loads.push_back({bad, Vec3::Zero(), Vec3(0, 0, -1)});
    expect_error_naming([&] { validate(sk, lc); }, {"load 1", std::to_string(bad), "out of range"});
  }
}

TEST(StaticTorquesErrors, RejectsNonFiniteLoadNamingTheBone) {
  const Skeleton sk = standing_leg();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  LoadCase lc;
  lc.loads.push_back({1, Vec3::Zero(), Vec3(0, nan, 0)});
  expect_error_naming([&] { validate(sk, lc); }, {"load 0", "'thigh'", "force"});
  lc.loads[0] = {2, Vec3(inf, 0, 0), Vec3::Zero()};
  expect_error_naming([&] { validate(sk, lc); }, {"load 0", "'shin'", "point"});
}

TEST(StaticTorquesErrors, RejectsNonFiniteGravity) {
  const Skeleton sk = standing_leg();
  LoadCase lc;
  lc.gravity = Vec3(0, 0, std::numeric_limits<double>::quiet_NaN());
  expect_error_naming([&] { validate(sk, lc); }, {"gravity"});
}

TEST(StaticTorquesErrors, RejectsThreeSupports) {
  const Skeleton sk = standing_leg();
  LoadCase lc;
  lc.supports = {{0, Vec3::Zero()}, {1, Vec3::Zero()}, {2, Vec3::Zero()}};
  expect_error_naming([&] { validate(sk, lc); }, {"at most two supports", "3"});
}

TEST(StaticTorquesErrors, RejectsBadSupport) {
  const Skeleton sk = standing_leg();
  LoadCase lc;
  lc.supports = {{7, Vec3::Zero()}};
  expect_error_naming([&] { validate(sk, lc); }, {"support 0", "7"});
  lc.supports = {{2, Vec3(0, std::numeric_limits<double>::quiet_NaN(), 0)}};
  expect_error_naming([&] { validate(sk, lc); }, {"support 0", "'shin'", "point"});
}

TEST(StaticTorquesErrors, ValidLoadCasePasses) {
  const Skeleton sk = standing_leg();
  LoadCase lc;
  lc.loads.push_back({2, Vec3::Zero(), Vec3(0, 0, -1)});
  lc.supports = {{2, Vec3::Zero()}, {1, Vec3::Zero()}};
  EXPECT_NO_THROW(validate(sk, lc));
}
