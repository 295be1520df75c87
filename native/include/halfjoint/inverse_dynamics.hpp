#pragma once
// Inverse dynamics of the skeleton's tree (docs/DYNAMICS.md; beyond the paper, which is
// static): the muscle torque per dof when the segments accelerate, by the recursive
// Newton-Euler algorithm (Featherstone, "Rigid Body Dynamics Algorithms", 2008, ch. 5)
// in three named passes:
//   1. forward_motion:   spatial velocity V_b and acceleration A_b of every bone, root to
//                        leaves (DYNAMICS.md eq. D2-D3); gravity enters as an upward
//                        acceleration of the base, A_base = (alpha_0; a_0 - omega_0 x v_0 - g);
//   2. body_wrenches:    the net spatial force each bone needs, f_b = I_b A_b + V_b x* I_b V_b,
//                        minus the external point loads on it (eq. D4); with supports, the
//                        ground reaction = the rate of change of the body's momentum minus
//                        gravity and the loads = sum_b f_b (eq. D5), shared between two feet
//                        by the rule of the statics (MODEL.md 2, eq. D6);
//   3. backward_forces:  F_b = f_b + sum over children, tau_d = S_d . F_b (eq. D7).
// Everything is in armature space at the current pose, spatial vectors about the armature
// origin (angular part first). With qd = qdd = 0 and a still root, the result equals the
// static muscle torques of static_torques.hpp (to round-off).
#include <Eigen/Core>
#include <vector>

#include "halfjoint/fatigue.hpp"
#include "halfjoint/skeleton.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/strength.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

using Vec6 = Eigen::Matrix<double, 6, 1>;  // (angular; linear), about the armature origin

// Motion of the armature frame (which holds every root bone's head) in the world, at the
// current instant, in armature axes. The linear terms are those of the armature origin;
// when the frame does not rotate they are those of every point fixed to it, e.g. the
// root bone's head (the pelvis translation of a motion-capture clip). All zero: the
// fixed base of the statics.
struct RootMotion {
  Vec3 angular_velocity = Vec3::Zero();      // rad/s
  Vec3 linear_velocity = Vec3::Zero();       // m/s
  Vec3 angular_acceleration = Vec3::Zero();  // rad/s^2
  Vec3 linear_acceleration = Vec3::Zero();   // m/s^2, classical (d v / d t of the point)
};

// Per-evaluation storage (sized once per skeleton; evaluations do not allocate).
struct DynamicsWorkspace {
  explicit DynamicsWorkspace(const Skeleton& model) { resize(model); }
  DynamicsWorkspace() = default;
  void resize(const Skeleton& model);

  Workspace kinematics;                // forward kinematics and centre of mass at q
  std::vector<Vec6> joint_axis;        // S_d = (a_d; o_d x a_d) per dof
  std::vector<Vec6> velocity;          // V_b per bone
  std::vector<Vec6> acceleration;      // A_b per bone (with the gravity offset)
  std::vector<Vec6> force;             // f_b, then F_b (subtree sums) per bone
  std::vector<Mat3> inertia;           // I_c of every bone at the pose, about its CoM
  std::vector<Vec3> com_acceleration;  // classical acceleration of each bone's CoM

  // Outputs besides the torques. The ground reaction wrench about the armature origin
  // (zero without supports: then the roots are driven by the world), and its split.
  Vec3 ground_force = Vec3::Zero(), ground_moment = Vec3::Zero();
  SupportShares split;
};

// Muscle torques tau_m (n_dofs) for pose q, velocities qd and accelerations qdd (rad,
// rad/s, rad/s^2; dofs in skeleton order), the armature frame's motion `root`, and the
// external point loads, gravity and supports of `load_case` (points at the current pose
// of q, armature space; MODEL.md 8). Sign as the statics: tau_m is what the muscles
// produce, and tau_m = M(q) qdd + C(q, qd) qd + G(q) - J^T f_ext for a fixed root.
// With supports, the root is free (it carries nothing) and the floor supplies the wrench
// that makes the motion happen; with two, t comes from load_case.split: Resultant, the
// floor point of the vertical resultant of weights, loads and the segments' inertial
// (d'Alembert) forces -m_b a_cb (DYNAMICS.md eq. D6); SegmentMass, the centre of mass.
// Throws Error naming the input on a size mismatch, a non-finite value or a bad LoadCase.
void inverse_dynamics(const Skeleton& model, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                      const Eigen::VectorXd& qdd, const RootMotion& root, const LoadCase& load_case,
                      DynamicsWorkspace& dws, Eigen::Ref<Eigen::VectorXd> tau_muscle);

// The fatigue path of Simulation::step (MODEL.md 2-4) fed with given muscle torques (the
// dynamic ones above, DYNAMICS.md 6) instead of its static ones, one frame: forward
// kinematics at q, the half-joint split of tau_muscle (MODEL.md 2), st0 at that posture
// (MODEL.md 3), and bank.step over dt (MODEL.md 4) in which a passive half-joint
// (kPassiveAction: no muscle group drives it) is fed no load, as Simulation does; its
// torque is still reported in half_joint_torque. Outputs: half_joint_torque and st0
// (half_joint_count values each) and `out` (FatigueBank::step's). Fed the static torques,
// it gives Simulation::step's numbers bit for bit (no IK: the pose is q). Throws Error
// naming the input on a size mismatch or a non-finite value, with the bank unchanged.
void fatigue_step_from_torques(const Skeleton& model, const StrengthModel& strength,
                               FatigueBank& bank, const Eigen::VectorXd& q,
                               const Eigen::VectorXd& tau_muscle, double dt, Workspace& ws,
                               Eigen::Ref<Eigen::VectorXd> half_joint_torque, double* st0,
                               const FatigueOutputs& out);

}  // namespace halfjoint
