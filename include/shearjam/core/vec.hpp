// Small 2D vector helpers on top of Eigen.
#pragma once

#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

namespace shearjam {

/// A point or direction in the plane (x along the flow, y across it).
using Vec2 = Eigen::Vector2d;

/// Scalar 2D cross product a_x b_y - a_y b_x (the z component of a x b).
inline double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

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

/// Unit vector at angle phi from the x axis (counter-clockwise positive): (cos phi, sin phi),
/// each within 1.2e-16 of libm's cos and sin (tests/vec_test.cpp) and the same bits on every
/// machine and libm, inline and branch-free for |phi| <= 1e5 (one libm sincos per particle was
/// 8-9 % of an ellipse's particle-step; docs/performance.md, session 18):
/// - phi = j pi/2 + r, j = nearest integer to phi 2/pi, |r| <= pi/4 (Cody-Waite: pi/2 in three
///   parts p1 + p2 + p3, p1 and p2 of 27 bits so that j p1 and j p2 are exact for |j| < 2^26);
/// - cos r and sin r by the minimax polynomials of Cephes' sin.c (the degree-14 and 13 ones in
///   r), 1 - r^2/2 with its rounding error added back (as fdlibm's __kernel_cos);
/// - the quadrant j mod 4 swaps and negates them.
/// Larger |phi| (and inf, NaN) go to std::cos and std::sin.
inline Vec2 unit(double phi);

namespace detail {
/// unit(phi) for |phi| <= 1e5 (|phi 2/pi| < 2^52), into (c, s), without a branch: its selects
/// become blends, so that a loop of it vectorises (core/unit_batch.hpp). nearest_integer's sum
/// t = |v| + 2^52 holds |j| in the low bits of its significand, so j mod 4 is read from there:
/// |j| & 3, or (-|j|) & 3 in two's complement where v < 0.
[[gnu::always_inline]] inline void unit_in_range(double phi, double& c, double& s) {
  constexpr double two_over_pi = 0.63661977236758134308;
  constexpr double p1 = 0x1.921fb54p+0, p2 = 0x1.10b461p-30, p3 = 0x1.a62633145c06ep-58;
  constexpr double two52 = 4503599627370496.0;  // 2^52
  const double v = phi * two_over_pi;
  const double t = std::abs(v) + two52;
  const double j = std::copysign(t - two52, v);  // nearest_integer(v)
  const std::uint64_t negative = std::bit_cast<std::uint64_t>(v) >> 63;
  const std::uint64_t q = ((std::bit_cast<std::uint64_t>(t) ^ (0 - negative)) + negative) & 3;
  const double r = ((phi - j * p1) - j * p2) - j * p3;
  const double z = r * r;
  const double ps = ((((1.58962301576546568060e-10 * z - 2.50507477628578072866e-8) * z +
                       2.75573136213857245213e-6) *
                          z -
                      1.98412698295895385996e-4) *
                         z +
                     8.33333333332211858878e-3) *
                        z -
                    1.66666666666666307295e-1;
  const double pc = ((((-1.13585365213876817300e-11 * z + 2.08757008419747316778e-9) * z -
                       2.75573141792967388112e-7) *
                          z +
                      2.48015872888517045348e-5) *
                         z -
                     1.38888888888730564116e-3) *
                        z +
                    4.16666666666665929218e-2;
  const double sin_r = r + r * (z * ps);
  const double hz = 0.5 * z, w = 1.0 - hz;
  const double cos_r = w + (((1.0 - w) - hz) + (z * z) * pc);
  const double cq = (q & 1) ? sin_r : cos_r, sq = (q & 1) ? cos_r : sin_r;
  c = (q == 1 || q == 2) ? -cq : cq;
  s = (q & 2) ? -sq : sq;
}
}  // namespace detail

inline Vec2 unit(double phi) {
  if (!(std::abs(phi) <= 1e5)) return {std::cos(phi), std::sin(phi)};
  double c, s;
  detail::unit_in_range(phi, c, s);
  return {c, s};
}

/// The vector rotated by +90 degrees: (-y, x).
inline Vec2 perp(const Vec2& v) { return {-v.y(), v.x()}; }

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
  /// The pose at angle theta whose axis unit(theta) was computed elsewhere (unit_batch): the
  /// caller vouches that axis is unit(theta) to the bit.
  static Pose with_axis(const Vec2& centre, double theta, const Vec2& axis) {
    Pose p;
    p.centre = centre;
    p.theta = theta;
    p.axis = axis;
    return p;
  }
};

inline constexpr double pi = std::numbers::pi;
inline constexpr double infinity = std::numeric_limits<double>::infinity();

}  // namespace shearjam
