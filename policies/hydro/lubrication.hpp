// Lubrication between near-contacting surfaces, on top of Stokes drag (paper SI, "Effect of
// lubrication forces", after Dong & Trulsson).
//
// For a pair (i, j) with surface gap h > 0 along the common normal n (from i to j), tangent
// t = perp(n), closest points p_i, p_j with radii of curvature rho_i, rho_j, and surface velocities
// V_i = u_i + omega_i x (p_i - c_i), V_j likewise (translation plus rotation), the force on i is
//   f_n = -R_n(h) [(V_i - V_j) . n] n                        squeeze mode
//   f_t = -R_t(h) [(V_i - V_j) . t] t                        shear mode
// and -f on j; each acts at its own closest point, so it also exerts the torque (p - c) x f.
// With the paper's coefficients, d = h + delta_rough and kappa^-1 = 2 rho_i rho_j / (rho_i +
// rho_j):
//   R_n^paper = (3 pi / 8) eta_f kappa^-1 / d
//   R_t^paper = (pi / 2) eta_f ln(kappa^-1 / (2 d))
// (the paper prints V_i - V_i in the squeeze mode; V_i - V_j is meant).
// Choices the paper leaves open (docs/lubrication.md):
// - Outer cutoff h_c (scene key lubrication_cutoff, in sqrt(<ab>)): lubrication acts for
//   0 <= h < h_c only. Each mode is shifted by its value at its own cutoff so that it goes to zero
//   continuously there:
//     R_n(h) = (3 pi / 8) eta_f kappa^-1 [1 / (h + delta) - 1 / (h_c + delta)]
//     R_t(h) = (pi / 2) eta_f ln((h_t + delta) / (h + delta)),  h_t = min(h_c, kappa^-1/2 - delta)
//   h_t is where the paper's log changes sign if that comes before h_c (then the shear mode is the
//   paper's formula unchanged); a pair too sharp for any positive log (kappa^-1 <= 2 delta) has no
//   shear mode. Both coefficients are >= 0, so lubrication only dissipates.
// - Overlapping surfaces (h < 0): no lubrication (the paper's rule). At h = 0 it is finite,
//   because of delta_rough; the jump at h = 0 is the paper's.
// - A flat face (rho = +inf, spherocylinder flank) takes the limit kappa^-1 = 2 rho_other; two
//   flat faces use kappa^-1 = flat_face_length (the caller passes the shorter flank length).
// - Wall particles are rigid parts of their wall: V = the wall's velocity, no rotation.
// The single-particle part (drag and the overdamped mobility) is StokesDrag's, unchanged.
// Units: eta_f is the 2D viscosity of StokesDrag (force time / length^2), R_n and R_t are forces
// per velocity.
#pragma once

#include <algorithm>
#include <cassert>
#include <cmath>
#include <policies/hydro/hydrodynamics_concept.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <shearjam/core/vec.hpp>
#include <string_view>

namespace shearjam {

/// Reduced inverse curvature kappa^-1 = 2 rho_i rho_j / (rho_i + rho_j) (the harmonic mean of the
/// radii), with the limit 2 rho_other when one face is flat and `both_flat` when both are.
inline double reduced_inverse_curvature(double rho_i, double rho_j, double both_flat) {
  const bool flat_i = !std::isfinite(rho_i), flat_j = !std::isfinite(rho_j);
  if (flat_i && flat_j) return both_flat;
  if (flat_i) return 2.0 * rho_j;
  if (flat_j) return 2.0 * rho_i;
  return 2.0 * rho_i * rho_j / (rho_i + rho_j);
}

/// The two resistance coefficients of one pair at one gap (forces per relative velocity).
struct LubricationResistance {
  double squeeze = 0.0;  // R_n: along the normal
  double shear = 0.0;    // R_t: along the tangent

  bool active() const { return squeeze > 0.0 || shear > 0.0; }
};

/// The pair evaluator: gap and curvature -> resistance coefficients (see the header comment).
class LubricationLaw {
 public:
  struct params {
    double eta_f = 1.0;          // fluid viscosity
    double delta_rough = 0.025;  // roughness length (absolute); scene: 0.025 sqrt(<ab>)
    double cutoff = 0.25;        // outer cutoff h_c on the gap (absolute); scene: 0.25 sqrt(<ab>)
  };

