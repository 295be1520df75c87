// The centre-of-mass task balances in the floor plane normal to gravity (tasks.hpp,
// FloorFrame), as the statics split the supports: the humanoid built Y-up (gravity along
// -y) and solved must give the angles of the same humanoid built Z-up, and on both the
// centre of mass must end over the centre of the feet, measured along gravity.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "halfjoint/kinematics.hpp"
#include "halfjoint/simulation.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

// The skeleton with every rest point and axis turned by R (the same body, another frame).
Skeleton turned(const Skeleton& sk, const Mat3& R) {
  Skeleton out;
  for (int b = 0; b < sk.bone_count(); ++b) {
    const Bone& bone = sk.bone(b);
    BoneSpec spec;
    spec.name = bone.name;
    spec.parent = bone.parent;
    spec.head = R * bone.head;
    spec.tail = R * bone.tail;
    for (int k = 0; k < bone.dof_count; ++k) {
      const Dof& dof = sk.dof(bone.first_dof + k);
      spec.axes.push_back(R * dof.axis);
      spec.limits.emplace_back(dof.q_min, dof.q_max);
    }
    spec.mass = bone.mass;
    spec.com = bone.com;
    if (bone.com_point) spec.com_point = R * *bone.com_point;
    out.add_bone(spec);
  }
  return out;
}

struct Solved {
  Eigen::VectorXd angles;
  Vec3 com, support_centre, gravity;
  double com_error = 0.0;  // the task's |e| of the last frame
};

// Standing on both feet, the CoM task at level 0 while the left hand reaches forward and
// down holding 30 N (level 1): everything given Z-up and turned by R.
Solved stand_and_reach(const Humanoid& h, const Mat3& R) {
  const Skeleton sk = turned(h.skeleton, R);
  const Vec3 gravity = R * Vec3(0, 0, -9.81);
  StrengthModel strength(sk);
  strength.set_gravity(gravity);
  // Without comfort: its gradient weighs the torques of the unloaded dofs, which are
  // rounding noise (1e-14 N m) whose signs differ between the two frames, so comfort alone
  // makes the two runs part by 4e-4 rad within 5 frames (measured, with or without this task).
  SimulationOptions opt;
  opt.comfort = false;
  Simulation sim(sk, strength, opt);
  LoadCase loads;
  loads.gravity = gravity;
  loads.loads.push_back({h.hand_l, R * h.grip_l, R * Vec3(0, 0, -30)});
  loads.supports.push_back({h.foot_l, R * h.sole_l});
  loads.supports.push_back({h.foot_r, R * h.sole_r});
  sim.set_loads(loads);
  Task com;
  com.kind = TaskKind::CenterOfMass;
  const int com_id = sim.add_task(com);
  Task reach;
  reach.bone = h.hand_l;
  reach.point = R * h.grip_l;
  reach.target_position = R * (h.grip_l + Vec3(-0.1, -0.45, -0.35));
  reach.priority = 1;
  sim.add_task(reach);
  Solved run;
  for (int frame = 0; frame < 48; ++frame)
    run.com_error = sim.step(1.0 / 24, 1.0 / 24).task_errors[com_id];
  run.angles = sim.angles();
  Workspace ws;
  forward_kinematics(sk, run.angles, ws);
  run.com = center_of_mass(sk, ws);
  run.support_centre = 0.5 * (transform_point(ws, h.foot_l, R * h.sole_l) +
                              transform_point(ws, h.foot_r, R * h.sole_r));
  run.gravity = gravity;
  return run;
}

// |the CoM's offset from the support centre, without its component along gravity|.
double horizontal_offset(const Solved& r) {
  const Vec3 down = r.gravity.normalized();
  const Vec3 d = r.com - r.support_centre;
  return (d - d.dot(down) * down).norm();
}

}  // namespace

TEST(ComTaskFloorPlane, YUpBalancesLikeZUp) {
  const Humanoid h = make_humanoid();
  // Z up -> Y up: a rotation by -90 degrees about x takes z to y (and y to -z).
  const Mat3 y_up =
      Eigen::AngleAxisd(-0.5 * 3.14159265358979323846, Vec3::UnitX()).toRotationMatrix();
  ASSERT_TRUE((y_up * Vec3::UnitZ()).isApprox(Vec3::UnitY(), 1e-15));
  const Solved z = stand_and_reach(h, Mat3::Identity());
  const Solved y = stand_and_reach(h, y_up);
  ASSERT_EQ(z.angles.size(), y.angles.size());
  EXPECT_LE((z.angles - y.angles).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LE((y_up * z.com - y.com).norm(), 1e-9);
  EXPECT_NEAR(z.com_error, y.com_error, 1e-9);
  // The pose moved (the reach pulls the CoM forward: the task has work to do) ...
  EXPECT_GT(z.angles.cwiseAbs().maxCoeff(), 0.05);
  // ... and the CoM is over the feet, along gravity, within the task's tolerance (1 mm).
  EXPECT_LE(horizontal_offset(z), 1e-3);
  EXPECT_LE(horizontal_offset(y), 1e-3);
  EXPECT_LE(z.com_error, 1e-3);
}

// A target given in floor coordinates means the same point of the floor on both frames:
// FloorFrame of gravity -y has u = x, v = -z, so the Z-up floor point (x, y) is (x, y).
TEST(ComTaskFloorPlane, AnExplicitTargetIsInFloorCoordinates) {
  const FloorFrame z_up = floor_frame(Vec3(0, 0, -9.81));
  const FloorFrame y_up = floor_frame(Vec3(0, -9.81, 0));
  const Vec3 p(0.3, -0.2, 0.9);
  const Vec3 p_turned(p.x(), p.z(), -p.y());  // the same point, Y-up
  EXPECT_EQ(z_up.coordinates(p), Eigen::Vector2d(0.3, -0.2));
  EXPECT_TRUE(y_up.coordinates(p_turned).isApprox(Eigen::Vector2d(0.3, -0.2), 1e-15));
  const std::vector<Support> feet_z{{0, Vec3(0.1, 0.0, 0.0)}, {0, Vec3(-0.1, 0.2, 0.0)}};
  const std::vector<Support> feet_y{{0, Vec3(0.1, 0.0, 0.0)}, {0, Vec3(-0.1, 0.0, -0.2)}};
  EXPECT_EQ(support_centre(feet_z), Eigen::Vector2d(0.0, 0.1));
  EXPECT_TRUE(support_centre(feet_y, y_up).isApprox(Eigen::Vector2d(0.0, 0.1), 1e-15));
}
