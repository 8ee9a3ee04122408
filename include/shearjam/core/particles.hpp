// The flowing particles of one shape policy: sizes and the per-particle constants of the
// hydrodynamics policy, computed once.
#pragma once

#include <policies/shape/shape_concept.hpp>
#include <vector>

namespace shearjam {

template <ShapePolicy Shape, class Hydro>
struct Particles {
  std::vector<Shape> shape;
  std::vector<typename Hydro::particle_constants> hydro;

  std::size_t size() const { return shape.size(); }
  void add(const Shape& s, const Hydro& h) {
    shape.push_back(s);
    hydro.push_back(h.constants(s.length(), s.width()));
  }
  double total_area() const {
    double area = 0.0;
    for (const auto& s : shape) area += s.area();
    return area;
  }
};

}  // namespace shearjam
