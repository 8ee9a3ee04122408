// Random initial placement without overlaps (step 1 of the paper's protocol).
//
// Flowing particles get lengths a uniform in [size_min, size_max] * mean_length, widths
// a / aspect_ratio and orientations uniform in [0, pi); they are inserted one by one at uniform
// random positions between the walls and kept only if they overlap nothing (exact contact test).
// The box is sized so that the inserted particles fill phi_initial of it.
#pragma once

#include <cmath>
#include <policies/boundary/rough_walls.hpp>
#include <random>
#include <shearjam/core/state.hpp>
#include <shearjam/geometry/contact.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace shearjam {

struct PlacementSettings {
  int particles = 100;
  double aspect_ratio = 1.0;       // flowing particles (1 for discs)
  double wall_aspect_ratio = 1.0;  // wall particles (1 for disc walls)
  double size_min = 0.5;           // a / <a>
  double size_max = 1.5;
  double mean_length = 1.0;  // <a>, the length unit
  double phi_initial = 0.5;  // packing fraction of the random placement
  double box_aspect = 1.0;   // L / H
  long max_attempts_per_particle = 100000;
};

template <ShapePolicy Shape, ShapePolicy WallShape>
struct Placement {
  std::vector<Shape> shapes;
  RoughWalls<WallShape> walls;
  state_type state;  // (x, y, theta) per particle, then x_top = 0, y_top = H
  double height = 0.0;
};

template <ShapePolicy Shape, ShapePolicy WallShape, class Rng>
Placement<Shape, WallShape> place_between_walls(const PlacementSettings& s, Rng& rng) {
  if (s.particles < 1) throw std::invalid_argument("particles must be >= 1");
  std::uniform_real_distribution<double> size(s.size_min, s.size_max), angle(0.0, pi),
      unit01(0.0, 1.0);
  Placement<Shape, WallShape> out;
  double area = 0.0;
  for (int k = 0; k < s.particles; ++k) {
    const double a = size(rng) * s.mean_length;
    out.shapes.emplace_back(a, a / s.aspect_ratio);
    area += out.shapes.back().area();
  }
  // Box: L H phi_initial = area of the flowing particles + wall halves (about L <a> <b>-ish);
  // solve with the flowing area first, then correct once for the walls' share.
  double H = std::sqrt(area / (s.phi_initial * s.box_aspect));
  double L = s.box_aspect * H;
  out.walls = RoughWalls<WallShape>::generate(L, s.mean_length, s.wall_aspect_ratio, s.size_min,
                                              s.size_max, rng);
  H = (area + out.walls.area_inside()) / (s.phi_initial * L);
  out.height = H;

  std::vector<Pose> placed;
  placed.reserve(s.particles);
  auto overlaps_wall = [&](const Shape& sh, const Pose& p) {
    for (int side = 0; side < 2; ++side) {
      const auto& layer = side == 0 ? out.walls.bottom : out.walls.top;
      const double y0 = side == 0 ? 0.0 : H;
      for (const auto& w : layer) {
        Pose pw{Vec2{w.x, y0 + w.y}, w.theta};
        double dx = pw.centre.x() - p.centre.x();
        dx -= L * std::nearbyint(dx / L);
        pw.centre.x() = p.centre.x() + dx;
        const double reach = sh.bounding_radius() + w.shape.bounding_radius();
        if (dx * dx + (pw.centre.y() - p.centre.y()) * (pw.centre.y() - p.centre.y()) >=
            reach * reach)
          continue;
        if (contact(sh, p, w.shape, pw).signed_distance < 0.0) return true;
      }
    }
    return false;
  };
  for (int k = 0; k < s.particles; ++k) {
    const Shape& sh = out.shapes[k];
    bool ok = false;
    for (long attempt = 0; attempt < s.max_attempts_per_particle && !ok; ++attempt) {
      Pose p{Vec2{unit01(rng) * L, unit01(rng) * H}, angle(rng)};
      if (overlaps_wall(sh, p)) continue;
      ok = true;
      for (int m = 0; m < k && ok; ++m) {
        Pose q = placed[m];
        double dx = q.centre.x() - p.centre.x();
        dx -= L * std::nearbyint(dx / L);
        const double dy = q.centre.y() - p.centre.y();
        const double reach = sh.bounding_radius() + out.shapes[m].bounding_radius();
        if (dx * dx + dy * dy >= reach * reach) continue;
        q.centre.x() = p.centre.x() + dx;
        if (contact(sh, p, out.shapes[m], q).signed_distance < 0.0) ok = false;
      }
      if (ok) placed.push_back(p);
    }
    if (!ok) {
      std::ostringstream msg;
      msg << "random placement failed after " << s.max_attempts_per_particle
          << " attempts for particle " << k << ": phi_initial = " << s.phi_initial
          << " is too dense for a random placement (use a smaller phi_initial)";
      throw std::invalid_argument(msg.str());
    }
  }
  out.state.reserve(3 * placed.size() + 2);
  for (const Pose& p : placed) {
    out.state.push_back(p.centre.x());
    out.state.push_back(p.centre.y());
    out.state.push_back(p.theta);
  }
  out.state.push_back(0.0);
  out.state.push_back(H);
  return out;
}

}  // namespace shearjam
