#include "halfjoint/swing_twist.hpp"

namespace halfjoint {

Vec3 carry_by_swing(const Vec3& r, const Vec3& u, const Vec3& g, const Vec3& half_turn_axis) {
  const double one_plus_c = 1.0 + r.dot(u);
  if (one_plus_c < kOppositeTolerance) {
    // Rot(n, pi) g = 2 n (n . g) - g.
    return 2.0 * half_turn_axis * half_turn_axis.dot(g) - g;
  }
  const Vec3 v = r.cross(u);
  const Vec3 vg = v.cross(g);
  return g + vg + v.cross(vg) / one_plus_c;
}

Vec3 carry_by_swing_derivative(const Vec3& r, const Vec3& u, const Vec3& g, const Vec3& du) {
  const double one_plus_c = 1.0 + r.dot(u);
  if (one_plus_c < kOppositeTolerance) return Vec3::Zero();
  const Vec3 v = r.cross(u);
  const Vec3 dv = r.cross(du);
  const double dc = r.dot(du);
  const Vec3 vg = v.cross(g);
  // d[v x (v x g) / (1 + c)] = (dv x (v x g) + v x (dv x g)) / (1 + c) - v x (v x g) dc / (1 + c)^2
  return dv.cross(g) + (dv.cross(vg) + v.cross(dv.cross(g))) / one_plus_c -
         v.cross(vg) * dc / (one_plus_c * one_plus_c);
}

}  // namespace halfjoint
