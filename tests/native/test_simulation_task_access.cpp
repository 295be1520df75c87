// The Simulation's task accessors and state plumbing that the frame tests do not reach:
// reading and retargeting tasks of each kind, enabling a task onto a full level, the
// state's size, raw bytes and decode, refused states and steps past the time limit, a
// start outside the joint range pulled back at v_max, and passive half-joints without a
// guard (simulation.hpp).
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/state_format.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

SimulationOptions still_options() {
  SimulationOptions opt;
  opt.guards = false;
  opt.comfort = false;
  return opt;
}

Task hand_height() {
  Task t;
  t.bone = 2;
  t.point = Vec3(0, 0, -0.59);
  t.axes = {false, false, true};
  t.target_position = Vec3(0, 0, -0.3);
  return t;
}

}  // namespace

TEST(SimulationTaskAccess, ReadsAndRetargetsEachKind) {
  Simulation sim(make_arm(), std::nullopt, still_options());
  const int reach = sim.add_task(hand_height());
  Task elbow;
  elbow.kind = TaskKind::Orientation;
  elbow.bone = 1;
  elbow.enabled = false;  // 3 rows: more than the arm's 2 dofs on any level
  const int turn = sim.add_task(elbow);
  Task com;
  com.kind = TaskKind::CenterOfMass;
  com.enabled = false;  // 2 more rows on level 0 would exceed the arm's 2 dofs
  com.target_support_centre = false;
  const int centre = sim.add_task(com);

  EXPECT_EQ(sim.task(turn).bone, 1);
  EXPECT_EQ(error_of([&] { sim.task(3); }), "task id 3 out of range (3 tasks)");
  EXPECT_EQ(error_of([&] { sim.set_position_target(turn, Vec3::Zero()); }),
            "task 1: not a position task");
  EXPECT_EQ(error_of([&] { sim.set_com_target(reach, std::nullopt); }),
            "task 0: not a centre-of-mass task");

  const Mat3 bent = Eigen::AngleAxisd(-0.4, Vec3::UnitX()).toRotationMatrix();
  sim.set_orientation_target(turn, bent);
  EXPECT_TRUE(sim.task(turn).target_rotation.isApprox(bent, 0.0));
  sim.set_com_target(centre, Eigen::Vector2d(0.1, -0.2));
  EXPECT_FALSE(sim.task(centre).target_support_centre);
  EXPECT_EQ(sim.task(centre).target_com, Eigen::Vector2d(0.1, -0.2));
  sim.set_com_target(centre, std::nullopt);
  EXPECT_TRUE(sim.task(centre).target_support_centre);

  EXPECT_EQ(error_of([&] { sim.set_task_enabled(centre, true); }),
            "priority level 0 would have 3 rows, more than the 2 dofs");
  EXPECT_FALSE(sim.task(centre).enabled);
  sim.set_task_enabled(reach, false);
  sim.set_task_enabled(centre, true);  // now level 0 has its 2 rows
  EXPECT_TRUE(sim.task(centre).enabled);

  // At q = (a, b) about -x: the forearm's head is the elbow, (0, -0.2817 sin a, -0.2817 cos a)
  // (a rotation by -a about x takes -z to (0, -sin a, -cos a): forward, the arm faces -y);
  // the forearm is turned by -(a + b) about x.
  const double a = 30 * kDeg, b = 45 * kDeg;
  sim.set_angles(Eigen::Vector2d(a, b));
  EXPECT_TRUE(sim.task_position(turn).isApprox(
      Vec3(0, -0.2817 * std::sin(a), -0.2817 * std::cos(a)), 1e-12));
  EXPECT_TRUE(sim.task_rotation(turn).isApprox(
      Eigen::AngleAxisd(-(a + b), Vec3::UnitX()).toRotationMatrix(), 1e-12));
  EXPECT_EQ(sim.task_rotation(reach), Mat3::Identity());  // not an orientation task
  // The hand's point 0.59 m below the shoulder at rest: 0.2817 m of upper arm, then 0.3083 m
  // along the forearm's direction.
  EXPECT_TRUE(
      sim.task_position(reach).isApprox(Vec3(0, -0.2817 * std::sin(a), -0.2817 * std::cos(a)) +
                                            0.3083 * Vec3(0, -std::sin(a + b), -std::cos(a + b)),
                                        1e-12));
  // The centre of mass from the three segments (make_arm: de Leva fractions of 73 kg).
  const double m1 = 0.0271 * 73, m2 = 0.0162 * 73, m3 = 0.0061 * 73;
  const Vec3 elbow_at(0, -0.2817 * std::sin(a), -0.2817 * std::cos(a));
  const Vec3 forearm_dir(0, -std::sin(a + b), -std::cos(a + b));
  const Vec3 c1 = 0.5772 * elbow_at;
  const Vec3 c2 = elbow_at + 0.4574 * 0.2689 * forearm_dir;
  const Vec3 c3 = elbow_at + (0.2689 + 0.79 * 0.0862) * forearm_dir;
  EXPECT_TRUE(
      sim.task_position(centre).isApprox((m1 * c1 + m2 * c2 + m3 * c3) / (m1 + m2 + m3), 1e-12));
}

