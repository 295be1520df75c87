#include "halfjoint/workspace.hpp"

namespace halfjoint {

void Workspace::resize(const Skeleton& model) {
  const size_t nb = model.bone_count();
  const size_t nd = model.dof_count();
  q = Eigen::VectorXd::Zero(model.dof_count());  // int into Eigen::Index: widening
  rotation.assign(nb, Mat3::Identity());
  translation.assign(nb, Vec3::Zero());
  head.assign(nb, Vec3::Zero());
  tail.assign(nb, Vec3::Zero());
  com.assign(nb, Vec3::Zero());
  axis.assign(nd, Vec3::Zero());
  origin.assign(nd, Vec3::Zero());
  torque_axis.assign(nd, Vec3::Zero());
  subtree_mass.assign(nb, 0.0);
  subtree_mass_moment.assign(nb, Vec3::Zero());
  subtree_force.assign(nb, Vec3::Zero());
  subtree_moment.assign(nb, Vec3::Zero());
}

}  // namespace halfjoint
