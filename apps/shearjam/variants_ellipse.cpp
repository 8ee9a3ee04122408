// The paper's variant: ellipses between ellipse walls, every integrator policy.
#include "make_variant.hpp"

namespace shearjam::app {
void register_ellipse_variants(std::vector<Variant>& out) {
  add_variants<Ellipse, Ellipse, CappedEuler, Euler, RungeKutta4, CashKarp54, Dopri5, Dopri5Dense,
               ImplicitEuler>(out);
}
}  // namespace shearjam::app
