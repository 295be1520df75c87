// Task::chain_length (Blender's IK chain_count): a task moves only the bones of its chain.
#include <gtest/gtest.h>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/tasks.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using halfjoint::test::Humanoid;
using halfjoint::test::make_humanoid;

namespace {

Task hand_reach(const Humanoid& h, int chain_length) {
  Task t;
  t.bone = h.hand_l;
  t.point = h.grip_l;
  t.target_position = h.grip_l + Vec3(-0.1, -0.25, -0.3);
  t.chain_length = chain_length;
  return t;
}

}  // namespace

TEST(TaskChain, JacobianColumnsAboveTheChainAreZero) {
  Humanoid h = make_humanoid();
  const Skeleton& sk = h.skeleton;
  Workspace ws(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), ws);
  Eigen::VectorXd e(3);
  Eigen::MatrixXd J(3, sk.dof_count()), scratch(3, sk.dof_count()), full(3, sk.dof_count());
  evaluate_task(sk, ws, hand_reach(h, 0), {}, FloorFrame{}, e, full, scratch);
  evaluate_task(sk, ws, hand_reach(h, 3), {}, FloorFrame{}, e, J,
                scratch);  // hand, forearm, upper arm
  int in_chain = 0;
  for (int d = 0; d < sk.dof_count(); ++d) {
    const int b = sk.dof(d).bone;
    const bool chain = b == h.hand_l || b == sk.bone(h.hand_l).parent ||
                       b == sk.bone(sk.bone(h.hand_l).parent).parent;
    if (chain) {
      ++in_chain;
      EXPECT_EQ(J.col(d), full.col(d)) << "dof " << d;
    } else {
      EXPECT_TRUE(J.col(d).isZero()) << "dof " << d << " of bone " << sk.bone(b).name;
    }
  }
  EXPECT_GT(in_chain, 3);
  EXPECT_GT(full.rightCols(sk.dof_count()).cwiseAbs().sum(), J.cwiseAbs().sum());
}

TEST(TaskChain, OnlyTheChainMovesForTheTask) {
  Humanoid h = make_humanoid();
  SimulationOptions options;
  options.comfort = false;  // comfort may move any dof; the test isolates the task
  Simulation sim(h.skeleton, std::nullopt, options);
  sim.add_task(hand_reach(h, 3));
  for (int i = 0; i < 48; ++i) sim.step(1.0 / 24, 1.0 / 24);
  const Skeleton& sk = h.skeleton;
  const int forearm = sk.bone(h.hand_l).parent;
  const int upper_arm = sk.bone(forearm).parent;
  for (int d = 0; d < sk.dof_count(); ++d) {
    const int b = sk.dof(d).bone;
    if (b != h.hand_l && b != forearm && b != upper_arm) {
      EXPECT_EQ(sim.angles()[d], 0.0) << "dof " << d << " of bone " << sk.bone(b).name;
    }
  }
  EXPECT_GT(sim.angles().cwiseAbs().maxCoeff(), 0.1);  // the arm did move
}

TEST(TaskChain, RejectsNegativeChainLength) {
  Humanoid h = make_humanoid();
  Simulation sim(h.skeleton);
  EXPECT_THROW(sim.add_task(hand_reach(h, -1)), Error);
}
