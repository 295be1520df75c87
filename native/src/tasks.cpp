#include "halfjoint/tasks.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/limits.hpp"

namespace halfjoint {
namespace {

// Rotation vector of R_target R^T: the world-frame angular displacement that takes the
// current orientation to the target; its derivative is the angular Jacobian.
Vec3 orientation_error(const Mat3& target, const Mat3& current) {
  const Eigen::AngleAxisd aa(Mat3(target * current.transpose()));
  return aa.angle() * aa.axis();
}

// Zeroes the Jacobian columns of the dofs above a task's chain (Task::chain_length).
void restrict_to_chain(const Skeleton& model, const Task& task,
                       Eigen::Ref<Eigen::MatrixXd> jacobian) {
  if (task.chain_length <= 0) return;
  int b = task.bone;
  for (int k = 0; k < task.chain_length && b >= 0; ++k) b = model.bone(b).parent;
  for (; b >= 0; b = model.bone(b).parent) {
    const Bone& above = model.bone(b);
    jacobian.middleCols(above.first_dof, above.dof_count).setZero();
  }
}

}  // namespace

namespace {

// An armature whose floor frame is (x, y) (gravity along -z, or none): the floor rows are
// rows x and y themselves, so a Z-up rig keeps the bits of its results.
bool floor_is_xy(const FloorFrame& floor) {
  return floor.u == Vec3::UnitX() && floor.v == Vec3::UnitY();
}

// The floor rows (u^T J, v^T J) of a 3-row point Jacobian.
void floor_rows(const FloorFrame& floor, const Eigen::Ref<const Eigen::MatrixXd>& point_jacobian,
                Eigen::Ref<Eigen::MatrixXd> rows) {
  if (floor_is_xy(floor)) {
    rows = point_jacobian.topRows<2>();
    return;
  }
  rows.row(0).noalias() = floor.u.transpose() * point_jacobian;
  rows.row(1).noalias() = floor.v.transpose() * point_jacobian;
}

// rows -= share * (the floor rows of point_jacobian), without a temporary.
void subtract_floor_rows(const FloorFrame& floor, double share,
                         const Eigen::Ref<const Eigen::MatrixXd>& point_jacobian,
                         Eigen::Ref<Eigen::MatrixXd> rows) {
  if (floor_is_xy(floor)) {
    rows -= share * point_jacobian.topRows<2>();
    return;
  }
  rows.row(0).noalias() -= (share * floor.u.transpose()) * point_jacobian;
  rows.row(1).noalias() -= (share * floor.v.transpose()) * point_jacobian;
}

Eigen::Vector2d floor_coordinates(const FloorFrame& floor, const Vec3& p) {
  return floor_is_xy(floor) ? Eigen::Vector2d(p.head<2>()) : floor.coordinates(p);
}

}  // namespace

Eigen::Vector2d support_centre(const std::vector<Support>& supports, const FloorFrame& floor) {
  if (supports.empty()) {
    throw Error("centre-of-mass task without a target needs supports (set_loads)");
  }
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Support& s : supports) c += floor_coordinates(floor, s.point);
  return c / static_cast<double>(supports.size());
}

int Task::rows() const {
  switch (kind) {
    case TaskKind::Position:
      return int(axes[0]) + int(axes[1]) + int(axes[2]);
    case TaskKind::Orientation:
      return 3;
    case TaskKind::CenterOfMass:
      return 2;
  }
  return 0;
}

