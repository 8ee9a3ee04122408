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

/// std::nearbyint(v) in the default rounding mode (to nearest, ties to even), inline: for
/// |v| < 2^52 the sum |v| + 2^52 lies where doubles are spaced by 1, so it rounds |v| to an
/// integer and subtracting 2^52 again is exact; copysign keeps nearbyint's sign (also of a zero
/// result, nearbyint(-0.3) = -0). |v| >= 2^52 (and inf, NaN) is returned as it is, as nearbyint
/// does. On generic x86-64 std::nearbyint is a call into libm (the inline roundsd needs SSE4.1).
inline double nearest_integer(double v) {
  constexpr double two52 = 4503599627370496.0;  // 2^52
  const double a = std::abs(v);
  if (!(a < two52)) return v;
  return std::copysign((a + two52) - two52, v);
}

/// std::sqrt(v) for a v that is not negative (or is NaN), to the same bit (sqrt is correctly
/// rounded), without the test and the call that std::sqrt keeps for errno when v < 0 (GCC
/// builds with -fmath-errno by default): one sqrtsd on x86-64 (the intrinsics cost two more
/// instructions to move v into a vector).
inline double sqrt_nonnegative(double v) {
#if defined(__GNUC__) && defined(__x86_64__)
  asm("sqrtsd %0, %0" : "+x"(v));  // in place: no dependence on another register's old value
  return v;
#else
  return std::sqrt(v);
#endif
}

/// Position and orientation of a body: centre, angle theta of its major axis from x (radians), and
/// that axis as a unit vector, axis = (cos theta, sin theta), computed once by the constructor so
/// that the pair routines need no trigonometry (geometry reads axis, never theta). Pose{} is the
/// origin with theta = 0, axis (1, 0); Pose{centre, theta} fills axis. Change the angle of an
/// existing Pose only through set_theta (assigning theta alone would leave axis stale).
struct Pose {
  Vec2 centre{0.0, 0.0};
  double theta = 0.0;
  Vec2 axis{1.0, 0.0};

  Pose() = default;
  Pose(const Vec2& centre_, double theta_) : centre(centre_), theta(theta_), axis(unit(theta_)) {}
  void set_theta(double theta_) {
    theta = theta_;
    axis = unit(theta_);
  }
};

inline constexpr double pi = std::numbers::pi;
inline constexpr double infinity = std::numeric_limits<double>::infinity();

}  // namespace shearjam
