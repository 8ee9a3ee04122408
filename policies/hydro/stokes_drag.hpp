// Stokes drag in an imposed shear flow, with Chwang & Wu coefficients (paper SI, "viscous drag").
//
// Particle i: major-axis length a, width b, alpha = a/b, orientation e = (cos theta, sin theta)
// with theta the angle of the major axis from the flow axis x, e_perp = (-sin theta, cos theta);
// fluid u_f(y) = (gammadot y, 0).
//   f_visc   = -3 pi eta_f a [ c_fa ((u - u_f).e) e + c_fb ((u - u_f).e_perp) e_perp ]
//            = -D (u - u_f),   D = 3 pi eta_f a (c_fa e e^T + c_fb e_perp e_perp^T)
//   tau_visc = 4 pi eta_f a b [ (c_Ma e_x^2 + c_Mb e_y^2) Omega - c_Mr omega ]
// Readings of the paper:
// - The paper prints the force prefactor as 3 pi eta_f without a length; it is read as 3 pi eta_f a
//   with a the major-axis length, which is Stokes' 3 pi eta d for a disc of diameter d.
// - e_x, e_y are the lab-frame components of the major axis: e_x = cos theta along the flow,
//   e_y = sin theta across it. The paper's Omega = gammadot/2 is the magnitude of the fluid's
//   rotation; its sign here: in u_x = gammadot y the fluid turns clockwise, so in the
//   counter-clockwise-positive convention Omega = (du_y/dx - du_x/dy)/2 = -gammadot/2.
//   With c_Mb = alpha^2 c_Ma and c_Mr = (c_Ma + c_Mb)/2 a free particle then turns at
//     omega = Omega (c_Ma e_x^2 + c_Mb e_y^2) / c_Mr
//           = -gammadot (alpha^2 sin^2 theta + cos^2 theta) / (alpha^2 + 1),
//   Jeffery's orbit: slowest along the flow (-gammadot/(alpha^2+1)), clockwise (theta decreasing),
//   half turn in a strain pi (alpha + 1/alpha); a disc turns at -gammadot/2.
// - Spherocylinders: Chwang & Wu has no closed form for them; they use the ellipse coefficients of
//   the same a and b (an approximation, stated here once).
// Overdamped motion (force and torque balance, F and T the non-hydrodynamic force and torque):
//   u = u_f + D^-1 F,   D^-1 = (e e^T / c_fa + e_perp e_perp^T / c_fb) / (3 pi eta_f a)
//   omega = omega_Jeffery(theta) + T / (4 pi eta_f a b c_Mr).
// Units: eta_f is a 2D viscosity (force / velocity); lengths and times are the caller's.
#pragma once

#include <Eigen/Core>
#include <cassert>
#include <concepts>
#include <policies/hydro/drag_coefficients.hpp>
#include <policies/hydro/hydrodynamics_concept.hpp>
#include <policies/shape/shape_concept.hpp>
#include <shearjam/core/vec.hpp>
#include <string_view>
#include <type_traits>

namespace shearjam {

class StokesDrag {
 public:
  struct params {
    double eta_f = 1.0;  // fluid viscosity
  };

  static constexpr std::string_view name = "stokes_drag";
  static constexpr bool needs_gap = false;
  static constexpr bool is_velocity_dependent_pairwise = false;

  /// Drag constants of one particle, computed once (dimensional: the paper's prefactors times the
  /// Chwang & Wu coefficients).
  struct particle_constants {
    double zeta_a = 0.0;   // 3 pi eta_f a c_fa: translation along the major axis
    double zeta_b = 0.0;   // 3 pi eta_f a c_fb: translation across it
    double zeta_Ma = 0.0;  // 4 pi eta_f a b c_Ma: vorticity coupling, weight of e_x^2
    double zeta_Mb = 0.0;  // 4 pi eta_f a b c_Mb: vorticity coupling, weight of e_y^2
    double zeta_Mr = 0.0;  // 4 pi eta_f a b c_Mr: rotation
    // Their reciprocals, the mobilities (computed once: the right-hand side multiplies instead
    // of dividing, a division costing several multiplications' time per particle and step).
    double mobility_a = 0.0;  // 1 / zeta_a
    double mobility_b = 0.0;  // 1 / zeta_b
    double mobility_r = 0.0;  // 1 / zeta_Mr
  };

