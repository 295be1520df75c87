// Strength table, population scaling, geometric posture features and percent capable
// (MODEL.md section 3; shared/data/strength.md check values; docs/STRENGTH.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/fast_math.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/skeleton.hpp"
#include "halfjoint/strength.hpp"
#include "halfjoint/strength_decrement.hpp"
#include "halfjoint/strength_table.hpp"
#include "halfjoint/workspace.hpp"

using namespace halfjoint;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Torso (no dof), upper arm hanging from the shoulder with a flexion dof about X, forearm
// with an elbow dof about X. Rotating about +X moves a hanging bone towards +Y (forward).
// Half-joints: 0/1 shoulder +/-, 2/3 elbow +/-.
Skeleton arm(const Vec3& elbow_axis = Vec3::UnitX()) {
  Skeleton sk;
  sk.add_bone({"torso", -1, Vec3(0, 0, 1.0), Vec3(0, 0, 1.4), {}, {}, 30.0, 0.5});
  sk.add_bone({"upper_arm", 0, Vec3(0, 0.0, 1.4), Vec3(0, 0, 1.12), {Vec3::UnitX()}, {}, 2.0, 0.5});
  sk.add_bone({"forearm", 1, Vec3(0, 0, 1.12), Vec3(0, 0, 0.85), {elbow_axis}, {}, 1.5, 0.5});
  return sk;
}

// Pelvis pointing up, thigh and shank hanging, foot forward (+Y). Dofs about X:
// 0 hip (flexion > 0 moves the thigh forward), 1 knee, 2 ankle.
Skeleton leg() {
  Skeleton sk;
  sk.add_bone({"pelvis", -1, Vec3(0, 0, 1.0), Vec3(0, 0, 1.2), {}, {}, 10.0, 0.5});
  sk.add_bone({"thigh", 0, Vec3(0, 0, 0.95), Vec3(0, 0, 0.5), {Vec3::UnitX()}, {}, 8.0, 0.4});
  sk.add_bone({"shank", 1, Vec3(0, 0, 0.5), Vec3(0, 0, 0.07), {Vec3::UnitX()}, {}, 3.0, 0.4});
  sk.add_bone({"foot", 2, Vec3(0, 0, 0.07), Vec3(0, 0.2, 0.07), {Vec3::UnitX()}, {}, 1.0, 0.4});
  return sk;
}

struct Eval {
  Eigen::VectorXd st0, st;
};

Eval evaluate(const Skeleton& sk, const StrengthModel& sm, const Eigen::VectorXd& q,
              const Eigen::VectorXd& fatigue = Eigen::VectorXd()) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  Eval e{Eigen::VectorXd(sm.half_joint_count()), Eigen::VectorXd(sm.half_joint_count())};
  evaluate_strengths(sk, ws, sm, fatigue, e.st0, e.st);
  return e;
}

StrengthModel arm_model(const Skeleton& sk) {
  StrengthModel sm(sk);
  StrengthAssignment a;
  a.action = "shoulder_flexion";  // auto bones: (upper_arm, its only child forearm)
  sm.assign(0, a);
  a.action = "shoulder_extension";
  sm.assign(1, a);
  a.action = "elbow_flexion";  // auto bones: (parent upper_arm, forearm)
  sm.assign(2, a);
  a.action = "elbow_extension";
  sm.assign(3, a);
  return sm;
}

Eigen::VectorXd q2(double a, double b) { return (Eigen::VectorXd(2) << a, b).finished(); }

}  // namespace

