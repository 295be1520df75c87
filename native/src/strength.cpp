#include "halfjoint/strength.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "halfjoint/errors.hpp"
#include "halfjoint/fast_math.hpp"
#include "halfjoint/limits.hpp"

namespace halfjoint {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Wraps to [-pi, pi): the sign/offset of an assignment can move a measured angle past
// +-180 deg (a pelvis pointing up and a thigh pointing down read 180 deg apart standing).
inline double wrap_angle(double x) {
  if (x >= -kPi && x < kPi) return x;
  return x - 2.0 * kPi * std::floor((x + kPi) / (2.0 * kPi));
}

// Angle between u and v in [0, pi]; atan2 is accurate near 0 and pi, unlike acos, and needs
// no normalization. fast_math.hpp: libm's atan2 and cos dominated the loop.
inline double unsigned_angle(const Vec3& u, const Vec3& v) {
  return detail::fast_atan2(u.cross(v).norm(), u.dot(v));
}

// Signed angle from u to v about the unit axis n, both projected on the plane normal to
// n: n.(u x v) is unchanged by the projection, u_p.v_p = u.v - (u.n)(v.n).
inline double signed_angle(const Vec3& u, const Vec3& v, const Vec3& n) {
  return detail::fast_atan2(n.dot(u.cross(v)), u.dot(v) - u.dot(n) * v.dot(n));
}

std::string fmt(double v) {
  std::string s = std::to_string(v);
  s.erase(s.find_last_not_of('0') + 1);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Normal distribution and population scaling (MODEL.md 3)
// ---------------------------------------------------------------------------------------

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double normal_quantile(double p) {
  if (!(p > 0.0 && p < 1.0)) throw Error("normal_quantile: p must be in (0, 1), got " + fmt(p));
  // P. J. Acklam, "An algorithm for computing the inverse normal cumulative distribution
  // function" (2003): relative error < 1.15e-9 before refinement.
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  double x;
  if (p < p_low) {
    const double q = std::sqrt(-2.0 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  } else if (p <= 1.0 - p_low) {
    const double q = p - 0.5;
    const double r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  } else {
    const double q = std::sqrt(-2.0 * std::log1p(-p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  }
  // One Halley step on Phi(x) - p (Acklam's refinement) brings it to full double precision.
  const double e = normal_cdf(x) - p;
  const double u = e * std::sqrt(2.0 * kPi) * std::exp(0.5 * x * x);
  return x - u / (1.0 + 0.5 * x * u);
}

double percentile_scale(double percentile) {
  if (!std::isfinite(percentile) || percentile <= 0.0 || percentile >= 100.0) {
    throw Error("percentile must be in (0, 100), got " + fmt(percentile));
  }
  return std::max(kMinPercentileScale, 1.0 + normal_quantile(percentile / 100.0) * kStrengthCv);
}

double percent_capable(double torque, double st_mean) {
  return 100.0 * normal_cdf((st_mean - torque) / (kStrengthCv * st_mean));
}

double default_body_mass(Sex sex) { return sex == Sex::Male ? 75.0 : 62.0; }
double default_height(Sex sex) { return sex == Sex::Male ? 1.75 : 1.65; }

// ---------------------------------------------------------------------------------------
// StrengthModel: set-up (all validation and string work happens here)
// ---------------------------------------------------------------------------------------

StrengthModel::StrengthModel(const Skeleton& model)
    : StrengthModel(model, StrengthTable::builtin()) {}

StrengthModel::StrengthModel(const Skeleton& model, StrengthTable table)
    : table_(std::move(table)) {
  population_ = resolve(Population{});
  percentile_factor_ = percentile_scale(population_.percentile);
  sync(model);
}

void StrengthModel::snapshot(const Skeleton& model) {
  bone_names_.clear();
  parent_.clear();
  for (const Bone& b : model.bones()) {
    bone_names_.push_back(b.name);
    parent_.push_back(b.parent);
  }
  dof_bone_.clear();
  dof_axis_.clear();
  for (const Dof& d : model.dofs()) {
    dof_bone_.push_back(d.bone);
    dof_axis_.push_back(d.index);
  }
}

void StrengthModel::sync(const Skeleton& model) {
  if (model.bone_count() == bone_count() && model.dof_count() == dof_count() &&
      static_cast<int>(entries_.size()) == model.half_joint_count()) {
    return;
  }
  if (model.bone_count() < bone_count() || model.dof_count() < dof_count()) {
    throw Error(
        "strength model: the skeleton has fewer bones or dofs than when the model was "
        "built; build a new StrengthModel");
  }
  snapshot(model);
  const int n = model.half_joint_count();
  const int old = static_cast<int>(entries_.size());
  assignments_.resize(n);
  entries_.resize(n);
  actions_.resize(n);
  for (int h = old; h < n; ++h) {
    assignments_[h] = StrengthAssignment{};
    entries_[h] = compile(h, assignments_[h], population_);
    actions_[h] = assignments_[h].action;
  }
  link_features();
}

Population StrengthModel::resolve(const Population& p) {
  if (!std::isfinite(p.percentile) || p.percentile <= 0.0 || p.percentile >= 100.0) {
    throw Error("population: percentile must be in (0, 100), got " + fmt(p.percentile));
  }
  if (!std::isfinite(p.scale) || p.scale <= 0.0) {
    throw Error("population: scale must be finite and > 0, got " + fmt(p.scale));
  }
  // Bounded so that every strength is finite and > 0 (fuzz finding: a scale of 1e308
  // gave st0 = inf, a denormal one st0 = 0; limits.hpp).
  require_range(p.scale, kMinStrengthScale, kMaxStrengthScale, "population: scale");
  Population r = p;
  if (!r.body_mass) r.body_mass = default_body_mass(p.sex);
  if (!r.height) r.height = default_height(p.sex);
  if (!std::isfinite(*r.body_mass) || *r.body_mass <= 0.0) {
    throw Error("population: body_mass must be finite and > 0 kg, got " + fmt(*r.body_mass));
  }
  require_range(*r.body_mass, 1.0, kMaxBodyMass, "population: body_mass (kg)");
  if (!std::isfinite(*r.height) || *r.height <= 0.0) {
    throw Error("population: height must be finite and > 0 m, got " + fmt(*r.height));
  }
  require_range(*r.height, 0.1, kMaxBodyHeight, "population: height (m)");
  return r;
}

void StrengthModel::set_population(const Population& population) {
  const Population p = resolve(population);
  std::vector<Entry> entries(entries_.size());
  for (size_t h = 0; h < entries_.size(); ++h) {
    entries[h] = compile(static_cast<int>(h), assignments_[h], p);
  }
  population_ = p;
  percentile_factor_ = percentile_scale(p.percentile);
  entries_ = std::move(entries);
  link_features();
}

void StrengthModel::set_gravity(const Vec3& gravity) {
  if (!gravity.allFinite() || gravity.norm() < 1e-12) {
    throw Error("strength gravity must be finite and non-zero");
  }
  down_ = gravity.normalized();
}

void StrengthModel::check_half_joint(int h) const {
  if (h < 0 || h >= half_joint_count()) {
    throw Error("half-joint index " + std::to_string(h) + " out of range (skeleton has " +
                std::to_string(half_joint_count()) + " half-joints)");
  }
}

std::string StrengthModel::describe(int h) const {
  check_half_joint(h);
  const int d = h / 2;
  return "half-joint " + std::to_string(h) + " (bone '" + bone_names_[dof_bone_[d]] + "', axis " +
         std::to_string(dof_axis_[d]) + ", " + (h % 2 == 0 ? "+" : "-") + ")";
}

int StrengthModel::find_bone(const std::string& name) const {
  for (size_t i = 0; i < bone_names_.size(); ++i) {
    if (bone_names_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int StrengthModel::find_dof(int bone, int axis) const {
  for (int d = 0; d < dof_count(); ++d) {
    if (dof_bone_[d] == bone && dof_axis_[d] == axis) return d;
  }
  return -1;
}

StrengthModel::Entry StrengthModel::compile(int h, const StrengthAssignment& a,
                                            const Population& p) const {
  const std::string who = describe(h);
  Entry e;
  e.mean_factor = p.scale * a.scale;
  if (a.constant) {
    e.kind = Entry::Constant;
    e.c0 = *a.constant;
    e.assumed = false;
    e.row = -1;
    return e;
  }
  int row = table_.find(a.action, p.sex);
  if (row < 0) {
    throw Error(who + ": action '" + a.action + "' has no row for sex '" + to_string(p.sex) +
                "' in strength table '" + table_.origin() + "'");
  }
  e.row = row;
  // Follow the ratio chain (validated acyclic by the parser): multiply the factors, the
  // outermost moved peak wins.
  double factor = 1.0;
  double peak_deg = std::numeric_limits<double>::quiet_NaN();
  bool assumed = false;
  while (table_.rows()[row].curve == StrengthCurve::Ratio) {
    const StrengthRow& r = table_.rows()[row];
    factor *= r.p[0];
    if (std::isnan(peak_deg)) peak_deg = r.p[1];
    assumed = assumed || r.assumed;
    row = table_.find(r.base, p.sex);
  }
  const StrengthRow& base = table_.rows()[row];
  e.assumed = assumed || base.assumed;
  e.a = a.proximal;
  e.b = a.distal;
  e.dof = a.dof;
  e.sign = a.sign;
  e.offset = a.offset_deg * kDeg;
  switch (base.curve) {
    case StrengthCurve::Constant:
      e.kind = Entry::Constant;
      e.c0 = factor * base.p[0];
      break;
    case StrengthCurve::ChaffinShoulder: {
      // Chaffin: S = (227.338 + 0.525 aE - 0.296 aS) G, angles in degrees; folded to radians.
      e.kind = Entry::Chaffin;
      e.needs_gravity_angle = true;
      const double g = factor * base.p[3];
      e.c0 = g * base.p[0];
      e.c1 = g * base.p[1] / kDeg;
      e.c2 = g * base.p[2] / kDeg;
      if (e.a < 0 || e.b < 0) {
        throw Error(who + ": action '" + a.action +
                    "' (chaffin_shoulder) needs bones (upper arm, forearm), not gravity");
      }
      break;
    }
    case StrengthCurve::Cosine:
      // Tsunoda et al. 1993 fit: peak cos(k (phi - phi_peak)), floored.
      e.kind = Entry::Cosine;
      e.c0 = factor * base.p[0];
      e.c1 = base.p[2];
      e.c2 = (std::isnan(peak_deg) ? base.p[1] : peak_deg) * kDeg;
      e.c3 = base.p[3];
      break;
    case StrengthCurve::Anderson:
      // Anderson, Madigan & Nussbaum 2007, isometric: c1 m g h cos(c2 (theta - c3)), floored.
      e.kind = Entry::Cosine;
      e.c0 = factor * base.p[0] * (*p.body_mass) * kAndersonGravity * (*p.height);
      e.c1 = base.p[1];
      e.c2 = (std::isnan(peak_deg) ? base.p[2] : peak_deg) * kDeg;
      e.c3 = base.p[3];
      break;
    case StrengthCurve::Ratio:
      break;  // unreachable: resolved above
  }
  if (e.kind == Entry::Chaffin && (a.dof >= 0 || a.sign != 1.0 || a.offset_deg != 0.0)) {
    throw Error(who + ": action '" + a.action +
                "' (chaffin_shoulder) uses unsigned angles: no dof, sign or offset");
  }
  if (e.kind != Entry::Constant && (e.a == kAutoBone || e.b == kAutoBone)) {
    throw Error(who + ": action '" + a.action + "' is a " + to_string(base.curve) +
                " curve for sex '" + to_string(p.sex) +
                "' but its bones were not chosen: assign it again");
  }
  if (e.kind == Entry::Cosine && e.b < 0) {
    throw Error(who + ": action '" + a.action + "' needs a distal bone");
  }
  return e;
}

void StrengthModel::link_features() {
  for (size_t h = 0; h < entries_.size(); ++h) {
    Entry& e = entries_[h];
    e.reuse_features = false;
    if (h == 0 || e.kind == Entry::Constant) continue;
    const Entry& prev = entries_[h - 1];
    e.reuse_features = prev.kind != Entry::Constant && prev.a == e.a && prev.b == e.b &&
                       prev.dof == e.dof && (prev.needs_gravity_angle || !e.needs_gravity_angle);
  }
}

void StrengthModel::assign(int h, const StrengthAssignment& assignment) {
  check_half_joint(h);
  const std::string who = describe(h);
  StrengthAssignment a = assignment;
  const bool passive = a.action == kPassiveAction;
  if (passive) {
    // No strength of its own: the generic row stands in for display, nothing else.
    if (a.constant) throw Error(who + ": a passive half-joint takes no constant strength");
    a = StrengthAssignment{};
    a.action = "generic";
  }
  if (!a.constant && !table_.has_action(a.action)) {
    throw Error(who + ": unknown action '" + a.action + "' (not in strength table '" +
                table_.origin() + "')");
  }
  if (a.constant && (!std::isfinite(*a.constant) || *a.constant <= 0.0)) {
    throw Error(who + ": constant strength must be finite and > 0 N m, got " + fmt(*a.constant));
  }
  if (a.constant) {
    require_range(*a.constant, kMinConstantStrength, kMaxConstantStrength,
                  who + ": constant strength (N m)");
  }
  if (!std::isfinite(a.scale) || a.scale <= 0.0) {
    throw Error(who + ": scale must be finite and > 0, got " + fmt(a.scale));
  }
  require_range(a.scale, kMinStrengthScale, kMaxStrengthScale, who + ": scale");
  if (a.sign != 1.0 && a.sign != -1.0) {
    throw Error(who + ": sign must be +1 or -1, got " + fmt(a.sign));
  }
  if (!std::isfinite(a.offset_deg)) throw Error(who + ": offset_deg must be finite");
  if (a.dof < -1 || a.dof >= dof_count()) {
    throw Error(who + ": dof index " + std::to_string(a.dof) + " out of range (skeleton has " +
                std::to_string(dof_count()) + " dofs)");
  }
  auto check_bone = [&](int b, const char* what, bool gravity_ok) {
    if (b == kAutoBone || (gravity_ok && b == kGravity)) return;
    if (b < 0 || b >= bone_count()) {
      throw Error(who + ": " + what + " bone index " + std::to_string(b) +
                  " out of range (skeleton has " + std::to_string(bone_count()) + " bones)");
    }
  };
  check_bone(a.proximal, "proximal", true);
  check_bone(a.distal, "distal", false);

  if (!a.constant) {
    // Auto bones follow the curve family of the current sex's row (ratio resolved).
    int row = table_.find(a.action, population_.sex);
    if (row < 0) {
      throw Error(who + ": action '" + a.action + "' has no row for sex '" +
                  to_string(population_.sex) + "'");
    }
    while (table_.rows()[row].curve == StrengthCurve::Ratio) {
      row = table_.find(table_.rows()[row].base, population_.sex);
    }
    const int bone = dof_bone_[h / 2];
    if (table_.rows()[row].curve == StrengthCurve::ChaffinShoulder) {
      if (a.proximal == kAutoBone) a.proximal = bone;
      if (a.distal == kAutoBone) {
        int child = -1, count = 0;
        for (int i = 0; i < bone_count(); ++i) {
          if (parent_[i] == a.proximal) child = i, ++count;
        }
        if (count != 1) {
          throw Error(who + ": action '" + a.action + "' needs the forearm: bone '" +
                      bone_names_[a.proximal] + "' has " + std::to_string(count) +
                      " children, give bones=(upper arm, forearm)");
        }
        a.distal = child;
      }
    } else if (table_.rows()[row].curve != StrengthCurve::Constant) {
      if (a.distal == kAutoBone) a.distal = bone;
      if (a.proximal == kAutoBone) {
        a.proximal = parent_[a.distal];
        if (a.proximal < 0) {
          throw Error(who + ": action '" + a.action + "': bone '" + bone_names_[a.distal] +
                      "' has no parent, give the proximal bone (or gravity)");
        }
      }
    }
  }
  Entry e = compile(h, a, population_);
  assignments_[h] = a;
  entries_[h] = e;
  actions_[h] =
      passive ? std::string(kPassiveAction) : (a.constant ? std::string("constant") : a.action);
  link_features();
}

bool StrengthModel::passive(int h) const {
  check_half_joint(h);
  return actions_[h] == kPassiveAction;
}

void StrengthModel::set_constant(int h, double newton_metres) {
  StrengthAssignment a;
  a.constant = newton_metres;
  assign(h, a);
}

void StrengthModel::reset(int h) { assign(h, StrengthAssignment{}); }

const StrengthAssignment& StrengthModel::assignment(int h) const {
  check_half_joint(h);
  return assignments_[h];
}

const std::string& StrengthModel::action(int h) const {
  check_half_joint(h);
  return actions_[h];
}

bool StrengthModel::assumed(int h) const {
  check_half_joint(h);
  return entries_[h].assumed;
}

const std::string& StrengthModel::source(int h) const {
  check_half_joint(h);
  static const std::string user = "user constant";
  return entries_[h].row < 0 ? user : table_.rows()[entries_[h].row].source;
}

// ---------------------------------------------------------------------------------------
// Evaluation: the per-frame loop (no allocation, no strings)
// ---------------------------------------------------------------------------------------

void StrengthModel::evaluate(const Skeleton& model, const Workspace& ws, const double* fatigue,
                             double* st0, double* st, double* mean) const {
  if (model.half_joint_count() != half_joint_count() || model.bone_count() != bone_count()) {
    throw Error("strength model has " + std::to_string(half_joint_count()) + " half-joints and " +
                std::to_string(bone_count()) + " bones, the skeleton " +
                std::to_string(model.half_joint_count()) + " and " +
                std::to_string(model.bone_count()) + ": call sync()");
  }
  if (static_cast<int>(ws.head.size()) != bone_count() ||
      static_cast<int>(ws.axis.size()) != dof_count()) {
    throw Error("strength: workspace does not match the skeleton (run forward_kinematics)");
  }
  double raw_angle = 0.0, gravity_angle = 0.0;  // carried over when features are reused
  const int n = half_joint_count();
  for (int h = 0; h < n; ++h) {
    const Entry& e = entries_[h];
    double value;  // 50th-percentile strength, N m
    if (e.kind == Entry::Constant) {
      value = e.c0;
    } else {
      if (!e.reuse_features) {
        const Vec3 u = e.a >= 0 ? Vec3(ws.tail[e.a] - ws.head[e.a]) : down_;
        const Vec3 v = ws.tail[e.b] - ws.head[e.b];
        raw_angle = e.dof >= 0 ? signed_angle(u, v, ws.axis[e.dof]) : unsigned_angle(u, v);
        if (e.needs_gravity_angle) gravity_angle = unsigned_angle(down_, u);
      }
      if (e.kind == Entry::Chaffin) {
        // aE = 180 deg - elbow flexion, aS = upper arm from the downward vertical.
        value = e.c0 + e.c1 * (kPi - raw_angle) + e.c2 * gravity_angle;
      } else {
        const double phi = wrap_angle(e.sign * raw_angle + e.offset);
        const double x = e.c1 * std::abs(phi - e.c2);
        // Past the first zero the cosine would rise again: hold the floor there.
        value = e.c0 * (x < 0.5 * kPi ? std::max(detail::cos_quadrant(x), e.c3) : e.c3);
      }
    }
    const double m = value * e.mean_factor;
    const double s = fatigue ? strength_decrement(fatigue[h]) : 1.0;
    if (st0) st0[h] = m * percentile_factor_;
    if (st) st[h] = m * percentile_factor_ * s;
    if (mean) mean[h] = m * s;
  }
}

void evaluate_strengths(const Skeleton& model, const Workspace& ws, const StrengthModel& strength,
                        const Eigen::Ref<const Eigen::VectorXd>& fatigue,
                        Eigen::Ref<Eigen::VectorXd> st0_out, Eigen::Ref<Eigen::VectorXd> st_out) {
  const Eigen::Index n = strength.half_joint_count();
  if (fatigue.size() != 0 && fatigue.size() != n) {
    throw Error("fatigue: expected " + std::to_string(n) + " values, got " +
                std::to_string(fatigue.size()));
  }
  if (st0_out.size() != n || st_out.size() != n) {
    throw Error("strength outputs: expected " + std::to_string(n) + " values");
  }
  strength.evaluate(model, ws, fatigue.size() ? fatigue.data() : nullptr, st0_out.data(),
                    st_out.data(), nullptr);
}

void percent_capable(const Skeleton& model, const Workspace& ws, const StrengthModel& strength,
                     const Eigen::Ref<const Eigen::VectorXd>& torque,
                     const Eigen::Ref<const Eigen::VectorXd>& fatigue,
                     Eigen::Ref<Eigen::VectorXd> percent_out) {
  const Eigen::Index n = strength.half_joint_count();
  if (torque.size() != n) {
    throw Error("torque: expected " + std::to_string(n) + " half-joint values, got " +
                std::to_string(torque.size()));
  }
  if (fatigue.size() != 0 && fatigue.size() != n) {
    throw Error("fatigue: expected " + std::to_string(n) + " values, got " +
                std::to_string(fatigue.size()));
  }
  if (percent_out.size() != n) throw Error("percent capable output: expected " + std::to_string(n));
  // The output doubles as the st_mean buffer: no allocation.
  strength.evaluate(model, ws, fatigue.size() ? fatigue.data() : nullptr, nullptr, nullptr,
                    percent_out.data());
  for (Eigen::Index h = 0; h < n; ++h) {
    percent_out[h] = percent_capable(torque[h], percent_out[h]);
  }
}

}  // namespace halfjoint
