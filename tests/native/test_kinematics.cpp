// Forward kinematics, Jacobians and centre of mass (kinematics.hpp; MODEL.md 1 and 8).
// Hand-computed chains pin the conventions (Euler order, axes about the head, after the
// parent's motion); random trees and the humanoid check the analytic Jacobians against
// central finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Runs `fn`, expects halfjoint::Error whose message contains every one of `parts`.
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

void expect_vec_near(const Vec3& actual, const Vec3& expected, double tol) {
  EXPECT_LE((actual - expected).norm(), tol)
      << "actual " << actual.transpose() << ", expected " << expected.transpose();
}

// Two links along +X in the XY plane, both hinged about +Z: the textbook planar arm.
Skeleton planar_arm(double l1, double l2, double m1 = 0.0, double m2 = 0.0) {
  Skeleton sk;
  sk.add_bone({"upper", -1, Vec3::Zero(), Vec3(l1, 0, 0), {Vec3::UnitZ()}, {}, m1, 0.5});
  sk.add_bone({"fore", 0, Vec3(l1, 0, 0), Vec3(l1 + l2, 0, 0), {Vec3::UnitZ()}, {}, m2, 0.5});
  return sk;
}

}  // namespace

TEST(KinematicsFK, RestPoseReproducesRestGeometry) {
  Rng rng(1);
  const Skeleton sk = random_skeleton(rng);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), ws);
  for (int b = 0; b < sk.bone_count(); ++b) {
    expect_vec_near(ws.head[b], sk.bone(b).head, 1e-15);
    expect_vec_near(ws.tail[b], sk.bone(b).tail, 1e-15);
    EXPECT_TRUE(ws.rotation[b].isIdentity(1e-15));
  }
  for (int d = 0; d < sk.dof_count(); ++d) {
    expect_vec_near(ws.axis[d], sk.dof(d).axis, 1e-15);
    expect_vec_near(ws.origin[d], sk.bone(sk.dof(d).bone).head, 1e-15);
  }
}

TEST(KinematicsFK, SingleBoneRotatesAboutItsHead) {
  // Head at (1, 0, 0), pointing +Y; a quarter turn about +Z sends the tail to (0, 0, 0).
  Skeleton sk;
  sk.add_bone({"b", -1, Vec3(1, 0, 0), Vec3(1, 1, 0), {Vec3::UnitZ()}, {}, 2.0, 0.25});
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Constant(1, kPi / 2), ws);
  expect_vec_near(ws.head[0], Vec3(1, 0, 0), 1e-15);
  expect_vec_near(ws.tail[0], Vec3(0, 0, 0), 1e-15);
  expect_vec_near(ws.com[0], Vec3(0.75, 0, 0), 1e-15);  // a quarter of the way to the tail
}

TEST(KinematicsFK, TwoLinkPlanarArmMatchesClosedForm) {
  const double l1 = 0.3, l2 = 0.25, q1 = 0.7, q2 = -1.1;
  const Skeleton sk = planar_arm(l1, l2);
  Workspace ws(sk);
  Eigen::VectorXd q(2);
  q << q1, q2;
  forward_kinematics(sk, q, ws);
  const Vec3 elbow(l1 * std::cos(q1), l1 * std::sin(q1), 0);
  const Vec3 hand = elbow + Vec3(l2 * std::cos(q1 + q2), l2 * std::sin(q1 + q2), 0);
  expect_vec_near(ws.head[1], elbow, 1e-15);
  expect_vec_near(ws.tail[1], hand, 1e-15);
  expect_vec_near(ws.origin[1], elbow, 1e-15);  // the elbow dof sits at the forearm's head
  expect_vec_near(ws.axis[1], Vec3::UnitZ(), 1e-15);
}

