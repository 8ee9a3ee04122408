// Disc-spherocylinder and spherocylinder-spherocylinder contact, closed form.
//
// A spherocylinder k is the segment S_k = {c_k + t e_k : |t| <= L_k}, L_k = (a_k - b_k)/2, swept by
// a disc of radius r_k = b_k/2 (a disc is the case L = 0). Its support function is
// h_k(n) = L_k |n.e_k| + r_k, so the signed distance of two of them is
//   s = s_seg - r_i - r_j,   s_seg = max_n [ n.r - L_i |n.e_i| - L_j |n.e_j| ],   r = c_j - c_i,
// where s_seg is the signed distance of the origin to the Minkowski difference Q = S_j - S_i, a
// parallelogram centred on r with edges 2 L_i e_i and 2 L_j e_j:
//   - origin outside Q (segments disjoint): s_seg = distance of the segments > 0, the smallest of
//     the four endpoint-to-segment distances (in 2D a closest pair always has an endpoint);
//   - origin inside Q (segments cross): s_seg = -(distance to the nearest edge of Q)
//       = -min( L_j |sin g| - |u_i.r| , L_i |sin g| - |u_j.r| ),   u_k = perp(e_k),
//     sin g = e_i x e_j; the first term means pushing j along +-u_i until an end of S_j reaches the
//     axis of i, the second pushing i along +-u_j. This is the exact minimum translation distance;
//     segment distance minus radii (0 - r_i - r_j) would not be.
// Both branches are the maximiser of the support-function definition (contact_geometry.hpp), so
// s and n are exact everywhere; the normal is perp(e_k) exactly (to the last bit) whenever the
// contact is on a flank, and (w / |w|) for the vector w between two end points otherwise.
//
// Parallel flanks. When the axes are parallel and the projections of the two segments on the
// tangent t = perp(n) overlap, every point of the overlap is a closest point; picking an end point
// (what the closest-pair rule gives for any non-zero relative angle) makes the contact point, and
// so the torque, jump by half the overlap as the relative angle passes through zero. Rule used
// here: slide the exact contact point along t towards the midpoint m of the overlap
// [lo, hi] of the projections,
//   cp = cp_exact + lambda (m - t.cp_exact) t,
//   lambda = max(0, 1 - |sin g| max(hi - lo, b_min) / (kFlankBlend b_min)),  b_min = min(b_i, b_j),
// i.e. lambda = 1 for exactly parallel flanks (cp = midpoint of the overlap) and lambda = 0 once
// the separation of the flanks differs between the two ends of the overlap by more than
// kFlankBlend b_min = 1% of the smaller width (and in any case beyond |g| ~ 0.01 rad). The contact
// point is continuous in the configuration (it moves at most ~ overlap^2 / (0.02 b_min) per radian
// of relative rotation); inside the blend the torque is not the exact gradient of the overlap
// energy (the exact gradient itself jumps there). s and n are untouched by the rule; point_i and
// point_j stay cp -+ (s/2) n, so point_j - point_i = s n holds always and the points lie on the
// surfaces except inside the blend, where they are off by at most kFlankBlend b_min / 2.
//
// Radius of curvature: +infinity where n is normal to a flank of that body (|n.e| <=
// Spherocylinder::flank_normal_tolerance, L > 0), else r = b/2 (a cap). Cost: no trigonometry (the
// axes come from Pose::axis), at most one sqrt and one division; no allocation.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <policies/shape/disc.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/geometry/contact_geometry.hpp>

