// Benchmark scenes shared by bench/peer_bench.cpp and bench/force_field_bench.cpp.
//
// N flowing particles (length a uniform in [0.5, 1.5], width a / alpha) on a rectangular lattice,
// slightly jittered in angle, between two rough disc walls whose height is chosen so that the
// packing fraction of the flowing particles between the wall lines is phi. Rate control (the top
// wall moves at gammadot H), Stokes drag with eta_f = 1, Hookean contacts of stiffness k. The
// lattice overlaps relax and the flow settles during a warm-up that the benchmarks do not time
// (warm_up_steps).
#pragma once

#include <cmath>
#include <policies/boundary/rough_walls.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <random>
#include <shearjam/simulation.hpp>

namespace shearjam::bench {

struct SceneSettings {
  int particles = 900;
  double aspect = 1.0;  // alpha = a / b (ignored for discs)
  double phi = 0.84;
  double k = 1e3;
  double shear_rate = 0.05;
  double dt = 2e-4;
  int threads = 1;
  unsigned seed = 1;
  Control control = Control::rate;  // stress control: sigma = shear_rate (eta_f = 1)
};

template <class Shape, class Integrator = Euler>
using SceneSimulation = Simulation<Shape, Hookean, StokesDrag, RoughWalls<Disc>, Integrator>;

template <class Shape, class Integrator = Euler>
SceneSimulation<Shape, Integrator> make_scene(const SceneSettings& s,
                                              IntegratorSettings is = IntegratorSettings{}) {
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> size(0.5, 1.5), jitter(-0.1, 0.1);
  const double alpha = Shape::has_orientation ? s.aspect : 1.0;
  std::vector<Shape> shapes;
  double area = 0.0;
  for (int i = 0; i < s.particles; ++i) {
    const double a = size(rng);
    shapes.emplace_back(a, a / alpha);
    area += shapes.back().area();
  }
  // Lattice: cells of aspect alpha (particles aligned with the flow), about as many columns as
  // rows in units of the cell, i.e. a box about alpha times wider than high in lattice cells.
  const int nx = std::max(1, static_cast<int>(std::lround(std::sqrt(s.particles * alpha))));
  const int ny = (s.particles + nx - 1) / nx;
  const double cell_area = area / s.particles / s.phi;
  const double sx = std::sqrt(cell_area * alpha);
  const double L = nx * sx;
  auto walls = RoughWalls<Disc>::generate(L, 1.0, 1.0, 0.5, 1.5, rng);
  const double H = (area / s.phi + walls.area_inside()) / L;
  const double y0 = 0.5, row = (H - 1.0) / ny;
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Shape, StokesDrag> particles;
  state_type x;
  for (int i = 0; i < s.particles; ++i) {
    particles.add(shapes[i], hydro);
    const int cx = i % nx, cy = i / nx;
    x.push_back((cx + 0.5) * sx);
    x.push_back(y0 + (cy + 0.5) * row);
    x.push_back(Shape::has_orientation ? jitter(rng) : 0.0);
  }
  x.push_back(0.0);
  x.push_back(H);
  using System = OverdampedSystem<Shape, Hookean, StokesDrag, RoughWalls<Disc>>;
  typename System::params prm;
  prm.threads = s.threads;
  System sys(std::move(particles), walls, Hookean({s.k}), hydro, prm,
             s.control == Control::stress ? Driving{Control::stress, 0.0, 0.0, s.shear_rate}
                                          : Driving{Control::rate, s.shear_rate, 0.0, 0.0});
  is.dt = s.dt;
  return SceneSimulation<Shape, Integrator>(std::move(sys), std::move(x), is);
}

/// Steps of the untimed warm-up before a scene is timed: a strain of 0.05 whatever N. The
/// lattice turns into a sheared disordered packing over about that strain, and while it does the
/// particles move far from the affine flow, so the neighbour list is rebuilt several times more
/// often than in the steady flow (N = 1e4 discs: every 62 steps in the 250 steps after 200, at
/// most once in the 250 after 2200; docs/performance.md). The earlier warm-up of 2e6 / N steps
/// (at least 200) made the scenes with N >= 1e4 time that transient. bench/peers/run_peers.py
/// gives LAMMPS the same warm-up.
inline constexpr double warm_up_strain = 0.05;
inline int warm_up_steps(const SceneSettings& s) {
  return static_cast<int>(std::lround(warm_up_strain / (s.shear_rate * s.dt)));
}

/// Neighbour pairs per flowing particle, as LAMMPS reports "Ave neighs/atom" for a half list.
template <class Sim>
double pairs_per_particle(const Sim& sim) {
  return static_cast<double>(sim.system().neighbours().pairs().size()) /
         sim.system().particle_count();
}

}  // namespace shearjam::bench
