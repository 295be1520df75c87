// The half-joint fatigue update, MODEL.md section 4 (paper eq. 1-4), and the vectorized
// bank for the per-frame loop.
#include "halfjoint/fatigue.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "halfjoint/errors.hpp"
#include "halfjoint/limits.hpp"
#include "halfjoint/strength_decrement.hpp"

// The per-half-joint helpers of FatigueBank::step run ~200 times a frame; GCC's size
// heuristics left them as calls (~15 % of a step in call overhead and spills).
#if defined(__GNUC__)
#define HALFJOINT_HOT_INLINE __attribute__((always_inline)) inline
#else
#define HALFJOINT_HOT_INLINE inline
#endif

namespace halfjoint {

namespace {

constexpr std::size_t kNoIndex = static_cast<std::size_t>(-1);

// The name of an argument, maybe with an element index ("torque[3]"). The string is only
// built when a check fails: these checks run for every half-joint of every step.
struct ArgName {
  const char* name;
  std::size_t index = kNoIndex;
  ArgName(const char* n) : name(n) {}  // NOLINT: implicit from a literal on purpose
  ArgName(const char* n, std::size_t i) : name(n), index(i) {}
  std::string str() const {
    return index == kNoIndex ? std::string(name)
                             : std::string(name) + "[" + std::to_string(index) + "]";
  }
};

void require_positive_finite(double value, const ArgName& what) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw Error(what.str() + " must be positive and finite, got " + std::to_string(value));
  }
}

void require_torque(double tau, const ArgName& what) {
  if (!std::isfinite(tau)) require_finite(tau, what.str());
  if (tau < 0.0) {
    throw Error(what.str() + " must be >= 0 (muscle torque of a half-joint), got " +
                std::to_string(tau));
  }
}

// 0 < dt <= kMaxStepSeconds (the three-compartment model takes dt / max_substep substeps).
void require_step(double dt, const ArgName& what) {
  require_positive_finite(dt, what);
  if (dt > kMaxStepSeconds) require_range(dt, 0.0, kMaxStepSeconds, what.str());
}

// The history of half-joint `i` may grow by dt: t_now + dt <= kMaxSimulatedSeconds keeps
// the grid index t / bin_width far inside a 64-bit integer.
void require_history_room(double t_now, double dt, std::size_t i) {
  if (t_now + dt > kMaxSimulatedSeconds) {
    throw Error("half-joint " + std::to_string(i) + ": the history would exceed the limit of " +
                format_number(kMaxSimulatedSeconds) + " simulated seconds (now " +
                format_number(t_now) + " s, dt " + format_number(dt) + " s)");
  }
}

// The common check of a window (FatigueParams, FloatingAverage): positive, at most
// kMaxWindow, and at most kMaxHistorySamples bins of the history grid.
void require_window(double window, double bin_width, const char* what) {
  require_positive_finite(window, what);
  if (window > kMaxWindow) require_range(window, 0.0, kMaxWindow, std::string(what) + " (s)");
  const double samples = std::ceil(window / bin_width);
  if (samples > static_cast<double>(kMaxHistorySamples)) {
    throw Error(std::string(what) + " / bin_width = " + format_number(window) + " s / " +
                format_number(bin_width) + " s needs " + format_number(samples) +
                " history samples per half-joint, more than the limit " +
                std::to_string(kMaxHistorySamples) + " (raise bin_width or shorten the window)");
  }
}

void require_bin_width(double bin_width) {
  if (!(bin_width >= kMinBinWidth && bin_width <= kMaxBinWidth)) {
    throw Error("bin_width must be in [" + format_number(kMinBinWidth) + ", " +
                format_number(kMaxBinWidth) + "] s, got " + format_number(bin_width));
  }
}

void require_fatigue_level(double f, const ArgName& what) {
  if (!std::isfinite(f) || f < 0.0 || f > 1.0) {
    throw Error(what.str() + " must be in [0, 1], got " + std::to_string(f));
  }
}

// Section 3's fatigue decrement S(f) for the paper model. The three-compartment model
// (section 7) carries its own loss of capacity (task failure when MA + MR < TL, with TL a
// fraction of the fresh strength), so applying S(f) as well would count fatigue twice.
double decrement_for(const FatigueParams& p, double f) {
  return p.model == FatigueModelKind::ThreeCompartment ? 1.0 : strength_decrement(f);
}

// 4.1 with the strength of section 3: T = tau / (st0 S(f)), checked so that a huge torque
// over a tiny strength cannot put an infinity into the history.
double checked_normalized_torque(double tau, double st0, double decrement, const ArgName& what) {
  const double T = normalized_torque(tau, st0 * decrement);
  if (!(T <= kMaxNormalizedTorque)) {
    throw Error("normalized torque of " + what.str() +
                " = torque / strength = " + format_number(T) + " exceeds the limit " +
                format_number(kMaxNormalizedTorque) + " (torque " + format_number(tau) +
                " N m, strength " + format_number(st0 * decrement) + " N m)");
  }
  return T;
}

