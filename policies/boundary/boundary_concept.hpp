// What a host needs from a boundary policy: the periodic length in x, whether there are walls,
// how many extra state variables the walls carry, and (for walls) the wall particles.
#pragma once

#include <concepts>
#include <policies/shape/shape_concept.hpp>
#include <string_view>

namespace shearjam {

template <class B>
concept BoundaryPolicy = requires(const B& b) {
  typename B::wall_shape;
  requires ShapePolicy<typename B::wall_shape>;
  { B::name } -> std::convertible_to<std::string_view>;
  { B::has_walls } -> std::convertible_to<bool>;
  { B::wall_dofs } -> std::convertible_to<int>;  // extra state variables: 2 (x_top, y_top) or 0
  { b.length() } -> std::convertible_to<double>;
};

}  // namespace shearjam
