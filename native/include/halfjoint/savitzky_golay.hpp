#pragma once
// Smoothing differentiator for sampled joint angles (docs/DYNAMICS.md, "Velocities and
// accelerations from samples"): Savitzky & Golay (1964) least-squares polynomial fits.
// At every sample a polynomial of degree `order` is fitted to the `window` samples around
// it (window odd: (window - 1) / 2 either side); the smoothed value, velocity and
// acceleration are the fit's value and first two time derivatives there. Near the ends,
// where a centred window does not fit, the first (last) full window is used and the fit
// is evaluated off-centre, so every output is a polynomial fit and the result is exact
// (to round-off) on any polynomial of degree <= order, ends included.
#include <Eigen/Core>

namespace halfjoint {

constexpr int kDefaultSmoothingWindow = 9;  // samples: 75 ms at 120 Hz
constexpr int kDefaultSmoothingOrder = 3;   // cubic fit

struct SmoothedSeries {
  // frames x channels each; velocity per second, acceleration per second squared.
  Eigen::MatrixXd value, velocity, acceleration;
};

// samples: frames x channels (one column per dof), equally spaced by dt seconds (> 0,
// finite). window: odd, >= 5, <= frames. order: 2 <= order < window (2 at least so that
// accelerations exist). Angles must be continuous (unwrapped): a jump of 2 pi reads as a
// huge velocity. Throws Error naming the argument, or the frame and channel of a
// non-finite sample.
SmoothedSeries savitzky_golay(const Eigen::MatrixXd& samples, double dt,
                              int window = kDefaultSmoothingWindow,
                              int order = kDefaultSmoothingOrder);

}  // namespace halfjoint
