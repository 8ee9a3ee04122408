// A cheap certificate that two bodies are apart, for hosts that only need overlaps.
//
// The signed distance is s = max over unit n of f(n), f(n) = n.(c_j - c_i) - h_i(n) - h_j(-n)
// (contact_geometry.hpp), so any direction with f(n) > 0 proves s > 0: the bodies do not touch.
// The direction tried is the pair's warm-start normal (the optimum of the last solve), which stays
// a separating direction while a pair drifts apart or slides past at a gap. Cost: two support
// functions (one sqrt per ellipse), against a Newton solve of the common normal.
//
// The certificate asks for f(n) > margin (h_i(n) + h_j(-n)) with margin = 1e-9: round-off in
// a stored normal that is unit to a few ulp cannot turn a touching pair into a certified one.
// Only pairs whose exact contact needs the iterative solver (any pair with an ellipse) use it;
// for the closed forms (discs, spherocylinders) worthwhile<SI, SJ> is false and the check
// compiles away. Spherocylinder pairs have their own, axes_certified_apart (no warm start, no
// sqrt), which spares the force host their segment problem for most pairs within reach apart.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/geometry/contact_geometry.hpp>
#include <type_traits>

namespace shearjam::separation {

/// Support function h(n) of a body with its axis precomputed in the pose (no trigonometry).
inline double support(const Disc& d, const Pose&, const Vec2&) { return 0.5 * d.diameter; }
[[gnu::always_inline]] inline double support(const Ellipse& e, const Pose& p, const Vec2& n) {
  const double c = n.dot(p.axis), s = cross(p.axis, n);  // n along the major and minor axes
  return 0.5 * sqrt_nonnegative(e.a * e.a * c * c + e.b * e.b * s * s);  // a sum of squares
}
inline double support(const Spherocylinder& s, const Pose& p, const Vec2& n) {
  return 0.5 * (s.a - s.b) * std::abs(n.dot(p.axis)) + 0.5 * s.b;
}

/// The certificate is worth its two support functions only where the exact solve is iterative.
template <class SI, class SJ>
inline constexpr bool worthwhile = std::is_same_v<SI, Ellipse> || std::is_same_v<SJ, Ellipse>;

inline constexpr double margin = 1e-9;

/// By how much the warm-start normal n proves the bodies apart, f(n) - margin (h_i + h_j) in
/// length units (> 0: certified, when warm.valid); the certificate's own arithmetic.
template <class SI, class SJ>
[[gnu::always_inline]] inline double excess(const SI& si, const Pose& pi_, const SJ& sj,
                                            const Pose& pj, const WarmStart& warm) {
  const Vec2 n = warm.normal();
  const double hi = support(si, pi_, n), hj = support(sj, pj, -n);
  return (n.dot(pj.centre - pi_.centre) - hi - hj) - margin * (hi + hj);
}

/// The certificate without a branch on warm.valid (the support functions are evaluated either
/// way; an invalid warm start holds a finite normal), for a host that gathers the pairs to solve
/// without branching on the outcome.
template <class SI, class SJ>
bool certified_apart_unbranched(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj,
                                const WarmStart& warm) {
  return warm.valid & (excess(si, pi_, sj, pj, warm) > 0.0);
}

/// True when the warm-start normal proves the bodies apart (false when it cannot say); the same
/// verdict as certified_apart_unbranched, its support functions skipped without a warm start.
template <class SI, class SJ>
bool certified_apart(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj,
                     const WarmStart& warm) {
  return warm.valid && certified_apart_unbranched(si, pi_, sj, pj, warm);
}

// ---- The certificate cached along the path of the bodies (WarmStart::apart_until) ----------
// A host keeps for every body an odometer O (length units) that grows, from one evaluated state
// to the next, by at least the step |dx| + |dy| + rho |dtheta| (rho the bounding radius): along
// any fixed unit n a translation dc changes n.c by at most |dc| <= |dx| + |dy|, and a turn by
// dtheta changes the support function of a body inside the disc of radius rho by at most
// rho |R(dtheta) n - n| <= rho |dtheta|. So f(n) of a pair drops by at most the growth of
// O_i + O_j, and a pair certified with excess e > 0 at the odometer sum S0 has f(n) > margin
// (rho_i + rho_j) >= margin (h_i + h_j), i.e. is certified again by the same normal, while
//   O_i + O_j < S0 + e - 2 margin (rho_i + rho_j) - 1e-14 S0 = apart_deadline(S0, e, rho_i +
//   rho_j).
// The second margin and the 1e-14 S0 absorb the round-off of the certificate (about 1e-15 of the
// coordinates; the margin is 1e-9 of the radii) and of the odometer sums. The deadline is stored
// as a float rounded down. A host that skips the certificate while still_apart() holds therefore
// skips exactly the pairs the certificate would have proved apart: the same contacts, the same
// warm starts, the same results to the bit, without the two support functions.

/// The odometer O advanced by step, rounded up: at least O + step in exact arithmetic (the
/// product covers the step's own round-off of a few ulp, the last ulp the rounding of the sum).
inline double odometer_advance(double odometer, double step) {
  const double sum = odometer + step * (1.0 + 0x1p-40);
  return std::bit_cast<double>(std::bit_cast<std::uint64_t>(sum) + 1);  // >= 0: the next double up
}
/// The odometer step of a body that moved by (dx, dy) and turned by dtheta (rho: bounding radius).
inline double odometer_step(double dx, double dy, double dtheta, double rho) {
  return (std::abs(dx) + std::abs(dy)) + rho * std::abs(dtheta);
}
/// The odometer sum below which a certificate of excess e at odometer sum S0 still holds, as a
/// float not above it: lowered by 2^-22 of itself (and 1e-40) before the cast, which rounds to
/// nearest within 2^-24 of it (no branch; not above S0 when e leaves no room, so still_apart()
/// then fails at once).
inline float apart_deadline(double odometer_sum, double excess, double rho_sum) {
  const double d = (odometer_sum + excess) - (2.0 * margin * rho_sum + 1e-14 * odometer_sum);
  return static_cast<float>(d - (std::abs(d) * 0x1p-22 + 1e-40));
}
/// Whether the cached certificate of a pair still holds at the bodies' odometer sum (false when
/// nothing is cached, and for a NaN sum).
inline bool still_apart(const WarmStart& warm, double odometer_sum) {
  return odometer_sum < static_cast<double>(warm.apart_until);
}

/// Spherocylinders: the certificate along the axes and normals of the two bodies, no warm start.
/// Each spherocylinder lies in its rectangle (half-extents L + r along its axis e, r along
/// u = perp(e)), and for n = +-u_i, +-u_j, +-e_i, +-e_j (the sign towards r = c_j - c_i)
///   f(n) = |n.r| - h_i(n) - h_j(n),   h_k(n) = L_k |n.e_k| + r_k   (spherocylinder_pairs.hpp),
/// so max f > 0 proves the bodies apart; asked for above margin (L_i + L_j + r_i + r_j), as the
/// warm-start certificate, so that a certified pair is apart beyond any round-off of the exact
/// solve. Four dot products, four absolute values, no branch and no sqrt; false for a pair of
/// two segments that cross (every f < 0).
inline bool axes_certified_apart(const Spherocylinder& si, const Pose& pi_,
                                 const Spherocylinder& sj, const Pose& pj) {
  const Vec2 r = pj.centre - pi_.centre;
  const Vec2 &ei = pi_.axis, &ej = pj.axis;
  const double Li = 0.5 * si.segment_length(), Lj = 0.5 * sj.segment_length();
  const double reach = si.cap_radius() + sj.cap_radius();
  const double cos_g = std::abs(ei.dot(ej)), sin_g = std::abs(cross(ei, ej));
  const double along_ui = std::abs(cross(ei, r)) - Lj * sin_g;    // n = +-u_i
  const double along_uj = std::abs(cross(ej, r)) - Li * sin_g;    // n = +-u_j
  const double along_ei = std::abs(ei.dot(r)) - Li - Lj * cos_g;  // n = +-e_i
  const double along_ej = std::abs(ej.dot(r)) - Lj - Li * cos_g;  // n = +-e_j
  const double best = std::max(std::max(along_ui, along_uj), std::max(along_ei, along_ej));
  return best - reach > margin * (Li + Lj + reach);
}

}  // namespace shearjam::separation
