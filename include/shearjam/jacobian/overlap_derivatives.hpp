// First and second derivatives of a pair's overlap with respect to the pair coordinates
//   q = (x_i, y_i, theta_i, x_j, y_j, theta_j),
// for every shape pair, from the support-function form of the contact (contact_geometry.hpp):
//   s(q) = max_phi f(phi, q),  f = n(phi).(c_j - c_i) - h_i(phi - theta_i) - h_j(phi - theta_j),
// n = (cos phi, sin phi), t = dn/dphi = perp(n), delta = -s (the overlap; > 0 in contact).
// (h_j(n) = h_j(-n): the shapes are centrally symmetric, so both bodies are read at phi.)
//
// Free normal (both supports smooth at the optimum phi*): envelope theorem,
//   ds/dq   = f_q                                   (no derivative of phi* needed)
//   d2s/dq2 = f_qq - f_qphi f_phiq / f_phiphi        (one correction term)
// with, in the order of q,
//   f_q     = (-n, h_i', n, h_j'),   f_qphi = (-t, h_i'', t, h_j''),
//   f_qq    = -h_i'' at (theta_i, theta_i), -h_j'' at (theta_j, theta_j), else 0,
//   f_phiphi = -n.r - h_i'' - h_j'' = -(s + rho_i + rho_j) < 0.
// (h' = dh/dphi at phi*; d h(phi - theta)/d theta = -h'.)
//
// Normal locked to a flank (spherocylinders: n exactly normal to the axis of body k, the contact
// on its flat face, the closed-form feature geometry of spherocylinder_pairs.hpp): phi = theta_k
// +- pi/2 moves with the body, h_k = r_k is constant, and s(q) = F(phi(q), q) with
// F = n.r - r_k - h_other(phi - theta_other); by the chain rule, with e = d phi / dq = unit at
// theta_k,
//   ds/dq = F_q + F_phi e,   d2s/dq2 = F_qq + F_qphi e^T + e F_phiq + F_phiphi e e^T.
// This covers end point on flank (segments apart) and crossed segments (the deeper end point
// against the other's axis) alike; cap contacts are the free case on the cap's smooth branch
// (h = L |cos psi| + r, one branch at a time). For exactly parallel flanks (both locked) the
// overlap is not twice differentiable in the relative angle; the derivatives of body i's lock
// with the branch of j that the witness gives are used, and the contact-point blend of
// spherocylinder_pairs.hpp (|relative angle| below about 0.01 rad) makes the torque differ from
// this gradient there.
//
// The support derivatives are taken from n and the bodies' axes where the shapes offer that
// form (support_derivatives_along: cos psi = n.e, sin psi = e x n), so a contact costs no
// atan2 and no sincos; other shapes are read at phi = atan2(n).
//
// Units: lengths for delta; per radian for the angles.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <policies/shape/shape_concept.hpp>
#include <shearjam/geometry/contact_geometry.hpp>

