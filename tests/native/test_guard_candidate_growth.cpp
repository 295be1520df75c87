// PrioritizedIk keeps its guard candidates when their storage grows (it starts with room
// for max(4, 2 n) of them): a binding guard added before the growth still binds after it.
#include <gtest/gtest.h>

#include "halfjoint/prioritized_ik.hpp"

using namespace halfjoint;

namespace {

// Two dofs, one level asking dq0 + dq1 = 1; the guard g = (1, 0), b = 0 forbids moving dof
// 0, so dof 0 stays (0 exactly) and dof 1 does the level's work; `harmless` candidates
// g = (0, -1) are never active (g dq = -dq1 < 0).
Eigen::Vector2d solve_with(int harmless, PrioritizedIkReport& report, int* candidates) {
  PrioritizedIk ik;
  ik.resize(2);
  const int level = ik.add_level(1);
  ik.jacobian(level) << 1.0, 1.0;
  ik.error(level) << 1.0;
  ik.add_guard_candidate(Eigen::RowVector2d(1.0, 0.0), 0.0, 0.0);
  for (int i = 0; i < harmless; ++i) ik.add_guard_candidate(Eigen::RowVector2d(0.0, -1.0), 0, 0);
  *candidates = ik.guard_candidate_count();
  const Eigen::Vector2d inf = Eigen::Vector2d::Constant(1e9);
  Eigen::Vector2d dq;
  ik.solve(-inf, inf, PrioritizedIkOptions{}, dq, &report);
  return dq;
}

}  // namespace

TEST(GuardCandidateGrowth, ACandidateFromBeforeTheGrowthStillBinds) {
  PrioritizedIkReport alone, grown;
  int n_alone = 0, n_grown = 0;
  const Eigen::Vector2d a = solve_with(0, alone, &n_alone);
  const Eigen::Vector2d b = solve_with(9, grown, &n_grown);  // 10 > 4: grows twice
  EXPECT_EQ(n_alone, 1);
  EXPECT_EQ(n_grown, 10);
  EXPECT_EQ(b[0], 0.0);
  // The level's damped step in the guard's null space: 1 / (1 + lambda^2).
  EXPECT_NEAR(b[1], 1.0 / (1.0 + 0.05 * 0.05), 1e-12);
  EXPECT_EQ(grown.active_guards, std::vector<int>{0});
  EXPECT_EQ(a, b);
}
