// update_fatigue_level (fatigue.hpp, MODEL.md 4.7), the one-step update on its own, by both
// integrators, with numbers worked by hand.
#include <gtest/gtest.h>

#include "halfjoint/fatigue.hpp"

using namespace halfjoint;

TEST(FatigueLevelUpdate, ExactIntegrator) {
  // Loaded: f + dt Ff / mht = 0.2 + 1 x 0.5 / 10.
  EXPECT_DOUBLE_EQ(update_fatigue_level(0.2, 1.0, 0.5, 0.0, 10.0, 20.0, Integrator::Exact), 0.25);
  // Resting: f - dt RF / mht(Tbar) = 0.2 - 1 / 20: a full rest clears f in exactly mdr.
  EXPECT_DOUBLE_EQ(update_fatigue_level(0.2, 1.0, 0.0, 1.0, 10.0, 20.0, Integrator::Exact), 0.15);
  // Clamped to [0, 1].
  EXPECT_EQ(update_fatigue_level(0.99, 1.0, 1.0, 0.0, 10.0, 20.0, Integrator::Exact), 1.0);
  EXPECT_EQ(update_fatigue_level(0.01, 1.0, 0.0, 1.0, 10.0, 20.0, Integrator::Exact), 0.0);
}

TEST(FatigueLevelUpdate, PaperEulerIntegrator) {
  // The printed f + dt Ff / mht - dt RF / mdr with mdr = mht(Tbar) f = 20 x 0.2 = 4 s:
  // 0.2 + 0.05 - 0.4 / 4.
  EXPECT_DOUBLE_EQ(update_fatigue_level(0.2, 1.0, 0.5, 0.4, 10.0, 20.0, Integrator::PaperEuler),
                   0.15);
  // f = 0: nothing to recover (no 0 / 0), only the load term.
  EXPECT_DOUBLE_EQ(update_fatigue_level(0.0, 1.0, 0.5, 0.4, 10.0, 20.0, Integrator::PaperEuler),
                   0.05);
  EXPECT_EQ(update_fatigue_level(0.2, 1.0, 0.0, 1.0, 10.0, 20.0, Integrator::PaperEuler), 0.0);
}
