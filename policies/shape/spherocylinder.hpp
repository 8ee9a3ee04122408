// Spherocylinder in 2D (a stadium): a segment of length l = a - b along the major axis, swept by a
// disc of radius r = b/2. a = tip-to-tip length, b = width.
//
// With psi = phi - theta:  h(phi) = (l/2) |cos psi| + r.
// h is not differentiable where cos psi = 0: there n is normal to a flat flank (radius of
// curvature +infinity). Elsewhere h'' = -(l/2)|cos psi| and rho = h + h'' = r (the caps).
#pragma once

#include <limits>
#include <policies/shape/shape_concept.hpp>

namespace shearjam {

struct Spherocylinder {
  static constexpr std::string_view name = "spherocylinder";
  static constexpr bool has_orientation = true;
  static constexpr bool has_smooth_support = false;

  /// |n.e| at or below this counts as normal to a flank (radius of curvature +infinity), here and
  /// in every pair routine: n = perp(e) gives exactly 0, but an axis built from theta + pi differs
  /// from -e by round-off, so exactly antiparallel flanks leave |n.e| of a few eps.
  static constexpr double flank_normal_tolerance = 8.0 * std::numeric_limits<double>::epsilon();

  double a = 1.0;  // tip-to-tip length
  double b = 1.0;  // width

  Spherocylinder() = default;
  Spherocylinder(double a_, double b_) : a(a_), b(b_) {}

  double length() const { return a; }
  double width() const { return b; }
  double segment_length() const { return a - b; }
  double cap_radius() const { return 0.5 * b; }
  double area() const { return (a - b) * b + pi * b * b / 4.0; }
  double bounding_radius() const { return a / 2.0; }

  double support(const Vec2& n, double theta) const {
    return 0.5 * (a - b) * std::abs(n.dot(unit(theta))) + 0.5 * b;
  }
  /// On a flank (n exactly normal to the axis) the support set is the whole flank; this returns
  /// its midpoint. The pair routines handle flank contacts with their own rule.
  Vec2 support_point(const Vec2& n, double theta) const {
    const Vec2 e = unit(theta);
    const double ne = n.dot(e);
    const double side = ne > 0.0 ? 1.0 : (ne < 0.0 ? -1.0 : 0.0);
    return 0.5 * (a - b) * side * e + 0.5 * b * n;
  }
  SupportDerivatives support_derivatives(double phi, double theta) const {
    const double psi = phi - theta;
    return derivatives_at_angle(std::cos(psi), std::sin(psi));
  }
  /// The same at the normal n of a body with unit axis e, without trigonometry (cos psi = n.e,
  /// sin psi = e x n, psi = phi - theta).
  SupportDerivatives support_derivatives_along(const Vec2& n, const Vec2& e) const {
    return derivatives_at_angle(n.dot(e), cross(e, n));
  }
  /// True when n is normal to a flank of a body with unit axis e (never for a = b: no flanks).
  bool is_flank_normal(const Vec2& n, const Vec2& e) const {
    return a > b && std::abs(n.dot(e)) <= flank_normal_tolerance;
  }
  double radius_of_curvature(const Vec2& n, double theta) const {
    return is_flank_normal(n, unit(theta)) ? infinity : 0.5 * b;
  }
  static Vec2 orientation(double theta) { return unit(theta); }

 private:
  /// h, h', h'' from c = cos psi and s = sin psi: h = L |c| + r (L half the segment), h' =
  /// -L sign(c) s, h'' = -L |c| (one smooth branch of the cap at a time).
  SupportDerivatives derivatives_at_angle(double c, double s) const {
    const double half = 0.5 * (a - b);
    const double sign = c >= 0.0 ? 1.0 : -1.0;
    return {half * std::abs(c) + 0.5 * b, -half * sign * s, -half * std::abs(c)};
  }
};

static_assert(ShapePolicy<Spherocylinder>);

}  // namespace shearjam
