// The half-joint fatigue update, MODEL.md section 4: factors, closed forms of holds and
// rests, frame-rate independence, the floating average against a brute-force reference,
// FatigueBank save/restore and input validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/strength_decrement.hpp"

namespace halfjoint {
namespace {

constexpr double kEps = 1e-9;

// Expects `call` to throw Error whose message contains every one of `words`.
template <typename F>
void expect_error_naming(F&& call, std::vector<std::string> words) {
  try {
    call();
    ADD_FAILURE() << "expected halfjoint::Error mentioning " << words.front();
  } catch (const Error& e) {
    for (const std::string& w : words) {
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos)
          << "message '" << e.what() << "' does not name '" << w << "'";
    }
  }
}

// ---------------------------------------------------------------------------------------
// Factors and window (MODEL.md 4.3-4.5)
// ---------------------------------------------------------------------------------------

TEST(FatigueFactors, ContinuousFatigueFactorHasNoJumps) {
  const FactorMode c = FactorMode::Continuous;
  EXPECT_NEAR(fatigue_factor(0.15 - kEps, c), fatigue_factor(0.15 + kEps, c), 1e-7);
  EXPECT_NEAR(fatigue_factor(0.30 - kEps, c), fatigue_factor(0.30 + kEps, c), 1e-7);
  EXPECT_DOUBLE_EQ(fatigue_factor(0.10, c), 0.0);
  EXPECT_NEAR(fatigue_factor(0.225, c), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(fatigue_factor(0.30, c), 1.0);
  EXPECT_DOUBLE_EQ(fatigue_factor(1.7, c), 1.0);
}

TEST(FatigueFactors, ContinuousRecoveryFactorHasNoJumps) {
  const FactorMode c = FactorMode::Continuous;
  EXPECT_DOUBLE_EQ(recovery_factor(0.0, c), 1.0);
  EXPECT_NEAR(recovery_factor(0.075, c), 0.5, 1e-12);
  EXPECT_NEAR(recovery_factor(0.15 - kEps, c), recovery_factor(0.15 + kEps, c), 1e-7);
  EXPECT_NEAR(recovery_factor(0.30 - kEps, c), recovery_factor(0.30 + kEps, c), 1e-12);
  EXPECT_DOUBLE_EQ(recovery_factor(0.5, c), 0.0);
}

TEST(FatigueFactors, PaperLiteralKeepsThePrintedJumps) {
  const FactorMode p = FactorMode::PaperLiteral;
  EXPECT_DOUBLE_EQ(fatigue_factor(0.15 - kEps, p), 0.0);
  EXPECT_NEAR(fatigue_factor(0.15, p), 0.99, 1e-12);  // jumps 0 -> 0.99
  EXPECT_NEAR(fatigue_factor(0.30, p), 1.98, 1e-12);  // and 1.98 -> 1
  EXPECT_DOUBLE_EQ(fatigue_factor(0.30 + kEps, p), 1.0);
  EXPECT_DOUBLE_EQ(recovery_factor(0.0, p), 1.0);
  EXPECT_NEAR(recovery_factor(0.15, p), 0.01, 1e-12);  // 1 - 6.6 * 0.15
  EXPECT_DOUBLE_EQ(recovery_factor(0.15 + kEps, p), 0.0);
  EXPECT_DOUBLE_EQ(recovery_factor(0.30 + kEps, p), 0.0);
}

TEST(FatigueFactors, WindowNarrowsWithLoad) {
  EXPECT_DOUBLE_EQ(averaging_window(0.0, 120.0, 10.0), 120.0);
  EXPECT_NEAR(averaging_window(0.075, 120.0, 10.0), 65.0, 1e-12);
  EXPECT_DOUBLE_EQ(averaging_window(0.15, 120.0, 10.0), 10.0);
  EXPECT_DOUBLE_EQ(averaging_window(0.9, 120.0, 10.0), 10.0);
}

TEST(FatigueFactors, ParsesModeNames) {
  EXPECT_EQ(parse_factor_mode("continuous"), FactorMode::Continuous);
  EXPECT_EQ(parse_factor_mode("paper_literal"), FactorMode::PaperLiteral);
  EXPECT_EQ(parse_integrator("exact"), Integrator::Exact);
  EXPECT_EQ(parse_integrator("paper_euler"), Integrator::PaperEuler);
  EXPECT_EQ(parse_fatigue_model("paper"), FatigueModelKind::Paper);
  EXPECT_EQ(parse_fatigue_model("three_compartment"), FatigueModelKind::ThreeCompartment);
  expect_error_naming([] { parse_factor_mode("linear"); }, {"factors", "linear"});
  expect_error_naming([] { parse_integrator("rk4"); }, {"integrator", "rk4"});
  expect_error_naming([] { parse_fatigue_model("hill"); }, {"model", "hill"});
}

// ---------------------------------------------------------------------------------------
// One step, reported values (MODEL.md 4.1-4.8)
// ---------------------------------------------------------------------------------------

TEST(FatigueStep, ReportsTheQuantitiesOfTheStep) {
  HalfJointFatigue joint({}, 0.7);
  const FatigueStepResult r = joint.step(20.0, 50.0, 0.1);
  const double st = 50.0 * strength_decrement(0.7);  // 0.85 * 50
  EXPECT_DOUBLE_EQ(r.torque, 20.0);
  EXPECT_DOUBLE_EQ(r.max_strength, 50.0);
  EXPECT_NEAR(r.strength, st, 1e-12);
  EXPECT_NEAR(r.normalized_torque, 20.0 / st, 1e-12);
  EXPECT_NEAR(r.mht, manenica_max_holding_time(20.0 / st), 1e-9);
  EXPECT_NEAR(r.fatigue_factor, 1.0, 1e-12);  // T = 0.47
  EXPECT_DOUBLE_EQ(r.recovery_factor, 0.0);
  EXPECT_DOUBLE_EQ(r.window, 10.0);
  EXPECT_NEAR(r.mean_normalized_torque, r.normalized_torque, 1e-12);  // only history
  EXPECT_NEAR(r.mdr, manenica_max_holding_time(r.mean_normalized_torque) * 0.7, 1e-9);
  EXPECT_NEAR(r.fatigue, 0.7 + 0.1 / r.mht, 1e-12);
  EXPECT_FALSE(r.overloaded);
  EXPECT_FALSE(r.exhausted);
}

TEST(FatigueStep, StrengthDecrementAtThresholdAndExhaustion) {
  EXPECT_DOUBLE_EQ(strength_decrement(0.4), 1.0);
  EXPECT_DOUBLE_EQ(strength_decrement(1.0), 0.7);
  for (auto [f, s] : {std::pair{0.0, 1.0}, {0.4, 1.0}, {0.7, 0.85}, {1.0, 0.7}}) {
    HalfJointFatigue joint({}, f);
    EXPECT_NEAR(joint.step(0.0, 80.0, 0.1).strength, 80.0 * s, 1e-12) << "f = " << f;
  }
}

TEST(FatigueStep, OverloadAndExhaustionFlags) {
  HalfJointFatigue joint({}, 0.9999);
  const FatigueStepResult r = joint.step(60.0, 50.0, 1.0);
  EXPECT_TRUE(r.overloaded);  // T = 1.2 > 1, not clamped
  EXPECT_NEAR(r.normalized_torque, 60.0 / (50.0 * strength_decrement(0.9999)), 1e-12);
  EXPECT_TRUE(r.exhausted);
  EXPECT_DOUBLE_EQ(r.fatigue, 1.0);  // clamped
  EXPECT_TRUE(joint.step(60.0, 50.0, 1.0).exhausted);
}

// ---------------------------------------------------------------------------------------
// Closed forms: sustained hold and full rest
// ---------------------------------------------------------------------------------------

// Holds a constant normalized torque T (the torque follows the strength decrement) and
// returns the time at which the half-joint is exhausted.
double time_to_exhaustion(double T, const FatigueParams& params, double dt) {
  HalfJointFatigue joint(params);
  const double st0 = 70.0;
  double t = 0.0;
  while (t < 1e4) {
    const double tau = T * st0 * strength_decrement(joint.fatigue());
    const FatigueStepResult r = joint.step(tau, st0, dt);
    EXPECT_NEAR(r.normalized_torque, T, 1e-12);
    t += dt;
    if (r.exhausted) break;
  }
  return t;
}

TEST(FatigueClosedForm, SustainedHoldExhaustsAtMhtOverFatigueFactor) {
  for (Integrator integrator : {Integrator::Exact, Integrator::PaperEuler}) {
    FatigueParams params;
    params.integrator = integrator;
    for (double T : {0.18, 0.225, 0.3, 0.5, 0.8, 1.0}) {
      const double closed =
          manenica_max_holding_time(T) / fatigue_factor(T, FactorMode::Continuous);
      const double dt = 0.01;
      EXPECT_NEAR(time_to_exhaustion(T, params, dt), closed, 2.0 * dt)
          << "T = " << T << " " << to_string(integrator);
    }
  }
}

TEST(FatigueClosedForm, PaperLiteralHoldUsesSixPointSixT) {
  FatigueParams params;
  params.factors = FactorMode::PaperLiteral;
  const double T = 0.2;
  const double closed = manenica_max_holding_time(T) / (6.6 * T);
  EXPECT_NEAR(time_to_exhaustion(T, params, 0.01), closed, 0.02);
}

TEST(FatigueClosedForm, AlternativeCurveHoldUsesItsMht) {
  FatigueParams params;
  params.curve = {EnduranceCurveKind::FreyLaw, BodyRegion::Shoulder};
  const double T = 0.5;
  EXPECT_NEAR(time_to_exhaustion(T, params, 0.01),
              frey_law_max_holding_time(T, BodyRegion::Shoulder), 0.02);
}

// Rests (torque 0) from fatigue f0 with no loaded history (Tbar = 0) and returns the time
// at which fatigue reaches 0.
double time_to_full_recovery(double f0, Integrator integrator, double dt) {
  FatigueParams params;
  params.integrator = integrator;
  HalfJointFatigue joint(params, f0);
  double t = 0.0;
  bool first = true;
  while (joint.fatigue() > 0.0 && t < 1e4) {
    const FatigueStepResult r = joint.step(0.0, 40.0, dt);
    EXPECT_DOUBLE_EQ(r.mean_normalized_torque, 0.0);
    EXPECT_DOUBLE_EQ(r.window, 120.0);
    if (first) {
      EXPECT_NEAR(r.mdr, 892.8 * f0, 0.05 * f0);
    }
    first = false;
    t += dt;
  }
  return t;
}

TEST(FatigueClosedForm, ExactRecoveryTakesExactlyMdr) {
  for (double f0 : {0.2, 0.6, 1.0}) {
    const double mdr = manenica_max_holding_time(0.0) * f0;
    for (double dt : {0.01, 1.0 / 24.0, 0.5}) {
      EXPECT_NEAR(time_to_full_recovery(f0, Integrator::Exact, dt), mdr, 1.01 * dt + 1e-6)
          << "f0 = " << f0 << " dt = " << dt;
    }
  }
}

TEST(FatigueClosedForm, PaperEulerRecoveryTakesHalfOfFatigueTimesMdr) {
  for (double f0 : {0.3, 0.8}) {
    const double mdr = manenica_max_holding_time(0.0) * f0;
    const double closed = f0 * mdr / 2.0;  // f df = -dt / mht
    EXPECT_NEAR(time_to_full_recovery(f0, Integrator::PaperEuler, 0.01), closed, 0.005 * closed)
        << "f0 = " << f0;
  }
}

TEST(FatigueClosedForm, RecoveryAfterLoadUsesFloatingAverage) {
  // After a heavy hold the 120-s window still remembers it: mdr = mht(Tbar) f is shorter.
  HalfJointFatigue joint;
  for (int i = 0; i < 600; ++i) joint.step(15.0, 60.0, 0.1);  // T = 0.25 for 60 s
  const double f0 = joint.fatigue();
  ASSERT_LT(f0, 0.4);  // no strength decrement yet: T stayed 0.25
  const FatigueStepResult r = joint.step(0.0, 60.0, 0.1);
  EXPECT_DOUBLE_EQ(r.window, 120.0);
  EXPECT_NEAR(r.mean_normalized_torque, 0.25 * 60.0 / 60.1, 1e-9);  // all 60.1 s of history
  EXPECT_NEAR(r.mdr, manenica_max_holding_time(r.mean_normalized_torque) * f0, 1e-9);
  EXPECT_NEAR(r.fatigue, f0 - 0.1 / manenica_max_holding_time(r.mean_normalized_torque), 1e-12);
}

// ---------------------------------------------------------------------------------------
// Frame-rate independence (exact integrator)
// ---------------------------------------------------------------------------------------

// A 30-minute profile of muscle torque (N m) for a 60 N m half-joint: light work, holds of
// increasing load, a slow oscillation, rests and a long final hold.
double profile_torque(double t) {
  struct Piece {
    double end, torque;
  };
  static const Piece pieces[] = {{60, 3},   {180, 12},  {240, 0},  {420, 15}, {480, 4},
                                 {600, 18}, {780, 0},   {960, -1}, {1080, 2}, {1200, 14},
                                 {1380, 0}, {1500, 14}, {1560, 1}, {1800, 8}};
  for (const Piece& p : pieces) {
    if (t < p.end) {
      if (p.torque >= 0.0) return p.torque;
      return 9.0 + 6.0 * std::sin(2.0 * M_PI * t / 40.0);  // oscillating carry
    }
  }
  return 0.0;
}

std::vector<double> fatigue_every_second(double fps) {
  HalfJointFatigue joint;
  const double dt = 1.0 / fps;
  const int steps = static_cast<int>(std::lround(1800.0 * fps));
  const int per_second = static_cast<int>(std::lround(fps));
  std::vector<double> out;
  for (int k = 0; k < steps; ++k) {
    // Torque sampled at the step's midpoint, as a renderer would hold it over the frame.
    joint.step(profile_torque((k + 0.5) * dt), 60.0, dt);
    if ((k + 1) % per_second == 0) out.push_back(joint.fatigue());
  }
  return out;
}

TEST(FatigueFrameRate, SameProfileAt24And60And240StepsPerSecond) {
  const std::vector<double> f24 = fatigue_every_second(24.0);
  const std::vector<double> f60 = fatigue_every_second(60.0);
  const std::vector<double> f240 = fatigue_every_second(240.0);
  ASSERT_EQ(f24.size(), 1800u);
  ASSERT_EQ(f60.size(), 1800u);
  ASSERT_EQ(f240.size(), 1800u);
  double peak = 0.0, worst = 0.0;
  for (std::size_t s = 0; s < f24.size(); ++s) {
    peak = std::max(peak, f240[s]);
    worst = std::max({worst, std::abs(f24[s] - f240[s]), std::abs(f60[s] - f240[s])});
  }
  EXPECT_LT(worst, 0.01);
  EXPECT_NEAR(f24.back(), f240.back(), 0.01);
  EXPECT_NEAR(f60.back(), f240.back(), 0.01);
  // The profile must exercise the model: past the 0.4 strength threshold, not exhausted,
  // with recovery in between.
  EXPECT_GT(peak, 0.45);
  EXPECT_LT(peak, 1.0);
  EXPECT_LT(f240[659], f240[599]);  // rest after the 48 N m hold recovers
}

// ---------------------------------------------------------------------------------------
// Floating average against a brute-force reference
// ---------------------------------------------------------------------------------------

struct Sample {
  double T, dt;
};

// Time-weighted mean of T over the last W seconds of the samples (all if shorter).
double brute_force_mean(const std::vector<Sample>& history, double W) {
  double covered = 0.0, integral = 0.0;
  for (auto it = history.rbegin(); it != history.rend() && covered < W; ++it) {
    const double part = std::min(it->dt, W - covered);
    integral += it->T * part;
    covered += part;
  }
  return integral / covered;
}

TEST(FatigueFloatingAverage, MatchesBruteForceOnRandomVariableSteps) {
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double h = kMaxBinWidth;
  const double T_max = 1.2;
  for (int trial = 0; trial < 4; ++trial) {
    FloatingAverage avg(120.0);
    std::vector<Sample> history;
    double worst = 0.0;
    for (int k = 0; k < 6000; ++k) {
      // Mostly frame-sized steps, some tiny, some longer than a bin, a few of seconds.
      const double u = unit(rng);
      const double dt = u < 0.6    ? 0.005 + 0.05 * unit(rng)
                        : u < 0.9  ? 0.0005 + 0.003 * unit(rng)
                        : u < 0.99 ? 0.05 + 0.5 * unit(rng)
                                   : 1.0 + 4.0 * unit(rng);
      const double T = unit(rng) < 0.2 ? 0.0 : T_max * unit(rng);
      avg.append(T, dt);
      history.push_back({T, dt});
      const double W = unit(rng) < 0.1 ? 0.01 + 0.2 * unit(rng) : 10.0 + 110.0 * unit(rng);
      const double err = std::abs(avg.mean(W) - brute_force_mean(history, W));
      // Only the window start is interpolated inside one bin: |error| <= h (Tmax-Tmin)/(4 W).
      EXPECT_LE(err, h * T_max / (4.0 * W) + 1e-9) << "trial " << trial << " step " << k;
      worst = std::max(worst, err * W);
    }
    EXPECT_GT(avg.elapsed(), 120.0);  // the ring wrapped many times
  }
}

TEST(FatigueFloatingAverage, ExactWhenStepsAlignWithBins) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  FloatingAverage avg(120.0);
  std::vector<Sample> history;
  for (int k = 0; k < 5000; ++k) {
    const double dt = 0.05 * (1 + static_cast<int>(4 * unit(rng)));
    const double T = unit(rng);
    avg.append(T, dt);
    history.push_back({T, dt});
    const double W = 0.05 * (1 + static_cast<int>(2400 * unit(rng)));
    EXPECT_NEAR(avg.mean(W), brute_force_mean(history, W), 1e-9) << k;
  }
}

TEST(FatigueFloatingAverage, OnlyExistingHistoryCounts) {
  FloatingAverage avg(120.0);
  EXPECT_DOUBLE_EQ(avg.mean(120.0), 0.0);  // empty
  avg.append(0.6, 2.0);
  EXPECT_NEAR(avg.mean(120.0), 0.6, 1e-12);  // not diluted by 118 s that never happened
  avg.append(0.0, 2.0);
  EXPECT_NEAR(avg.mean(120.0), 0.3, 1e-12);
  EXPECT_NEAR(avg.mean(1.0), 0.0, 1e-12);  // inside the current step: exact
  avg.append(0.9, 500.0);                  // one step longer than the whole ring
  EXPECT_NEAR(avg.mean(120.0), 0.9, 1e-12);
  avg.append(0.1, 0.02);
  EXPECT_NEAR(avg.mean(120.0), (0.9 * 119.98 + 0.1 * 0.02) / 120.0, 1e-9);
}

TEST(FatigueFloatingAverage, BankUsesTheWindowOfTheCurrentTorque) {
  // 100 s at T = 0.25 then one rest step: W = 120 s covers everything; one loaded step:
  // W = 10 s covers only the hold.
  HalfJointFatigue rest, load;
  for (int i = 0; i < 1000; ++i) {
    rest.step(12.5, 50.0, 0.1);
    load.step(12.5, 50.0, 0.1);
  }
  ASSERT_LT(rest.fatigue(), 0.4);  // T stayed 0.25
  const FatigueStepResult r = rest.step(0.0, 50.0, 1.0);
  EXPECT_DOUBLE_EQ(r.window, 120.0);
  EXPECT_NEAR(r.mean_normalized_torque, 0.25 * 100.0 / 101.0, 1e-9);
  const FatigueStepResult l = load.step(10.0, 50.0, 1.0);
  EXPECT_DOUBLE_EQ(l.window, 10.0);
  EXPECT_NEAR(l.normalized_torque, 0.2, 1e-12);
  EXPECT_NEAR(l.mean_normalized_torque, (0.25 * 9.0 + 0.2 * 1.0) / 10.0, 1e-9);
}

// ---------------------------------------------------------------------------------------
// FatigueBank
// ---------------------------------------------------------------------------------------

std::vector<FatigueParams> mixed_params() {
  std::vector<FatigueParams> params(6);
  params[1].factors = FactorMode::PaperLiteral;
  params[2].integrator = Integrator::PaperEuler;
  params[3].curve = {EnduranceCurveKind::FreyLaw, BodyRegion::Elbow};
  params[3].w_rest = 60.0;
  params[4].model = FatigueModelKind::ThreeCompartment;
  params[4].three_compartment = three_compartment_params("rakshit_elbow_flexor_male");
  params[5].curve = {EnduranceCurveKind::Rohmert, BodyRegion::General};
  params[5].bin_width = 0.02;
  return params;
}

struct Frame {
  std::vector<double> fatigue, T, Tbar, mdr;
};

Frame run_frame(FatigueBank& bank, int k) {
  const std::size_t n = bank.size();
  std::vector<double> tau(n), st0(n, 55.0);
  for (std::size_t i = 0; i < n; ++i) {
    tau[i] = 30.0 * std::max(0.0, std::sin(0.01 * k + 0.9 * static_cast<double>(i)));
  }
  Frame f{std::vector<double>(n), std::vector<double>(n), std::vector<double>(n),
          std::vector<double>(n)};
  FatigueOutputs out;
  out.fatigue = f.fatigue.data();
  out.normalized_torque = f.T.data();
  out.mean_normalized_torque = f.Tbar.data();
  out.mdr = f.mdr.data();
  bank.step(tau.data(), st0.data(), k % 7 == 0 ? 0.1 : 1.0 / 30.0, out);
  return f;
}

TEST(FatigueBankState, SaveRestoreReproducesTheContinuationBitForBit) {
  FatigueBank bank(mixed_params());
  bank.set_fatigue(2, 0.3);
  for (int k = 0; k < 3000; ++k) run_frame(bank, k);
  const FatigueBank::State saved = bank.save();
  std::vector<Frame> first;
  for (int k = 3000; k < 4500; ++k) first.push_back(run_frame(bank, k));
  bank.restore(saved);
  FatigueBank other(mixed_params());  // a fresh bank resumes the same state too
  other.restore(saved);
  for (int k = 3000; k < 4500; ++k) {
    const Frame a = run_frame(bank, k);
    const Frame b = run_frame(other, k);
    const Frame& ref = first[static_cast<std::size_t>(k - 3000)];
    for (std::size_t i = 0; i < bank.size(); ++i) {
      ASSERT_EQ(a.fatigue[i], ref.fatigue[i]) << k << " " << i;
      ASSERT_EQ(a.Tbar[i], ref.Tbar[i]) << k << " " << i;
      ASSERT_EQ(a.mdr[i], ref.mdr[i]) << k << " " << i;
      ASSERT_EQ(b.fatigue[i], ref.fatigue[i]) << k << " " << i;
      ASSERT_EQ(b.T[i], ref.T[i]) << k << " " << i;
    }
  }
  // The run went somewhere: some half-joints fatigued.
  EXPECT_GT(*std::max_element(first.back().fatigue.begin(), first.back().fatigue.end()), 0.05);
}

TEST(FatigueBankState, MatchesIndependentHalfJoints) {
  const std::vector<FatigueParams> params = mixed_params();
  FatigueBank bank(params);
  std::vector<HalfJointFatigue> joints(params.begin(), params.end());
  for (int k = 0; k < 2000; ++k) {
    const std::size_t n = bank.size();
    std::vector<double> tau(n), st0(n);
    for (std::size_t i = 0; i < n; ++i) {
      tau[i] = 25.0 * std::max(0.0, std::cos(0.003 * k * (1.0 + static_cast<double>(i))));
      st0[i] = 45.0 + static_cast<double>(i);
    }
    bank.step(tau.data(), st0.data(), 1.0 / 24.0);
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(joints[i].step(tau[i], st0[i], 1.0 / 24.0).fatigue, bank.fatigue(i));
    }
  }
}

