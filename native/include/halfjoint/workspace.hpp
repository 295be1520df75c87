#pragma once
// The per-evaluation workspace (Pinocchio's "data"): everything computed from a
// Skeleton and a pose. One Skeleton can serve many workspaces (threads, cached frames).
#include <Eigen/Core>
#include <vector>

#include "halfjoint/skeleton.hpp"

namespace halfjoint {

struct Workspace {
  explicit Workspace(const Skeleton& model) { resize(model); }
  Workspace() = default;
  void resize(const Skeleton& model);

  Eigen::VectorXd q;  // joint angles, radians, bones in order, axes in order

  // Bone motion from rest armature space to current armature space: x' = R x + t.
  std::vector<Mat3> rotation;
  std::vector<Vec3> translation;
  // Current positions (armature space, metres).
  std::vector<Vec3> head, tail, com;
  // Current world axis and origin of every dof (MODEL.md 1: a_d through o_d).
  std::vector<Vec3> axis, origin;
  // The axis each dof's muscle torque is about (MODEL.md 2): the dof's own axis, or for a
  // bone with a TorqueFrame the swing-carried frame (swing_twist.hpp, MODEL.md 1.1).
  std::vector<Vec3> torque_axis;

  // Centre of mass aggregates, filled by center_of_mass(): per bone, the mass of its
  // subtree and the first mass moment sum(m_s * c_s) of that subtree.
  std::vector<double> subtree_mass;
  std::vector<Vec3> subtree_mass_moment;
  Vec3 center_of_mass = Vec3::Zero();

  // Scratch for static torques: net force and moment (about the armature origin)
  // applied to each bone, then summed over subtrees.
  std::vector<Vec3> subtree_force, subtree_moment;
};

}  // namespace halfjoint
