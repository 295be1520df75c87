// Saved states with a fingerprint and a checksum (state_format.hpp): the hash is
// XXH64 (checked on the published vectors), a state restores bit for bit into the
// simulation that saved it, and is refused, with nothing changed, when it comes from
// another skeleton, strength model, fatigue model or options, when a byte is damaged, or
// when a value is out of range.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/hash.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/state_format.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

// Test vectors of the xxHash reference (xxhsum -H1, Python xxhash.xxh64 docs), seed 0.
TEST(Xxh64, PublishedVectors) {
  auto h = [](const std::string& s) { return xxh64(s.data(), s.size()); };
  EXPECT_EQ(h(""), 0xEF46DB3751D8E999ULL);
  EXPECT_EQ(h("a"), 0xD24EC4F1A98C6E5BULL);
  EXPECT_EQ(h("abc"), 0x44BC2CF5AD770999ULL);
  // 39 bytes: one 32-byte stripe, then the 4-byte and single-byte tails.
  EXPECT_EQ(h("Nobody inspects the spammish repetition"), 0xFBCEA83C8A378BF1ULL);
}

TEST(Xxh64, EverySingleByteFlipChangesTheHash) {
  std::string s(200, '\0');
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<char>(i * 37 + 11);
  const std::uint64_t base = xxh64(s.data(), s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    std::string t = s;
    t[i] = static_cast<char>(t[i] ^ 0x01);
    EXPECT_NE(xxh64(t.data(), t.size()), base) << i;
  }
}

// The paper's 2-dof arm holding 4 kg, stepped for a while so that fatigue, histories and
// angles are all non-trivial.
Simulation arm_simulation(const SimulationOptions& o = {}) {
  Simulation sim(make_arm(), std::nullopt, o);
  LoadCase loads;
  loads.loads.push_back({2, Vec3(0, 0, -0.59), Vec3(0, 0, -4.0 * 9.81)});
  sim.set_loads(loads);
  sim.set_angles(Eigen::Vector2d(1.0, 1.0));
  return sim;
}

void run(Simulation& sim, int frames) {
  for (int i = 0; i < frames; ++i) sim.step(1.0 / 24, 0.5);
}

// Offset of the first fatigue value in the byte image: magic, fingerprint, angles
// (count + n values), time, frame, fatigue count.
std::size_t fatigue_offset(int dofs) { return 8 + 32 + 8 + 8 * dofs + 8 + 8 + 8; }

// Recomputes the trailing checksum after a deliberate edit (a "well-formed" forgery).
void reseal(std::string& bytes) {
  const std::uint64_t h = xxh64(bytes.data(), bytes.size() - 8);
  std::memcpy(&bytes[bytes.size() - 8], &h, 8);
}

void expect_refused(Simulation& sim, const std::string& bytes, const std::string& words) {
  const std::string before = sim.serialize_state();
  try {
    sim.deserialize_state(bytes);
    FAIL() << "accepted; expected an Error containing '" << words << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
  EXPECT_EQ(sim.serialize_state(), before) << "a refused state changed the simulation";
}

}  // namespace

TEST(StateFormat, RoundTripIsBitIdentical) {
  Simulation sim = arm_simulation();
  run(sim, 50);
  const std::string bytes = sim.serialize_state();
  Simulation other = arm_simulation();
  other.deserialize_state(bytes);
  EXPECT_EQ(other.serialize_state(), bytes);
  for (int i = 0; i < 30; ++i) {
    const SimulationFrame& a = sim.step(1.0 / 24, 0.5);
    const SimulationFrame& b = other.step(1.0 / 24, 0.5);
    ASSERT_EQ(std::memcmp(a.fatigue.data(), b.fatigue.data(), a.fatigue.size() * 8), 0) << i;
    ASSERT_EQ(std::memcmp(a.angles.data(), b.angles.data(), a.angles.size() * 8), 0) << i;
  }
  // The in-memory state carries the same fingerprint and restores as well.
  const SimulationState s = sim.save_state();
  EXPECT_EQ(s.fingerprint, sim.fingerprint());
  other.restore_state(s);
  EXPECT_EQ(other.serialize_state(), sim.serialize_state());
}

TEST(StateFormat, EveryFlippedByteIsRefused) {
  Simulation sim = arm_simulation();
  run(sim, 10);
  const std::string bytes = sim.serialize_state();
  // Every byte of the header and the small arrays, then a stride through the histories.
  for (std::size_t i = 0; i < bytes.size(); i += (i < 400 ? 1 : 997)) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ 0x10);
    EXPECT_THROW(sim.deserialize_state(bad), Error) << "byte " << i;
  }
  expect_refused(sim, bytes.substr(0, bytes.size() - 1), "corrupted or truncated");
  expect_refused(sim, bytes + "x", "corrupted or truncated");
  expect_refused(sim, "garbage", "not a saved simulation state");
  std::string v1 = bytes;
  v1[7] = '1';
  expect_refused(sim, v1, "old format");
}