TEST(FatigueBankState, RestoreRejectsAnotherShape) {
  FatigueBank bank(3, FatigueParams{});
  FatigueBank other(4, FatigueParams{});
  EXPECT_THROW(bank.restore(other.save()), Error);
  FatigueParams narrow;
  narrow.w_rest = 30.0;
  FatigueBank small(3, narrow);
  EXPECT_THROW(bank.restore(small.save()), Error);
}

TEST(FatigueBankState, EvaluateReportsWithoutChangingState) {
  FatigueBank bank(mixed_params());
  const std::size_t n = bank.size();
  for (int k = 0; k < 2000; ++k) run_frame(bank, k);
  const FatigueBank::State before = bank.save();
  std::vector<double> tau(n, 12.0), st0(n, 55.0);
  std::vector<double> f(n), T(n), Tbar(n), mdr(n), W(n);
  FatigueOutputs out;
  out.fatigue = f.data();
  out.normalized_torque = T.data();
  out.mean_normalized_torque = Tbar.data();
  out.mdr = mdr.data();
  out.window = W.data();
  bank.evaluate(tau.data(), st0.data(), out);
  EXPECT_EQ(bank.save().ring, before.ring);
  EXPECT_EQ(bank.save().fatigue, before.fatigue);
  // The same numbers as a step of vanishing length.
  FatigueBank probe = bank;
  std::vector<double> f2(n), T2(n), Tbar2(n), mdr2(n);
  FatigueOutputs out2;
  out2.fatigue = f2.data();
  out2.normalized_torque = T2.data();
  out2.mean_normalized_torque = Tbar2.data();
  out2.mdr = mdr2.data();
  probe.step(tau.data(), st0.data(), 1e-9, out2);
  for (std::size_t i = 0; i < n; ++i) {
    if (bank.params(i).model == FatigueModelKind::Paper) {
      EXPECT_EQ(f[i], before.fatigue[i]);
    }
    EXPECT_NEAR(f[i], f2[i], 1e-9);
    EXPECT_DOUBLE_EQ(T[i], T2[i]);
    EXPECT_NEAR(Tbar[i], Tbar2[i], 1e-6);
    EXPECT_NEAR(mdr[i], mdr2[i], 1e-3);
  }
  // Empty history: the mean is the current T.
  FatigueBank fresh(1, FatigueParams{});
  const double t1 = 20.0, s1 = 50.0;
  double tb = -1.0;
  FatigueOutputs o;
  o.mean_normalized_torque = &tb;
  fresh.evaluate(&t1, &s1, o);
  EXPECT_DOUBLE_EQ(tb, 0.4);
  const double bad = -1.0;
  expect_error_naming([&] { fresh.evaluate(&bad, &s1, o); }, {"torque[0]"});
}

