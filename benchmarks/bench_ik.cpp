// Prioritized IK and the per-frame loop (simulation.hpp): the 50-bone humanoid with 4
// position tasks + CoM on 3 levels + comfort + guards, the paper's 2-dof arm, and scaling
// with the number of dofs and tasks. Frames run their full iteration count (the early
// convergence test is disabled) so the numbers are upper bounds per frame.
#include <benchmark/benchmark.h>

#include "../tests/native/test_support.hpp"
#include "halfjoint/simulation.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

SimulationOptions always_iterate(int iterations) {
  SimulationOptions o;
  o.max_iterations = iterations;
  o.tolerance = 1e-300;  // never "converged": every frame does `iterations` IK steps
  return o;
}

Task position_task(const Skeleton& sk, int bone, const Vec3& rest_point, const Vec3& offset,
                   int priority) {
  Task t;
  t.bone = bone;
  t.point = rest_point;
  t.target_position = rest_point + offset;
  t.priority = priority;
  (void)sk;
  return t;
}

// The reaching humanoid of test_support.hpp (CoM, hands, head and elbow tasks on 3 levels,
// comfort, 30 N in the left hand, some tired half-joints), warmed up.
Simulation humanoid_simulation(int iterations) {
  Humanoid h = make_humanoid();
  Simulation sim = humanoid_reach_simulation(h, always_iterate(iterations));
  for (int i = 0; i < 10; ++i) sim.step(1.0 / 24, 1.0 / 24);  // warm up, sizes settle
  return sim;
}

void BM_IkHumanoidFrame(benchmark::State& state) {
  Simulation sim = humanoid_simulation(static_cast<int>(state.range(0)));
  const SimulationState start = sim.save_state();
  int k = 0;
  for (auto _ : state) {
    if (++k % 200 == 0) sim.restore_state(start);  // stay near the same poses
    benchmark::DoNotOptimize(sim.step(1.0 / 24, 1.0 / 24).angles.data());
  }
  state.counters["dofs"] = sim.dof_count();
  state.counters["iterations"] = static_cast<double>(state.range(0));
}
// 1 iteration: one IK step (with the clamping loop) + torques, strengths and fatigue.
// 10 iterations: the full frame of the budget.
BENCHMARK(BM_IkHumanoidFrame)->Arg(1)->Arg(10)->Unit(benchmark::kMicrosecond);

// The solver alone on fixed problems (test_support.hpp humanoid_ik_problems: 48 poses of the
// humanoid, first-iteration and box-edge bounds): the same inputs for every version of the
// solver, where a trajectory (BM_IkHumanoidFrame) changes with the rounding. Per solve.
void BM_IkHumanoidSolve(benchmark::State& state) {
  std::vector<IkProblem> problems = humanoid_ik_problems(48);
  const int n = problems[0].solver.dof_count();
  Eigen::VectorXd dq(n);
  PrioritizedIkReport report;
  const PrioritizedIkOptions options;
  double passes = 0.0, solves = 0.0;
  for (auto _ : state) {
    for (IkProblem& p : problems) {
      p.solver.solve(p.lower, p.upper, options, dq, &report);
      benchmark::DoNotOptimize(dq.data());
      passes += report.passes;
      solves += 1.0;
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(solves));
  state.counters["passes_per_solve"] = passes / solves;
}
BENCHMARK(BM_IkHumanoidSolve)->Unit(benchmark::kMillisecond);

// The paper's arm (comfort off), settled for 2 s with a tired shoulder flexor.
Simulation arm_simulation() {
  SimulationOptions o;
  o.comfort = false;
  Simulation sim(make_arm(), std::nullopt, o);
  LoadCase loads;
  loads.loads.push_back({2, Vec3(0, 0, -0.6187), Vec3(0, 0, -2 * 9.81)});
  sim.set_loads(loads);
  sim.set_angles(Eigen::Vector2d(41 * kDeg, 42.5 * kDeg));
  Task reach;
  reach.bone = 2;
  reach.point = Vec3(0, 0, -0.6187);
  reach.axes = {false, false, true};
  reach.target_position = Vec3(0, 0, -0.25);
  sim.add_task(reach);
  Eigen::Vector4d f(0.7, 0.0, 0.2, 0.0);
  sim.set_fatigue(f);
  for (int i = 0; i < 48; ++i) sim.step(1.0 / 24, 1.0);
  return sim;
}

void BM_IkArmFrame(benchmark::State& state) {
  Simulation sim = arm_simulation();
  const SimulationState start = sim.save_state();
  int k = 0;
  for (auto _ : state) {
    if (++k % 100 == 0) sim.restore_state(start);
    benchmark::DoNotOptimize(sim.step(1.0 / 24, 1.0).angles.data());
  }
  state.counters["iterations"] = sim.last_frame().iterations;
}
BENCHMARK(BM_IkArmFrame)->Unit(benchmark::kMicrosecond);

// Random branched skeleton with ~n dofs (1-3 per bone), `tasks` position tasks spread
// over 2 levels, comfort and guards on; one frame of 1 IK iteration.
Simulation scaling_simulation(int n_target, int n_tasks) {
  Rng rng(42);
  RandomSkeletonOptions opt;
  opt.bones = n_target / 2;
  opt.min_dofs = 1;
  opt.max_dofs = 3;
  const Skeleton sk = random_skeleton(rng, opt);
  Simulation sim(sk, std::nullopt, always_iterate(1));
  for (int t = 0; t < n_tasks; ++t) {
    const int bone = sk.bone_count() - 1 - (t * sk.bone_count()) / (n_tasks + 1);
    sim.add_task(
        position_task(sk, bone, sk.bone(bone).tail, 0.05 * random_unit_vector(rng), t % 2));
  }
  Eigen::VectorXd f = Eigen::VectorXd::Zero(sk.half_joint_count());
  for (int h = 0; h < f.size(); h += 5) f[h] = 0.8;
  sim.set_fatigue(f);
  for (int i = 0; i < 5; ++i) sim.step(1.0 / 24, 1.0 / 24);
  return sim;
}

void BM_IkScalingOneIteration(benchmark::State& state) {
  const int n_tasks = static_cast<int>(state.range(1));
  Simulation sim = scaling_simulation(static_cast<int>(state.range(0)), n_tasks);
  const SimulationState start = sim.save_state();
  int k = 0;
  for (auto _ : state) {
    if (++k % 200 == 0) sim.restore_state(start);
    benchmark::DoNotOptimize(sim.step(1.0 / 24, 1.0 / 24).angles.data());
  }
  state.counters["dofs"] = sim.dof_count();
  state.counters["tasks"] = n_tasks;
}
BENCHMARK(BM_IkScalingOneIteration)
    ->ArgsProduct({{10, 30, 100, 300}, {1, 4}})
    ->Args({100, 8})
    ->Args({100, 16})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
