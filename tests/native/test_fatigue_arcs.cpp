// The fatigue semicircles (paper section 5, Figure 3), measured from the batch vertices:
// extent pi f, the pair on opposite sides, the plane and radius, colours and marks.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "halfjoint/errors.hpp"
#include "halfjoint/fatigue_arcs.hpp"

using namespace halfjoint;

namespace {

constexpr double kPi = 3.14159265358979323846;

// One dof, axis z through `origin`, reference x: angles are atan2(y, x) about the origin.
struct OneDof {
  glm::dvec3 origin{0.5, -0.25, 1.0};
  glm::dvec3 axis{0.0, 0.0, 2.0};  // not unit on purpose
  glm::dvec3 ref{1.0, 0.0, 0.7};   // not perpendicular on purpose
  double radius = 0.2;
  double fatigue[2] = {0.0, 0.0};
  std::uint8_t flags[2] = {0, 0};

  ArcBatch build(bool guide = false, int segments_per_pi = 24) const {
    FatigueArcInput in;
    in.dof_count = 1;
    in.origins = &origin;
    in.axes = &axis;
    in.ref_dirs = &ref;
    in.radii = &radius;
    in.fatigue = fatigue;
    in.flags = flags;
    FatigueArcOptions o;
    o.guide = guide;
    o.segments_per_pi = segments_per_pi;
    ArcBatch out;
    build_fatigue_arcs(in, o, out);
    return out;
  }
};

bool same_color(const glm::vec4& c, const glm::vec3& rgb) {
  return std::abs(c.r - rgb.r) < 1e-6f && std::abs(c.g - rgb.g) < 1e-6f &&
         std::abs(c.b - rgb.b) < 1e-6f;
}

// Signed angles (about +z from +x) of the vertices whose colour is `rgb`.
std::vector<double> angles_of(const ArcBatch& b, const glm::dvec3& origin, const glm::vec3& rgb) {
  std::vector<double> out;
  for (size_t i = 0; i < b.positions.size(); ++i) {
    if (!same_color(b.colors[i], rgb)) continue;
    const glm::dvec3 p = glm::dvec3(b.positions[i]) - origin;
    out.push_back(std::atan2(p.y, p.x));
  }
  return out;
}

}  // namespace

TEST(FatigueArcs, ColorRunsGreenYellowRedMonotonically) {
  EXPECT_EQ(fatigue_color(0.0), glm::vec3(0, 1, 0));
  EXPECT_EQ(fatigue_color(0.5), glm::vec3(1, 1, 0));
  EXPECT_EQ(fatigue_color(1.0), glm::vec3(1, 0, 0));
  EXPECT_EQ(fatigue_color(-1.0), fatigue_color(0.0));
  EXPECT_EQ(fatigue_color(2.0), fatigue_color(1.0));
  glm::vec3 prev = fatigue_color(0.0);
  for (int i = 1; i <= 100; ++i) {
    const glm::vec3 c = fatigue_color(i / 100.0);
    EXPECT_GE(c.r, prev.r);  // red never falls
    EXPECT_LE(c.g, prev.g);  // green never rises
    EXPECT_EQ(c.b, 0.0f);
    EXPECT_GE(c.r - c.g, prev.r - prev.g);  // strictly towards red overall
    prev = c;
  }
  EXPECT_GT(fatigue_color(0.51).r - fatigue_color(0.51).g,
            fatigue_color(0.49).r - fatigue_color(0.49).g);
}

TEST(FatigueArcs, ExtentIsPiTimesFatigueOnOppositeSides) {
  for (double fp : {0.1, 0.37, 0.5, 0.8, 1.0}) {
    for (double fm : {0.05, 0.6, 0.99}) {
      OneDof dof;
      dof.fatigue[0] = fp;
      dof.fatigue[1] = fm;
      const ArcBatch b = dof.build();
      ASSERT_EQ(b.positions.size(), b.colors.size());
      ASSERT_EQ(b.positions.size() % 2, 0u);
      const auto plus = angles_of(b, dof.origin, fatigue_color(fp));
      const auto minus = angles_of(b, dof.origin, fatigue_color(fm));
      ASSERT_FALSE(plus.empty());
      ASSERT_FALSE(minus.empty());
      // d+: angles in [0, pi f+] (positive sense about +z), reaching both ends.
      double lo = 10, hi = -10;
      for (double t : plus) {
        if (fp == 1.0 && t < -kPi + 1e-4) t += 2 * kPi;  // atan2 wraps at exactly pi
        lo = std::min(lo, t), hi = std::max(hi, t);
      }
      EXPECT_NEAR(lo, 0.0, 1e-5) << fp;
      EXPECT_NEAR(hi, kPi * fp, 1e-5) << fp;
      // d-: angles in [-pi f-, 0], the other side of the reference.
      lo = 10, hi = -10;
      for (double t : minus) lo = std::min(lo, t), hi = std::max(hi, t);
      EXPECT_NEAR(hi, 0.0, 1e-5) << fm;
      EXPECT_NEAR(lo, -kPi * fm, 1e-5) << fm;
    }
  }
}