TEST(FatigueBankState, ResetClearsFatigueAndHistory) {
  FatigueBank bank(2, FatigueParams{});
  const double tau[2] = {30.0, 0.0}, st0[2] = {50.0, 50.0};
  for (int k = 0; k < 100; ++k) bank.step(tau, st0, 0.1);
  EXPECT_GT(bank.fatigue(0), 0.0);
  EXPECT_NEAR(bank.history_length(0), 10.0, 1e-9);
  bank.reset();
  EXPECT_DOUBLE_EQ(bank.fatigue(0), 0.0);
  EXPECT_DOUBLE_EQ(bank.history_length(0), 0.0);
}

// ---------------------------------------------------------------------------------------
// The batched step of the default model against a plain transcription of MODEL.md 4
// ---------------------------------------------------------------------------------------

// Eq. (1) as the update evaluates it (a polynomial exp) against libm's exp: within 1 ulp
// of exp, then the product by 60 s; the paired (SSE2) and the scalar paths give the same
// bits, also for an odd count.
TEST(FatigueEquationOne, UpdateHoldingTimeIsLibmWithinOneUlp) {
  std::vector<double> T;
  for (int k = 0; k <= 20001; ++k) T.push_back(1.58 * k / 200.0);  // 0 .. 158
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 2.0);
  for (int k = 0; k < 20000; ++k) T.push_back(u(rng));
  std::vector<double> mht(T.size());
  detail::manenica_max_holding_times(T.data(), mht.data(), T.size());
  for (std::size_t i = 0; i < T.size(); ++i) {
    const double libm = 60.0 * std::exp(2.70 - 0.0448 * 100.0 * T[i]);
    ASSERT_LE(std::abs(mht[i] - libm), 4.5e-16 * libm) << "T = " << T[i];
    ASSERT_EQ(mht[i], detail::manenica_max_holding_time_fast(T[i])) << "T = " << T[i];
  }
  EXPECT_NEAR(mht[0], 892.8, 0.05);  // mht(0), MODEL.md 4.2
}

