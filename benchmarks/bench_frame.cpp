// The native-core issue's per-frame budget (<= 20 us on one core): forward kinematics,
// muscle torques (two 5 kg hand loads, both feet on the floor), the half-joint split,
// posture-dependent strengths and the fatigue step of every half-joint, on the 50-bone,
// 90-dof humanoid. Frame_CorePipeline is the list exactly (strength held at its
// rest value); Frame_CorePipelineWithStrength adds the strength evaluation.
#include <benchmark/benchmark.h>

#include <vector>

#include "../tests/native/test_support.hpp"
#include "halfjoint/fatigue.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/strength.hpp"

using namespace halfjoint;

namespace {

struct Frame {
  test::Humanoid h = test::make_humanoid();
  const Skeleton& sk = h.skeleton;
  Workspace ws{sk};
  Eigen::VectorXd q, tau, half;
  LoadCase lc;
  StrengthModel strength{sk};
  std::vector<double> st0, st;
  FatigueBank bank{static_cast<std::size_t>(sk.half_joint_count()), FatigueParams{}};
  std::vector<double> f_out;

  Frame() {
    test::Rng rng(7);
    q = test::random_pose(rng, sk, 0.3);
    forward_kinematics(sk, q, ws);
    const Vec3 weight(0, 0, -5.0 * 9.81);
    lc.loads = {{h.hand_l, transform_point(ws, h.hand_l, h.grip_l), weight},
                {h.hand_r, transform_point(ws, h.hand_r, h.grip_r), weight}};
    lc.supports = {{h.foot_l, transform_point(ws, h.foot_l, h.sole_l)},
                   {h.foot_r, transform_point(ws, h.foot_r, h.sole_r)}};
    tau.resize(sk.dof_count());
    half.resize(sk.half_joint_count());
    st0.assign(sk.half_joint_count(), 0.0);
    st.assign(sk.half_joint_count(), 0.0);
    f_out.assign(sk.half_joint_count(), 0.0);
    center_of_mass(sk, ws);
    strength.evaluate(sk, ws, nullptr, st0.data(), nullptr, nullptr);
  }

  void torques() {
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    muscle_torques(sk, ws, lc, tau);
    split_half_joints(tau, half);
  }
};

void Frame_CorePipeline(benchmark::State& state) {
  Frame fr;
  FatigueOutputs out;
  out.fatigue = fr.f_out.data();
  for (auto _ : state) {
    fr.torques();
    fr.bank.step(fr.half.data(), fr.st0.data(), 1.0 / 24.0, out);
    benchmark::DoNotOptimize(fr.f_out.data());
    benchmark::ClobberMemory();
  }
  state.counters["half_joints"] = static_cast<double>(fr.sk.half_joint_count());
}
BENCHMARK(Frame_CorePipeline)->Unit(benchmark::kMicrosecond);

void Frame_CorePipelineWithStrength(benchmark::State& state) {
  Frame fr;
  FatigueOutputs out;
  out.fatigue = fr.f_out.data();
  for (auto _ : state) {
    fr.torques();
    fr.strength.evaluate(fr.sk, fr.ws, fr.bank.fatigue().data(), fr.st0.data(), fr.st.data(),
                         nullptr);
    fr.bank.step(fr.half.data(), fr.st0.data(), 1.0 / 24.0, out);
    benchmark::DoNotOptimize(fr.f_out.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Frame_CorePipelineWithStrength)->Unit(benchmark::kMicrosecond);

}  // namespace
