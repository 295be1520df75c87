#pragma once
// Analytic Jacobian of the static muscle torques with respect to the joint angles,
// d tau_m / d q (MODEL.md 2 differentiated; used by the fatigue guards and the comfort
// term of MODEL.md 5.2 and 5.4).
//
// Every force of the LoadCase is taken as fixed to its bone (the point moves with the bone,
// the force vector keeps its armature-space direction: a weight, a held mass); segment
// weights act at the segment centres of mass. Derivation, with r = p - o:
//   tau_load[d] = a_d . (M_b - o_d x F_b),  F_b, M_b the force and moment (about the
//   armature origin) of the forces on subtree(b), b = bone(d);
//   d a_d / d q_e = a_e x a_d   when e moves d's axis (e on a strict ancestor bone, or an
//                               outer axis of the same bone);
//   d p / d q_e   = a_e x (p - o_e) for points on bones in subtree(bone(e)).
// If e moves d's axis, the whole subtree rotates rigidly about a_e while the forces keep
// their direction, which is the same as rotating the forces by -q_e:
//   d tau_load[d] / d q_e = a_d . (K_b - [o_d]x [F_b]x) a_e,  K_b = sum [p_k]x [f_k]x.
// Otherwise, if e moves part of subtree(b), only the moment arms of subtree(bone(e)) change:
//   d tau_load[d] / d q_e = a_d . w_e,  w_e = sum_{k in subtree(bone(e))} (a_e x (p_k - o_e)) x
//   f_k,
// which is also d M_total / d q_e.
// Supports (MODEL.md 2): the reaction applied by share s_i is the wrench
// (-s_i F_total, -s_i M_total about the origin), whatever the support point, so
//   tau_load[d] = free part - sigma_d a_d . (M_total - o_d x F_total),
// sigma_d the sum of the shares of the supports in subtree(d). With two supports the share
// t(q) (floor-plane projection of the vertical resultant c = sum f_z,k p_k / F_z, or by
// option of the centre of mass, onto the segment between the support points, which move
// with their bones) is differentiated too; its derivative is 0 where t is clamped to 0 or
// 1 (one-sided there).
#include <Eigen/Core>
#include <vector>

#include "halfjoint/skeleton.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

// Scratch of torque_gradient, reused across calls so the steady state does not allocate.
struct TorqueGradientScratch {
  std::vector<Vec3> force;         // F_b, subtree sums
  std::vector<Mat3> outer;         // S_b = sum p_k f_k^T, subtree sums
  std::vector<Vec3> w;             // w_e per dof
  std::vector<Vec3> delta_moment;  // two supports: d (p_S1 - p_S0) / d q_e x R per dof
  std::vector<double> sigma;       // sum of support shares in subtree(d), per dof
  Eigen::VectorXd dt;              // d t / d q (two supports)
  Eigen::MatrixXd com_jacobian;
  void resize(const Skeleton& model);
};

// d tau_m / d q (n_dofs x n_dofs; row d, column e = d tau_m[d] / d q_e) at the pose of ws
// (forward_kinematics() and center_of_mass() must have run). Optionally also the muscle
// torques tau_m (n_dofs) from the same sums. Points of the LoadCase are at the current
// pose. Throws Error on a shape mismatch or an invalid LoadCase.
void muscle_torque_gradient(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                            Eigen::Ref<Eigen::MatrixXd> dtau_dq, TorqueGradientScratch& scratch,
                            Eigen::VectorXd* tau_muscle = nullptr);

// Convenience overload with its own scratch.
void muscle_torque_gradient(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                            Eigen::Ref<Eigen::MatrixXd> dtau_dq);

// Half-joint torque gradient (MODEL.md 2 split): row 2d is row d of dtau_dq where
// tau_m[d] > 0, row 2d + 1 is minus row d where tau_m[d] < 0; other rows 0.
void half_joint_torque_gradient(const Eigen::Ref<const Eigen::VectorXd>& tau_muscle,
                                const Eigen::Ref<const Eigen::MatrixXd>& dtau_dq,
                                Eigen::Ref<Eigen::MatrixXd> dtau_h_dq);

}  // namespace halfjoint
