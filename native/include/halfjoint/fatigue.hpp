#pragma once
// The half-joint fatigue update of MODEL.md section 4 (paper eq. 1-4): normalized torque,
// maximum holding time, fatigue factor, recovery factor, floating average of the normalized
// torque, minimum duration of recovery and the fatigue level, for one half-joint
// (HalfJointFatigue) or many at once (FatigueBank, the per-frame loop). The three-
// compartment model of section 7 plugs in through FatigueParams::model.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "halfjoint/endurance.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/named_enum.hpp"
#include "halfjoint/three_compartment.hpp"

namespace halfjoint {

// ---------------------------------------------------------------------------------------
// Modes and their names
// ---------------------------------------------------------------------------------------

enum class FactorMode {
  Continuous,    // MODEL.md 4.3/4.4 default: ramps without jumps
  PaperLiteral,  // the printed formulas, 6.6 T (jumps at 0.15 and 0.30)
};

enum class Integrator {
  Exact,       // MODEL.md 4.7 default: frame-rate independent for constant inputs
  PaperEuler,  // the printed eq. f += dt Ff/mht - dt RF/mdr
};

enum class FatigueModelKind {
  Paper,             // Manenica-style fatigue level, MODEL.md section 4
  ThreeCompartment,  // Xia & Frey-Law 2008 + Looft 2018 r, MODEL.md section 7
};

// The names of each mode (named_enum.hpp): the one source of parsing, to_string, error texts
// and the module's option listing.
inline constexpr EnumName<FactorMode> kFactorModeNames[] = {
    {"continuous", FactorMode::Continuous,
     "ramps without jumps for the fatigue and recovery factors (MODEL.md 4.3, 4.4)"},
    {"paper_literal", FactorMode::PaperLiteral,
     "the printed formulas, 6.6 T (jumps at 0.15 and 0.30)"},
};
inline constexpr EnumName<Integrator> kIntegratorNames[] = {
    {"exact", Integrator::Exact,
     "rest clears f in exactly mdr seconds, frame-rate independent (MODEL.md 4.7)"},
    {"paper_euler", Integrator::PaperEuler,
     "the printed f + dt Ff/mht - dt RF/mdr (rest clears f in f mdr / 2)"},
};
inline constexpr EnumName<FatigueModelKind> kFatigueModelNames[] = {
    {"paper", FatigueModelKind::Paper, "the paper's fatigue level (MODEL.md 4)"},
    {"three_compartment", FatigueModelKind::ThreeCompartment,
     "Xia & Frey-Law 2008 three-compartment model with Looft 2018 r (MODEL.md 7)"},
};

// Unknown names throw Error naming the argument ("factors", "integrator", "model").
FactorMode parse_factor_mode(const std::string& name);
Integrator parse_integrator(const std::string& name);
FatigueModelKind parse_fatigue_model(const std::string& name);
std::string to_string(FactorMode mode);
std::string to_string(Integrator integrator);
std::string to_string(FatigueModelKind model);

// ---------------------------------------------------------------------------------------
// The formulas of MODEL.md section 4, one function each
// ---------------------------------------------------------------------------------------

constexpr double kFatigueOnset = 0.15;        // Rohmert 1960: no fatigue below 15 %
constexpr double kFatigueFull = 0.30;         // fatigue factor reaches 1
constexpr double kRecoveryEnd = 0.15;         // recovery factor reaches 0
constexpr double kPaperFactorSlope = 6.6;     // the printed slope of F_f and R_F
constexpr double kDefaultWindowRest = 120.0;  // W_rest, s (MODEL.md section 6)
constexpr double kDefaultWindowLoad = 10.0;   // W_load, s
constexpr double kMaxBinWidth = 0.05;         // history bins, s (MODEL.md 4.5)
inline constexpr Range kWindowRange = open_closed(0.0, kMaxWindow);          // w_rest, w_load, s
inline constexpr Range kBinWidthRange = closed(kMinBinWidth, kMaxBinWidth);  // bin_width, s
// A normalized torque above this (10^12 times the strength) is an input error, not a load:
// the history integrals must stay finite (limits.hpp).
constexpr double kMaxNormalizedTorque = 1e12;

// 4.1: T = tau / st (not clamped).
inline double normalized_torque(double tau, double st) { return tau / st; }
// 4.3: fatigue factor F_f(T) (Rohmert 1960: no fatigue below 15 %). The printed 6.6 T on
// [0.15, 0.30] jumps 0 -> 0.99 -> 1.98 -> 1; the continuous default reads it as the ramp
// it was meant to be.
inline double fatigue_factor(double T, FactorMode mode) {
  if (mode == FactorMode::Continuous) {
    constexpr double kInvRamp = 1.0 / (kFatigueFull - kFatigueOnset);
    return std::clamp((T - kFatigueOnset) * kInvRamp, 0.0, 1.0);
  }
  if (T < kFatigueOnset) return 0.0;
  if (T <= kFatigueFull) return kPaperFactorSlope * T;
  return 1.0;
}
// 4.4: recovery factor R_F(T): recovery only for small loads; the printed 1 - 6.6 T ends at
// 0.01, not 0, at T = 0.15.
inline double recovery_factor(double T, FactorMode mode) {
  if (mode == FactorMode::Continuous) return std::clamp(1.0 - T * (1.0 / kRecoveryEnd), 0.0, 1.0);
  return T <= kRecoveryEnd ? 1.0 - kPaperFactorSlope * T : 0.0;
}
// 4.5: floating-average window W(T) = W_rest + (W_load - W_rest) clamp(T / 0.15, 0, 1):
// wide at rest (long memory for the recovery), narrow under load.
inline double averaging_window(double T, double w_rest, double w_load) {
  return w_rest + (w_load - w_rest) * std::clamp(T * (1.0 / kFatigueOnset), 0.0, 1.0);
}
// 4.6: minimum duration of recovery mdr = mht(Tbar) f (Milner 1986).
inline double minimum_duration_of_recovery(double mht_mean, double f) { return mht_mean * f; }
// 4.7: the fatigue level after a step of dt at fatigue factor Ff, recovery factor Rf,
// mht(T) = mht and mht(Tbar) = mht_mean, clamped to [0, 1].
double update_fatigue_level(double f, double dt, double Ff, double Rf, double mht, double mht_mean,
                            Integrator integrator);

namespace detail {
// Eq. (1), MODEL.md 4.2, as the fatigue update evaluates it: mht[i] = 60 exp(2.70 - 4.48
// T[i]) s for T[i] >= 0, n values, two at a time where the CPU has SSE2. The exp is a
// polynomial (2^k times a Taylor series on |r| <= ln 2 / 2) within 1 ulp of libm's, and
// the same for every T whichever path computes it, so the bank and a single half-joint
// agree bit for bit. Below e^-708 (T > 158, a torque 158 times the strength) it returns
// 60 e^-708 s instead of underflowing towards 0.
void manenica_max_holding_times(const double* T, double* mht, std::size_t n);
double manenica_max_holding_time_fast(double T);
}  // namespace detail

// ---------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------

struct FatigueParams {
  FactorMode factors = FactorMode::Continuous;
  Integrator integrator = Integrator::Exact;
  double w_rest = kDefaultWindowRest;  // s, floating-average window at rest
  double w_load = kDefaultWindowLoad;  // s, window from T >= 0.15 on
  EnduranceCurve curve;                // eq. (1) or an alternative (section 7)
  FatigueModelKind model = FatigueModelKind::Paper;
  ThreeCompartmentParams three_compartment;  // used when model == ThreeCompartment
  double bin_width = kMaxBinWidth;           // s, history resolution, in (0, 0.05]