namespace {

// MODEL.md 4.1-4.7 for one half-joint, written out with libm's exp: the reference the
// bank's batched step is held to.
struct ReferenceHalfJoint {
  FloatingAverage history{kDefaultWindowRest};
  double f = 0.0;
  double mht = 0.0, Tbar = 0.0, mht_mean = 0.0, mdr = 0.0;
  void step(double tau, double st0, double dt) {
    const double T = tau / (st0 * strength_decrement(f));
    mht = 60.0 * std::exp(2.70 - 0.0448 * 100.0 * T);
    const double W = averaging_window(T, kDefaultWindowRest, kDefaultWindowLoad);
    history.append(T, dt);
    Tbar = history.mean(W);
    mht_mean = f > 0.0 ? 60.0 * std::exp(2.70 - 0.0448 * 100.0 * std::max(Tbar, 0.0)) : 0.0;
    mdr = mht_mean * f;
    f = update_fatigue_level(f, dt, fatigue_factor(T, FactorMode::Continuous),
                             recovery_factor(T, FactorMode::Continuous), mht, mht_mean,
                             Integrator::Exact);
  }
};

// 30 N m and 2 N m alternating every 100 s (the alternating load: the window
// jumps between 10 and 120 s), shifted and scaled per half-joint.
double alternating_torque(std::size_t joint, int frame, double dt) {
  const double t = frame * dt + 37.0 * static_cast<double>(joint);
  const bool heavy = static_cast<long>(t / 100.0) % 2 == 0;
  return (heavy ? 30.0 : 2.0) * (1.0 + 0.1 * std::sin(0.05 * t + static_cast<double>(joint)));
}

}  // namespace

