// Three-compartment controller model (Xia & Frey-Law 2008) with the 3CC-r recovery factor
// (Looft et al. 2018): MODEL.md section 7, shared/data/endurance.md.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/three_compartment.hpp"

namespace halfjoint {
namespace {

// Sustained hold at TL from rest until task failure; returns the time (s).
double simulated_endurance(double TL, const ThreeCompartmentParams& p, double dt) {
  ThreeCompartmentState s;
  double t = 0.0;
  while (!three_compartment_task_failure(s, TL) && t < 1e5) {
    advance_three_compartment(s, TL, dt, p);
    t += dt;
  }
  return t;
}

TEST(ThreeCompartment, TablesMatchEnduranceData) {
  const ThreeCompartmentParams elbow = three_compartment_params("elbow");
  EXPECT_DOUBLE_EQ(elbow.F, 0.00912);
  EXPECT_DOUBLE_EQ(elbow.R, 0.00094);
  EXPECT_DOUBLE_EQ(elbow.r, 15.0);
  EXPECT_DOUBLE_EQ(elbow.LD, 10.0);
  EXPECT_DOUBLE_EQ(elbow.LR, 10.0);
  const ThreeCompartmentParams flexor = three_compartment_params("rakshit_elbow_flexor_male");
  EXPECT_DOUBLE_EQ(flexor.F, 0.01302);
  EXPECT_DOUBLE_EQ(flexor.R, 0.00188);
  EXPECT_DOUBLE_EQ(flexor.r, 8.99);
  EXPECT_DOUBLE_EQ(three_compartment_params("hand").F, three_compartment_params("grip").F);
  EXPECT_DOUBLE_EQ(three_compartment_params("rakshit_knee").r, 14.85);
  EXPECT_GE(three_compartment_param_names().size(), 12u);
}

TEST(ThreeCompartment, SustainedHoldMatchesClosedForm) {
  for (const char* joint : {"general", "elbow", "shoulder", "knee", "ankle", "rakshit_hand"}) {
    const ThreeCompartmentParams p = three_compartment_params(joint);
    for (double TL : {0.2, 0.3, 0.5, 0.8}) {
      const double closed = three_compartment_endurance_time(TL, p);
      if (!std::isfinite(closed)) continue;  // the hold never fails at this load
      const double x = p.R * (1.0 - TL) / (p.F * TL);
      EXPECT_NEAR(closed, -std::log(1.0 - x) / p.R, 1e-9 * closed);
      const double simulated = simulated_endurance(TL, p, 0.05);
      EXPECT_NEAR(simulated, closed, 0.02 * closed) << joint << " TL=" << TL;
    }
  }
}

TEST(ThreeCompartment, LowLoadNeverFails) {
  const ThreeCompartmentParams p = three_compartment_params("general");
  // R(1-TL)/(F TL) >= 1 below TL = R / (F + R) ~ 8.6 %: the recovery keeps up.
  EXPECT_TRUE(std::isinf(three_compartment_endurance_time(0.05, p)));
  EXPECT_GE(simulated_endurance(0.05, p, 1.0), 1e5);
}

TEST(ThreeCompartment, StepSizeDoesNotMatter) {
  // Explicit substeps of <= 0.01 s: one 1-hour call, frames of 1/24 s and of 1/240 s agree.
  const ThreeCompartmentParams p = three_compartment_params("shoulder");
  ThreeCompartmentState big, film, fine;
  advance_three_compartment(big, 0.1, 3600.0, p);
  for (int i = 0; i < 3600 * 24; ++i) advance_three_compartment(film, 0.1, 1.0 / 24.0, p);
  for (int i = 0; i < 3600 * 240; ++i) advance_three_compartment(fine, 0.1, 1.0 / 240.0, p);
  EXPECT_NEAR(big.MF, fine.MF, 1e-3);
  EXPECT_NEAR(film.MF, fine.MF, 1e-3);
  EXPECT_NEAR(big.MA + big.MF + big.MR, 1.0, 1e-12);
  EXPECT_GE(big.MR, 0.0);
}

// Rate of the MF decay during rest (TL = 0), fitted over 200 s after a fatiguing hold.
double rest_decay_rate(const ThreeCompartmentParams& p) {
  ThreeCompartmentState s;
  advance_three_compartment(s, 0.5, 60.0, p);
  advance_three_compartment(s, 0.0, 5.0, p);  // let MA relax (LR = 10/s)
  const double mf0 = s.MF;
  advance_three_compartment(s, 0.0, 200.0, p);
  return -std::log(s.MF / mf0) / 200.0;
}

TEST(ThreeCompartment, RestRecoveryIsRTimesFaster) {
  ThreeCompartmentParams p = three_compartment_params("general");
  const double with_r = rest_decay_rate(p);
  EXPECT_NEAR(with_r, p.r * p.R, 0.02 * p.r * p.R);
  ThreeCompartmentParams plain = p;
  plain.r = 1.0;  // the original 3CC model
  const double without_r = rest_decay_rate(plain);
  EXPECT_NEAR(without_r, p.R, 0.02 * p.R);
  EXPECT_NEAR(with_r / without_r, p.r, 0.02 * p.r);
}

TEST(ThreeCompartment, FatigueLevelReachesOneAtTaskFailure) {
  ThreeCompartmentState s;
  s.MA = 0.3;
  s.MF = 0.69;
  s.MR = 0.01;
  // TL = 0.3: MA + MR = 0.31 >= TL, f = 0.69 / 0.7.
  EXPECT_NEAR(three_compartment_fatigue_level(s, 0.3), 0.69 / 0.7, 1e-12);
  EXPECT_FALSE(three_compartment_task_failure(s, 0.3));
  s.MF = 0.705;
  s.MR = 0.0;
  s.MA = 0.295;
  EXPECT_TRUE(three_compartment_task_failure(s, 0.3));
  EXPECT_DOUBLE_EQ(three_compartment_fatigue_level(s, 0.3), 1.0);
  // At rest the fatigue level is the fatigued share of the pool.
  EXPECT_DOUBLE_EQ(three_compartment_fatigue_level(s, 0.0), 0.705);
  EXPECT_DOUBLE_EQ(three_compartment_fatigue_level(ThreeCompartmentState{}, 1.0), 0.0);
}

TEST(ThreeCompartment, BankExhaustsAtClosedFormTime) {
  // Through the FatigueBank: the fatigue level hits 1 (exhausted) at the 3CC endurance
  // time under a constant torque. The model carries its own capacity loss, so the bank
  // applies no strength decrement S(f) on top of it: TL = tau / st0 stays constant.
  FatigueParams params;
  params.model = FatigueModelKind::ThreeCompartment;
  params.three_compartment = three_compartment_params("elbow");
  HalfJointFatigue joint(params);
  const double TL = 0.4, st0 = 50.0, dt = 1.0 / 60.0;
  const double closed = three_compartment_endurance_time(TL, params.three_compartment);
  double t = 0.0;
  FatigueStepResult r;
  do {
    r = joint.step(TL * st0, st0, dt);
    t += dt;
  } while (!r.exhausted && t < 2.0 * closed);
  EXPECT_TRUE(r.exhausted);
  EXPECT_EQ(r.strength, st0);  // no S(f) although f passed 0.4
  EXPECT_NEAR(r.normalized_torque, TL, 1e-12);
  EXPECT_NEAR(t, closed, 0.02 * closed);
}

TEST(ThreeCompartment, BankInitialFatigueRecoversAtRTimesR) {
  FatigueParams params;
  params.model = FatigueModelKind::ThreeCompartment;
  params.three_compartment = three_compartment_params("knee");
  HalfJointFatigue joint(params, 0.5);
  const double t = 10.0;
  for (int i = 0; i < 600; ++i) joint.step(0.0, 80.0, t / 600.0);
  const ThreeCompartmentParams& p = params.three_compartment;
  EXPECT_NEAR(joint.fatigue(), 0.5 * std::exp(-p.r * p.R * t), 1e-3);
}

TEST(ThreeCompartment, RejectsBadParameters) {
  ThreeCompartmentParams p;
  p.F = -1.0;
  EXPECT_THROW(p.validate(), Error);
  p = ThreeCompartmentParams{};
  p.max_substep = 0.1;
  EXPECT_THROW(p.validate(), Error);
  try {
    three_compartment_params("neck");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("neck"), std::string::npos);
  }
}

// Fuzz finding (fuzz_option_parsers): R = LD = 1e308 passed validation and the Euler
// substeps turned the fatigue level into NaN. Rates are capped and the substep must be
// short enough for the fastest rate.
TEST(ThreeCompartmentErrors, FuzzFindingHugeRatesAreRefusedNamingTheField) {
  ThreeCompartmentParams p;
  p.R = 1e308;
  EXPECT_THROW(p.validate(), Error);
  p = ThreeCompartmentParams{};
  p.LD = 1e308;
  try {
    p.validate();
    FAIL() << "LD = 1e308 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("LD"), std::string::npos) << e.what();
  }
  p = ThreeCompartmentParams{};
  p.LD = 500.0;  // within the cap, but 0.02 s substeps would overshoot
  p.max_substep = 0.02;
  EXPECT_THROW(p.validate(), Error);
  p.max_substep = 0.001;
  EXPECT_NO_THROW(p.validate());
}

}  // namespace
}  // namespace halfjoint