  /// The drag tensors: f_visc = -translational (u - u_f), and the rotational drag zeta_Mr.
  struct DragTensor {
    Eigen::Matrix2d translational;
    double rotational = 0.0;
  };

  StokesDrag() = default;
  explicit StokesDrag(params p) : p_(p) { assert(p.eta_f > 0.0); }

  const params& parameters() const { return p_; }

  /// Constants of a particle of major-axis length a and width b (a >= b > 0).
  particle_constants constants(double a, double b) const {
    assert(b > 0.0 && a >= b);
    return from_coefficients(a, b, drag_coefficients(a / b));
  }

  /// Constants of a shape; a disc gets coefficients exactly 1 without evaluating them.
  template <ShapePolicy S>
  particle_constants constants(const S& shape) const {
    if constexpr (!S::has_orientation) {
      return from_coefficients(shape.length(), shape.length(), DragCoefficients{});
    } else {
      return constants(shape.length(), shape.width());
    }
  }

  /// Angular velocity of the fluid, counter-clockwise positive: -gammadot/2.
  static constexpr double fluid_angular_velocity(double gammadot) { return -0.5 * gammadot; }

  /// Angular velocity of a torque-free particle with orientation e (Jeffery's orbit).
  static double jeffery_rate(const particle_constants& k, const Vec2& e, double gammadot) {
    return fluid_angular_velocity(gammadot) *
           (k.zeta_Ma * e.x() * e.x() + k.zeta_Mb * e.y() * e.y()) * k.mobility_r;
  }

  /// D = zeta_a e e^T + zeta_b e_perp e_perp^T and the rotational drag zeta_Mr.
  static DragTensor drag_tensor(const particle_constants& k, const Vec2& e) {
    const Vec2 n = perp(e);
    return {k.zeta_a * e * e.transpose() + k.zeta_b * n * n.transpose(), k.zeta_Mr};
  }

  /// D^-1 = e e^T / zeta_a + e_perp e_perp^T / zeta_b.
  static Eigen::Matrix2d translational_mobility(const particle_constants& k, const Vec2& e) {
    const Vec2 n = perp(e);
    return k.mobility_a * e * e.transpose() + k.mobility_b * n * n.transpose();
  }

  /// The viscous force on a particle moving at u in the local fluid velocity u_f.
  static Vec2 drag_force(const particle_constants& k, const Vec2& u, const Vec2& e,
                         const Vec2& u_f) {
    const Vec2 w = u - u_f, n = perp(e);
    return -(k.zeta_a * w.dot(e)) * e - (k.zeta_b * w.dot(n)) * n;
  }

  /// The viscous torque on a particle turning at omega (CCW > 0) in shear rate gammadot.
  static double drag_torque(const particle_constants& k, double omega, const Vec2& e,
                            double gammadot) {
    return (k.zeta_Ma * e.x() * e.x() + k.zeta_Mb * e.y() * e.y()) *
               fluid_angular_velocity(gammadot) -
           k.zeta_Mr * omega;
  }

  /// Overdamped mobility: the velocity at which drag balances the force F and torque T.
  /// e: orientation (unit vector of the major axis), u_f: fluid velocity at the particle's centre.
  static BodyVelocity mobility(const particle_constants& k, const Vec2& F, double T, const Vec2& e,
                               const Vec2& u_f, double gammadot) {
    const Vec2 n = perp(e);
    const double along = F.dot(e) * k.mobility_a, across = F.dot(n) * k.mobility_b;
    // Component by component (see the disc case below for why).
    return {Vec2{(u_f.x() + along * e.x()) + across * n.x(),
                 (u_f.y() + along * e.y()) + across * n.y()},
            jeffery_rate(k, e, gammadot) + T * k.mobility_r};
  }

