// Fatigue semicircles as one LINES batch (paper section 5, Figure 3).
#include "halfjoint/fatigue_arcs.hpp"

#include <algorithm>
#include <cmath>

#include "halfjoint/errors.hpp"

namespace halfjoint {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Sizes of the marks, as fractions of the radius: large enough to see at a glance on a
// small rig, small enough not to hide the neighbouring arcs.
constexpr double kTickInner = 0.75, kTickOuter = 1.3;  // overloaded: radial tick
constexpr double kCrossHalf = 0.18;                    // exhausted: cross half-size
constexpr double kGuideTick = 0.12;                    // guide: tick at the start direction

constexpr int kTickVertices = 2;
constexpr int kCrossVertices = 4;

// The dof's drawing frame: unit axis a, unit start direction r, b = a x r.
struct Frame {
  glm::dvec3 origin, r, b;
  double radius;
};

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

bool make_frame(const FatigueArcInput& in, std::size_t d, Frame& f) {
  if (in.mask && !in.mask[d]) return false;
  const glm::dvec3 axis = in.axes[d];
  const double radius = in.radii[d];
  if (!finite(in.origins[d]) || !finite(axis) || !finite(in.ref_dirs[d]) ||
      !std::isfinite(radius) || radius <= 0.0) {
    return false;
  }
  const double axis_length = glm::length(axis);
  if (axis_length < 1e-12) return false;
  const glm::dvec3 a = axis / axis_length;
  glm::dvec3 r = in.ref_dirs[d] - glm::dot(in.ref_dirs[d], a) * a;
  double r_length = glm::length(r);
  if (r_length < 1e-9 * std::max(1.0, glm::length(in.ref_dirs[d]))) {
    // The reference is (nearly) the axis itself: any perpendicular will do, taken from
    // the world axis least aligned with a so the choice is stable from frame to frame.
    const glm::dvec3 abs_a = glm::abs(a);
    const glm::dvec3 e = (abs_a.x <= abs_a.y && abs_a.x <= abs_a.z) ? glm::dvec3(1, 0, 0)
                         : (abs_a.y <= abs_a.z)                     ? glm::dvec3(0, 1, 0)
                                                                    : glm::dvec3(0, 0, 1);
    r = glm::cross(a, e);
    r_length = glm::length(r);
  }
  f.origin = in.origins[d];
  f.r = r / r_length;
  f.b = glm::cross(a, f.r);
  f.radius = radius;
  return true;
}

double clamp_fatigue(double f) { return std::isfinite(f) ? std::clamp(f, 0.0, 1.0) : 0.0; }

std::uint8_t flags_of(const FatigueArcInput& in, std::size_t h) {
  return in.flags ? in.flags[h] : std::uint8_t{0};
}

int half_joint_vertices(double fatigue, std::uint8_t flags, int segments_per_pi) {
  int n = 2 * arc_segments(fatigue, segments_per_pi);
  if (flags & kOverloaded) n += kTickVertices;
  if (flags & kExhausted) n += kCrossVertices;
  return n;
}

int guide_vertices(int segments_per_pi) { return 2 * (2 * segments_per_pi) + kTickVertices; }

class Emitter {
 public:
  explicit Emitter(ArcBatch& out) : out_(out) {}

  void segment(const glm::dvec3& p, const glm::dvec3& q, const glm::vec4& color) {
    out_.positions.emplace_back(p);
    out_.positions.emplace_back(q);
    out_.colors.push_back(color);
    out_.colors.push_back(color);
  }

  // The arc from angle t0 to t1 (radians, either order) in `segments` pieces.
  void arc(const Frame& f, double t0, double t1, int segments, const glm::vec4& color) {
    glm::dvec3 prev = point(f, t0, 1.0);
    for (int i = 1; i <= segments; ++i) {
      const double t = t0 + (t1 - t0) * (static_cast<double>(i) / segments);
      const glm::dvec3 next = point(f, t, 1.0);
      segment(prev, next, color);
      prev = next;
    }
  }

  static glm::dvec3 point(const Frame& f, double t, double scale) {
    return f.origin + (f.radius * scale) * (std::cos(t) * f.r + std::sin(t) * f.b);
  }