namespace shearjam {

namespace detail {

/// Blend width of the parallel-flank rule, relative to the smaller width (see the file comment).
inline constexpr double kFlankBlend = 1e-2;

/// Round-off band of the crossing test, in units of eps (|r_x| + |r_y| + L_i + L_j): see
/// segment_pair.
inline constexpr double kCrossingRoundOff = 4.0 * std::numeric_limits<double>::epsilon();

/// Result of the segment-level problem, positions relative to c_i.
struct SegmentPair {
  double distance = 0.0;  // s_seg: distance of the segments, or minus the depth when they cross
  Vec2 normal{1.0, 0.0};  // unit, from i to j
  Vec2 wi{0.0, 0.0};      // witness on S_i
  Vec2 wj{0.0, 0.0};      // witness on S_j; wj - wi = distance * normal
};

inline double sign_or(double x, double fallback) {
  return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : fallback);
}

/// Segments S_i = {t e_i : |t| <= Li} and S_j = {r + t e_j : |t| <= Lj}. Its end-point test
/// `consider` is always inlined: GCC's heuristics once left it out of line after an unrelated
/// change, 8 % of a rod step (docs/performance.md, session 19).
inline SegmentPair segment_pair(const Vec2& r, const Vec2& ei, double Li, const Vec2& ej, double Lj,
                                const WarmStart* warm) {
  const Vec2 ui = perp(ei), uj = perp(ej);
  const double sin_g = std::abs(cross(ei, ej));
  const double uir = ui.dot(r), ujr = uj.dot(r);
  SegmentPair out;

  // Origin strictly inside the parallelogram Q: the segments cross (needs Li, Lj > 0, sin g != 0).
  // Both depths are differences of terms that carry round-off up to ~2 eps (|r_x| + |r_y| + L)
  // (u.r from the rounded axes; L sin g from sin g = e_i x e_j). For (nearly) parallel axes Q is a
  // sliver of width L sin g at that level, and the sign of a depth below the band is noise: two
  // collinear bodies end to end (theta_j = theta_i + pi leaves sin g ~ 1e-16) would pass as
  // "crossed" and be pushed apart sideways by r_i + r_j. Within the band the origin is within
  // round-off of the boundary of Q, where both branches give |s_seg| below the band, so requiring
  // depth > band keeps s continuous and exact to round-off.
  const double depth_a = Lj * sin_g - std::abs(uir);  // push j along +-u_i
  const double depth_b = Li * sin_g - std::abs(ujr);  // push i along -+u_j
  const double band = kCrossingRoundOff * (std::abs(r.x()) + std::abs(r.y()) + Li + Lj);
  if (depth_a > band && depth_b > band) {
    if (depth_a <= depth_b) {
      const Vec2 n = sign_or(uir, 1.0) * ui;
      // The end of S_j on the far side of the axis of i: t_j = -sign(n.e_j) Lj.
      const Vec2 pj = r - sign_or(n.dot(ej), 1.0) * Lj * ej;
      const double t = std::clamp(pj.dot(ei), -Li, Li);
      out.distance = -depth_a;
      out.normal = n;
      out.wi = t * ei;
      out.wj = out.wi + out.distance * n;
    } else {
      const Vec2 n = sign_or(ujr, 1.0) * uj;
      // The end of S_i on the far side of the axis of j: t_i = sign(n.e_i) Li.
      const Vec2 pi_ = sign_or(n.dot(ei), 1.0) * Li * ei;
      const double t = std::clamp((pi_ - r).dot(ej), -Lj, Lj);
      out.distance = -depth_b;
      out.normal = n;
      out.wj = r + t * ej;
      out.wi = out.wj - out.distance * n;
    }
    return out;
  }

  // Disjoint (or touching) segments: the smallest endpoint-to-segment distance. Each candidate
  // keeps its squared distance; only the winner is normalised.
  double best_d2 = infinity;
  bool best_perp = false;  // the winner is an end point over the interior of the other segment
  Vec2 best_n{1.0, 0.0};   // unit when best_perp, else the unnormalised vector wj - wi
  double best_d = 0.0;
  // End point p of one segment (q_centre: the centre of p's own segment) against the segment
  // {c + t e : |t| <= L}. p_on_j: p belongs to S_j (normal from the segment to p) or to S_i.
  auto consider = [&](const Vec2& p, const Vec2& q_centre, const Vec2& c, const Vec2& e,
                      const Vec2& u, double L, bool p_on_j) __attribute__((always_inline)) {
    const Vec2 pc = p - c;
    const double t = pc.dot(e);
    if (std::abs(t) < L) {
      const double d = pc.dot(u);
      const double d2 = d * d;
      if (d2 < best_d2) {
        // Touching (d == 0): the normal points to the side of p's own segment body.
        const double side = sign_or(d, sign_or((q_centre - c).dot(u), 1.0));
        const Vec2 foot = c + t * e;
        best_d2 = d2;
        best_perp = true;
        best_d = std::abs(d);
        best_n = (p_on_j ? side : -side) * u;
        if (p_on_j) {
          out.wi = foot;
          out.wj = p;
        } else {
          out.wi = p;
          out.wj = foot;
        }
      }
    } else {
      const Vec2 foot = c + (t > 0.0 ? L : -L) * e;
      const Vec2 w = p_on_j ? Vec2(p - foot) : Vec2(foot - p);
      const double d2 = w.squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best_perp = false;
        best_n = w;
        if (p_on_j) {
          out.wi = foot;
          out.wj = p;
        } else {
          out.wi = p;
          out.wj = foot;
        }
      }
    }
  };
  const Vec2 zero{0.0, 0.0};
  consider(r + Lj * ej, r, zero, ei, ui, Li, true);
  if (Lj > 0.0) consider(r - Lj * ej, r, zero, ei, ui, Li, true);
  if (Li > 0.0) {
    consider(Li * ei, zero, r, ej, uj, Lj, false);
    consider(-Li * ei, zero, r, ej, uj, Lj, false);
  }

