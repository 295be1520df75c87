// The smoothing differentiator (savitzky_golay.hpp): exact on polynomials up to its
// order (ends included), smoothing of noise, and its input checks.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "halfjoint/errors.hpp"
#include "halfjoint/savitzky_golay.hpp"

using namespace halfjoint;

namespace {

// p(t) = sum_k c_k t^k with its derivatives.
struct Polynomial {
  std::vector<double> c;
  double value(double t) const {
    double s = 0.0;
    for (size_t k = 0; k < c.size(); ++k) s += c[k] * std::pow(t, k);
    return s;
  }
  double d1(double t) const {
    double s = 0.0;
    for (size_t k = 1; k < c.size(); ++k) s += k * c[k] * std::pow(t, k - 1);
    return s;
  }
  double d2(double t) const {
    double s = 0.0;
    for (size_t k = 2; k < c.size(); ++k) s += k * (k - 1.0) * c[k] * std::pow(t, k - 2);
    return s;
  }
};

}  // namespace

TEST(SavitzkyGolay, ExactOnPolynomialsUpToItsOrderEndsIncluded) {
  const double dt = 1.0 / 120.0;
  const int frames = 50;
  for (const auto& [window, order] :
       std::vector<std::pair<int, int>>{{5, 2}, {5, 3}, {9, 3}, {9, 4}, {15, 5}, {31, 4}}) {
    // Column j: a polynomial of degree j (0 .. order).
    Eigen::MatrixXd samples(frames, order + 1);
    std::vector<Polynomial> polys;
    for (int j = 0; j <= order; ++j) {
      Polynomial p;
      for (int k = 0; k <= j; ++k) p.c.push_back(std::pow(-1.0, k) * (k + 1.5));
      polys.push_back(p);
      for (int f = 0; f < frames; ++f) samples(f, j) = p.value(f * dt);
    }
    const SmoothedSeries s = savitzky_golay(samples, dt, window, order);
    for (int j = 0; j <= order; ++j) {
      for (int f = 0; f < frames; ++f) {
        const double t = f * dt;
        const std::string where = "window " + std::to_string(window) + " order " +
                                  std::to_string(order) + " degree " + std::to_string(j) +
                                  " frame " + std::to_string(f);
        EXPECT_NEAR(s.value(f, j), polys[j].value(t), 1e-9) << where;
        EXPECT_NEAR(s.velocity(f, j), polys[j].d1(t), 1e-6) << where;
        EXPECT_NEAR(s.acceleration(f, j), polys[j].d2(t), 1e-3) << where;
      }
    }
  }
}

TEST(SavitzkyGolay, NotExactBeyondItsOrder) {
  // A quartic through an order-2 fit: the curvature is off (the test can fail).
  const double dt = 0.1;
  Eigen::MatrixXd samples(21, 1);
  for (int f = 0; f < 21; ++f) samples(f, 0) = std::pow(f * dt, 4);
  const SmoothedSeries s = savitzky_golay(samples, dt, 9, 2);
  const double t = 1.0;  // frame 10
  EXPECT_GT(std::abs(s.acceleration(10, 0) - 12 * t * t), 0.1);
}

TEST(SavitzkyGolay, SmoothsNoiseOnASineAndTradesItForBias) {
  // 1.5 Hz sine at 120 Hz with 0.002 rad of noise. Wider windows average more noise
  // away, but a cubic over a window of 31 samples (a quarter second, 0.39 of a period)
  // no longer follows the motion: a higher order is needed there (DYNAMICS.md 3).
  const double dt = 1.0 / 120.0, w = 2 * 3.14159265358979323846 * 1.5;
  const int frames = 360;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.002);
  Eigen::MatrixXd samples(frames, 1);
  for (int f = 0; f < frames; ++f) samples(f, 0) = std::sin(w * f * dt) + noise(rng);
  auto rms_error = [&](const Eigen::MatrixXd& acc) {
    double s = 0.0;
    int count = 0;
    for (int f = 20; f < frames - 20; ++f, ++count) {
      const double e = acc(f, 0) + w * w * std::sin(w * f * dt);
      s += e * e;
    }
    return std::sqrt(s / count);
  };
  Eigen::MatrixXd raw(frames, 1);
  raw.setZero();
  for (int f = 1; f + 1 < frames; ++f)
    raw(f, 0) = (samples(f + 1, 0) - 2 * samples(f, 0) + samples(f - 1, 0)) / (dt * dt);
  const double e_raw = rms_error(raw);
  const double e9 = rms_error(savitzky_golay(samples, dt, 9, 3).acceleration);
  const double e15 = rms_error(savitzky_golay(samples, dt, 15, 3).acceleration);
  const double e31_cubic = rms_error(savitzky_golay(samples, dt, 31, 3).acceleration);
  const double e31_quintic = rms_error(savitzky_golay(samples, dt, 31, 5).acceleration);
  EXPECT_LT(e9, e_raw / 3);
  EXPECT_LT(e15, e9 / 1.5);
  EXPECT_LT(e31_quintic, e9 / 3);
  EXPECT_LT(e31_quintic, 0.01 * w * w);
  EXPECT_GT(e31_cubic, 5 * e31_quintic) << "the wide cubic's bias";
}

TEST(SavitzkyGolay, RejectsBadInputNamingIt) {
  const Eigen::MatrixXd ok = Eigen::MatrixXd::Zero(20, 2);
  auto message = [](auto&& fn) {
    try {
      fn();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] { savitzky_golay(ok, 0.01, 6); }).find("window must be odd"),
            std::string::npos);
  EXPECT_NE(message([&] { savitzky_golay(ok, 0.01, 3); }).find("window"), std::string::npos);
  EXPECT_NE(message([&] { savitzky_golay(ok, 0.01, 21); }).find("frames"), std::string::npos);
  EXPECT_NE(message([&] { savitzky_golay(ok, 0.0, 5); }).find("dt"), std::string::npos);
  EXPECT_NE(message([&] { savitzky_golay(ok, 0.01, 5, 1); }).find("order"), std::string::npos);
  EXPECT_NE(message([&] { savitzky_golay(ok, 0.01, 5, 5); }).find("order"), std::string::npos);
  Eigen::MatrixXd nan = ok;
  nan(7, 1) = std::nan("");
  EXPECT_NE(message([&] { savitzky_golay(nan, 0.01, 5); }).find("frame 7 channel 1"),
            std::string::npos);
}
