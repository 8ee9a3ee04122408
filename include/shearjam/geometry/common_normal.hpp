// Generic common-normal solver for two convex, centrally symmetric bodies.
//
// With n = (cos phi, sin phi), n' = dn/dphi and r = c_j - c_i, the signed distance is
//   s = max_phi f(phi),   f = n.r - h_i(phi) - h_j(phi)
//   f' = n'.r - h_i' - h_j',   f'' = -n.r - h_i'' - h_j''
// and at the optimum -f'' = s + rho_i + rho_j. The support point of a body in direction n is
// h n + h' n' (so point_j - point_i = s n at the optimum).
//
// Certificate (why a local Newton answer can be trusted): f(phi) is the signed distance of the
// point r from the Minkowski sum K = K_i + K_j along the normal line at its support point. Any
// local maximum with s >= 0 is the nearest point, hence global. K contains a rolling disc of radius
// R = rho_min,i + rho_min,j at every boundary point (Blaschke), so a local maximum with overlap
// -s <= R is also global. Otherwise (deep, crossed or contained overlaps, or a Newton step that
// misbehaves) the global safeguard samples phi and refines every bracketed local maximum.
//
// Non-smooth support (spherocylinders): h = (l/2)|cos psi| + r is the max of two smooth branches
// (the two end caps), so f is the min of smooth branches with concave kinks at the flank normals.
// The candidates are the branch maxima on their own branch and the kinks themselves; at a kink the
// flank point is the projection of the other body's support point onto the flank (clamped), so the
// contact point and torque are continuous.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/shape_concept.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/geometry/contact_geometry.hpp>
#include <sstream>
#include <string>

