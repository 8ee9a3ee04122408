// Pair contact for every pair of shapes, in both argument orders.
//
//   ContactGeometry contact(const SI&, const Pose& pose_i, const SJ&, const Pose& pose_j,
//   WarmStart* = nullptr)
//
// One overload per canonical pair lives in the file named after it; the reversed order is derived
// here by swapping the roles (same signed distance and contact point, opposite normal). The host
// passes c_j already shifted to the periodic image nearest to c_i.
#pragma once

#include <shearjam/geometry/contact_geometry.hpp>
#include <shearjam/geometry/disc_disc.hpp>
#include <shearjam/geometry/ellipse_pairs.hpp>
#include <shearjam/geometry/spherocylinder_pairs.hpp>

namespace shearjam {

/// The same contact seen from j: normal reversed, the two surface points and radii swapped.
inline ContactGeometry swapped(const ContactGeometry& g) {
  ContactGeometry s = g;
  s.normal = -g.normal;
  s.point_i = g.point_j;
  s.point_j = g.point_i;
  s.radius_i = g.radius_j;
  s.radius_j = g.radius_i;
  return s;
}

namespace detail {
inline void flip_warm(WarmStart* w) {
  if (w) {
    w->nx = -w->nx;  // exact: flipping twice restores the stored normal bit for bit
    w->ny = -w->ny;
  }
}
template <class SI, class SJ>
ContactGeometry contact_reversed(const SI& si, const Pose& pose_i, const SJ& sj, const Pose& pose_j,
                                 WarmStart* warm) {
  flip_warm(warm);
  ContactGeometry g = swapped(contact(sj, pose_j, si, pose_i, warm));
  flip_warm(warm);
  return g;
}
}  // namespace detail

inline ContactGeometry contact(const Ellipse& si, const Pose& pose_i, const Disc& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  return detail::contact_reversed(si, pose_i, sj, pose_j, warm);
}
inline ContactGeometry contact(const Spherocylinder& si, const Pose& pose_i, const Disc& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  return detail::contact_reversed(si, pose_i, sj, pose_j, warm);
}
inline ContactGeometry contact(const Spherocylinder& si, const Pose& pose_i, const Ellipse& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  return detail::contact_reversed(si, pose_i, sj, pose_j, warm);
}

/// contact() for hosts that use overlapping pairs only: fills g and returns true unless the pair
/// is apart (signed distance >= 0). A pair type may overload it to skip work for pairs apart
/// (spherocylinder_pairs.hpp); the result for an overlapping pair is contact()'s, bit for bit.
template <class SI, class SJ>
bool contact_if_overlapping(const SI& si, const Pose& pose_i, const SJ& sj, const Pose& pose_j,
                            WarmStart* warm, ContactGeometry& g) {
  g = contact(si, pose_i, sj, pose_j, warm);
  return !(g.signed_distance >= 0.0);
}

namespace detail {
template <class SI, class SJ>
bool contact_if_overlapping_reversed(const SI& si, const Pose& pose_i, const SJ& sj,
                                     const Pose& pose_j, WarmStart* warm, ContactGeometry& g) {
  flip_warm(warm);
  const bool touching = contact_if_overlapping(sj, pose_j, si, pose_i, warm, g);
  flip_warm(warm);
  if (touching) g = swapped(g);
  return touching;
}
}  // namespace detail
inline bool contact_if_overlapping(const Ellipse& si, const Pose& pose_i, const Disc& sj,
                                   const Pose& pose_j, WarmStart* warm, ContactGeometry& g) {
  return detail::contact_if_overlapping_reversed(si, pose_i, sj, pose_j, warm, g);
}
inline bool contact_if_overlapping(const Spherocylinder& si, const Pose& pose_i, const Ellipse& sj,
                                   const Pose& pose_j, WarmStart* warm, ContactGeometry& g) {
  return detail::contact_if_overlapping_reversed(si, pose_i, sj, pose_j, warm, g);
}

/// True when contact(SI, SJ) is defined; lets hosts and tests check a pair at compile time.
template <class SI, class SJ>
concept ContactPair = requires(const SI& si, const SJ& sj, const Pose& p, WarmStart* w) {
  { contact(si, p, sj, p, w) } -> std::same_as<ContactGeometry>;
};

}  // namespace shearjam
