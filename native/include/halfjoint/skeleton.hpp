#pragma once
// The constant skeleton model (MODEL.md sections 1 and 8): bones in parent-before-child
// order, each with 0-3 rotational degrees of freedom about its head, segment mass and
// centre of mass. It is built once and evaluated many times into a Workspace
// (workspace.hpp), Pinocchio-style: algorithms are free functions of (model, workspace).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

namespace halfjoint {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// What add_bone needs; validated there.
struct BoneSpec {
  std::string name;
  int parent = -1;           // index of an earlier bone, or -1 for a root held by the world
  Vec3 head = Vec3::Zero();  // rest position, armature space, metres
  Vec3 tail = Vec3::UnitY();
  // Rotation axes in armature space at rest, outermost first: the bone's rotation is
  // Rot(a1, q1) * Rot(a2, q2) * ... about its head, after the parent's motion.
  std::vector<Vec3> axes;
  // (min, max) radians per axis; empty means unlimited.
  std::vector<std::pair<double, double>> limits;
  double mass = 0.0;  // kg
  double com = 0.5;   // centre of mass as a fraction of head -> tail
  // Centre of mass as a rest point, armature space, metres, carried with the bone; when
  // set it replaces `com` (a segment's centre of mass off the bone's line: MODEL.md 1).
  std::optional<Vec3> com_point = std::nullopt;
  // (A bone's rotational inertia, used only by the inverse dynamics, is set after
  // add_bone with Skeleton::set_inertia; by default a slender rod.)
};

// A ball joint's muscle-torque frame (swing_twist.hpp, docs/MODEL.md 1.1), fixed in the
// parent: `neutral` the bone's direction in the anatomical neutral posture and `axes[k]` the
// axis dof k's torque is about in that posture (unit, orthonormal; one of them along
// +-neutral, the twist), all in rest armature space. Only for a bone with three dofs.
struct TorqueFrame {
  Vec3 neutral = -Vec3::UnitZ();
  std::array<Vec3, 3> axes = {Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitZ()};
};

struct Bone {
  std::string name;
  int parent;
  Vec3 head, tail;
  double mass, com;
  std::optional<Vec3> com_point = std::nullopt;  // BoneSpec::com_point
  int first_dof;  // index of this bone's first dof in the skeleton's dof vector
  int dof_count;  // 0..3
  // Rotational inertia about the centre of mass, kg m^2, rest armature axes; used only by
  // the inverse dynamics (inverse_dynamics.hpp). nullopt: a slender rod of the bone's
  // length, m L^2 / 12 across the bone and 0 along it (rest_inertia()).
  std::optional<Mat3> inertia;
  // Euler-tour interval: bone j is in the subtree of bone i iff
  // tin[i] <= tin[j] && tin[j] < tout[i]. Filled by Skeleton::finalize().
  int tin = 0, tout = 0;
  // nullopt: dof d's torque is about its own posed axis, a_d . M (MODEL.md 2). Set: the
  // joint moment's components on the swing-carried frame (Skeleton::set_torque_frame).
  std::optional<TorqueFrame> torque_frame = std::nullopt;
};

struct Dof {
  int bone;      // owning bone
  int index;     // position of this axis in the bone's axis list (0 = outermost)
  Vec3 axis;     // unit, armature space at rest
  double q_min;  // radians; -inf when unlimited
  double q_max;
};

class Skeleton {
 public:
  // Adds a bone and returns its index. Throws Error naming the bone for: empty or
  // duplicate name, parent not earlier, non-finite head/tail, zero-length bone, more
  // than 3 axes, zero or non-finite axis, limits size mismatch or min > max, negative
  // or non-finite mass, non-finite com or com_point.
  int add_bone(const BoneSpec& spec);

  int bone_count() const { return static_cast<int>(bones_.size()); }
  int dof_count() const { return static_cast<int>(dofs_.size()); }
  int half_joint_count() const { return 2 * dof_count(); }
  const Bone& bone(int i) const { return bones_[i]; }
  const Dof& dof(int d) const { return dofs_[d]; }
  const std::vector<Bone>& bones() const { return bones_; }
  const std::vector<Dof>& dofs() const { return dofs_; }
  double total_mass() const { return total_mass_; }

  // Bone index by name; throws Error("unknown bone 'x'") when absent.
  int bone_index(const std::string& name) const;
  // Bone index by name, or -1.
  int find_bone(const std::string& name) const;
  // Throws Error naming `what` when i is not a valid bone index.
  void check_bone_index(int i, const std::string& what) const;

  // True when bone `descendant` is `ancestor` or lies below it.
  bool in_subtree(int ancestor, int descendant) const {
    const Bone& a = bones_[ancestor];
    const int t = bones_[descendant].tin;
    return a.tin <= t && t < a.tout;
  }

  // Changes a bone's mass or centre of mass after construction (the add-on edits them).
  void set_mass(int bone, double mass, double com);
  // Sets (or, with nullopt, clears: `com` applies again) a bone's rest centre-of-mass
  // point (BoneSpec::com_point). Throws Error naming the bone unless it is finite.
  void set_com_point(int bone, const std::optional<Vec3>& point);
  // Sets (or, with nullopt, resets to the slender-rod default) a bone's rotational
  // inertia about its centre of mass (Bone::inertia). Throws Error naming the bone
  // unless it is finite, symmetric and physical (principal moments >= 0 obeying the
  // triangle inequality).
  void set_inertia(int bone, const std::optional<Mat3>& inertia);
  // Sets (or, with nullopt, removes) a bone's muscle-torque frame (TorqueFrame). Throws
  // Error naming the bone unless it has three dofs, `neutral` is finite and non-zero
  // (it is normalized) and `axes` are finite, orthonormal to 1e-6 with one of them along
  // +-neutral to 1e-6 (they are re-orthonormalized).
  void set_torque_frame(int bone, const std::optional<TorqueFrame>& frame);

 private:
  void finalize();  // recompute Euler-tour intervals after each add

  std::vector<Bone> bones_;
  std::vector<Dof> dofs_;
  std::unordered_map<std::string, int> by_name_;
  double total_mass_ = 0.0;
};

// The rotational inertia of a bone about its centre of mass in rest armature axes: the
// bone's own, or a slender rod of its length and mass (m L^2 / 12 across, 0 along).
Mat3 rest_inertia(const Bone& bone);

// Half-joint h = 2*d is `d+` (drives q_d upwards), h = 2*d + 1 is `d-` (MODEL.md 1).
inline int half_joint_of(int dof, bool positive) { return 2 * dof + (positive ? 0 : 1); }

}  // namespace halfjoint
