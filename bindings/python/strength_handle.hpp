#pragma once
// The Python `StrengthModel` is halfjoint::StrengthModel itself, bound with a shared_ptr
// holder (expose_strength.cpp, registered before expose_simulation runs). Other bindings
// take it as `const halfjoint::StrengthModel&` to copy it in (as Simulation does) or as
// StrengthHolder to share it. Python skeletons can grow after the model was made: use
// synced_workspace() before evaluating.
#include <memory>

#include "halfjoint/strength.hpp"
#include "skeleton_handle.hpp"

namespace halfjoint::python {

using StrengthHolder = std::shared_ptr<StrengthModel>;

// Adopts bones added since the model was built (new half-joints are generic), then the
// skeleton's workspace at its current angles.
inline Workspace& synced_workspace(StrengthModel& strength, SkeletonHandle& skeleton) {
  strength.sync(skeleton.model);
  return skeleton.evaluated_workspace();
}

}  // namespace halfjoint::python