  // Throws Error naming the field: w_rest/w_load not in (0, kMaxWindow], bin_width out of
  // [kMinBinWidth, 0.05], more than kMaxHistorySamples history samples (max window /
  // bin_width), invalid three-compartment parameters (limits.hpp).
  void validate() const;
};

// ---------------------------------------------------------------------------------------
// Per-step results
// ---------------------------------------------------------------------------------------

// MODEL.md 4.8. Everything but `fatigue` is the value the step used (st and T from the
// fatigue level at the step start, mdr = mht(Tbar) times that fatigue level); `fatigue` is
// the level after the step.
struct FatigueStepResult {
  double torque = 0.0;                  // tau, N m
  double max_strength = 0.0;            // st0, N m
  double strength = 0.0;                // st = st0 S(f), N m
  double normalized_torque = 0.0;       // T
  double mht = 0.0;                     // maximum holding time at T, s
  double fatigue_factor = 0.0;          // F_f
  double recovery_factor = 0.0;         // R_F
  double mean_normalized_torque = 0.0;  // floating average Tbar
  double window = 0.0;                  // W(T), s
  double mdr = 0.0;                     // minimum duration of recovery, s
  double fatigue = 0.0;                 // f after the step
  bool overloaded = false;              // T > 1
  bool exhausted = false;               // f >= 1
};

// Where FatigueBank::step writes its per-half-joint results; every pointer may be null
// (not wanted) or point at size() values.
struct FatigueOutputs {
  double* strength = nullptr;
  double* normalized_torque = nullptr;
  double* mht = nullptr;
  double* fatigue_factor = nullptr;
  double* recovery_factor = nullptr;
  double* mean_normalized_torque = nullptr;
  double* window = nullptr;
  double* mdr = nullptr;
  double* fatigue = nullptr;
  bool* overloaded = nullptr;
  bool* exhausted = nullptr;
};

// ---------------------------------------------------------------------------------------
// Floating average (MODEL.md 4.5)
// ---------------------------------------------------------------------------------------

namespace detail {

// The history of one half-joint: the cumulative integral I(t) of T over history time t,
// sampled on the uniform grid t_k = k h in a ring buffer (the last `capacity` samples),
// plus the exact end points of the latest step. The mean over the last W seconds is
// (I(now) - I(now - W)) / W, with I(now - W) interpolated linearly between the nearest
// knots (grid samples and the latest step start); it is exact when T is constant over the
// bin holding now - W. O(1) per step plus one ring write per grid point crossed.
struct HistoryCursor {
  double t_now = 0.0;       // history length, s
  double I_now = 0.0;       // integral of T over the history
  double t_step = 0.0;      // start of the latest step
  double I_step = 0.0;      // integral at the latest step start
  std::int64_t k_last = 0;  // index of the latest grid sample
  std::int64_t head = 0;    // ring slot of k_last
};

// The sampling grid of a history: bin width h (and 1/h, so the per-step indexing
// multiplies) and the ring size.
struct HistoryGrid {
  double bin_width = kMaxBinWidth;
  double inv_bin_width = 1.0 / kMaxBinWidth;
  std::size_t capacity = 0;  // ring slots, enough for windows up to max_window
};
HistoryGrid make_history_grid(double max_window, double bin_width);

// Appends a step of dt > 0 at constant T.
void history_append(HistoryCursor& c, double* ring, const HistoryGrid& g, double T, double dt);
// Time-weighted mean of T over the last W seconds (all of the history if it is shorter);
// 0 for an empty history. W must not exceed the max_window the grid was made for.
double history_mean(const HistoryCursor& c, const double* ring, const HistoryGrid& g, double W);

}  // namespace detail

// The floating average of one half-joint on its own (used by tests and tools).
class FloatingAverage {
 public:
  explicit FloatingAverage(double max_window, double bin_width = kMaxBinWidth);
  void append(double T, double dt);  // dt > 0, T finite
  double mean(double window) const;  // window in (0, max_window]
  double elapsed() const { return cursor_.t_now; }
  double max_window() const { return max_window_; }

