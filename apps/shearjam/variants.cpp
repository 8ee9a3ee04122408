#include "variants.hpp"

namespace shearjam::app {

const std::vector<Variant>& compiled_variants() {
  static const std::vector<Variant> all = [] {
    std::vector<Variant> v;
    register_ellipse_variants(v);
    register_disc_variants(v);
    register_other_variants(v);
    register_lubrication_variants(v);
    return v;
  }();
  return all;
}

namespace {
/// The integrator a variant must answer to (integrator = auto resolved, docs/implicit.md).
std::string integrator_key(const Scene& s) { return s.resolved_integrator(); }
}  // namespace

const Variant* find_variant(const Scene& scene, std::string& nearest) {
  const std::string wall = scene.resolved_wall_shape();
  const Variant* best = nullptr;
  int best_score = -1;
  for (const auto& v : compiled_variants()) {
    const int score = (v.shape == scene.shape) * 8 + (v.wall_shape == wall) * 4 +
                      (v.hydrodynamics == scene.hydrodynamics) * 2 +
                      (v.integrator == integrator_key(scene)) * 1 +
                      (v.contact_law == scene.contact_law) * 16;
    if (score == 31) return &v;
    if (score > best_score) {
      best_score = score;
      best = &v;
    }
  }
  nearest = best ? "shape = " + best->shape + ", wall_shape = " + best->wall_shape +
                       ", hydrodynamics = " + best->hydrodynamics +
                       ", contact_law = " + best->contact_law + ", integrator = " + best->integrator
                 : "none";
  return nullptr;
}

}  // namespace shearjam::app
