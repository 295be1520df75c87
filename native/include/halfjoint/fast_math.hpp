#pragma once
// Polynomial atan2 and cos for the per-frame strength loop (strength.cpp). On the project's
// machines libm's atan2 costs ~36 ns and cos ~20 ns, which made ~200 posture-dependent
// half-joints take 13 us of a 20 us frame. These are branch-light and accurate to ~1e-11 rad
// (atan2) and ~1e-12 (cos), far below the precision of any strength datum; the tests check
// them against libm.
#include <cmath>

namespace halfjoint::detail {

// atan(t) for |t| <= tan(pi/8) = 0.4142: Taylor series to t^23, remainder < |t|^25 / 25,
// i.e. < 1.1e-11.
inline double atan_small(double t) {
  const double t2 = t * t;
  double p = -1.0 / 23.0;
  p = p * t2 + 1.0 / 21.0;
  p = p * t2 - 1.0 / 19.0;
  p = p * t2 + 1.0 / 17.0;
  p = p * t2 - 1.0 / 15.0;
  p = p * t2 + 1.0 / 13.0;
  p = p * t2 - 1.0 / 11.0;
  p = p * t2 + 1.0 / 9.0;
  p = p * t2 - 1.0 / 7.0;
  p = p * t2 + 1.0 / 5.0;
  p = p * t2 - 1.0 / 3.0;
  p = p * t2 + 1.0;
  return p * t;
}

// Same contract as std::atan2 for finite inputs (atan2(0, 0) = 0, atan2(+-0, x < 0) = +-pi
// is not distinguished: returns +pi for y = +-0, x < 0).
inline double fast_atan2(double y, double x) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kTanPi8 = 0.41421356237309504880;
  const double ay = std::abs(y), ax = std::abs(x);
  const double hi = ay > ax ? ay : ax;
  if (hi == 0.0) return 0.0;
  const double lo = ay > ax ? ax : ay;
  double t = lo / hi;  // in [0, 1]
  double a;
  if (t > kTanPi8) {
    a = 0.25 * kPi + atan_small((t - 1.0) / (t + 1.0));  // atan t = pi/4 + atan((t-1)/(t+1))
  } else {
    a = atan_small(t);
  }
  if (ay > ax) a = 0.5 * kPi - a;
  if (x < 0.0) a = kPi - a;
  return y < 0.0 ? -a : a;
}

// cos(x) for x in [0, pi/2]: Taylor series to x^16, remainder < (pi/2)^18 / 18! = 5e-13.
inline double cos_quadrant(double x) {
  const double x2 = x * x;
  double p = 1.0 / 20922789888000.0;  // 1/16!
  p = p * x2 - 1.0 / 87178291200.0;   // 1/14!
  p = p * x2 + 1.0 / 479001600.0;     // 1/12!
  p = p * x2 - 1.0 / 3628800.0;       // 1/10!
  p = p * x2 + 1.0 / 40320.0;         // 1/8!
  p = p * x2 - 1.0 / 720.0;
  p = p * x2 + 1.0 / 24.0;
  p = p * x2 - 0.5;
  return p * x2 + 1.0;
}

}  // namespace halfjoint::detail