namespace shearjam::detail {

/// h, h', h'', h''' of one body in the direction n(phi).
struct SupportValue {
  double h = 0.0;
  double dh = 0.0;
  double d2h = 0.0;
  double d3h = 0.0;
  double inv_h = 0.0;  // 1/h where the model computes it (ellipse); unused otherwise
};

/// Bounds for one body over an interval |phi - phi0| <= T: |h''''| <= d4 and radius of curvature
/// <= rho. The default (+inf) means no bound (a kink in the interval, or an unknown model).
struct Bound4 {
  double d4 = infinity;
  double rho = infinity;
};

/// n rotated by d radians (no trig for small steps: Taylor to O(d^7)).
[[gnu::always_inline]] inline Vec2 rotate_by(const Vec2& n, double d) {
  double c, s;
  if (std::abs(d) < 1e-2) {
    // grouped for a short dependency chain; constants as products (x / 6.0 would be a division)
    const double d2 = d * d, d4 = d2 * d2;
    s = d * ((1.0 - d2 * (1.0 / 6.0)) + d4 * (1.0 / 120.0));
    c = (1.0 - 0.5 * d2) + d4 * ((1.0 / 24.0) - d2 * (1.0 / 720.0));
  } else {
    c = std::cos(d);
    s = std::sin(d);
  }
  return {c * n.x() - s * n.y(), s * n.x() + c * n.y()};
}

/// phi wrapped into (-pi, pi].
inline double wrap_angle(double phi) {
  if (phi > pi || phi <= -pi) phi = std::remainder(phi, 2.0 * pi);
  if (phi <= -pi) phi += 2.0 * pi;
  return phi;
}

// ---- support models: the solver's view of a shape (trig-free given n and the body axis) --------
//
// A model has: static constexpr bool smooth; static constexpr bool needs_phi (eval reads the angle
// phi of n, not only n: the solver then tracks phi, otherwise it never computes an angle);
// SupportValue eval(n, phi, side) (side = +1/-1 picks
// the branch right/left of a kink when n is exactly a kink normal, 0 otherwise); double radius(n,
// SupportValue) (radius of curvature at the support point); min_radius_num() / min_radius_den()
// (the smallest radius of curvature as a quotient: the certificate then needs no division);
// double angular_scale() (feature width in phi); double width() (the smallest width); Bound4
// bound4(n, SupportValue at n, T) (bounds on |h''''| and rho over |phi - phi(n)| <= T, for the
// a-posteriori acceptance of a step, CommonNormal::accept); and, when not smooth, the kink
// interface below.

struct DiscModel {
  static constexpr bool smooth = true;
  static constexpr bool needs_phi = false;
  double r;
  DiscModel(const Disc& d, const Pose&) : r(0.5 * d.diameter) {}
  SupportValue eval(const Vec2&, double, int) const { return {r, 0.0, 0.0, 0.0}; }
  double radius(const Vec2&, const SupportValue&) const { return r; }
  double min_radius_num() const { return r; }
  double min_radius_den() const { return 1.0; }
  double angular_scale() const { return 1.0; }
  double size() const { return r; }
  double width() const { return 2.0 * r; }
  Bound4 bound4(const Vec2&, const SupportValue&, double) const { return {0.0, r}; }
};

struct EllipseModel {
  static constexpr bool smooth = true;
  static constexpr bool needs_phi = false;
  double A, B;    // squared semi-axes
  Vec2 e;         // major axis
  double ha, hb;  // the semi-axes: sqrt(A), sqrt(B) exactly (sqrt(fl(x^2)) = |x|), no sqrt
  EllipseModel(const Ellipse& s, const Pose& p)
      : A(0.25 * s.a * s.a), B(0.25 * s.b * s.b), e(p.axis), ha(0.5 * s.a), hb(0.5 * s.b) {}
  // psi = phi - theta: cos psi = n.e, sin psi = e x n; g = h^2 = A cos^2 + B sin^2,
  // g' = 2k cs, g'' = 2k (c^2 - s^2), g''' = -8k cs (k = B - A);
  // h' = g'/2h, h'' = (g''/2 - h'^2)/h, h''' = (g'''/2 - 3 h' h'')/h.
  [[gnu::always_inline]] SupportValue eval(const Vec2& n, double, int) const {
    // 1/h = h / g: the division and the sqrt run side by side; h1^2 = kcs^2 / g and
    // h''' = -h' (4 + 3 h'' / h), so that little waits on 1/h.
    const double c = n.dot(e), s = cross(e, n);
    const double k = B - A, kcs = k * c * s, k2 = k * (c * c - s * s);
    const double g = A * c * c + B * s * s;
    const double h = sqrt_nonnegative(g), ig = 1.0 / g;  // g >= 0 (or NaN)
    const double inv = h * ig;
    const double h1 = kcs * inv;
    const double h2 = (k2 - kcs * kcs * ig) * inv;
    const double h3 = -h1 * (4.0 + 3.0 * (h2 * inv));
    return {h, h1, h2, h3, inv};
  }
  double radius(const Vec2&, const SupportValue& v) const { return A * B / (v.h * v.h * v.h); }
  double min_radius_num() const { return std::min(A, B); }  // min(A, B) / sqrt(max(A, B))
  double min_radius_den() const { return std::max(ha, hb); }
  double angular_scale() const { return std::sqrt(std::min(A, B) / std::max(A, B)); }
  double size() const { return std::max(ha, hb); }
  double width() const { return 2.0 * std::min(ha, hb); }
  /// Bounds on |h''''| and rho over |phi - phi0| <= T from the state v at phi0 (v.inv_h = 1/h).
  /// g = h^2 = (A + B)/2 + (A - B)/2 cos 2psi, so g''' = -4 g', g'''' = -4 g'', |g''| <= 2|k|,
  /// |g'''| <= 4|k|; on the interval |g'| <= G1 = |g'_0| + 2|k|T, |g''| <= G2 = |g''_0| + 4|k|T,
  /// and g >= g_0 (1 - eps) with eps = (|g'_0| + |k|T) T / g_0, so for eps <= 1/2
  /// 1/h <= (1/h_0) / sqrt(1 - eps) <= (1/h_0)(1 + eps) = I. Term by term in
  ///   h'''' = g''''/2h - (3 g''^2 + 4 g' g''')/4h^3 + 9 g'^2 g''/4h^5 - 15 g'^4/16h^7:
  ///   |h''''| <= 2 G2 I + (3/4 G2^2 + 4 G1^2) I^3 + 9/4 G1^2 G2 I^5 + 15/16 G1^4 I^7,
  /// and rho = A B / h^3 <= A B I^3.
  [[gnu::always_inline]] Bound4 bound4(const Vec2& n, const SupportValue& v, double T) const {
    const double c = n.dot(e), s = cross(e, n), k = B - A, akT = std::abs(k) * T;
    const double g1 = std::abs(2.0 * (k * c * s)), g2 = std::abs(2.0 * (k * (c * c - s * s)));
    const double eps = (g1 + akT) * T * (v.inv_h * v.inv_h);
    if (!(eps <= 0.5)) return {};
    const double G1 = g1 + 2.0 * akT, G2 = g2 + 4.0 * akT, G1s = G1 * G1;
    const double I = v.inv_h * (1.0 + eps), I2 = I * I;
    const double d4 =
        I *
        (2.0 * G2 + I2 * (0.75 * (G2 * G2) + G1s * (4.0 + I2 * (2.25 * G2 + 0.9375 * (G1s * I2)))));
    return {d4, A * B * (I * I2)};
  }
};

struct SpherocylinderModel {
  static constexpr bool smooth = false;
  static constexpr bool needs_phi = false;
  double half, r;  // half segment length, cap radius
  Vec2 e;          // axis
  double theta;
  SpherocylinderModel(const Spherocylinder& s, const Pose& p)
      : half(0.5 * (s.a - s.b)), r(0.5 * s.b), e(p.axis), theta(p.theta) {}
  bool has_kinks() const { return half > 0.0; }
  /// Which cap supports direction n: +1 (c + half e) or -1; side breaks the tie on a kink.
  int branch(const Vec2& n, int side) const {
    const double c = n.dot(e);
    if (c > 0.0) return 1;
    if (c < 0.0) return -1;
    const double s = cross(e, n);  // d(cos psi)/dphi = -sin psi
    return side > 0 ? (s > 0.0 ? -1 : 1) : (s > 0.0 ? 1 : -1);
  }
  SupportValue eval(const Vec2& n, double, int side) const {
    const double sg = branch(n, side);
    const double c = n.dot(e), s = cross(e, n);
    return {sg * half * c + r, -sg * half * s, -sg * half * c, sg * half * s};
  }
  /// Exactly on a kink: the solver lands there only by setting n = +-perp(e), so n.e == 0 exactly.
  bool on_kink(const Vec2& n) const { return has_kinks() && n.dot(e) == 0.0; }
  /// Flank (+infinity) under the tolerance shared with Spherocylinder::is_flank_normal.
  double radius(const Vec2& n, const SupportValue&) const {
    return has_kinks() && std::abs(n.dot(e)) <= Spherocylinder::flank_normal_tolerance ? infinity
                                                                                       : r;
  }
  double min_radius_num() const { return r; }
  double min_radius_den() const { return 1.0; }
  double angular_scale() const { return r / (r + half); }
  double size() const { return r + half; }
  double width() const { return 2.0 * r; }
  /// On one cap branch h'''' = h - r = sg half n.e, so |h''''| <= half and rho = r, provided the
  /// interval holds no kink: n(t).e = cos t (n.e) - sin t (e x n) keeps its sign for |t| <= T
  /// when |n.e| (1 - T^2/2) > T |e x n|.
  Bound4 bound4(const Vec2& n, const SupportValue&, double T) const {
    if (!has_kinks()) return {0.0, r};
    const double c = std::abs(n.dot(e)), s = std::abs(cross(e, n));
    if (!(c * (1.0 - 0.5 * T * T) > T * s)) return {};
    return {half, r};
  }
  /// Kink normals +-perp(e) and their angles; returns how many (0 or 2).
  int kinks(double* angles, Vec2* normals) const {
    if (!has_kinks()) return 0;
    normals[0] = perp(e);
    normals[1] = -perp(e);
    angles[0] = theta + 0.5 * pi;
    angles[1] = theta - 0.5 * pi;
    return 2;
  }
  /// True when the rotation n0 -> n1 (less than pi/2) crosses or lands on a kink; m = its normal.
  bool crossing(const Vec2& n0, const Vec2& n1, Vec2& m) const {
    if (!has_kinks()) return false;
    const double c0 = n0.dot(e), c1 = n1.dot(e);
    if (c0 == 0.0) return false;
    if ((c0 > 0.0 && c1 > 0.0) || (c0 < 0.0 && c1 < 0.0)) return false;
    m = perp(e);
    if (m.dot(n0) < 0.0) m = -m;
    return true;
  }
  /// The flank point with outward normal u (u.e == 0) nearest to target.
  Vec2 flank_point(const Vec2& centre, const Vec2& u, const Vec2& target) const {
    const double t = std::clamp((target - centre).dot(e), -half, half);
    return centre + r * u + t * e;
  }
};

/// Any other smooth shape, through its own support_derivatives (uses trig).
template <class S>
struct GenericSmoothModel {
  static constexpr bool smooth = true;
  static constexpr bool needs_phi = true;
  const S* shape;
  double theta;
  GenericSmoothModel(const S& s, const Pose& p) : shape(&s), theta(p.theta) {}
  SupportValue eval(const Vec2&, double phi, int) const {
    const SupportDerivatives d = shape->support_derivatives(phi, theta);
    return {d.h, d.dh, d.d2h, 0.0};  // h''' unknown: Halley falls back to Newton
  }
  double radius(const Vec2& n, const SupportValue&) const {
    return shape->radius_of_curvature(n, theta);
  }
  double min_radius_num() const { return 0.0; }  // no certificate: always safeguarded
  double min_radius_den() const { return 1.0; }
  double angular_scale() const { return shape->width() / shape->length(); }
  double size() const { return shape->bounding_radius(); }
  double width() const { return shape->width(); }
  Bound4 bound4(const Vec2&, const SupportValue&, double) const { return {}; }  // no h''''
};

template <class S>
struct ModelOf {
  using type = GenericSmoothModel<S>;
};
template <>
struct ModelOf<Disc> {
  using type = DiscModel;
};
template <>
struct ModelOf<Ellipse> {
  using type = EllipseModel;
};
template <>
struct ModelOf<Spherocylinder> {
  using type = SpherocylinderModel;
};

// ---- the solver
// ----------------------------------------------------------------------------------

template <class MI, class MJ>
class CommonNormal {
 public:
  struct Eval {
    double phi = 0.0;
    Vec2 n{1.0, 0.0};
    SupportValue si, sj;
    double f = -infinity, f1 = 0.0, f2 = 0.0, f3 = 0.0;
    double f_err = 0.0;  // bound on |f - s| when the last step was accepted by accept(), else 0
  };

