#pragma once
// Each expose_*.cpp binds one concern of the core; module.cpp calls them all.
#include <pybind11/pybind11.h>

namespace halfjoint::python {

void expose_skeleton(pybind11::module_& m);    // Skeleton, kinematics, static torques
void expose_fatigue(pybind11::module_& m);     // eq. (1)-(4), alternatives, simulate_half_joint
void expose_strength(pybind11::module_& m);    // strength table, profiles, percent capable
void expose_simulation(pybind11::module_& m);  // prioritized IK and the per-frame loop
void expose_overlay(pybind11::module_& m);     // fatigue arc geometry for drawing
void expose_dynamics(pybind11::module_& m);    // inverse dynamics, smoothing differentiator

}  // namespace halfjoint::python
