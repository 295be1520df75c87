// A bone's rest centre-of-mass point (BoneSpec::com_point): on the bone's line it is the
// fraction form exactly; off the line it acts as the same mass fixed to the bone at that
// point. The second is checked against a twin skeleton that carries each bone's mass on a
// 0-dof child bone whose head is the point (com fraction 0, same length, direction and
// inertia: the same rigid body), against the statics written out by hand (MODEL.md 2), and
// the torque gradient against finite differences of the torques.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "halfjoint/errors.hpp"
#include "halfjoint/inverse_dynamics.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/state_format.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/torque_gradient.hpp"
#include "test_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

const Vec3 kDown(0.0, 0.0, -9.81);

BoneSpec spec_of(const Bone& b, const Skeleton& sk) {
  BoneSpec s;
  s.name = b.name;
  s.parent = b.parent;
  s.head = b.head;
  s.tail = b.tail;
  for (int d = b.first_dof; d < b.first_dof + b.dof_count; ++d) s.axes.push_back(sk.dof(d).axis);
  s.mass = b.mass;
  s.com = b.com;
  s.com_point = b.com_point;
  return s;
}

// The same skeleton with every bone's centre of mass given as the rest point `point(b)`.
template <class PointOf>
Skeleton with_com_points(const Skeleton& sk, PointOf point) {
  Skeleton out;
  for (int b = 0; b < sk.bone_count(); ++b) {
    BoneSpec s = spec_of(sk.bone(b), sk);
    s.com_point = point(b);
    out.add_bone(s);
    out.set_inertia(b, sk.bone(b).inertia);
  }
  return out;
}

// The twin: the bones massless, each mass on a 0-dof child "<name>.com" from the rest point
// along the bone's own direction and length, com fraction 0, with the bone's inertia.
Skeleton point_mass_twin(const Skeleton& sk) {
  Skeleton out;
  for (int b = 0; b < sk.bone_count(); ++b) {
    BoneSpec s = spec_of(sk.bone(b), sk);
    s.mass = 0.0;
    s.com_point.reset();
    out.add_bone(s);
  }
  for (int b = 0; b < sk.bone_count(); ++b) {
    const Bone& bone = sk.bone(b);
    BoneSpec s;
    s.name = bone.name + ".com";
    s.parent = b;
    s.head = *bone.com_point;
    s.tail = s.head + (bone.tail - bone.head);
    s.mass = bone.mass;
    s.com = 0.0;
    const int c = out.add_bone(s);
    out.set_inertia(c, rest_inertia(bone));
  }
  return out;
}

Skeleton off_line_skeleton(Rng& rng, int bones, double branch) {
  const Skeleton base = random_skeleton(rng, {bones, branch});
  return with_com_points(base, [&](int b) {
    const Bone& bone = base.bone(b);
    return Vec3(bone.head + bone.com * (bone.tail - bone.head) + 0.1 * random_unit_vector(rng));
  });
}

// Loads and supports given at rest on the original bones (their indices are the twin's).
struct RestCase {
  std::vector<PointLoad> loads;
  std::vector<Support> supports;
  SupportSplit split = SupportSplit::Resultant;

  LoadCase at(const Workspace& ws) const {
    LoadCase lc;
    lc.gravity = kDown;
    lc.split = split;
    for (const PointLoad& l : loads) {
      lc.loads.push_back({l.bone, transform_point(ws, l.bone, l.point), l.force});
    }
    for (const Support& s : supports) {
      lc.supports.push_back({s.bone, transform_point(ws, s.bone, s.point)});
    }
    return lc;
  }
};

RestCase random_case(Rng& rng, const Skeleton& sk, int n_supports, SupportSplit split) {
  RestCase rc;
  rc.split = split;
  Workspace rest(sk);
  forward_kinematics(sk, Eigen::VectorXd::Zero(sk.dof_count()), rest);
  const int b = uniform_int(rng, 0, sk.bone_count() - 1);
  rc.loads.push_back({b, random_point_on(rng, rest, b), 30.0 * random_unit_vector(rng)});
  for (int k = 0; k < n_supports; ++k) {
    // Distinct support bones, not the root (a root support would carry nothing).
    const int s = 1 + (b + k) % (sk.bone_count() - 1);
    rc.supports.push_back({s, random_point_on(rng, rest, s)});
  }
  return rc;
}

Eigen::VectorXd statics(const Skeleton& sk, const RestCase& rc, const Eigen::VectorXd& q) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::VectorXd tau(sk.dof_count());
  muscle_torques(sk, ws, rc.at(ws), tau);
  return tau;
}