TEST(FatigueArcs, DoubleExhaustionClosesTheCircle) {
  OneDof dof;
  dof.fatigue[0] = dof.fatigue[1] = 1.0;
  const ArcBatch b = dof.build();
  // Both arcs end at the point opposite the reference: the circle is closed.
  const glm::dvec3 far = dof.origin + glm::dvec3(-dof.radius, 0, 0);
  int at_far = 0;
  for (const auto& p : b.positions) at_far += glm::length(glm::dvec3(p) - far) < 1e-6;
  EXPECT_EQ(at_far, 2);
  EXPECT_EQ(b.positions.size(), 2u * 2u * 24u);
}

TEST(FatigueArcs, PointsLieInThePlaneAtTheRadius) {
  const glm::dvec3 origin(0.1, 0.2, 0.3);
  const glm::dvec3 axis = glm::normalize(glm::dvec3(1.0, -2.0, 0.5));
  const glm::dvec3 ref(0.3, 0.3, 0.9);
  const double radius = 0.07, fatigue[2] = {0.7, 0.4};
  FatigueArcInput in;
  in.dof_count = 1;
  in.origins = &origin;
  in.axes = &axis;
  in.ref_dirs = &ref;
  in.radii = &radius;
  in.fatigue = fatigue;
  FatigueArcOptions o;  // guide on
  ArcBatch b;
  build_fatigue_arcs(in, o, b);
  ASSERT_GT(b.positions.size(), 0u);
  size_t on_circle = 0;
  for (size_t i = 0; i < b.positions.size(); ++i) {
    const glm::dvec3 p = glm::dvec3(b.positions[i]) - origin;
    EXPECT_NEAR(glm::dot(p, axis), 0.0, 1e-6);
    if (glm::abs(glm::length(p) - radius) < 1e-6) ++on_circle;
  }
  // Everything on the circle except the guide's start tick (2 vertices).
  EXPECT_EQ(on_circle, b.positions.size() - 2);
  // The arcs start on the reference projected into the plane.
  const glm::dvec3 r = glm::normalize(ref - glm::dot(ref, axis) * axis);
  const glm::vec3 start_color = fatigue_color(0.7);
  for (size_t i = 0; i < b.positions.size(); ++i) {
    if (same_color(b.colors[i], start_color)) {
      EXPECT_LT(glm::length(glm::dvec3(b.positions[i]) - (origin + radius * r)), 1e-6);
      break;
    }
  }
}

TEST(FatigueArcs, ReferenceAlongTheAxisFallsBackToAPerpendicular) {
  OneDof dof;
  dof.ref = dof.axis;
  dof.fatigue[0] = 0.5;
  const ArcBatch b = dof.build();
  ASSERT_EQ(b.positions.size(), 24u);
  for (const auto& p : b.positions) {
    const glm::dvec3 v = glm::dvec3(p) - dof.origin;
    EXPECT_NEAR(v.z, 0.0, 1e-6);
    EXPECT_NEAR(glm::length(v), dof.radius, 1e-6);
  }
}

TEST(FatigueArcs, SegmentCountFollowsTheSweep) {
  EXPECT_EQ(arc_segments(0.0, 24), 0);
  EXPECT_EQ(arc_segments(0.001, 24), 1);
  EXPECT_EQ(arc_segments(0.5, 24), 12);
  EXPECT_EQ(arc_segments(1.0, 24), 24);
  EXPECT_EQ(arc_segments(3.0, 24), 24);
  EXPECT_EQ(arc_segments(0.5, 7), 4);
  OneDof dof;
  dof.fatigue[0] = 0.25;
  EXPECT_EQ(dof.build(false, 24).positions.size(), 2u * 6u);
  EXPECT_EQ(dof.build(false, 48).positions.size(), 2u * 12u);
  dof.fatigue[0] = 0.0;
  EXPECT_TRUE(dof.build(false).positions.empty());
  // The guide: a full circle of 2 * segments_per_pi segments plus its start tick.
  EXPECT_EQ(dof.build(true, 24).positions.size(), 2u * 48u + 2u);
}

