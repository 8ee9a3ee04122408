// No walls: a strip periodic in x (length L), unbounded in y, in the imposed affine flow
// u = (gammadot y, 0). For single-particle and dilute checks; rate control only.
#pragma once

#include <policies/boundary/boundary_concept.hpp>
#include <policies/shape/disc.hpp>

namespace shearjam {

struct Unbounded {
  using wall_shape = Disc;  // unused: there are no wall particles
  static constexpr std::string_view name = "unbounded";
  static constexpr bool has_walls = false;
  static constexpr int wall_dofs = 0;

  double box_length = 1e6;

  double length() const { return box_length; }
};

static_assert(BoundaryPolicy<Unbounded>);

}  // namespace shearjam
