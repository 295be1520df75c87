// build_fatigue_arcs (fatigue_arcs.hpp): a dof with an unusable frame draws nothing, and a
// reference direction along the axis still gives arcs in the plane normal to the axis
// through the joint centre.
#include <gtest/gtest.h>

#include <cstdint>

#include "halfjoint/fatigue_arcs.hpp"

using namespace halfjoint;

TEST(FatigueArcFrames, UnusableFramesDrawNothing) {
  const glm::dvec3 origins[2] = {{0, 0, 0}, {0, 0, 0}};
  const glm::dvec3 axes[2] = {{1, 0, 0}, {0, 1, 0}};
  const glm::dvec3 refs[2] = {{0, 1, 0}, {1, 0, 0}};
  const double radii[2] = {0.0, -0.1};  // a radius must be > 0
  const double fatigue[4] = {0.5, 0.5, 0.5, 0.5};
  FatigueArcInput in;
  in.dof_count = 2;
  in.origins = origins;
  in.axes = axes;
  in.ref_dirs = refs;
  in.radii = radii;
  in.fatigue = fatigue;
  ArcBatch batch;
  build_fatigue_arcs(in, FatigueArcOptions{}, batch);
  EXPECT_TRUE(batch.positions.empty());
}

TEST(FatigueArcFrames, AReferenceAlongTheAxisStillGivesArcsNormalToIt) {
  // Smallest axis component y: the perpendicular is taken from world y.
  const glm::dvec3 origin(0.3, -0.2, 1.0);
  const glm::dvec3 axis(1.0, 0.1, 0.5);
  const double radius = 0.15;
  const double fatigue[2] = {0.8, 0.4};
  FatigueArcInput in;
  in.dof_count = 1;
  in.origins = &origin;
  in.axes = &axis;
  in.ref_dirs = &axis;
  in.radii = &radius;
  in.fatigue = fatigue;
  ArcBatch batch;
  build_fatigue_arcs(in, FatigueArcOptions{}, batch);
  ASSERT_FALSE(batch.positions.empty());
  const glm::dvec3 a = glm::normalize(axis);
  for (const glm::vec3& p : batch.positions) {
    const glm::dvec3 r = glm::dvec3(p) - origin;
    EXPECT_NEAR(glm::dot(r, a), 0.0, 1e-6);  // in the plane (float positions); NaN fails
  }
}
