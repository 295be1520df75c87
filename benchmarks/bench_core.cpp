// Per-frame cost of the native core on the 50-bone, 90-dof humanoid (make_humanoid).
// The budget for FK + torques + split + fatigue of all half-joints is 20 us per
// frame; Core_FrameTorques measures the FK + centre of mass + torques + split part.
#include <benchmark/benchmark.h>

#include "../tests/native/test_support.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/static_torques.hpp"

using namespace halfjoint;

namespace {

// A fixed, non-trivial standing pose (small random angles, seeded).
struct Scene {
  test::Humanoid h = test::make_humanoid();
  Eigen::VectorXd q;
  Scene() {
    test::Rng rng(42);
    q = test::random_pose(rng, h.skeleton, 0.3);
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

void Core_ForwardKinematics(benchmark::State& state) {
  const Scene& s = scene();
  Workspace ws(s.h.skeleton);
  for (auto _ : state) {
    forward_kinematics(s.h.skeleton, s.q, ws);
    benchmark::DoNotOptimize(ws.tail.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Core_ForwardKinematics);

// One frame of the torque pipeline: FK, centre of mass, muscle torques with a 5 kg load
// in each hand and both feet on the floor, half-joint split.
void Core_FrameTorques(benchmark::State& state) {
  const Scene& s = scene();
  const Skeleton& sk = s.h.skeleton;
  Workspace ws(sk);
  forward_kinematics(sk, s.q, ws);
  const Vec3 weight(0, 0, -5.0 * 9.81);
  LoadCase lc;
  lc.loads = {{s.h.hand_l, transform_point(ws, s.h.hand_l, s.h.grip_l), weight},
              {s.h.hand_r, transform_point(ws, s.h.hand_r, s.h.grip_r), weight}};
  lc.supports = {{s.h.foot_l, transform_point(ws, s.h.foot_l, s.h.sole_l)},
                 {s.h.foot_r, transform_point(ws, s.h.foot_r, s.h.sole_r)}};
  Eigen::VectorXd tau(sk.dof_count()), half(sk.half_joint_count());
  for (auto _ : state) {
    forward_kinematics(sk, s.q, ws);
    center_of_mass(sk, ws);
    muscle_torques(sk, ws, lc, tau);
    split_half_joints(tau, half);
    benchmark::DoNotOptimize(half.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Core_FrameTorques);

void Core_PointJacobian(benchmark::State& state) {
  const Scene& s = scene();
  Workspace ws(s.h.skeleton);
  forward_kinematics(s.h.skeleton, s.q, ws);
  Eigen::MatrixXd J(3, s.h.skeleton.dof_count());
  const Vec3 p = transform_point(ws, s.h.hand_l, s.h.grip_l);
  for (auto _ : state) {
    point_jacobian(s.h.skeleton, ws, s.h.hand_l, p, J);
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Core_PointJacobian);

void Core_CenterOfMassJacobian(benchmark::State& state) {
  const Scene& s = scene();
  Workspace ws(s.h.skeleton);
  forward_kinematics(s.h.skeleton, s.q, ws);
  Eigen::MatrixXd J(3, s.h.skeleton.dof_count());
  for (auto _ : state) {
    center_of_mass(s.h.skeleton, ws);  // the Jacobian needs the subtree aggregates
    center_of_mass_jacobian(s.h.skeleton, ws, J);
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Core_CenterOfMassJacobian);

}  // namespace
