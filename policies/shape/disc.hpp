// Disc of diameter d (a = b = d).
#pragma once

#include <policies/shape/shape_concept.hpp>

namespace shearjam {

struct Disc {
  static constexpr std::string_view name = "disc";
  static constexpr bool has_orientation = false;
  static constexpr bool has_smooth_support = true;

  double diameter = 1.0;

  Disc() = default;
  explicit Disc(double d) : diameter(d) {}
  /// Uniform constructor used by generic code: a disc ignores the width (a = b).
  Disc(double a, double /*b*/) : diameter(a) {}

  double length() const { return diameter; }
  double width() const { return diameter; }
  double area() const { return pi * diameter * diameter / 4.0; }
  double bounding_radius() const { return diameter / 2.0; }
  double support(const Vec2& /*n*/, double /*theta*/) const { return diameter / 2.0; }
  Vec2 support_point(const Vec2& n, double /*theta*/) const { return 0.5 * diameter * n; }
  SupportDerivatives support_derivatives(double /*phi*/, double /*theta*/) const {
    return {diameter / 2.0, 0.0, 0.0};
  }
  SupportDerivatives support_derivatives_along(const Vec2& /*n*/, const Vec2& /*e*/) const {
    return {diameter / 2.0, 0.0, 0.0};
  }
  double radius_of_curvature(const Vec2& /*n*/, double /*theta*/) const { return diameter / 2.0; }
  static Vec2 orientation(double theta) { return unit(theta); }
};

static_assert(ShapePolicy<Disc>);

}  // namespace shearjam