  if (best_perp) {
    out.distance = best_d;
    out.normal = best_n;
  } else {
    const double d = sqrt_nonnegative(best_d2);
    out.distance = d;
    if (d > 0.0) {
      out.normal = best_n / d;
    } else {
      // Two end points coincide: any n in the cone between the two segments is a maximiser; take
      // the bisector pointing away from S_i into S_j, else the warm start, else +x.
      const Vec2 out_of_i = Li > 0.0 ? Vec2(out.wi / Li) : zero;  // from c_i to the touching end
      const Vec2 into_j = Lj > 0.0 ? Vec2((r - out.wj) / Lj) : zero;  // from that end to c_j
      const Vec2 bis = out_of_i + into_j;
      const double nb = bis.norm();
      if (nb > 0.0) {
        out.normal = bis / nb;
      } else {
        out.normal = (warm && warm->valid) ? unit_warm_normal(*warm) : Vec2{1.0, 0.0};
      }
    }
  }
  return out;
}

/// The contact point rule for parallel flanks (file comment): the blend weight and target.
/// cp is relative to c_i; returns the shifted contact point.
inline Vec2 flank_blend(const Vec2& cp, const Vec2& n, const Vec2& r, const Vec2& ei, double Li,
                        const Vec2& ej, double Lj, double b_min) {
  if (!(Li > 0.0 && Lj > 0.0)) return cp;
  const Vec2 t = perp(n);
  const double ci = 0.0, cj = t.dot(r);
  const double xi = Li * std::abs(ei.dot(t)), xj = Lj * std::abs(ej.dot(t));
  const double lo = std::max(ci - xi, cj - xj), hi = std::min(ci + xi, cj + xj);
  const double overlap = hi - lo;
  if (!(overlap > 0.0)) return cp;
  const double sin_g = std::abs(cross(ei, ej));
  // lambda = 1 - x / y > 0 needs x < y (x >= y rounds x / y to >= 1): the usual case, axes not
  // parallel, returns here without the division.
  const double x = sin_g * std::max(overlap, b_min), y = kFlankBlend * b_min;
  if (!(x < y)) return cp;
  const double lambda = 1.0 - x / y;
  if (!(lambda > 0.0)) return cp;
  return cp + (lambda * (0.5 * (lo + hi) - t.dot(cp))) * t;
}

/// Fills a ContactGeometry from the contact point (relative to c_i), signed distance and normal.
inline ContactGeometry finish(const Vec2& ci, const Vec2& cp_rel, double s, const Vec2& n,
                              double radius_i, double radius_j, WarmStart* warm) {
  ContactGeometry g;
  g.signed_distance = s;
  g.normal = n;
  g.contact_point = ci + cp_rel;
  g.point_i = g.contact_point - (0.5 * s) * n;
  g.point_j = g.contact_point + (0.5 * s) * n;
  g.radius_i = radius_i;
  g.radius_j = radius_j;
  if (warm) warm->store(n);
  return g;
}

inline double cap_or_flank(const Spherocylinder& s, const Vec2& n, const Vec2& e) {
  return s.is_flank_normal(n, e) ? infinity : s.cap_radius();
}

}  // namespace detail