Eigen::MatrixXd gradient(const Skeleton& sk, const RestCase& rc, const Eigen::VectorXd& q) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  Eigen::MatrixXd g(sk.dof_count(), sk.dof_count());
  muscle_torque_gradient(sk, ws, rc.at(ws), g);
  return g;
}

Eigen::VectorXd dynamics(const Skeleton& sk, const RestCase& rc, const Eigen::VectorXd& q,
                         const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  DynamicsWorkspace dws(sk);
  Eigen::VectorXd tau(sk.dof_count());
  inverse_dynamics(sk, q, qd, qdd, RootMotion{}, rc.at(ws), dws, tau);
  return tau;
}

double scale_of(const Eigen::MatrixXd& m) { return std::max(1.0, m.cwiseAbs().maxCoeff()); }

}  // namespace

TEST(ComPoint, OnTheBoneLineItIsTheFractionForm) {
  Rng rng(7101);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton sk = random_skeleton(rng, {9, 0.4});
    const Skeleton pts = with_com_points(sk, [&](int b) {
      const Bone& bone = sk.bone(b);
      return Vec3(bone.head + bone.com * (bone.tail - bone.head));
    });
    const RestCase rc = random_case(rng, sk, trial % 3, SupportSplit::Resultant);
    const Eigen::VectorXd q = random_pose(rng, sk);
    const Eigen::VectorXd qd = random_pose(rng, sk, 2.0), qdd = random_pose(rng, sk, 5.0);
    Workspace a(sk), b(pts);
    forward_kinematics(sk, q, a);
    forward_kinematics(pts, q, b);
    for (int i = 0; i < sk.bone_count(); ++i) {
      EXPECT_LT((a.com[i] - b.com[i]).norm(), 1e-12) << "bone " << i << " trial " << trial;
    }
    const Eigen::VectorXd t = statics(sk, rc, q);
    EXPECT_LT((t - statics(pts, rc, q)).cwiseAbs().maxCoeff(), 1e-10 * scale_of(t));
    const Eigen::MatrixXd g = gradient(sk, rc, q);
    EXPECT_LT((g - gradient(pts, rc, q)).cwiseAbs().maxCoeff(), 1e-10 * scale_of(g));
    const Eigen::VectorXd d = dynamics(sk, rc, q, qd, qdd);
    EXPECT_LT((d - dynamics(pts, rc, q, qd, qdd)).cwiseAbs().maxCoeff(), 1e-10 * scale_of(d));
  }
}

TEST(ComPoint, OffTheLineItIsAPointMassFixedToTheBone) {
  Rng rng(7102);
  const SupportSplit splits[] = {SupportSplit::Resultant, SupportSplit::SegmentMass};
  for (int trial = 0; trial < 24; ++trial) {
    const Skeleton sk = off_line_skeleton(rng, 8, 0.4);
    const Skeleton twin = point_mass_twin(sk);
    const RestCase rc = random_case(rng, sk, trial % 3, splits[(trial / 3) % 2]);
    const Eigen::VectorXd q = random_pose(rng, sk);
    const Eigen::VectorXd qd = random_pose(rng, sk, 2.0), qdd = random_pose(rng, sk, 5.0);
    Workspace a(sk), b(twin);
    forward_kinematics(sk, q, a);
    forward_kinematics(twin, q, b);
    EXPECT_LT((center_of_mass(sk, a) - center_of_mass(twin, b)).norm(), 1e-12);
    const Eigen::VectorXd t = statics(sk, rc, q);
    EXPECT_LT((t - statics(twin, rc, q)).cwiseAbs().maxCoeff(), 1e-10 * scale_of(t))
        << "trial " << trial;
    const Eigen::MatrixXd g = gradient(sk, rc, q);
    EXPECT_LT((g - gradient(twin, rc, q)).cwiseAbs().maxCoeff(), 1e-10 * scale_of(g))
        << "trial " << trial;
    const Eigen::VectorXd d = dynamics(sk, rc, q, qd, qdd);
    EXPECT_LT((d - dynamics(twin, rc, q, qd, qdd)).cwiseAbs().maxCoeff(), 1e-10 * scale_of(d))
        << "trial " << trial;
  }
}