TEST(StrengthTable, BuiltinHasEveryRequiredActionForBothSexes) {
  const StrengthTable& t = StrengthTable::builtin();
  const char* required[] = {"shoulder_flexion",
                            "shoulder_extension",
                            "shoulder_abduction",
                            "shoulder_adduction",
                            "elbow_flexion",
                            "elbow_extension",
                            "wrist_flexion",
                            "wrist_extension",
                            "neck_flexion",
                            "neck_extension",
                            "trunk_flexion",
                            "trunk_extension",
                            "hip_flexion",
                            "hip_extension",
                            "knee_flexion",
                            "knee_extension",
                            "ankle_dorsiflexion",
                            "ankle_plantarflexion",
                            "generic",
                            "trunk_lateral_bending",
                            "trunk_rotation"};
  for (const char* action : required) {
    for (Sex s : {Sex::Male, Sex::Female}) {
      const int r = t.find(action, s);
      ASSERT_GE(r, 0) << action << " " << to_string(s);
      EXPECT_FALSE(t.rows()[r].source.empty()) << action;
    }
  }
  // Sourced rows are not assumed; the fallback is.
  EXPECT_FALSE(t.rows()[t.find("elbow_flexion", Sex::Male)].assumed);
  EXPECT_FALSE(t.rows()[t.find("knee_extension", Sex::Female)].assumed);
  EXPECT_TRUE(t.rows()[t.find("generic", Sex::Female)].assumed);
  EXPECT_TRUE(t.rows()[t.find("trunk_rotation", Sex::Male)].assumed);
}

