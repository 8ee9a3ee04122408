// A custom variant: flowing spherocylinders with a Hertz-like contact law between disc walls,
// stepped by Dormand-Prince. One line names it; everything else is the library's.
#include <iostream>
#include <policies/boundary/rough_walls.hpp>
#include <policies/contact/hertzian.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <random>
#include <shearjam/observables/observables.hpp>
#include <shearjam/protocol/placement.hpp>
#include <shearjam/simulation.hpp>

using namespace shearjam;

using MyVariant = Simulation<Spherocylinder, Hertzian, StokesDrag, RoughWalls<Disc>, Dopri5>;

int main() {
  std::mt19937_64 rng(7);
  PlacementSettings placement;
  placement.particles = 40;
  placement.aspect_ratio = 2.5;
  placement.wall_aspect_ratio = 1.0;
  placement.phi_initial = 0.35;
  auto placed = place_between_walls<Spherocylinder, Disc>(placement, rng);

  StokesDrag hydro(StokesDrag::params{1.0});
  MyVariant::particles_type particles;
  for (const auto& s : placed.shapes) particles.add(s, hydro);
  MyVariant::system_type system(std::move(particles), placed.walls, Hertzian({1e3}), hydro, {},
                                Driving{Control::pressure, 0.05, 1.0, 0.0});
  MyVariant sim(std::move(system), placed.state, {.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0.0});
  sim.advance_to(20.0);
  const Observables o = measure(sim, {});
  std::cout << "custom variant: t = " << o.t << " phi = " << o.phi << " Z = " << o.Z
            << " pressure_top = " << o.pressure_top << "\n";
  const bool ok = o.phi > placement.phi_initial && o.pressure_top > 0.0;
  std::cout << (ok ? "ok" : "FAILED: the walls did not compress the packing") << "\n";
  return ok ? 0 : 1;
}
