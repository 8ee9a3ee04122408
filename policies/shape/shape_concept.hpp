// What the hosts need from a particle shape.
//
// Convention (the paper's): a = major-axis length (tip to tip), b = minor-axis length (width),
// alpha = a / b >= 1. A shape is centrally symmetric and convex, centred on its pose. Directions
// are unit vectors n = (cos phi, sin phi); theta is the angle of the major axis from x.
#pragma once

#include <concepts>
#include <shearjam/core/vec.hpp>
#include <string_view>

namespace shearjam {

/// Value, first and second derivative of the support function h(phi) = max_{p in body} p . n(phi)
/// of a body centred at the origin, with respect to the normal angle phi.
struct SupportDerivatives {
  double h = 0.0;
  double dh = 0.0;
  double d2h = 0.0;
};

template <class S>
concept ShapePolicy = requires(const S& s, const Vec2& n, double phi, double theta) {
  { S::name } -> std::convertible_to<std::string_view>;
  // false for discs: no contact torque, no orientation dynamics worth storing.
  { S::has_orientation } -> std::convertible_to<bool>;
  // true when the support function is differentiable in phi everywhere (no flat faces).
  { S::has_smooth_support } -> std::convertible_to<bool>;
  { s.length() } -> std::convertible_to<double>;  // a
  { s.width() } -> std::convertible_to<double>;   // b
  { s.area() } -> std::convertible_to<double>;
  { s.bounding_radius() } -> std::convertible_to<double>;
  { s.support(n, theta) } -> std::convertible_to<double>;
  { s.support_point(n, theta) } -> std::convertible_to<Vec2>;
  { s.support_derivatives(phi, theta) } -> std::convertible_to<SupportDerivatives>;
  // Optional, support_derivatives_along(n, e): the same at the normal n of a body with unit
  // axis e, without trigonometry (the Jacobian uses it where a shape offers it;
  // has_trig_free_support_derivatives).
  // radius of curvature at the surface point whose outward normal is n; +infinity on a flat face.
  { s.radius_of_curvature(n, theta) } -> std::convertible_to<double>;
  { S::orientation(theta) } -> std::convertible_to<Vec2>;
};

/// Whether shape S gives its support derivatives from the normal and the body's axis
/// (support_derivatives_along), so that a caller holding both needs no angle.
template <class S>
concept has_trig_free_support_derivatives = requires(const S& s, const Vec2& n, const Vec2& e) {
  { s.support_derivatives_along(n, e) } -> std::convertible_to<SupportDerivatives>;
};

}  // namespace shearjam
