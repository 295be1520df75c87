#pragma once
// Forward kinematics and analytic Jacobians (MODEL.md 1, 8). All positions and axes are
// in armature space at the current pose; Jacobians have one column per dof.
#include <Eigen/Core>
#include <algorithm>

#include "halfjoint/skeleton.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

// Fills ws.q, rotation, translation, head, tail, com, axis and origin for pose q
// (size dof_count, finite; throws Error otherwise).
void forward_kinematics(const Skeleton& model, const Eigen::VectorXd& q, Workspace& ws);

// Zeroes a matrix view, in one fill when its columns are contiguous (a view with a run-time
// outer stride is otherwise zeroed column by column: 90 fills of 3 values for a Jacobian).
inline void set_zero(Eigen::Ref<Eigen::MatrixXd> m) {
  if (m.outerStride() == m.rows()) {
    std::fill_n(m.data(), m.size(), 0.0);
  } else {
    m.setZero();
  }
}

// Current position of a point given in the bone's rest frame (armature space at rest).
inline Vec3 transform_point(const Workspace& ws, int bone, const Vec3& rest_point) {
  return ws.rotation[bone] * rest_point + ws.translation[bone];
}

// Linear Jacobian (3 x dof_count) of a point rigidly attached to `bone`, given at its
// current position: column d = a_d x (p - o_d) for the dofs that move the bone, else 0.
void point_jacobian(const Skeleton& model, const Workspace& ws, int bone, const Vec3& point,
                    Eigen::Ref<Eigen::MatrixXd> J);

// Angular Jacobian (3 x dof_count) of `bone`: column d = a_d for the dofs that move it.
void orientation_jacobian(const Skeleton& model, const Workspace& ws, int bone,
                          Eigen::Ref<Eigen::MatrixXd> J);

// Whole-body centre of mass (segment masses only); also fills the subtree aggregates
// of ws. Returns the origin when the skeleton is massless.
Vec3 center_of_mass(const Skeleton& model, Workspace& ws);

// Centre-of-mass Jacobian J_G (3 x dof_count) [Boulic et al. 1996]:
// column d = a_d x (sum_{s in subtree(d)} m_s (c_s - o_d)) / M. Needs center_of_mass().
void center_of_mass_jacobian(const Skeleton& model, const Workspace& ws,
                             Eigen::Ref<Eigen::MatrixXd> J);

}  // namespace halfjoint
