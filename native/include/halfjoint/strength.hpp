#pragma once
// Posture-dependent strength of every half-joint (MODEL.md section 3; docs/STRENGTH.md).
//
// Design: strength inputs are angles measured on the current world pose (the Workspace),
// not raw rig angles, so any rig convention (bone rolls, Euler orders, axis signs) works.
// Each half-joint is assigned an action of the strength table and the bones that feed it:
//  - the angle between two bones' directions (head -> tail; 0 = straight joint: the
//    elbow or knee flexion angle), optionally signed about a dof's current world axis;
//  - the angle of a bone to the gravity direction (Chaffin's aS: 0 = hanging);
// times a sign and plus an offset so that the table's zero (e.g. neutral hip, neutral
// ankle) lines up. A strength may depend on more than its own joint: Chaffin's shoulder
// flexion reads the elbow's included angle too. Unassigned half-joints use `generic`.
//
// Everything string-shaped (table lookup, ratio chains, bone resolution, validation) is
// done when an assignment or the population changes; evaluation is a loop over
// precomputed entries without allocation.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "halfjoint/skeleton.hpp"
#include "halfjoint/strength_decrement.hpp"
#include "halfjoint/strength_table.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint {

// Coefficient of variation of strength (La Delfa & Potvin, Arm Force Field; MODEL.md 3, 6).
constexpr double kStrengthCv = 0.277;
// Lowest percentile scale (MODEL.md 3): keeps extreme percentiles strictly positive.
constexpr double kMinPercentileScale = 0.2;
// Gravity used by Anderson et al.'s mass-height normalization (T = c1 m g h ...), as in
// their paper and RBDL's Millard2016TorqueMuscle. Independent of the scene's gravity.
constexpr double kAndersonGravity = 9.81;

// Standard normal CDF, Phi(x) = erfc(-x / sqrt 2) / 2.
double normal_cdf(double x);
// Inverse of Phi for p in (0, 1): Acklam's rational approximation refined by one Halley
// step on erfc, accurate to ~1e-15. Throws Error outside (0, 1).
double normal_quantile(double p);
// MODEL.md 3: max(0.2, 1 + z * 0.277), z = normal_quantile(percentile / 100). Percentile in
// (0, 100), else Error naming "percentile". 5 -> 0.5444, 50 -> 1, 95 -> 1.4556.
double percentile_scale(double percentile);
// MODEL.md 3 (3DSSPP): 100 * Phi((st_mean - torque) / (0.277 * st_mean)), st_mean > 0.
double percent_capable(double torque, double st_mean);

// Reference subjects of the table (Anderson et al. 2007 peaks in shared/data/strength.md).
double default_body_mass(Sex sex);  // 75 kg male, 62 kg female
double default_height(Sex sex);     // 1.75 m male, 1.65 m female

struct Population {
  Sex sex = Sex::Male;
  double percentile = 50.0;  // in (0, 100)
  double scale = 1.0;        // user multiplier, > 0, applied after the percentile scale
  // For the Anderson rows; nullopt: the sex's reference subject.
  std::optional<double> body_mass;  // kg, > 0
  std::optional<double> height;     // m, > 0
};

// Bone references of an assignment.
constexpr int kAutoBone = -2;  // choose from the skeleton (see StrengthAssignment)
constexpr int kGravity = -1;   // proximal only: the gravity direction instead of a bone

// Action of a half-joint that no muscle group drives (knee ab/adduction, a twist bone,
// the body's global orientation): it carries torque, but has no strength of its own, no
// fatigue, no fatigue guard and no comfort weight (the Simulation skips it). Its reported
// strength is the generic row's, for display only.
inline constexpr const char* kPassiveAction = "passive";

struct StrengthAssignment {
  std::string action = "generic";  // a table action, or kPassiveAction
  // Feature bones. Angle curves (cosine, anderson, constant): the angle goes from the
  // proximal bone's direction (or gravity) to the distal bone's; auto = (parent of the
  // half-joint's bone, the bone itself), e.g. (upper arm, forearm) for an elbow dof on the
  // forearm. chaffin_shoulder: proximal = the upper arm, distal = the forearm; auto = (the
  // half-joint's bone, its only child).
  int proximal = kAutoBone;
  int distal = kAutoBone;
  // -1: the unsigned angle between the two directions, in [0, 180] deg. Otherwise the
  // signed angle about this dof's current world axis (right hand), in (-180, 180].
  int dof = -1;
  double sign = 1.0;        // +1 or -1, multiplies the measured angle
  double offset_deg = 0.0;  // added after the sign; the result is wrapped to (-180, 180]
  double scale = 1.0;       // per-half-joint multiplier, > 0
  // Set: replaces the table value by this constant (N m, 50th percentile of the chosen sex);
  // population scaling and `scale` still apply. Must be > 0.
  std::optional<double> constant;
};

class StrengthModel {
 public:
  // Every half-joint starts as `generic`; population: 50th-percentile male.
  explicit StrengthModel(const Skeleton& model);
  StrengthModel(const Skeleton& model, StrengthTable table);

  const StrengthTable& table() const { return table_; }
  int half_joint_count() const { return static_cast<int>(entries_.size()); }
  int bone_count() const { return static_cast<int>(bone_names_.size()); }
  int dof_count() const { return static_cast<int>(dof_bone_.size()); }

  // Follows bones added to the skeleton since construction: assignments are kept, new
  // half-joints are generic. Throws when the skeleton has fewer bones or dofs than before.
  void sync(const Skeleton& model);

