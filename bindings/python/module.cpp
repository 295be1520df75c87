#include "expose.hpp"

PYBIND11_MODULE(halfjoint, m) {
  m.doc() =
      "Joint-level fatigue model of Rodriguez, Boulic & Meziat: half-joint torques, "
      "strength, fatigue and fatigue-aware prioritized IK (see MODEL.md section 8).";
  m.attr("__version__") = HALFJOINT_VERSION;  // the add-on manifest's version (CMake)
  halfjoint::python::expose_skeleton(m);
  halfjoint::python::expose_fatigue(m);
  halfjoint::python::expose_strength(m);
  halfjoint::python::expose_simulation(m);
  halfjoint::python::expose_overlay(m);
  halfjoint::python::expose_dynamics(m);
}
