// Refused input that no other test sends: each call must throw the exact message, naming
// the argument and the value, before any work (skeleton, strength model and table, IK
// solver, dynamics, torque gradient, fatigue histories, the shared range text).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/inverse_dynamics.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/prioritized_ik.hpp"
#include "halfjoint/strength.hpp"
#include "halfjoint/strength_table.hpp"
#include "halfjoint/torque_gradient.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

BoneSpec root_spec() {
  return {"root", -1, Vec3(0, 0, 0), Vec3(0, 0, 1), {Vec3(1, 0, 0)}, {}, 1.0, 0.5};
}

const std::string kHeader = "action,sex,model,base,p1,p2,p3,p4,source,assumed\n";
const std::string kGeneric =
    "generic,male,constant,,50,,,,x,1\ngeneric,female,constant,,30,,,,x,1\n";

std::string table_error(const std::string& text) {
  return error_of([&] { StrengthTable::parse(text, "t.csv"); });
}

}  // namespace

TEST(ErrorMessages, SkeletonBoneSpecs) {
  Skeleton sk;
  BoneSpec four = root_spec();
  four.axes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 0)};
  EXPECT_EQ(error_of([&] { sk.add_bone(four); }), "bone 'root': at most 3 rotation axes, got 4");
  BoneSpec limits = root_spec();
  limits.limits = {{-1.0, 1.0}, {-1.0, 1.0}};
  EXPECT_EQ(error_of([&] { sk.add_bone(limits); }), "bone 'root': 2 limits for 1 axes");
  BoneSpec crossed = root_spec();
  crossed.limits = {{0.5, -0.5}};
  EXPECT_EQ(error_of([&] { sk.add_bone(crossed); }),
            "bone 'root': axis 0: limits (0.500000, -0.500000) must satisfy min <= max");
  EXPECT_EQ(sk.bone_count(), 0);  // nothing was added
  sk.add_bone(root_spec());
  EXPECT_EQ(error_of([&] { sk.set_mass(0, std::nan(""), 0.5); }),
            "bone 'root': mass must be finite and >= 0, got nan");
  EXPECT_EQ(error_of([&] { sk.set_mass(0, -2.0, 0.5); }),
            "bone 'root': mass must be finite and >= 0, got -2.000000");
  EXPECT_EQ(sk.total_mass(), 1.0);
}

TEST(ErrorMessages, StrengthModelUse) {
  const Skeleton arm = make_arm();  // upper_arm (1 dof), forearm (1 dof), hand
  StrengthModel sm(arm);
  // A skeleton that lost bones cannot be synced onto.
  Skeleton stub;
  stub.add_bone(root_spec());
  EXPECT_EQ(error_of([&] { sm.sync(stub); }),
            "strength model: the skeleton has fewer bones or dofs than when the model was built; "
            "build a new StrengthModel");
  for (const Vec3& g : {Vec3(0, 0, 0), Vec3(0, std::nan(""), -9.81), Vec3(0, 0, 1e-13)}) {
    EXPECT_EQ(error_of([&] { sm.set_gravity(g); }), "strength gravity must be finite and non-zero");
  }
  sm.set_gravity(Vec3(0, -9.81, 0));  // a Y-up scene: the direction only
  EXPECT_EQ(sm.gravity_direction(), Vec3(0, -1, 0));
  EXPECT_EQ(error_of([&] { sm.describe(4); }),
            "half-joint index 4 out of range (skeleton has 4 half-joints)");
  EXPECT_EQ(sm.describe(3), "half-joint 3 (bone 'forearm', axis 0, -)");
  EXPECT_EQ(sm.find_bone("forearm"), 1);
  EXPECT_EQ(sm.find_bone("shin"), -1);
  EXPECT_EQ(sm.find_dof(1, 0), 1);
  EXPECT_EQ(sm.find_dof(2, 0), -1);  // the hand has no dof
  // Where a strength comes from: the table row's source, or the user's constant.
  const StrengthTable& table = sm.table();
  EXPECT_EQ(sm.source(0), table.rows()[table.find(sm.action(0), Sex::Male)].source);
  sm.set_constant(0, 42.0);
  EXPECT_EQ(sm.source(0), "user constant");
  EXPECT_FALSE(sm.assumed(0));
  EXPECT_EQ(error_of([&] { sm.source(-1); }),
            "half-joint index -1 out of range (skeleton has 4 half-joints)");
  // Evaluated on another skeleton, or on a workspace of another one.
  Workspace ws;
  double st0[4];
  EXPECT_EQ(error_of([&] { sm.evaluate(stub, ws, nullptr, st0, nullptr, nullptr); }),
            "strength model has 4 half-joints and 3 bones, the skeleton 2 and 1: call sync()");
  EXPECT_EQ(error_of([&] { sm.evaluate(arm, ws, nullptr, st0, nullptr, nullptr); }),
            "strength: workspace does not match the skeleton (run forward_kinematics)");
  forward_kinematics(arm, Eigen::VectorXd::Zero(2), ws);
  Eigen::VectorXd out(4);
  EXPECT_EQ(error_of([&] {
              percent_capable(arm, ws, sm, Eigen::VectorXd::Zero(3), Eigen::VectorXd(), out);
            }),
            "torque: expected 4 half-joint values, got 3");
  EXPECT_EQ(error_of([&] {
              percent_capable(arm, ws, sm, Eigen::VectorXd::Zero(4), Eigen::VectorXd::Zero(2), out);
            }),
            "fatigue: expected 4 values, got 2");
}

