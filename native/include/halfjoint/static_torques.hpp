#pragma once
// Static joint torques (MODEL.md section 2; paper section 4, "Current joint torque").
// Velocities and accelerations are ignored: the muscles balance the segments' weights,
// the external point loads and, for a standing figure, the ground reaction.
#include <Eigen/Core>
#include <array>
#include <string>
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

// Where the split point t of two supports comes from (MODEL.md 2). The one table below
// gives every value its name (the string the bindings and the add-on use) and meaning.
enum class SupportSplit { Resultant, SegmentMass };

struct SupportSplitEntry {
  SupportSplit value;
  const char* name;
  const char* doc;
};
inline constexpr std::array<SupportSplitEntry, 2> kSupportSplits{{
    {SupportSplit::Resultant, "resultant",
     "t from where the resultant of all vertical forces (segment weights, loads and external "
     "forces) meets the floor (MODEL.md 2)"},
    {SupportSplit::SegmentMass, "segment_mass",
     "t from the segments' centre of mass only, loads ignored (the first core's rule)"},
}};
// The table's name of a value, and the value of a name (Error naming "support_split" and
// listing the names otherwise).
const char* support_split_name(SupportSplit split);
SupportSplit parse_support_split(const std::string& name);

struct LoadCase {
  std::vector<PointLoad> loads;
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);
  std::vector<Support> supports;                 // none: every root is held by the world; at most 2
  SupportSplit split = SupportSplit::Resultant;  // two supports only
};

// How the ground reaction is shared between the supports (MODEL.md 2).
struct SupportShares {
  int count = 0;                            // supports (0, 1 or 2)
  std::array<double, 2> share{{1.0, 0.0}};  // of the reaction, per support (1 with one)
  // Two supports: the floor point t comes from, in floor coordinates (FloorFrame: (x, y)
  // when gravity is along -z), and its projection onto the segment
  // from the first support point to the second, before (t_unclamped) and after clamping
  // to [0, 1]. tipping: t_unclamped is outside [0, 1], i.e. the point is beyond a foot and
  // the pose would tip over; the core then clamps (one foot carries everything). With
  // fewer than two supports t and t_unclamped are NaN and tipping is false. Coincident
  // support points, or no vertical force to take a resultant of, split evenly (t = 0.5).
  Eigen::Vector2d floor_point = Eigen::Vector2d::Zero();
  double t = 0.0, t_unclamped = 0.0;
  bool tipping = false;
  bool degenerate = false;  // two supports split evenly for want of a point or a segment
};

// The floor plane (MODEL.md 2): "vertical" is the gravity direction in armature space, so
// a Y-up armature (gravity along -y) splits like the same pose on a Z-up one. up is -g/|g|
// (+z when gravity is zero); u, v an orthonormal basis of the plane normal to up, chosen so
// that gravity along -z gives up = z, u = x, v = y exactly (the z-up results keep their
// bits). floor_coordinates(p) = (p.u, p.v), the point's projection along up.
struct FloorFrame {
  Vec3 up = Vec3::UnitZ(), u = Vec3::UnitX(), v = Vec3::UnitY();
  Eigen::Vector2d coordinates(const Vec3& p) const { return {p.dot(u), p.dot(v)}; }
};
FloorFrame floor_frame(const Vec3& gravity);

// Throws Error naming the load or support (index and bone) when a bone index is out of
// range, a vector is not finite, or there are more than two supports.
void validate(const Skeleton& model, const LoadCase& load_case);

// Share of the ground reaction carried by each support (MODEL.md 2): one support takes
// everything; with two, t is where the floor point (load_case.split: the resultant of all
// vertical forces, or the segments' centre of mass) projects in the floor plane
// (FloorFrame of load_case.gravity) onto the segment from the first support point to the second,
// clamped to [0, 1], and the shares are (1 - t, t). Needs forward_kinematics() and center_of_mass()
// to have run. Does not allocate.
SupportShares split_supports(const Skeleton& model, const Workspace& ws, const LoadCase& load_case);

// The same split for a given floor point in floor coordinates (floor_frame(gravity)) (the inverse
// dynamics adds the inertial forces to the resultant); defined = false splits evenly
// (SupportShares::degenerate).
SupportShares split_supports_at(const LoadCase& load_case, const Eigen::Vector2d& floor_point,
                                bool defined);

// The shares of split_supports as a list (one entry per support).
std::vector<double> support_shares(const Skeleton& model, const Workspace& ws,
                                   const LoadCase& load_case);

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
