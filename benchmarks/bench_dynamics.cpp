// One inverse-dynamics evaluation (inverse_dynamics.hpp) of a CMU-size tree: the 31 bones
// of the CMU motion-capture skeleton (Hips, per side LHipJoint > LeftUpLeg > LeftLeg >
// LeftFoot > LeftToeBase, LowerBack > Spine > Spine1 > Neck > Neck1 > Head, per side
// LeftShoulder > LeftArm > LeftForeArm > LeftHand > LeftFingerBase > LeftHandIndex1 and
// LThumb on the hand), every bone with 3 dofs (93), de Leva-like masses, slender-rod
// inertias, both feet on the floor, random q, qd, qdd. Also the static torques of the same
// scene for comparison, and the smoothing differentiator over a 3,600-frame clip.
#include <benchmark/benchmark.h>

#include "../tests/native/test_support.hpp"
#include "halfjoint/inverse_dynamics.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/savitzky_golay.hpp"
#include "halfjoint/static_torques.hpp"

using namespace halfjoint;

namespace {

struct CmuScene {
  Skeleton sk;
  Eigen::VectorXd q, qd, qdd;
  LoadCase lc;
  CmuScene() {
    const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
    auto add = [&](const std::string& name, int parent, Vec3 head, Vec3 tail, double mass) {
      return sk.add_bone({name, parent, head, tail, {Z, X, Y}, {}, mass, 0.45});
    };
    const int hips = add("Hips", -1, {0, 0, 0.95}, {0, 0, 1.0}, 8.0);
    int foot[2];
    for (int side = 0; side < 2; ++side) {
      const double m = side == 0 ? 1.0 : -1.0;
      const std::string L = side == 0 ? "Left" : "Right";
      const int hip = add(std::string(side == 0 ? "L" : "R") + "HipJoint", hips, {0, 0, 0.95},
                          {m * 0.09, 0, 0.9}, 0.0);
      const int up = add(L + "UpLeg", hip, {m * 0.09, 0, 0.9}, {m * 0.09, 0, 0.5}, 10.6);
      const int leg = add(L + "Leg", up, {m * 0.09, 0, 0.5}, {m * 0.09, 0, 0.08}, 3.2);
      foot[side] = add(L + "Foot", leg, {m * 0.09, 0, 0.08}, {m * 0.09, -0.14, 0.02}, 1.0);
      add(L + "ToeBase", foot[side], {m * 0.09, -0.14, 0.02}, {m * 0.09, -0.2, 0.0}, 0.1);
    }
    const int back = add("LowerBack", hips, {0, 0, 1.0}, {0, 0, 1.12}, 8.4);
    const int spine = add("Spine", back, {0, 0, 1.12}, {0, 0, 1.26}, 12.2);
    const int spine1 = add("Spine1", spine, {0, 0, 1.26}, {0, 0, 1.42}, 12.0);
    const int neck = add("Neck", spine1, {0, 0, 1.42}, {0, 0, 1.5}, 0.5);
    const int neck1 = add("Neck1", neck, {0, 0, 1.5}, {0, 0, 1.56}, 0.5);
    add("Head", neck1, {0, 0, 1.56}, {0, 0, 1.75}, 4.7);
    for (int side = 0; side < 2; ++side) {
      const double m = side == 0 ? 1.0 : -1.0;
      const std::string L = side == 0 ? "Left" : "Right";
      const int sh = add(L + "Shoulder", spine1, {0, 0, 1.42}, {m * 0.17, 0, 1.42}, 0.0);
      const int arm = add(L + "Arm", sh, {m * 0.17, 0, 1.42}, {m * 0.45, 0, 1.42}, 2.0);
      const int fore = add(L + "ForeArm", arm, {m * 0.45, 0, 1.42}, {m * 0.72, 0, 1.42}, 1.2);
      const int hand = add(L + "Hand", fore, {m * 0.72, 0, 1.42}, {m * 0.78, 0, 1.42}, 0.3);
      const int fb = add(L + "FingerBase", hand, {m * 0.78, 0, 1.42}, {m * 0.8, 0, 1.42}, 0.1);
      add(L + "HandIndex1", fb, {m * 0.8, 0, 1.42}, {m * 0.84, 0, 1.42}, 0.05);
      add(std::string(side == 0 ? "L" : "R") + "Thumb", hand, {m * 0.74, -0.02, 1.42},
          {m * 0.77, -0.05, 1.42}, 0.05);
    }
    test::Rng rng(31);
    q = test::random_pose(rng, sk, 0.3);
    qd = test::random_pose(rng, sk, 2.0);
    qdd = test::random_pose(rng, sk, 10.0);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    lc.supports = {{foot[0], ws.tail[foot[0]]}, {foot[1], ws.tail[foot[1]]}};
  }
};

const CmuScene& scene() {
  static const CmuScene s;
  return s;
}

void Dynamics_InverseDynamicsCmu31(benchmark::State& state) {
  const CmuScene& s = scene();
  DynamicsWorkspace dws(s.sk);
  Eigen::VectorXd tau(s.sk.dof_count());
  RootMotion root;
  root.linear_velocity = Vec3(0.5, 0, 0);
  root.linear_acceleration = Vec3(0.2, 0, 1.0);
  for (auto _ : state) {
    inverse_dynamics(s.sk, s.q, s.qd, s.qdd, root, s.lc, dws, tau);
    benchmark::DoNotOptimize(tau.data());
    benchmark::ClobberMemory();
  }
  state.counters["bones"] = s.sk.bone_count();
  state.counters["dofs"] = s.sk.dof_count();
}
BENCHMARK(Dynamics_InverseDynamicsCmu31);

// The same scene, static: FK + centre of mass + muscle torques.
void Dynamics_StaticTorquesCmu31(benchmark::State& state) {
  const CmuScene& s = scene();
  Workspace ws(s.sk);
  Eigen::VectorXd tau(s.sk.dof_count());
  for (auto _ : state) {
    forward_kinematics(s.sk, s.q, ws);
    center_of_mass(s.sk, ws);
    muscle_torques(s.sk, ws, s.lc, tau);
    benchmark::DoNotOptimize(tau.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(Dynamics_StaticTorquesCmu31);

// Savitzky-Golay (window 9, cubic) of a 3,600-frame, 93-channel clip.
void Dynamics_SmoothDerivatives3600x93(benchmark::State& state) {
  Eigen::MatrixXd samples(3600, 93);
  for (int f = 0; f < 3600; ++f)
    for (int c = 0; c < 93; ++c) samples(f, c) = std::sin(0.01 * f + c);
  for (auto _ : state) {
    SmoothedSeries out = savitzky_golay(samples, 1.0 / 120.0, 9, 3);
    benchmark::DoNotOptimize(out.acceleration.data());
  }
}
BENCHMARK(Dynamics_SmoothDerivatives3600x93)->Unit(benchmark::kMillisecond);

}  // namespace