  CommonNormal(const MI& mi, const MJ& mj, const Vec2& r) : mi_(mi), mj_(mj), r_(r) {}

  [[gnu::always_inline]] Eval eval(double phi, const Vec2& n, int side) const {
    Eval e;
    e.phi = phi;
    e.n = n;
    e.si = mi_.eval(n, phi, side);
    e.sj = mj_.eval(n, phi, side);
    e.f = n.dot(r_) - e.si.h - e.sj.h;
    e.f1 = perp(n).dot(r_) - e.si.dh - e.sj.dh;
    e.f2 = -n.dot(r_) - e.si.d2h - e.sj.d2h;
    e.f3 = -perp(n).dot(r_) - e.si.d3h - e.sj.d3h;
    return e;
  }

  bool on_kink(const Vec2& n) const {
    bool k = false;
    if constexpr (!MI::smooth) k = k || mi_.on_kink(n);
    if constexpr (!MJ::smooth) k = k || mj_.on_kink(n);
    return k;
  }

  /// Safeguarded Halley/Newton from (phi, n). True when it converged to a local maximum (smooth
  /// or kink). Halley's step (cubic convergence) is accepted once below 1e-6 rad, Newton's once
  /// below 1e-9: the last step is applied by a Taylor update of h (polish), no new evaluation.
  bool local(double phi, Vec2 n, Eval& out) const {
    constexpr double tol_halley = 1e-6, tol_newton = 1e-9, max_step = 0.5, ascent_step = 0.2;
    bool kink = on_kink(n);
    for (int it = 0; it < 40; ++it) {
      Eval p;
      if (kink) {
        const Eval left = eval(phi, n, -1), right = eval(phi, n, +1);
        if (left.f1 >= 0.0 && right.f1 <= 0.0) {
          out = right;
          return true;
        }
        p = right.f1 > 0.0 ? right : left;
      } else {
        p = eval(phi, n, 0);
      }
      double step;
      if (p.f2 < 0.0) {
        // Halley: -2 f' f'' / (2 f''^2 - f' f'''), used while it stays within a factor 2 of
        // Newton's -f'/f'' (one division either way)
        const double f22 = 2.0 * p.f2 * p.f2, den = f22 - p.f1 * p.f3;
        const bool halley = den > 0.5 * f22 && den < 2.0 * f22;
        step = halley ? -2.0 * p.f1 * p.f2 / den : -p.f1 / p.f2;
        if (!kink && std::abs(step) <= (halley ? tol_halley : tol_newton)) {
          out = polish(p, step);
          return true;
        }
      } else if (p.f2 == p.f2 && p.f1 != 0.0) {
        step = std::copysign(ascent_step, p.f1);  // not concave here: plain ascent
      } else {
        return false;  // NaN, or a critical point that is not a maximum
      }
      step = std::clamp(step, -max_step, max_step);
      const Vec2 nn = rotate_by(n, step);
      Vec2 m;
      if (cross_kink(n, nn, m)) {
        if constexpr (needs_phi) phi += std::atan2(cross(n, m), n.dot(m));
        n = m;
        kink = true;
        continue;
      }
      phi += step;
      n = nn;
      kink = false;
    }
    return false;
  }

