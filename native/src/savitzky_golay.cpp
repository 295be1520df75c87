#include "halfjoint/savitzky_golay.hpp"

#include <Eigen/QR>
#include <cmath>
#include <string>

#include "halfjoint/errors.hpp"

namespace halfjoint {

SmoothedSeries savitzky_golay(const Eigen::MatrixXd& samples, double dt, int window, int order) {
  if (!(std::isfinite(dt) && dt > 0.0)) {
    throw Error("dt must be finite and > 0, got " + std::to_string(dt));
  }
  if (window < 5 || window % 2 == 0) {
    throw Error("window must be odd and >= 5, got " + std::to_string(window));
  }
  if (order < 2 || order >= window) {
    throw Error("order must be >= 2 and < window (" + std::to_string(window) + "), got " +
                std::to_string(order));
  }
  const Eigen::Index frames = samples.rows(), channels = samples.cols();
  if (frames < window) {
    throw Error("window " + std::to_string(window) + " needs at least as many frames, got " +
                std::to_string(frames));
  }
  for (Eigen::Index f = 0; f < frames; ++f) {
    for (Eigen::Index c = 0; c < channels; ++c) {
      if (!std::isfinite(samples(f, c))) {
        throw Error("samples: frame " + std::to_string(f) + " channel " + std::to_string(c) +
                    " is not finite");
      }
    }
  }
  const int half = (window - 1) / 2;
  // Least squares on x_i = i - half (sample units): coefficients beta = C y with
  // C = (A^T A)^-1 A^T, A_ik = x_i^k. The fit's value and derivatives at x0 are
  // sum_k beta_k x0^k, sum_k k beta_k x0^(k-1), sum_k k (k-1) beta_k x0^(k-2).
  Eigen::MatrixXd A(window, order + 1);
  for (int i = 0; i < window; ++i) {
    for (int k = 0; k <= order; ++k) A(i, k) = std::pow(static_cast<double>(i - half), k);
  }
  const Eigen::MatrixXd C =
      A.colPivHouseholderQr().solve(Eigen::MatrixXd::Identity(window, window));
  // Weights per evaluation position x0 = -half .. half (row x0 + half), per output.
  Eigen::MatrixXd w_value(window, window), w_velocity(window, window),
      w_acceleration(window, window);
  for (int e = 0; e < window; ++e) {
    const double x0 = e - half;
    Eigen::RowVectorXd v = Eigen::RowVectorXd::Zero(window), d1 = v, d2 = v;
    for (int k = 0; k <= order; ++k) {
      v += std::pow(x0, k) * C.row(k);
      if (k >= 1) d1 += k * std::pow(x0, k - 1) * C.row(k);
      if (k >= 2) d2 += k * (k - 1) * std::pow(x0, k - 2) * C.row(k);
    }
    w_value.row(e) = v;
    w_velocity.row(e) = d1 / dt;
    w_acceleration.row(e) = d2 / (dt * dt);
  }
  SmoothedSeries out;
  out.value.resize(frames, channels);
  out.velocity.resize(frames, channels);
  out.acceleration.resize(frames, channels);
  for (Eigen::Index f = 0; f < frames; ++f) {
    // The window's first frame and where f sits in it.
    Eigen::Index start = f - half;
    if (start < 0) start = 0;
    if (start > frames - window) start = frames - window;
    const int e = static_cast<int>(f - start);
    const auto block = samples.middleRows(start, window);
    out.value.row(f) = w_value.row(e) * block;
    out.velocity.row(f) = w_velocity.row(e) * block;
    out.acceleration.row(f) = w_acceleration.row(e) * block;
  }
  return out;
}

}  // namespace halfjoint
