// Size and range caps (limits.hpp): inputs that used to end in std::bad_alloc
// or in NaN torques are refused up front with an Error naming the parameter, its value and
// the limit; values just inside the caps give finite results.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/strength.hpp"
#include "test_support.hpp"

using namespace halfjoint;

namespace {

// Runs f, expects an Error whose message contains every one of `words`.
template <class F>
void expect_error(F&& f, std::initializer_list<const char*> words) {
  try {
    f();
    ADD_FAILURE() << "no Error; expected one mentioning " << *words.begin();
  } catch (const Error& e) {
    for (const char* w : words) {
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " / " << w;
    }
  }
}

BoneSpec bone(const char* name, double mass) {
  BoneSpec b;
  b.name = name;
  b.head = Vec3(0, 0, 0);
  b.tail = Vec3(0, 0, 0.5);
  b.axes = {Vec3::UnitX()};
  b.mass = mass;
  return b;
}

}  // namespace

TEST(InputLimits, HugeFatigueBankNamesN) {
  // Was std::bad_alloc from the parameter vector.
  expect_error([] { FatigueBank bank(1000000000u, FatigueParams{}); },
               {"FatigueBank: n (half-joints) = 1000000000", "limit 1048576"});
  // Under the count cap but over the memory cap: 60000 x 2403 samples.
  expect_error([] { FatigueBank bank(60000, FatigueParams{}); },
               {"FatigueBank", "67108864 samples"});
}

TEST(InputLimits, WindowsAndBinWidthNameTheParameter) {
  FatigueParams p;
  p.w_rest = 1e12;
  expect_error([&] { p.validate(); }, {"w_rest", "86400", "1e+12"});
  p = {};
  p.bin_width = 1e-12;
  expect_error([&] { p.validate(); }, {"bin_width", "1e-06", "1e-12"});
  p = {};
  p.bin_width = 1e-6;  // allowed alone, but 120 s / 1 us is 1.2e8 samples per half-joint
  expect_error([&] { p.validate(); }, {"w_rest / bin_width", "2097152"});
  expect_error([] { FloatingAverage avg(1e12); }, {"max_window"});
  // Just inside the caps works.
  p = {};
  p.w_rest = kMaxWindow;
  p.validate();
  FatigueBank ok(2, p);
  EXPECT_EQ(ok.size(), 2u);
}

TEST(InputLimits, HugeMassIsRefusedAndNamed) {
  // Was NaN torques: 1e308 kg x 9.81 overflows.
  Skeleton sk;
  expect_error([&] { sk.add_bone(bone("upper_arm", 1e308)); },
               {"bone 'upper_arm'", "mass", "1e+308", "1e+06"});
  sk.add_bone(bone("upper_arm", 2.0));
  expect_error([&] { sk.set_mass(0, 1e300, 0.5); }, {"bone 'upper_arm'", "mass"});
  expect_error([&] { sk.set_mass(0, 2.0, 1e300); }, {"com"});
}

TEST(InputLimits, TheLargestAllowedValuesGiveFiniteTorques) {
  // Every cap at once: heaviest bones, farthest points, strongest gravity and force.
  Skeleton sk;
  BoneSpec root = bone("root", kMaxBoneMass);
  root.head = Vec3(-kMaxCoordinate, -kMaxCoordinate, -kMaxCoordinate);
  root.tail = Vec3(kMaxCoordinate, kMaxCoordinate, kMaxCoordinate);
  root.axes = {Vec3(1, 2, 3), Vec3(1e300, 0, 0), Vec3(0, 1e-3, 1e-3)};
  sk.add_bone(root);
  BoneSpec child = root;
  child.name = "child";
  child.parent = 0;
  child.com = kMaxComFraction;
  sk.add_bone(child);
  ASSERT_NEAR(sk.dof(1).axis.norm(), 1.0, 1e-15);  // the huge axis is not a zero axis
  Workspace ws(sk);
  Eigen::VectorXd q = Eigen::VectorXd::Constant(sk.dof_count(), 0.7);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  LoadCase lc;
  lc.gravity = Vec3(kMaxGravity, -kMaxGravity, -kMaxGravity);
  lc.loads.push_back({1, Vec3::Constant(kMaxCoordinate), Vec3::Constant(-kMaxForce)});
  validate(sk, lc);
  Eigen::VectorXd tau(sk.dof_count());
  muscle_torques(sk, ws, lc, tau);
  EXPECT_TRUE(tau.allFinite()) << tau.transpose();
}

TEST(InputLimits, CoordinatesLoadsGravityAndForcesAreCapped) {
  Skeleton sk;
  BoneSpec far = bone("far", 1.0);
  far.tail = Vec3(0, 0, 1e300);
  expect_error([&] { sk.add_bone(far); }, {"bone 'far'", "tail[2]", "1e+300"});
  sk.add_bone(bone("arm", 1.0));
  LoadCase lc;
  lc.gravity = Vec3(0, 0, -1e308);
  expect_error([&] { validate(sk, lc); }, {"gravity", "[2]", "1e+308"});
  lc.gravity = Vec3(0, 0, -9.81);
  lc.loads.push_back({0, Vec3(0, 0, 0.5), Vec3(0, 0, -1e300)});
  expect_error([&] { validate(sk, lc); }, {"load 0 on bone 'arm'", "force", "1e+09"});
  lc.loads[0] = {0, Vec3(1e300, 0, 0), Vec3(0, 0, -10)};
  expect_error([&] { validate(sk, lc); }, {"load 0 on bone 'arm'", "point"});
  lc.loads.clear();
  lc.supports.push_back({0, Vec3(0, -1e30, 0)});
  expect_error([&] { validate(sk, lc); }, {"support 0", "point"});
  Simulation sim(sk);
  Task t;
  t.bone = 0;
  t.axes = {false, false, true};
  t.target_position = Vec3(0, 0, 1e200);
  expect_error([&] { sim.add_task(t); }, {"task 0", "target"});
  t.target_position = Vec3(0, 0, 0.5);
  t.weight = 1e300;
  expect_error([&] { sim.add_task(t); }, {"task 0", "weight"});
}

