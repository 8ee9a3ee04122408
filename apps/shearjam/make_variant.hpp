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
  return v;
}

template <class Shape, class WallShape, class... Integrators>
void add_variants(std::vector<Variant>& out) {
  (out.push_back(make_variant<Shape, WallShape, Hookean, Integrators>()), ...);
}

}  // namespace shearjam::app