// Two hours at 24 frames/s of the alternating load on 17 half-joints (an odd count, so
// the paired exp has a scalar tail): the bank stays within 1e-12 of the libm reference in
// the fatigue level and in Tbar, within 1e-12 relative in mht, and mdr = mht(Tbar) f within
// 1e-12 mht(Tbar) (the error of f times mht(Tbar): relative to mdr itself it is larger where
// f is tiny); a single half-joint (step_one) gives the bank's bits.
TEST(FatigueBankState, DefaultModelMatchesTheLibmReferenceOverALongAlternatingLoad) {
  const std::size_t n = 17;
  const double dt = 1.0 / 24.0;
  FatigueBank bank(n, FatigueParams{});
  std::vector<ReferenceHalfJoint> ref(n);
  std::vector<HalfJointFatigue> single(n);
  std::vector<double> tau(n), st0(n), f(n), mht(n), Tbar(n), mdr(n);
  for (std::size_t i = 0; i < n; ++i) st0[i] = 50.0 + 2.0 * static_cast<double>(i);
  FatigueOutputs out;
  out.fatigue = f.data();
  out.mht = mht.data();
  out.mean_normalized_torque = Tbar.data();
  out.mdr = mdr.data();
  double worst_f = 0.0, worst_Tbar = 0.0, worst_mht = 0.0, worst_mdr = 0.0, highest = 0.0;
  long recovering = 0;  // steps with mdr > 0
  for (int k = 0; k < 2 * 3600 * 24; ++k) {
    for (std::size_t i = 0; i < n; ++i) tau[i] = alternating_torque(i, k, dt);
    bank.step(tau.data(), st0.data(), dt, out);
    for (std::size_t i = 0; i < n; ++i) {
      ReferenceHalfJoint& r = ref[i];
      r.step(tau[i], st0[i], dt);
      worst_f = std::max(worst_f, std::abs(f[i] - r.f));
      worst_Tbar = std::max(worst_Tbar, std::abs(Tbar[i] - r.Tbar));
      worst_mht = std::max(worst_mht, std::abs(mht[i] - r.mht) / r.mht);
      if (r.mdr > 0.0) {
        worst_mdr = std::max(worst_mdr, std::abs(mdr[i] - r.mdr) / r.mht_mean);
        ++recovering;
      }
      highest = std::max(highest, r.f);
      const FatigueStepResult one = single[i].step(tau[i], st0[i], dt);
      ASSERT_EQ(one.fatigue, f[i]) << "frame " << k << " half-joint " << i;
      ASSERT_EQ(one.mdr, mdr[i]) << "frame " << k << " half-joint " << i;
    }
  }
  EXPECT_LE(worst_f, 1e-12);
  EXPECT_LE(worst_Tbar, 1e-12);
  EXPECT_LE(worst_mht, 1e-12);
  EXPECT_LE(worst_mdr, 1e-12);
  EXPECT_EQ(highest, 1.0);  // the holds exhaust, and the rests recover
  EXPECT_GT(recovering, 100000);
}

