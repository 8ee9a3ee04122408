// The result of a pair-contact computation, shared by every shape pair.
//
// Sign conventions: the normal n points from body i to body j. The signed distance
//   s = max over unit n of [ n . (c_j - c_i) - h_i(n) - h_j(n) ]
// is the gap when s > 0 and minus the overlap delta (the minimum translation distance) when s < 0.
// point_i = c_i + support point of i in direction n, point_j = c_j + support point of j in
// direction -n; at the optimum point_j - point_i = s n. The contact point is their midpoint.
#pragma once

#include <shearjam/core/vec.hpp>
#include <stdexcept>
#include <string>

namespace shearjam {

struct ContactGeometry {
  double signed_distance = infinity;  // gap (> 0) or minus the overlap (< 0), length units
  Vec2 normal{1.0, 0.0};              // unit vector from i to j
  Vec2 contact_point{0.0, 0.0};       // midpoint of point_i and point_j
  Vec2 point_i{0.0, 0.0};             // surface point of i on the common normal
  Vec2 point_j{0.0, 0.0};             // surface point of j on the common normal
  double radius_i = infinity;         // radius of curvature of i at point_i (+inf on a flat face)
  double radius_j = infinity;         // radius of curvature of j at point_j
  double normal_angle = 0.0;          // atan2 of the normal, the warm start of the next call

  double overlap() const { return signed_distance < 0.0 ? -signed_distance : 0.0; }
};

/// Thrown when a solver cannot certify its answer. Never caught inside the library: a wrong
/// contact is worse than a stopped run.
class ContactGeometryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Optional warm start: the normal angle found for the same pair at the previous evaluation.
struct WarmStart {
  double normal_angle = 0.0;
  bool valid = false;
};

}  // namespace shearjam
