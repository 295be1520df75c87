// The muscle-torque frame of a ball joint (swing_twist.hpp, skeleton.hpp TorqueFrame,
// MODEL.md 1.1): the swing's algebra, the shoulder's statics where a joint coordinate
// system locks, and the frame's validation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "halfjoint/errors.hpp"
#include "halfjoint/kinematics.hpp"
#include "halfjoint/state_format.hpp"
#include "halfjoint/static_torques.hpp"
#include "halfjoint/swing_twist.hpp"
#include "test_support.hpp"
#include "torque_frame_support.hpp"

using namespace halfjoint;
using namespace halfjoint::test;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// A trunk held by the world and a left arm hanging from the shoulder at (0.2, 0, 1.4):
// upper arm 0.30 m, 2.0 kg; forearm and hand 0.35 m, 1.6 kg (no elbow dofs). The shoulder
// turns about Grood-Suntay's sequence for a hanging arm: X (lateral, fixed in the trunk),
// then Y (forward), then the bone's own axis -Z.
Skeleton shoulder_rig(bool frame) {
  Skeleton sk;
  sk.add_bone({"trunk", -1, Vec3(0, 0, 1.0), Vec3(0, 0, 1.4), {}, {}, 30.0, 0.5});
  sk.add_bone({"upper_arm",
               0,
               Vec3(0.2, 0, 1.4),
               Vec3(0.2, 0, 1.1),
               {Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitZ()},
               {},
               2.0,
               0.5});
  sk.add_bone({"forearm", 1, Vec3(0.2, 0, 1.1), Vec3(0.2, 0, 0.75), {}, {}, 1.6, 0.5});
  if (frame) {
    TorqueFrame f;
    f.neutral = -Vec3::UnitZ();
    f.axes = {Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitZ()};
    sk.set_torque_frame(1, f);
  }
  return sk;
}

struct ShoulderReading {
  Vec3 moment;  // muscle moment about the shoulder from first principles, N m
  Vec3 tau;     // the three dof torques
  Mat3 axes;    // the axes they are about (columns)
  Vec3 arm;     // the upper arm's direction
};

ShoulderReading read_shoulder(const Skeleton& sk, const Eigen::Vector3d& q) {
  Workspace ws(sk);
  forward_kinematics(sk, q, ws);
  center_of_mass(sk, ws);
  LoadCase lc;  // the trunk is held by the world: no supports
  Eigen::VectorXd tau(3);
  muscle_torques(sk, ws, lc, tau);
  ShoulderReading r;
  // Muscles hold the weights below the shoulder: M = -sum (c_k - o) x m_k g.
  const Vec3 o = ws.head[1];
  r.moment = Vec3::Zero();
  for (int b = 1; b < 3; ++b) r.moment -= (ws.com[b] - o).cross(sk.bone(b).mass * lc.gravity);
  r.tau = tau;
  for (int k = 0; k < 3; ++k) r.axes.col(k) = ws.torque_axis[k];
  r.arm = (ws.tail[1] - ws.head[1]).normalized();
  return r;
}

}  // namespace

TEST(SwingTwist, CarriesTheNeutralOntoTheBoneAndKeepsTheFrameOrthonormal) {
  Rng rng(71);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 r = random_unit_vector(rng), u = random_unit_vector(rng);
    const Vec3 n = r.cross(random_unit_vector(rng)).normalized();
    EXPECT_LT((carry_by_swing(r, u, r, n) - u).norm(), 1e-12);
    const Vec3 a = n, b = r.cross(n);
    const Vec3 sa = carry_by_swing(r, u, a, n), sb = carry_by_swing(r, u, b, n);
    EXPECT_NEAR(sa.norm(), 1.0, 1e-12);
    EXPECT_NEAR(sb.norm(), 1.0, 1e-12);
    EXPECT_NEAR(sa.dot(sb), 0.0, 1e-12);
    EXPECT_NEAR(sa.dot(u), 0.0, 1e-12);
    // The shortest rotation turns about r x u: vectors along it stay put.
    const Vec3 k = r.cross(u);
    if (k.norm() > 1e-3) {
      EXPECT_LT((carry_by_swing(r, u, k.normalized(), n) - k.normalized()).norm(), 1e-12);
    }
  }
  // Opposite directions: the half turn about the given axis.
  const Vec3 r(0, 0, -1), n(1, 0, 0);
  EXPECT_LT((carry_by_swing(r, -r, Vec3(0, 1, 0), n) - Vec3(0, -1, 0)).norm(), 1e-15);
  EXPECT_LT((carry_by_swing(r, -r, n, n) - n).norm(), 1e-15);
}