  /// What mobility<S> reads of the constants of a shape without orientation: its two
  /// mobilities, 16 B instead of the 64 B of particle_constants (the overdamped right-hand side
  /// keeps a copy of these per particle and streams it once per evaluation).
  struct isotropic_mobilities {
    double mobility_a = 0.0;  // 1 / zeta_a (= 1 / zeta_b)
    double mobility_r = 0.0;  // 1 / zeta_Mr
  };
  template <ShapePolicy S>
  using mobility_constants =
      std::conditional_t<S::has_orientation, particle_constants, isotropic_mobilities>;
  template <ShapePolicy S>
  static mobility_constants<S> mobility_constants_of(const particle_constants& k) {
    if constexpr (S::has_orientation) {
      return k;
    } else {
      return {k.mobility_a, k.mobility_r};
    }
  }

  /// The same with the shape known at compile time; a disc does no orientation work (its
  /// orientation argument is ignored) and turns at exactly -gammadot/2 + T / zeta_Mr.
  /// (Both multiply by the stored mobilities 1 / zeta: within half an ulp of the quotient.)
  /// k: particle_constants or mobility_constants<S> (the same values, the same operations).
  template <ShapePolicy S, class Constants>
  requires std::same_as<Constants, particle_constants> ||
      std::same_as<Constants, mobility_constants<S>>
  static BodyVelocity mobility(const Constants& k, const Vec2& F, double T, const Vec2& e,
                               const Vec2& u_f, double gammadot) {
    if constexpr (!S::has_orientation) {
      // Component by component: u_f is often built from two scalars just before, and a packed
      // read of it would wait for both stores (a store-forwarding stall per particle).
      return {Vec2{u_f.x() + F.x() * k.mobility_a, u_f.y() + F.y() * k.mobility_a},
              fluid_angular_velocity(gammadot) + T * k.mobility_r};
    } else {
      return mobility(k, F, T, e, u_f, gammadot);
    }
  }

  /// d/dtheta of the mobility's output at fixed lab-frame F, T, u_f and gammadot (for an implicit
  /// integrator's Jacobian):
  ///   d(D^-1 F)/dtheta = (1/zeta_a - 1/zeta_b) [ (e.F) e_perp + (e_perp.F) e ]
  ///   d omega_Jeffery/dtheta = Omega (zeta_Mb - zeta_Ma) 2 e_x e_y / zeta_Mr.
  /// The dependence on position is through u_f only: du/dy = (gammadot, 0).
  static BodyVelocity mobility_theta_derivative(const particle_constants& k, const Vec2& F,
                                                const Vec2& e, double gammadot) {
    const Vec2 n = perp(e);
    const double dm = k.mobility_a - k.mobility_b;
    return {dm * (F.dot(e) * n + F.dot(n) * e), fluid_angular_velocity(gammadot) *
                                                    (k.zeta_Mb - k.zeta_Ma) * 2.0 * e.x() * e.y() *
                                                    k.mobility_r};
  }

 private:
  particle_constants from_coefficients(double a, double b, const DragCoefficients& c) const {
    const double t = 3.0 * pi * p_.eta_f * a;
    const double r = 4.0 * pi * p_.eta_f * a * b;
    particle_constants k{t * c.fa, t * c.fb, r * c.Ma, r * c.Mb, r * c.Mr};
    k.mobility_a = 1.0 / k.zeta_a;
    k.mobility_b = 1.0 / k.zeta_b;
    k.mobility_r = 1.0 / k.zeta_Mr;
    return k;
  }

  params p_{};
};

static_assert(HydrodynamicsPolicy<StokesDrag>);

}  // namespace shearjam