// MODEL.md 2 with the root held and no loads: tau_m[d] = -a_d . sum over the bones i below
// d of (c_i - o_d) x m_i g, c_i the rest point carried by bone i's rigid motion (R_i, t_i).
TEST(ComPoint, OffTheLineStaticsByHand) {
  Rng rng(7103);
  for (int trial = 0; trial < 10; ++trial) {
    const Skeleton sk = off_line_skeleton(rng, 7, 0.3);
    const Eigen::VectorXd q = random_pose(rng, sk);
    Workspace ws(sk);
    forward_kinematics(sk, q, ws);
    center_of_mass(sk, ws);
    LoadCase lc;
    lc.gravity = kDown;
    Eigen::VectorXd tau(sk.dof_count());
    muscle_torques(sk, ws, lc, tau);
    for (int d = 0; d < sk.dof_count(); ++d) {
      Vec3 moment = Vec3::Zero();
      for (int i = 0; i < sk.bone_count(); ++i) {
        if (!sk.in_subtree(sk.dof(d).bone, i)) continue;
        const Vec3 c = ws.rotation[i] * *sk.bone(i).com_point + ws.translation[i];
        moment += (c - ws.origin[d]).cross(sk.bone(i).mass * kDown);
      }
      EXPECT_NEAR(tau[d], -ws.axis[d].dot(moment), 1e-10 * std::max(1.0, moment.norm()))
          << "dof " << d << " trial " << trial;
    }
  }
}

TEST(ComPoint, OffTheLineGradientMatchesFiniteDifferences) {
  Rng rng(7104);
  for (int trial = 0; trial < 12; ++trial) {
    const Skeleton sk = off_line_skeleton(rng, 8, 0.4);
    const RestCase rc = random_case(rng, sk, trial % 3, SupportSplit::Resultant);
    const Eigen::VectorXd q = random_pose(rng, sk);
    const Eigen::MatrixXd g = gradient(sk, rc, q);
    Eigen::MatrixXd fd(sk.dof_count(), sk.dof_count());
    const double h = 1e-6;
    for (int e = 0; e < sk.dof_count(); ++e) {
      Eigen::VectorXd qp = q, qm = q;
      qp[e] += h;
      qm[e] -= h;
      fd.col(e) = (statics(sk, rc, qp) - statics(sk, rc, qm)) / (2 * h);
    }
    // Where two supports clamp t at 0 or 1 the derivative is one-sided: skip those poses.
    if (rc.supports.size() == 2) {
      Workspace ws(sk);
      forward_kinematics(sk, q, ws);
      center_of_mass(sk, ws);
      const double t = support_shares(sk, ws, rc.at(ws))[1];
      if (t < 1e-3 || t > 1.0 - 1e-3) continue;
    }
    EXPECT_LT((g - fd).cwiseAbs().maxCoeff(), 1e-5 * scale_of(g)) << "trial " << trial;
  }
}

TEST(ComPoint, IsValidatedNamingTheBone) {
  Skeleton sk;
  BoneSpec s;
  s.name = "hand.L";
  s.mass = 0.5;
  s.com_point = Vec3(0.0, std::numeric_limits<double>::quiet_NaN(), 0.0);
  try {
    sk.add_bone(s);
    FAIL() << "a NaN com_point was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bone 'hand.L': com_point"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(sk.bone_count(), 0);
  s.com_point = Vec3(0.0, 0.5, 0.0);
  const int b = sk.add_bone(s);
  try {
    sk.set_com_point(b, Vec3(std::numeric_limits<double>::infinity(), 0.0, 0.0));
    FAIL() << "an infinite com_point was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bone 'hand.L': com_point"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(*sk.bone(b).com_point, Vec3(0.0, 0.5, 0.0));  // unchanged by the refusal
  sk.set_com_point(b, std::nullopt);
  EXPECT_FALSE(sk.bone(b).com_point.has_value());
  EXPECT_THROW(sk.set_com_point(b, Vec3(1e300, 0.0, 0.0)), Error);  // beyond kMaxCoordinate
}

// A checkpoint is refused on another skeleton: a com point is part of the skeleton's hash,
// and a skeleton without any keeps the hash it had before com points existed.
TEST(ComPoint, IsPartOfTheSkeletonHash) {
  Rng rng(7105);
  const Skeleton sk = random_skeleton(rng, {5, 0.3});
  Skeleton moved = with_com_points(sk, [&](int b) {
    const Bone& bone = sk.bone(b);
    return Vec3(bone.head + bone.com * (bone.tail - bone.head));
  });
  Skeleton none = moved;
  for (int b = 0; b < none.bone_count(); ++b) none.set_com_point(b, std::nullopt);
  EXPECT_EQ(hash_skeleton(none), hash_skeleton(sk));
  EXPECT_NE(hash_skeleton(moved), hash_skeleton(sk));
  Skeleton shifted = moved;
  shifted.set_com_point(2, *moved.bone(2).com_point + Vec3(0.0, 0.0, 1e-9));
  EXPECT_NE(hash_skeleton(shifted), hash_skeleton(moved));
}