// Stores one result at index i of every wanted output array.
inline void write_result(const FatigueOutputs& out, std::size_t i, const FatigueStepResult& r) {
  if (out.strength) out.strength[i] = r.strength;
  if (out.normalized_torque) out.normalized_torque[i] = r.normalized_torque;
  if (out.mht) out.mht[i] = r.mht;
  if (out.fatigue_factor) out.fatigue_factor[i] = r.fatigue_factor;
  if (out.recovery_factor) out.recovery_factor[i] = r.recovery_factor;
  if (out.mean_normalized_torque) out.mean_normalized_torque[i] = r.mean_normalized_torque;
  if (out.window) out.window[i] = r.window;
  if (out.mdr) out.mdr[i] = r.mdr;
  if (out.fatigue) out.fatigue[i] = r.fatigue;
  if (out.overloaded) out.overloaded[i] = r.overloaded;
  if (out.exhausted) out.exhausted[i] = r.exhausted;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Names
// ---------------------------------------------------------------------------------------

FactorMode parse_factor_mode(const std::string& name) {
  return parse_enum(kFactorModeNames, name, "factors", "mode");
}
Integrator parse_integrator(const std::string& name) {
  return parse_enum(kIntegratorNames, name, "integrator", "integrator");
}
FatigueModelKind parse_fatigue_model(const std::string& name) {
  return parse_enum(kFatigueModelNames, name, "model", "fatigue model");
}
std::string to_string(FactorMode mode) { return enum_name(kFactorModeNames, mode); }
std::string to_string(Integrator integrator) { return enum_name(kIntegratorNames, integrator); }
std::string to_string(FatigueModelKind model) { return enum_name(kFatigueModelNames, model); }

// ---------------------------------------------------------------------------------------
// Eq. (1) for many half-joints: exp as a polynomial, two lanes at a time
// ---------------------------------------------------------------------------------------

namespace {

// exp(x) = 2^k exp(r), k = round(x / ln 2) and r = x - k ln 2 with ln 2 split in two
// (fdlibm's constants: k ln2_hi is exact for |k| < 2^20, so r carries no error worth the
// name), exp(r) by its Taylor series to r^13: on |r| <= ln 2 / 2 the remainder is below
// (ln 2 / 2)^14 / 14! = 4e-18, so the result is within 1 ulp of the exact value. Adding
// 1.5 * 2^52 rounds x / ln 2 to the integer k and leaves k in the low mantissa bits, from
// which (k + 1023) << 52 is the bit pattern of 2^k. x is first raised to -708 (where 2^k
// stays a normal number). The scalar and the SSE2 versions are the same IEEE operations
// in the same order, so they give the same bits.
constexpr double kExpMinArgument = -708.0;
constexpr double kInvLn2 = 1.4426950408889634074;
constexpr double kRoundShift = 6755399441055744.0;  // 1.5 * 2^52
constexpr double kLn2Hi = 6.93147180369123816490e-01;
constexpr double kLn2Lo = 1.90821492927058770002e-10;
// 1/13!, 1/12!, ..., 1/2!, 1, 1: Horner from the highest power.
constexpr double kExpTaylor[] = {1.0 / 6227020800.0,
                                 1.0 / 479001600.0,
                                 1.0 / 39916800.0,
                                 1.0 / 3628800.0,
                                 1.0 / 362880.0,
                                 1.0 / 40320.0,
                                 1.0 / 5040.0,
                                 1.0 / 720.0,
                                 1.0 / 120.0,
                                 1.0 / 24.0,
                                 1.0 / 6.0,
                                 0.5,
                                 1.0,
                                 1.0};
constexpr std::uint64_t kExponentBias = 1023;
// Eq. (1) with T in percent, converted to seconds: 60 exp(2.70 - 0.0448 * 100 T).
constexpr double kManenicaA = 2.70;
constexpr double kManenicaB = 0.0448 * 100.0;
constexpr double kSecondsPerMinute = 60.0;

inline double exp_polynomial(double x) {
  x = std::max(x, kExpMinArgument);
  const double shifted = x * kInvLn2 + kRoundShift;
  std::uint64_t bits;
  std::memcpy(&bits, &shifted, sizeof bits);
  const double k = shifted - kRoundShift;
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;
  double p = kExpTaylor[0];
  for (std::size_t j = 1; j < std::size(kExpTaylor); ++j) p = p * r + kExpTaylor[j];
  const std::uint64_t scale_bits = (bits + kExponentBias) << 52;
  double scale;
  std::memcpy(&scale, &scale_bits, sizeof scale);
  return scale * p;
}

#if defined(__SSE2__)
inline __m128d exp_polynomial(__m128d x) {
  x = _mm_max_pd(x, _mm_set1_pd(kExpMinArgument));
  const __m128d shift = _mm_set1_pd(kRoundShift);
  const __m128d shifted = _mm_add_pd(_mm_mul_pd(x, _mm_set1_pd(kInvLn2)), shift);
  const __m128d k = _mm_sub_pd(shifted, shift);
  const __m128d r = _mm_sub_pd(_mm_sub_pd(x, _mm_mul_pd(k, _mm_set1_pd(kLn2Hi))),
                               _mm_mul_pd(k, _mm_set1_pd(kLn2Lo)));
  __m128d p = _mm_set1_pd(kExpTaylor[0]);
  for (std::size_t j = 1; j < std::size(kExpTaylor); ++j) {
    p = _mm_add_pd(_mm_mul_pd(p, r), _mm_set1_pd(kExpTaylor[j]));
  }
  const __m128i scale_bits =
      _mm_slli_epi64(_mm_add_epi64(_mm_castpd_si128(shifted),
                                   _mm_set1_epi64x(static_cast<long long>(kExponentBias))),
                     52);
  return _mm_mul_pd(_mm_castsi128_pd(scale_bits), p);
}
#endif

inline double manenica_argument(double T) { return kManenicaA - kManenicaB * T; }

}  // namespace

namespace detail {

double manenica_max_holding_time_fast(double T) {
  return kSecondsPerMinute * exp_polynomial(manenica_argument(T));
}

void manenica_max_holding_times(const double* T, double* mht, std::size_t n) {
  std::size_t i = 0;
#if defined(__SSE2__)
  const __m128d a = _mm_set1_pd(kManenicaA), b = _mm_set1_pd(kManenicaB);
  const __m128d minute = _mm_set1_pd(kSecondsPerMinute);
  for (; i + 2 <= n; i += 2) {
    const __m128d x = _mm_sub_pd(a, _mm_mul_pd(b, _mm_loadu_pd(T + i)));
    _mm_storeu_pd(mht + i, _mm_mul_pd(minute, exp_polynomial(x)));
  }
#endif
  for (; i < n; ++i) mht[i] = manenica_max_holding_time_fast(T[i]);
}

}  // namespace detail

// ---------------------------------------------------------------------------------------
// Formulas
// ---------------------------------------------------------------------------------------

namespace {

// MODEL.md 4.2 as the update evaluates it: eq. (1) by the polynomial exp above (the
// batched step's), the other curves as max_holding_time() has them.
HALFJOINT_HOT_INLINE double holding_time(const EnduranceCurve& curve, double T) {
  if (curve.kind == EnduranceCurveKind::Manenica && T >= 0.0 && T <= 1e300) {
    return detail::manenica_max_holding_time_fast(T);
  }
  return max_holding_time(curve, T);
}

// MODEL.md 4.7.
HALFJOINT_HOT_INLINE double fatigue_level_after(double f, double dt, double Ff, double Rf,
                                                double mht, double mht_mean,
                                                Integrator integrator) {
  if (integrator == Integrator::Exact) {
    // dt/mht is the share of the endurance used, dt/mdr the share of the recovery done:
    // f - dt RF f / mdr = f - dt RF / mht(Tbar), so a full rest clears f in exactly mdr.
    if (Ff > 0.0) {
      f += dt * Ff / mht;
    } else if (Rf > 0.0 && f > 0.0) {
      f -= dt * Rf / mht_mean;
    }
  } else {
    // Printed eq.: f + dt Ff / mht - dt RF / mdr with mdr = mht(Tbar) f; the recovery term
    // is 0 when f = 0 (nothing to recover), so there is no 0/0.
    const double mdr = minimum_duration_of_recovery(mht_mean, f);
    const double recovery = (f > 0.0 && Rf > 0.0) ? dt * Rf / mdr : 0.0;
    f += dt * Ff / mht - recovery;
  }
  return std::clamp(f, 0.0, 1.0);
}

}  // namespace

double update_fatigue_level(double f, double dt, double Ff, double Rf, double mht, double mht_mean,
                            Integrator integrator) {
  return fatigue_level_after(f, dt, Ff, Rf, mht, mht_mean, integrator);
}

void FatigueParams::validate() const {
  require_bin_width(bin_width);
  require_window(w_rest, bin_width, "w_rest");
  require_window(w_load, bin_width, "w_load");
  if (model == FatigueModelKind::ThreeCompartment) three_compartment.validate();
}

// ---------------------------------------------------------------------------------------
// Floating average: ring buffer of the cumulative integral on a uniform grid
// ---------------------------------------------------------------------------------------

namespace detail {

namespace {

// Ring slot of grid sample k (k_last - k < capacity guaranteed by make_history_grid).
inline std::size_t slot_of(const HistoryCursor& c, std::int64_t k, const HistoryGrid& g) {
  std::int64_t s = c.head - (c.k_last - k);
  if (s < 0) s += static_cast<std::int64_t>(g.capacity);
  return static_cast<std::size_t>(s);
}

// Index of the grid sample at or before t >= 0: floor(t / h), by truncation (t is never
// negative here, and a cast avoids a libm call per step). Append and mean use this same
// expression, so they agree on every boundary.
inline std::int64_t grid_index(double t, const HistoryGrid& g) {
  return static_cast<std::int64_t>(t * g.inv_bin_width);
}

}  // namespace

HistoryGrid make_history_grid(double max_window, double bin_width) {
  HistoryGrid g;
  g.bin_width = bin_width;
  g.inv_bin_width = 1.0 / bin_width;
  // now - W falls at most max_window / h + 1 grid samples back; +2 for round-off.
  g.capacity = static_cast<std::size_t>(std::ceil(max_window / bin_width)) + 3;
  return g;
}

namespace {

HALFJOINT_HOT_INLINE void append_to_history(HistoryCursor& c, double* ring, const HistoryGrid& g,
                                            double T, double dt) {
  const std::size_t capacity = g.capacity;
  const double bin_width = g.bin_width;
  const double t0 = c.t_now;
  const double I0 = c.I_now;
  const double t1 = t0 + dt;
  // A step below the history's time resolution (t0 + dt rounds to t0) adds nothing it
  // could hold: the previous step stays the latest, so that the mean over a window
  // shorter than that step is its T, not 0 / 0.
  if (!(t1 > t0)) return;
  const auto k_end = grid_index(t1, g);
  std::int64_t k = c.k_last + 1;
  if (k_end - c.k_last > static_cast<std::int64_t>(capacity)) {
    // A step longer than the whole ring: only the last `capacity` samples survive.
    const std::int64_t skip = k_end - static_cast<std::int64_t>(capacity) + 1 - k;
    c.head = (c.head + skip) % static_cast<std::int64_t>(capacity);
    k += skip;
  }
  const auto cap = static_cast<std::int64_t>(capacity);
  for (; k <= k_end; ++k) {
    if (++c.head == cap) c.head = 0;
    // T is constant over the step, so I is linear in it: exact at every grid point.
    ring[c.head] = I0 + T * (static_cast<double>(k) * bin_width - t0);
  }
  c.k_last = std::max(c.k_last, k_end);
  c.t_step = t0;
  c.I_step = I0;
  c.t_now = t1;
  c.I_now = I0 + T * dt;
}

HALFJOINT_HOT_INLINE double mean_of_history(const HistoryCursor& c, const double* ring,
                                            const HistoryGrid& g, double W) {
  const double bin_width = g.bin_width;
  if (c.t_now <= 0.0) return 0.0;
  // MODEL.md 4.5: only history that exists counts.
  if (W >= c.t_now) return c.I_now / c.t_now;
  const double s = c.t_now - W;
  // Knots bracketing s: the latest step (exact, T constant on it), else grid samples or
  // the grid sample before the latest step start.
  double tl, Il, Ir;
  if (s >= c.t_step) {
    return (c.I_now - c.I_step) / (c.t_now - c.t_step);
  }
  const std::int64_t k = std::min(grid_index(s, g), c.k_last);
  tl = static_cast<double>(k) * bin_width;
  Il = ring[slot_of(c, k, g)];
  const double t_next = static_cast<double>(k + 1) * bin_width;
  double weight;  // (s - tl) / (tr - tl)
  if (k + 1 <= c.k_last && t_next <= c.t_step) {
    Ir = ring[slot_of(c, k + 1, g)];
    weight = (s - tl) * g.inv_bin_width;  // tr - tl = h
  } else {
    Ir = c.I_step;
    weight = (s - tl) / (c.t_step - tl);
  }
  const double I_s = Il + (Ir - Il) * weight;
  return (c.I_now - I_s) / W;
}

}  // namespace

void history_append(HistoryCursor& c, double* ring, const HistoryGrid& g, double T, double dt) {
  append_to_history(c, ring, g, T, dt);
}

double history_mean(const HistoryCursor& c, const double* ring, const HistoryGrid& g, double W) {
  return mean_of_history(c, ring, g, W);
}

}  // namespace detail

FloatingAverage::FloatingAverage(double max_window, double bin_width) : max_window_(max_window) {
  require_bin_width(bin_width);
  require_window(max_window, bin_width, "max_window");
  grid_ = detail::make_history_grid(max_window, bin_width);
  ring_.assign(grid_.capacity, 0.0);
}

void FloatingAverage::append(double T, double dt) {
  require_range(T, -kMaxNormalizedTorque, kMaxNormalizedTorque, "T");
  require_step(dt, "dt");
  require_history_room(cursor_.t_now, dt, 0);
  detail::history_append(cursor_, ring_.data(), grid_, T, dt);
}

double FloatingAverage::mean(double window) const {
  require_positive_finite(window, "window");
  if (window > max_window_) {
    throw Error("window must be <= max_window (" + std::to_string(max_window_) + " s), got " +
                std::to_string(window));
  }
  return detail::history_mean(cursor_, ring_.data(), grid_, window);
}

// ---------------------------------------------------------------------------------------
// FatigueBank
// ---------------------------------------------------------------------------------------

namespace {

// Checked before the parameter vector is allocated: FatigueBank(10**9) must be an Error
// naming n, not std::bad_alloc.
std::size_t checked_bank_size(std::size_t n) {
  require_size(n, kMaxBankHalfJoints, "FatigueBank: n (half-joints)");
  return n;
}

}  // namespace

FatigueBank::FatigueBank(std::size_t n, const FatigueParams& params)
    : FatigueBank(std::vector<FatigueParams>(checked_bank_size(n), params)) {}

FatigueBank::FatigueBank(std::vector<FatigueParams> params) : params_(std::move(params)) {
  const std::size_t n = checked_bank_size(params_.size());
  std::vector<Layout> layout(n);
  std::size_t offset = 0;
  for (std::size_t i = 0; i < n; ++i) {
    try {
      params_[i].validate();
    } catch (const Error& e) {
      throw Error("FatigueBank: half-joint " + std::to_string(i) + ": " + e.what());
    }
    const double max_window = std::max(params_[i].w_rest, params_[i].w_load);
    layout[i] = {offset, detail::make_history_grid(max_window, params_[i].bin_width)};
    offset += layout[i].grid.capacity;
    if (offset > kMaxBankHistorySamples) {
      throw Error("FatigueBank: the histories of " + std::to_string(n) +
                  " half-joints need more than the limit of " +
                  std::to_string(kMaxBankHistorySamples) + " samples (" +
                  std::to_string(layout[i].grid.capacity) +
                  " per half-joint here: shorten w_rest/w_load or raise bin_width)");
    }
  }
  layout_ = std::move(layout);
  state_.ring.assign(offset, 0.0);
  // The batched step takes the default model only; anything else runs advance() per
  // half-joint.
  const auto is_default_model = [](const FatigueParams& p) {
    return p.model == FatigueModelKind::Paper && p.curve.kind == EnduranceCurveKind::Manenica &&
           p.factors == FactorMode::Continuous && p.integrator == Integrator::Exact;
  };
  batch_.enabled = std::all_of(params_.begin(), params_.end(), is_default_model);
  if (batch_.enabled) {
    batch_.w_rest.resize(n);
    batch_.w_load.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      batch_.w_rest[i] = params_[i].w_rest;
      batch_.w_load[i] = params_[i].w_load;
    }
  }
  reset();
}

