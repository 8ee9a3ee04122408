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

#include <cmath>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/geometry/contact_geometry.hpp>
#include <type_traits>

namespace shearjam::separation {

/// Support function h(n) of a body with its axis precomputed in the pose (no trigonometry).
inline double support(const Disc& d, const Pose&, const Vec2&) { return 0.5 * d.diameter; }
inline double support(const Ellipse& e, const Pose& p, const Vec2& n) {
  const double c = n.dot(p.axis), s = cross(p.axis, n);  // n along the major and minor axes
  return 0.5 * std::sqrt(e.a * e.a * c * c + e.b * e.b * s * s);
}
inline double support(const Spherocylinder& s, const Pose& p, const Vec2& n) {
  return 0.5 * (s.a - s.b) * std::abs(n.dot(p.axis)) + 0.5 * s.b;
}

/// The certificate is worth its two support functions only where the exact solve is iterative.
template <class SI, class SJ>
inline constexpr bool worthwhile = std::is_same_v<SI, Ellipse> || std::is_same_v<SJ, Ellipse>;

inline constexpr double margin = 1e-9;

/// The certificate without a branch on warm.valid (the support functions are evaluated either
/// way; an invalid warm start holds a finite normal), for a host that gathers the pairs to solve
/// without branching on the outcome.
template <class SI, class SJ>
bool certified_apart_unbranched(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj,
                                const WarmStart& warm) {
  const Vec2 n = warm.normal();
  const double hi = support(si, pi_, n), hj = support(sj, pj, -n);
  const bool apart = n.dot(pj.centre - pi_.centre) - hi - hj > margin * (hi + hj);
  return warm.valid & apart;
}

/// True when the warm-start normal proves the bodies apart (false when it cannot say); the same
/// verdict as certified_apart_unbranched, its support functions skipped without a warm start.
template <class SI, class SJ>
bool certified_apart(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj,
                     const WarmStart& warm) {
  return warm.valid && certified_apart_unbranched(si, pi_, sj, pj, warm);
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
