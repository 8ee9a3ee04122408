// Discs between disc walls (alpha = 1), every integrator policy.
#include "make_variant.hpp"

namespace shearjam::app {
void register_disc_variants(std::vector<Variant>& out) {
  add_variants<Disc, Disc, CappedEuler, Euler, RungeKutta4, CashKarp54, Dopri5, Dopri5Dense,
               ImplicitEuler>(out);
}
}  // namespace shearjam::app
