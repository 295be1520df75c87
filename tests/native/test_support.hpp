#pragma once
// Shared helpers for the native tests and benchmarks:
//   - random_skeleton(): random chains and branched trees (random axes, lengths, masses,
//     centre-of-mass fractions, 0-3 dofs per bone) and random_pose();
//   - make_humanoid(): a 50-bone, 90-dof Rigify-like humanoid with de Leva masses;
//   - central finite differences of points, centres of mass and orientations.
// Header-only (inline) so that tests and benchmarks can include it without linking.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/simulation.hpp"
#include "halfjoint/skeleton.hpp"
#include "halfjoint/workspace.hpp"

namespace halfjoint::test {

// The message of the Error that `call` throws, or "no error" (for exact-message checks).
inline std::string error_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

using Rng = std::mt19937_64;

inline double uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline int uniform_int(Rng& rng, int lo, int hi) {  // inclusive
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

inline Vec3 random_unit_vector(Rng& rng) {
  // Normalized Gaussian: uniform on the sphere.
  std::normal_distribution<double> n(0.0, 1.0);
  Vec3 v;
  do {
    v = Vec3(n(rng), n(rng), n(rng));
  } while (v.norm() < 1e-3);
  return v.normalized();
}

// ---------------------------------------------------------------------------------------
// Random skeletons

struct RandomSkeletonOptions {
  int bones = 8;
  // 0: a chain (bone i hangs from bone i-1). Otherwise the probability that a bone
  // hangs from a random earlier bone instead of the previous one (branching).
  double branch_probability = 0.4;
  int min_dofs = 0, max_dofs = 3;  // per bone; the root gets at least one
  double min_length = 0.1, max_length = 0.5;
  double max_mass = 5.0;  // masses uniform in [0, max_mass]; some bones massless
  // Heads sit at the parent's tail, or (with this probability) offset from it, so that
  // dof origins are not always on the previous bone's line.
  double head_offset_probability = 0.3;
};

// A random skeleton; bones are named "b0", "b1", ... Every bone's com fraction is in
// [-0.2, 1.2] so that centres of mass off the segment are covered too.
inline Skeleton random_skeleton(Rng& rng, const RandomSkeletonOptions& opt = {}) {
  Skeleton sk;
  for (int i = 0; i < opt.bones; ++i) {
    BoneSpec spec;
    spec.name = "b" + std::to_string(i);
    if (i == 0) {
      spec.parent = -1;
      spec.head = Vec3(uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5), uniform(rng, 0, 1));
    } else {
      const bool branch = opt.branch_probability > 0 && uniform(rng, 0, 1) < opt.branch_probability;
      spec.parent = branch ? uniform_int(rng, 0, i - 1) : i - 1;
      spec.head = sk.bone(spec.parent).tail;
      if (uniform(rng, 0, 1) < opt.head_offset_probability) {
        spec.head += 0.1 * random_unit_vector(rng);
      }
    }
    spec.tail = spec.head + uniform(rng, opt.min_length, opt.max_length) * random_unit_vector(rng);
    const int dofs = uniform_int(rng, i == 0 ? std::max(1, opt.min_dofs) : opt.min_dofs,
                                 std::max(opt.max_dofs, i == 0 ? 1 : 0));
    for (int j = 0; j < dofs; ++j) spec.axes.push_back(random_unit_vector(rng));
    spec.mass = uniform(rng, 0, 1) < 0.15 ? 0.0 : uniform(rng, 0, opt.max_mass);
    spec.com = uniform(rng, -0.2, 1.2);
    sk.add_bone(spec);
  }
  return sk;
}

inline RandomSkeletonOptions chain_options(int bones) {
  RandomSkeletonOptions opt;
  opt.bones = bones;
  opt.branch_probability = 0.0;
  return opt;
}

// Angles uniform in [-amplitude, amplitude] radians.
inline Eigen::VectorXd random_pose(Rng& rng, const Skeleton& sk, double amplitude = 1.5) {
  Eigen::VectorXd q(sk.dof_count());
  for (int d = 0; d < sk.dof_count(); ++d) q[d] = uniform(rng, -amplitude, amplitude);
  return q;
}

// A random point rigidly attached to `bone` at the current pose, near the bone.
inline Vec3 random_point_on(Rng& rng, const Workspace& ws, int bone) {
  return ws.head[bone] + uniform(rng, -0.2, 1.2) * (ws.tail[bone] - ws.head[bone]) +
         0.05 * random_unit_vector(rng);
}

// ---------------------------------------------------------------------------------------
// The humanoid

// Bone indices and contact points of make_humanoid(). Points are given at the rest pose
// (q = 0) in armature space and are fixed to the named bone; carry them to the current
// pose with transform_point(ws, bone, point).
struct Humanoid {
  Skeleton skeleton;
  int pelvis = -1;               // "spine", the root, held by the world unless feet are supports
  int head = -1;                 // "head"
  int hand_l = -1, hand_r = -1;  // "hand.L", "hand.R" (palm; fingers hang from them)
  int foot_l = -1, foot_r = -1;  // "foot.L", "foot.R"
  Vec3 grip_l, grip_r;           // palm centre, where a held load acts (on hand_l / hand_r)
  Vec3 sole_l, sole_r;           // under the foot's centre at floor height z = 0 (foot_l / foot_r)
};

// A 50-bone, 90-dof humanoid with Rigify-like names and proportions, in a T-pose at rest:
// Z up, the character faces -Y, its left side (".L") is +X, feet on the floor z = 0.
// Bones (parents before children):
//   spine (root, pelvis) > spine.001 > spine.002 > spine.003 (upper chest) > neck > head,
//   per side: shoulder (on spine.003) > upper_arm > forearm > hand > thumb.01-03 and
//   f_index / f_middle / f_ring / f_pinky .01-.03 (15 finger bones),
//   per side: thigh (on spine) > shin > foot.
// Dofs: spine bones, neck, head, upper_arm and thigh 3 (X, Y, Z axes of the armature),
// shoulder 2, forearm 2 (flexion, pronation), hand 2, thumb.01 3, finger .01 bones 2,
// other phalanges 1, shin 1, foot 2; every dof has plausible limits.
// Masses: de Leva 1996 male percentages (shared/data/anthropometry.md) of `body_mass`,
// summing to body_mass exactly: trunk split lower (spine) / mid (spine.001 + spine.002) /
// upper (spine.003); the head segment (vertex to C7) on the head bone; shoulders and neck
// massless; each hand's 0.61 % split 70 % palm, 30 % over its 15 finger bones.
// Lengths scale with `height` (1.75 m gives upper arm 0.28 m, thigh 0.42 m, shin 0.43 m).
inline Humanoid make_humanoid(double height = 1.75, double body_mass = 75.0) {
  const double s = height / 1.75;
  const double kPi = 3.14159265358979323846;
  const double deg = kPi / 180.0;
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  Humanoid h;
  Skeleton& sk = h.skeleton;

  auto add = [&](const std::string& name, int parent, Vec3 head, Vec3 tail, std::vector<Vec3> axes,
                 double range_deg, double mass_percent, double com) {
    BoneSpec spec;
    spec.name = name;
    spec.parent = parent;
    spec.head = s * head;
    spec.tail = s * tail;
    spec.axes = std::move(axes);
    for (size_t j = 0; j < spec.axes.size(); ++j) {
      spec.limits.emplace_back(-range_deg * deg, range_deg * deg);
    }
    spec.mass = body_mass * mass_percent / 100.0;
    spec.com = com;
    return sk.add_bone(spec);
  };

  // Trunk (de Leva: lower 11.17, mid 16.33, upper 15.96 %; CoM fractions converted from
  // "from the top" to bottom -> top bones), neck, head 6.94 %.
  h.pelvis = add("spine", -1, {0, 0, 0.93}, {0, 0, 1.05}, {X, Y, Z}, 45, 11.17, 1 - 0.6115);
  const int spine1 =
      add("spine.001", h.pelvis, {0, 0, 1.05}, {0, 0, 1.17}, {X, Y, Z}, 30, 16.33 / 2, 0.5);
  const int spine2 =
      add("spine.002", spine1, {0, 0, 1.17}, {0, 0, 1.32}, {X, Y, Z}, 30, 16.33 / 2, 0.5);
  const int spine3 =
      add("spine.003", spine2, {0, 0, 1.32}, {0, 0, 1.45}, {X, Y, Z}, 30, 15.96, 1 - 0.2999);
  const int neck = add("neck", spine3, {0, 0, 1.45}, {0, 0, 1.55}, {X, Y, Z}, 45, 0.0, 0.5);
  h.head = add("head", neck, {0, 0, 1.55}, {0, 0, 1.75}, {X, Y, Z}, 45, 6.94, 0.5);

  const double hand_percent = 0.61;
  const double finger_percent = 0.3 * hand_percent / 15.0;
  for (const double side : {1.0, -1.0}) {
    const std::string sfx = side > 0 ? ".L" : ".R";
    const Vec3 m(side, 1, 1);  // mirror x for the right side
    const int shoulder = add("shoulder" + sfx, spine3, m.cwiseProduct(Vec3(0.02, -0.02, 1.42)),
                             m.cwiseProduct(Vec3(0.17, 0.0, 1.42)), {Y, Z}, 20, 0.0, 0.5);
    const int upper = add("upper_arm" + sfx, shoulder, m.cwiseProduct(Vec3(0.18, 0, 1.42)),
                          m.cwiseProduct(Vec3(0.46, 0, 1.42)), {Y, Z, X}, 120, 2.71, 0.5772);
    const int fore = add("forearm" + sfx, upper, m.cwiseProduct(Vec3(0.46, 0, 1.42)),
                         m.cwiseProduct(Vec3(0.73, 0, 1.42)), {Z, X}, 140, 1.62, 0.4574);
    const int hand = add("hand" + sfx, fore, m.cwiseProduct(Vec3(0.73, 0, 1.42)),
                         m.cwiseProduct(Vec3(0.82, 0, 1.42)), {Y, Z}, 70, 0.7 * hand_percent, 0.79);
    // Thumb: forward (-Y) and outward from the wrist.
    int parent = hand;
    Vec3 p(0.75, -0.03, 1.41);
    for (int k = 1; k <= 3; ++k) {
      const Vec3 q = p + Vec3(0.025, -0.02, 0.0);
      std::vector<Vec3> axes = k == 1 ? std::vector<Vec3>{X, Y, Z} : std::vector<Vec3>{Z};
      parent = add("thumb.0" + std::to_string(k) + sfx, parent, m.cwiseProduct(p),
                   m.cwiseProduct(q), axes, 60, finger_percent, 0.5);
      p = q;
    }
    // Fingers from the knuckles, index forward (-Y) to pinky back (+Y).
    const char* names[] = {"f_index", "f_middle", "f_ring", "f_pinky"};
    const double y0[] = {-0.027, -0.009, 0.009, 0.027};
    const double len[] = {0.045, 0.05, 0.047, 0.037};
    for (int f = 0; f < 4; ++f) {
      parent = hand;
      p = Vec3(0.82, y0[f], 1.42);
      for (int k = 1; k <= 3; ++k) {
        const Vec3 q = p + Vec3(len[f] * (1.0 - 0.2 * (k - 1)), 0, 0);
        std::vector<Vec3> axes = k == 1 ? std::vector<Vec3>{Y, Z} : std::vector<Vec3>{Y};
        parent = add(std::string(names[f]) + ".0" + std::to_string(k) + sfx, parent,
                     m.cwiseProduct(p), m.cwiseProduct(q), axes, 90, finger_percent, 0.5);
        p = q;
      }
    }
    (side > 0 ? h.hand_l : h.hand_r) = hand;
    (side > 0 ? h.grip_l : h.grip_r) = s * m.cwiseProduct(Vec3(0.78, 0, 1.40));
  }
  for (const double side : {1.0, -1.0}) {
    const std::string sfx = side > 0 ? ".L" : ".R";
    const Vec3 m(side, 1, 1);
    const int thigh = add("thigh" + sfx, h.pelvis, m.cwiseProduct(Vec3(0.09, 0, 0.92)),
                          m.cwiseProduct(Vec3(0.09, 0, 0.50)), {X, Y, Z}, 90, 14.16, 0.4095);
    const int shin = add("shin" + sfx, thigh, m.cwiseProduct(Vec3(0.09, 0, 0.50)),
                         m.cwiseProduct(Vec3(0.09, 0, 0.07)), {X}, 140, 4.33, 0.4459);
    // Ankle to toe tip; de Leva's 44 % from the heel lands about 26 % along this bone.
    const int foot = add("foot" + sfx, shin, m.cwiseProduct(Vec3(0.09, 0, 0.07)),
                         m.cwiseProduct(Vec3(0.09, -0.19, 0.0)), {X, Y}, 45, 1.37, 0.26);
    (side > 0 ? h.foot_l : h.foot_r) = foot;
    (side > 0 ? h.sole_l : h.sole_r) = s * m.cwiseProduct(Vec3(0.09, -0.05, 0.0));
  }
  return h;
}

// ---------------------------------------------------------------------------------------
// Finite differences

// Central differences of a point-valued function of the pose: column d is
// (f(q + h e_d) - f(q - h e_d)) / 2h. Truncation error O(h^2), round-off O(eps / h):
// h = 1e-5 keeps both near 1e-10 for unit-sized skeletons.
inline Eigen::MatrixXd numeric_jacobian(const std::function<Vec3(const Eigen::VectorXd&)>& f,
                                        const Eigen::VectorXd& q, double h = 1e-5) {
  Eigen::MatrixXd J(3, q.size());
  for (Eigen::Index d = 0; d < q.size(); ++d) {
    Eigen::VectorXd qp = q, qm = q;
    qp[d] += h;
    qm[d] -= h;
    J.col(d) = (f(qp) - f(qm)) / (2 * h);
  }
  return J;
}

// Central differences of a rotation-valued function: column d is the angular velocity
// log(R(q + h e_d) R(q - h e_d)^T) / 2h, in armature space. The log is odd in h, so the
// error is O(h^2) like the point version.
inline Eigen::MatrixXd numeric_angular_jacobian(
    const std::function<Mat3(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& q,
    double h = 1e-5) {
  Eigen::MatrixXd J(3, q.size());
  for (Eigen::Index d = 0; d < q.size(); ++d) {
    Eigen::VectorXd qp = q, qm = q;
    qp[d] += h;
    qm[d] -= h;
    const Eigen::AngleAxisd delta(Mat3(f(qp) * f(qm).transpose()));
    J.col(d) = delta.angle() * delta.axis() / (2 * h);
  }
  return J;
}

// Position of a point rigidly attached to `bone`, given at pose q0 (where `ws0` was
// evaluated), evaluated at pose q.
inline std::function<Vec3(const Eigen::VectorXd&)> attached_point(const Skeleton& sk,
                                                                  const Workspace& ws0, int bone,
                                                                  const Vec3& point) {
  // Back to the bone's rest frame once, then forward at every q.
  const Vec3 rest = ws0.rotation[bone].transpose() * (point - ws0.translation[bone]);
  return [&sk, bone, rest](const Eigen::VectorXd& q) {
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    return transform_point(ws, bone, rest);
  };
}

inline std::function<Vec3(const Eigen::VectorXd&)> com_of_pose(const Skeleton& sk) {
  return [&sk](const Eigen::VectorXd& q) {
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    return center_of_mass(sk, ws);
  };
}

inline std::function<Mat3(const Eigen::VectorXd&)> rotation_of_pose(const Skeleton& sk, int bone) {
  return [&sk, bone](const Eigen::VectorXd& q) {
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    return ws.rotation[bone];
  };
}

// Shared by the simulation tests and the IK benchmarks.
// The paper's sagittal arm (MODEL.md / paper 5): shoulder and elbow flexion about -X (so
// positive angles flex forward, towards -Y), 50th-percentile male de Leva segments of a
// 73 kg body; the arm hangs along -Z at rest. Hand fixed to the forearm.
inline Skeleton make_arm() {
  const double M = 73.0;
  const double deg = 3.14159265358979323846 / 180.0;
  Skeleton sk;
  const Vec3 flex(-1, 0, 0);
  sk.add_bone({"upper_arm",
               -1,
               Vec3(0, 0, 0),
               Vec3(0, 0, -0.2817),
               {flex},
               {{-60 * deg, 180 * deg}},
               0.0271 * M,
               0.5772});
  sk.add_bone({"forearm",
               0,
               Vec3(0, 0, -0.2817),
               Vec3(0, 0, -0.5506),
               {flex},
               {{0.0, 150 * deg}},
               0.0162 * M,
               0.4574});
  sk.add_bone({"hand", 1, Vec3(0, 0, -0.5506), Vec3(0, 0, -0.6368), {}, {}, 0.0061 * M, 0.79});
  return sk;
}

// The humanoid on two feet, reaching: CoM over the feet (level 0), both hands (level 1), the
// head and the left elbow (level 2), comfort below; 30 N in the left hand; every 7th
// half-joint at fatigue 0.8 so that guard candidates exist. Shared by the IK benchmarks and
// the simulation tests.
inline Simulation humanoid_reach_simulation(const Humanoid& h,
                                            const SimulationOptions& options = {}) {
  const Skeleton& sk = h.skeleton;
  Simulation sim(sk, std::nullopt, options);
  LoadCase loads;
  loads.loads.push_back({h.hand_l, h.grip_l, Vec3(0, 0, -30)});
  loads.supports.push_back({h.foot_l, h.sole_l});
  loads.supports.push_back({h.foot_r, h.sole_r});
  sim.set_loads(loads);
  Task com;
  com.kind = TaskKind::CenterOfMass;
  com.priority = 0;
  sim.add_task(com);
  auto reach = [&](int bone, const Vec3& point, const Vec3& offset, int priority) {
    Task t;
    t.bone = bone;
    t.point = point;
    t.target_position = point + offset;
    t.priority = priority;
    sim.add_task(t);
  };
  reach(h.hand_l, h.grip_l, Vec3(-0.2, -0.3, -0.3), 1);
  reach(h.hand_r, h.grip_r, Vec3(0.2, -0.3, -0.2), 1);
  reach(h.head, sk.bone(h.head).tail, Vec3(0, -0.05, -0.02), 2);
  const int forearm = sk.bone(h.hand_l).parent;
  reach(forearm, sk.bone(forearm).head, Vec3(0, -0.1, -0.2), 2);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(sk.half_joint_count());
  for (int hj = 0; hj < f.size(); hj += 7) f[hj] = 0.8;
  sim.set_fatigue(f);
  return sim;
}

// A fixed set of the humanoid's IK problems that depends on the model only, not on the
// solver (benchmarks compare solvers on the same inputs; a trajectory would differ as soon
// as the rounding does): at `count` poses scattered within the joint limits, the problem
// of the first IK iteration (the reaching tasks, the fatigued half-joints' guard
// candidates, comfort) with the bounds of a frame that started up to v_max dt away, so
// that both first-iteration and box-edge (clamp-heavy) problems occur.
struct IkProblem {
  PrioritizedIk solver;  // the problem as the simulation built it (comfort matrix copied)
  Eigen::VectorXd lower, upper;
};

inline std::vector<IkProblem> humanoid_ik_problems(int count, unsigned seed = 3) {
  SimulationOptions o;
  o.max_iterations = 1;
  const Humanoid h = make_humanoid();
  Simulation sim = humanoid_reach_simulation(h, o);
  const Skeleton& sk = h.skeleton;
  const int n = sk.dof_count();
  Rng rng(seed);
  const double reach = o.v_max / 24.0;
  Eigen::VectorXd fatigue = Eigen::VectorXd::Zero(sk.half_joint_count());
  for (int hj = 0; hj < fatigue.size(); hj += 7) fatigue[hj] = 0.8;  // as humanoid_reach_simulation
  std::vector<IkProblem> out;
  for (int k = 0; k < count; ++k) {
    Eigen::VectorXd q(n), q0(n);
    for (int d = 0; d < n; ++d) {
      const Dof& dof = sk.dof(d);
      const double lo = std::max(dof.q_min, -1.0), hi = std::min(dof.q_max, 1.0);
      q[d] = lo + (hi - lo) * uniform(rng, 0.2, 0.8);
      q0[d] = q[d] + (k % 2 == 0 ? 0.0 : uniform(rng, -reach, reach));
    }
    sim.set_angles(q);
    sim.set_fatigue(fatigue);      // the same fatigue for every problem
    sim.step(1.0 / 24, 1.0 / 24);  // builds the problem at q (the step's result is unused)
    IkProblem p;
    p.solver = sim.last_ik_problem();
    p.lower.resize(n);
    p.upper.resize(n);
    for (int d = 0; d < n; ++d) {
      const Dof& dof = sk.dof(d);
      p.lower[d] = std::max(dof.q_min, q0[d] - reach) - q[d];
      p.upper[d] = std::max(std::min(dof.q_max, q0[d] + reach) - q[d], p.lower[d]);
    }
    if (p.solver.has_comfort()) {
      // The simulation's comfort matrix is its own n x n torque gradient, which the next
      // step overwrites: keep a copy.
      const Eigen::MatrixXd R = p.solver.comfort_residual_jacobian();
      const Eigen::VectorXd g = p.solver.comfort_gradient();
      p.solver.set_comfort(g, R);
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace halfjoint::test