TEST(FatigueArcs, MarksOnlyWhenFlagged) {
  OneDof dof;
  dof.fatigue[0] = 0.6;
  dof.fatigue[1] = 0.3;
  auto count = [](const ArcBatch& b, const glm::vec3& rgb) {
    int n = 0;
    for (const auto& c : b.colors) n += same_color(c, rgb);
    return n;
  };
  ArcBatch b = dof.build();
  EXPECT_EQ(count(b, kOverloadedColor), 0);
  EXPECT_EQ(count(b, kExhaustedColor), 0);

  dof.flags[0] = kOverloaded;
  b = dof.build();
  EXPECT_EQ(count(b, kOverloadedColor), 2);
  EXPECT_EQ(count(b, kExhaustedColor), 0);
  // The tick is radial, across the arc end at angle 0.6 pi.
  const double end = 0.6 * kPi;
  for (size_t i = 0; i < b.positions.size(); ++i) {
    if (!same_color(b.colors[i], kOverloadedColor)) continue;
    const glm::dvec3 v = glm::dvec3(b.positions[i]) - dof.origin;
    EXPECT_NEAR(std::atan2(v.y, v.x), end, 1e-5);
  }

  dof.flags[0] = 0;
  dof.flags[1] = kOverloaded | kExhausted;
  b = dof.build();
  EXPECT_EQ(count(b, kOverloadedColor), 2);
  EXPECT_EQ(count(b, kExhaustedColor), 4);
  // Both marks sit at the d- arc end, angle -0.3 pi.
  glm::dvec3 centre(0.0);
  for (size_t i = 0; i < b.positions.size(); ++i) {
    if (same_color(b.colors[i], kExhaustedColor)) centre += glm::dvec3(b.positions[i]) / 4.0;
  }
  const glm::dvec3 expect =
      dof.origin + dof.radius * glm::dvec3(std::cos(-0.3 * kPi), std::sin(-0.3 * kPi), 0.0);
  EXPECT_LT(glm::length(centre - expect), 1e-6);
}

TEST(FatigueArcs, MaskAndBadDofsSkip) {
  const glm::dvec3 origins[3] = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  const glm::dvec3 axes[3] = {{0, 0, 1}, {0, 0, 1}, {0, 0, 0}};  // third: zero axis
  const glm::dvec3 refs[3] = {{1, 0, 0}, {1, 0, 0}, {1, 0, 0}};
  const double radii[3] = {0.1, 0.1, 0.1};
  const double fatigue[6] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  const std::uint8_t mask[3] = {0, 1, 1};
  FatigueArcInput in;
  in.dof_count = 3;
  in.origins = origins;
  in.axes = axes;
  in.ref_dirs = refs;
  in.radii = radii;
  in.fatigue = fatigue;
  FatigueArcOptions o;
  o.guide = false;
  ArcBatch b;
  build_fatigue_arcs(in, o, b);
  EXPECT_EQ(b.positions.size(), 2u * (2u * 12u * 2u));  // dofs 0 and 1: 2 arcs of 12 each
  in.mask = mask;
  build_fatigue_arcs(in, o, b);
  ASSERT_EQ(b.positions.size(), 2u * 12u * 2u);  // dof 1 only
  for (const auto& p : b.positions) EXPECT_NEAR(p.x, 1.0f, 0.11f);
  ArcBatch fresh;
  build_fatigue_arcs(in, o, fresh);
  EXPECT_EQ(fresh.positions.capacity(), fresh.positions.size());  // reserved exactly

  o.segments_per_pi = 0;
  EXPECT_THROW(build_fatigue_arcs(in, o, b), Error);
  in.radii = nullptr;
  o.segments_per_pi = 24;
  EXPECT_THROW(build_fatigue_arcs(in, o, b), Error);
}

TEST(FatigueArcs, AlphaReachesEveryVertex) {
  OneDof dof;
  dof.fatigue[0] = 0.4;
  FatigueArcInput in;
  in.dof_count = 1;
  in.origins = &dof.origin;
  in.axes = &dof.axis;
  in.ref_dirs = &dof.ref;
  in.radii = &dof.radius;
  in.fatigue = dof.fatigue;
  FatigueArcOptions o;
  o.alpha = 0.8f;
  o.guide_alpha = 0.2f;
  ArcBatch b;
  build_fatigue_arcs(in, o, b);
  int guide = 0, arc = 0;
  for (const auto& c : b.colors) {
    if (same_color(c, kGuideColor)) {
      EXPECT_FLOAT_EQ(c.a, 0.2f);
      ++guide;
    } else {
      EXPECT_FLOAT_EQ(c.a, 0.8f);
      ++arc;
    }
  }
  EXPECT_EQ(guide, 98);
  EXPECT_EQ(arc, 20);
}
