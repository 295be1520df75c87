#pragma once
// Size and range caps of the core, the ranges of the options, and the two checks that
// enforce them all: require_size and require_range (docs/RELIABILITY.md, "No crash on any
// input").
//
// Why caps at all: without them a typo (FatigueBank(10**9), bin_width = 1e-12) ends in
// std::bad_alloc deep inside a constructor, and a physically absurd value (a 1e308 kg
// bone) overflows a product into inf and then NaN torques. Every cap below is far beyond
// any body a user can mean (a blue whale is 1.5e5 kg; Jupiter's gravity is 25 m/s^2) and
// small enough that every sum the core forms stays finite: with at most kMaxBones bones,
// each at most kMaxBoneMass heavy, at most kMaxCoordinate from the origin, under at most
// kMaxGravity and kMaxForce, a torque is below 65536 x 1e6 x 1e4 x 2e6 + ... ~ 1e21 N m,
// and the squares the solvers form (~1e42) are far from DBL_MAX (1.8e308).
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <string>

#include "halfjoint/errors.hpp"

namespace halfjoint {

// ---- counts and memory ----
constexpr std::size_t kMaxBones = 65536;              // Skeleton::add_bone
constexpr std::size_t kMaxSimulationDofs = 2048;      // Simulation: n x n matrices (32 MB each)
constexpr std::size_t kMaxBankHalfJoints = 1u << 20;  // FatigueBank(n)
// History samples of one half-joint (max window / bin width) and of a whole bank: 16 MB
// and 512 MB of doubles.
constexpr std::size_t kMaxHistorySamples = 1u << 21;
constexpr std::size_t kMaxBankHistorySamples = 1u << 26;

// ---- physical ranges ----
constexpr double kMaxCoordinate = 1e6;   // m, |component| of a point (heads, tails, loads)
constexpr double kMaxBoneMass = 1e6;     // kg per bone
constexpr double kMaxComFraction = 1e3;  // |com| as a fraction of head -> tail
constexpr double kMaxForce = 1e9;        // N, |component| of an external force
constexpr double kMaxGravity = 1e4;      // m/s^2, |component| of gravity
constexpr double kMaxTaskWeight = 1e6;   // IK task weight (rows scale by its square root)
// Strength (StrengthModel): multipliers, the Anderson rows' body mass (kg) and height (m),
// and user constants (N m), so that every st0 is finite and > 0.
constexpr double kMinStrengthScale = 1e-3;
constexpr double kMaxStrengthScale = 1e3;
constexpr double kMaxBodyMass = 1000.0;
constexpr double kMaxBodyHeight = 10.0;
constexpr double kMinConstantStrength = 1e-6;
constexpr double kMaxConstantStrength = 1e7;
// s: a floating-average window (one day) and the smallest history bin. Their ratio is
// also capped by kMaxHistorySamples.
constexpr double kMaxWindow = 86400.0;
constexpr double kMinBinWidth = 1e-6;
// s: one fatigue step (the three-compartment model takes dt / max_substep substeps) and
// the simulated time of a history or a simulation (the history grid index t / bin_width
// must stay far inside a 64-bit integer: 1e9 / 1e-6 = 1e15 < 9.2e18).
constexpr double kMaxStepSeconds = 3600.0;
constexpr double kMaxSimulatedSeconds = 1e9;

// A number for a message: %.6g, so 1e-12 and 1e+12 read as such (std::to_string prints
// 0.000000 and 1000000000000.000000).
inline std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// Throws Error("<what> = <value> exceeds the limit <limit>") when value > limit.
inline void require_size(std::size_t value, std::size_t limit, const std::string& what) {
  if (value > limit) {
    throw Error(what + " = " + std::to_string(value) + " exceeds the limit " +
                std::to_string(limit));
  }
}

// An interval of the real line; an infinite end is open. Options state their range as one
// of these, so that validate() and the module's listing (halfjoint.options()) agree.
struct Range {
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  bool lower_closed = false;
  bool upper_closed = false;

  bool contains(double v) const {
    if (!std::isfinite(v)) return false;
    const bool above = lower_closed ? v >= lower : v > lower;
    const bool below = upper_closed ? v <= upper : v < upper;
    return above && below;
  }
  // "finite and > 0", "finite and >= 0" or "in [0, 1)".
  std::string text() const;
};

// (lower, inf), [lower, inf), and the bounded intervals.
constexpr Range above(double lower) {
  return {lower, std::numeric_limits<double>::infinity(), false, false};
}
constexpr Range at_least(double lower) {
  return {lower, std::numeric_limits<double>::infinity(), true, false};
}
constexpr Range closed_open(double lower, double upper) { return {lower, upper, true, false}; }
constexpr Range open_closed(double lower, double upper) { return {lower, upper, false, true}; }
constexpr Range closed(double lower, double upper) { return {lower, upper, true, true}; }

// Throws Error("<what> must be <range>, got <value>") when value is NaN, infinite or
// outside the range, e.g. "mass (kg) must be in [0, 1e+06], got -1".
void require_range(double value, const Range& range, const std::string& what);

// The same for the closed range [lo, hi] (the caps above).
inline void require_range(double value, double lo, double hi, const std::string& what) {
  require_range(value, closed(lo, hi), what);
}

// Same for every component of a small vector: |v[i]| <= limit ("<what>[1] must be ...").
template <class Vector>
void require_components(const Vector& v, double limit, const std::string& what) {
  for (int i = 0; i < static_cast<int>(v.size()); ++i) {
    if (!(v[i] >= -limit && v[i] <= limit)) {
      require_range(v[i], -limit, limit, what + "[" + std::to_string(i) + "]");
    }
  }
}

}  // namespace halfjoint