TEST(StateFormat, FatigueOverwrittenWithSevenIsRefused) {
  // The case: a fatigue slot set to 7.0 was accepted and then reported as 7.
  Simulation sim = arm_simulation();
  run(sim, 10);
  std::string bytes = sim.serialize_state();
  const double seven = 7.0;
  std::memcpy(&bytes[fatigue_offset(2) + 8], &seven, 8);  // fatigue[1]
  expect_refused(sim, bytes, "corrupted");
  reseal(bytes);  // even with a valid checksum, the value is out of range
  expect_refused(sim, bytes, "fatigue[1] must be in [0, 1], got 7");
  // The same through the in-memory state.
  SimulationState s = sim.save_state();
  s.fatigue.fatigue[1] = 7.0;
  EXPECT_THROW(sim.restore_state(s), Error);
  EXPECT_LE(sim.fatigue()[1], 1.0);
}

TEST(StateFormat, OutOfRangeValuesAreRefused) {
  Simulation sim = arm_simulation();
  run(sim, 30);
  const SimulationState good = sim.save_state();
  const std::string before = sim.serialize_state();
  auto refused = [&](const SimulationState& s, const char* words) {
    try {
      sim.restore_state(s);
      ADD_FAILURE() << "accepted: " << words;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
    EXPECT_EQ(sim.serialize_state(), before);
  };
  SimulationState s = good;
  s.angles[0] = std::nan("");
  refused(s, "angles[0]");
  s = good;
  s.time = -1.0;
  refused(s, "time");
  s = good;
  s.frame = -3;
  refused(s, "frame");
  s = good;
  s.fatigue.MF[2] = 0.5;  // pools no longer sum to 1
  refused(s, "MA + MF + MR");
  s = good;
  s.fatigue.MA[0] = -0.1;
  refused(s, "MA[0]");
  s = good;
  s.fatigue.history[1].t_now = std::numeric_limits<double>::infinity();
  refused(s, "history[1].t_now");
  s = good;
  s.fatigue.history[0].head = 1 << 30;  // would index outside the ring
  refused(s, "ring slot");
  s = good;
  s.fatigue.history[0].k_last += 5;
  refused(s, "grid sample");
  s = good;
  s.fatigue.ring[3] = std::nan("");
  refused(s, "sample 3");
  s = good;
  s.fatigue.ring.pop_back();
  refused(s, "does not match");
  sim.restore_state(good);  // and the good one still restores
}

TEST(StateFormat, StateOfAnotherSkeletonWithTheSameDofCountIsRefused) {
  Simulation sim = arm_simulation();
  run(sim, 10);
  const std::string bytes = sim.serialize_state();
  // Same bones and dofs, one mass changed: same shapes, different physics.
  Skeleton heavier = make_arm();
  heavier.set_mass(1, heavier.bone(1).mass + 1.0, heavier.bone(1).com);
  Simulation other(heavier);
  ASSERT_EQ(other.dof_count(), sim.dof_count());
  expect_refused(other, bytes, "different skeleton");
  // A joint limit changed.
  Skeleton arm = make_arm();
  Skeleton limited;
  for (const Bone& b : arm.bones()) {
    BoneSpec spec;
    spec.name = b.name;
    spec.parent = b.parent;
    spec.head = b.head;
    spec.tail = b.tail;
    spec.mass = b.mass;
    spec.com = b.com;
    for (int k = 0; k < b.dof_count; ++k) {
      spec.axes.push_back(arm.dof(b.first_dof + k).axis);
      spec.limits.push_back({-3.0, 3.0});
    }
    limited.add_bone(spec);
  }
  Simulation with_limits(limited);
  expect_refused(with_limits, bytes, "different skeleton");
}

TEST(StateFormat, PaperStateIntoAThreeCompartmentSimulationIsRefused) {
  Simulation paper = arm_simulation();
  run(paper, 10);
  SimulationOptions o;
  o.fatigue.model = FatigueModelKind::ThreeCompartment;
  Simulation tc = arm_simulation(o);
  expect_refused(tc, paper.serialize_state(), "different fatigue model");
  EXPECT_THROW(tc.restore_state(paper.save_state()), Error);
  // One half-joint's model changed after the save: that state no longer fits either.
  const std::string before = paper.serialize_state();
  FatigueParams elbow;
  elbow.curve.kind = EnduranceCurveKind::FreyLaw;
  elbow.curve.region = BodyRegion::Elbow;
  paper.set_half_joint_fatigue(2, elbow);
  expect_refused(paper, before, "different fatigue model");
}

TEST(StateFormat, OtherStrengthOrOptionsAreRefusedAndNamed) {
  Simulation sim = arm_simulation();
  const std::string bytes = sim.serialize_state();
  StrengthModel strong(make_arm());
  strong.set_constant(0, 120.0);
  Simulation other(make_arm(), strong);
  expect_refused(other, bytes, "different strength model");
  StrengthModel passive(make_arm());
  StrengthAssignment none;
  none.action = kPassiveAction;  // stored as generic: only action() tells them apart
  passive.assign(1, none);
  Simulation with_passive(make_arm(), passive);
  expect_refused(with_passive, bytes, "different strength model");
  SimulationOptions o;
  o.f_guard = 0.5;
  Simulation opts = arm_simulation(o);
  expect_refused(opts, bytes, "different options");
  // Everything different at once: every part is named.
  SimulationOptions all;
  all.beta = 0.1;
  all.fatigue.w_rest = 60.0;
  Skeleton sk = make_arm();
  sk.set_mass(0, 3.0, 0.5);
  StrengthModel strong_too(sk);
  strong_too.set_constant(1, 80.0);
  Simulation everything(sk, strong_too, all);
  expect_refused(everything, bytes,
                 "skeleton (bones, axes, limits, masses), strength model, "
                 "fatigue model, options");
}