const FatigueParams& FatigueBank::params(std::size_t i) const {
  check_index(i, "params");
  return params_[i];
}

void FatigueBank::check_index(std::size_t i, const char* what) const {
  if (i >= size()) {
    throw Error(std::string(what) + ": half-joint index " + std::to_string(i) +
                " out of range (bank of " + std::to_string(size()) + ")");
  }
}

void FatigueBank::reset() {
  const std::size_t n = size();
  state_.fatigue.assign(n, 0.0);
  state_.MA.assign(n, 0.0);
  state_.MF.assign(n, 0.0);
  state_.MR.assign(n, 1.0);
  state_.history.assign(n, detail::HistoryCursor{});
  // Grid sample k = 0 at t = 0 holds I = 0: the ring must start from zeros.
  std::fill(state_.ring.begin(), state_.ring.end(), 0.0);
}

void FatigueBank::set_fatigue(std::size_t i, double fatigue) {
  check_index(i, "set_fatigue");
  require_fatigue_level(fatigue, "fatigue");
  state_.fatigue[i] = fatigue;
  const ThreeCompartmentState s = three_compartment_state_at_rest(fatigue);
  state_.MA[i] = s.MA;
  state_.MF[i] = s.MF;
  state_.MR[i] = s.MR;
}

void FatigueBank::set_fatigue(const std::vector<double>& fatigue) {
  if (fatigue.size() != size()) {
    throw Error("fatigue has " + std::to_string(fatigue.size()) + " values but the bank has " +
                std::to_string(size()) + " half-joints");
  }
  for (std::size_t i = 0; i < size(); ++i) require_fatigue_level(fatigue[i], {"fatigue", i});
  for (std::size_t i = 0; i < size(); ++i) set_fatigue(i, fatigue[i]);
}