TEST(KinematicsFK, BallJointComposesEulerAxesOutermostFirst) {
  // Axes (Z, X): R = Rz(q1) * Rx(q2). The inner axis X is carried by the outer rotation,
  // so its world axis is Rz(q1) X; the outer axis stays Z.
  const double q1 = 0.4, q2 = 0.9;
  Skeleton sk;
  sk.add_bone(
      {"ball", -1, Vec3(0, 0, 1), Vec3(0, 1, 1), {Vec3::UnitZ(), Vec3::UnitX()}, {}, 1.0, 0.5});
  Workspace ws(sk);
  Eigen::VectorXd q(2);
  q << q1, q2;
  forward_kinematics(sk, q, ws);
  const Mat3 R = (Eigen::AngleAxisd(q1, Vec3::UnitZ()) * Eigen::AngleAxisd(q2, Vec3::UnitX()))
                     .toRotationMatrix();
  EXPECT_TRUE(ws.rotation[0].isApprox(R, 1e-15));
  expect_vec_near(ws.tail[0], Vec3(0, 0, 1) + R * Vec3(0, 1, 0), 1e-15);
  expect_vec_near(ws.axis[0], Vec3::UnitZ(), 1e-15);
  expect_vec_near(ws.axis[1], Eigen::AngleAxisd(q1, Vec3::UnitZ()) * Vec3::UnitX(), 1e-15);
}

TEST(KinematicsFK, ChildWithOffsetHeadMovesRigidlyWithParent) {
  // The child's head is not the parent's tail: it must still be carried as a point of
  // the parent's body, and its own rotation applies about that carried head.
  Skeleton sk;
  sk.add_bone({"p", -1, Vec3::Zero(), Vec3(1, 0, 0), {Vec3::UnitZ()}, {}, 0.0, 0.5});
  sk.add_bone({"c", 0, Vec3(0.5, 0.2, 0), Vec3(0.5, 0.2, 1), {Vec3::UnitY()}, {}, 0.0, 0.5});
  Workspace ws(sk);
  Eigen::VectorXd q(2);
  q << kPi / 2, kPi / 2;
  forward_kinematics(sk, q, ws);
  // Rz(90) sends (0.5, 0.2, 0) to (-0.2, 0.5, 0); the child's Y axis becomes -X and a
  // quarter turn about -X sends the bone direction +Z to +Y.
  expect_vec_near(ws.head[1], Vec3(-0.2, 0.5, 0), 1e-15);
  expect_vec_near(ws.axis[1], Vec3(-1, 0, 0), 1e-15);
  expect_vec_near(ws.tail[1], Vec3(-0.2, 1.5, 0), 1e-15);
}

TEST(KinematicsFK, AcceptsDefaultConstructedWorkspace) {
  // forward_kinematics sizes a workspace that does not fit the model yet.
  const Skeleton sk = planar_arm(1.0, 1.0);
  Workspace ws;
  forward_kinematics(sk, Eigen::VectorXd::Zero(2), ws);
  ASSERT_EQ(ws.tail.size(), 2u);
  expect_vec_near(ws.tail[1], Vec3(2, 0, 0), 1e-15);
}

TEST(KinematicsJacobian, PointJacobianMatchesFiniteDifferencesOnRandomTrees) {
  Rng rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 1, 12);
    opt.branch_probability = trial % 2 ? 0.5 : 0.0;
    const Skeleton sk = random_skeleton(rng, opt);
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    Eigen::MatrixXd J(3, sk.dof_count());
    for (int b = 0; b < sk.bone_count(); ++b) {
      const Vec3 p = random_point_on(rng, ws, b);
      point_jacobian(sk, ws, b, p, J);
      const Eigen::MatrixXd Jn = numeric_jacobian(attached_point(sk, ws, b, p), q);
      EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial << " bone " << b;
    }
  }
}

