#pragma once
// One exception type for every bad input the core rejects. It derives from
// std::invalid_argument so pybind11 turns it into a Python ValueError without any
// binding code; messages always name the bone, argument or file at fault.
#include <cmath>
#include <stdexcept>
#include <string>

namespace halfjoint {

class Error : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws Error("<what> must be finite, got <value>") when value is NaN or infinite.
inline void require_finite(double value, const std::string& what) {
  if (!std::isfinite(value)) {
    throw Error(what + " must be finite, got " + std::to_string(value));
  }
}

}  // namespace halfjoint
