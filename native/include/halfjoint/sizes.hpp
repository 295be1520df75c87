#pragma once
// A container's size (std::size_t, unsigned) as the signed length Eigen and NumPy take
// (Eigen::Index, py::ssize_t: both std::ptrdiff_t). Checked: a size that does not fit
// throws Error naming it instead of wrapping around (implementation-defined) in silence.
// Every size the core builds is capped by limits.hpp far below that; the check is what keeps
// an uncapped one from turning negative.
#include <cstddef>
#include <limits>
#include <string>

#include "halfjoint/errors.hpp"

namespace halfjoint {

inline std::ptrdiff_t signed_size(std::size_t n) {
  if (n > static_cast<std::size_t>(std::numeric_limits<std::ptrdiff_t>::max())) {
    throw Error("size " + std::to_string(n) + " does not fit a signed length (at most " +
                std::to_string(std::numeric_limits<std::ptrdiff_t>::max()) + ")");
  }
  return static_cast<std::ptrdiff_t>(n);
}

}  // namespace halfjoint