  // Validates (Error naming the field: percentile outside (0, 100), scale, body mass or
  // height not finite and > 0) and recompiles every half-joint; on error nothing changes
  // (also when an assigned action has no row for the new sex).
  void set_population(const Population& population);
  // With body mass and height filled in.
  const Population& population() const { return population_; }
  // percentile_scale(population().percentile); the user scale is applied separately.
  double percentile_factor() const { return percentile_factor_; }

  // Direction of gravity for angle-to-vertical features (Chaffin's aS). Default -Z
  // (MODEL.md, Blender world). Only the direction counts; must be finite and non-zero.
  void set_gravity(const Vec3& gravity);
  const Vec3& gravity_direction() const { return down_; }

  // Assigns half-joint h. Throws Error naming the half-joint (and bone or action) for: h out
  // of range, unknown action or no row for the current sex, a bone or dof out of range, an
  // auto bone that cannot be chosen (root bone, no or several children), sign not +-1,
  // non-finite offset, scale not > 0, constant not > 0, and, for chaffin_shoulder,
  // gravity as the proximal bone or a dof/sign/offset (Chaffin's angles are unsigned).
  void assign(int half_joint, const StrengthAssignment& assignment);
  // Shorthand: a constant strength (N m, > 0) for this half-joint, no posture dependence.
  void set_constant(int half_joint, double newton_metres);
  // Back to `generic`.
  void reset(int half_joint);

  // The assignment with auto bones resolved.
  const StrengthAssignment& assignment(int half_joint) const;
  // Table action used (the assignment's action; "constant" for a constant override).
  const std::string& action(int half_joint) const;
  // True for a half-joint assigned kPassiveAction.
  bool passive(int half_joint) const;
  // True when the value has no source: an assumed row (or ratio of one) or generic. A
  // user's constant is not "assumed" by the project: it is the user's own data.
  bool assumed(int half_joint) const;
  // The table's source text for the half-joint's row ("user constant" for an override).
  const std::string& source(int half_joint) const;
  // "half-joint 3 (bone 'forearm', axis 0, -)", for messages.
  std::string describe(int half_joint) const;
  // Bone index by name, -1 when absent.
  int find_bone(const std::string& name) const;
  const std::string& bone_name(int bone) const { return bone_names_.at(bone); }
  // Dof index of axis `axis` of `bone`, -1 when the bone has no such axis.
  int find_dof(int bone, int axis) const;

  // Core loop (MODEL.md 3). Per half-joint h:
  //   mean[h] = st0 at the 50th percentile, fatigue decrement applied = the population
  //             mean that percent capable compares with,
  //   st0[h]  = table value at the current posture x percentile scale x multipliers,
  //   st[h]   = st0[h] * S(fatigue[h]).
  // fatigue may be null (no fatigue); any output may be null. Arrays hold
  // half_joint_count() values. Checks that the skeleton and workspace match.
  void evaluate(const Skeleton& model, const Workspace& ws, const double* fatigue, double* st0,
                double* st, double* mean) const;

 private:
  struct Entry {
    enum Kind : unsigned char { Constant, Chaffin, Cosine };
    Kind kind = Constant;
    bool reuse_features = false;  // same bones as the previous entry: reuse its angles
    bool needs_gravity_angle = false;
    int a = kGravity, b = 0, dof = -1;  // resolved bones (a may be kGravity) and dof
    double sign = 1.0, offset = 0.0;    // offset in radians
    // Constant: c0. Chaffin: c0 + c1 aE + c2 aS (radians). Cosine: c0 max(cos(c1 (phi - c2)),
    // c3), the cosine held at the floor beyond its first zero.
    double c0 = 0.0, c1 = 0.0, c2 = 0.0, c3 = 0.0;
    double mean_factor = 1.0;  // user scale x half-joint scale
    bool assumed = true;
    int row = -1;  // table row (the assignment's own, before ratio resolution); -1 override
  };

  Entry compile(int half_joint, const StrengthAssignment& a, const Population& p) const;
  void link_features();
  void check_half_joint(int h) const;
  void snapshot(const Skeleton& model);
  static Population resolve(const Population& p);

  StrengthTable table_;
  Population population_;
  double percentile_factor_ = 1.0;
  Vec3 down_ = Vec3(0.0, 0.0, -1.0);
  std::vector<StrengthAssignment> assignments_;
  std::vector<Entry> entries_;
  std::vector<std::string> actions_;
  // Topology snapshot of the skeleton, for bone resolution and messages without keeping a
  // reference to it.
  std::vector<std::string> bone_names_;
  std::vector<int> parent_;
  std::vector<int> dof_bone_, dof_axis_;
};

// MODEL.md 3, vectorized over all half-joints (size half_joint_count each; fatigue may have
// size 0 for no fatigue): st0 with population scaling, st = st0 * S(f).
void evaluate_strengths(const Skeleton& model, const Workspace& ws, const StrengthModel& strength,
                        const Eigen::Ref<const Eigen::VectorXd>& fatigue,
                        Eigen::Ref<Eigen::VectorXd> st0_out, Eigen::Ref<Eigen::VectorXd> st_out);

// MODEL.md 3: percent of the chosen sex's population capable of the half-joint torques
// (size half_joint_count, >= 0) at this posture and fatigue (size 0: none), with st_mean
// the 50th-percentile strength (multipliers kept, percentile scale left out) times S(f).
void percent_capable(const Skeleton& model, const Workspace& ws, const StrengthModel& strength,
                     const Eigen::Ref<const Eigen::VectorXd>& torque,
                     const Eigen::Ref<const Eigen::VectorXd>& fatigue,
                     Eigen::Ref<Eigen::VectorXd> percent_out);

}  // namespace halfjoint