void validate_task(const Skeleton& model, const Task& task, const std::string& who) {
  switch (task.kind) {  // a corrupt value (an enum class holds any int) is no task at all
    case TaskKind::Position:
    case TaskKind::Orientation:
    case TaskKind::CenterOfMass:
      break;
    default:
      throw Error(who + ": unknown task kind " + std::to_string(static_cast<int>(task.kind)));
  }
  if (task.kind != TaskKind::CenterOfMass) model.check_bone_index(task.bone, who);
  if (!(std::isfinite(task.weight) && task.weight > 0.0)) {
    throw Error(who + ": weight must be finite and > 0, got " + std::to_string(task.weight));
  }
  if (task.chain_length < 0) {
    throw Error(who + ": chain_length must be >= 0 (0 = whole chain), got " +
                std::to_string(task.chain_length));
  }
  if (!(std::isfinite(task.tolerance) && task.tolerance > 0.0)) {
    throw Error(who + ": tolerance must be finite and > 0, got " + std::to_string(task.tolerance));
  }
  // The IK squares weighted rows: keep them far from overflow (limits.hpp).
  require_range(task.weight, 0.0, kMaxTaskWeight, who + ": weight");
  switch (task.kind) {
    case TaskKind::Position:
      if (!task.point.allFinite()) throw Error(who + ": point must be finite");
      if (!task.target_position.allFinite()) throw Error(who + ": target must be finite");
      require_components(task.point, kMaxCoordinate, who + ": point (m)");
      require_components(task.target_position, kMaxCoordinate, who + ": target (m)");
      if (task.rows() == 0) throw Error(who + ": no axes enabled, the task has no rows");
      break;
    case TaskKind::Orientation: {
      const Mat3& R = task.target_rotation;
      if (!R.allFinite()) throw Error(who + ": target must be finite");
      if (!(R.transpose() * R).isApprox(Mat3::Identity(), 1e-6) || R.determinant() < 0.0) {
        throw Error(who + ": target must be a rotation matrix");
      }
      break;
    }
    case TaskKind::CenterOfMass:
      if (!task.target_com.allFinite()) throw Error(who + ": target must be finite");
      require_components(task.target_com, kMaxCoordinate, who + ": target (m)");
      break;
  }
}

void evaluate_task(const Skeleton& model, const Workspace& ws, const Task& task,
                   const std::vector<Support>& supports, const FloorFrame& floor,
                   Eigen::Ref<Eigen::VectorXd> error, Eigen::Ref<Eigen::MatrixXd> jacobian,
                   Eigen::Ref<Eigen::MatrixXd> scratch) {
  switch (task.kind) {
    case TaskKind::Position: {
      const Vec3 p = transform_point(ws, task.bone, task.point);
      point_jacobian(model, ws, task.bone, p, scratch);
      int r = 0;
      for (int k = 0; k < 3; ++k) {
        if (!task.axes[k]) continue;
        error[r] = task.target_position[k] - p[k];
        jacobian.row(r++) = scratch.row(k);
      }
      restrict_to_chain(model, task, jacobian);
      break;
    }
    case TaskKind::Orientation:
      error = orientation_error(task.target_rotation, ws.rotation[task.bone]);
      orientation_jacobian(model, ws, task.bone, jacobian);
      restrict_to_chain(model, task, jacobian);
      break;
    case TaskKind::CenterOfMass: {
      // In the floor plane normal to gravity (FloorFrame, as the statics' support split).
      const Eigen::Vector2d target =
          task.target_support_centre ? support_centre(supports, floor) : task.target_com;
      error = target - floor_coordinates(floor, ws.center_of_mass);
      center_of_mass_jacobian(model, ws, scratch);
      floor_rows(floor, scratch, jacobian);
      if (task.target_support_centre) {
        // The target moves with the support bones: the task is d(c - centre)/dq.
        const double share = 1.0 / static_cast<double>(supports.size());
        for (const Support& s : supports) {
          point_jacobian(model, ws, s.bone, s.point, scratch);
          subtract_floor_rows(floor, share, scratch, jacobian);
        }
      }
      break;
    }
  }
}

double task_error_norm(const Skeleton&, const Workspace& ws, const Task& task,
                       const std::vector<Support>& supports, const FloorFrame& floor) {
  switch (task.kind) {
    case TaskKind::Position: {
      const Vec3 p = transform_point(ws, task.bone, task.point);
      double s = 0.0;
      for (int k = 0; k < 3; ++k) {
        if (task.axes[k]) s += std::pow(task.target_position[k] - p[k], 2);
      }
      return std::sqrt(s);
    }
    case TaskKind::Orientation:
      return orientation_error(task.target_rotation, ws.rotation[task.bone]).norm();
    case TaskKind::CenterOfMass: {
      const Eigen::Vector2d target =
          task.target_support_centre ? support_centre(supports, floor) : task.target_com;
      return (target - floor_coordinates(floor, ws.center_of_mass)).norm();
    }
  }
  return 0.0;
}

}  // namespace halfjoint