/// Disc i on spherocylinder j: distance of the disc centre to the segment of j, minus the radii
/// (exact for every configuration: the Minkowski difference is a segment, never crossed).
inline ContactGeometry contact(const Disc& di, const Pose& pose_i, const Spherocylinder& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  const double ri = 0.5 * di.diameter, rj = sj.cap_radius();
  const double Lj = 0.5 * sj.segment_length();
  const Vec2& ej = pose_j.axis;
  const Vec2 uj = perp(ej);
  const Vec2 r = pose_j.centre - pose_i.centre;  // c_j relative to c_i
  const double t = -r.dot(ej);                   // foot of c_i on the axis of j, from c_j
  Vec2 n;
  double d;
  Vec2 wj;  // witness on the segment of j, relative to c_i
  if (std::abs(t) < Lj) {
    // Disc centre over the flank: n = -+u_j exactly.
    const double off = -r.dot(uj);  // side of c_i relative to the axis of j
    const double warm_side = (warm && warm->valid) ? -warm->normal().dot(uj) : 1.0;
    n = -detail::sign_or(off, detail::sign_or(warm_side, 1.0)) * uj;
    d = std::abs(off);
    wj = r + t * ej;
  } else {
    const double tc = t > 0.0 ? Lj : -Lj;
    wj = r + tc * ej;
    d = wj.norm();
    if (d > 0.0) {
      n = wj / d;
    } else if (Lj > 0.0) {
      n = -(tc / Lj) * ej;  // centre exactly on a tip: push along the axis
    } else {
      n = (warm && warm->valid) ? detail::unit_warm_normal(*warm) : Vec2{1.0, 0.0};
    }
  }
  const double s = d - ri - rj;
  const Vec2 cp = 0.5 * wj + (0.5 * (ri - rj)) * n;  // midpoint of c_i + ri n and w_j - rj n
  return detail::finish(pose_i.centre, cp, s, n, ri, detail::cap_or_flank(sj, n, ej), warm);
}

namespace detail {
/// The segment problem of two spherocylinders (r = c_j - c_i).
inline SegmentPair segment_pair(const Spherocylinder& si, const Pose& pose_i,
                                const Spherocylinder& sj, const Pose& pose_j, const Vec2& r,
                                WarmStart* warm) {
  return segment_pair(r, pose_i.axis, 0.5 * si.segment_length(), pose_j.axis,
                      0.5 * sj.segment_length(), warm);
}

/// Spherocylinder-spherocylinder contact from its segment problem sp (r = c_j - c_i).
inline ContactGeometry finish_pair(const Spherocylinder& si, const Pose& pose_i,
                                   const Spherocylinder& sj, const Pose& pose_j, const Vec2& r,
                                   const SegmentPair& sp, WarmStart* warm) {
  const double ri = si.cap_radius(), rj = sj.cap_radius();
  const double Li = 0.5 * si.segment_length(), Lj = 0.5 * sj.segment_length();
  const Vec2 &ei = pose_i.axis, &ej = pose_j.axis;
  const Vec2& n = sp.normal;
  const double s = sp.distance - ri - rj;
  Vec2 cp = 0.5 * (sp.wi + sp.wj) + (0.5 * (ri - rj)) * n;
  cp = flank_blend(cp, n, r, ei, Li, ej, Lj, std::min(si.width(), sj.width()));
  return finish(pose_i.centre, cp, s, n, cap_or_flank(si, n, ei), cap_or_flank(sj, n, ej), warm);
}
}  // namespace detail

/// Spherocylinder-spherocylinder (a = b for either is a disc and works).
inline ContactGeometry contact(const Spherocylinder& si, const Pose& pose_i,
                               const Spherocylinder& sj, const Pose& pose_j,
                               WarmStart* warm = nullptr) {
  const Vec2 r = pose_j.centre - pose_i.centre;
  const detail::SegmentPair sp = detail::segment_pair(si, pose_i, sj, pose_j, r, warm);
  return detail::finish_pair(si, pose_i, sj, pose_j, r, sp, warm);
}

/// contact() for a host that needs overlapping pairs only (contact.hpp): a pair apart stops
/// after the segment problem (no contact point, parallel-flank rule or radii), storing the same
/// warm start. Returns whether g was filled with the contact (s < 0, or s not a number).
inline bool contact_if_overlapping(const Spherocylinder& si, const Pose& pose_i,
                                   const Spherocylinder& sj, const Pose& pose_j, WarmStart* warm,
                                   ContactGeometry& g) {
  const Vec2 r = pose_j.centre - pose_i.centre;
  const detail::SegmentPair sp = detail::segment_pair(si, pose_i, sj, pose_j, r, warm);
  if (sp.distance - si.cap_radius() - sj.cap_radius() >= 0.0) {
    if (warm) warm->store(sp.normal);
    return false;
  }
  g = detail::finish_pair(si, pose_i, sj, pose_j, r, sp, warm);
  return true;
}

}  // namespace shearjam
