// The same disc scene composed two ways: the disc variant, and the general (ellipse) variant
// with every particle an ellipse of aspect ratio 1. Used to show that the specialised variant
// gives the same results as the general one while doing less work.
#pragma once

#include "scenes.hpp"

namespace shearjam::testing {

struct TwinScenes {
  using DiscSystem = OverdampedSystem<Disc, Hookean, StokesDrag, RoughWalls<Disc>>;
  using EllipseSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, RoughWalls<Ellipse>>;
  DiscSystem discs;
  EllipseSystem ellipses;
  state_type x0;
};

inline TwinScenes disc_scene_two_ways(int n, double phi0, unsigned seed, Driving driving,
                                      double k = 1e3) {
  std::mt19937_64 rng(seed);
  PlacementSettings ps;
  ps.particles = n;
  ps.phi_initial = phi0;
  auto placed = place_between_walls<Disc, Disc>(ps, rng);
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Disc, StokesDrag> discs;
  Particles<Ellipse, StokesDrag> ellipses;
  for (const auto& d : placed.shapes) {
    discs.add(d, hydro);
    ellipses.add(Ellipse(d.diameter, d.diameter), hydro);
  }
  RoughWalls<Ellipse> walls;
  walls.box_length = placed.walls.box_length;
  for (const auto* layer : {&placed.walls.bottom, &placed.walls.top}) {
    auto& out = layer == &placed.walls.bottom ? walls.bottom : walls.top;
    for (const auto& w : *layer)
      out.push_back({Ellipse(w.shape.diameter, w.shape.diameter), w.x, w.y, w.theta});
  }
  return {TwinScenes::DiscSystem(discs, placed.walls, Hookean({k}), hydro, {}, driving),
          TwinScenes::EllipseSystem(ellipses, walls, Hookean({k}), hydro, {}, driving),
          placed.state};
}

}  // namespace shearjam::testing