TEST(StrengthTable, ParseErrorsNameOriginLineAndColumn) {
  const std::string header = "action,sex,model,base,p1,p2,p3,p4,source,assumed\n";
  const std::string generic =
      "generic,male,constant,,50,,,,x,1\ngeneric,female,constant,,30,,,,x,1\n";
  auto msg = [](const std::string& text) {
    try {
      StrengthTable::parse(text, "my.csv");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg(header + generic + "a,male,constant,,abc,,,,x,0\n")
                .find("strength table 'my.csv', line 4, column 5 (p1)"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "a,robot,constant,,1,,,,x,0\n").find("line 4, column 2 (sex)"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "a,male,spline,,1,,,,x,0\n").find("unknown model 'spline'"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "a,male,constant,,0,,,,x,0\n").find("must be > 0"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "a,male,constant,,1,,,,x,2\n").find("column 10 (assumed)"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "generic,male,constant,,1,,,,x,0\n").find("duplicate row"),
            std::string::npos);
  EXPECT_NE(msg(header + "generic,male,constant,,50,,,,x,1\n").find("no 'generic' row"),
            std::string::npos);
  EXPECT_NE(
      msg(header + generic + "a,male,ratio,b,1,,,,x,0\nb,male,ratio,a,1,,,,x,0\n").find("cycle"),
      std::string::npos);
  EXPECT_NE(msg(header + generic + "a,male,ratio,nothing,1,,,,x,0\n").find("has no row"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "a,male,cosine,,10,60,0.8,1.5,x,0\n").find("floor"),
            std::string::npos);
  EXPECT_NE(msg(header + generic + "a,male,constant,,1,,,,\"open,0\n").find("unterminated"),
            std::string::npos);
  EXPECT_NE(msg("action,sex,model\n").find("missing column 'p1'"), std::string::npos);
  EXPECT_THROW(StrengthTable::from_file("/nonexistent/strength.csv"), Error);
  try {
    StrengthTable::from_file("/nonexistent/strength.csv");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/strength.csv"), std::string::npos);
  }
  // Quoted fields with commas and doubled quotes; extra columns are kept.
  const StrengthTable t = StrengthTable::parse(
      "# comment\naction,sex,model,p1,p2,p3,p4,source,assumed,note\n"
      "generic,male,constant,10,,,,\"A, \"\"B\"\"\",1,n1\n"
      "generic,female,constant,8,,,,s,1,n2\n",
      "text");
  ASSERT_EQ(t.rows().size(), 2u);
  EXPECT_EQ(t.rows()[0].source, "A, \"B\"");
  ASSERT_EQ(t.rows()[0].extra.size(), 1u);
  EXPECT_EQ(t.rows()[0].extra[0].first, "note");
  EXPECT_EQ(t.rows()[1].extra[0].second, "n2");
}

TEST(StrengthPopulation, PercentileScaleAndNormalQuantile) {
  EXPECT_NEAR(percentile_scale(5.0), 0.5444, 5e-4);
  EXPECT_DOUBLE_EQ(percentile_scale(50.0), 1.0);
  EXPECT_NEAR(percentile_scale(95.0), 1.4556, 5e-4);
  EXPECT_DOUBLE_EQ(percentile_scale(1e-6), kMinPercentileScale);  // floored
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(normal_quantile(0.01), -2.326347874040841, 1e-13);
  EXPECT_NEAR(normal_quantile(1e-10), -6.361340902404056, 1e-10);
  for (double p : {1e-12, 1e-5, 0.02, 0.3, 0.5, 0.77, 0.99, 1 - 1e-9}) {
    EXPECT_NEAR(normal_cdf(normal_quantile(p)) / p, 1.0, 1e-12) << p;
  }
  EXPECT_THROW(percentile_scale(0.0), Error);
  EXPECT_THROW(percentile_scale(100.0), Error);
  EXPECT_THROW(percentile_scale(std::nan("")), Error);
}

TEST(StrengthDecrement, ClarkeThresholdAndFloor) {
  EXPECT_DOUBLE_EQ(strength_decrement(0.0), 1.0);
  EXPECT_DOUBLE_EQ(strength_decrement(0.4), 1.0);
  EXPECT_NEAR(strength_decrement(0.7), 0.85, 1e-15);
  EXPECT_DOUBLE_EQ(strength_decrement(1.0), 0.7);
}

// Chaffin's check values (shared/data/strength.md) through real geometry: the shoulder dof
// sets aS (upper arm from the downward vertical), the elbow dof sets aE = 180 - flexion.
TEST(StrengthChaffin, CheckValuesThroughSkeletonGeometry) {
  const Skeleton sk = arm();
  StrengthModel sm = arm_model(sk);
  struct Case {
    double ae, as, male, female;
  };
  const Case cases[] = {{180, 0, 91.6, 48.1},   {180, 45, 87.8, 46.1}, {180, 90, 84.0, 44.1},
                        {180, 135, 80.2, 42.1}, {90, 0, 78.1, 41.1},   {90, 90, 70.5, 37.1}};
  for (Sex sex : {Sex::Male, Sex::Female}) {
    Population p;
    p.sex = sex;
    sm.set_population(p);
    for (const Case& c : cases) {
      const Eval e = evaluate(sk, sm, q2(c.as * kDeg, (180.0 - c.ae) * kDeg));
      const double expected = sex == Sex::Male ? c.male : c.female;
      EXPECT_NEAR(e.st0[0], expected, 0.1) << to_string(sex) << " aE " << c.ae << " aS " << c.as;
      // Shoulder extension: 1.40 x flexion at the same posture (ratio row).
      EXPECT_NEAR(e.st0[1], 1.40 * e.st0[0], 1e-9);
    }
  }
  // Exact formula at the brief's check point.
  sm.set_population(Population{});
  const Eval e = evaluate(sk, sm, q2(90 * kDeg, 0.0));
  EXPECT_NEAR(e.st0[0], (227.338 + 0.525 * 180 - 0.296 * 90) * 0.2845, 1e-9);
  // Flexing the shoulder backwards (negative angle) is the same angle to the vertical.
  EXPECT_NEAR(evaluate(sk, sm, q2(-45 * kDeg, 0.0)).st0[0], 87.8, 0.1);
}

TEST(StrengthTsunoda, ElbowFlexionPeaksAndShape) {
  const Skeleton sk = arm();
  StrengthModel sm = arm_model(sk);
  EXPECT_NEAR(evaluate(sk, sm, q2(0.0, 60 * kDeg)).st0[2], 69.5, 1e-9);
  // Men are 20 % weaker at 75 deg included angle (105 deg of flexion).
  EXPECT_NEAR(evaluate(sk, sm, q2(0.3, 105 * kDeg)).st0[2] / 69.5, 0.8, 0.8 * 0.03);
  // Elbow extension: 0.69 x the flexion peak, peak at 90 deg of flexion.
  EXPECT_NEAR(evaluate(sk, sm, q2(0.0, 90 * kDeg)).st0[3], 0.69 * 69.5, 1e-9);
  EXPECT_LT(evaluate(sk, sm, q2(0.0, 40 * kDeg)).st0[3], 0.69 * 69.5);
  // The floor: fully extended elbow far from the peak never goes below 0.25 x peak.
  EXPECT_GE(evaluate(sk, sm, q2(0.0, 179 * kDeg)).st0[2], 0.25 * 69.5 - 1e-9);
  Population f;
  f.sex = Sex::Female;
  sm.set_population(f);
  EXPECT_NEAR(evaluate(sk, sm, q2(0.0, 90 * kDeg)).st0[2], 35.4, 1e-9);
  EXPECT_LT(evaluate(sk, sm, q2(0.0, 60 * kDeg)).st0[2], 35.4);
}

// Any rig convention: an elbow axis pointing the other way with negated angles, measured as
// the unsigned angle between the bones, gives the same strengths.
TEST(StrengthGeometry, IndependentOfRigAxisConvention) {
  const Skeleton a = arm(Vec3::UnitX());
  const Skeleton b = arm(-Vec3::UnitX());
  StrengthModel sa = arm_model(a), sb = arm_model(b);
  const Eval ea = evaluate(a, sa, q2(0.4, 70 * kDeg));
  const Eval eb = evaluate(b, sb, q2(0.4, -70 * kDeg));
  for (int h = 0; h < 4; ++h) EXPECT_NEAR(ea.st0[h], eb.st0[h], 1e-9) << h;
}

TEST(StrengthAnderson, LowerLimbPeaksForReferenceSubject) {
  const Skeleton sk = leg();
  StrengthModel sm(sk);
  // Hip: signed angle from the pelvis (pointing up) to the thigh about the hip axis is
  // q - 180 deg: offset 180 makes it the flexion angle (wrapped to (-180, 180]).
  StrengthAssignment hip;
  hip.action = "hip_extension";
  hip.dof = 0;
  hip.offset_deg = 180.0;
  sm.assign(1, hip);
  hip.action = "hip_flexion";
  sm.assign(0, hip);
  StrengthAssignment knee;  // unsigned angle thigh -> shank = knee flexion
  knee.action = "knee_extension";
  sm.assign(3, knee);
  knee.action = "knee_flexion";
  sm.assign(2, knee);
  // Ankle: shank (down) to foot (forward) is 90 deg at neutral, 90 + dorsiflexion.
  StrengthAssignment ankle;
  ankle.action = "ankle_dorsiflexion";
  ankle.offset_deg = -90.0;
  sm.assign(4, ankle);
  ankle.action = "ankle_plantarflexion";
  sm.assign(5, ankle);
  EXPECT_FALSE(sm.assumed(1));
  EXPECT_EQ(sm.assignment(1).proximal, 0);  // auto proximal: the thigh's parent
  EXPECT_EQ(sm.assignment(1).distal, 1);

  auto q = [](double hip_deg, double knee_deg, double ankle_deg) {
    return (Eigen::VectorXd(3) << hip_deg * kDeg, -knee_deg * kDeg, ankle_deg * kDeg).finished();
  };
  // Peaks at c3 (Anderson et al. 2007 Table 3): 207 and 210 N m for 75 kg, 1.75 m men.
  EXPECT_NEAR(evaluate(sk, sm, q(53.3997, 0, 0)).st0[1], 207.0, 1.0);
  EXPECT_NEAR(evaluate(sk, sm, q(0, 64.9161, 0)).st0[3], 210.0, 1.0);
  EXPECT_NEAR(evaluate(sk, sm, q(-12.2613, 29.9084, 0)).st0[0], 146.0, 1.0);
  EXPECT_NEAR(evaluate(sk, sm, q(-12.2613, 29.9084, 0)).st0[2], 112.0, 1.0);
  // Positive angles about X turn the toes up here (dorsiflexion).
  EXPECT_NEAR(evaluate(sk, sm, q(0, 0, 23.3767)).st0[5], 122.0, 1.0);
  EXPECT_NEAR(evaluate(sk, sm, q(0, 0, -10.7143)).st0[4], 43.0, 1.0);
  // Away from the peak, the curve follows cos(c2 (theta - c3)).
  const double expected = 0.161 * 75 * 9.81 * 1.75 * std::cos(0.958 * (0.0 - 53.3997) * kDeg);
  EXPECT_NEAR(evaluate(sk, sm, q(0, 0, 0)).st0[1], expected, 1e-6);
  // Far past the zero of the fit the floor (0.1 x peak) holds: never <= 0.
  EXPECT_NEAR(evaluate(sk, sm, q(150, 0, 0)).st0[0] / (0.113 * 75 * 9.81 * 1.75), 0.1, 1e-12);

  // Body mass and height scale the Anderson rows (T = c1 m g h ...).
  Population p;
  p.body_mass = 90.0;
  p.height = 1.90;
  sm.set_population(p);
  EXPECT_NEAR(evaluate(sk, sm, q(53.3997, 0, 0)).st0[1], 0.161 * 90 * 9.81 * 1.90, 1e-3);
  Population f;
  f.sex = Sex::Female;
  sm.set_population(f);
  EXPECT_NEAR(evaluate(sk, sm, q(71.1614, 0, 0)).st0[1], 182.0, 1.0);
  EXPECT_NEAR(evaluate(sk, sm, q(0, 72.9948, 0)).st0[3], 160.0, 1.0);
}

TEST(StrengthModelTest, PopulationScalingFatigueAndPercentCapable) {
  const Skeleton sk = arm();
  StrengthModel sm = arm_model(sk);
  sm.set_constant(0, 40.0);
  const Eigen::VectorXd q = q2(0.0, 60 * kDeg);
  const Eval base = evaluate(sk, sm, q);
  EXPECT_DOUBLE_EQ(base.st0[0], 40.0);
  EXPECT_EQ(sm.action(0), "constant");
  EXPECT_FALSE(sm.assumed(0));

  Population p;
  p.percentile = 5.0;
  p.scale = 1.1;
  sm.set_population(p);
  const Eval weak = evaluate(sk, sm, q);
  for (int h = 0; h < 4; ++h) {
    EXPECT_NEAR(weak.st0[h], base.st0[h] * percentile_scale(5.0) * 1.1, 1e-9) << h;
  }
  StrengthAssignment a = sm.assignment(2);
  a.scale = 0.5;
  sm.assign(2, a);
  EXPECT_NEAR(evaluate(sk, sm, q).st0[2], 69.5 * percentile_scale(5.0) * 1.1 * 0.5, 1e-9);

  // Fatigue decrement st = st0 S(f).
  const Eigen::VectorXd f = (Eigen::VectorXd(4) << 0.0, 0.4, 0.7, 1.0).finished();
  const Eval tired = evaluate(sk, sm, q, f);
  for (int h = 0; h < 4; ++h) {
    EXPECT_NEAR(tired.st[h], tired.st0[h] * strength_decrement(f[h]), 1e-12);
  }
  EXPECT_NEAR(tired.st[3], 0.7 * tired.st0[3], 1e-12);

  // Percent capable: 50 % when the torque equals the 50th-percentile strength (at this
  // posture and fatigue), whatever percentile the subject is.
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  Eigen::VectorXd mean(4);
  sm.evaluate(sk, ws, f.data(), nullptr, nullptr, mean.data());
  Eigen::VectorXd pc(4);
  percent_capable(sk, ws, sm, mean, f, pc);
  for (int h = 0; h < 4; ++h) EXPECT_NEAR(pc[h], 50.0, 1e-9) << h;
  EXPECT_NEAR(mean[3], tired.st0[3] / percentile_scale(5.0) * 0.7, 1e-9);
  // One standard deviation below the mean torque: Phi(1) = 84.13 %.
  percent_capable(sk, ws, sm, mean * (1.0 - kStrengthCv), f, pc);
  EXPECT_NEAR(pc[1], 84.134474606854, 1e-6);
  EXPECT_NEAR(percent_capable(0.0, 10.0), 100.0 * normal_cdf(1.0 / kStrengthCv), 1e-12);

  sm.reset(0);
  EXPECT_EQ(sm.action(0), "generic");
  EXPECT_TRUE(sm.assumed(0));
}

TEST(StrengthModelTest, RejectsBadInputsNamingTheCulprit) {
  const Skeleton sk = arm();
  StrengthModel sm(sk);
  auto msg = [&](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  StrengthAssignment a;
  a.action = "elbow_twirl";
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("half-joint 2 (bone 'forearm', axis 0, +)"),
            std::string::npos);
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("unknown action 'elbow_twirl'"), std::string::npos);
  a.action = "elbow_flexion";
  a.distal = 7;
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("distal bone index 7 out of range"),
            std::string::npos);
  a.distal = kAutoBone;
  a.proximal = -5;
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("proximal bone index -5"), std::string::npos);
  a.proximal = kAutoBone;
  a.dof = 9;
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("dof index 9"), std::string::npos);
  a.dof = -1;
  a.sign = 2.0;
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("sign"), std::string::npos);
  a.sign = 1.0;
  a.scale = -1.0;
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("scale must be finite and > 0"), std::string::npos);
  a.scale = std::nan("");
  EXPECT_THROW(sm.assign(2, a), Error);
  a.scale = 1.0;
  EXPECT_NE(msg([&] { sm.set_constant(3, 0.0); }).find("constant strength must be finite and > 0"),
            std::string::npos);
  EXPECT_THROW(sm.set_constant(3, -2.0), Error);
  EXPECT_NE(msg([&] { sm.assign(4, a); }).find("half-joint index 4 out of range"),
            std::string::npos);
  // Chaffin needs the forearm: the forearm has no child.
  a.action = "shoulder_flexion";
  EXPECT_NE(msg([&] { sm.assign(2, a); }).find("has 0 children"), std::string::npos);
  a.proximal = kGravity;
  a.distal = 1;
  EXPECT_THROW(sm.assign(0, a), Error);
  // Root bone with no parent: auto proximal impossible is reported with the bone.
  Skeleton root_only;
  root_only.add_bone({"solo", -1, Vec3::Zero(), Vec3(0, 0, 1), {Vec3::UnitX()}, {}, 1.0, 0.5});
  StrengthModel sr(root_only);
  StrengthAssignment e;
  e.action = "elbow_flexion";
  EXPECT_NE(msg([&] { sr.assign(0, e); }).find("bone 'solo' has no parent"), std::string::npos);
  e.proximal = kGravity;  // gravity as the reference works
  sr.assign(0, e);

  EXPECT_THROW(parse_sex("robot", "sex"), Error);
  Population p;
  p.percentile = 0.0;
  EXPECT_NE(msg([&] { sm.set_population(p); }).find("percentile"), std::string::npos);
  p.percentile = 100.0;
  EXPECT_THROW(sm.set_population(p), Error);
  p.percentile = 50.0;
  p.scale = -1.0;
  EXPECT_NE(msg([&] { sm.set_population(p); }).find("scale"), std::string::npos);
  p.scale = std::numeric_limits<double>::infinity();
  EXPECT_THROW(sm.set_population(p), Error);
  p.scale = 1.0;
  p.body_mass = 0.0;
  EXPECT_NE(msg([&] { sm.set_population(p); }).find("body_mass"), std::string::npos);
  p.body_mass = 70.0;
  p.height = std::nan("");
  EXPECT_NE(msg([&] { sm.set_population(p); }).find("height"), std::string::npos);
  EXPECT_EQ(sm.population().percentile, 50.0);  // unchanged after failures

  // An action missing for the new sex: set_population fails and changes nothing.
  const StrengthTable t = StrengthTable::parse(
      "action,sex,model,p1,p2,p3,p4,source,assumed\ngeneric,male,constant,10,,,,s,1\n"
      "generic,female,constant,8,,,,s,1\nonly_men,male,constant,5,,,,s,0\n",
      "t.csv");
  StrengthModel st(sk, t);
  StrengthAssignment o;
  o.action = "only_men";
  st.set_constant(1, 3.0);
  st.assign(0, o);
  Population fem;
  fem.sex = Sex::Female;
  EXPECT_NE(msg([&] { st.set_population(fem); }).find("no row for sex 'female'"),
            std::string::npos);
  EXPECT_EQ(st.population().sex, Sex::Male);

  // Skeleton mismatch is detected; sync() adopts new bones as generic.
  Skeleton grown = arm();
  grown.add_bone({"hand", 2, Vec3(0, 0, 0.85), Vec3(0, 0, 0.75), {Vec3::UnitX()}, {}, 0.5, 0.5});
  Workspace ws(grown);
  forward_kinematics(grown, Eigen::VectorXd::Zero(3), ws);
  Eigen::VectorXd st0(6), stv(6);
  EXPECT_THROW(evaluate_strengths(grown, ws, sm, Eigen::VectorXd(), st0, stv), Error);
  sm.sync(grown);
  evaluate_strengths(grown, ws, sm, Eigen::VectorXd(), st0, stv);
  EXPECT_DOUBLE_EQ(st0[5], 50.0);  // generic male
  EXPECT_THROW(evaluate_strengths(grown, ws, sm, Eigen::VectorXd::Zero(2), st0, stv), Error);
}

