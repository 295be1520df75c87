// fatigue_step_from_torques (inverse_dynamics.hpp): the fatigue path fed with given muscle
// torques. Checked against the single half-joint model (HalfJointFatigue) driven by the
// torque each half-joint must carry by MODEL.md 2 (d+ = max(tau, 0), d- = max(-tau, 0)) and
// the constant strengths set here; a passive half-joint carries its torque but no load.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/inverse_dynamics.hpp"
#include "halfjoint/strength.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

// One hinge about x (half-joints 0 = +x, 1 = -x) with a child bone to give it a posture.
Skeleton hinge() {
  Skeleton sk;
  sk.add_bone({"upper", -1, Vec3(0, 0, 0), Vec3(0, 0, -0.3), {Vec3(1, 0, 0)}, {}, 2.0, 0.5});
  sk.add_bone({"lower", 0, Vec3(0, 0, -0.3), Vec3(0, 0, -0.6), {}, {}, 1.0, 0.5});
  return sk;
}

StrengthModel constant_strengths(const Skeleton& sk) {
  StrengthModel sm(sk);
  sm.set_constant(0, 100.0);  // N m at the 50th percentile: st0 = 100 exactly
  sm.set_constant(1, 80.0);
  return sm;
}

}  // namespace

TEST(FatigueStepFromTorques, SplitsTheTorqueAndStepsEachHalfJointAsAlone) {
  const Skeleton sk = hinge();
  const StrengthModel sm = constant_strengths(sk);
  const FatigueParams params;
  FatigueBank bank(2, params);
  HalfJointFatigue plus(params, 0.0), minus(params, 0.0);
  Workspace ws;
  Eigen::VectorXd q = Eigen::VectorXd::Constant(1, 0.4), h(2);
  double st0[2];
  double fatigue[2];
  FatigueOutputs out;
  out.fatigue = fatigue;
  // Ten seconds of a flexing 30 N m, then ten of an extending 60 N m.
  for (int step = 0; step < 20; ++step) {
    const double tau = step < 10 ? 30.0 : -60.0;
    fatigue_step_from_torques(sk, sm, bank, q, Eigen::VectorXd::Constant(1, tau), 1.0, ws, h, st0,
                              out);
    EXPECT_EQ(h[0], std::max(tau, 0.0));
    EXPECT_EQ(h[1], std::max(-tau, 0.0));
    EXPECT_EQ(st0[0], 100.0);
    EXPECT_EQ(st0[1], 80.0);
    const double f_plus = plus.step(std::max(tau, 0.0), 100.0, 1.0).fatigue;
    const double f_minus = minus.step(std::max(-tau, 0.0), 80.0, 1.0).fatigue;
    EXPECT_DOUBLE_EQ(fatigue[0], f_plus) << step;
    EXPECT_DOUBLE_EQ(fatigue[1], f_minus) << step;
  }
  // Both were loaded for a while (T = 0.3, 0.75): both fatigued.
  EXPECT_GT(bank.fatigue()[0], 0.0);
  EXPECT_GT(bank.fatigue()[1], 0.0);
}

TEST(FatigueStepFromTorques, APassiveHalfJointReportsItsTorqueButCarriesNoLoad) {
  const Skeleton sk = hinge();
  StrengthModel sm = constant_strengths(sk);
  StrengthAssignment passive;
  passive.action = kPassiveAction;
  sm.assign(0, passive);
  const FatigueParams params;
  FatigueBank bank(2, params);
  HalfJointFatigue unloaded(params, 0.0);
  Workspace ws;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(1), h(2);
  double st0[2];
  for (int step = 0; step < 10; ++step) {
    fatigue_step_from_torques(sk, sm, bank, q, Eigen::VectorXd::Constant(1, 90.0), 1.0, ws, h, st0,
                              {});
    EXPECT_EQ(h[0], 90.0);  // the torque is reported ...
    EXPECT_EQ(h[1], 0.0);
    const double f = unloaded.step(0.0, st0[0], 1.0).fatigue;  // ... the bank is fed 0
    EXPECT_EQ(bank.fatigue()[0], f);
  }
  EXPECT_EQ(bank.fatigue()[0], 0.0);  // 90 N m for 10 s would fatigue an active half-joint
}

TEST(FatigueStepFromTorques, RefusesMismatchedSizesAndBadStepsBeforeAnyWork) {
  const Skeleton sk = hinge();
  const StrengthModel sm = constant_strengths(sk);
  FatigueBank bank(2, FatigueParams{}), small(1, FatigueParams{});
  Workspace ws;
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(1), tau = Eigen::VectorXd::Constant(1, 5.0);
  Eigen::VectorXd h(2), h_short(1);
  double st0[2];
  const std::string sizes =
      "fatigue_step_from_torques: the strength model, fatigue bank and output need 2 half-joints";
  EXPECT_EQ(
      error_of([&] { fatigue_step_from_torques(sk, sm, small, q, tau, 1.0, ws, h, st0, {}); }),
      sizes);
  EXPECT_EQ(
      error_of([&] { fatigue_step_from_torques(sk, sm, bank, q, tau, 1.0, ws, h_short, st0, {}); }),
      sizes);
  for (double dt : {0.0, -1.0, std::nan(""), double(INFINITY)}) {
    EXPECT_EQ(
        error_of([&] { fatigue_step_from_torques(sk, sm, bank, q, tau, dt, ws, h, st0, {}); }),
        "dt must be positive and finite")
        << dt;
  }
  EXPECT_EQ(bank.fatigue()[0], 0.0);
}
