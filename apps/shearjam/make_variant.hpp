// Builds a Variant entry for one compile-time composition.
#pragma once

#include <policies/contact/hookean.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>

#include "run_realization.hpp"
#include "variants.hpp"

namespace shearjam::app {

template <class Shape, class WallShape, class Law, class Integrator>
Variant make_variant() {
  Variant v;
  v.shape = std::string(Shape::name);
  v.wall_shape = std::string(WallShape::name);
  v.hydrodynamics = "drag";
  v.contact_law = std::string(Law::name);
  v.integrator = std::string(Integrator::name);
  v.type_name = "Simulation<" + v.shape + ", " + v.contact_law + ", stokes_drag, rough_walls<" +
                v.wall_shape + ">, " + v.integrator + ">";
  v.run = [](const RunContext& ctx, int index, RealizationStatus& status) {
    return RealizationRunner<Shape, WallShape, Law, Integrator>(ctx, index, status).run();
  };
  return v;
}

template <class Shape, class WallShape, class... Integrators>
void add_variants(std::vector<Variant>& out) {
  (out.push_back(make_variant<Shape, WallShape, Hookean, Integrators>()), ...);
}

}  // namespace shearjam::app