  LubricationLaw() = default;
  explicit LubricationLaw(params p)
      : p_(p),
        squeeze_prefactor_(3.0 * pi / 8.0 * p.eta_f),
        shear_prefactor_(0.5 * pi * p.eta_f),
        inverse_cutoff_(1.0 / (p.cutoff + p.delta_rough)) {
    assert(p.eta_f > 0.0 && p.delta_rough > 0.0 && p.cutoff > 0.0);
  }

  const params& parameters() const { return p_; }
  double cutoff() const { return p_.cutoff; }

  /// R_n and R_t at gap h for reduced inverse curvature kappa_inv; zero for h < 0 or h >= h_c.
  LubricationResistance resistance(double h, double kappa_inv) const {
    if (!(h >= 0.0) || h >= p_.cutoff) return {};
    const double d = h + p_.delta_rough;
    LubricationResistance r;
    r.squeeze = squeeze_prefactor_ * kappa_inv * (1.0 / d - inverse_cutoff_);
    const double h_t = std::min(p_.cutoff, 0.5 * kappa_inv - p_.delta_rough);
    if (h < h_t) r.shear = shear_prefactor_ * std::log((h_t + p_.delta_rough) / d);
    return r;
  }

  /// The paper's coefficients without cutoff or shift (for tests and docs): R_n^paper, R_t^paper.
  LubricationResistance paper_resistance(double h, double kappa_inv) const {
    if (!(h >= 0.0)) return {};
    const double d = h + p_.delta_rough;
    return {squeeze_prefactor_ * kappa_inv / d, shear_prefactor_ * std::log(kappa_inv / (2.0 * d))};
  }

  /// Force on i for a relative surface velocity dV = V_i - V_j, normal n (from i to j).
  static Vec2 force_on_i(const LubricationResistance& r, const Vec2& n, const Vec2& dV) {
    const Vec2 t = perp(n);
    return -(r.squeeze * dV.dot(n)) * n - (r.shear * dV.dot(t)) * t;
  }

 private:
  params p_{};
  double squeeze_prefactor_ = 3.0 * pi / 8.0;
  double shear_prefactor_ = 0.5 * pi;
  double inverse_cutoff_ = 1.0 / 0.275;
};

/// The hydrodynamics policy: Stokes drag on each particle plus pairwise lubrication.
class Lubrication {
 public:
  struct params {
    double eta_f = 1.0;
    double delta_rough = 0.025;  // absolute length
    double cutoff = 0.25;        // absolute length
  };
  using particle_constants = StokesDrag::particle_constants;
  using drag_type = StokesDrag;

  static constexpr std::string_view name = "lubrication";
  static constexpr bool needs_gap = true;
  static constexpr bool is_velocity_dependent_pairwise = true;

  Lubrication() : Lubrication(params{}) {}
  explicit Lubrication(params p)
      : p_(p), drag_(StokesDrag::params{p.eta_f}), law_({p.eta_f, p.delta_rough, p.cutoff}) {}

  const params& parameters() const { return p_; }
  const StokesDrag& drag() const { return drag_; }
  const LubricationLaw& law() const { return law_; }

  particle_constants constants(double a, double b) const { return drag_.constants(a, b); }
  template <ShapePolicy S>
  particle_constants constants(const S& shape) const {
    return drag_.constants(shape);
  }

  /// The single-particle overdamped mobility (drag only; lubrication couples particles and is
  /// solved by the host).
  static BodyVelocity mobility(const particle_constants& k, const Vec2& F, double T, const Vec2& e,
                               const Vec2& u_f, double gammadot) {
    return StokesDrag::mobility(k, F, T, e, u_f, gammadot);
  }

 private:
  params p_;
  StokesDrag drag_;
  LubricationLaw law_;
};

static_assert(HydrodynamicsPolicy<Lubrication>);

}  // namespace shearjam
