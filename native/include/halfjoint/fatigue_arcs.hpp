#pragma once
// Viewport geometry for the paper's fatigue visualization (paper section 5, Figure 3):
// every half-joint's fatigue drawn as a dynamic semicircle around its rotation axis, a
// half circle meaning exhaustion (f = 1). Built for all half-joints in one batch of line
// segments (a GPU LINES batch) with GLM, in single precision because that is what the
// GPU takes. No drawing API and no Blender here: positions and colours only.
#include <cstddef>
#include <cstdint>
#include <glm/glm.hpp>
#include <vector>

namespace halfjoint {

// Per half-joint state bits, as the fatigue step reports them (MODEL.md 4).
enum HalfJointFlag : std::uint8_t {
  kOverloaded = 1u << 0,  // normalized torque T > 1
  kExhausted = 1u << 1,   // fatigue f >= 1
};

// One batch of inputs, dof-major. Pointers are borrowed for the call only.
struct FatigueArcInput {
  std::size_t dof_count = 0;
  const glm::dvec3* origins = nullptr;   // joint centre (bone head), world, metres
  const glm::dvec3* axes = nullptr;      // current rotation axis, world (any length > 0)
  const glm::dvec3* ref_dirs = nullptr;  // where both arcs start; projected onto the plane
                                         // perpendicular to the axis (any perpendicular
                                         // when it is parallel to the axis)
  const double* radii = nullptr;         // arc radius per dof, metres
  const double* fatigue = nullptr;       // 2 per dof: d+ at 2d, d- at 2d + 1, in [0, 1]
  const std::uint8_t* flags = nullptr;   // 2 per dof, HalfJointFlag bits; nullptr: none
  const std::uint8_t* mask = nullptr;    // 1 per dof, non-zero = draw; nullptr: all
};

struct FatigueArcOptions {
  bool guide = true;         // a faint full circle per dof, with a tick at the start
  int segments_per_pi = 24;  // angular resolution: an arc of pi f has ceil(24 f) segments
  float alpha = 1.0f;        // opacity of the arcs and marks
  float guide_alpha = 0.25f;
};

// A LINES batch: vertices 2k and 2k + 1 are one segment; one RGBA colour per vertex.
struct ArcBatch {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec4> colors;
};

// Colours the arcs and marks use, exposed for tests and legends.
glm::vec3 fatigue_color(double fatigue);  // green (0) -> yellow (0.5) -> red (1), clamped
inline constexpr glm::vec3 kOverloadedColor{1.0f, 0.0f, 1.0f};  // magenta radial tick
inline constexpr glm::vec3 kExhaustedColor{1.0f, 1.0f, 1.0f};   // white cross
inline constexpr glm::vec3 kGuideColor{0.85f, 0.85f, 0.85f};

// Segment count of the arc of one half-joint at fatigue f: ceil(segments_per_pi * f),
// at least 1 when f > 0, 0 when f <= 0 (nothing to draw).
int arc_segments(double fatigue, int segments_per_pi);

// Builds the batch. For dof d with unit axis a, unit reference r (perpendicular to a) and
// b = a x r, the point at angle t is origin + radius (cos t r + sin t b), so positive t is
// the positive rotation sense about a. Half-joint d+ sweeps t in [0, pi f+], d- sweeps
// [0, -pi f-]: the pair's arcs lie on opposite sides of r and close the circle when both
// are exhausted. Every arc is coloured fatigue_color(f); an overloaded half-joint gets a
// radial tick across its arc end, an exhausted one a cross there. Fatigue is clamped to
// [0, 1]. Dofs with a zero axis, non-finite input or a radius <= 0 are skipped.
// `out` is cleared and reserved to the exact size: the only allocation.
// Throws Error when a required pointer is null or segments_per_pi < 1.
void build_fatigue_arcs(const FatigueArcInput& in, const FatigueArcOptions& options, ArcBatch& out);

}  // namespace halfjoint