TEST(SimulationTaskAccess, StateBytesSizeAndDecode) {
  Simulation sim(make_arm(), std::nullopt, still_options());
  sim.add_task(hand_height());
  sim.set_angles(Eigen::Vector2d(0.3, 0.2));
  for (int i = 0; i < 5; ++i) sim.step(1.0 / 24, 1.0);
  const std::string bytes = sim.serialize_state();
  ASSERT_EQ(sim.serialized_state_size(), bytes.size());
  std::string raw(sim.serialized_state_size(), '\0');
  sim.serialize_state(raw.data());
  EXPECT_EQ(raw, bytes);
  const SimulationState decoded = decode_state(bytes), saved = sim.save_state();
  EXPECT_EQ(decoded.angles, saved.angles);
  EXPECT_EQ(decoded.time, 5.0);
  EXPECT_EQ(decoded.frame, saved.frame);
  EXPECT_EQ(decoded.fatigue.fatigue, saved.fatigue.fatigue);
  EXPECT_TRUE(decoded.fingerprint == saved.fingerprint);
}

TEST(SimulationTaskAccess, RefusedStatesAndTheTimeLimit) {
  Simulation sim(make_arm(), std::nullopt, still_options());
  SimulationState state = sim.save_state();
  state.angles = Eigen::VectorXd::Zero(3);
  EXPECT_EQ(error_of([&] { sim.restore_state(state); }),
            "restore_state: the state has 3 angles, the skeleton 2 dofs");
  state = sim.save_state();
  state.time = kMaxSimulatedSeconds - 0.5;
  sim.restore_state(state);
  EXPECT_EQ(error_of([&] { sim.step(1.0 / 24, 1.0); }),
            "step: the simulated time would exceed the limit 1e+09 s (time 1e+09 s, dt_sim 1 s)");
  EXPECT_EQ(sim.time(), kMaxSimulatedSeconds - 0.5);
  // A strength model of another skeleton.
  Skeleton other;
  other.add_bone({"root", -1, Vec3(0, 0, 0), Vec3(0, 0, 1), {Vec3(1, 0, 0)}, {}, 1.0, 0.5});
  EXPECT_EQ(error_of([&] { Simulation(make_arm(), StrengthModel(other), still_options()); }),
            "strength: the strength model has 2 half-joints, the skeleton 4");
}

// MODEL.md 5: a dof starting outside its range moves back at most v_max dt_anim per frame.
TEST(SimulationTaskAccess, AStartOutsideTheRangeIsPulledBackAtVMax) {
  Simulation sim(make_arm(), std::nullopt, still_options());
  const double reach = sim.options().v_max / 24.0;
  sim.set_angles(Eigen::Vector2d(200 * kDeg, 30 * kDeg));  // the shoulder's range ends at 180
  sim.step(1.0 / 24, 1.0 / 24);
  EXPECT_NEAR(sim.angles()[0], 200 * kDeg - reach, 1e-12);
  sim.set_angles(Eigen::Vector2d(0.0, -20 * kDeg));  // the elbow's starts at 0
  sim.step(1.0 / 24, 1.0 / 24);
  EXPECT_NEAR(sim.angles()[1], -20 * kDeg + reach, 1e-12);
}

// A passive half-joint (no muscle group drives it) gets no guard however fatigued.
TEST(SimulationTaskAccess, PassiveHalfJointsGetNoGuard) {
  auto run = [](const std::vector<int>& passive) {
    SimulationOptions opt;
    opt.comfort = false;
    const Skeleton arm = make_arm();
    StrengthModel sm(arm);
    StrengthAssignment a;
    a.action = kPassiveAction;
    for (int h : passive) sm.assign(h, a);
    Simulation sim(arm, sm, opt);
    LoadCase loads;
    loads.loads.push_back({2, Vec3(0, 0, -0.59), Vec3(0, 0, -4.0 * 9.81)});
    sim.set_loads(loads);
    sim.set_angles(Eigen::Vector2d(60 * kDeg, 60 * kDeg));
    Task t = hand_height();
    t.target_position = Vec3(0, 0, -0.25);
    sim.add_task(t);
    sim.set_fatigue(Eigen::VectorXd::Constant(4, 0.9));
    return sim.step(1.0 / 24, 0.5).active_guards;
  };
  const std::vector<int> guarded = run({});
  ASSERT_FALSE(guarded.empty());
  const std::vector<int> after = run(guarded);
  for (int h : guarded) {
    EXPECT_EQ(std::count(after.begin(), after.end(), h), 0) << "half-joint " << h;
  }
}
