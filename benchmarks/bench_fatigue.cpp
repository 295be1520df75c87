// Cost of the fatigue update (MODEL.md section 4): one frame of a 200-half-joint bank (the
// per-frame loop of a full rig) and simulate_half_joint over a million steps.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstddef>
#include <vector>

#include "halfjoint/fatigue.hpp"

namespace {

constexpr double kFrameStep = 1.0 / 24.0;  // s, a film frame rate

// Torques that sweep rest, light and heavy holds over the frames (and differ per
// half-joint) so every branch of the update runs.
double varying_torque(std::size_t joint, std::size_t frame) {
  const double phase = 0.37 * static_cast<double>(joint) + 0.002 * static_cast<double>(frame);
  return 40.0 * std::max(0.0, std::sin(phase)) * (0.5 + 0.5 * std::cos(0.013 * frame));
}

void run_bank(benchmark::State& state, const halfjoint::FatigueParams& params) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  halfjoint::FatigueBank bank(n, params);
  constexpr std::size_t kFrames = 512;  // precomputed torque frames, cycled
  std::vector<double> torque(n * kFrames);
  for (std::size_t f = 0; f < kFrames; ++f) {
    for (std::size_t j = 0; j < n; ++j) torque[f * n + j] = varying_torque(j, f);
  }
  std::vector<double> st0(n, 60.0);
  std::vector<double> fatigue(n), T(n), mht(n), Tbar(n), mdr(n), st(n);
  halfjoint::FatigueOutputs out;
  out.fatigue = fatigue.data();
  out.normalized_torque = T.data();
  out.mht = mht.data();
  out.mean_normalized_torque = Tbar.data();
  out.mdr = mdr.data();
  out.strength = st.data();
  // Warm up past the longest window so the histories are full, as in a long shot.
  for (std::size_t f = 0; f < 4000; ++f) {
    bank.step(&torque[(f % kFrames) * n], st0.data(), kFrameStep, out);
  }
  std::size_t frame = 0;
  for (auto _ : state) {
    bank.step(&torque[(frame % kFrames) * n], st0.data(), kFrameStep, out);
    benchmark::DoNotOptimize(fatigue.data());
    ++frame;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(n));
  // Per half-joint step, the figure the 50 ns target refers to.
  state.counters["ns_per_half_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_FatigueBankStep(benchmark::State& state) { run_bank(state, {}); }
BENCHMARK(BM_FatigueBankStep)->Arg(200);

void BM_FatigueBankStepThreeCompartment(benchmark::State& state) {
  halfjoint::FatigueParams p;
  p.model = halfjoint::FatigueModelKind::ThreeCompartment;
  run_bank(state, p);
}
BENCHMARK(BM_FatigueBankStepThreeCompartment)->Arg(200);

void BM_SimulateHalfJoint(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  std::vector<double> torque(n);
  for (std::size_t i = 0; i < n; ++i) torque[i] = varying_torque(3, i);
  const double st0 = 60.0;
  const double dt = kFrameStep;
  std::vector<double> fatigue(n), T(n), st(n), mht(n), Ff(n), Rf(n), Tbar(n), mdr(n);
  halfjoint::FatigueOutputs out;
  out.fatigue = fatigue.data();
  out.normalized_torque = T.data();
  out.strength = st.data();
  out.mht = mht.data();
  out.fatigue_factor = Ff.data();
  out.recovery_factor = Rf.data();
  out.mean_normalized_torque = Tbar.data();
  out.mdr = mdr.data();
  for (auto _ : state) {
    halfjoint::simulate_half_joint(n, torque.data(), &st0, 0, &dt, 0, {}, 0.0, out);
    benchmark::DoNotOptimize(fatigue.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(n));
}
BENCHMARK(BM_SimulateHalfJoint)->Arg(1000000)->Unit(benchmark::kMillisecond);

}  // namespace