double FatigueBank::fatigue(std::size_t i) const {
  check_index(i, "fatigue");
  return state_.fatigue[i];
}

double FatigueBank::history_length(std::size_t i) const {
  check_index(i, "history_length");
  return state_.history[i].t_now;
}

void FatigueBank::restore(const State& s) {
  const std::size_t n = size();
  if (s.fatigue.size() != n || s.MA.size() != n || s.MF.size() != n || s.MR.size() != n ||
      s.history.size() != n || s.ring.size() != state_.ring.size()) {
    throw Error("restore: the saved state does not match this bank (" + std::to_string(n) +
                " half-joints, " + std::to_string(state_.ring.size()) + " history samples)");
  }
  // Every value is range-checked as set_fatigue() checks a fatigue level, so that a
  // hand-made or damaged state cannot put 7.0 into a fatigue level or a NaN into a mean.
  for (std::size_t i = 0; i < n; ++i) {
    require_fatigue_level(s.fatigue[i], {"fatigue", i});
    require_fatigue_level(s.MA[i], {"MA", i});
    require_fatigue_level(s.MF[i], {"MF", i});
    require_fatigue_level(s.MR[i], {"MR", i});
    // The pools are fractions of one motor-unit pool (MODEL.md 7): MA + MF + MR = 1, kept
    // to round-off by the update.
    if (std::abs(s.MA[i] + s.MF[i] + s.MR[i] - 1.0) > 1e-9) {
      throw Error("restore: MA + MF + MR of half-joint " + std::to_string(i) + " must be 1, got " +
                  format_number(s.MA[i] + s.MF[i] + s.MR[i]));
    }
    const detail::HistoryCursor& c = s.history[i];
    const detail::HistoryGrid& g = layout_[i].grid;
    const std::string who = "restore: history[" + std::to_string(i) + "]";
    require_range(c.t_now, 0.0, kMaxSimulatedSeconds, who + ".t_now");
    require_range(c.t_step, 0.0, c.t_now, who + ".t_step");
    // T >= 0, so the integral grows with the history and is at most kMaxNormalizedTorque
    // per second of it.
    require_range(c.I_now, 0.0, kMaxNormalizedTorque * c.t_now, who + ".I_now");
    require_range(c.I_step, 0.0, c.I_now, who + ".I_step");
    // The latest grid sample is the one at or before t_now (history_append), and the ring
    // slot of it is inside the ring: both are what history_mean indexes with.
    const std::int64_t k_expected = static_cast<std::int64_t>(c.t_now * g.inv_bin_width);
    if (c.k_last != k_expected || c.head < 0 || c.head >= static_cast<std::int64_t>(g.capacity)) {
      throw Error(who + ": grid sample " + std::to_string(c.k_last) + " at ring slot " +
                  std::to_string(c.head) + " does not fit a history of " + format_number(c.t_now) +
                  " s (sample " + std::to_string(k_expected) + ", " + std::to_string(g.capacity) +
                  " slots)");
    }
    // Ring samples are values of the integral at earlier times: in [0, I_now] up to
    // round-off. One pass with a flag and no branch keeps this loop at memory speed.
    const double* ring = s.ring.data() + layout_[i].ring_offset;
    const double slack = 1e-9 * (1.0 + c.I_now);
    const double lo = -slack, hi = c.I_now + slack;
    bool bad = false;
    for (std::size_t k = 0; k < g.capacity; ++k) bad |= !(ring[k] >= lo && ring[k] <= hi);
    if (bad) {
      for (std::size_t k = 0; k < g.capacity; ++k) {
        require_range(ring[k], lo, hi, who + " sample " + std::to_string(k));
      }
    }
  }
  state_ = s;
}

