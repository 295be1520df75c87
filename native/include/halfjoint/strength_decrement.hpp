#pragma once
// Fatigue decrement of strength, MODEL.md section 3 (Clarke 1966): strength falls
// linearly by 30 % as fatigue rises from the 40 % threshold to exhaustion.
#include <algorithm>

namespace halfjoint {

constexpr double kStrengthLossThreshold = 0.4;  // fatigue level where the loss starts
constexpr double kStrengthLossAmount = 0.3;     // fraction of strength lost at f = 1

// S(f) = 1 - 0.3 * clamp((f - 0.4) / 0.6, 0, 1); st_h = st0_h(q) * S(f_h).
inline double strength_decrement(double fatigue) {
  const double x = (fatigue - kStrengthLossThreshold) / (1.0 - kStrengthLossThreshold);
  return 1.0 - kStrengthLossAmount * std::clamp(x, 0.0, 1.0);
}

}  // namespace halfjoint
