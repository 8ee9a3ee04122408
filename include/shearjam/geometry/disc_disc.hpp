// Disc-disc contact, closed form: s = |c_j - c_i| - (d_i + d_j)/2, n = (c_j - c_i)/|c_j - c_i|.
// Cost: one sqrt, one division; the warm start is only read for concentric discs.
#pragma once

#include <policies/shape/disc.hpp>
#include <shearjam/geometry/contact_geometry.hpp>

namespace shearjam {

inline ContactGeometry contact(const Disc& di, const Pose& pose_i, const Disc& dj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  const Vec2 r = pose_j.centre - pose_i.centre;
  const double dist = r.norm();
  ContactGeometry g;
  const double ri = 0.5 * di.diameter, rj = 0.5 * dj.diameter;
  if (dist > 0.0) {
    g.normal = r / dist;
  } else {
    // Concentric discs: every direction is a common normal; keep the warm start or +x.
    g.normal = (warm && warm->valid) ? detail::unit_warm_normal(*warm) : Vec2{1.0, 0.0};
  }
  g.signed_distance = dist - ri - rj;
  g.point_i = pose_i.centre + ri * g.normal;
  g.point_j = pose_j.centre - rj * g.normal;
  g.contact_point = 0.5 * (g.point_i + g.point_j);
  g.radius_i = ri;
  g.radius_j = rj;
  if (warm) warm->store(g.normal);
  return g;
}

}  // namespace shearjam