// One half-joint, one step: MODEL.md 4.1-4.8 (or the section 7 three-compartment model).
// Inputs are already checked.
HALFJOINT_HOT_INLINE FatigueStepResult FatigueBank::advance(std::size_t i, double tau, double st0,
                                                            double st, double T, double dt) {
  const FatigueParams& p = params_[i];
  const Layout& L = layout_[i];
  const double f0 = state_.fatigue[i];
  FatigueStepResult r;
  r.torque = tau;
  r.max_strength = st0;
  r.strength = st;          // section 3, st0 S(f) with f at the step start, from the caller's check
  r.normalized_torque = T;  // 4.1, tau / st, computed by the caller while checking it
  r.mht = holding_time(p.curve, T);                    // 4.2
  r.fatigue_factor = fatigue_factor(T, p.factors);     // 4.3
  r.recovery_factor = recovery_factor(T, p.factors);   // 4.4
  r.window = averaging_window(T, p.w_rest, p.w_load);  // 4.5, window of the current T
  double* ring = state_.ring.data() + L.ring_offset;
  detail::HistoryCursor& h = state_.history[i];
  // The current step belongs to the average: append first, then take the mean.
  detail::append_to_history(h, ring, L.grid, T, dt);
  r.mean_normalized_torque = detail::mean_of_history(h, ring, L.grid, r.window);
  // Tbar is a mean of T >= 0; max() only removes round-off below zero. With nothing to
  // recover (f = 0) mdr is 0 whatever mht(Tbar) is, and no update uses it: skip the exp.
  const double mht_mean =
      f0 > 0.0 ? holding_time(p.curve, std::max(r.mean_normalized_torque, 0.0)) : 0.0;
  r.mdr = minimum_duration_of_recovery(mht_mean, f0);  // 4.6
  if (p.model == FatigueModelKind::Paper) {
    r.fatigue = fatigue_level_after(f0, dt, r.fatigue_factor, r.recovery_factor, r.mht, mht_mean,
                                    p.integrator);  // 4.7
  } else {
    // Section 7: the target load of the three-compartment model is the normalized torque.
    ThreeCompartmentState s{state_.MA[i], state_.MF[i], state_.MR[i]};
    advance_three_compartment(s, T, dt, p.three_compartment);
    state_.MA[i] = s.MA;
    state_.MF[i] = s.MF;
    state_.MR[i] = s.MR;
    r.fatigue = three_compartment_fatigue_level(s, T);
  }
  state_.fatigue[i] = r.fatigue;
  r.overloaded = T > 1.0;
  r.exhausted = r.fatigue >= 1.0;
  return r;
}