  /// The warm-started fast path, tried before solve(): one evaluation at the stored normal and
  /// one step d (reversion_step), kept when accept() proves it; else, when |d| < 1e-2, a second
  /// evaluation at the normal turned by d and its step, kept when accept() proves that one; and
  /// in either case only when the result is certified. False sends the call to solve(), which
  /// starts again from the same normal. The stored normal is used as it is when |n|^2 is 1 to 1e-15
  /// (f and its derivatives scale with |n|; the step, the bounds and the certificate are scale-free
  /// to that order), so that the renormalisation is off the dependency chain; a branch (not a
  /// blend) renormalises it when round-off has built up beyond that.
  [[gnu::always_inline]] bool try_warm(const WarmStart* warm, Eval& out) const {
    if constexpr (needs_phi) {
      return false;
    } else {
      if (!(warm && warm->valid)) return false;
      Vec2 n = warm->normal();
      const double sq = n.squaredNorm();
      if (!(std::abs(sq - 1.0) <= 1e-15)) [[unlikely]] {
        // round-off built up over many calls: the Newton step of unit_warm_normal (its error
        // 3/4 (|n|^2 - 1)^2 is below 1e-16 here); anything farther from unit goes to solve()
        if (!(std::abs(sq - 1.0) <= 1e-8)) return false;
        n = unit_warm_normal(*warm);
      }
      if (on_kink(n)) return false;
      Eval p = eval(0.0, n, 0);
      if (!(p.f2 < 0.0)) return false;
      double d = reversion_step(p);
      if (!accept(p, d, p.f_err)) {
        // A second evaluation at the stepped normal (rotate_by's Taylor branch) and its step:
        // the series-reversion step is third order, so a first step of 1e-3 rad leaves ~1e-9.
        if (!(std::abs(d) < 1e-2)) return false;
        const Vec2 n2 = rotate_by(p.n, d);
        if (on_kink(n2)) return false;
        p = eval(0.0, n2, 0);
        if (!(p.f2 < 0.0)) return false;
        d = reversion_step(p);
        if (!accept(p, d, p.f_err)) return false;
      }
      out = polish(p, d);
      return certified(out);
    }
  }