TEST(StrengthFastMath, MatchesLibm) {
  double worst_atan = 0.0, worst_cos = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double a = -3.2 + 6.4 * i / 19999.0;
    for (double r : {1e-6, 0.3, 1.0, 250.0}) {
      const double y = r * std::sin(a), x = r * std::cos(a);
      worst_atan = std::max(worst_atan, std::abs(detail::fast_atan2(y, x) - std::atan2(y, x)));
    }
    const double c = 0.5 * 3.14159265358979323846 * i / 19999.0;
    worst_cos = std::max(worst_cos, std::abs(detail::cos_quadrant(c) - std::cos(c)));
  }
  EXPECT_LT(worst_atan, 2e-11);
  EXPECT_LT(worst_cos, 1e-12);
  EXPECT_EQ(detail::fast_atan2(0.0, 0.0), 0.0);
  EXPECT_EQ(detail::fast_atan2(0.0, 2.0), 0.0);
  EXPECT_NEAR(detail::fast_atan2(0.0, -2.0), 3.14159265358979323846, 1e-15);
}

// A user CSV file round trip through from_file, errors naming the file.
TEST(StrengthTable, UserFile) {
  const std::string path = testing::TempDir() + "halfjoint_strength_user.csv";
  {
    std::ofstream out(path);
    out << "action,sex,model,p1,p2,p3,p4,source,assumed\n"
           "generic,male,constant,10,,,,s,1\ngeneric,female,constant,8,,,,s,1\n"
           "grip,male,constant,x,,,,s,0\n";
  }
  try {
    StrengthTable::from_file(path);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'" + path + "', line 4, column 4 (p1)"),
              std::string::npos)
        << e.what();
  }
  std::remove(path.c_str());
}
