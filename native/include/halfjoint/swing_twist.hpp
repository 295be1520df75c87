#pragma once
// The muscle-torque frame of a ball joint (docs/MODEL.md 1.1): an orthonormal frame defined
// at the joint's anatomical neutral direction r (the arm hanging), carried to the bone's
// current direction u by the shortest rotation S(r -> u) (a swing, no twist). The joint
// moment's components on that frame are the bone's three dof torques, instead of its
// components on the dofs' own posed axes: a chain of three rotation axes (any Euler or
// joint-coordinate sequence) has a pose where two axes line up and the three stop spanning
// the moment (gimbal lock), and for a shoulder every sequence puts that pose within its
// range of motion. The swing frame is singular only at u = -r (the arm straight up from
// hanging), where it is taken as reached by a half turn about the first axis.
#include "halfjoint/skeleton.hpp"

namespace halfjoint {

// S(r -> u) g: g carried by the shortest rotation taking unit r onto unit u,
//   S g = g + v x g + v x (v x g) / (1 + c),  v = r x u,  c = r . u           (MODEL.md 1.1)
// At u = -r (1 + c below kOppositeTolerance) the half turn about unit `half_turn_axis`.
Vec3 carry_by_swing(const Vec3& r, const Vec3& u, const Vec3& g, const Vec3& half_turn_axis);

// d (S(r -> u) g) for a change du of u (r and g fixed): the derivative of the expression
// above. Zero at the half-turn fallback (one-sided there; documented).
Vec3 carry_by_swing_derivative(const Vec3& r, const Vec3& u, const Vec3& g, const Vec3& du);

// 1 + r . u below which u is taken as opposite r.
inline constexpr double kOppositeTolerance = 1e-9;

}  // namespace halfjoint