namespace shearjam {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// d delta / dq and d2 delta / dq2 of one pair (q as in the file comment), as
/// overlap_derivatives() fills them (not zeroed before: a clear of 42 doubles per contact, and
/// then a copy, had cost a tenth of that function's time in the paper scene's profile).
struct OverlapDerivatives {
  Vector6d gradient;
  Matrix6d hessian;
};

namespace detail {

/// True when n is normal to a flat face of the body (its normal is then locked to the body).
template <class S>
bool normal_locked_to_flank(const S& s, const Vec2& n, const Pose& p) {
  if constexpr (requires { s.is_flank_normal(n, p.axis); })
    return s.is_flank_normal(n, p.axis);
  else
    return false;
}

/// Support derivatives of body s (pose p) at the normal n: from n and the pose's axis where the
/// shape offers that form (no trigonometry; has_trig_free_support_derivatives), else at the
/// angle phi = atan2(n) with the pose's theta.
template <class S>
SupportDerivatives support_derivatives_at(const S& s, const Vec2& n, const Pose& p) {
  if constexpr (has_trig_free_support_derivatives<S>)
    return s.support_derivatives_along(n, p.axis);
  else
    return s.support_derivatives(std::atan2(n.y(), n.x()), p.theta);
}

}  // namespace detail

/// Derivatives of the overlap of the contact g (from contact(si, pose_i, sj, pose_j)); pose_j is
/// the periodic image the geometry used. Throws ContactGeometryError where the second derivative
/// does not exist (a free normal at a non-strict maximum).
template <ShapePolicy SI, ShapePolicy SJ>
OverlapDerivatives overlap_derivatives(const SI& si, const Pose& pose_i, const SJ& sj,
                                       const Pose& pose_j, const ContactGeometry& g) {
  const Vec2 n = g.normal, t = perp(n);
  const Vec2 r = pose_j.centre - pose_i.centre;
  const bool lock_i = detail::normal_locked_to_flank(si, n, pose_i);
  const bool lock_j = !lock_i && detail::normal_locked_to_flank(sj, n, pose_j);
  // Support values at phi; a locked body contributes its constant cap radius only.
  SupportDerivatives hi = detail::support_derivatives_at(si, n, pose_i);
  SupportDerivatives hj = detail::support_derivatives_at(sj, n, pose_j);
  if (lock_i) hi.dh = hi.d2h = 0.0;
  if (lock_j) hj.dh = hj.d2h = 0.0;
  if constexpr (!SI::has_orientation) hi.dh = hi.d2h = 0.0;
  if constexpr (!SJ::has_orientation) hj.dh = hj.d2h = 0.0;

  Vector6d fq, fqphi;
  fq << -n.x(), -n.y(), hi.dh, n.x(), n.y(), hj.dh;
  fqphi << -t.x(), -t.y(), hi.d2h, t.x(), t.y(), hj.d2h;
  // f_qq: -h_i'' and -h_j'' on the angle diagonals, else 0
  const auto fqq_diagonal = [&](int a, int b) {
    return a != b ? 0.0 : a == 2 ? -hi.d2h : a == 5 ? -hj.d2h : 0.0;
  };
  const double fphi = t.dot(r) - hi.dh - hj.dh;
  const double fphiphi = -n.dot(r) - hi.d2h - hj.d2h;

  OverlapDerivatives d;  // the one result of both branches (returned in place)
  if (lock_i || lock_j) {
    const Matrix6d fqq = Matrix6d::NullaryExpr(
        [&](Eigen::Index a, Eigen::Index b) { return fqq_diagonal(int(a), int(b)); });
    Vector6d e = Vector6d::Zero();
    e(lock_i ? 2 : 5) = 1.0;
    const Vector6d ds = fq + fphi * e;
    const Matrix6d d2s =
        fqq + fqphi * e.transpose() + e * fqphi.transpose() + fphiphi * e * e.transpose();
    d.gradient = -ds;
    d.hessian = -d2s;
    return d;
  }
  if (!(fphiphi < 0.0))
    throw ContactGeometryError(
        "overlap_derivatives: the common normal is not a strict maximum (f'' = " +
        std::to_string(fphiphi) + "): no second derivative");
  // -f_qphi f_phiq / f_phiphi = v v^T with v = f_qphi / sqrt(-f_phiphi): exactly symmetric,
  // and one division per contact instead of 36. The result is -(f_q) and -(f_qq + v v^T),
  // written entry by entry with the same operations (0.0 + v_a v_b off the two angle diagonals:
  // the sum with f_qq's zero, which turns a -0 into +0), without the zeroed 6 x 6 temporaries
  // (OverlapDerivatives).
  const Vector6d v = fqphi * (1.0 / std::sqrt(-fphiphi));
  d.gradient = -fq;
  for (int b = 0; b < 6; ++b)
    for (int a = 0; a < 6; ++a) d.hessian(a, b) = -(fqq_diagonal(a, b) + v(a) * v(b));
  return d;
}

}  // namespace shearjam
