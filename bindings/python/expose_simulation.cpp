#include "expose.hpp"

namespace halfjoint::python {
void expose_simulation(pybind11::module_&) {}
}  // namespace halfjoint::python
