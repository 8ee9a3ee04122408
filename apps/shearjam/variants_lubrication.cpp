// Lubricated variants (SI "Effect of lubrication forces", Fig. S3, and the wall-roughness study
// with lubrication): Newtonian dynamics with particle mass at the scene's Stokes number, drag plus
// lubrication, the semi-implicit Euler stepper. It answers to integrator = semi_implicit_euler and
// to the first-order names euler (what the default integrator = auto resolves to with
// lubrication) and capped_euler (the same displacement-capped first-order step, with the drag and
// lubrication resistance implicit), so that hydrodynamics = lubrication is a one-key change of a
// default scene.
#include "make_variant.hpp"

namespace shearjam::app {
namespace {
template <class Shape, class WallShape>
void add_lubricated(std::vector<Variant>& out) {
  out.push_back(make_variant<Shape, WallShape, Hookean, SemiImplicitEuler, Lubrication>());
  for (const char* alias : {"euler", "capped_euler"})
    out.push_back(make_variant<Shape, WallShape, Hookean, SemiImplicitEuler, Lubrication>(alias));
}
}  // namespace

void register_lubrication_variants(std::vector<Variant>& out) {
  add_lubricated<Ellipse, Ellipse>(out);
  add_lubricated<Disc, Disc>(out);
  add_lubricated<Disc, Ellipse>(out);  // ellipse walls, flowing discs
  add_lubricated<Ellipse, Disc>(out);  // disc walls, flowing ellipses
}
}  // namespace shearjam::app
