// Spherocylinders, and the wall-roughness variants of the SI (Fig. S4): ellipse walls with
// flowing discs, disc walls with flowing ellipses.
#include "make_variant.hpp"

namespace shearjam::app {
void register_other_variants(std::vector<Variant>& out) {
  add_variants<Spherocylinder, Spherocylinder, Euler, CappedEuler, Dopri5>(out);
  add_variants<Disc, Ellipse, Euler, CappedEuler, Dopri5, ImplicitEuler>(out);
  add_variants<Ellipse, Disc, Euler, CappedEuler, Dopri5, ImplicitEuler>(out);
}
}  // namespace shearjam::app