// Checks a frame of inputs and computes the strengths st[i] = st0[i] S(f) (section 3) and
// the normalized torques T[i] (MODEL.md 4.1). Valid inputs take one combined test per
// half-joint; anything else goes through the named checks, which throw the error.
void FatigueBank::check_frame(const double* torque, const double* st0, double dt, double* st,
                              double* T) const {
  constexpr double kFiniteMax = std::numeric_limits<double>::max();
  // dt = 0 (evaluate) adds no history; the default model (batch_) needs no look at the
  // parameters for S(f).
  // Below the threshold S(f) is 1 whatever the division in it gives, so the default model
  // skips that division there (most half-joints, most of the time).
  const double grow = dt > 0.0 ? dt : 0.0;
  const bool paper_only = batch_.enabled;
  const std::size_t n = size();
  for (std::size_t i = 0; i < n; ++i) {
    const double tau = torque[i], s0 = st0[i];
    const double f = state_.fatigue[i];
    const double decrement = !paper_only                   ? decrement_for(params_[i], f)
                             : f <= kStrengthLossThreshold ? 1.0
                                                           : strength_decrement(f);
    st[i] = s0 * decrement;
    T[i] = normalized_torque(tau, st[i]);
    const bool room = !(state_.history[i].t_now + grow > kMaxSimulatedSeconds);
    if (room && tau >= 0.0 && tau <= kFiniteMax && s0 > 0.0 && s0 <= kFiniteMax &&
        T[i] <= kMaxNormalizedTorque) {
      continue;
    }
    if (dt > 0.0) require_history_room(state_.history[i].t_now, dt, i);
    require_torque(tau, {"torque", i});
    require_positive_finite(s0, {"st0", i});
    T[i] = checked_normalized_torque(tau, s0, decrement, {"half-joint", i});
  }
}

void FatigueBank::step(const double* torque, const double* st0, double dt,
                       const FatigueOutputs& out) {
  require_step(dt, "dt");
  const std::size_t n = size();
  scratch_T_.resize(n);
  scratch_st_.resize(n);
  // Pass 1: check everything before touching the state, so a bad frame leaves the bank as
  // it was, computing the strengths and normalized torques on the way. (Software
  // prefetching of the history samples was tried here and measured no faster.)
  if (batch_.enabled) {
    // A bad input makes check_frame() throw the error naming it.
    if (!strengths_of_default_model(torque, st0, dt)) {
      check_frame(torque, st0, dt, scratch_st_.data(), scratch_T_.data());
    }
    step_batch(dt, out);
    return;
  }
  check_frame(torque, st0, dt, scratch_st_.data(), scratch_T_.data());
  // Pass 2: the update.
  for (std::size_t i = 0; i < n; ++i) {
    write_result(out, i, advance(i, torque[i], st0[i], scratch_st_[i], scratch_T_[i], dt));
  }
}

#if defined(__SSE2__)
namespace {

// std::clamp(v, lo, hi) = (v < lo) ? lo : (hi < v) ? hi : v in both lanes: maxpd(a, b) is
// (a > b) ? a : b and minpd(a, b) is (a < b) ? a : b, so this is the same choice.
inline __m128d clamp_lanes(__m128d v, double lo, double hi) {
  return _mm_min_pd(_mm_set1_pd(hi), _mm_max_pd(_mm_set1_pd(lo), v));
}
// mask ? a : b lane by lane (mask all ones or all zeros, from a comparison).
inline __m128d select_lanes(__m128d mask, __m128d a, __m128d b) {
  return _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b));
}

}  // namespace
#endif

// check_frame() for the default model as a branch-free pass: st = st0 S(f) (section 3) and
// T = tau / st (4.1) into the scratch arrays; false if any input fails a check (the caller
// then runs check_frame(), which names it). The SSE2 lanes are the scalar formulas
// operation for operation.
bool FatigueBank::strengths_of_default_model(const double* torque, const double* st0, double dt) {
  constexpr double kFiniteMax = std::numeric_limits<double>::max();
  constexpr double kLossSpan = 1.0 - kStrengthLossThreshold;
  const std::size_t n = size();
  const double* f = state_.fatigue.data();
  const detail::HistoryCursor* history = state_.history.data();
  double* st = scratch_st_.data();
  double* T = scratch_T_.data();
  std::size_t i = 0;
  bool ok = true;
#if defined(__SSE2__)
  __m128d good = _mm_castsi128_pd(_mm_set1_epi32(-1));
  const __m128d zero = _mm_setzero_pd(), finite_max = _mm_set1_pd(kFiniteMax);
  for (; i + 2 <= n; i += 2) {
    const __m128d tau = _mm_loadu_pd(torque + i), s0 = _mm_loadu_pd(st0 + i);
    const __m128d x =
        _mm_div_pd(_mm_sub_pd(_mm_loadu_pd(f + i), _mm_set1_pd(kStrengthLossThreshold)),
                   _mm_set1_pd(kLossSpan));
    const __m128d decrement = _mm_sub_pd(
        _mm_set1_pd(1.0), _mm_mul_pd(_mm_set1_pd(kStrengthLossAmount), clamp_lanes(x, 0.0, 1.0)));
    const __m128d s = _mm_mul_pd(s0, decrement);
    const __m128d t = _mm_div_pd(tau, s);
    _mm_storeu_pd(st + i, s);
    _mm_storeu_pd(T + i, t);
    const __m128d t_now = _mm_set_pd(history[i + 1].t_now, history[i].t_now);
    __m128d m =
        _mm_cmpngt_pd(_mm_add_pd(t_now, _mm_set1_pd(dt)), _mm_set1_pd(kMaxSimulatedSeconds));
    m = _mm_and_pd(m, _mm_and_pd(_mm_cmpge_pd(tau, zero), _mm_cmple_pd(tau, finite_max)));
    m = _mm_and_pd(m, _mm_and_pd(_mm_cmpgt_pd(s0, zero), _mm_cmple_pd(s0, finite_max)));
    m = _mm_and_pd(m, _mm_cmple_pd(t, _mm_set1_pd(kMaxNormalizedTorque)));
    good = _mm_and_pd(good, m);
  }
  ok = _mm_movemask_pd(good) == 3;
#endif
  for (; i < n; ++i) {
    st[i] = st0[i] * strength_decrement(f[i]);
    T[i] = normalized_torque(torque[i], st[i]);
    ok = ok && !(history[i].t_now + dt > kMaxSimulatedSeconds) && torque[i] >= 0.0 &&
         torque[i] <= kFiniteMax && st0[i] > 0.0 && st0[i] <= kFiniteMax &&
         T[i] <= kMaxNormalizedTorque;
  }
  return ok;
}

