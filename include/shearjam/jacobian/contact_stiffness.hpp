// The stiffness of one contact: the Hessian of its energy U(delta(q)) = integral_0^delta f,
// with f = Law::force(delta) and f' = Law::stiffness(delta), in the pair coordinates
// q = (x_i, y_i, theta_i, x_j, y_j, theta_j) (overlap_derivatives.hpp):
//   generalized force  G = -dU/dq = -f grad(delta)        (force on j: +f n, on i: -f n)
//   stiffness          K = d2U/dq2 = f' grad(delta) grad(delta)^T  +  f hess(delta)
//                          (Gauss-Newton part, PSD)           (geometric part)
// An implicit step may drop the geometric part (then K is positive semi-definite): for a Hookean
// disc pair it is -f (I - n n^T) / |r| on the relative position, negative definite across n.
// Units: force / length for position entries, force for mixed, force x length for angles.
#pragma once

#include <array>
#include <cstdint>
#include <policies/contact/contact_law_concept.hpp>
#include <shearjam/jacobian/overlap_derivatives.hpp>

namespace shearjam {

/// K of one contact at overlap delta > 0 into K (a host's storage); geometric = false drops the
/// f hess(delta) term.
template <ContactLawPolicy Law>
void contact_stiffness_into(const Law& law, double delta, const OverlapDerivatives& d,
                            bool geometric, Matrix6d& K) {
  K.noalias() = law.stiffness(delta) * d.gradient * d.gradient.transpose();
  if (geometric) K += law.force(delta) * d.hessian;
}
/// The same, returned.
template <ContactLawPolicy Law>
Matrix6d contact_stiffness(const Law& law, double delta, const OverlapDerivatives& d,
                           bool geometric = true) {
  Matrix6d K;
  contact_stiffness_into(law, delta, d, geometric, K);
  return K;
}

/// The generalized contact force on the pair coordinates, -f grad(delta).
template <ContactLawPolicy Law>
Vector6d contact_generalized_force(const Law& law, double delta, const OverlapDerivatives& d) {
  return -law.force(delta) * d.gradient;
}

/// One contact's stiffness with the state entries its coordinates map to (-1: a coordinate that
/// is not a degree of freedom, e.g. the orientation of a wall particle or a fixed wall), and
/// who touches whom: i a flowing particle, j a flowing particle (< particle count) or a wall body
/// (particle count + wall index).
struct PairStiffness {
  std::array<std::int32_t, 6> dof{-1, -1, -1, -1, -1, -1};
  Matrix6d K;  // set by its producer (OverdampedSystem::contact_stiffness), not zeroed first
  std::int32_t i = 0, j = 0;
  double overlap = 0.0;
  /// K left as it is: a host fills it in its place in a vector (out.emplace_back()), without
  /// the clear and the copy of 36 doubles per contact that a value-initialised one would cost.
  PairStiffness() {}
};

}  // namespace shearjam
