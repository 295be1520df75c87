#include "expose.hpp"

namespace halfjoint::python {
void expose_strength(pybind11::module_&) {}
}  // namespace halfjoint::python
