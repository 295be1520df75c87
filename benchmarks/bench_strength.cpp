// Posture-dependent strength of ~200 half-joints, every one posture dependent (the worst
// case): one evaluation should be a small part of the 20 us frame budget.
#include <benchmark/benchmark.h>

#include <string>

#include "halfjoint/kinematics.hpp"
#include "halfjoint/strength.hpp"

using namespace halfjoint;

namespace {

void Strength_TwoHundredHalfJoints(benchmark::State& state) {
  Skeleton sk;
  sk.add_bone({"b0", -1, Vec3::Zero(), Vec3(0, 0, 0.1), {}, {}, 1.0, 0.5});
  for (int i = 1; i <= 100; ++i) {
    sk.add_bone({"b" + std::to_string(i),
                 i - 1,
                 Vec3(0, 0, 0.1 * i),
                 Vec3(0, 0, 0.1 * (i + 1)),
                 {Vec3::UnitX()},
                 {},
                 1.0,
                 0.5});
  }
  StrengthModel sm(sk);
  const char* actions[] = {"elbow_flexion", "elbow_extension", "knee_flexion", "knee_extension"};
  for (int h = 0; h < sm.half_joint_count(); ++h) {
    StrengthAssignment a;
    a.action = actions[h % 4];
    sm.assign(h, a);
  }
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Constant(sk.dof_count(), 0.1), ws);
  Eigen::VectorXd f = Eigen::VectorXd::Constant(sm.half_joint_count(), 0.5);
  Eigen::VectorXd st0(sm.half_joint_count()), st(sm.half_joint_count());
  for (auto _ : state) {
    evaluate_strengths(sk, ws, sm, f, st0, st);
    benchmark::DoNotOptimize(st.data());
    benchmark::ClobberMemory();
  }
  state.counters["half_joints"] = sm.half_joint_count();
}
BENCHMARK(Strength_TwoHundredHalfJoints)->Unit(benchmark::kMicrosecond);

}  // namespace