  /// The root of the quadratic Taylor model f' + f'' d + f''' d^2/2 by series reversion from
  /// Newton's u = -f'/f'': d = u - c u^2 + 2 c^2 u^3, c = f'''/2f'' (one division, which can
  /// start as soon as f'' is known). Needs f'' < 0.
  [[gnu::always_inline]] static double reversion_step(const Eval& p) {
    const double q = 1.0 / p.f2, u = -p.f1 * q, cu = 0.5 * p.f3 * q * u;
    return u * (1.0 - cu * (1.0 - 2.0 * cu));
  }

  /// A-posteriori test of a step d from p (off a kink) without a new evaluation. On
  /// I = [phi - T, phi + T], T = 2 (|d| + tol_angle), |f''''| <= M4 = |n.r| + T |n'.r| + the
  /// models' bounds on |h''''| (bound4), so by Taylor with remainder
  ///   f''(t) <= f'' + |f'''| T + M4 T^2/2 = -m   and
  ///   |f'(phi + d)| <= |f' + f'' d + f''' d^2/2| + M4 |d|^3/6 = P.
  /// With m > 0 and P <= m tol_angle, f' has exactly one zero in I, within
  /// tol_angle of phi + d: a strict local maximum. The polish (third-order Taylor of h from phi)
  /// then has |f - s| <= M4 d^4/24 + |f''|_max tol_angle^2/2 and support points within
  /// max d4 (|d|^3/6 + d^4/24) + max rho P/m of the exact ones; these must be below tol_s and
  /// tol_point times the smaller width. f_err (the bound on |f - s|) feeds the certificate.
  /// Round-off in the bounds themselves is of relative order 1e-15.
  [[gnu::always_inline]] bool accept(const Eval& p, double d, double& f_err) const {
    constexpr double tol_angle = 1e-11, tol_s = 1e-13, tol_point = 1e-10, max_d = 1e-2;
    const double D = std::abs(d), T = 2.0 * (D + tol_angle);
    if (!(D <= max_d)) return false;
    const Bound4 bi = mi_.bound4(p.n, p.si, T), bj = mj_.bound4(p.n, p.sj, T);
    const double M4 = std::abs(p.n.dot(r_)) + T * std::abs(perp(p.n).dot(r_)) + bi.d4 + bj.d4;
    const double a3T = std::abs(p.f3) * T, M4T = 0.5 * M4 * T * T;
    const double m = -(p.f2 + a3T + M4T);
    const double D3 = D * D * D * (1.0 / 6.0);
    const double P = std::abs(p.f1 + p.f2 * d + 0.5 * p.f3 * d * d) + M4 * D3;
    if (!(m > 0.0 && P <= tol_angle * m)) return false;
    const double w = std::min(mi_.width(), mj_.width());
    const double M2 = -p.f2 + a3T + M4T;  // |f''| on I
    const double e_f = 0.25 * M4 * D3 * D + 0.5 * M2 * tol_angle * tol_angle;
    // support points: Taylor error of h, h' plus rho times the angle error (<= P/m)
    const double e_h = std::max(bi.d4, bj.d4) * D3 * (1.0 + 0.25 * D);
    if (!(e_f <= tol_s * w && std::max(bi.rho, bj.rho) * P <= (tol_point * w - e_h) * m))
      return false;
    f_err = e_f;
    return true;
  }