// The ring samples the history pass of half-joint i will touch: the slot after the latest
// grid sample (the append writes it) and the one at or before now - W (the mean reads it).
// Each is a cache line of its own in a 19 kB ring, and 200 interleaved rings are more
// streams than the hardware prefetcher follows. A prefetch never faults, so a slot guessed
// from a step that will not cross a grid point costs nothing but the load.
void FatigueBank::prefetch_history(std::size_t i, double dt, double W) const {
#if defined(__GNUC__)
  const detail::HistoryCursor& c = state_.history[i];
  const Layout& L = layout_[i];
  const double* ring = state_.ring.data() + L.ring_offset;
  __builtin_prefetch(ring + c.head + 1, 1);
  const double s = c.t_now + dt - W;
  if (s > 0.0) {
    const std::int64_t k = std::min(detail::grid_index(s, L.grid), c.k_last);
    if (c.k_last - k < static_cast<std::int64_t>(L.grid.capacity)) {
      __builtin_prefetch(ring + detail::slot_of(c, k, L.grid), 0);
    }
  }
#else
  (void)i, (void)dt, (void)W;
#endif
}

// advance() for every half-joint of the default model, pass by pass: the same formulas as
// there (the SSE2 lanes too, operation for operation), so the results are bit for bit
// those of step_one().
void FatigueBank::step_batch(double dt, const FatigueOutputs& out) {
  const std::size_t n = size();
  scratch_W_.resize(n);
  scratch_Tbar_.resize(n);
  scratch_mht_.resize(2 * n);
  const double* T = scratch_T_.data();
  double* W = scratch_W_.data();
  double* Tbar = scratch_Tbar_.data();
  double* mht = scratch_mht_.data();  // mht(T), then mht(Tbar)
  double* mht_mean = mht + n;
  const double* w_rest = batch_.w_rest.data();
  const double* w_load = batch_.w_load.data();
  // 4.5: the window of the current T.
  std::size_t i = 0;
#if defined(__SSE2__)
  for (; i + 2 <= n; i += 2) {
    const __m128d rest = _mm_loadu_pd(w_rest + i);
    const __m128d share =
        clamp_lanes(_mm_mul_pd(_mm_loadu_pd(T + i), _mm_set1_pd(1.0 / kFatigueOnset)), 0.0, 1.0);
    _mm_storeu_pd(W + i,
                  _mm_add_pd(rest, _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(w_load + i), rest), share)));
  }
#endif
  for (; i < n; ++i) W[i] = averaging_window(T[i], w_rest[i], w_load[i]);
  // The histories: the current step belongs to the average, so append first, then the
  // mean over W. Tbar is a mean of T >= 0; max() only removes round-off below zero.
  double* ring = state_.ring.data();
  constexpr std::size_t kAhead = 8;  // half-joints between a prefetch and its use
  for (i = 0; i < n; ++i) {
    if (i + kAhead < n) prefetch_history(i + kAhead, dt, W[i + kAhead]);
    const Layout& L = layout_[i];
    detail::HistoryCursor& h = state_.history[i];
    detail::append_to_history(h, ring + L.ring_offset, L.grid, T[i], dt);
    Tbar[i] = detail::mean_of_history(h, ring + L.ring_offset, L.grid, W[i]);
    mht_mean[i] = std::max(Tbar[i], 0.0);
  }
  // 4.2: eq. (1) at T and at Tbar.
  detail::manenica_max_holding_times(T, mht, n);
  detail::manenica_max_holding_times(mht_mean, mht_mean, n);
  // 4.3, 4.4, 4.6, 4.7 (fatigue_level_after, the exact integrator); with f = 0 nothing uses
  // mht(Tbar) and mdr is 0. mht_mean becomes mdr.
  double* fatigue = state_.fatigue.data();
  constexpr double kInvRamp = 1.0 / (kFatigueFull - kFatigueOnset);
  i = 0;
#if defined(__SSE2__)
  const __m128d zero = _mm_setzero_pd(), step = _mm_set1_pd(dt);
  for (; i + 2 <= n; i += 2) {
    const __m128d f0 = _mm_loadu_pd(fatigue + i), t = _mm_loadu_pd(T + i);
    const __m128d Ff = clamp_lanes(
        _mm_mul_pd(_mm_sub_pd(t, _mm_set1_pd(kFatigueOnset)), _mm_set1_pd(kInvRamp)), 0.0, 1.0);
    const __m128d Rf = clamp_lanes(
        _mm_sub_pd(_mm_set1_pd(1.0), _mm_mul_pd(t, _mm_set1_pd(1.0 / kRecoveryEnd))), 0.0, 1.0);
    const __m128d has_f = _mm_cmpgt_pd(f0, zero);
    const __m128d mht_Tbar = _mm_and_pd(has_f, _mm_loadu_pd(mht_mean + i));
    const __m128d loaded = _mm_add_pd(f0, _mm_div_pd(_mm_mul_pd(step, Ff), _mm_loadu_pd(mht + i)));
    const __m128d resting = _mm_sub_pd(f0, _mm_div_pd(_mm_mul_pd(step, Rf), mht_Tbar));
    const __m128d recovers = _mm_and_pd(_mm_cmpgt_pd(Rf, zero), has_f);
    const __m128d f =
        select_lanes(_mm_cmpgt_pd(Ff, zero), loaded, select_lanes(recovers, resting, f0));
    _mm_storeu_pd(fatigue + i, clamp_lanes(f, 0.0, 1.0));
    _mm_storeu_pd(mht_mean + i, _mm_mul_pd(mht_Tbar, f0));
  }
#endif
  for (; i < n; ++i) {
    const double f0 = fatigue[i];
    const double mht_Tbar = f0 > 0.0 ? mht_mean[i] : 0.0;
    fatigue[i] = fatigue_level_after(f0, dt, fatigue_factor(T[i], FactorMode::Continuous),
                                     recovery_factor(T[i], FactorMode::Continuous), mht[i],
                                     mht_Tbar, Integrator::Exact);
    mht_mean[i] = minimum_duration_of_recovery(mht_Tbar, f0);
  }
  const auto copy_out = [n](const double* from, double* to) {
    if (to) std::copy(from, from + n, to);
  };
  copy_out(scratch_st_.data(), out.strength);
  copy_out(T, out.normalized_torque);
  copy_out(mht, out.mht);
  copy_out(Tbar, out.mean_normalized_torque);
  copy_out(W, out.window);
  copy_out(mht_mean, out.mdr);
  copy_out(fatigue, out.fatigue);
  // The factors and flags only when wanted (the per-frame loop of the add-on wants them).
  for (i = 0; i < n; ++i) {
    if (out.fatigue_factor) out.fatigue_factor[i] = fatigue_factor(T[i], FactorMode::Continuous);
    if (out.recovery_factor) out.recovery_factor[i] = recovery_factor(T[i], FactorMode::Continuous);
    if (out.overloaded) out.overloaded[i] = T[i] > 1.0;
    if (out.exhausted) out.exhausted[i] = fatigue[i] >= 1.0;
  }
}