 private:
  double max_window_;
  detail::HistoryGrid grid_;
  detail::HistoryCursor cursor_;
  std::vector<double> ring_;
};

// ---------------------------------------------------------------------------------------
// Many half-joints: the per-frame loop
// ---------------------------------------------------------------------------------------

// n half-joints, each with its own parameters, stored as structure of arrays. step() takes
// one frame for all of them; save()/restore() copy the entire state (fatigue levels,
// three-compartment pools and the torque histories) so a cached frame can be resumed.
class FatigueBank {
 public:
  // Everything that evolves; a plain copyable value. Its size is dominated by the
  // histories: about (max(w_rest, w_load) / bin_width + 3) doubles per half-joint (19 kB
  // with the defaults).
  struct State {
    std::vector<double> fatigue;
    std::vector<double> MA, MF, MR;  // three-compartment pools (unused by the paper model)
    std::vector<detail::HistoryCursor> history;
    std::vector<double> ring;  // all histories, half-joint i at ring_offset(i)
  };

  FatigueBank() = default;
  // Validates every entry; Error when there are more than kMaxBankHalfJoints half-joints or
  // their histories together need more than kMaxBankHistorySamples samples (limits.hpp).
  explicit FatigueBank(std::vector<FatigueParams> params);
  FatigueBank(std::size_t n, const FatigueParams& params);

