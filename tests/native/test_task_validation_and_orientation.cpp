// tasks.hpp: the orientation task's error and Jacobian (the rotation vector of
// R_target R^T and the angular Jacobian, restricted to its chain), its |e|, the checks of
// validate_task that no other test reaches, and a CoM task without supports.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <functional>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/tasks.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

// A root with x, y, z dofs and a child with an x dof; 4 dofs.
Skeleton two_bones() {
  Skeleton sk;
  sk.add_bone({"root",
               -1,
               Vec3(0, 0, 0),
               Vec3(0, 0, 0.5),
               {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)},
               {},
               3.0,
               0.5});
  sk.add_bone({"child", 0, Vec3(0, 0, 0.5), Vec3(0, 0, 1.0), {Vec3(1, 0, 0)}, {}, 1.0, 0.5});
  return sk;
}

}  // namespace

TEST(OrientationTask, ErrorIsTheRotationVectorToTheTarget) {
  const Skeleton sk = two_bones();
  Workspace ws;
  const Eigen::Vector4d q(0.2, 0.0, 0.0, 0.3);  // the child turned 0.5 rad about x in all
  forward_kinematics(sk, q, ws);
  Task t;
  t.kind = TaskKind::Orientation;
  t.bone = 1;
  const Vec3 axis = Vec3(1, 2, 2) / 3.0;
  t.target_rotation = Eigen::AngleAxisd(0.6, axis).toRotationMatrix();
  EXPECT_EQ(t.rows(), 3);
  Eigen::VectorXd e(3);
  Eigen::MatrixXd J(3, 4), scratch(3, 4);
  evaluate_task(sk, ws, t, {}, FloorFrame{}, e, J, scratch);
  // R_target R^T as a rotation vector, from the quaternion product (an independent route).
  const Eigen::Quaterniond d =
      Eigen::Quaterniond(t.target_rotation) *
      Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Vec3::UnitX())).conjugate();
  const Eigen::AngleAxisd expected(d);
  EXPECT_TRUE(e.isApprox(expected.angle() * expected.axis(), 1e-12)) << e.transpose();
  EXPECT_NEAR(task_error_norm(sk, ws, t, {}, FloorFrame{}), expected.angle(), 1e-12);
  // Angular Jacobian: column d is the world axis of dof d (all on one chain, the root's axes
  // at rest are world x, y, z; the child's x axis turned by the root's 0.2 about x is x).
  Eigen::Matrix<double, 3, 4> axes;
  axes << 1, 0, 0, 1, 0, std::cos(0.2), -std::sin(0.2), 0, 0, std::sin(0.2), std::cos(0.2), 0;
  EXPECT_TRUE(J.isApprox(axes, 1e-12)) << J;
  // Restricted to the child alone: the root's columns are zero.
  t.chain_length = 1;
  evaluate_task(sk, ws, t, {}, FloorFrame{}, e, J, scratch);
  EXPECT_TRUE(J.leftCols(3).isZero(0.0));
  EXPECT_TRUE(J.col(3).isApprox(Vec3::UnitX(), 1e-15));
}

TEST(OrientationTask, ValidationNamesTheTask) {
  const Skeleton sk = two_bones();
  Task t;
  t.kind = TaskKind::Orientation;
  t.bone = 1;
  t.weight = -1.0;
  EXPECT_EQ(error_of([&] { validate_task(sk, t, "task 4"); }),
            "task 4: weight must be finite and > 0, got -1.000000");
  t.weight = 1.0;
  t.tolerance = 0.0;
  EXPECT_EQ(error_of([&] { validate_task(sk, t, "task 4"); }),
            "task 4: tolerance must be finite and > 0, got 0.000000");
  t.tolerance = 1e-3;
  t.target_rotation(0, 0) = std::nan("");
  EXPECT_EQ(error_of([&] { validate_task(sk, t, "task 4"); }), "task 4: target must be finite");
  t.target_rotation = 2.0 * Mat3::Identity();
  EXPECT_EQ(error_of([&] { validate_task(sk, t, "task 4"); }),
            "task 4: target must be a rotation matrix");
  t.target_rotation = -Mat3::Identity();  // orthogonal, but a reflection
  EXPECT_EQ(error_of([&] { validate_task(sk, t, "task 4"); }),
            "task 4: target must be a rotation matrix");
  t.target_rotation = Eigen::AngleAxisd(2.0, Vec3(0, 1, 1).normalized()).toRotationMatrix();
  EXPECT_NO_THROW(validate_task(sk, t, "task 4"));
}

TEST(OrientationTask, ACorruptKindHasNoRowsAndIsRefused) {
  Task t;
  t.kind = static_cast<TaskKind>(9);
  t.bone = 0;
  EXPECT_EQ(t.rows(), 0);
  EXPECT_EQ(error_of([&] { validate_task(two_bones(), t, "task 4"); }),
            "task 4: unknown task kind 9");
}

TEST(CenterOfMassTask, TheSupportCentreNeedsSupports) {
  EXPECT_EQ(error_of([] { support_centre({}); }),
            "centre-of-mass task without a target needs supports (set_loads)");
}
