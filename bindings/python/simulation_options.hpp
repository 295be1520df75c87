#pragma once
// The options of Simulation(...) and set_half_joint_fatigue(...) as one table (name, kind,
// range, choices, doc, setter, getter): parsing the keyword arguments, the dict of a
// half-joint's fatigue model and the module's listing halfjoint.options() all read it.
// Defaults come from the core's structs (SimulationOptions{}), never from here.
#include <pybind11/pybind11.h>

#include "halfjoint/simulation.hpp"

namespace halfjoint::python {

namespace py = pybind11;

// Simulation(skeleton, strength, **kw): every key of the table, validated as a whole.
SimulationOptions parse_simulation_options(const py::kwargs& kw);
// sim.set_half_joint_fatigue(h, **kw), starting from half-joint h's current parameters.
FatigueParams parse_half_joint_fatigue(FatigueParams p, const py::kwargs& kw);
// sim.half_joint_fatigue(h): the fatigue keys with their current values.
py::dict half_joint_fatigue_dict(const FatigueParams& p);

void expose_options(py::module_& m);  // halfjoint.options()

}  // namespace halfjoint::python
