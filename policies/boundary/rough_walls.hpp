// Two rough walls made of particles of shape WallShape, periodic in x (length L).
//
// Each wall is one dense layer of randomly oriented particles whose centres lie on the wall's
// reference line; the bottom line is y = 0 and fixed, the top line is y = H and moves as a rigid
// body (its x and y are state variables). The fluid obeys no slip on the reference lines:
// u_f = (gammadot y, 0) with gammadot = u_top / H. Neighbours along a wall touch: the centre
// spacing is the mean of the two particles' extents along x, rescaled so the layer closes on L.
#pragma once

#include <algorithm>
#include <policies/boundary/boundary_concept.hpp>
#include <random>
#include <stdexcept>
#include <vector>

namespace shearjam {

template <ShapePolicy WallShape>
struct RoughWalls {
  using wall_shape = WallShape;
  static constexpr std::string_view name = "rough_walls";
  static constexpr bool has_walls = true;
  static constexpr int wall_dofs = 2;  // x_top, y_top (= H)

  struct WallParticle {
    WallShape shape;
    double x = 0.0;      // centre relative to the wall reference point
    double y = 0.0;      // offset from the reference line (0 here: centres on the line)
    double theta = 0.0;  // orientation, fixed
  };

  double box_length = 0.0;
  std::vector<WallParticle> bottom;
  std::vector<WallParticle> top;

  double length() const { return box_length; }

  /// One dense layer along x of length L. Length a uniform in [size_min, size_max] * mean_length,
  /// width a / aspect_ratio, orientation uniform in [0, pi).
  template <class Rng>
  static std::vector<WallParticle> make_layer(double L, double mean_length, double aspect_ratio,
                                              double size_min, double size_max, Rng& rng) {
    std::uniform_real_distribution<double> size(size_min, size_max), angle(0.0, pi);
    std::vector<WallParticle> layer;
    std::vector<double> extent;
    double total = 0.0;
    while (true) {
      const double a = size(rng) * mean_length;
      WallParticle p{WallShape(a, a / aspect_ratio), 0.0, 0.0, angle(rng)};
      const double e = 2.0 * p.shape.support(Vec2{1.0, 0.0}, p.theta);
      if (!layer.empty() && total + e > L) {
        // Close the layer: keep this particle only if that brings the total nearer to L.
        if (total + e - L < L - total) {
          layer.push_back(p);
          extent.push_back(e);
          total += e;
        }
        break;
      }
      layer.push_back(p);
      extent.push_back(e);
      total += e;
    }
    if (layer.size() < 2)
      throw std::invalid_argument("rough walls: the box is too short for a wall layer");
    const double scale = L / total;  // < 1 closes small gaps, > 1 opens tiny ones
    double xpos = 0.5 * extent[0] * scale;
    for (std::size_t k = 0; k < layer.size(); ++k) {
      layer[k].x = xpos;
      if (k + 1 < layer.size()) xpos += 0.5 * (extent[k] + extent[k + 1]) * scale;
    }
    return layer;
  }

  template <class Rng>
  static RoughWalls generate(double L, double mean_length, double aspect_ratio, double size_min,
                             double size_max, Rng& rng) {
    RoughWalls w;
    w.box_length = L;
    w.bottom = make_layer(L, mean_length, aspect_ratio, size_min, size_max, rng);
    w.top = make_layer(L, mean_length, aspect_ratio, size_min, size_max, rng);
    return w;
  }

  /// Area of the wall particles that lies between the two reference lines: half of each
  /// particle, by central symmetry about its centre on the line.
  double area_inside() const {
    double s = 0.0;
    for (const auto& p : bottom) s += 0.5 * p.shape.area();
    for (const auto& p : top) s += 0.5 * p.shape.area();
    return s;
  }
};

}  // namespace shearjam
