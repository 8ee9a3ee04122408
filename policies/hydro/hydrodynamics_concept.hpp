// What the hosts need from a hydrodynamics policy.
//
// A policy turns the non-hydrodynamic force F and torque T on a particle (contacts, walls) into the
// particle's velocity in the overdamped limit (force and torque balance). It holds its parameters
// in a nested `params`, precomputes per-particle constants once from the particle's lengths
// (a = major-axis length, b = width), and states its needs as compile-time capabilities so that a
// host removes unused work with `if constexpr`:
//   needs_gap                       the host must compute surface gaps between neighbours
//   is_velocity_dependent_pairwise  forces couple the velocities of neighbours (lubrication): the
//                                   velocities are no longer explicit per particle
// Optional: `mobility_constants<S>` and `mobility_constants_of<S>(k)`, the part of a particle's
// constants that `mobility<S>` reads for shape S (MobilityConstants below picks them, or the
// whole particle_constants for a policy without them).
// Conventions: x along the flow, y across it, angles and angular velocities counter-clockwise
// positive, imposed flow u_f = (gammadot y, 0).
#pragma once

#include <concepts>
#include <shearjam/core/vec.hpp>
#include <string_view>
#include <type_traits>

namespace shearjam {

/// Rigid-body velocity in the plane: translation of the centre and angular velocity (CCW > 0).
struct BodyVelocity {
  Vec2 velocity{0.0, 0.0};
  double omega = 0.0;
};

template <class H>
concept HydrodynamicsPolicy = requires(const H& h, const typename H::particle_constants& k,
                                       double a, double b, const Vec2& force, double torque,
                                       const Vec2& e, const Vec2& u_f, double gammadot) {
  typename H::params;
  typename H::particle_constants;
  requires std::constructible_from<H, typename H::params>;
  { H::name } -> std::convertible_to<std::string_view>;
  // capabilities must be constant expressions
  typename std::bool_constant<H::needs_gap>;
  typename std::bool_constant<H::is_velocity_dependent_pairwise>;
  // per-particle constants from the major-axis length a and the width b
  { h.constants(a, b) } -> std::same_as<typename H::particle_constants>;
  // overdamped mobility: force and torque balance on one particle with orientation
  // e = (cos theta, sin theta) in the local fluid velocity u_f at shear rate gammadot
  { H::mobility(k, force, torque, e, u_f, gammadot) } -> std::convertible_to<BodyVelocity>;
};

/// The per-particle constants a host keeps for the velocities of shape S: the policy's
/// mobility_constants<S> where it declares them, its particle_constants otherwise.
template <class H, class S>
struct MobilityConstants {
  using type = typename H::particle_constants;
  static const type& of(const typename H::particle_constants& k) { return k; }
};
template <class H, class S>
requires requires { typename H::template mobility_constants<S>; }
struct MobilityConstants<H, S> {
  using type = typename H::template mobility_constants<S>;
  static type of(const typename H::particle_constants& k) {
    return H::template mobility_constants_of<S>(k);
  }
};

}  // namespace shearjam
