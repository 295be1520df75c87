#pragma once
// Tasks of the prioritized IK (MODEL.md 5.3): a point fixed to a bone (3 rows, any subset
// of the axes), a bone's orientation (3 rows) and the centre of mass over the support in
// the floor plane (2 rows: the floor coordinates (u, v) of FloorFrame, the plane normal
// to gravity, as the statics' support split; (x, y) on a Z-up armature). Each task evaluates its
// error e (target - current) and its Jacobian J (rows x n_dofs) from a Workspace, so that J dq ~ e.
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "halfjoint/skeleton.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

enum class TaskKind { Position, Orientation, CenterOfMass };

struct Task {
  TaskKind kind = TaskKind::Position;
  int bone = -1;                                 // Position, Orientation
  Vec3 point = Vec3::Zero();                     // Position: rest armature space, fixed to `bone`
  std::array<bool, 3> axes{{true, true, true}};  // Position: which of x, y, z are rows
  Vec3 target_position = Vec3::Zero();           // Position: armature space
  // Orientation: the wanted bone motion from rest, i.e. the rotation part of ws.rotation
  // (identity = the rest orientation), armature space.
  Mat3 target_rotation = Mat3::Identity();
  // CenterOfMass: true = the centre of the support points (current pose); else target_com,
  // in floor coordinates (FloorFrame::coordinates of floor_frame(gravity): (x, y) when
  // gravity is along -z).
  bool target_support_centre = true;
  Eigen::Vector2d target_com = Eigen::Vector2d::Zero();
  // Strict priority level: 0 is solved first; larger numbers are solved in the null space
  // of all smaller ones. Several tasks may share a level (stacked rows).
  int priority = 0;
  double weight = 1.0;      // > 0; rows and error scaled by sqrt(weight) within the level
  double tolerance = 1e-3;  // > 0; converged when |e| <= tolerance (m or rad)
  bool enabled = true;
  // Position, Orientation: how many bones, from `bone` up towards the root and `bone`
  // itself included, the task may move (Blender's IK chain_count); 0 = the whole chain.
  // The dofs above the chain get zero Jacobian columns: this task never asks them to
  // move, while higher levels, lower levels and comfort still may.
  int chain_length = 0;

  int rows() const;  // number of error rows: enabled axes, 3 or 2
};

// Throws Error naming the task (`who`) for: a kind outside TaskKind, bone out of range, non-finite
// point or target, a target rotation that is not a rotation, no axes (a level with no rows), weight
// or tolerance not positive and finite.
void validate_task(const Skeleton& model, const Task& task, const std::string& who);

// Error (task.rows()) and Jacobian (task.rows() x n_dofs) at the pose of ws.
// forward_kinematics() must have run; for CenterOfMass also center_of_mass().
// supports: the support points at the current pose. floor: the floor plane of the load
// case (floor_frame(gravity)); a CoM task's rows are the CoM's floor coordinates, so a Y-up
// armature balances like the same pose on a Z-up one. A CoM task with
// target_support_centre aims at the supports' centre in that plane; as the support points
// are fixed to bones that the IK moves too, its Jacobian is J_com - mean of the support
// points' Jacobians (floor rows), i.e. the task is the CoM relative to the supports.
// Without supports such a task throws Error. `scratch` is 3 x n_dofs.
void evaluate_task(const Skeleton& model, const Workspace& ws, const Task& task,
                   const std::vector<Support>& supports, const FloorFrame& floor,
                   Eigen::Ref<Eigen::VectorXd> error, Eigen::Ref<Eigen::MatrixXd> jacobian,
                   Eigen::Ref<Eigen::MatrixXd> scratch);

// |e| of the task at the pose of ws (no Jacobian).
double task_error_norm(const Skeleton& model, const Workspace& ws, const Task& task,
                       const std::vector<Support>& supports, const FloorFrame& floor);

// Centre of the support points in floor coordinates (FloorFrame; the default is Z-up's
// (x, y)); Error when there are none.
Eigen::Vector2d support_centre(const std::vector<Support>& supports,
                               const FloorFrame& floor = FloorFrame{});

}  // namespace halfjoint
