// The result of a pair-contact computation, shared by every shape pair.
//
// Sign conventions: the normal n points from body i to body j. The signed distance
//   s = max over unit n of [ n . (c_j - c_i) - h_i(n) - h_j(n) ]
// is the gap when s > 0 and minus the overlap delta (the minimum translation distance) when s < 0.
// point_i = c_i + support point of i in direction n, point_j = c_j + support point of j in
// direction -n; at the optimum point_j - point_i = s n. The contact point is their midpoint.
#pragma once

#include <limits>
#include <shearjam/core/vec.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace shearjam {

struct ContactGeometry {
  double signed_distance = infinity;  // gap (> 0) or minus the overlap (< 0), length units
  Vec2 normal{1.0, 0.0};              // unit vector from i to j
  Vec2 contact_point{0.0, 0.0};       // midpoint of point_i and point_j
  Vec2 point_i{0.0, 0.0};             // surface point of i on the common normal
  Vec2 point_j{0.0, 0.0};             // surface point of j on the common normal
  double radius_i = infinity;         // radius of curvature of i at point_i (+inf on a flat face)
  double radius_j = infinity;         // radius of curvature of j at point_j

  double overlap() const { return signed_distance < 0.0 ? -signed_distance : 0.0; }
};

/// Thrown when a solver cannot certify its answer. Never caught inside the library: a wrong
/// contact is worse than a stopped run.
class ContactGeometryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Optional warm start: the unit normal (from i to j) found for the same pair at the previous
/// evaluation. Plain doubles, so the struct stays trivially copyable: the neighbour list stores it
/// and checkpoints write it byte-wise. Readers renormalise it (see detail::unit_warm_normal).
///
/// apart_until caches a separation certificate along this normal (separation_certificate.hpp,
/// apart_deadline): the host that proved the pair apart along it keeps a per-body odometer
/// (path length, units of length), and while the two bodies' odometers sum to less than
/// apart_until the same certificate would prove them apart again. -infinity: nothing cached.
/// Every change of the normal drops it (store(); the SIMD lanes likewise). It sits in what was
/// the padding after `valid` (the struct stays 24 B) and is not part of the simulation's state:
/// NeighbourList::snapshot() clears it, and the host clears it whenever its odometers restart.
namespace detail {
/// n made unit again by one Newton step on |n|^2 = 1 (no sqrt): an error e in |n|^2 becomes
/// 3/4 e^2 plus round-off. The ellipse lanes (detail/ellipse_pair_lanes.ipp) repeat its
/// operations.
inline Vec2 unit_newton_step(const Vec2& n) { return (0.5 * (3.0 - n.squaredNorm())) * n; }
}  // namespace detail

struct WarmStart {
  double nx = 1.0, ny = 0.0;
  bool valid = false;
  static constexpr float nothing_cached = -std::numeric_limits<float>::infinity();
  float apart_until = nothing_cached;

  Vec2 normal() const { return {nx, ny}; }
  void store(const Vec2& n) {
    nx = n.x();
    ny = n.y();
    valid = true;
    apart_until = nothing_cached;
  }
  /// store() of n made unit again (detail::unit_newton_step), so that round-off in |n| does not
  /// build up over the calls that turn the stored normal: the warm paths then find it unit to
  /// 1e-15 and take it as it is.
  void store_unit(const Vec2& n) { store(detail::unit_newton_step(n)); }
};
static_assert(sizeof(WarmStart) == 3 * sizeof(double));
static_assert(std::is_trivially_copyable_v<WarmStart>);

namespace detail {
/// The warm-start normal made unit again (unit_newton_step), as the routines that read it take
/// it, so that round-off cannot accumulate over many warm-started calls.
inline Vec2 unit_warm_normal(const WarmStart& w) { return unit_newton_step(w.normal()); }
}  // namespace detail

}  // namespace shearjam