// What advance() would report for a step of vanishing length, MODEL.md 4.1-4.6.
FatigueStepResult FatigueBank::evaluate_one(std::size_t i, double tau, double st0, double T) const {
  const FatigueParams& p = params_[i];
  const Layout& L = layout_[i];
  const detail::HistoryCursor& h = state_.history[i];
  FatigueStepResult r;
  r.torque = tau;
  r.max_strength = st0;
  r.strength = st0 * decrement_for(p, state_.fatigue[i]);
  r.normalized_torque = T;
  r.mht = holding_time(p.curve, T);
  r.fatigue_factor = fatigue_factor(T, p.factors);
  r.recovery_factor = recovery_factor(T, p.factors);
  r.window = averaging_window(T, p.w_rest, p.w_load);
  // A step of length 0 adds nothing to the history; with no history the mean is T.
  r.mean_normalized_torque = h.t_now > 0.0
                                 ? detail::history_mean(h, state_.ring.data() + L.ring_offset,
                                                        L.grid, std::min(r.window, h.t_now))
                                 : T;
  const double mht_mean = holding_time(p.curve, std::max(r.mean_normalized_torque, 0.0));
  r.mdr = minimum_duration_of_recovery(mht_mean, state_.fatigue[i]);
  r.fatigue = state_.fatigue[i];
  if (p.model == FatigueModelKind::ThreeCompartment) {
    // The three-compartment fatigue level depends on the target load at once (section 7).
    r.fatigue = three_compartment_fatigue_level({state_.MA[i], state_.MF[i], state_.MR[i]}, T);
  }
  r.overloaded = T > 1.0;
  r.exhausted = r.fatigue >= 1.0;
  return r;
}

void FatigueBank::evaluate(const double* torque, const double* st0,
                           const FatigueOutputs& out) const {
  std::vector<double> T(size()), st(size());
  check_frame(torque, st0, 0.0, st.data(), T.data());
  for (std::size_t i = 0; i < size(); ++i)
    write_result(out, i, evaluate_one(i, torque[i], st0[i], T[i]));
}

FatigueStepResult FatigueBank::step_one(std::size_t i, double torque, double st0, double dt) {
  check_index(i, "step_one");
  require_step(dt, "dt");
  require_history_room(state_.history[i].t_now, dt, i);
  require_torque(torque, "torque");
  require_positive_finite(st0, "st0");
  const double decrement = decrement_for(params_[i], state_.fatigue[i]);
  const double T = checked_normalized_torque(torque, st0, decrement, "the half-joint");
  return advance(i, torque, st0, st0 * decrement, T, dt);
}

void FatigueBank::step_series(std::size_t i, std::size_t n, const double* torque, const double* st0,
                              std::size_t st0_stride, const double* dt, std::size_t dt_stride,
                              const FatigueOutputs& out) {
  check_index(i, "step_series");
  // All inputs first, with the names the caller used.
  for (std::size_t k = 0; k < n; ++k) require_torque(torque[k], {"torque", k});
  const std::size_t n_st0 = st0_stride == 0 ? std::min<std::size_t>(n, 1) : n;
  for (std::size_t k = 0; k < n_st0; ++k) {
    require_positive_finite(st0[k * st0_stride],
                            st0_stride == 0 ? ArgName("strength") : ArgName("strength", k));
  }
  const std::size_t n_dt = dt_stride == 0 ? std::min<std::size_t>(n, 1) : n;
  for (std::size_t k = 0; k < n_dt; ++k) {
    require_step(dt[k * dt_stride], dt_stride == 0 ? ArgName("dt") : ArgName("dt", k));
  }
  // The whole series must fit the history (checked up front, not after n / 2 steps). The
  // history's clock adds the same steps in the same order, so no partial sum exceeds this.
  const double start = state_.history[i].t_now;
  double end = start;
  for (std::size_t k = 0; k < n; ++k) end += dt[k * dt_stride];
  if (end > kMaxSimulatedSeconds) {
    throw Error("half-joint " + std::to_string(i) + ": the history would exceed the limit of " +
                format_number(kMaxSimulatedSeconds) + " simulated seconds (now " +
                format_number(start) + " s, the " + std::to_string(n) + " steps end at " +
                format_number(end) + " s)");
  }
  for (std::size_t k = 0; k < n; ++k) {
    const double s0 = st0[k * st0_stride];
    const double decrement = decrement_for(params_[i], state_.fatigue[i]);
    const double T = checked_normalized_torque(torque[k], s0, decrement, "the half-joint");
    write_result(out, k, advance(i, torque[k], s0, s0 * decrement, T, dt[k * dt_stride]));
  }
}

// ---------------------------------------------------------------------------------------
// One half-joint
// ---------------------------------------------------------------------------------------

HalfJointFatigue::HalfJointFatigue(const FatigueParams& params, double initial_fatigue)
    : bank_(1, params) {
  bank_.set_fatigue(0, initial_fatigue);
}

FatigueStepResult HalfJointFatigue::step(double torque, double st0, double dt) {
  return bank_.step_one(0, torque, st0, dt);
}

void simulate_half_joint(std::size_t n, const double* torque, const double* strength,
                         std::size_t strength_stride, const double* dt, std::size_t dt_stride,
                         const FatigueParams& params, double initial_fatigue,
                         const FatigueOutputs& out) {
  params.validate();
  require_fatigue_level(initial_fatigue, "initial_fatigue");
  HalfJointFatigue joint(params, initial_fatigue);
  joint.step_series(n, torque, strength, strength_stride, dt, dt_stride, out);
}

}  // namespace halfjoint