  /// A local maximum is certainly the global one when it is a gap or its overlap is at most
  /// (1 - 1e-9)(rho_min,i + rho_min,j) (the quotients num/den multiplied out: no division); an
  /// accepted step's f_err counts against it.
  bool certified(const Eval& e) const {
    const double di = mi_.min_radius_den(), dj = mj_.min_radius_den();
    return (e.f_err - e.f) * (di * dj) <=
           (mi_.min_radius_num() * dj + mj_.min_radius_num() * di) * (1.0 - 1e-9);
  }

  /// Global safeguard: sample phi over the circle (kinks on the grid), refine every bracketed
  /// local maximum and every kink maximum, return the best. Throws when it cannot certify it.
  Eval global() const {
    std::array<double, 4> ka{};
    std::array<Vec2, 4> kn{};
    int nk = 0;
    if constexpr (!MI::smooth) nk += mi_.kinks(ka.data() + nk, kn.data() + nk);
    if constexpr (!MJ::smooth) nk += mj_.kinks(ka.data() + nk, kn.data() + nk);
    for (int k = 0; k < nk; ++k) {
      ka[k] = std::fmod(ka[k], 2.0 * pi);
      if (ka[k] < 0.0) ka[k] += 2.0 * pi;
    }
    // sort (at most 4) and drop exact duplicates (parallel bodies share a kink normal)
    for (int k = 1; k < nk; ++k)
      for (int l = k; l > 0 && ka[l] < ka[l - 1]; --l) {
        std::swap(ka[l], ka[l - 1]);
        std::swap(kn[l], kn[l - 1]);
      }
    {
      int m = 0;
      for (int k = 0; k < nk; ++k)
        if (m == 0 || kn[k] != kn[m - 1]) {
          ka[m] = ka[k];
          kn[m] = kn[k];
          ++m;
        }
      if (m > 1 && kn[m - 1] == kn[0]) --m;
      nk = m;
    }
    const double scale = std::min(mi_.angular_scale(), mj_.angular_scale());
    const int total = std::clamp(static_cast<int>(std::ceil(8.0 * pi / scale)), 32, 4096);

    Eval best;
    double sample_max = -infinity;
    Eval sample_best;
    auto consider = [&](const Eval& e) {
      if (e.f > best.f) best = e;
    };
    auto scan = [&](double a0, double a1, const Vec2& n0, const Vec2& n1, int s0, int s1,
                    Eval& first, Eval& last) {
      const int m = std::max(4, static_cast<int>(std::ceil(total * (a1 - a0) / (2.0 * pi))));
      const double d = (a1 - a0) / m;
      const double cd = std::cos(d), sd = std::sin(d);
      Eval prev = eval(a0, n0, s0);
      first = prev;
      Vec2 n = n0;
      for (int j = 1; j <= m; ++j) {
        n = Vec2{cd * n.x() - sd * n.y(), sd * n.x() + cd * n.y()};
        const bool end = j == m;
        const Eval cur = end ? eval(a1, n1, s1) : eval(a0 + j * d, n, 0);
        if (cur.f > sample_max) {
          sample_max = cur.f;
          sample_best = cur;
        }
        if (prev.f1 > 0.0 && cur.f1 <= 0.0) consider(refine(prev, cur));
        prev = cur;
      }
      if (first.f > sample_max) {
        sample_max = first.f;
        sample_best = first;
      }
      last = prev;
    };
    if (nk == 0) {
      Eval first, last;
      scan(0.0, 2.0 * pi, Vec2{1.0, 0.0}, Vec2{1.0, 0.0}, 0, 0, first, last);
    } else {
      std::array<Eval, 4> firsts, lasts;
      for (int k = 0; k < nk; ++k) {
        const int k1 = (k + 1) % nk;
        const double a1 = k1 == 0 ? ka[0] + 2.0 * pi : ka[k1];
        scan(ka[k], a1, kn[k], kn[k1], +1, -1, firsts[k], lasts[k]);
      }
      for (int k = 0; k < nk; ++k) {
        const Eval& left = lasts[(k + nk - 1) % nk];
        const Eval& right = firsts[k];
        if (left.f1 >= 0.0 && right.f1 <= 0.0) consider(right);
      }
    }
    const double size = mi_.size() + mj_.size() + r_.norm();
    if (!(best.f > -infinity)) {
      // No bracket: f is flat at every sample (concentric discs); any sample is a maximum.
      if (std::abs(sample_best.f1) <= 1e-14 * size && sample_max > -infinity) return sample_best;
      fail("no local maximum found");
    }
    if (!(best.f >= sample_max - 1e-13 * size)) fail("refined maximum below a sample");
    return best;
  }