TEST(SwingTwist, DerivativeMatchesFiniteDifferences) {
  Rng rng(72);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 r = random_unit_vector(rng), g = random_unit_vector(rng);
    Vec3 u = random_unit_vector(rng);
    if (r.dot(u) < -0.95) u = -u;            // away from the singular direction
    const Vec3 w = random_unit_vector(rng);  // u turns about w: du = w x u
    const double h = 1e-6;
    const Eigen::AngleAxisd plus(h, w), minus(-h, w);
    const Vec3 numeric =
        (carry_by_swing(r, plus * u, g, w) - carry_by_swing(r, minus * u, g, w)) / (2 * h);
    EXPECT_LT((carry_by_swing_derivative(r, u, g, w.cross(u)) - numeric).norm(), 1e-7)
        << "trial " << trial;
  }
}

TEST(TorqueFrame, AtTheNeutralPoseTheFrameIsTheDofAxes) {
  // The hanging arm, slightly forward: the JCS axes are still orthonormal (q = 0) so both
  // readings are the same projection of the same moment.
  const ShoulderReading a = read_shoulder(shoulder_rig(false), Eigen::Vector3d::Zero());
  const ShoulderReading b = read_shoulder(shoulder_rig(true), Eigen::Vector3d::Zero());
  EXPECT_LT((a.tau - b.tau).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((a.axes - b.axes).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(TorqueFrame, ArmHeldOutSidewaysNearTheLockLoadsTheAbductors) {
  // Abducted 88 deg with the flexion and axial angles turning against each other (q1 = -q3
  // = 40 deg, a pose the decomposition of an arm held out sideways gives when it leans a
  // little): the arm lies 2 deg from the trunk's lateral axis, X, the first JCS axis.
  const Eigen::Vector3d q(40 * kDeg, 88 * kDeg, -40 * kDeg);
  const ShoulderReading jcs = read_shoulder(shoulder_rig(false), q);
  const ShoulderReading swing = read_shoulder(shoulder_rig(true), q);
  ASSERT_LT(std::acos(std::abs(jcs.arm.x())), 4 * kDeg) << "arm " << jcs.arm.transpose();
  // First principles: the weights hang from a near-horizontal arm out to +X; the moment is
  // about the forward axis Y, of size g (2.0 * 0.15 + 1.6 * 0.475) |cos(tilt)| N m.
  const double tilt = std::asin(std::abs(jcs.arm.z()));
  const double want = 9.81 * (2.0 * 0.15 + 1.6 * 0.475) * std::cos(tilt);
  EXPECT_NEAR(swing.moment.norm(), want, 0.02 * want);
  // The frame's components are the moment's: nothing is lost, and it is all abduction
  // (dof 1, the forward axis carried with the arm).
  EXPECT_LT((swing.axes * swing.tau - swing.moment).norm(), 1e-9 * want);
  EXPECT_GT(swing.tau[1], 0.99 * swing.moment.norm());
  EXPECT_LT(std::abs(swing.tau[0]) + std::abs(swing.tau[2]), 0.1 * want);
  // The dofs' own axes no longer span the moment there: their generalized forces, the
  // only torques a muscle of that chain could hold, miss a quarter of it (the rest would be
  // held by the chain's bearings, which a shoulder does not have).
  EXPECT_LT(jcs.tau[1], 0.8 * want);
}

TEST(TorqueFrame, ContinuousAllTheWayUpThroughAbductionAndFlexion) {
  // Raising the arm from hanging to 170 deg through the side and through the front: the
  // frame torques follow the moment without jumps (the moment turns smoothly, so must they).
  for (int plane = 0; plane < 2; ++plane) {
    const Skeleton sk = shoulder_rig(true);
    Vec3 last = Vec3::Zero();
    for (int step = 0; step <= 170; ++step) {
      Eigen::Vector3d q = Eigen::Vector3d::Zero();
      q[plane == 0 ? 1 : 0] = step * kDeg;
      q[2] = 0.1 * std::sin(step * kDeg);  // a little twist on the way
      const ShoulderReading r = read_shoulder(sk, q);
      EXPECT_LT((r.axes * r.tau - r.moment).norm(), 1e-9 * (1.0 + r.moment.norm()));
      if (step > 0) {
        EXPECT_LT((r.tau - last).norm(), 0.5) << "plane " << plane << " " << step;
      }
      last = r.tau;
      // The moment is about the axis of the raise: abduction (1) to the side, flexion (0)
      // in front; the other swing component and the twist stay small.
      const int main = plane == 0 ? 1 : 0;
      EXPECT_GT(std::abs(r.tau[main]), 0.98 * r.moment.norm() - 1e-9) << step;
    }
  }
}

TEST(TorqueFrame, RejectsFramesThatAreNotOne) {
  Skeleton sk = shoulder_rig(false);
  TorqueFrame f;
  f.neutral = -Vec3::UnitZ();
  f.axes = {Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitZ()};
  EXPECT_THROW(
      {
        try {
          sk.set_torque_frame(2, f);
        } catch (const Error& e) {
          EXPECT_STREQ(e.what(), "bone 'forearm': torque frame needs a bone with 3 dofs, it has 0");
          throw;
        }
      },
      Error);
  TorqueFrame skew = f;
  skew.axes[1] = Vec3(0.1, 1, 0).normalized();
  try {
    sk.set_torque_frame(1, skew);
    ADD_FAILURE() << "a skew frame was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "bone 'upper_arm': torque frame: axes 0 and 1 are not orthonormal");
  }
  TorqueFrame no_twist = f;
  no_twist.neutral = Vec3(0, 1, -1);
  try {
    sk.set_torque_frame(1, no_twist);
    ADD_FAILURE() << "a frame without its twist axis was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "bone 'upper_arm': torque frame: no axis lies along the neutral direction (the "
                 "twist)");
  }
  TorqueFrame nan = f;
  nan.neutral = Vec3(0, 0, std::nan(""));
  try {
    sk.set_torque_frame(1, nan);
    ADD_FAILURE() << "a NaN neutral was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "bone 'upper_arm': torque frame: neutral direction must be finite");
  }
  // A frame given slightly off (float32 input) is made exactly orthonormal.
  TorqueFrame rough = f;
  rough.axes[0] = Vec3(1, 3e-7, 0);
  sk.set_torque_frame(1, rough);
  const TorqueFrame& got = *sk.bone(1).torque_frame;
  Mat3 E;
  for (int k = 0; k < 3; ++k) E.col(k) = got.axes[k];
  EXPECT_LT((E.transpose() * E - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(got.axes[2], -Vec3::UnitZ());
  sk.set_torque_frame(1, std::nullopt);
  EXPECT_FALSE(sk.bone(1).torque_frame.has_value());
}

TEST(TorqueFrame, PartOfTheSkeletonsFingerprint) {
  // A saved state belongs to the model that made it: a frame changes which half-joint holds
  // what, so it changes the fingerprint; without one the fingerprint is the old one.
  const Skeleton plain = shoulder_rig(false), framed = shoulder_rig(true);
  Skeleton other = shoulder_rig(true);
  TorqueFrame f = *other.bone(1).torque_frame;
  f.axes[0] = -f.axes[0];
  other.set_torque_frame(1, f);
  EXPECT_NE(hash_skeleton(plain), hash_skeleton(framed));
  EXPECT_NE(hash_skeleton(framed), hash_skeleton(other));
  Skeleton removed = shoulder_rig(true);
  removed.set_torque_frame(1, std::nullopt);
  EXPECT_EQ(hash_skeleton(removed), hash_skeleton(plain));
}
