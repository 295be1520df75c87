#pragma once
// The checks inputs of the core go through, one helper per kind, so that every message
// has the same shape and names the value at fault: require_range for a number's range,
// require_size for an array's length (require_finite lives in errors.hpp).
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

// Throws Error "<what>: expected <expected> values, got <size>".
void require_size(std::size_t size, std::size_t expected, const std::string& what);

}  // namespace halfjoint