  /// Warm start if valid, else the centre direction; the global safeguard when not certified.
  /// No trigonometry unless a model needs phi.
  Eval solve(const WarmStart* warm) const {
    Eval e;
    if (warm && warm->valid && std::isfinite(warm->nx) && std::isfinite(warm->ny)) {
      const Vec2 n = unit_warm_normal(*warm);
      if (local(angle_of(n), n, e) && certified(e)) return e;
    } else {
      const double d = r_.norm();
      if (d > 0.0 && std::isfinite(d)) {
        const Vec2 n = r_ / d;
        if (local(angle_of(n), n, e) && certified(e)) return e;
      }
    }
    return global();
  }

  /// Fill a ContactGeometry from the optimum (flank rule on kinks).
  ContactGeometry finish(const Eval& e, const Pose& pi_, const Pose& pj_) const {
    const Vec2 n = e.n, np = perp(n);
    ContactGeometry g;
    g.signed_distance = e.f;
    g.normal = n;
    g.point_i = pi_.centre + e.si.h * n + e.si.dh * np;
    g.point_j = pj_.centre - e.sj.h * n - e.sj.dh * np;
    bool fi = false, fj = false;
    if constexpr (!MI::smooth) fi = mi_.on_kink(n);
    if constexpr (!MJ::smooth) fj = mj_.on_kink(n);
    if constexpr (!MI::smooth && !MJ::smooth) {
      if (fi && fj) {
        // parallel flanks: the midpoint of the overlapping projection
        const double ui = pi_.centre.dot(np), uj = pj_.centre.dot(np);
        const double lo = std::max(ui - mi_.half, uj - mj_.half);
        const double hi = std::min(ui + mi_.half, uj + mj_.half);
        const double u = 0.5 * (lo + hi);
        g.point_i = pi_.centre + mi_.r * n + (u - ui) * np;
        g.point_j = pj_.centre - mj_.r * n + (u - uj) * np;
      }
    }
    if constexpr (!MJ::smooth) {
      if (fj && !fi) g.point_j = mj_.flank_point(pj_.centre, -n, g.point_i);
    }
    if constexpr (!MI::smooth) {
      if (fi && !fj) g.point_i = mi_.flank_point(pi_.centre, n, g.point_j);
    }
    g.contact_point = 0.5 * (g.point_i + g.point_j);
    g.radius_i = mi_.radius(n, e.si);
    g.radius_j = mj_.radius(-n, e.sj);
    if (!std::isfinite(g.signed_distance) || !std::isfinite(g.contact_point.x()) ||
        !std::isfinite(g.contact_point.y()))
      fail("non-finite result");
    return g;
  }

  [[noreturn]] void fail(const char* why) const {
    std::ostringstream os;
    os.precision(17);
    os << "common-normal solver: " << why << " (r = " << r_.x() << ", " << r_.y();
    if constexpr (std::is_same_v<MI, EllipseModel>)
      os << "; ellipse i A=" << mi_.A << " B=" << mi_.B << " axis=" << mi_.e.transpose();
    if constexpr (std::is_same_v<MJ, EllipseModel>)
      os << "; ellipse j A=" << mj_.A << " B=" << mj_.B << " axis=" << mj_.e.transpose();
    if constexpr (std::is_same_v<MJ, SpherocylinderModel>)
      os << "; spherocylinder j half=" << mj_.half << " r=" << mj_.r << " theta=" << mj_.theta;
    if constexpr (std::is_same_v<MI, DiscModel>) os << "; disc i r=" << mi_.r;
    os << ")";
    throw ContactGeometryError(os.str());
  }

 private:
  static constexpr bool needs_phi = MI::needs_phi || MJ::needs_phi;
  /// The angle of n when a model reads it; otherwise the solver's phi is never used (0).
  static double angle_of(const Vec2& n) {
    if constexpr (needs_phi)
      return std::atan2(n.y(), n.x());
    else
      return 0.0;
  }

  bool cross_kink(const Vec2& n0, const Vec2& n1, Vec2& m) const {
    bool any = false;
    if constexpr (!MI::smooth) any = mi_.crossing(n0, n1, m);
    if constexpr (!MJ::smooth) {
      Vec2 mj;
      if (mj_.crossing(n0, n1, mj)) {
        // keep the nearer kink (smaller rotation from n0)
        if (!any || mj.dot(n0) > m.dot(n0)) m = mj;
        any = true;
      }
    }
    return any;
  }