  std::size_t size() const { return params_.size(); }
  const FatigueParams& params(std::size_t i) const;

  // Initial fatigue in [0, 1] (three-compartment: the pools at rest, MF = f).
  void set_fatigue(std::size_t i, double fatigue);
  void set_fatigue(const std::vector<double>& fatigue);  // size() values
  double fatigue(std::size_t i) const;
  const std::vector<double>& fatigue() const { return state_.fatigue; }
  double history_length(std::size_t i) const;  // s of history held for the average

  // One step of dt seconds (0 < dt <= kMaxStepSeconds) for all half-joints: torque[i] >= 0
  // (N m) and st0[i] > 0 (N m, strength before the fatigue decrement), size() values each.
  // All inputs are checked before any state changes; a bad one throws Error naming it
  // ("torque[3] ..."), as does a normalized torque above kMaxNormalizedTorque or a history
  // that would grow beyond kMaxSimulatedSeconds.
  void step(const double* torque, const double* st0, double dt, const FatigueOutputs& out = {});
  // The results a step of vanishing length would report, without changing any state:
  // st, T, mht, F_f, R_F, W(T), Tbar over the existing history (T itself when there is
  // none), mdr and the current fatigue. For showing the current frame, or probing a pose,
  // without copying the bank. Same checks as step().
  void evaluate(const double* torque, const double* st0, const FatigueOutputs& out) const;
  // One step of half-joint i alone (the others keep their state), with its full result.
  FatigueStepResult step_one(std::size_t i, double torque, double st0, double dt);
  // n steps of half-joint i alone, result k at index k of every wanted output. st0 and dt
  // are read with a stride (0: one value for every step). Every input is checked first
  // (names "torque[k]", "strength[k]" / "strength", "dt[k]" / "dt", and the history's room for the
  // whole series), so a bad one throws with nothing changed and the steps run unchecked;
  // only the normalized torque, which depends on the fatigue reached, is checked per step.
  // The same results as n calls of step_one().
  void step_series(std::size_t i, std::size_t n, const double* torque, const double* st0,
                   std::size_t st0_stride, const double* dt, std::size_t dt_stride,
                   const FatigueOutputs& out);

  // Fatigue 0 and empty histories.
  void reset();
  State save() const { return state_; }
  const State& state() const { return state_; }  // the live state, without a copy
  // Throws Error, with nothing changed, if the state's shape does not match this bank or a
  // value is out of range: fatigue and pools outside [0, 1] (pools summing to 1), history
  // cursors not finite or inconsistent with their grid, ring samples not finite or outside
  // [0, the history's integral].
  void restore(const State& state);