 private:
  ArcBatch& out_;
};

// One half-joint: its arc, then its marks at the arc end. `side` is +1 for d+, -1 for d-.
void emit_half_joint(Emitter& e, const Frame& f, double fatigue, std::uint8_t flags, double side,
                     const FatigueArcOptions& o) {
  const double end = side * kPi * fatigue;
  const glm::vec4 color(fatigue_color(fatigue), o.alpha);
  const int segments = arc_segments(fatigue, o.segments_per_pi);
  if (segments > 0) e.arc(f, 0.0, end, segments, color);
  if (flags & kOverloaded) {
    e.segment(Emitter::point(f, end, kTickInner), Emitter::point(f, end, kTickOuter),
              glm::vec4(kOverloadedColor, o.alpha));
  }
  if (flags & kExhausted) {
    // A cross whose arms are at 45 degrees to the arc, so it reads as an X, not a tick.
    const glm::dvec3 at = Emitter::point(f, end, 1.0);
    const glm::dvec3 radial = std::cos(end) * f.r + std::sin(end) * f.b;
    const glm::dvec3 tangent = -std::sin(end) * f.r + std::cos(end) * f.b;
    const double s = kCrossHalf * f.radius / std::sqrt(2.0);
    const glm::dvec3 u = s * (radial + tangent), v = s * (radial - tangent);
    const glm::vec4 color_x(kExhaustedColor, o.alpha);
    e.segment(at - u, at + u, color_x);
    e.segment(at - v, at + v, color_x);
  }
}

void emit_guide(Emitter& e, const Frame& f, const FatigueArcOptions& o) {
  const glm::vec4 color(kGuideColor, o.guide_alpha);
  e.arc(f, 0.0, 2.0 * kPi, 2 * o.segments_per_pi, color);
  e.segment(Emitter::point(f, 0.0, 1.0 - kGuideTick), Emitter::point(f, 0.0, 1.0 + kGuideTick),
            color);
}

}  // namespace

glm::vec3 fatigue_color(double fatigue) {
  // Two linear ramps through yellow rather than one red-green blend: the midpoint of a
  // straight blend is a dark olive that reads as "off" on a grey viewport.
  const float f = static_cast<float>(clamp_fatigue(fatigue));
  if (f <= 0.5f) return {2.0f * f, 1.0f, 0.0f};
  return {1.0f, 2.0f * (1.0f - f), 0.0f};
}

int arc_segments(double fatigue, int segments_per_pi) {
  const double f = clamp_fatigue(fatigue);
  if (f <= 0.0) return 0;
  return std::max(1, static_cast<int>(std::ceil(segments_per_pi * f - 1e-9)));
}

void build_fatigue_arcs(const FatigueArcInput& in, const FatigueArcOptions& options,
                        ArcBatch& out) {
  if (in.dof_count > 0 && (!in.origins || !in.axes || !in.ref_dirs || !in.radii || !in.fatigue)) {
    throw Error("build_fatigue_arcs: origins, axes, ref_dirs, radii and fatigue are required");
  }
  if (options.segments_per_pi < 1) {
    throw Error("build_fatigue_arcs: segments_per_pi must be >= 1, got " +
                std::to_string(options.segments_per_pi));
  }
  out.positions.clear();
  out.colors.clear();

  // First pass: the exact vertex count, so the second pass never reallocates.
  std::size_t count = 0;
  Frame frame;
  for (std::size_t d = 0; d < in.dof_count; ++d) {
    if (!make_frame(in, d, frame)) continue;
    if (options.guide) count += guide_vertices(options.segments_per_pi);
    for (std::size_t h = 2 * d; h < 2 * d + 2; ++h) {
      count += half_joint_vertices(clamp_fatigue(in.fatigue[h]), flags_of(in, h),
                                   options.segments_per_pi);
    }
  }
  out.positions.reserve(count);
  out.colors.reserve(count);

  Emitter e(out);
  for (std::size_t d = 0; d < in.dof_count; ++d) {
    if (!make_frame(in, d, frame)) continue;
    // The guide first, so the arcs are drawn over it.
    if (options.guide) emit_guide(e, frame, options);
    emit_half_joint(e, frame, clamp_fatigue(in.fatigue[2 * d]), flags_of(in, 2 * d), +1.0, options);
    emit_half_joint(e, frame, clamp_fatigue(in.fatigue[2 * d + 1]), flags_of(in, 2 * d + 1), -1.0,
                    options);
  }
}

}  // namespace halfjoint
