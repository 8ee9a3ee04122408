// Small 2D vector helpers on top of Eigen.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <numbers>

namespace shearjam {

/// A point or direction in the plane (x along the flow, y across it).
using Vec2 = Eigen::Vector2d;

/// Scalar 2D cross product a_x b_y - a_y b_x (the z component of a x b).
inline double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

/// Unit vector at angle phi from the x axis (counter-clockwise positive).
inline Vec2 unit(double phi) { return {std::cos(phi), std::sin(phi)}; }

/// The vector rotated by +90 degrees: (-y, x).
inline Vec2 perp(const Vec2& v) { return {-v.y(), v.x()}; }

/// Position and orientation of a body: centre and angle of its major axis from x (radians).
struct Pose {
  Vec2 centre{0.0, 0.0};
  double theta = 0.0;
};

inline constexpr double pi = std::numbers::pi;
inline constexpr double infinity = std::numeric_limits<double>::infinity();

}  // namespace shearjam