  /// The evaluation moved by a small d, by Taylor expansion to third order in h.
  [[gnu::always_inline]] static Eval polish(Eval p, double d) {
    const double d2 = 0.5 * d * d, d3 = d2 * d * (1.0 / 3.0);
    p.phi += d;
    p.n = rotate_by(p.n, d);
    for (SupportValue* v : {&p.si, &p.sj}) {
      v->h += v->dh * d + v->d2h * d2 + v->d3h * d3;
      v->dh += v->d2h * d + v->d3h * d2;
      v->d2h += v->d3h * d;
    }
    p.f += p.f1 * d + p.f2 * d2 + p.f3 * d3;
    p.f1 = 0.0;
    return p;
  }

  /// Safeguarded Newton on f' = 0 inside [lo, hi], f'(lo) > 0 >= f'(hi), no kink inside.
  Eval refine(const Eval& lo, const Eval& hi) const {
    if (hi.f1 == 0.0 && hi.f2 < 0.0) return hi;
    double a = lo.phi, b = hi.phi;
    double x = 0.5 * (a + b), dx_old = b - a, dx = dx_old;
    for (int it = 0; it < 200; ++it) {
      const Eval e = eval(x, unit(x), 0);
      if (e.f1 == 0.0) return e;
      if (e.f1 > 0.0)
        a = x;
      else
        b = x;
      const double xn = e.f2 < 0.0 ? x - e.f1 / e.f2 : a - 1.0;
      if (xn > a && xn < b && std::abs(xn - x) < 0.5 * std::abs(dx_old)) {
        dx_old = dx;
        dx = xn - x;
        x = xn;
      } else {
        dx_old = dx;
        dx = 0.5 * (a + b) - x;
        x = 0.5 * (a + b);
      }
      if (std::abs(dx) < 1e-12 || b - a < 1e-13) return eval(x, unit(x), 0);
    }
    fail("refinement did not converge");
  }

  MI mi_;
  MJ mj_;
  Vec2 r_;
};

/// The general path: the optimum from the warm start or the centre direction, certified or
/// globally safeguarded. Out of line, so that the fast path's solver never leaves registers.
template <class SI, class SJ>
[[gnu::noinline]] auto common_normal_optimum(const SI& si, const Pose& pi_, const SJ& sj,
                                             const Pose& pj_, const WarmStart* warm) {
  using MI = typename ModelOf<SI>::type;
  using MJ = typename ModelOf<SJ>::type;
  const CommonNormal<MI, MJ> solver(MI(si, pi_), MJ(sj, pj_), pj_.centre - pi_.centre);
  return solver.solve(warm);
}

/// Common-normal contact of any two shapes with support models: the warm-started fast path
/// (CommonNormal::try_warm), else common_normal_optimum; then the contact point and radii.
template <class SI, class SJ>
ContactGeometry common_normal_contact(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj_,
                                      WarmStart* warm) {
  using MI = typename ModelOf<SI>::type;
  using MJ = typename ModelOf<SJ>::type;
  const CommonNormal<MI, MJ> solver(MI(si, pi_), MJ(sj, pj_), pj_.centre - pi_.centre);
  typename CommonNormal<MI, MJ>::Eval e;
  if (!solver.try_warm(warm, e)) e = common_normal_optimum(si, pi_, sj, pj_, warm);
  const ContactGeometry g = solver.finish(e, pi_, pj_);
  if (warm) warm->store_unit(g.normal);
  return g;
}

/// common_normal_contact for a host that needs overlapping pairs only: the same optimum and warm
/// start; a pair apart (s >= 0) returns false before its contact point and radii are made.
template <class SI, class SJ>
bool common_normal_contact_if_overlapping(const SI& si, const Pose& pi_, const SJ& sj,
                                          const Pose& pj_, WarmStart* warm, ContactGeometry& g) {
  using MI = typename ModelOf<SI>::type;
  using MJ = typename ModelOf<SJ>::type;
  const CommonNormal<MI, MJ> solver(MI(si, pi_), MJ(sj, pj_), pj_.centre - pi_.centre);
  typename CommonNormal<MI, MJ>::Eval e;
  if (!solver.try_warm(warm, e)) e = common_normal_optimum(si, pi_, sj, pj_, warm);
  if (e.f >= 0.0) {
    if (warm) warm->store_unit(e.n);
    return false;
  }
  g = solver.finish(e, pi_, pj_);
  if (warm) warm->store_unit(g.normal);
  return true;
}

}  // namespace shearjam::detail
