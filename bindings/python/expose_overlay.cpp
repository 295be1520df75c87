// Fatigue arc geometry for the viewport overlay (paper section 5, Figure 3).
#include <pybind11/numpy.h>

#include <memory>
#include <string>

#include "convert.hpp"
#include "expose.hpp"
#include "halfjoint/fatigue_arcs.hpp"
#include "halfjoint/sizes.hpp"

namespace halfjoint::python {
namespace {

// numpy (n, 3) float64 rows are read as glm::dvec3 and the output glm::vec3 / vec4 are
// handed to numpy as (m, 3) / (m, 4) float32 without copies: both need tight packing.
static_assert(sizeof(glm::dvec3) == 3 * sizeof(double), "glm::dvec3 must be packed");
static_assert(sizeof(glm::vec3) == 3 * sizeof(float), "glm::vec3 must be packed");
static_assert(sizeof(glm::vec4) == 4 * sizeof(float), "glm::vec4 must be packed");

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ByteArray = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

DoubleArray rows3(const py::handle& value, py::ssize_t n, const std::string& what) {
  auto a = DoubleArray::ensure(value);
  if (!a || a.ndim() != 2 || a.shape(1) != 3 || (n >= 0 && a.shape(0) != n)) {
    throw Error(what + ": expected an array of shape (" + (n >= 0 ? std::to_string(n) : "n") +
                ", 3)");
  }
  return a;
}

template <typename Array>
Array flat(const py::handle& value, py::ssize_t n, const std::string& what) {
  auto a = Array::ensure(value);
  if (!a || a.ndim() != 1 || a.shape(0) != n) {
    throw Error(what + ": expected a 1-D array of " + std::to_string(n) + " values");
  }
  return a;
}

// An (m, k) float32 array that owns `values`, moved out of the batch.
template <typename Vec>
py::array_t<float> to_numpy(std::vector<Vec>&& values) {
  constexpr py::ssize_t k = sizeof(Vec) / sizeof(float);
  auto* owner = new std::vector<Vec>(std::move(values));
  py::capsule free_owner(owner, [](void* p) { delete static_cast<std::vector<Vec>*>(p); });
  const py::ssize_t m = signed_size(owner->size());
  return py::array_t<float>({m, k}, {k * py::ssize_t(sizeof(float)), py::ssize_t(sizeof(float))},
                            reinterpret_cast<const float*>(owner->data()), free_owner);
}

py::dict fatigue_arc_batch(const py::handle& origins, const py::handle& axes,
                           const py::handle& ref_dirs, const py::handle& radii,
                           const py::handle& fatigue, const py::handle& flags,
                           const py::handle& mask, bool guide, int segments_per_pi,
                           double guide_alpha, double alpha) {
  const DoubleArray o = rows3(origins, -1, "origins");
  const py::ssize_t n = o.shape(0);
  const DoubleArray a = rows3(axes, n, "axes");
  const DoubleArray r = rows3(ref_dirs, n, "ref_dirs");
  const DoubleArray rad = flat<DoubleArray>(radii, n, "radii");
  const DoubleArray f = flat<DoubleArray>(fatigue, 2 * n, "fatigue");
  // A default-constructed array_t is an empty array, not a null handle: keep "absent"
  // explicit rather than testing the array.
  const bool has_flags = !flags.is_none(), has_mask = !mask.is_none();
  ByteArray fl, mk;
  if (has_flags) fl = flat<ByteArray>(flags, 2 * n, "flags");
  if (has_mask) mk = flat<ByteArray>(mask, n, "mask");

  FatigueArcInput in;
  in.dof_count = static_cast<std::size_t>(n);
  in.origins = reinterpret_cast<const glm::dvec3*>(o.data());
  in.axes = reinterpret_cast<const glm::dvec3*>(a.data());
  in.ref_dirs = reinterpret_cast<const glm::dvec3*>(r.data());
  in.radii = rad.data();
  in.fatigue = f.data();
  in.flags = has_flags ? fl.data() : nullptr;
  in.mask = has_mask ? mk.data() : nullptr;

  FatigueArcOptions options;
  options.guide = guide;
  options.segments_per_pi = segments_per_pi;
  options.alpha = static_cast<float>(alpha);
  options.guide_alpha = static_cast<float>(guide_alpha);

  ArcBatch batch;
  {
    // Pure C++ on borrowed buffers: let other Python threads run meanwhile.
    py::gil_scoped_release release;
    build_fatigue_arcs(in, options, batch);
  }
  py::dict out;
  out["positions"] = to_numpy(std::move(batch.positions));
  out["colors"] = to_numpy(std::move(batch.colors));
  return out;
}

// The fatigue colour ramp (the one the arcs use) as an (r, g, b) tuple, for renderers
// and legends that colour by fatigue outside the batch.
py::tuple fatigue_color_py(double fatigue) {
  const glm::vec3 c = fatigue_color(fatigue);
  return py::make_tuple(c.r, c.g, c.b);
}

}  // namespace

void expose_overlay(py::module_& m) {
  m.def("fatigue_color", &fatigue_color_py, py::arg("fatigue"),
        "The fatigue colour ramp of the arcs: green (0) -> yellow (0.5) -> red (1), clamped; "
        "(r, g, b) in [0, 1].");
  m.def("fatigue_arc_batch", &fatigue_arc_batch, py::arg("origins"), py::arg("axes"),
        py::arg("ref_dirs"), py::arg("radii"), py::arg("fatigue"), py::arg("flags") = py::none(),
        py::arg("mask") = py::none(), py::arg("guide") = true, py::arg("segments_per_pi") = 24,
        py::arg("guide_alpha") = 0.25, py::arg("alpha") = 1.0,
        R"doc(Line geometry of the fatigue semicircles (paper section 5, Figure 3).

origins, axes, ref_dirs: (n, 3) per dof, world: joint centre, current rotation axis, and
    the direction both arcs start from (projected onto the plane perpendicular to the axis;
    any perpendicular when parallel to it).
radii: (n,) arc radius per dof, metres. fatigue: (2n,) in [0, 1], d+ at 2d, d- at 2d + 1.
flags: (2n,) uint8 or None, bit 0 overloaded, bit 1 exhausted.
mask: (n,) bool or None (all): which dofs to draw.
guide: a faint full circle per dof (alpha guide_alpha) with a tick at the start direction.
segments_per_pi: angular resolution; an arc of pi*f radians has ceil(segments_per_pi*f).

Half-joint d+ sweeps pi*f+ in the positive rotation sense about the axis, d- the same
amount the other way, so a pair at double exhaustion closes the circle. Colour: green,
yellow, red by fatigue; an overloaded half-joint gets a magenta radial tick at its arc
end, an exhausted one a white cross.

Returns {"positions": (m, 3) float32, "colors": (m, 4) float32}: a LINES batch, vertices
2k and 2k + 1 form one segment.)doc");
}

}  // namespace halfjoint::python
