// Small scenes shared by the dynamics tests.
#pragma once

#include <policies/boundary/rough_walls.hpp>
#include <policies/boundary/unbounded.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <random>
#include <shearjam/protocol/placement.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
#include <shearjam/simulation.hpp>

namespace shearjam::testing {

template <class Shape, class WallShape, class Integrator>
using WalledSimulation = Simulation<Shape, Hookean, StokesDrag, RoughWalls<WallShape>, Integrator>;

/// A random placement of n particles between rough walls (box L / H = box_aspect), ready to run.
template <class Shape, class WallShape, class Integrator>
WalledSimulation<Shape, WallShape, Integrator> walled_scene(int n, double aspect, double phi0,
                                                            unsigned seed, Driving driving,
                                                            IntegratorSettings settings,
                                                            double k = 1e3,
                                                            double box_aspect = 1.0) {
  std::mt19937_64 rng(seed);
  PlacementSettings ps;
  ps.particles = n;
  ps.aspect_ratio = Shape::has_orientation ? aspect : 1.0;
  ps.wall_aspect_ratio = WallShape::has_orientation ? aspect : 1.0;
  ps.phi_initial = phi0;
  ps.box_aspect = box_aspect;  // L / H
  auto placed = place_between_walls<Shape, WallShape>(ps, rng);
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Shape, StokesDrag> particles;
  for (const auto& s : placed.shapes) particles.add(s, hydro);
  using System = OverdampedSystem<Shape, Hookean, StokesDrag, RoughWalls<WallShape>>;
  System sys(std::move(particles), placed.walls, Hookean({k}), hydro, typename System::params{},
             driving);
  return WalledSimulation<Shape, WallShape, Integrator>(std::move(sys), placed.state, settings);
}

/// Protocol progress that skips the preparation: `phase` (forward or reversed) starts at the
/// current state and time at stress sigma, with reference_rate as the forward phase's mean rate
/// (the rate of the output rows and of the arrest window). A reversed phase counts its rescaled
/// time from now.
template <class Sim>
ProtocolProgress progress_from_here(const Sim& sim, Phase phase, double sigma,
                                    double reference_rate) {
  ProtocolProgress pr;
  const std::int32_t n = sim.system().particle_count();
  pr.phase = phase;
  pr.sigma = sigma;
  pr.shear_rate = reference_rate;
  pr.reference_rate = reference_rate;
  pr.x_top_origin = sim.state()[3 * n];
  pr.phase_start_time = sim.time();
  if (phase != Phase::forward) pr.reversal_time = sim.time();
  return pr;
}

}  // namespace shearjam::testing