TEST(ErrorMessages, StrengthAssignments) {
  const Skeleton arm = make_arm();
  // shoulder_flexion is Chaffin's regression: angles between bones, never about a dof.
  StrengthModel sm(arm);
  StrengthAssignment chaffin;
  chaffin.action = "shoulder_flexion";
  chaffin.dof = 0;
  EXPECT_EQ(error_of([&] { sm.assign(0, chaffin); }),
            "half-joint 0 (bone 'upper_arm', axis 0, +): action 'shoulder_flexion' "
            "(chaffin_shoulder) uses unsigned angles: no dof, sign or offset");
  // An action with a row for one sex only.
  const StrengthTable one_sex =
      StrengthTable::parse(kHeader + kGeneric + "grip,male,constant,,40,,,,x,0\n", "t.csv");
  StrengthModel female(arm, one_sex);
  Population p;
  p.sex = Sex::Female;
  female.set_population(p);
  StrengthAssignment grip;
  grip.action = "grip";
  EXPECT_EQ(error_of([&] { female.assign(0, grip); }),
            "half-joint 0 (bone 'upper_arm', axis 0, +): action 'grip' has no row for sex "
            "'female'");
  // A constant row for men, a cosine for women: the bones an angle curve needs were never
  // chosen (a constant needs none), so changing the sex asks for the assignment again.
  const StrengthTable mixed = StrengthTable::parse(
      kHeader + kGeneric + "lift,male,constant,,40,,,,x,0\nlift,female,cosine,,30,60,0.8,0.5,x,0\n",
      "t.csv");
  StrengthModel changing(arm, mixed);
  StrengthAssignment lift;
  lift.action = "lift";
  changing.assign(2, lift);
  EXPECT_EQ(error_of([&] { changing.set_population(p); }),
            "half-joint 2 (bone 'forearm', axis 0, +): action 'lift' is a cosine curve for sex "
            "'female' but its bones were not chosen: assign it again");
  EXPECT_EQ(changing.population().sex, Sex::Male);  // nothing changed
}

TEST(ErrorMessages, StrengthTableRows) {
  // Chaffin's regression is linear in (aE, aS): a row negative at a corner of [0, 180]^2.
  EXPECT_EQ(
      table_error(kHeader + kGeneric + "s,male,chaffin_shoulder,,10,-1,0,0.3,x,0\n"),
      "strength table 't.csv', line 4, column 5 (p1): chaffin_shoulder row 's': strength <= 0 "
      "at aE 180.000000, aS 0.000000");
  EXPECT_EQ(table_error("action,sex,model,p1,sex\n"),
            "strength table 't.csv', line 1, column 5 (sex): duplicate column 'sex'");
  EXPECT_EQ(table_error(kHeader + kGeneric + "a,male,constant,,1,,,,x\n"),
            "strength table 't.csv', line 4: expected 10 fields, got 9");
  EXPECT_EQ(table_error(kHeader + kGeneric + "a,male,ratio,,0.5,,,,x,0\n"),
            "strength table 't.csv', line 4, column 4 (base): ratio row needs a base action");
  EXPECT_EQ(table_error("action,sex,model,p1,p2,p3,p4,source,assumed\n"
                        "generic,male,constant,50,,,,x,1\ngeneric,female,constant,30,,,,x,1\n"
                        "a,male,ratio,0.5,,,,x,0\n"),
            "strength table 't.csv', line 4: ratio row needs a 'base' column");
  EXPECT_EQ(table_error(kHeader + kGeneric + "a,male,constant,generic,1,,,,x,0\n"),
            "strength table 't.csv', line 4, column 4 (base): only ratio rows take a base "
            "action");
  // A moved peak (p2) only means something for a curve with a peak.
  EXPECT_EQ(table_error(kHeader + kGeneric + "a,male,ratio,generic,0.5,60,,,x,0\n"),
            "strength table 't.csv', line 4: ratio row 'a': p2 (peak angle) needs a cosine or "
            "anderson base, 'generic' is constant");
}

TEST(ErrorMessages, StrengthTableActionsInFirstSeenOrder) {
  const StrengthTable t =
      StrengthTable::parse(kHeader + kGeneric +
                               "b,female,constant,,1,,,,x,0\na,male,constant,,2,,,,x,0\n"
                               "b,male,constant,,3,,,,x,0\n",
                           "t.csv");
  EXPECT_EQ(t.actions(), (std::vector<std::string>{"generic", "b", "a"}));
  EXPECT_TRUE(t.has_action("a"));
  EXPECT_FALSE(t.has_action("c"));
}

