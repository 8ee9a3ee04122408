// `shearjam info`: the compiled-in variants and policies.
#include <iostream>

#include "commands.hpp"
#include "variants.hpp"

namespace shearjam::app {

int info_command(const std::vector<std::string>& args) {
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {
      std::cout << "Usage: shearjam info\n\nLists the compiled-in simulation variants (shape, wall "
                   "shape, hydrodynamics, contact law, integrator) that `shearjam run` can select "
                   "from a scene.\n";
      return 0;
    }
    std::cerr << "shearjam info: unexpected argument '" << a << "'\n";
    return 2;
  }
  std::cout << "shearjam " << SHEARJAM_VERSION << " (" << git_revision() << ")\n"
            << "policies: shapes disc, ellipse, spherocylinder; contact laws hookean, hertzian "
               "(library); hydrodynamics stokes_drag; boundaries rough_walls, unbounded; "
               "integrators capped_euler, euler, runge_kutta4, runge_kutta_cash_karp54, "
               "runge_kutta_dopri5, runge_kutta_dopri5_dense, implicit_euler (disc and ellipse "
               "variants), semi_implicit_euler (lubrication)\n"
            << "compiled-in variants (" << compiled_variants().size() << "):\n";
  for (const auto& v : compiled_variants()) std::cout << "  " << v.type_name << "\n";
  std::cout << "Other combinations: compile a custom variant, see examples/custom_variant.\n";
  return 0;
}

}  // namespace shearjam::app