// ---------------------------------------------------------------------------------------
// simulate_half_joint (the loop behind the Python interface of MODEL.md section 8)
// ---------------------------------------------------------------------------------------

TEST(FatigueSimulate, MatchesStepByStepAndAcceptsPerStepStrengthAndDt) {
  const std::size_t n = 500;
  std::vector<double> tau(n), st0(n), dt(n), f(n), T(n);
  for (std::size_t i = 0; i < n; ++i) {
    tau[i] = 20.0 + 10.0 * std::sin(0.05 * static_cast<double>(i));
    st0[i] = 50.0 + 5.0 * std::cos(0.02 * static_cast<double>(i));
    dt[i] = 0.02 + 0.01 * static_cast<double>(i % 3);
  }
  FatigueOutputs out;
  out.fatigue = f.data();
  out.normalized_torque = T.data();
  simulate_half_joint(n, tau.data(), st0.data(), 1, dt.data(), 1, {}, 0.25, out);
  HalfJointFatigue joint({}, 0.25);
  for (std::size_t i = 0; i < n; ++i) {
    const FatigueStepResult r = joint.step(tau[i], st0[i], dt[i]);
    ASSERT_EQ(r.fatigue, f[i]);
    ASSERT_EQ(r.normalized_torque, T[i]);
  }
}

