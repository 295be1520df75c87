// Passive half-joints (strength.hpp kPassiveAction): a dof that no muscle group drives
// carries its static torque but never fatigues, gets no guard row and no comfort weight,
// and takes nothing away from the other half-joints' torques.
#include <gtest/gtest.h>

#include "halfjoint/errors.hpp"
#include "halfjoint/simulation.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// The paper's arm held forward (shoulder 90 deg, elbow straight) with 4 kg in the hand;
// the elbow's dof made passive.
Simulation held_arm(bool elbow_passive, bool guards = false) {
  const Skeleton arm = make_arm();
  StrengthModel strength(arm);
  if (elbow_passive) {
    StrengthAssignment a;
    a.action = kPassiveAction;
    strength.assign(2, a);  // forearm dof, d+
    strength.assign(3, a);  // forearm dof, d-
  }
  SimulationOptions opt;
  opt.guards = guards;
  opt.comfort = false;
  Simulation sim(arm, strength, opt);
  LoadCase loads;
  loads.loads.push_back({2, Vec3(0, 0, -0.59), Vec3(0, 0, -4.0 * 9.81)});
  sim.set_loads(loads);
  sim.set_angles(Eigen::Vector2d(90 * kDeg, 0.0));
  return sim;
}

}  // namespace

TEST(Passive, CarriesTorqueButNeverFatigues) {
  Simulation active = held_arm(false);
  Simulation passive = held_arm(true);
  for (int k = 0; k < 200; ++k) {
    active.step(1.0, 1.0);
    passive.step(1.0, 1.0);
  }
  const SimulationFrame& a = active.last_frame();
  const SimulationFrame& p = passive.last_frame();
  // The statics do not change: the elbow still holds the forearm and the load.
  EXPECT_EQ(a.torque, p.torque);
  EXPECT_GT(p.torque[2] + p.torque[3], 1.0);
  // 200 s of holding: the muscle-driven elbow fatigues, the passive one does not.
  EXPECT_GT(a.fatigue[2] + a.fatigue[3], 0.01);
  EXPECT_EQ(p.fatigue[2], 0.0);
  EXPECT_EQ(p.fatigue[3], 0.0);
  EXPECT_EQ(p.normalized_torque[2] + p.normalized_torque[3], 0.0);
  // The shoulder is unaffected, bit for bit.
  EXPECT_EQ(a.fatigue[0], p.fatigue[0]);
  EXPECT_EQ(a.fatigue[1], p.fatigue[1]);
  EXPECT_TRUE(p.passive[2] && p.passive[3]);
  EXPECT_FALSE(p.passive[0] || p.passive[1]);
}

TEST(Passive, TakesNoConstantStrength) {
  StrengthModel strength(make_arm());
  StrengthAssignment a;
  a.action = kPassiveAction;
  a.constant = 10.0;
  EXPECT_THROW(strength.assign(0, a), Error);
  a.constant.reset();
  strength.assign(0, a);
  EXPECT_TRUE(strength.passive(0));
  EXPECT_EQ(strength.action(0), "passive");
  strength.reset(0);
  EXPECT_FALSE(strength.passive(0));
}
