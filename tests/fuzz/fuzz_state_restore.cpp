// Fuzz harness (a): Simulation::deserialize_state / restore_state from arbitrary bytes
// (docs/RELIABILITY.md). The first byte picks how the rest is used:
//   0: the bytes as they are (magic, length and checksum checks);
//   1: the bytes with their trailing checksum recomputed, so that the parser and the range
//      checks behind the checksum see arbitrary content;
//   2: a valid state of the simulation with a few (offset, value) edits from the input,
//      resealed: near-valid states, where the range checks matter most.
// A restore that succeeds is followed by a step and an evaluate whose outputs must be
// finite. Simulations: the paper's arm with the paper model and with the
// three-compartment model (every other input byte picks one).
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_support.hpp"
#include "halfjoint/hash.hpp"
#include "halfjoint/simulation.hpp"
#include "test_support.hpp"

using namespace halfjoint;

namespace {

Simulation make(bool three_compartment) {
  SimulationOptions o;
  if (three_compartment) o.fatigue.model = FatigueModelKind::ThreeCompartment;
  o.fatigue.w_rest = 2.0;  // small histories: the fuzzer's edits land everywhere
  o.fatigue.w_load = 1.0;
  Simulation sim(halfjoint::test::make_arm(), std::nullopt, o);
  LoadCase loads;
  loads.loads.push_back({2, Vec3(0, 0, -0.59), Vec3(0, 0, -4.0 * 9.81)});
  sim.set_loads(loads);
  Task reach;
  reach.bone = 2;
  reach.point = Vec3(0, 0, -0.59);
  reach.axes = {false, false, true};
  reach.target_position = Vec3(0, -0.3, -0.25);
  sim.add_task(reach);
  sim.set_angles(Eigen::Vector2d(1.0, 1.2));
  for (int i = 0; i < 30; ++i) sim.step(1.0 / 24, 0.5);
  return sim;
}

struct Fixture {
  Simulation sim;
  std::string valid;
  explicit Fixture(bool tc) : sim(make(tc)), valid(sim.serialize_state()) {}
};

void reseal(std::string& bytes) {
  if (bytes.size() < 8) return;
  const std::uint64_t h = halfjoint::xxh64(bytes.data(), bytes.size() - 8);
  std::memcpy(&bytes[bytes.size() - 8], &h, 8);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Fixture paper(false), tc(true);
  if (size < 1) return 0;
  FuzzedDataProvider in(data, size);
  const int mode = in.ConsumeIntegralInRange<int>(0, 2);
  Fixture& f = in.ConsumeBool() ? tc : paper;
  std::string bytes;
  if (mode == 2) {
    bytes = f.valid;
    const int edits = in.ConsumeIntegralInRange<int>(1, 4);
    for (int e = 0; e < edits && in.remaining_bytes() > 0; ++e) {
      const std::size_t at = in.ConsumeIntegralInRange<std::size_t>(0, bytes.size() - 1);
      if (in.ConsumeBool() && at + 8 <= bytes.size()) {
        const double v = halfjoint::fuzz::number(in);
        std::memcpy(&bytes[at], &v, 8);
      } else {
        bytes[at] = static_cast<char>(in.ConsumeIntegral<std::uint8_t>());
      }
    }
    reseal(bytes);
  } else {
    bytes = in.ConsumeRemainingBytesAsString();
    if (mode == 1) reseal(bytes);
  }
  try {
    f.sim.deserialize_state(bytes);
  } catch (const halfjoint::Error&) {
    return 0;  // refused: the expected answer for almost every input
  }
  try {
    const SimulationFrame& fr = f.sim.step(1.0 / 24, 0.5);
    halfjoint::fuzz::require_finite_output(fr.angles, "angles after a restored state");
    halfjoint::fuzz::require_finite_output(fr.fatigue, "fatigue after a restored state");
    halfjoint::fuzz::require_finite_output(fr.mean_normalized_torque, "mean T after restore");
    for (double v : f.sim.fatigue()) {
      if (!(v >= 0.0 && v <= 1.0)) halfjoint::fuzz::finding("fatigue outside [0, 1]");
    }
    const SimulationFrame& ev = f.sim.evaluate();
    halfjoint::fuzz::require_finite_output(ev.mdr, "mdr after a restored state");
  } catch (const halfjoint::Error&) {
  }
  f.sim.deserialize_state(f.valid);  // the next input starts from the same state
  return 0;
}