 private:
  struct Layout {
    std::size_t ring_offset;
    detail::HistoryGrid grid;
  };
  // The constants of the batched step (step_batch), one array per quantity over the
  // half-joints; set when every half-joint runs the default model (paper model, eq. 1,
  // continuous factors, exact integrator), which is what the per-frame loop runs.
  struct Batch {
    bool enabled = false;
    std::vector<double> w_rest, w_load;  // 4.5, s
  };
  // The per-frame step of the default model over all half-joints as a few passes over
  // arrays (the windows, the histories, then eq. 1 twice and 4.3-4.7), the same arithmetic
  // as advance() operation for operation.
  void step_batch(double dt, const FatigueOutputs& out);
  // Its first pass: st0 S(f) and T into scratch_st_ and scratch_T_; false if an input
  // fails a check of check_frame().
  bool strengths_of_default_model(const double* torque, const double* st0, double dt);
  // Prefetches the ring samples that step_batch's history pass reads and writes for
  // half-joint i in a step of dt with window W.
  void prefetch_history(std::size_t i, double dt, double W) const;
  // tau: the half-joint's torque; st: st0 S(f) at the step start; T: tau / st (both from
  // check_frame).
  FatigueStepResult advance(std::size_t i, double tau, double st0, double st, double T, double dt);
  FatigueStepResult evaluate_one(std::size_t i, double tau, double st0, double T) const;
  // dt > 0: also checks that every history has room for it.
  void check_frame(const double* torque, const double* st0, double dt, double* st, double* T) const;
  void check_index(std::size_t i, const char* what) const;

  std::vector<FatigueParams> params_;
  std::vector<Layout> layout_;
  State state_;
  Batch batch_;
  std::vector<double> scratch_T_;   // normalized torques of the frame in flight
  std::vector<double> scratch_st_;  // and the strengths st0 S(f)
  std::vector<double> scratch_W_;   // the windows W(T), the means Tbar (step_batch)
  std::vector<double> scratch_Tbar_;
  std::vector<double> scratch_mht_;  // mht(T) and mht(Tbar), then mdr
};

// One half-joint: a bank of one (advance(), whose results the per-frame loop's batched
// step reproduces bit for bit).
class HalfJointFatigue {
 public:
  explicit HalfJointFatigue(const FatigueParams& params = {}, double initial_fatigue = 0.0);
  FatigueStepResult step(double torque, double st0, double dt);
  // FatigueBank::step_series for this half-joint.
  void step_series(std::size_t n, const double* torque, const double* st0, std::size_t st0_stride,
                   const double* dt, std::size_t dt_stride, const FatigueOutputs& out) {
    bank_.step_series(0, n, torque, st0, st0_stride, dt, dt_stride, out);
  }
  double fatigue() const { return bank_.fatigue(0); }
  void set_fatigue(double f) { bank_.set_fatigue(0, f); }
  const FatigueParams& params() const { return bank_.params(0); }
  FatigueBank::State save() const { return bank_.save(); }
  void restore(const FatigueBank::State& s) { bank_.restore(s); }

 private:
  FatigueBank bank_;
};

// MODEL.md section 8, simulate_half_joint: one half-joint over n steps. strength and dt
// are read with a stride (0: the same value every step, 1: one value per step). Inputs are
// all checked first (names "torque[i]", "strength[i]" / "strength", "dt[i]" / "dt"); the
// outputs receive n values each.
void simulate_half_joint(std::size_t n, const double* torque, const double* strength,
                         std::size_t strength_stride, const double* dt, std::size_t dt_stride,
                         const FatigueParams& params, double initial_fatigue,
                         const FatigueOutputs& out);

}  // namespace halfjoint
