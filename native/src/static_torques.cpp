#include "halfjoint/static_torques.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "halfjoint/errors.hpp"
#include "halfjoint/limits.hpp"

namespace halfjoint {

namespace {

bool components_within(const Vec3& v, double limit) {
  return v[0] >= -limit && v[0] <= limit && v[1] >= -limit && v[1] <= limit && v[2] >= -limit &&
         v[2] <= limit;  // false for NaN
}

// The conditions validate() checks, as plain comparisons: it runs for every torque and
// gradient evaluation (several per IK iteration), and its named checks build their messages
// before they test.
bool load_case_is_valid(const Skeleton& model, const LoadCase& load_case) {
  if (!components_within(load_case.gravity, kMaxGravity)) return false;
  for (const PointLoad& load : load_case.loads) {
    if (load.bone < 0 || load.bone >= model.bone_count()) return false;
    if (!components_within(load.point, kMaxCoordinate)) return false;
    if (!components_within(load.force, kMaxForce)) return false;
  }
  if (load_case.supports.size() > 2) return false;
  for (const Support& support : load_case.supports) {
    if (support.bone < 0 || support.bone >= model.bone_count()) return false;
    if (!components_within(support.point, kMaxCoordinate)) return false;
  }
  return true;
}

}  // namespace

void validate(const Skeleton& model, const LoadCase& load_case) {
  if (load_case_is_valid(model, load_case)) return;
  // Something is wrong: the named checks say what.
  if (!load_case.gravity.allFinite()) throw Error("gravity must be finite");
  // Bounded so that masses times gravity and forces times lever arms stay finite
  // (limits.hpp): a 1e308 force must be an Error, not NaN torques.
  require_components(load_case.gravity, kMaxGravity, "gravity (m/s^2)");
  for (size_t k = 0; k < load_case.loads.size(); ++k) {
    const PointLoad& load = load_case.loads[k];
    const std::string who = "load " + std::to_string(k);
    model.check_bone_index(load.bone, who);
    const std::string named = who + " on bone '" + model.bone(load.bone).name + "'";
    if (!load.point.allFinite()) throw Error(named + ": point must be finite");
    if (!load.force.allFinite()) throw Error(named + ": force must be finite");
    require_components(load.point, kMaxCoordinate, named + ": point (m)");
    require_components(load.force, kMaxForce, named + ": force (N)");
  }
  if (load_case.supports.size() > 2) {
    throw Error("at most two supports, got " + std::to_string(load_case.supports.size()));
  }
  for (size_t k = 0; k < load_case.supports.size(); ++k) {
    const Support& support = load_case.supports[k];
    const std::string who = "support " + std::to_string(k);
    model.check_bone_index(support.bone, who);
    if (!support.point.allFinite()) {
      throw Error(who + " on bone '" + model.bone(support.bone).name + "': point must be finite");
    }
    require_components(support.point, kMaxCoordinate,
                       who + " on bone '" + model.bone(support.bone).name + "': point (m)");
  }
}

const char* support_split_name(SupportSplit split) {
  for (const SupportSplitEntry& entry : kSupportSplits) {
    if (entry.value == split) return entry.name;
  }
  throw Error("support_split: unknown value " + std::to_string(static_cast<int>(split)));
}

SupportSplit parse_support_split(const std::string& name) {
  std::string names;
  for (const SupportSplitEntry& entry : kSupportSplits) {
    if (name == entry.name) return entry.value;
    names += std::string(names.empty() ? "" : ", ") + entry.name;
  }
  throw Error("support_split: unknown value '" + name + "' (" + names + ")");
}

FloorFrame floor_frame(const Vec3& gravity) {
  FloorFrame frame;
  const double g = gravity.norm();
  if (!(g > 0.0)) return frame;  // no gravity: the armature's z stays "up"
  frame.up = -gravity / g;
  // u: the armature axis least aligned with up, made normal to it (x unless up is near x).
  // For up = (0, 0, 1) this is x itself and v = up x u = y, exactly.
  const Vec3 seed = std::abs(frame.up.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  frame.u = (seed - seed.dot(frame.up) * frame.up).normalized();
  frame.v = frame.up.cross(frame.u);
  return frame;
}

namespace {

// MODEL.md 2: the point where the resultant of the vertical components of all forces
// ("vertical": along the gravity direction, FloorFrame) meets the floor plane,
// c = sum f_up,k p_k / sum f_up,k over the segment weights (at their
// centres of mass) and the point loads. Horizontal components do not move it (the spec's
// reading: a vertical resultant). false when there is no vertical force to speak of.
bool vertical_resultant_point(const Skeleton& model, const Workspace& ws, const LoadCase& load_case,
                              const FloorFrame& frame, Eigen::Vector2d* point) {
  double fz = 0.0, fz_abs = 0.0;
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  const double g_up = load_case.gravity.dot(frame.up);
  for (int b = 0; b < model.bone_count(); ++b) {
    const double w = model.bone(b).mass * g_up;
    fz += w;
    fz_abs += std::abs(w);
    moment += w * frame.coordinates(ws.com[b]);
  }
  for (const PointLoad& load : load_case.loads) {
    const double f_up = load.force.dot(frame.up);
    fz += f_up;
    fz_abs += std::abs(f_up);
    moment += f_up * frame.coordinates(load.point);
  }
  if (!(std::abs(fz) > 1e-12 * fz_abs)) return false;
  *point = moment / fz;
  return true;
}

}  // namespace

SupportShares split_supports_at(const LoadCase& load_case, const Eigen::Vector2d& floor_point,
                                bool defined) {
  const auto& s = load_case.supports;
  SupportShares out;
  out.count = static_cast<int>(s.size());
  if (s.size() < 2) {
    out.t = out.t_unclamped = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  // The floor plane is normal to gravity (FloorFrame; (x, y) on a Z-up armature).
  const FloorFrame frame = floor_frame(load_case.gravity);
  out.floor_point = floor_point;
  const Eigen::Vector2d a = frame.coordinates(s[0].point);
  const Eigen::Vector2d ab = frame.coordinates(s[1].point) - a;
  const Eigen::Vector2d ac = out.floor_point - a;
  const double len2 = ab.squaredNorm();
  // The same expression as the first core's, so that SegmentMass reproduces its bits.
  out.degenerate = !defined || !(len2 > 1e-18);
  out.t_unclamped = out.degenerate ? 0.5 : ab.dot(ac) / len2;
  out.t = std::clamp(out.t_unclamped, 0.0, 1.0);
  out.tipping = out.t_unclamped < 0.0 || out.t_unclamped > 1.0;
  out.share = {{1.0 - out.t, out.t}};
  return out;
}

SupportShares split_supports(const Skeleton& model, const Workspace& ws,
                             const LoadCase& load_case) {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  bool defined = true;
  if (load_case.supports.size() < 2) {
    // nothing to split
  } else if (load_case.split == SupportSplit::SegmentMass) {
    point = floor_frame(load_case.gravity).coordinates(ws.center_of_mass);
  } else {
    defined =
        vertical_resultant_point(model, ws, load_case, floor_frame(load_case.gravity), &point);
  }
  return split_supports_at(load_case, point, defined);
}

std::vector<double> support_shares(const Skeleton& model, const Workspace& ws,
                                   const LoadCase& load_case) {
  const SupportShares shares = split_supports(model, ws, load_case);
  return std::vector<double>(shares.share.begin(), shares.share.begin() + shares.count);
}

void load_torques(const Skeleton& model, Workspace& ws, const LoadCase& load_case,
                  Eigen::Ref<Eigen::VectorXd> tau_load) {
  const int n = model.bone_count();
  // Net force and moment about the armature origin applied to each bone.
  Vec3 total_force = Vec3::Zero(), total_moment = Vec3::Zero();
  for (int b = 0; b < n; ++b) {
    const Vec3 weight = model.bone(b).mass * load_case.gravity;
    ws.subtree_force[b] = weight;
    ws.subtree_moment[b] = ws.com[b].cross(weight);
  }
  for (const PointLoad& load : load_case.loads) {
    ws.subtree_force[load.bone] += load.force;
    ws.subtree_moment[load.bone] += load.point.cross(load.force);
  }
  if (!load_case.supports.empty()) {
    for (int b = 0; b < n; ++b) {
      total_force += ws.subtree_force[b];
      total_moment += ws.subtree_moment[b];
    }
    // Ground reaction (MODEL.md 2): R = -sum f_k and M_R = -sum (p_k - p_t) x f_k, shared
    // by the supports' shares s_i. Support i takes the force s_i R at its own point p_Si
    // and the couple s_i M_R, with M_R taken about p_t = sum s_i p_Si, the point where the
    // vertical resultant (or, by option, the centre of mass) projects onto the support
    // segment. (Taking each couple about its own
    // p_Si would move every foot's force onto the centre-of-mass line, and a figure
    // standing with straight legs under its hips would need hip abduction torque.) With
    // one support p_t = p_S. Applied to the support bone, the reaction enters exactly the
    // dofs whose subtree holds the support.
    const std::array<double, 2> shares = split_supports(model, ws, load_case).share;
    Vec3 share_point = Vec3::Zero();
    for (size_t i = 0; i < load_case.supports.size(); ++i) {
      share_point += shares[i] * load_case.supports[i].point;
    }
    const Vec3 balancing_couple = -(total_moment - share_point.cross(total_force));
    for (size_t i = 0; i < load_case.supports.size(); ++i) {
      const Support& support = load_case.supports[i];
      const Vec3 reaction = -shares[i] * total_force;
      const Vec3 couple = shares[i] * balancing_couple;
      ws.subtree_force[support.bone] += reaction;
      ws.subtree_moment[support.bone] += support.point.cross(reaction) + couple;
    }
  }
  for (int b = n - 1; b >= 0; --b) {
    const int p = model.bone(b).parent;
    if (p >= 0) {
      ws.subtree_force[p] += ws.subtree_force[b];
      ws.subtree_moment[p] += ws.subtree_moment[b];
    }
  }
  for (int d = 0; d < model.dof_count(); ++d) {
    const int b = model.dof(d).bone;
    // sum (p_k - o) x f_k = sum p_k x f_k - o x sum f_k
    const Vec3 moment = ws.subtree_moment[b] - ws.origin[d].cross(ws.subtree_force[b]);
    tau_load[d] = ws.torque_axis[d].dot(moment);
  }
}

void muscle_torques(const Skeleton& model, Workspace& ws, const LoadCase& load_case,
                    Eigen::Ref<Eigen::VectorXd> tau_muscle) {
  load_torques(model, ws, load_case, tau_muscle);
  tau_muscle = -tau_muscle;
}

void split_half_joints(const Eigen::Ref<const Eigen::VectorXd>& tau_muscle,
                       Eigen::Ref<Eigen::VectorXd> half_joint_torque) {
  for (Eigen::Index d = 0; d < tau_muscle.size(); ++d) {
    half_joint_torque[2 * d] = std::max(tau_muscle[d], 0.0);
    half_joint_torque[2 * d + 1] = std::max(-tau_muscle[d], 0.0);
  }
}

}  // namespace halfjoint