TEST(InputLimits, TimeStepsAndNormalizedTorquesAreCapped) {
  FatigueBank bank(1, FatigueParams{});
  const double tau = 10.0, st0 = 100.0;
  expect_error([&] { bank.step(&tau, &st0, 1e300); }, {"dt", "3600"});
  const double tiny = 1e-300;
  expect_error([&] { bank.step(&tau, &tiny, 1.0); }, {"normalized torque", "1e+12"});
  Simulation sim(halfjoint::test::make_arm());
  expect_error([&] { sim.step(1.0 / 24, 1e6); }, {"dt_sim"});
  std::vector<double> torque(3, 10.0), dts(3, 3000.0);
  FatigueParams p;
  p.model = FatigueModelKind::ThreeCompartment;
  // 3 x 3000 s is fine (the three-compartment model takes 3e5 substeps each).
  simulate_half_joint(3, torque.data(), &st0, 0, dts.data(), 1, p, 0.0, {});
}

TEST(InputLimits, SimulationDofCountIsCapped) {
  Skeleton sk;
  BoneSpec b = bone("b0", 1.0);
  b.axes = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  for (int i = 0; i < 700; ++i) {  // 2100 dofs > 2048
    b.name = "b" + std::to_string(i);
    b.parent = i - 1;
    sk.add_bone(b);
  }
  expect_error([&] { Simulation sim(sk); }, {"dof count", "2100", "2048"});
}

TEST(InputLimits, FuzzFindingDenormalMaxSubstep) {
  // fuzz_option_parsers, 2026-12-15: max_substep = 5e-324 passed validate(), then
  // ceil(dt / max_substep) = inf was cast to long in advance_three_compartment (UBSan:
  // float-cast-overflow). Now the substep is at least 1e-4 s and one call at most 1e7
  // substeps.
  FatigueParams p;
  p.model = FatigueModelKind::ThreeCompartment;
  p.three_compartment.max_substep = std::numeric_limits<double>::denorm_min();
  expect_error([&] { p.validate(); }, {"max_substep", "[0.0001, 0.02]"});
  ThreeCompartmentParams tc;
  tc.max_substep = std::numeric_limits<double>::denorm_min();  // not validated on purpose
  ThreeCompartmentState s;
  expect_error([&] { advance_three_compartment(s, 0.5, 1.0, tc); }, {"1e7 substeps"});
  tc = {};
  expect_error([&] { advance_three_compartment(s, 0.5, 1e300, tc); }, {"1e7 substeps"});
  advance_three_compartment(s, 0.5, 3600.0, tc);  // the largest bank step still works
  EXPECT_GT(s.MF, 0.0);
}

TEST(InputLimits, FuzzFindingStrengthScalesGiveFiniteStrengths) {
  // fuzz_option_parsers, 2026-12-15: a population or half-joint scale of 1e308 passed
  // (finite, > 0) and gave st0 = inf; a denormal one st0 = 0. Multipliers are now in
  // [1e-3, 1e3], body mass in [1, 1000] kg, height in [0.1, 10] m, constants in
  // [1e-6, 1e7] N m.
  const Skeleton sk = halfjoint::test::make_arm();
  StrengthModel sm(sk);
  Population p;
  p.scale = 1e308;
  expect_error([&] { sm.set_population(p); }, {"population: scale", "1e+308"});
  p.scale = 4.9e-324;
  expect_error([&] { sm.set_population(p); }, {"population: scale"});
  p = {};
  p.body_mass = 1e308;
  expect_error([&] { sm.set_population(p); }, {"body_mass"});
  p = {};
  p.height = 1e300;
  expect_error([&] { sm.set_population(p); }, {"height"});
  StrengthAssignment a;
  a.scale = 1e308;
  expect_error([&] { sm.assign(0, a); }, {"scale"});
  expect_error([&] { sm.set_constant(1, 1e300); }, {"constant strength"});
  // The extremes that are allowed give finite, positive strengths.
  p = {};
  p.scale = kMaxStrengthScale;
  p.body_mass = kMaxBodyMass;
  p.height = kMaxBodyHeight;
  p.percentile = 99.999;
  sm.set_population(p);
  a = {};
  a.scale = kMaxStrengthScale;
  sm.assign(0, a);
  sm.set_constant(1, kMaxConstantStrength);
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::Vector2d(0.3, 1.1), ws);
  double st0[4], st[4];
  const double fatigue[4] = {0.0, 1.0, 0.5, 1.0};
  sm.evaluate(sk, ws, fatigue, st0, st, nullptr);
  for (int h = 0; h < 4; ++h) {
    EXPECT_TRUE(std::isfinite(st0[h]) && st0[h] > 0.0) << h << " " << st0[h];
    EXPECT_TRUE(std::isfinite(st[h]) && st[h] > 0.0) << h << " " << st[h];
  }
}
