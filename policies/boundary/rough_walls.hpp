// Two rough walls made of particles of shape WallShape, periodic in x (length L).
//
// Each wall is one dense layer of randomly oriented particles whose centres lie on the wall's
// reference line; the bottom line is y = 0 and fixed, the top line is y = H and moves as a rigid
// body (its x and y are state variables). The fluid obeys no slip on the reference lines:
// u_f = (gammadot y, 0) with gammadot = u_top / H. Neighbours along a wall touch or overlap
// (make_layer): the layer is impermeable to the flowing particles.
#pragma once

#include <algorithm>
#include <policies/boundary/boundary_concept.hpp>
#include <random>
#include <shearjam/geometry/contact.hpp>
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

  /// Centre distance along x at which two wall particles (orientations as given, centres on
  /// the line) touch: the root of the signed distance s(d), by bisection. s is convex in d (a
  /// maximum of functions affine in d), negative at d = 0 and >= 0 at the sum of the two
  /// extents along x, so the root is unique. For tilted ellipses it is smaller than that sum:
  /// their extreme points along x lie off the line.
  static double touching_distance(const WallParticle& p, const WallParticle& q) {
    const Pose pp(Vec2{0.0, 0.0}, p.theta);
    double lo = 0.0;
    double hi =
        p.shape.support(Vec2{1.0, 0.0}, p.theta) + q.shape.support(Vec2{-1.0, 0.0}, q.theta);
    for (int it = 0; it < 100 && hi - lo > 1e-13 * hi; ++it) {
      const double mid = 0.5 * (lo + hi);
      const ContactGeometry g = contact(p.shape, pp, q.shape, Pose(Vec2{mid, 0.0}, q.theta));
      (g.signed_distance < 0.0 ? lo : hi) = mid;
    }
    return lo;  // touching or overlapping by at most the bisection tolerance: never a gap
  }

  /// One impermeable layer along x of length L. Length a uniform in [size_min, size_max] *
  /// mean_length, width a / aspect_ratio, orientation uniform in [0, pi). Neighbours (the last
  /// and the first across the periodic seam included) are placed at their touching distance,
  /// particles are added until the closed layer is at least L long, and the spacings are then
  /// scaled by L / (that length) <= 1: neighbours touch or overlap (wall particles do not
  /// interact), so no flowing particle can pass between them.
  template <class Rng>
  static std::vector<WallParticle> make_layer(double L, double mean_length, double aspect_ratio,
                                              double size_min, double size_max, Rng& rng) {
    std::uniform_real_distribution<double> size(size_min, size_max), angle(0.0, pi);
    std::vector<WallParticle> layer;
    std::vector<double> spacing;  // spacing[k]: from particle k to k + 1
    double open = 0.0;            // sum of the spacings of the open chain
    auto draw = [&] {
      const double a = size(rng) * mean_length;
      return WallParticle{WallShape(a, a / aspect_ratio), 0.0, 0.0, angle(rng)};
    };
    layer.push_back(draw());
    double closed = 0.0;
    while (true) {
      layer.push_back(draw());
      spacing.push_back(touching_distance(layer[layer.size() - 2], layer.back()));
      open += spacing.back();
      closed = open + touching_distance(layer.back(), layer.front());
      if (closed >= L) break;
    }
    if (layer.size() < 3 && closed > 2.0 * L)
      throw std::invalid_argument("rough walls: the box is too short for a wall layer");
    const double scale = L / closed;  // <= 1
    double xpos = 0.0;
    for (std::size_t k = 0; k < layer.size(); ++k) {
      layer[k].x = xpos;
      if (k + 1 < layer.size()) xpos += spacing[k] * scale;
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