TEST(KinematicsJacobian, PointJacobianColumnsOutsideTheChainAreZero) {
  // Only the dofs of the bone and its ancestors move a point fixed to it; the
  // finite-difference test covers this too, but this states it exactly.
  Rng rng(3);
  const Skeleton sk = random_skeleton(rng, {12, 0.6});
  Workspace ws(sk);
  forward_kinematics(sk, random_pose(rng, sk), ws);
  Eigen::MatrixXd J(3, sk.dof_count());
  for (int b = 0; b < sk.bone_count(); ++b) {
    point_jacobian(sk, ws, b, ws.tail[b], J);
    for (int d = 0; d < sk.dof_count(); ++d) {
      if (!sk.in_subtree(sk.dof(d).bone, b)) {
        EXPECT_EQ(J.col(d).norm(), 0.0) << "bone " << b << " dof " << d;
      }
    }
  }
}

TEST(KinematicsJacobian, OrientationJacobianMatchesFiniteDifferencesOnRandomTrees) {
  Rng rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 1, 12);
    opt.branch_probability = trial % 2 ? 0.5 : 0.0;
    const Skeleton sk = random_skeleton(rng, opt);
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    Eigen::MatrixXd J(3, sk.dof_count());
    for (int b = 0; b < sk.bone_count(); ++b) {
      orientation_jacobian(sk, ws, b, J);
      const Eigen::MatrixXd Jn = numeric_angular_jacobian(rotation_of_pose(sk, b), q);
      EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial << " bone " << b;
    }
  }
}

TEST(KinematicsCenterOfMass, EqualsDirectMassWeightedSum) {
  Rng rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const Skeleton sk = random_skeleton(rng, {uniform_int(rng, 1, 15), 0.5});
    Workspace ws(sk);
    forward_kinematics(sk, random_pose(rng, sk), ws);
    const Vec3 c = center_of_mass(sk, ws);
    // Direct sum from the current heads and tails, independent of ws.com.
    double mass = 0.0;
    Vec3 moment = Vec3::Zero();
    for (int b = 0; b < sk.bone_count(); ++b) {
      const Bone& bone = sk.bone(b);
      mass += bone.mass;
      moment += bone.mass * (ws.head[b] + bone.com * (ws.tail[b] - ws.head[b]));
    }
    EXPECT_NEAR(mass, sk.total_mass(), 1e-12);
    if (mass > 0) expect_vec_near(c, moment / mass, 1e-12);
    expect_vec_near(ws.center_of_mass, c, 0.0);
    // The root's subtree aggregates are the whole body (random_skeleton has one root).
    EXPECT_NEAR(ws.subtree_mass[0], mass, 1e-12);
    expect_vec_near(ws.subtree_mass_moment[0], moment, 1e-12);
  }
}

TEST(KinematicsCenterOfMass, SubtreeAggregatesSumTheirBones) {
  Rng rng(6);
  const Skeleton sk = random_skeleton(rng, {15, 0.6});
  Workspace ws(sk);
  forward_kinematics(sk, random_pose(rng, sk), ws);
  center_of_mass(sk, ws);
  for (int a = 0; a < sk.bone_count(); ++a) {
    double m = 0.0;
    Vec3 moment = Vec3::Zero();
    for (int b = 0; b < sk.bone_count(); ++b) {
      if (!sk.in_subtree(a, b)) continue;
      m += sk.bone(b).mass;
      moment += sk.bone(b).mass * ws.com[b];
    }
    EXPECT_NEAR(ws.subtree_mass[a], m, 1e-12) << "bone " << a;
    expect_vec_near(ws.subtree_mass_moment[a], moment, 1e-12);
  }
}

TEST(KinematicsCenterOfMass, MasslessSkeletonHasOriginAndZeroJacobian) {
  const Skeleton sk = planar_arm(1.0, 1.0);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Constant(2, 0.3), ws);
  expect_vec_near(center_of_mass(sk, ws), Vec3::Zero(), 0.0);
  Eigen::MatrixXd J = Eigen::MatrixXd::Constant(3, 2, 7.0);
  center_of_mass_jacobian(sk, ws, J);
  EXPECT_EQ(J.norm(), 0.0);
}

