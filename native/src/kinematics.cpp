#include "halfjoint/kinematics.hpp"

#include <Eigen/Geometry>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/swing_twist.hpp"

namespace halfjoint {
namespace {

void check_jacobian_shape(const Skeleton& model, const Eigen::Ref<Eigen::MatrixXd>& J,
                          const char* what) {
  if (J.rows() != 3 || J.cols() != model.dof_count()) {
    throw Error(std::string(what) + ": Jacobian must be 3 x " + std::to_string(model.dof_count()) +
                ", got " + std::to_string(J.rows()) + " x " + std::to_string(J.cols()));
  }
}

}  // namespace

void forward_kinematics(const Skeleton& model, const Eigen::VectorXd& q, Workspace& ws) {
  if (q.size() != model.dof_count()) {
    throw Error("angles: expected " + std::to_string(model.dof_count()) + " values, got " +
                std::to_string(q.size()));
  }
  if (static_cast<int>(ws.rotation.size()) != model.bone_count() ||
      static_cast<int>(ws.axis.size()) != model.dof_count() ||
      static_cast<int>(ws.torque_axis.size()) != model.dof_count()) {
    ws.resize(model);
  }
  for (int d = 0; d < model.dof_count(); ++d) {
    if (!std::isfinite(q[d])) {
      throw Error("angles: dof " + std::to_string(d) + " of bone '" +
                  model.bone(model.dof(d).bone).name + "' is not finite");
    }
  }
  ws.q = q;
  for (int b = 0; b < model.bone_count(); ++b) {
    const Bone& bone = model.bone(b);
    const Mat3 parent_rotation = bone.parent >= 0 ? ws.rotation[bone.parent] : Mat3::Identity();
    const Vec3 parent_translation = bone.parent >= 0 ? ws.translation[bone.parent] : Vec3::Zero();
    const Vec3 head = parent_rotation * bone.head + parent_translation;
    // Rot(a1,q1)*Rot(a2,q2)*... about the rest head; each dof's world axis is its rest
    // axis carried by the parent's motion and the outer axes of the same bone.
    Mat3 local = Mat3::Identity();
    for (int j = 0; j < bone.dof_count; ++j) {
      const int d = bone.first_dof + j;
      const Dof& dof = model.dof(d);
      ws.axis[d] = parent_rotation * (local * dof.axis);
      ws.origin[d] = head;
      local = local * Eigen::AngleAxisd(q[d], dof.axis).toRotationMatrix();
    }
    ws.rotation[b] = parent_rotation * local;
    ws.translation[b] = head - ws.rotation[b] * bone.head;
    ws.head[b] = head;
    ws.tail[b] = ws.rotation[b] * bone.tail + ws.translation[b];
    // The rest point carried with the bone, or the fraction along it: the same point
    // when the rest point lies on the line (x -> R x + t is affine).
    ws.com[b] = bone.com_point ? Vec3(ws.rotation[b] * *bone.com_point + ws.translation[b])
                               : Vec3(head + bone.com * (ws.tail[b] - head));
    if (bone.torque_frame) {
      // MODEL.md 1.1: the neutral frame, fixed in the parent, swung onto the bone.
      const TorqueFrame& f = *bone.torque_frame;
      const Vec3 r = parent_rotation * f.neutral;
      const Vec3 u = (ws.tail[b] - head).normalized();
      const Vec3 half_turn = parent_rotation * f.axes[0];
      for (int k = 0; k < 3; ++k) {
        ws.torque_axis[bone.first_dof + k] =
            carry_by_swing(r, u, parent_rotation * f.axes[k], half_turn);
      }
    } else {
      for (int d = bone.first_dof; d < bone.first_dof + bone.dof_count; ++d) {
        ws.torque_axis[d] = ws.axis[d];
      }
    }
  }
}

void point_jacobian(const Skeleton& model, const Workspace& ws, int bone, const Vec3& point,
                    Eigen::Ref<Eigen::MatrixXd> J) {
  check_jacobian_shape(model, J, "point_jacobian");
  model.check_bone_index(bone, "point_jacobian");
  set_zero(J);
  for (int b = bone; b >= 0; b = model.bone(b).parent) {
    const Bone& chain_bone = model.bone(b);
    for (int d = chain_bone.first_dof; d < chain_bone.first_dof + chain_bone.dof_count; ++d) {
      J.col(d) = ws.axis[d].cross(point - ws.origin[d]);
    }
  }
}

void orientation_jacobian(const Skeleton& model, const Workspace& ws, int bone,
                          Eigen::Ref<Eigen::MatrixXd> J) {
  check_jacobian_shape(model, J, "orientation_jacobian");
  model.check_bone_index(bone, "orientation_jacobian");
  set_zero(J);
  for (int b = bone; b >= 0; b = model.bone(b).parent) {
    const Bone& chain_bone = model.bone(b);
    for (int d = chain_bone.first_dof; d < chain_bone.first_dof + chain_bone.dof_count; ++d) {
      J.col(d) = ws.axis[d];
    }
  }
}

Vec3 center_of_mass(const Skeleton& model, Workspace& ws) {
  const int n = model.bone_count();
  for (int b = 0; b < n; ++b) {
    ws.subtree_mass[b] = model.bone(b).mass;
    ws.subtree_mass_moment[b] = model.bone(b).mass * ws.com[b];
  }
  // Children come after parents, so one backward sweep accumulates whole subtrees.
  double total = 0.0;
  Vec3 moment = Vec3::Zero();
  for (int b = n - 1; b >= 0; --b) {
    const int p = model.bone(b).parent;
    if (p >= 0) {
      ws.subtree_mass[p] += ws.subtree_mass[b];
      ws.subtree_mass_moment[p] += ws.subtree_mass_moment[b];
    } else {
      total += ws.subtree_mass[b];
      moment += ws.subtree_mass_moment[b];
    }
  }
  ws.center_of_mass = total > 0.0 ? Vec3(moment / total) : Vec3::Zero();
  return ws.center_of_mass;
}

void center_of_mass_jacobian(const Skeleton& model, const Workspace& ws,
                             Eigen::Ref<Eigen::MatrixXd> J) {
  check_jacobian_shape(model, J, "center_of_mass_jacobian");
  set_zero(J);
  const double total = model.total_mass();
  if (total <= 0.0) return;
  for (int d = 0; d < model.dof_count(); ++d) {
    const int b = model.dof(d).bone;
    const Vec3 moment_about_origin = ws.subtree_mass_moment[b] - ws.subtree_mass[b] * ws.origin[d];
    J.col(d) = ws.axis[d].cross(moment_about_origin) / total;
  }
}

}  // namespace halfjoint
