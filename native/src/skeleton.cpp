#include "halfjoint/skeleton.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "halfjoint/errors.hpp"
#include "halfjoint/limits.hpp"

namespace halfjoint {
namespace {

void require_finite_vec(const Vec3& v, const std::string& what) {
  if (!v.allFinite()) throw Error(what + " must be finite");
}

// A physical rotational inertia: finite, symmetric, principal moments >= 0 that obey the
// triangle inequality I1 + I2 >= I3 (a real mass distribution), up to round-off.
void check_inertia(const Mat3& inertia, const std::string& who) {
  if (!inertia.allFinite()) throw Error(who + ": inertia must be finite");
  const double scale = inertia.cwiseAbs().maxCoeff();
  const double tol = 1e-9 * scale;
  if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > tol) {
    throw Error(who + ": inertia must be symmetric");
  }
  const Eigen::Vector3d moments = Eigen::SelfAdjointEigenSolver<Mat3>(inertia).eigenvalues();
  if (moments[0] < -tol || moments[0] + moments[1] < moments[2] - tol) {
    throw Error(who + ": inertia is not physical (principal moments " + std::to_string(moments[0]) +
                ", " + std::to_string(moments[1]) + ", " + std::to_string(moments[2]) +
                " kg m^2 must be >= 0 with I1 + I2 >= I3)");
  }
}

// A rest centre-of-mass point: finite and, like head and tail, bounded (limits.hpp).
void check_com_point(const Vec3& point, const std::string& who) {
  require_finite_vec(point, who + ": com_point");
  require_components(point, kMaxCoordinate, who + ": com_point");
}

}  // namespace

int Skeleton::add_bone(const BoneSpec& spec) {
  const std::string who = "bone '" + spec.name + "'";
  if (spec.name.empty()) throw Error("bone name must not be empty");
  if (by_name_.count(spec.name)) throw Error(who + ": duplicate bone name");
  const int index = bone_count();
  require_size(static_cast<std::size_t>(index) + 1, kMaxBones, who + ": bone count");
  if (spec.parent < -1 || spec.parent >= index) {
    throw Error(who + ": parent index " + std::to_string(spec.parent) +
                " must be -1 or an earlier bone (0.." + std::to_string(index - 1) + ")");
  }
  require_finite_vec(spec.head, who + ": head");
  require_finite_vec(spec.tail, who + ": tail");
  // Bounded so that lever arms times weights cannot overflow (limits.hpp).
  require_components(spec.head, kMaxCoordinate, who + ": head");
  require_components(spec.tail, kMaxCoordinate, who + ": tail");
  if ((spec.tail - spec.head).norm() < 1e-9) throw Error(who + ": zero-length bone");
  if (spec.axes.size() > 3) {
    throw Error(who + ": at most 3 rotation axes, got " + std::to_string(spec.axes.size()));
  }
  if (!spec.limits.empty() && spec.limits.size() != spec.axes.size()) {
    throw Error(who + ": " + std::to_string(spec.limits.size()) + " limits for " +
                std::to_string(spec.axes.size()) + " axes");
  }
  if (!std::isfinite(spec.mass) || spec.mass < 0.0) {
    throw Error(who + ": mass must be finite and >= 0, got " + std::to_string(spec.mass));
  }
  require_range(spec.mass, 0.0, kMaxBoneMass, who + ": mass (kg)");
  require_finite(spec.com, who + ": com");
  require_range(spec.com, -kMaxComFraction, kMaxComFraction, who + ": com");
  if (spec.com_point) check_com_point(*spec.com_point, who);

  Bone bone{spec.name,      spec.parent, spec.head,
            spec.tail,      spec.mass,   spec.com,
            spec.com_point, dof_count(), static_cast<int>(spec.axes.size()),
            std::nullopt,   0,           0,
            std::nullopt};
  std::vector<Dof> new_dofs;
  for (size_t j = 0; j < spec.axes.size(); ++j) {
    const Vec3& a = spec.axes[j];
    const std::string axis_who = who + ": axis " + std::to_string(j);
    require_finite_vec(a, axis_who);
    // stableNorm: a huge finite axis (1e300, 0, 0) must not overflow |a| into inf and
    // normalize to a zero axis.
    if (a.stableNorm() < 1e-12) throw Error(axis_who + " must not be zero");
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    if (!spec.limits.empty()) {
      lo = spec.limits[j].first;
      hi = spec.limits[j].second;
      if (std::isnan(lo) || std::isnan(hi) || lo > hi) {
        throw Error(axis_who + ": limits (" + std::to_string(lo) + ", " + std::to_string(hi) +
                    ") must satisfy min <= max");
      }
    }
    new_dofs.push_back(Dof{index, static_cast<int>(j), a.stableNormalized(), lo, hi});
  }
  bones_.push_back(bone);
  dofs_.insert(dofs_.end(), new_dofs.begin(), new_dofs.end());
  by_name_[spec.name] = index;
  total_mass_ += spec.mass;
  finalize();
  return index;
}

