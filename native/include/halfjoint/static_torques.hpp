#pragma once
// Static joint torques (MODEL.md section 2; paper section 4, "Current joint torque").
// Velocities and accelerations are ignored: the muscles balance the segments' weights,
// the external point loads and, for a standing figure, the ground reaction.
#include <Eigen/Core>
#include <vector>

#include "halfjoint/skeleton.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

// An external force applied at a point fixed to a bone (a held mass m gives m * g).
struct PointLoad {
  int bone;
  Vec3 point;  // current pose, armature space
  Vec3 force;  // newtons
};

// The bone rests on the ground at `point` (current pose): a foot.
struct Support {
  int bone;
  Vec3 point;
};

struct LoadCase {
  std::vector<PointLoad> loads;
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);
  std::vector<Support> supports;  // none: every root is held by the world; at most 2
};

// Throws Error naming the load or support (index and bone) when a bone index is out of
// range, a vector is not finite, or there are more than two supports.
void validate(const Skeleton& model, const LoadCase& load_case);

// Share of the ground reaction carried by each support (MODEL.md 2): one support takes
// everything; with two, t is where the centre of mass projects in the floor plane onto
// the segment from the first support point to the second, clamped to [0, 1], and the
// shares are (1 - t, t). Needs center_of_mass() to have run.
std::vector<double> support_shares(const Workspace& ws, const LoadCase& load_case);

// Load torque per dof: tau_load[d] = a_d . sum_{forces k on subtree(d)} (p_k - o_d) x f_k,
// plus the ground reaction for dofs whose subtree holds a support. Equal to the paper's
// tau = sum J_i^T F_i + J_G^T P. Needs forward_kinematics() and center_of_mass().
void load_torques(const Skeleton& model, Workspace& ws, const LoadCase& load_case,
                  Eigen::Ref<Eigen::VectorXd> tau_load);

// Muscle torque tau_m = -tau_load: what the muscles must produce (MODEL.md 2).
void muscle_torques(const Skeleton& model, Workspace& ws, const LoadCase& load_case,
                    Eigen::Ref<Eigen::VectorXd> tau_muscle);

// Half-joint split (MODEL.md 2): d+ (index 2d) carries max(tau_m[d], 0), d- (2d + 1)
// carries max(-tau_m[d], 0). Co-contraction is ignored.
void split_half_joints(const Eigen::Ref<const Eigen::VectorXd>& tau_muscle,
                       Eigen::Ref<Eigen::VectorXd> half_joint_torque);

}  // namespace halfjoint
