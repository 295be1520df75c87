#pragma once
// The Python `Skeleton`: a constant model plus one workspace evaluated lazily at the
// angles last set. Other bindings (strength, simulation) take it to reach the model.
#include "halfjoint/kinematics.hpp"
#include "halfjoint/skeleton.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint::python {

struct SkeletonHandle {
  Skeleton model;
  Workspace ws;
  Eigen::VectorXd angles;
  bool evaluated = false;

  // Forward kinematics and centre of mass at `angles`, once per change.
  Workspace& evaluated_workspace() {
    if (!evaluated) {
      if (angles.size() != model.dof_count()) angles.conservativeResize(model.dof_count());
      ws.resize(model);
      forward_kinematics(model, angles, ws);
      center_of_mass(model, ws);
      evaluated = true;
    }
    return ws;
  }
};

}  // namespace halfjoint::python