// step_series checks its inputs once and then steps unchecked: every output equals that of
// step_one step by step, bit for bit, for a half-joint of a bank that already has a history
// (the other half-joints keep their state), with a load that crosses the window threshold
// and a stretch beyond the strength (mdr > 0, overloaded).
TEST(FatigueSimulate, StepSeriesEqualsStepOneOnEveryOutput) {
  FatigueBank series(3, FatigueParams{}), single(3, FatigueParams{});
  const double tau0[3] = {10.0, 25.0, 40.0}, st00[3] = {50.0, 50.0, 50.0};
  for (int k = 0; k < 40; ++k) {
    series.step(tau0, st00, 0.25);
    single.step(tau0, st00, 0.25);
  }
  const std::size_t n = 3000;
  std::vector<double> tau(n), st0(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / 24.0;
    tau[k] = (static_cast<int>(t / 20.0) % 2 == 0 ? 30.0 : 2.0) + (k % 500 < 40 ? 40.0 : 0.0);
    st0[k] = 60.0 - 0.001 * static_cast<double>(k % 97);
  }
  const double dt = 1.0 / 24.0;
  std::vector<std::vector<double>> v(9, std::vector<double>(n, -1.0));
  std::unique_ptr<bool[]> over(new bool[n]), exhausted(new bool[n]);
  FatigueOutputs out;
  out.fatigue = v[0].data();
  out.normalized_torque = v[1].data();
  out.strength = v[2].data();
  out.mht = v[3].data();
  out.fatigue_factor = v[4].data();
  out.recovery_factor = v[5].data();
  out.mean_normalized_torque = v[6].data();
  out.mdr = v[7].data();
  out.window = v[8].data();
  out.overloaded = over.get();
  out.exhausted = exhausted.get();
  series.step_series(1, n, tau.data(), st0.data(), 1, &dt, 0, out);
  bool any_mdr = false, any_overloaded = false;
  for (std::size_t k = 0; k < n; ++k) {
    const FatigueStepResult r = single.step_one(1, tau[k], st0[k], dt);
    ASSERT_EQ(r.fatigue, v[0][k]) << k;
    ASSERT_EQ(r.normalized_torque, v[1][k]) << k;
    ASSERT_EQ(r.strength, v[2][k]) << k;
    ASSERT_EQ(r.mht, v[3][k]) << k;
    ASSERT_EQ(r.fatigue_factor, v[4][k]) << k;
    ASSERT_EQ(r.recovery_factor, v[5][k]) << k;
    ASSERT_EQ(r.mean_normalized_torque, v[6][k]) << k;
    ASSERT_EQ(r.mdr, v[7][k]) << k;
    ASSERT_EQ(r.window, v[8][k]) << k;
    ASSERT_EQ(r.overloaded, over[k]) << k;
    ASSERT_EQ(r.exhausted, exhausted[k]) << k;
    any_mdr = any_mdr || r.mdr > 0.0;
    any_overloaded = any_overloaded || r.overloaded;
  }
  EXPECT_TRUE(any_mdr);
  EXPECT_TRUE(any_overloaded);
  EXPECT_EQ(series.save().fatigue, single.save().fatigue);  // half-joints 0 and 2 untouched
  EXPECT_EQ(series.save().ring, single.save().ring);
}

// The history's room is checked for the whole series from the half-joint's current clock,
// before any step; the error names the half-joint and nothing changes.
TEST(FatigueSimulate, StepSeriesRefusesASeriesBeyondTheHistoryLimitUpFront) {
  FatigueBank bank(2, FatigueParams{});
  const double tau0[2] = {10.0, 20.0}, st00[2] = {50.0, 50.0};
  const double hour = 3600.0;  // kMaxStepSeconds; sums of whole hours are exact
  for (int k = 0; k < 27777; ++k) bank.step(tau0, st00, hour);  // clock at 99,997,200 s
  const FatigueBank::State before = bank.save();
  // 250,000 more hours end at 999,997,200 s (fits the 1e9 s limit), one more passes it.
  const std::size_t fits = 250000;
  std::vector<double> tau(fits + 1, 10.0), f(fits + 1, -1.0);
  const double st0 = 50.0;
  FatigueOutputs out;
  out.fatigue = f.data();
  expect_error_naming([&] { bank.step_series(1, fits + 1, tau.data(), &st0, 0, &hour, 0, out); },
                      {"half-joint 1", "history", "250001 steps"});
  EXPECT_EQ(f[0], -1.0);  // nothing written, nothing changed
  EXPECT_EQ(bank.save().ring, before.ring);
  EXPECT_EQ(bank.save().history[1].t_now, before.history[1].t_now);
  bank.step_series(1, fits, tau.data(), &st0, 0, &hour, 0, out);
  EXPECT_EQ(bank.save().history[1].t_now, 999997200.0);
  EXPECT_GE(f[fits - 1], 0.0);
}

// ---------------------------------------------------------------------------------------
// Bad input
// ---------------------------------------------------------------------------------------

TEST(FatigueErrors, StepRejectsBadInputNamingIt) {
  HalfJointFatigue joint;
  const double nan = std::nan(""), inf = INFINITY;
  expect_error_naming([&] { joint.step(1.0, 50.0, 0.0); }, {"dt"});
  expect_error_naming([&] { joint.step(1.0, 50.0, -0.1); }, {"dt"});
  expect_error_naming([&] { joint.step(1.0, 50.0, nan); }, {"dt"});
  expect_error_naming([&] { joint.step(1.0, 50.0, inf); }, {"dt"});
  expect_error_naming([&] { joint.step(nan, 50.0, 0.1); }, {"torque", "finite"});
  expect_error_naming([&] { joint.step(inf, 50.0, 0.1); }, {"torque", "finite"});
  expect_error_naming([&] { joint.step(-1.0, 50.0, 0.1); }, {"torque", ">= 0"});
  expect_error_naming([&] { joint.step(1.0, 0.0, 0.1); }, {"st0"});
  expect_error_naming([&] { joint.step(1.0, -5.0, 0.1); }, {"st0"});
  expect_error_naming([&] { joint.step(1.0, nan, 0.1); }, {"st0"});
  expect_error_naming([&] { joint.step(1e300, 1e-300, 0.1); }, {"normalized torque"});
  EXPECT_DOUBLE_EQ(joint.fatigue(), 0.0);  // nothing happened
  expect_error_naming([&] { joint.set_fatigue(1.5); }, {"fatigue"});
}

TEST(FatigueErrors, ParamsRejectBadWindows) {
  FatigueParams p;
  p.w_rest = 0.0;
  expect_error_naming([&] { FatigueBank bank(1, p); }, {"w_rest"});
  p = FatigueParams{};
  p.w_load = -3.0;
  expect_error_naming([&] { HalfJointFatigue joint(p); }, {"w_load"});
  p = FatigueParams{};
  p.w_rest = std::nan("");
  expect_error_naming([&] { p.validate(); }, {"w_rest"});
  p = FatigueParams{};
  p.bin_width = 0.1;
  expect_error_naming([&] { p.validate(); }, {"bin_width"});
}