TEST(ErrorMessages, PrioritizedIkShapes) {
  PrioritizedIk ik;
  ik.resize(3);
  const Eigen::VectorXd g3 = Eigen::VectorXd::Zero(3), g2 = Eigen::VectorXd::Zero(2);
  EXPECT_EQ(error_of([&] { ik.set_comfort(g2, Eigen::MatrixXd::Zero(3, 3)); }),
            "PrioritizedIk: comfort gradient has the wrong length");
  EXPECT_EQ(error_of([&] { ik.set_comfort(g3, Eigen::MatrixXd::Zero(3, 2)); }),
            "PrioritizedIk: comfort gradient has the wrong length");
  const Eigen::MatrixXd m = Eigen::MatrixXd::Zero(2, 3);
  EXPECT_EQ(error_of([&] { ik.set_comfort(g3, Eigen::VectorXd::Ones(3), m); }),
            "PrioritizedIk: comfort gradient has the wrong length");
  Eigen::VectorXd dq(3), dq2(2);
  EXPECT_EQ(error_of([&] { ik.solve(g2, g3, {}, dq); }),
            "PrioritizedIk::solve: bounds and step need 3 values");
  EXPECT_EQ(error_of([&] { ik.solve(g3, g3, {}, dq2); }),
            "PrioritizedIk::solve: bounds and step need 3 values");
}

TEST(ErrorMessages, DynamicsAndGradientShapes) {
  const Skeleton arm = make_arm();
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(2);
  DynamicsWorkspace dws(arm);
  Eigen::VectorXd tau(3);
  EXPECT_EQ(error_of([&] { inverse_dynamics(arm, z, z, z, RootMotion{}, LoadCase{}, dws, tau); }),
            "inverse_dynamics: torque vector must have 2 entries");
  // A workspace of another size is resized, and the torques are those of a sized one.
  DynamicsWorkspace unsized;
  Eigen::VectorXd tau_sized(2), tau_unsized(2);
  const Eigen::Vector2d q(0.7, 0.4);
  inverse_dynamics(arm, q, z, z, RootMotion{}, LoadCase{}, dws, tau_sized);
  inverse_dynamics(arm, q, z, z, RootMotion{}, LoadCase{}, unsized, tau_unsized);
  EXPECT_EQ(tau_unsized, tau_sized);
  EXPECT_GT(tau_sized.cwiseAbs().minCoeff(), 0.1);  // the arm's weight loads both joints
  Eigen::MatrixXd out(4, 2);
  EXPECT_EQ(error_of([&] { half_joint_torque_gradient(z, Eigen::MatrixXd::Zero(3, 2), out); }),
            "half_joint_torque_gradient: shape mismatch");
  Eigen::MatrixXd wrong(4, 3);
  EXPECT_EQ(error_of([&] { half_joint_torque_gradient(z, Eigen::MatrixXd::Zero(2, 2), wrong); }),
            "half_joint_torque_gradient: shape mismatch");
}

TEST(ErrorMessages, FatigueHistoriesAndBanks) {
  // 277,778 steps of an hour: 1.0000008e9 s, past the limit of simulated time; refused up
  // front, before any step.
  const std::size_t n = 277778;
  std::vector<double> torque(n, 10.0);
  const double strength = 100.0, dt = 3600.0;
  std::vector<double> fatigue(n, -1.0);
  FatigueOutputs out;
  out.fatigue = fatigue.data();
  EXPECT_EQ(error_of([&] {
              simulate_half_joint(n, torque.data(), &strength, 0, &dt, 0, FatigueParams{}, 0.0,
                                  out);
            }),
            "half-joint 0: the history would exceed the limit of 1e+09 simulated seconds (now 0 "
            "s, the 277778 steps end at 1e+09 s)");
  EXPECT_EQ(fatigue[0], -1.0);  // no output written
  FloatingAverage average(10.0);
  EXPECT_EQ(error_of([&] { average.mean(20.0); }),
            "window must be <= max_window (10.000000 s), got 20.000000");
  FatigueBank bank(4, FatigueParams{});
  EXPECT_EQ(error_of([&] {
              bank.set_fatigue(std::vector<double>{0.1, 0.2});
            }),
            "fatigue has 2 values but the bank has 4 half-joints");
}

TEST(ErrorMessages, RangeTextWithOnlyAnUpperBound) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const Range at_most{-inf, 5.0, false, true}, below{-inf, 0.25, false, false};
  EXPECT_EQ(at_most.text(), "finite and <= 5");
  EXPECT_EQ(below.text(), "finite and < 0.25");
  EXPECT_EQ(error_of([&] { require_range(7.0, at_most, "x"); }),
            "x must be finite and <= 5, got 7");
  EXPECT_NO_THROW(require_range(-1e300, at_most, "x"));
}
