#pragma once
// Ranges of options as values: an option states its Range once, validate() checks it with
// require_range(value, range, what) and halfjoint.options() lists it. (The numeric caps and
// require_size / require_range(value, lo, hi) of the inputs are in limits.hpp.)
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include "halfjoint/errors.hpp"

namespace halfjoint {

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

// Throws Error "<what> must be <range>, got <value>".
void require_range(double value, const Range& range, const std::string& what);

}  // namespace halfjoint
