#pragma once
// Shared by the libFuzzer harnesses (tests/fuzz, docs/RELIABILITY.md): numbers decoded
// from the fuzzer's bytes, and the rule every harness enforces. The core may refuse any
// input with halfjoint::Error; anything else it throws, every sanitizer report and every
// non-finite number in a result it accepted is a finding (the harness aborts).
#include <fuzzer/FuzzedDataProvider.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <limits>

#include "halfjoint/errors.hpp"
#include "halfjoint/limits.hpp"

namespace halfjoint::fuzz {

// A double that is usually plausible (so that deep paths are reached) and sometimes
// hostile: raw bits (NaN payloads, subnormals, 1e308), exact specials and the caps of
// limits.hpp with their neighbours.
inline double number(FuzzedDataProvider& in, double lo = -2.0, double hi = 2.0) {
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: {
      const auto bits = in.ConsumeIntegral<std::uint64_t>();
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    case 1: {
      static const double kSpecial[] = {0.0,
                                        -0.0,
                                        1.0,
                                        -1.0,
                                        std::numeric_limits<double>::infinity(),
                                        -std::numeric_limits<double>::infinity(),
                                        std::numeric_limits<double>::quiet_NaN(),
                                        std::numeric_limits<double>::max(),
                                        std::numeric_limits<double>::min(),
                                        std::numeric_limits<double>::denorm_min(),
                                        1e308,
                                        -1e308,
                                        1e-12,
                                        kMaxCoordinate,
                                        -kMaxCoordinate,
                                        kMaxBoneMass,
                                        kMaxForce,
                                        kMaxGravity,
                                        kMaxWindow,
                                        kMinBinWidth,
                                        kMaxStepSeconds,
                                        std::nextafter(kMaxCoordinate, 2 * kMaxCoordinate)};
      return kSpecial[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kSpecial) - 1)];
    }
    default:
      return in.ConsumeFloatingPointInRange<double>(lo, hi);
  }
}

// A finding: print what and abort (libFuzzer saves the input as a crash artifact).
[[noreturn]] inline void finding(const char* what) {
  std::fprintf(stderr, "halfjoint fuzz finding: %s\n", what);
  std::abort();
}

template <class Vector>
void require_finite_output(const Vector& v, const char* what) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) finding(what);
  }
}

}  // namespace halfjoint::fuzz
