#pragma once
// Random muscle-torque frames (skeleton.hpp TorqueFrame) for the tests: every bone with three
// dofs gets a random neutral direction and a random orthonormal frame with one axis (a random
// one, either sign) along it.
#include "halfjoint/skeleton.hpp"
#include "test_support.hpp"

namespace halfjoint::test {

inline TorqueFrame random_torque_frame(Rng& rng) {
  TorqueFrame f;
  f.neutral = random_unit_vector(rng);
  const Vec3 a = f.neutral.cross(random_unit_vector(rng)).normalized();
  const Vec3 b = f.neutral.cross(a);
  const int twist = uniform_int(rng, 0, 2);
  const Vec3 others[2] = {a, b};
  for (int k = 0, j = 0; k < 3; ++k) {
    const double sign = uniform(rng, 0, 1) < 0.5 ? -1.0 : 1.0;
    f.axes[k] = sign * (k == twist ? f.neutral : others[j++]);
  }
  return f;
}

// Gives every three-dof bone a random frame; returns how many.
inline int add_random_torque_frames(Rng& rng, Skeleton& sk) {
  int n = 0;
  for (int b = 0; b < sk.bone_count(); ++b) {
    if (sk.bone(b).dof_count != 3) continue;
    sk.set_torque_frame(b, random_torque_frame(rng));
    ++n;
  }
  return n;
}

}  // namespace halfjoint::test
