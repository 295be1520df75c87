// Fuzz harness (b): a skeleton built from an arbitrary bone list (parents, heads, tails,
// axes, limits, masses, centres of mass decoded from the input), loads, supports, tasks
// and options, then a few steps, evaluate and a save/restore round trip
// (docs/RELIABILITY.md). The core may refuse any of it with halfjoint::Error; what it
// accepts must give finite outputs and fatigue in [0, 1], and must restore bit for bit.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "halfjoint/simulation.hpp"

using namespace halfjoint;
using halfjoint::fuzz::number;

namespace {

Vec3 vec3(FuzzedDataProvider& in, double scale = 1.0) {
  return Vec3(number(in, -scale, scale), number(in, -scale, scale), number(in, -scale, scale));
}

// Bones are built one at a time: a refused bone is skipped, as a user would fix it and go
// on, so later bones still reach the solver.
Skeleton build_skeleton(FuzzedDataProvider& in) {
  Skeleton sk;
  const int bones = in.ConsumeIntegralInRange<int>(0, 12);
  for (int i = 0; i < bones && in.remaining_bytes() > 0; ++i) {
    BoneSpec b;
    b.name = in.ConsumeBool() ? "b" + std::to_string(i) : in.ConsumeRandomLengthString(6);
    b.parent = in.ConsumeIntegralInRange<int>(-2, sk.bone_count());
    b.head = vec3(in);
    b.tail = in.ConsumeBool() ? Vec3(b.head + vec3(in, 0.5)) : vec3(in);
    const int axes = in.ConsumeIntegralInRange<int>(0, 4);
    for (int k = 0; k < axes; ++k) b.axes.push_back(vec3(in));
    if (in.ConsumeBool()) {
      const int limits = in.ConsumeBool() ? axes : in.ConsumeIntegralInRange<int>(0, 4);
      for (int k = 0; k < limits; ++k) {
        const double lo = number(in, -3.2, 3.2);
        b.limits.push_back({lo, in.ConsumeBool() ? lo + number(in, 0.0, 3.0) : number(in)});
      }
    }
    b.mass = number(in, 0.0, 20.0);
    b.com = number(in, 0.0, 1.0);
    try {
      sk.add_bone(b);
    } catch (const Error&) {
    }
  }
  return sk;
}

int bone_ref(FuzzedDataProvider& in, const Skeleton& sk) {
  return in.ConsumeIntegralInRange<int>(-1, std::max(sk.bone_count(), 1));
}

SimulationOptions build_options(FuzzedDataProvider& in) {
  SimulationOptions o;
  if (!in.ConsumeBool()) return o;
  o.guards = in.ConsumeBool();
  o.comfort = in.ConsumeBool();
  o.guard_activation = in.ConsumeBool() ? GuardActivation::Inequality : GuardActivation::Raise;
  o.fatigue.model = in.ConsumeBool() ? FatigueModelKind::Paper : FatigueModelKind::ThreeCompartment;
  o.fatigue.factors = in.ConsumeBool() ? FactorMode::Continuous : FactorMode::PaperLiteral;
  o.fatigue.integrator = in.ConsumeBool() ? Integrator::Exact : Integrator::PaperEuler;
  o.fatigue.curve.kind = static_cast<EnduranceCurveKind>(in.ConsumeIntegralInRange<int>(0, 3));
  o.fatigue.curve.region = static_cast<BodyRegion>(in.ConsumeIntegralInRange<int>(0, 6));
  o.fatigue.w_rest = number(in, 0.5, 30.0);
  o.fatigue.w_load = number(in, 0.5, 30.0);
  o.f_guard = number(in, 0.0, 1.0);
  o.beta = number(in, 0.0, 1.0);
  o.comfort_k = number(in, 0.0, 10.0);
  o.v_max = number(in, 0.0, 10.0);
  o.max_iterations = in.ConsumeIntegralInRange<int>(-1, 12);
  o.ik.damping = number(in, 0.0, 1.0);
  o.max_step = number(in, 0.0, 0.5);
  return o;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const Skeleton sk = build_skeleton(in);
  const SimulationOptions options = build_options(in);
  // Histories within the caps can still be 512 MB (one day's window on many half-joints):
  // valid, but far too slow for thousands of runs a second. The caps themselves are
  // tested in tests/native/test_input_limits.cpp.
  if (std::max(options.fatigue.w_rest, options.fatigue.w_load) > 60.0) return 0;
  try {
    Simulation sim(sk, std::nullopt, options);
    LoadCase lc;
    if (in.ConsumeBool()) lc.gravity = vec3(in, 20.0);
    const int loads = in.ConsumeIntegralInRange<int>(0, 3);
    for (int k = 0; k < loads; ++k)
      lc.loads.push_back({bone_ref(in, sk), vec3(in), vec3(in, 200.0)});
    const int supports = in.ConsumeIntegralInRange<int>(0, 3);
    for (int k = 0; k < supports; ++k) lc.supports.push_back({bone_ref(in, sk), vec3(in)});
    try {
      sim.set_loads(lc);
    } catch (const Error&) {
    }
    const int tasks = in.ConsumeIntegralInRange<int>(0, 3);
    for (int k = 0; k < tasks; ++k) {
      Task t;
      t.kind = static_cast<TaskKind>(in.ConsumeIntegralInRange<int>(0, 2));
      t.bone = bone_ref(in, sk);
      t.point = vec3(in);
      t.axes = {in.ConsumeBool(), in.ConsumeBool(), in.ConsumeBool()};
      t.target_position = vec3(in);
      t.target_support_centre = in.ConsumeBool();
      t.target_com = Eigen::Vector2d(number(in), number(in));
      t.priority = in.ConsumeIntegralInRange<int>(-1, 3);
      t.weight = number(in, 0.0, 5.0);
      t.chain_length = in.ConsumeIntegralInRange<int>(-1, 4);
      try {
        sim.add_task(t);
      } catch (const Error&) {
      }
    }
    if (in.ConsumeBool()) {
      Eigen::VectorXd q(sim.dof_count());
      for (Eigen::Index d = 0; d < q.size(); ++d) q[d] = number(in, -3.0, 3.0);
      try {
        sim.set_angles(q);
      } catch (const Error&) {
      }
    }
    if (in.ConsumeBool()) {
      Eigen::VectorXd f(sim.half_joint_count());
      for (Eigen::Index h = 0; h < f.size(); ++h) f[h] = number(in, 0.0, 1.0);
      try {
        sim.set_fatigue(f);
      } catch (const Error&) {
      }
    }
    const std::string saved = sim.serialize_state();
    const int steps = in.ConsumeIntegralInRange<int>(1, 3);
    std::vector<double> fatigue_after;
    for (int s = 0; s < steps; ++s) {
      const double dt_anim = number(in, 0.001, 0.2), dt_sim = number(in, 0.001, 5.0);
      try {
        const SimulationFrame& f = sim.step(dt_anim, dt_sim);
        halfjoint::fuzz::require_finite_output(f.angles, "angles");
        halfjoint::fuzz::require_finite_output(f.muscle_torque, "muscle torque");
        halfjoint::fuzz::require_finite_output(f.strength, "strength");
        halfjoint::fuzz::require_finite_output(f.fatigue, "fatigue");
        halfjoint::fuzz::require_finite_output(f.mdr, "mdr");
        halfjoint::fuzz::require_finite_output(f.task_errors, "task errors");
        for (Eigen::Index h = 0; h < f.fatigue.size(); ++h) {
          if (!(f.fatigue[h] >= 0.0 && f.fatigue[h] <= 1.0)) {
            halfjoint::fuzz::finding("fatigue outside [0, 1]");
          }
        }
      } catch (const Error&) {
      }
    }
    const SimulationFrame& ev = sim.evaluate();
    halfjoint::fuzz::require_finite_output(ev.torque, "evaluate torque");
    // Round trip: the saved bytes restore and serialize to the same bytes.
    sim.deserialize_state(saved);
    if (sim.serialize_state() != saved) halfjoint::fuzz::finding("state round trip differs");
  } catch (const Error&) {
  }
  return 0;
}