void Skeleton::set_mass(int bone, double mass, double com) {
  check_bone_index(bone, "bone");
  const std::string who = "bone '" + bones_[bone].name + "'";
  if (!std::isfinite(mass) || mass < 0.0) {
    throw Error(who + ": mass must be finite and >= 0, got " + std::to_string(mass));
  }
  require_range(mass, 0.0, kMaxBoneMass, who + ": mass (kg)");
  require_finite(com, who + ": com");
  require_range(com, -kMaxComFraction, kMaxComFraction, who + ": com");
  total_mass_ += mass - bones_[bone].mass;
  bones_[bone].mass = mass;
  bones_[bone].com = com;
}

void Skeleton::set_com_point(int bone, const std::optional<Vec3>& point) {
  check_bone_index(bone, "bone");
  if (point) check_com_point(*point, "bone '" + bones_[bone].name + "'");
  bones_[bone].com_point = point;
}

void Skeleton::set_inertia(int bone, const std::optional<Mat3>& inertia) {
  check_bone_index(bone, "bone");
  if (inertia) check_inertia(*inertia, "bone '" + bones_[bone].name + "'");
  bones_[bone].inertia = inertia;
}

void Skeleton::set_torque_frame(int bone, const std::optional<TorqueFrame>& frame) {
  check_bone_index(bone, "bone");
  const std::string who = "bone '" + bones_[bone].name + "': torque frame";
  if (!frame) {
    bones_[bone].torque_frame.reset();
    return;
  }
  if (bones_[bone].dof_count != 3) {
    throw Error(who + " needs a bone with 3 dofs, it has " +
                std::to_string(bones_[bone].dof_count));
  }
  require_finite_vec(frame->neutral, who + ": neutral direction");
  if (frame->neutral.stableNorm() < 1e-12) throw Error(who + ": neutral direction is zero");
  TorqueFrame out;
  out.neutral = frame->neutral.stableNormalized();
  int twist = -1;
  for (int k = 0; k < 3; ++k) {
    const Vec3& e = frame->axes[k];
    require_finite_vec(e, who + ": axis " + std::to_string(k));
    for (int j = 0; j <= k; ++j) {
      const double want = j == k ? 1.0 : 0.0;
      if (std::abs(e.dot(frame->axes[j]) - want) > 1e-6) {
        throw Error(who + ": axes " + std::to_string(j) + " and " + std::to_string(k) +
                    " are not orthonormal");
      }
    }
    if (e.cross(out.neutral).norm() < 1e-6) twist = k;
  }
  if (twist < 0) throw Error(who + ": no axis lies along the neutral direction (the twist)");
  // Exactly orthonormal, the twist axis exactly +-neutral: Gram-Schmidt from the twist.
  out.axes[twist] = frame->axes[twist].dot(out.neutral) > 0.0 ? out.neutral : Vec3(-out.neutral);
  const int first = twist == 0 ? 1 : 0, second = 3 - twist - first;
  const Vec3 a = frame->axes[first] - frame->axes[first].dot(out.axes[twist]) * out.axes[twist];
  out.axes[first] = a.normalized();
  const Vec3 b = out.axes[twist].cross(out.axes[first]);
  out.axes[second] = b.dot(frame->axes[second]) > 0.0 ? b : Vec3(-b);
  bones_[bone].torque_frame = out;
}

Mat3 rest_inertia(const Bone& bone) {
  if (bone.inertia) return *bone.inertia;
  const Vec3 along = bone.tail - bone.head;
  const Vec3 u = along.normalized();
  return bone.mass * along.squaredNorm() / 12.0 * (Mat3::Identity() - u * u.transpose());
}

int Skeleton::find_bone(const std::string& name) const {
  auto it = by_name_.find(name);
  return it == by_name_.end() ? -1 : it->second;
}

int Skeleton::bone_index(const std::string& name) const {
  const int i = find_bone(name);
  if (i < 0) throw Error("unknown bone '" + name + "'");
  return i;
}

void Skeleton::check_bone_index(int i, const std::string& what) const {
  if (i < 0 || i >= bone_count()) {
    throw Error(what + ": bone index " + std::to_string(i) + " out of range (skeleton has " +
                std::to_string(bone_count()) + " bones)");
  }
}

void Skeleton::finalize() {
  // Iterative DFS over children lists; parents precede children, so roots are found in
  // order and every bone gets a contiguous interval.
  const int n = bone_count();
  std::vector<std::vector<int>> children(n);
  for (int i = 0; i < n; ++i) {
    if (bones_[i].parent >= 0) children[bones_[i].parent].push_back(i);
  }
  int clock = 0;
  std::vector<std::pair<int, size_t>> stack;
  for (int root = 0; root < n; ++root) {
    if (bones_[root].parent >= 0) continue;
    stack.push_back({root, 0});
    bones_[root].tin = clock++;
    while (!stack.empty()) {
      auto& [b, next] = stack.back();
      if (next < children[b].size()) {
        const int c = children[b][next++];
        bones_[c].tin = clock++;
        stack.push_back({c, 0});
      } else {
        bones_[b].tout = clock;
        stack.pop_back();
      }
    }
  }
}

}  // namespace halfjoint
