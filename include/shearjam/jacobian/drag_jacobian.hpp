// The drag side of a backward Euler step of the overdamped equations, per flowing particle,
// written in force form (policies/hydro/stokes_drag.hpp for D, Omega and the Jeffery rate):
//   E_i(q) = D(theta) [ (q - q^n) / h - w(y, theta, gammadot) ] - G_i,   q = (x, y, theta)
//   D = diag(D_t, zeta_Mr),   D_t = zeta_a e e^T + zeta_b e_perp e_perp^T,
//   w = (gammadot y, 0, omega_J(theta)),   omega_J = -(gammadot / 2) (zeta_Ma e_x^2 +
//   zeta_Mb e_y^2) / zeta_Mr,
// with G_i the generalized contact force (F_x, F_y, T). E_i = 0 is exactly D times the velocity
// form (q - q^n)/h - v(q) of the right-hand side v = w + D^-1 G (OverdampedSystem). Its
// derivatives with respect to the particle's own coordinates, at fixed G and gammadot:
//   dE/dq = D / h  +  (dD/dtheta) [(q - q^n)/h - w] e_theta^T  -  D dw/dq,
//   dD_t/dtheta = (zeta_a - zeta_b) (e_perp e^T + e e_perp^T),
//   dw/dy = (gammadot, 0, 0),   dw/dtheta = (0, 0, domega_J/dtheta),
//   domega_J/dtheta = -(gammadot / 2) (zeta_Mb - zeta_Ma) 2 e_x e_y / zeta_Mr,
// and with respect to the shear rate (the stress-control coupling, backward_euler_jacobian.hpp):
//   dE/dgammadot = -D dw/dgammadot,   dw/dgammadot = (y, 0, omega_J / gammadot).
// Only D / h is symmetric; the other two terms are of relative size (strain per step) and
// (non-affine rotation per step), and an implicit step may leave them in the residual.
#pragma once

#include <Eigen/Core>
#include <policies/hydro/stokes_drag.hpp>
#include <shearjam/core/vec.hpp>

namespace shearjam {

/// Everything the Jacobian needs from the drag of one particle at (y, theta) and gammadot.
struct DragTerms {
  Eigen::Matrix3d D = Eigen::Matrix3d::Zero();          // drag matrix
  Eigen::Matrix3d dD_dtheta = Eigen::Matrix3d::Zero();  // its derivative in theta
  Eigen::Vector3d w = Eigen::Vector3d::Zero();          // affine velocity (gammadot y, 0, omega_J)
  Eigen::Vector3d dw_dy = Eigen::Vector3d::Zero();
  Eigen::Vector3d dw_dtheta = Eigen::Vector3d::Zero();
  Eigen::Vector3d dw_dgammadot = Eigen::Vector3d::Zero();
};

inline DragTerms stokes_drag_terms(const StokesDrag::particle_constants& k, double y, const Vec2& e,
                                   double gammadot) {
  DragTerms d;
  const Vec2 u = perp(e);
  d.D.topLeftCorner<2, 2>() = k.zeta_a * e * e.transpose() + k.zeta_b * u * u.transpose();
  d.D(2, 2) = k.zeta_Mr;
  d.dD_dtheta.topLeftCorner<2, 2>() =
      (k.zeta_a - k.zeta_b) * (u * e.transpose() + e * u.transpose());
  // The Jeffery rate and its theta derivative are the drag policy's own (the right-hand side's
  // formulas); omega_J is linear in gammadot, so its gammadot derivative is the rate at 1.
  d.w << gammadot * y, 0.0, StokesDrag::jeffery_rate(k, e, gammadot);
  d.dw_dy << gammadot, 0.0, 0.0;
  d.dw_dtheta << 0.0, 0.0,
      StokesDrag::mobility_theta_derivative(k, Vec2{0.0, 0.0}, e, gammadot).omega;
  d.dw_dgammadot << y, 0.0, StokesDrag::jeffery_rate(k, e, 1.0);
  return d;
}

/// dE/dq of the particle's own coordinates at fixed contact force and shear rate (file comment);
/// dq_h = (q - q^n) / h.
inline Eigen::Matrix3d drag_block(const DragTerms& d, const Eigen::Vector3d& dq_h, double h) {
  Eigen::Matrix3d J = d.D / h;
  J.col(2) += d.dD_dtheta * (dq_h - d.w);
  J.col(1) -= d.D * d.dw_dy;
  J.col(2) -= d.D * d.dw_dtheta;
  return J;
}

}  // namespace shearjam
