// The compiled-in variants: the run command maps a scene's shape, wall shape, hydrodynamics,
// contact law and integrator to one of these pre-instantiated Simulation types. A combination not
// listed here is compiled by the user as a custom variant (examples/custom_variant).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "run_context.hpp"

namespace shearjam::app {

struct Variant {
  std::string shape, wall_shape, hydrodynamics, contact_law, integrator;
  std::string type_name;
  std::function<RealizationResult(const RunContext&, int, RealizationStatus&)> run;
  /// Explicit fixed steppers of the drag-only engine: a user-set dt above dt_limit_tc x t_c is
  /// refused before anything is written (0: no limit), t_c = contact_time_floor(scene).
  double dt_limit_tc = 0.0;
  std::function<double(const Scene&)> contact_time_floor;
};

const std::vector<Variant>& compiled_variants();

/// The variant for a scene, or nullptr; `nearest` then names the closest compiled variant.
const Variant* find_variant(const Scene& scene, std::string& nearest);

// Registration, one function per translation unit (compiled in parallel).
void register_ellipse_variants(std::vector<Variant>&);
void register_disc_variants(std::vector<Variant>&);
void register_other_variants(std::vector<Variant>&);
void register_lubrication_variants(std::vector<Variant>&);

}  // namespace shearjam::app
