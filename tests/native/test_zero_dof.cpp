// Skeletons without half-joints (a 0-dof skeleton once crashed Simulation::step with
// SIGSEGV in ik_iteration). A rigid body has nothing to fatigue and nothing to move: every
// path (step, evaluate, save/restore, tasks, strength, overlay arcs) gives an empty, valid
// answer or a clear Error, and time still advances.
#include <gtest/gtest.h>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue_arcs.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/strength.hpp"

using namespace halfjoint;

namespace {

// The reproduction: one 1 kg bone with no rotation axes.
Skeleton rigid_bone() {
  Skeleton sk;
  BoneSpec b;
  b.name = "a";
  b.head = Vec3(0, 0, 0);
  b.tail = Vec3(1, 0, 0);
  b.mass = 1.0;
  sk.add_bone(b);
  return sk;
}

void expect_empty_frame(const SimulationFrame& f) {
  EXPECT_EQ(f.angles.size(), 0);
  EXPECT_EQ(f.muscle_torque.size(), 0);
  for (const Eigen::VectorXd* v :
       {&f.torque, &f.st0, &f.strength, &f.normalized_torque, &f.mht, &f.fatigue_factor,
        &f.recovery_factor, &f.mean_normalized_torque, &f.window, &f.mdr, &f.fatigue}) {
    EXPECT_EQ(v->size(), 0);
  }
  EXPECT_EQ(f.overloaded.size(), 0);
  EXPECT_EQ(f.exhausted.size(), 0);
  EXPECT_TRUE(f.active_guards.empty());
}

}  // namespace

TEST(ZeroDof, StepIsAnEmptyFrameAndTimeAdvances) {
  Simulation sim(rigid_bone());
  ASSERT_EQ(sim.dof_count(), 0);
  ASSERT_EQ(sim.half_joint_count(), 0);
  for (int i = 1; i <= 48; ++i) {
    const SimulationFrame& f = sim.step(1.0 / 24, 1.0 / 24);
    expect_empty_frame(f);
    EXPECT_EQ(f.iterations, 0);
    EXPECT_TRUE(f.converged);              // nothing to solve
    EXPECT_NEAR(f.time, i / 24.0, 1e-12);  // a sum of dt_sim
  }
  EXPECT_NEAR(sim.time(), 2.0, 1e-12);
}

TEST(ZeroDof, EveryOptionCombinationSteps) {
  // Guards, comfort and both activations run code that took the max of empty vectors.
  for (bool guards : {false, true}) {
    for (bool comfort : {false, true}) {
      for (GuardActivation a : {GuardActivation::Inequality, GuardActivation::Raise}) {
        SimulationOptions o;
        o.guards = guards;
        o.comfort = comfort;
        o.guard_activation = a;
        o.fatigue.model = FatigueModelKind::ThreeCompartment;
        Simulation sim(rigid_bone(), std::nullopt, o);
        LoadCase loads;
        loads.loads.push_back({0, Vec3(1, 0, 0), Vec3(0, 0, -100)});
        loads.supports.push_back({0, Vec3(0, 0, 0)});
        sim.set_loads(loads);
        expect_empty_frame(sim.step(0.1, 0.1));
      }
    }
  }
}

TEST(ZeroDof, NoBonesAtAll) {
  Simulation sim{Skeleton()};
  expect_empty_frame(sim.step(1.0 / 24, 1.0));
  expect_empty_frame(sim.evaluate());
  EXPECT_DOUBLE_EQ(sim.time(), 1.0);
}

TEST(ZeroDof, EvaluateSaveAndRestore) {
  Simulation sim(rigid_bone());
  expect_empty_frame(sim.evaluate());
  sim.set_angles(Eigen::VectorXd());
  sim.set_fatigue(Eigen::VectorXd());
  const SimulationState s = sim.save_state();
  const std::string bytes = sim.serialize_state();
  sim.step(0.5, 0.5);
  sim.restore_state(s);
  EXPECT_DOUBLE_EQ(sim.time(), 0.0);
  sim.step(0.5, 0.5);
  sim.deserialize_state(bytes);
  EXPECT_DOUBLE_EQ(sim.time(), 0.0);
  EXPECT_EQ(sim.serialize_state(), bytes);
}

TEST(ZeroDof, TasksAreRefusedWithAClearError) {
  Simulation sim(rigid_bone());
  Task t;
  t.bone = 0;
  t.target_position = Vec3(1, 0, 0);
  try {
    sim.add_task(t);
    FAIL() << "a 3-row task on a 0-dof skeleton was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("0 dofs"), std::string::npos) << e.what();
  }
  Task com;
  com.kind = TaskKind::CenterOfMass;
  EXPECT_THROW(sim.add_task(com), Error);
  EXPECT_EQ(sim.task_count(), 0);
  EXPECT_THROW(sim.half_joint_fatigue(0), Error);
}

TEST(ZeroDof, StrengthAndFatigueOfNothing) {
  const Skeleton sk = rigid_bone();
  StrengthModel sm(sk);
  EXPECT_EQ(sm.half_joint_count(), 0);
  Workspace ws(sk);
  sm.evaluate(sk, ws, nullptr, nullptr, nullptr, nullptr);
  FatigueBank bank(0, FatigueParams{});
  bank.step(nullptr, nullptr, 1.0);
  bank.evaluate(nullptr, nullptr, {});
  bank.restore(bank.save());
  EXPECT_EQ(bank.size(), 0u);
}

TEST(ZeroDof, OverlayArcsOfNoDofsAreAnEmptyBatch) {
  FatigueArcInput in;  // dof_count 0, every pointer null
  ArcBatch batch;
  batch.positions.resize(5);
  build_fatigue_arcs(in, {}, batch);
  EXPECT_TRUE(batch.positions.empty());
  EXPECT_TRUE(batch.colors.empty());
}
