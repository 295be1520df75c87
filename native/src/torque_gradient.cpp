#include "halfjoint/torque_gradient.hpp"

#include <array>
#include <cmath>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/swing_twist.hpp"

namespace halfjoint {

void TorqueGradientScratch::resize(const Skeleton& model) {
  const size_t nb = model.bone_count(), nd = model.dof_count();
  if (force.size() != nb) {
    force.assign(nb, Vec3::Zero());
    outer.assign(nb, Mat3::Zero());
  }
  if (w.size() != nd) {
    w.assign(nd, Vec3::Zero());
    delta_moment.assign(nd, Vec3::Zero());
    sigma.assign(nd, 0.0);
  }
  const Eigen::Index n = model.dof_count();
  if (dt.size() != n) dt.setZero(n);
  if (com_jacobian.cols() != n) com_jacobian.setZero(3, n);
}

namespace {

// The sums every pass below reads: the whole body's net force F_tot and moment M_tot about
// the armature origin, and the support shares of MODEL.md 2.
struct BodyTotals {
  Vec3 force = Vec3::Zero();   // F_tot
  Vec3 moment = Vec3::Zero();  // M_tot = sum p x f
  SupportShares split;
  bool share_varies = false;  // two supports with t(q) strictly inside (0, 1): d t / d q != 0
};

// sum p x f from the antisymmetric part of sum p f^T.
Vec3 moment_of(const Mat3& S) {
  return Vec3(S(1, 2) - S(2, 1), S(2, 0) - S(0, 2), S(0, 1) - S(1, 0));
}

// 1 if bone b carries support 1 and not support 0, -1 the other way round, else 0: the
// sign c_d with which the couple between two feet loads a dof of bone b.
double support_couple_sign(const Skeleton& model, int b, const std::vector<Support>& supports) {
  return (model.in_subtree(b, supports[1].bone) ? 1.0 : 0.0) -
         (model.in_subtree(b, supports[0].bone) ? 1.0 : 0.0);
}

// Calls f(e) for every dof e whose q_e moves the axis of dof d: the outer axes of d's bone
// (e < d), then every dof of its strict ancestors.
template <typename F>
void for_each_axis_mover(const Skeleton& model, int d, F&& f) {
  const Bone& bone = model.bone(model.dof(d).bone);
  for (int e = bone.first_dof; e < d; ++e) f(e);
  for (int p = bone.parent; p >= 0; p = model.bone(p).parent) {
    const Bone& pb = model.bone(p);
    for (int e = pb.first_dof; e < pb.first_dof + pb.dof_count; ++e) f(e);
  }
}

// Backward pass over the bones: per bone the net force F_b and S_b = sum p_k f_k^T of the
// weights and point loads acting on its subtree (children follow parents, so one sweep from
// the last bone does it), and the whole body's totals.
void subtree_force_sums(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                        TorqueGradientScratch& s, BodyTotals& totals) {
  const int nb = model.bone_count();
  for (int b = 0; b < nb; ++b) {
    const Vec3 weight = model.bone(b).mass * load_case.gravity;
    s.force[b] = weight;
    s.outer[b] = ws.com[b] * weight.transpose();
  }
  for (const PointLoad& load : load_case.loads) {
    s.force[load.bone] += load.force;
    s.outer[load.bone] += load.point * load.force.transpose();
  }
  Mat3 outer_total = Mat3::Zero();
  for (int b = nb - 1; b >= 0; --b) {
    const int p = model.bone(b).parent;
    if (p >= 0) {
      s.force[p] += s.force[b];
      s.outer[p] += s.outer[b];
    } else {
      totals.force += s.force[b];
      outer_total += s.outer[b];
    }
  }
  totals.moment = moment_of(outer_total);
}

// Per dof e, the change of the moment of subtree(bone(e)) when q_e turns it:
//   w_e = sum_{k in subtree(bone(e))} (a_e x (p_k - o_e)) x f_k
//       = (S - o_e F^T) a_e - a_e (tr S - o_e . F)   [(v x r) x f = r (f.v) - v (f.r)].
void subtree_moment_derivatives(const Skeleton& model, const Workspace& ws,
                                TorqueGradientScratch& s) {
  for (int e = 0; e < model.dof_count(); ++e) {
    const int b = model.dof(e).bone;
    const Vec3& a = ws.axis[e];
    const Vec3& o = ws.origin[e];
    const Mat3& S = s.outer[b];
    const Vec3& F = s.force[b];
    s.w[e] = S * a - o * F.dot(a) - a * (S.trace() - o.dot(F));
  }
}

// Support shares (MODEL.md 2), sigma_d (the shares of the supports in subtree(d)) and, with
// two supports, d t / d q of the share t of the second support.
void support_share_derivatives(const Skeleton& model, const Workspace& ws,
                               const LoadCase& load_case, TorqueGradientScratch& s,
                               BodyTotals& totals) {
  const int nd = model.dof_count();
  const auto& supports = load_case.supports;
  const SupportShares split = split_supports(model, ws, load_case);
  totals.split = split;
  if (supports.size() == 2) {
    // The floor plane is normal to gravity (FloorFrame; (x, y) on a Z-up armature).
    const FloorFrame floor = floor_frame(load_case.gravity);
    const Eigen::Vector2d pa = floor.coordinates(supports[0].point);
    const Eigen::Vector2d u = floor.coordinates(supports[1].point) - pa;
    const Eigen::Vector2d v = split.floor_point - pa;
    const double len2 = u.squaredNorm();
    const double t_raw = split.t_unclamped;
    const bool resultant = load_case.split == SupportSplit::Resultant;
    // Resultant (MODEL.md 2): c = sum f_z,k p_k / F_z (z: along up, against gravity), so
    // d c / d q_e = a_e x (sum_{k in subtree(bone(e))} f_z,k p_k - o_e F_z,sub) / F_z, the
    // subtree sums being S_b up and F_b . up (column z of S_b and the z of F_b, Z up).
    const double fz_total = totals.force.dot(floor.up);
    const bool defined = resultant ? !split.degenerate : model.total_mass() > 0.0;
    if (len2 > 1e-18 && t_raw > 0.0 && t_raw < 1.0 && defined) {
      totals.share_varies = true;
      if (!resultant) center_of_mass_jacobian(model, ws, s.com_jacobian);
      for (int e = 0; e < nd; ++e) {
        const int be = model.dof(e).bone;
        const Vec3& a = ws.axis[e];
        const Vec3& o = ws.origin[e];
        Vec3 d0 = Vec3::Zero(), d1 = Vec3::Zero();
        if (model.in_subtree(be, supports[0].bone)) d0 = a.cross(supports[0].point - o);
        if (model.in_subtree(be, supports[1].bone)) d1 = a.cross(supports[1].point - o);
        const Eigen::Vector2d du = floor.coordinates(d1 - d0);
        const Eigen::Vector2d dc =
            resultant ? Eigen::Vector2d(floor.coordinates(a.cross(s.outer[be] * floor.up -
                                                                  o * s.force[be].dot(floor.up))) /
                                        fz_total)
                      : floor.coordinates(s.com_jacobian.col(e));
        const Eigen::Vector2d dv = dc - floor.coordinates(d0);
        s.dt[e] = (du.dot(v) + u.dot(dv)) / len2 - 2.0 * t_raw * u.dot(du) / len2;
      }
    }
  }
  for (int d = 0; d < nd; ++d) {
    double sigma = 0.0;
    for (size_t i = 0; i < supports.size(); ++i) {
      if (model.in_subtree(model.dof(d).bone, supports[i].bone)) sigma += split.share[i];
    }
    s.sigma[d] = sigma;
  }
}

// The load torques of the free body, tau_load[d] = a_d . (M_b - o_d x F_b), and their
// derivatives. Rows: the entries where e moves d's axis (outer axes of d's bone, all axes
// of its strict ancestors), and e on d's own bone at or after d. Columns: e on a strict
// descendant of d's bone moves part of the subtree: a_d . w_e.
void free_body_terms(const Skeleton& model, const Workspace& ws, const TorqueGradientScratch& s,
                     Eigen::Ref<Eigen::MatrixXd> dtau_dq, Eigen::VectorXd* tau_load) {
  const int nd = model.dof_count();
  set_zero(dtau_dq);
  for (int d = 0; d < nd; ++d) {
    const Dof& dof = model.dof(d);
    const int b = dof.bone;
    const Bone& bone = model.bone(b);
    const Vec3& a_d = ws.axis[d];
    const Vec3& o_d = ws.origin[d];
    const Mat3& S = s.outer[b];
    const Vec3& F = s.force[b];
    // u_d = (K_b - [o_d]x [F_b]x)^T a_d with K_b = S_b^T - tr(S_b) I, [o]x [F]x = F o^T - (o.F) I.
    const Vec3 u_d = S * a_d - o_d * F.dot(a_d) + (o_d.dot(F) - S.trace()) * a_d;
    for (int e = bone.first_dof; e < d; ++e) dtau_dq(d, e) = -u_d.dot(ws.axis[e]);
    for (int e = d; e < bone.first_dof + bone.dof_count; ++e) dtau_dq(d, e) = -a_d.dot(s.w[e]);
    for (int p = bone.parent; p >= 0; p = model.bone(p).parent) {
      const Bone& pb = model.bone(p);
      for (int e = pb.first_dof; e < pb.first_dof + pb.dof_count; ++e) {
        dtau_dq(d, e) = -u_d.dot(ws.axis[e]);
      }
    }
    if (tau_load) (*tau_load)[d] = -a_d.dot(moment_of(S) - o_d.cross(F));
  }
  for (int e = 0; e < nd; ++e) {
    for (int p = model.bone(model.dof(e).bone).parent; p >= 0; p = model.bone(p).parent) {
      const Bone& pb = model.bone(p);
      for (int d = pb.first_dof; d < pb.first_dof + pb.dof_count; ++d) {
        dtau_dq(d, e) = -ws.axis[d].dot(s.w[e]);
      }
    }
  }
}

// Two supports: each foot takes its share of the force at its own point and the couple
// about p_t (static_torques.cpp), which adds to the load torque of dof d
//   X_d = c_d t (1 - t) a_d . (Delta x R),  Delta = p_S1 - p_S0,  R = -F_tot,
// c_d = [S1 in subtree(d)] - [S0 in subtree(d)] (the extras cancel when both are in).
void two_support_couple_terms(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                              TorqueGradientScratch& s, const BodyTotals& totals,
                              Eigen::Ref<Eigen::MatrixXd> dtau_dq, Eigen::VectorXd* tau_load) {
  const int nd = model.dof_count();
  const auto& supports = load_case.supports;
  const double t = totals.split.share[1];
  const double tt = t * (1.0 - t);
  const Vec3 delta = supports[1].point - supports[0].point;
  const Vec3 reaction = -totals.force;
  const Vec3 lever = delta.cross(reaction);
  // What does not depend on the row: d Delta / d q_e x R per column (0 unless e moves a foot).
  for (int e = 0; e < nd; ++e) {
    const Dof& de = model.dof(e);
    const Vec3& a_e = ws.axis[e];
    const Vec3& o_e = ws.origin[e];
    Vec3 d_delta = Vec3::Zero();
    if (model.in_subtree(de.bone, supports[1].bone)) d_delta += a_e.cross(supports[1].point - o_e);
    if (model.in_subtree(de.bone, supports[0].bone)) d_delta -= a_e.cross(supports[0].point - o_e);
    s.delta_moment[e] = d_delta.cross(reaction);
  }
  for (int d = 0; d < nd; ++d) {
    const double c = support_couple_sign(model, model.dof(d).bone, supports);
    if (c == 0.0) continue;
    const Vec3& a_d = ws.axis[d];
    const double lever_d = a_d.dot(lever);
    if (tau_load) (*tau_load)[d] -= c * tt * lever_d;
    const double share = totals.share_varies ? (1.0 - 2.0 * t) * lever_d : 0.0;
    for (int e = 0; e < nd; ++e) {
      dtau_dq(d, e) -= c * (tt * a_d.dot(s.delta_moment[e]) + share * s.dt[e]);
    }
    // The axis a_d itself turns with q_e.
    for_each_axis_mover(model, d,
                        [&](int e) { dtau_dq(d, e) -= c * tt * ws.axis[e].cross(a_d).dot(lever); });
  }
}

// Ground reaction rows: - sigma_d dR_d - R_d dsigma_d, R_d = a_d . (M_tot - o_d x F_tot).
void ground_reaction_terms(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                           const TorqueGradientScratch& s, const BodyTotals& totals,
                           Eigen::Ref<Eigen::MatrixXd> dtau_dq, Eigen::VectorXd* tau_load) {
  const int nd = model.dof_count();
  for (int d = 0; d < nd; ++d) {
    // d sigma_d / d t
    const double dchi = totals.share_varies
                            ? support_couple_sign(model, model.dof(d).bone, load_case.supports)
                            : 0.0;
    const double sigma = s.sigma[d];
    if (sigma == 0.0 && dchi == 0.0) continue;
    const Vec3& a_d = ws.axis[d];
    const Vec3& o_d = ws.origin[d];
    const Vec3 m_d = totals.moment - o_d.cross(totals.force);
    const double R_d = a_d.dot(m_d);
    if (tau_load) (*tau_load)[d] += sigma * R_d;
    const double share = totals.share_varies ? R_d * dchi : 0.0;
    for (int e = 0; e < nd; ++e) dtau_dq(d, e) += sigma * a_d.dot(s.w[e]) + share * s.dt[e];
    // The axis a_d and the origin o_d turn with q_e.
    for_each_axis_mover(model, d, [&](int e) {
      const Vec3& a_e = ws.axis[e];
      dtau_dq(d, e) += sigma * (a_e.cross(a_d).dot(m_d) -
                                a_d.dot(a_e.cross(o_d - ws.origin[e]).cross(totals.force)));
    });
  }
}

// Bones with a torque frame (MODEL.md 1.1): their dofs' rows above were taken about the
// dofs' own axes; here they are replaced. tau_load[k] = e_k . V, V the load moment about
// the bone's head o of what the rows above sum (free body, the couple between two feet,
// the ground reaction), and
//   d tau_load[k] / d q_e = e_k . dV/dq_e + (d e_k / d q_e) . V,
// with dV/dq_e (no axis turning: e_k's own motion is the second term)
//   free body: w_e for e in subtree(b) (only the moment arms of subtree(bone(e)) change);
//              S_b a_e - o (F_b . a_e) - a_e (tr S_b - o . F_b) for e on a strict ancestor
//              (the subtree and o turn about a_e together; the pivot drops out);
//   couple:    c_b [t (1 - t) dDelta_e x R + (1 - 2 t) dt_e Delta x R];
//   ground:    -sigma_b (w_e - [e on a strict ancestor] (a_e x (o - o_e)) x F_tot)
//              - c_b dt_e m,  m = M_tot - o x F_tot;
// and d e_k / d q_e = a_e x e_k for e on a strict ancestor (the frame turns rigidly with
// the parent and the bone), the swing's derivative for du = a_e x u for e on the bone
// itself (carry_by_swing_derivative), 0 otherwise.
void torque_frame_rows(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                       const TorqueGradientScratch& s, const BodyTotals& totals,
                       Eigen::Ref<Eigen::MatrixXd> dtau_dq, Eigen::VectorXd* tau_load) {
  const int nd = model.dof_count();
  const auto& supports = load_case.supports;
  const bool two = supports.size() == 2;
  for (int b = 0; b < model.bone_count(); ++b) {
    const Bone& bone = model.bone(b);
    if (!bone.torque_frame) continue;
    const int d0 = bone.first_dof;
    const Vec3& o = ws.origin[d0];
    const Mat3& S = s.outer[b];
    const Vec3& F = s.force[b];
    const double sigma = s.sigma[d0];
    const double c_b = two ? support_couple_sign(model, b, supports) : 0.0;
    const Vec3 m = totals.moment - o.cross(totals.force);
    const double t = two ? totals.split.share[1] : 0.0;
    const double tt = t * (1.0 - t);
    const Vec3 reaction = -totals.force;
    const Vec3 lever =
        two ? Vec3((supports[1].point - supports[0].point).cross(reaction)) : Vec3::Zero();
    Vec3 V = moment_of(S) - o.cross(F) + c_b * tt * lever;
    if (!supports.empty()) V -= sigma * m;
    const Mat3 parent = bone.parent >= 0 ? ws.rotation[bone.parent] : Mat3::Identity();
    const Vec3 r = parent * bone.torque_frame->neutral;
    const Vec3 u = (ws.tail[b] - ws.head[b]).normalized();
    std::array<Vec3, 3> g, e;
    for (int k = 0; k < 3; ++k) {
      g[k] = parent * bone.torque_frame->axes[k];
      e[k] = ws.torque_axis[d0 + k];
      if (tau_load) (*tau_load)[d0 + k] = -e[k].dot(V);
    }
    for (int col = 0; col < nd; ++col) {
      const int be = model.dof(col).bone;
      const Vec3& a_e = ws.axis[col];
      const Vec3& o_e = ws.origin[col];
      const bool ancestor = be != b && model.in_subtree(be, b);
      Vec3 dV = Vec3::Zero();
      if (model.in_subtree(b, be)) {
        dV = s.w[col];
      } else if (ancestor) {
        dV = S * a_e - o * F.dot(a_e) - a_e * (S.trace() - o.dot(F));
      }
      if (c_b != 0.0) {
        Vec3 d_delta = Vec3::Zero();
        if (model.in_subtree(be, supports[1].bone)) d_delta += a_e.cross(supports[1].point - o_e);
        if (model.in_subtree(be, supports[0].bone)) d_delta -= a_e.cross(supports[0].point - o_e);
        Vec3 dX = tt * d_delta.cross(reaction);
        if (totals.share_varies) dX += (1.0 - 2.0 * t) * s.dt[col] * lever;
        dV += c_b * dX;
      }
      if (!supports.empty()) {
        Vec3 dm = s.w[col];
        if (ancestor) dm -= a_e.cross(o - o_e).cross(totals.force);
        dV -= sigma * dm;
        if (totals.share_varies) dV -= c_b * s.dt[col] * m;
      }
      for (int k = 0; k < 3; ++k) {
        Vec3 de = Vec3::Zero();
        if (ancestor) {
          de = a_e.cross(e[k]);
        } else if (be == b) {
          de = carry_by_swing_derivative(r, u, g[k], a_e.cross(u));
        }
        dtau_dq(d0 + k, col) = -(e[k].dot(dV) + de.dot(V));
      }
    }
  }
}

}  // namespace

// The passes in order: force sums up the tree, moment derivatives per dof, the support
// shares and their derivative, then the free body, the couple between two feet and the
// ground reaction, the rows of bones with a torque frame. The formulas below are those of
// the load torques; each pass writes them negated, since the muscle torque is minus the
// load torque (negation is exact, so this equals negating the sums afterwards bit for bit).
void muscle_torque_gradient(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                            Eigen::Ref<Eigen::MatrixXd> dtau_dq, TorqueGradientScratch& s,
                            Eigen::VectorXd* tau_muscle) {
  const int nd = model.dof_count();
  if (dtau_dq.rows() != nd || dtau_dq.cols() != nd) {
    throw Error("muscle_torque_gradient: matrix must be " + std::to_string(nd) + " x " +
                std::to_string(nd));
  }
  validate(model, load_case);
  s.resize(model);
  if (tau_muscle && tau_muscle->size() != nd) tau_muscle->resize(nd);

  BodyTotals totals;
  subtree_force_sums(model, ws, load_case, s, totals);
  subtree_moment_derivatives(model, ws, s);
  support_share_derivatives(model, ws, load_case, s, totals);
  free_body_terms(model, ws, s, dtau_dq, tau_muscle);
  if (load_case.supports.size() == 2) {
    two_support_couple_terms(model, ws, load_case, s, totals, dtau_dq, tau_muscle);
  }
  if (!load_case.supports.empty()) {
    ground_reaction_terms(model, ws, load_case, s, totals, dtau_dq, tau_muscle);
  }
  torque_frame_rows(model, ws, load_case, s, totals, dtau_dq, tau_muscle);
}

void muscle_torque_gradient(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                            Eigen::Ref<Eigen::MatrixXd> dtau_dq) {
  TorqueGradientScratch scratch;
  muscle_torque_gradient(model, ws, load_case, dtau_dq, scratch);
}

void half_joint_torque_gradient(const Eigen::Ref<const Eigen::VectorXd>& tau_muscle,
                                const Eigen::Ref<const Eigen::MatrixXd>& dtau_dq,
                                Eigen::Ref<Eigen::MatrixXd> dtau_h_dq) {
  const Eigen::Index nd = tau_muscle.size();
  if (dtau_dq.rows() != nd || dtau_h_dq.rows() != 2 * nd || dtau_h_dq.cols() != dtau_dq.cols()) {
    throw Error("half_joint_torque_gradient: shape mismatch");
  }
  for (Eigen::Index d = 0; d < nd; ++d) {
    if (tau_muscle[d] > 0.0) {
      dtau_h_dq.row(2 * d) = dtau_dq.row(d);
      dtau_h_dq.row(2 * d + 1).setZero();
    } else if (tau_muscle[d] < 0.0) {
      dtau_h_dq.row(2 * d).setZero();
      dtau_h_dq.row(2 * d + 1) = -dtau_dq.row(d);
    } else {
      dtau_h_dq.row(2 * d).setZero();
      dtau_h_dq.row(2 * d + 1).setZero();
    }
  }
}

}  // namespace halfjoint