TEST(FatigueErrors, BankRejectsBadFrameAndKeepsItsState) {
  FatigueBank bank(3, FatigueParams{});
  const double good_tau[3] = {10.0, 20.0, 30.0}, st0[3] = {50.0, 50.0, 50.0};
  for (int k = 0; k < 50; ++k) bank.step(good_tau, st0, 0.1);
  const FatigueBank::State before = bank.save();
  const double bad_tau[3] = {10.0, 20.0, -1.0};
  expect_error_naming([&] { bank.step(bad_tau, st0, 0.1); }, {"torque[2]"});
  const double bad_st0[3] = {50.0, 0.0, 50.0};
  expect_error_naming([&] { bank.step(good_tau, bad_st0, 0.1); }, {"st0[1]"});
  expect_error_naming([&] { bank.step(good_tau, st0, -1.0); }, {"dt"});
  // Either lane of a pair and the odd one out, NaN, infinity and a T beyond the limit.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const double nan_tau[3] = {nan, 20.0, 30.0};
  expect_error_naming([&] { bank.step(nan_tau, st0, 0.1); }, {"torque[0]"});
  const double inf_st0[3] = {50.0, 50.0, inf};
  expect_error_naming([&] { bank.step(good_tau, inf_st0, 0.1); }, {"st0[2]"});
  const double tiny_st0[3] = {50.0, 1e-300, 50.0};
  expect_error_naming([&] { bank.step(good_tau, tiny_st0, 0.1); }, {"half-joint[1]", "limit"});
  const FatigueBank::State after = bank.save();
  EXPECT_EQ(before.fatigue, after.fatigue);
  EXPECT_EQ(before.ring, after.ring);
  expect_error_naming([&] { bank.set_fatigue(7, 0.1); }, {"index 7"});
}

TEST(FatigueErrors, SimulateNamesTheArgumentAndIndex) {
  const double tau[3] = {1.0, 2.0, std::nan("")};
  const double st0[3] = {50.0, 50.0, 50.0};
  const double dt[3] = {0.1, 0.1, 0.1};
  FatigueOutputs out;
  expect_error_naming([&] { simulate_half_joint(3, tau, st0, 1, dt, 1, {}, 0.0, out); },
                      {"torque[2]"});
  const double st_bad[3] = {50.0, -2.0, 50.0};
  expect_error_naming([&] { simulate_half_joint(2, tau, st_bad, 1, dt, 1, {}, 0.0, out); },
                      {"strength[1]"});
  const double st_scalar = 0.0;
  expect_error_naming([&] { simulate_half_joint(2, tau, &st_scalar, 0, dt, 1, {}, 0.0, out); },
                      {"strength"});
  const double dt_bad[3] = {0.1, 0.0, 0.1};
  expect_error_naming([&] { simulate_half_joint(2, tau, st0, 1, dt_bad, 1, {}, 0.0, out); },
                      {"dt[1]"});
  expect_error_naming([&] { simulate_half_joint(2, tau, st0, 1, dt, 1, {}, 2.0, out); },
                      {"initial_fatigue"});
}

}  // namespace
}  // namespace halfjoint

namespace halfjoint {

TEST(FatigueHistory, StepBelowTheTimeResolutionKeepsTheMeanDefined) {
  // A window far shorter than one step (w_load 1e-300 s) and a step too short to move the
  // history's clock (1 s + 1e-17 s rounds to 1 s), found by the fuzzer: the mean over the
  // window is the latest real step's T, never 0 / 0, in the bank (pairs and the odd one)
  // and in step_one.
  FatigueParams p;
  p.w_load = 1e-300;
  FatigueBank bank(3, p);
  const double tau[3] = {75.0, 75.0, 75.0}, st0[3] = {50.0, 50.0, 50.0};
  bank.step(tau, st0, 1.0);  // T = 1.5 for 1 s: fatigue > 0, Tbar = 1.5
  double strength[3], mdr[3], mean[3], fatigue[3];
  FatigueOutputs out;
  out.strength = strength;
  out.mdr = mdr;
  out.mean_normalized_torque = mean;
  out.fatigue = fatigue;
  bank.step(tau, st0, 1e-17, out);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(mean[i], 1.5) << i;
    EXPECT_TRUE(std::isfinite(mdr[i]) && mdr[i] > 0.0) << i << " mdr " << mdr[i];
    EXPECT_TRUE(std::isfinite(strength[i])) << i;
    EXPECT_GT(fatigue[i], 0.0);
  }
  HalfJointFatigue one(p);
  one.step(75.0, 50.0, 1.0);
  const FatigueStepResult r = one.step(75.0, 50.0, 1e-17);
  EXPECT_DOUBLE_EQ(r.mean_normalized_torque, 1.5);
  EXPECT_TRUE(std::isfinite(r.mdr));
}

}  // namespace halfjoint

namespace halfjoint {

// One step past the history's limit of simulated time is refused before it changes
// anything, by step_one and by the bank's step, naming the half-joint.
TEST(FatigueHistory, AStepPastTheSimulatedTimeLimitIsRefusedNamingTheHalfJoint) {
  FatigueBank bank(2, FatigueParams{});
  const double tau[2] = {10.0, 20.0}, st0[2] = {50.0, 50.0};
  for (int k = 0; k < 277777; ++k) bank.step(tau, st0, 3600.0);  // 999,997,200 s
  const FatigueBank::State before = bank.save();
  expect_error_naming([&] { bank.step_one(1, 10.0, 50.0, 3600.0); },
                      {"half-joint 1", "history would exceed", "1e+09"});
  expect_error_naming([&] { bank.step(tau, st0, 3600.0); }, {"half-joint 0", "history"});
  EXPECT_EQ(bank.save().ring, before.ring);
  EXPECT_EQ(bank.save().history[1].t_now, before.history[1].t_now);
  bank.step(tau, st0, 2800.0);  // exactly to 1e9 s: fits
}

}  // namespace halfjoint
