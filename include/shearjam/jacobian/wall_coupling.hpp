// How the top wall's state entries (x_top, H) enter a backward Euler step, per driving
// (core/driving.hpp), in the force form of the step (drag_jacobian.hpp):
//   stress    x_top free. The wall's balance sigma L + F_top,x - eta_f gammadot L = 0 with
//             dx_top/dt = gammadot H reads zeta_x (x_top - x_top^n)/h = sigma L + F_top,x(z),
//             zeta_x = eta_f L / H: a symmetric diagonal entry zeta_x / h plus the contact
//             stiffness of the wall's particles. Every flowing particle feels gammadot through its
//             affine velocity: dE_i/dz = D_i dw_i/dgammadot dgammadot/dz with
//             dgammadot/dz = dF_top,x/dz / (eta_f L) = -K_{x_top, z} / (eta_f L), a rank-one term
//             u k^T, u_i = D_i dw_i/dgammadot / (eta_f L), k = the x_top row of the stiffness.
//             H is fixed.
//   rate      x_top = x_top^n + h gammadot H and H are prescribed (no unknowns).
//   pressure  H free: zeta_H (H - H^n)/h = F_top,y(z) - P_ext L, zeta_H = the wall drag, symmetric;
//             x_top = x_top^n + h gammadot H follows H (slaved).
// Without walls there are no wall entries and the shear rate is imposed.
#pragma once

#include <cstdint>
#include <shearjam/core/driving.hpp>

namespace shearjam {

struct WallCoupling {
  bool has_walls = false;
  Control control = Control::rate;
  double shear_rate = 0.0;  // imposed gammadot (rate, pressure; unbounded)
  double eta_L = 0.0;       // eta_f L
  double zeta_x = 0.0;      // eta_f L / H (stress)
  double zeta_H = 0.0;      // wall drag in y (pressure)
  std::int32_t particles = 0;

  bool x_top_free() const { return has_walls && control == Control::stress; }
  bool height_free() const { return has_walls && control == Control::pressure; }
};

}  // namespace shearjam
