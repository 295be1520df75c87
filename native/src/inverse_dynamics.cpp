#include "halfjoint/inverse_dynamics.hpp"

#include <cmath>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"

namespace halfjoint {
namespace {

// Spatial algebra (Featherstone 2008, ch. 2), vectors (angular; linear) about the origin.
Vec3 ang(const Vec6& v) { return v.head<3>(); }
Vec3 lin(const Vec6& v) { return v.tail<3>(); }
Vec6 spatial(const Vec3& angular, const Vec3& linear) {
  Vec6 out;
  out << angular, linear;
  return out;
}
// Motion cross product m1 x m2 (eq. 2.31).
Vec6 motion_cross(const Vec6& m1, const Vec6& m2) {
  return spatial(ang(m1).cross(ang(m2)), ang(m1).cross(lin(m2)) + lin(m1).cross(ang(m2)));
}
// Force cross product m x* f (eq. 2.32).
Vec6 force_cross(const Vec6& m, const Vec6& f) {
  return spatial(ang(m).cross(ang(f)) + lin(m).cross(lin(f)), ang(m).cross(lin(f)));
}
// Spatial inertia about the origin of a body (mass m, CoM c, inertia I_c about c) applied
// to a motion V = (omega; v_O): momentum (I_c omega + c x p; p), p = m (v_O + omega x c).
Vec6 apply_inertia(double m, const Vec3& c, const Mat3& inertia_c, const Vec6& V) {
  const Vec3 p = m * (lin(V) + ang(V).cross(c));
  return spatial(inertia_c * ang(V) + c.cross(p), p);
}

void check_sizes(const Skeleton& model, const Eigen::VectorXd& v, const char* what) {
  if (v.size() != model.dof_count()) {
    throw Error(std::string(what) + ": expected " + std::to_string(model.dof_count()) +
                " values, got " + std::to_string(v.size()));
  }
  for (int d = 0; d < model.dof_count(); ++d) {  // v.size() == dof_count(); dof(int)
    if (!std::isfinite(v[d])) {
      throw Error(std::string(what) + ": dof " + std::to_string(d) + " of bone '" +
                  model.bone(model.dof(d).bone).name + "' is not finite");
    }
  }
}

// validate() builds messages eagerly; check cheaply first so the steady state does not
// allocate, and let validate() name the problem when there is one.
void check_load_case(const Skeleton& model, const LoadCase& lc) {
  bool ok = lc.gravity.allFinite() && lc.supports.size() <= 2;
  for (const PointLoad& l : lc.loads) {
    ok = ok && l.bone >= 0 && l.bone < model.bone_count() && l.point.allFinite() &&
         l.force.allFinite();
  }
  for (const Support& s : lc.supports) {
    ok = ok && s.bone >= 0 && s.bone < model.bone_count() && s.point.allFinite();
  }
  if (!ok) validate(model, lc);
}

// Pass 1 (DYNAMICS.md eq. D2-D3): V_b = V_parent + sum_d S_d qd_d and
// A_b = A_parent + sum_d (S_d qdd_d + V_(d-) x S_d qd_d), V_(d-) the velocity of the frame
// that carries axis d (the parent's motion and the bone's outer axes: a_d is fixed there).
void forward_motion(const Skeleton& model, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                    const RootMotion& root, const Vec3& gravity, DynamicsWorkspace& dws) {
  const Workspace& ws = dws.kinematics;
  for (int d = 0; d < model.dof_count(); ++d) {
    dws.joint_axis[d] = spatial(ws.axis[d], ws.origin[d].cross(ws.axis[d]));
  }
  // The base: spatial velocity (omega_0; v_0) and acceleration (alpha_0; a_0 - omega_0 x
  // v_0), gravity added as an upward acceleration -g (eq. D1) so that weights need no
  // separate term.
  const Vec6 base_velocity = spatial(root.angular_velocity, root.linear_velocity);
  const Vec6 base_acceleration = spatial(
      root.angular_acceleration,
      root.linear_acceleration - root.angular_velocity.cross(root.linear_velocity) - gravity);
  for (int b = 0; b < model.bone_count(); ++b) {
    const Bone& bone = model.bone(b);
    Vec6 V = bone.parent >= 0 ? dws.velocity[bone.parent] : base_velocity;
    Vec6 A = bone.parent >= 0 ? dws.acceleration[bone.parent] : base_acceleration;
    for (int d = bone.first_dof; d < bone.first_dof + bone.dof_count; ++d) {
      const Vec6& S = dws.joint_axis[d];
      A += S * qdd[d] + motion_cross(V, S) * qd[d];
      V += S * qd[d];
    }
    dws.velocity[b] = V;
    dws.acceleration[b] = A;
  }
}

// Pass 2 (eq. D4-D6): f_b = I_b A_b + V_b x* I_b V_b - (the loads on b); with supports,
// the ground's wrench W = sum_b f_b shared between the feet as in the statics.
void body_wrenches(const Skeleton& model, const LoadCase& lc, DynamicsWorkspace& dws) {
  const Workspace& ws = dws.kinematics;
  Vec6 total = Vec6::Zero();
  double fz = 0.0, fz_abs = 0.0;
  Eigen::Vector2d fz_moment = Eigen::Vector2d::Zero();
  const FloorFrame floor = floor_frame(lc.gravity);  // "vertical" is along gravity
  for (int b = 0; b < model.bone_count(); ++b) {
    const Bone& bone = model.bone(b);
    const Mat3& R = ws.rotation[b];
    dws.inertia[b] = R * rest_inertia(bone) * R.transpose();
    const Vec6& V = dws.velocity[b];
    const Vec6& A = dws.acceleration[b];
    const Vec3& c = ws.com[b];
    dws.force[b] = apply_inertia(bone.mass, c, dws.inertia[b], A) +
                   force_cross(V, apply_inertia(bone.mass, c, dws.inertia[b], V));
    // Classical acceleration of the CoM, a_c = vdot_O + alpha x c + omega x v_c (with the
    // gravity offset: a_c - g). -m (a_c - g) is the weight plus the d'Alembert force.
    const Vec3 v_c = lin(V) + ang(V).cross(c);
    const Vec3 a_c_minus_g = lin(A) + ang(A).cross(c) + ang(V).cross(v_c);
    dws.com_acceleration[b] = a_c_minus_g + lc.gravity;
    const double w = -bone.mass * a_c_minus_g.dot(floor.up);
    fz += w;
    fz_abs += std::abs(w);
    fz_moment += w * floor.coordinates(c);
  }
  for (const PointLoad& load : lc.loads) {
    dws.force[load.bone] -= spatial(load.point.cross(load.force), load.force);
    const double f_up = load.force.dot(floor.up);
    fz += f_up;
    fz_abs += std::abs(f_up);
    fz_moment += f_up * floor.coordinates(load.point);
  }
  dws.ground_force.setZero();
  dws.ground_moment.setZero();
  if (lc.supports.empty()) {
    dws.split = split_supports_at(lc, Eigen::Vector2d::Zero(), true);
    return;
  }
  for (int b = 0; b < model.bone_count(); ++b) total += dws.force[b];
  // Eq. D5: what the floor must supply, the rate of change of the body's momentum minus
  // gravity and the loads.
  dws.ground_moment = ang(total);
  dws.ground_force = lin(total);
  // Eq. D6: t as in MODEL.md 2, the vertical resultant now including the inertial forces.
  if (lc.split == SupportSplit::SegmentMass) {
    dws.split = split_supports_at(lc, floor.coordinates(ws.center_of_mass), true);
  } else {
    const bool defined = std::abs(fz) > 1e-12 * fz_abs;
    dws.split = split_supports_at(
        lc, defined ? Eigen::Vector2d(fz_moment / fz) : Eigen::Vector2d::Zero(), defined);
  }
  Vec3 share_point = Vec3::Zero();
  for (size_t i = 0; i < lc.supports.size(); ++i) {
    share_point += dws.split.share[i] * lc.supports[i].point;
  }
  // Foot i: the force s_i W_f at its point and the couple s_i (W_n - p_t x W_f) about p_t
  // (MODEL.md 2), applied to the foot as an external wrench.
  const Vec3 couple = dws.ground_moment - share_point.cross(dws.ground_force);
  for (size_t i = 0; i < lc.supports.size(); ++i) {
    const Support& s = lc.supports[i];
    const Vec3 f = dws.split.share[i] * dws.ground_force;
    dws.force[s.bone] -= spatial(s.point.cross(f) + dws.split.share[i] * couple, f);
  }
}

// Pass 3 (eq. D7): F_b = f_b + sum over the children, leaves to root; tau_d = S_d . F_b,
// with S_d the dof's torque axis through its origin (its own axis, or the bone's
// swing-carried frame, MODEL.md 1.1): tau_d = e_d . (n_b - o_d x f_b).
void backward_forces(const Skeleton& model, DynamicsWorkspace& dws,
                     Eigen::Ref<Eigen::VectorXd> tau) {
  const Workspace& ws = dws.kinematics;
  for (int b = model.bone_count() - 1; b >= 0; --b) {
    const int p = model.bone(b).parent;
    if (p >= 0) dws.force[p] += dws.force[b];
  }
  for (int d = 0; d < model.dof_count(); ++d) {
    const Vec6& F = dws.force[model.dof(d).bone];
    tau[d] = model.bone(model.dof(d).bone).torque_frame
                 ? ws.torque_axis[d].dot(ang(F) - ws.origin[d].cross(lin(F)))
                 : dws.joint_axis[d].dot(F);
  }
}

}  // namespace

void DynamicsWorkspace::resize(const Skeleton& model) {
  const size_t nb = model.bone_count(), nd = model.dof_count();
  kinematics.resize(model);
  joint_axis.assign(nd, Vec6::Zero());
  velocity.assign(nb, Vec6::Zero());
  acceleration.assign(nb, Vec6::Zero());
  force.assign(nb, Vec6::Zero());
  inertia.assign(nb, Mat3::Zero());
  com_acceleration.assign(nb, Vec3::Zero());
}

void inverse_dynamics(const Skeleton& model, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                      const Eigen::VectorXd& qdd, const RootMotion& root, const LoadCase& load_case,
                      DynamicsWorkspace& dws, Eigen::Ref<Eigen::VectorXd> tau_muscle) {
  check_sizes(model, q, "angles");
  check_sizes(model, qd, "velocities");
  check_sizes(model, qdd, "accelerations");
  if (tau_muscle.size() != model.dof_count()) {
    throw Error("inverse_dynamics: torque vector must have " + std::to_string(model.dof_count()) +
                " entries");
  }
  if (!(root.angular_velocity.allFinite() && root.linear_velocity.allFinite() &&
        root.angular_acceleration.allFinite() && root.linear_acceleration.allFinite())) {
    throw Error("root motion must be finite");
  }
  check_load_case(model, load_case);
  if (static_cast<int>(dws.velocity.size()) != model.bone_count() ||
      static_cast<int>(dws.joint_axis.size()) != model.dof_count()) {
    dws.resize(model);
  }
  forward_kinematics(model, q, dws.kinematics);
  center_of_mass(model, dws.kinematics);
  forward_motion(model, qd, qdd, root, load_case.gravity, dws);
  body_wrenches(model, load_case, dws);
  backward_forces(model, dws, tau_muscle);
}

void fatigue_step_from_torques(const Skeleton& model, const StrengthModel& strength,
                               FatigueBank& bank, const Eigen::VectorXd& q,
                               const Eigen::VectorXd& tau_muscle, double dt, Workspace& ws,
                               Eigen::Ref<Eigen::VectorXd> half_joint_torque, double* st0,
                               const FatigueOutputs& out) {
  check_sizes(model, q, "angles");
  check_sizes(model, tau_muscle, "muscle torques");
  const int nh = model.half_joint_count();
  if (strength.half_joint_count() != nh || static_cast<int>(bank.size()) != nh ||
      half_joint_torque.size() != nh) {
    throw Error("fatigue_step_from_torques: the strength model, fatigue bank and output need " +
                std::to_string(nh) + " half-joints");
  }
  if (!(dt > 0.0 && std::isfinite(dt))) throw Error("dt must be positive and finite");
  forward_kinematics(model, q, ws);
  split_half_joints(tau_muscle, half_joint_torque);              // MODEL.md 2
  strength.evaluate(model, ws, nullptr, st0, nullptr, nullptr);  // MODEL.md 3: st0(q)
  // What the muscles hold: a passive half-joint's share is carried by ligaments and bone.
  bool any_passive = false;
  for (int h = 0; h < nh && !any_passive; ++h) any_passive = strength.passive(h);
  if (!any_passive) {
    bank.step(half_joint_torque.data(), st0, dt, out);
    return;
  }
  Eigen::VectorXd held = half_joint_torque;
  for (int h = 0; h < nh; ++h) {
    if (strength.passive(h)) held[h] = 0.0;
  }
  bank.step(held.data(), st0, dt, out);
}

}  // namespace halfjoint