TEST(KinematicsCenterOfMass, JacobianMatchesFiniteDifferencesOnRandomTrees) {
  Rng rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    RandomSkeletonOptions opt;
    opt.bones = uniform_int(rng, 1, 15);
    opt.branch_probability = trial % 2 ? 0.5 : 0.0;
    const Skeleton sk = random_skeleton(rng, opt);
    if (sk.total_mass() <= 0) continue;
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    Eigen::MatrixXd J(3, sk.dof_count());
    center_of_mass_jacobian(sk, ws, J);
    const Eigen::MatrixXd Jn = numeric_jacobian(com_of_pose(sk), q);
    EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial;
  }
}

TEST(KinematicsCenterOfMass, JacobianIsMassWeightedMeanOfSegmentPointJacobians) {
  // J_G = sum_s m_s J_s(c_s) / M: the identity the paper's J_G^T P term relies on.
  Rng rng(8);
  const Skeleton sk = random_skeleton(rng, {14, 0.5});
  Workspace ws(sk);
  forward_kinematics(sk, random_pose(rng, sk), ws);
  center_of_mass(sk, ws);
  Eigen::MatrixXd JG(3, sk.dof_count()), Js(3, sk.dof_count());
  center_of_mass_jacobian(sk, ws, JG);
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(3, sk.dof_count());
  for (int b = 0; b < sk.bone_count(); ++b) {
    point_jacobian(sk, ws, b, ws.com[b], Js);
    expected += sk.bone(b).mass / sk.total_mass() * Js;
  }
  EXPECT_LT((JG - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(KinematicsCenterOfMass, JacobianCoversSeveralRoots) {
  // Two separate roots (the model allows it): the centre of mass is over both and each
  // root's dofs move only its own tree.
  Skeleton sk;
  sk.add_bone({"a", -1, Vec3::Zero(), Vec3(1, 0, 0), {Vec3::UnitZ()}, {}, 1.0, 0.5});
  sk.add_bone({"b", -1, Vec3(0, 1, 0), Vec3(0, 1, 1), {Vec3::UnitX()}, {}, 3.0, 0.5});
  const Eigen::VectorXd q = Eigen::Vector2d(0.3, -0.6);
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  const Vec3 c = center_of_mass(sk, ws);
  expect_vec_near(c, (1.0 * ws.com[0] + 3.0 * ws.com[1]) / 4.0, 1e-15);
  Eigen::MatrixXd J(3, 2);
  center_of_mass_jacobian(sk, ws, J);
  EXPECT_LT((J - numeric_jacobian(com_of_pose(sk), q)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(KinematicsHumanoid, HasDocumentedShapeAndMass) {
  const Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  EXPECT_EQ(sk.bone_count(), 50);
  EXPECT_EQ(sk.dof_count(), 90);
  EXPECT_NEAR(sk.total_mass(), 75.0, 1e-9);
  EXPECT_EQ(sk.bone(h.pelvis).parent, -1);
  EXPECT_EQ(sk.bone_index("head"), h.head);
  EXPECT_EQ(sk.bone_index("hand.L"), h.hand_l);
  EXPECT_EQ(sk.bone_index("hand.R"), h.hand_r);
  EXPECT_EQ(sk.bone_index("foot.L"), h.foot_l);
  EXPECT_EQ(sk.bone_index("foot.R"), h.foot_r);
  // Left is +X, soles on the floor, centre of mass a little above the hips and between
  // the feet (a T-pose is left-right symmetric).
  EXPECT_GT(sk.bone(h.hand_l).head.x(), 0.5);
  EXPECT_LT(sk.bone(h.hand_r).head.x(), -0.5);
  EXPECT_DOUBLE_EQ(h.sole_l.z(), 0.0);
  EXPECT_DOUBLE_EQ(h.sole_r.z(), 0.0);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), ws);
  const Vec3 c = center_of_mass(sk, ws);
  EXPECT_NEAR(c.x(), 0.0, 1e-12);
  EXPECT_GT(c.z(), 0.85);
  EXPECT_LT(c.z(), 1.10);
  // Scaling the height scales the geometry and leaves the mass to `body_mass`.
  const Humanoid tall = make_humanoid(2.0, 90.0);
  EXPECT_NEAR(tall.skeleton.total_mass(), 90.0, 1e-9);
  expect_vec_near(tall.skeleton.bone(tall.head).tail, sk.bone(h.head).tail * 2.0 / 1.75, 1e-12);
}

TEST(KinematicsHumanoid, JacobiansMatchFiniteDifferences) {
  const Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  Rng rng(9);
  const Eigen::VectorXd q = random_pose(rng, sk, 0.8);
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::MatrixXd J(3, sk.dof_count());
  for (int b : {h.hand_l, h.hand_r, h.foot_l, h.head}) {
    const Vec3 p = ws.tail[b];
    point_jacobian(sk, ws, b, p, J);
    EXPECT_LT((J - numeric_jacobian(attached_point(sk, ws, b, p), q)).cwiseAbs().maxCoeff(), 1e-6);
    orientation_jacobian(sk, ws, b, J);
    EXPECT_LT((J - numeric_angular_jacobian(rotation_of_pose(sk, b), q)).cwiseAbs().maxCoeff(),
              1e-6);
  }
  center_of_mass_jacobian(sk, ws, J);
  EXPECT_LT((J - numeric_jacobian(com_of_pose(sk), q)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(KinematicsErrors, RejectsWrongAngleCount) {
  const Skeleton sk = planar_arm(1.0, 1.0);
  Workspace ws(sk);
  expect_error_naming([&] { forward_kinematics(sk, Eigen::VectorXd::Zero(3), ws); },
                      {"angles", "expected 2", "got 3"});
  expect_error_naming([&] { forward_kinematics(sk, Eigen::VectorXd(), ws); }, {"angles", "got 0"});
}

TEST(KinematicsErrors, RejectsNonFiniteAngleNamingTheBone) {
  const Skeleton sk = planar_arm(1.0, 1.0);
  Workspace ws(sk);
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(2);
    q[1] = bad;
    expect_error_naming([&] { forward_kinematics(sk, q, ws); }, {"dof 1", "'fore'"});
  }
}

TEST(KinematicsErrors, RejectsJacobianOfWrongShape) {
  const Skeleton sk = planar_arm(1.0, 1.0, 1.0, 1.0);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(2), ws);
  center_of_mass(sk, ws);
  Eigen::MatrixXd wrong_cols(3, 3), wrong_rows(2, 2);
  expect_error_naming([&] { point_jacobian(sk, ws, 1, Vec3::Zero(), wrong_cols); },
                      {"point_jacobian", "3 x 2", "3 x 3"});
  expect_error_naming([&] { point_jacobian(sk, ws, 1, Vec3::Zero(), wrong_rows); },
                      {"point_jacobian", "2 x 2"});
  expect_error_naming([&] { orientation_jacobian(sk, ws, 1, wrong_cols); },
                      {"orientation_jacobian"});
  expect_error_naming([&] { center_of_mass_jacobian(sk, ws, wrong_rows); },
                      {"center_of_mass_jacobian"});
}

TEST(KinematicsErrors, RejectsBadBoneIndex) {
  const Skeleton sk = planar_arm(1.0, 1.0);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(2), ws);
  Eigen::MatrixXd J(3, 2);
  for (int bad : {-1, 2, 100}) {
    expect_error_naming([&] { point_jacobian(sk, ws, bad, Vec3::Zero(), J); },
                        {"point_jacobian", std::to_string(bad), "out of range"});
    expect_error_naming([&] { orientation_jacobian(sk, ws, bad, J); },
                        {"orientation_jacobian", std::to_string(bad)});
  }
}
