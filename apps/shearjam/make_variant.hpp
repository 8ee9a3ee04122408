// Builds a Variant entry for one compile-time composition.
#pragma once

#include <policies/contact/hookean.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/integrator/implicit_euler.hpp>
#include <policies/integrator/semi_implicit_euler.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>

#include "run_realization.hpp"
#include "variants.hpp"

namespace shearjam::app {

/// Hydro = StokesDrag: the overdamped drag-only engine (scene hydrodynamics = drag);
/// Hydro = Lubrication: Newtonian dynamics with lubrication (hydrodynamics = lubrication).
/// `integrator_key` is the scene's integrator name the variant answers to (default: the policy's).
template <class Shape, class WallShape, class Law, class Integrator, class Hydro = StokesDrag>
Variant make_variant(std::string integrator_key = std::string(Integrator::name)) {
  Variant v;
  v.shape = std::string(Shape::name);
  v.wall_shape = std::string(WallShape::name);
  v.hydrodynamics = Hydro::is_velocity_dependent_pairwise ? "lubrication" : "drag";
  v.contact_law = std::string(Law::name);
  v.integrator = std::move(integrator_key);
  v.type_name = "Simulation<" + v.shape + ", " + v.contact_law + ", " + std::string(Hydro::name) +
                ", rough_walls<" + v.wall_shape + ">, " + std::string(Integrator::name);
  if constexpr (Hydro::is_velocity_dependent_pairwise) v.type_name += ", NewtonianSystem";
  v.type_name += ">";
  v.run = [](const RunContext& ctx, int index, RealizationStatus& status) {
    return RealizationRunner<Shape, WallShape, Law, Integrator, Hydro>(ctx, index, status).run();
  };
  if constexpr (!Hydro::is_velocity_dependent_pairwise) {
    // Hard limits of the explicit fixed steps, in units of t_c = min drag / k (the app's automatic
    // dt is 0.2 t_c). One contact between two bodies of drag zeta relaxes its overlap at rate
    // 2 k / zeta = 2 / t_c; explicit Euler multiplies it by (1 - 2 dt / t_c) per step, which
    // grows unless dt < t_c; classical RK4 is stable on the negative real axis up to
    // |lambda dt| = 2.785, i.e. dt < 1.39 t_c. A particle with z contacts is stable only below
    // about 2 t_c / z, so these limits are far above any accurate step (docs/accuracy.md: Euler
    // 0.8 t_c is off in <Z> by 27 SE); steps between are left to the overlap guard of the run.
    if constexpr (std::is_same_v<Integrator, Euler>) v.dt_limit_tc = 1.0;
    if constexpr (std::is_same_v<Integrator, RungeKutta4>) v.dt_limit_tc = 1.39;
    v.contact_time_floor = [](const Scene& s) {
      return RealizationRunner<Shape, WallShape, Law, Integrator, Hydro>::contact_time_floor(s);
    };
  }
  return v;
}

template <class Shape, class WallShape, class... Integrators>
void add_variants(std::vector<Variant>& out) {
  (out.push_back(make_variant<Shape, WallShape, Hookean, Integrators>()), ...);
}

}  // namespace shearjam::app
