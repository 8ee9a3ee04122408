// Contacts involving an ellipse: disc-ellipse, ellipse-ellipse, ellipse-spherocylinder.
//
// All three go through the common-normal solver (common_normal.hpp): s = max_phi [n.r - h_i - h_j],
// Newton in phi warm-started from the previous normal angle, certified or globally safeguarded.
// Every field of ContactGeometry is filled: radius_i/radius_j are the radii of curvature at the two
// surface points (an ellipse: A B / h^3 with A, B the squared semi-axes; a spherocylinder: its cap
// radius, +infinity on a flank). *warm is updated with the normal angle found.
#pragma once

#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/geometry/common_normal.hpp>
#include <shearjam/geometry/contact_geometry.hpp>

namespace shearjam {

inline ContactGeometry contact(const Disc& si, const Pose& pose_i, const Ellipse& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  return detail::common_normal_contact(si, pose_i, sj, pose_j, warm);
}

inline ContactGeometry contact(const Ellipse& si, const Pose& pose_i, const Ellipse& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  return detail::common_normal_contact(si, pose_i, sj, pose_j, warm);
}

inline ContactGeometry contact(const Ellipse& si, const Pose& pose_i, const Spherocylinder& sj,
                               const Pose& pose_j, WarmStart* warm = nullptr) {
  return detail::common_normal_contact(si, pose_i, sj, pose_j, warm);
}

/// contact() for hosts that need overlapping pairs only (contact.hpp): a pair apart stops at
/// the optimum of the common-normal problem.
inline bool contact_if_overlapping(const Disc& si, const Pose& pose_i, const Ellipse& sj,
                                   const Pose& pose_j, WarmStart* warm, ContactGeometry& g) {
  return detail::common_normal_contact_if_overlapping(si, pose_i, sj, pose_j, warm, g);
}
inline bool contact_if_overlapping(const Ellipse& si, const Pose& pose_i, const Ellipse& sj,
                                   const Pose& pose_j, WarmStart* warm, ContactGeometry& g) {
  return detail::common_normal_contact_if_overlapping(si, pose_i, sj, pose_j, warm, g);
}
inline bool contact_if_overlapping(const Ellipse& si, const Pose& pose_i, const Spherocylinder& sj,
                                   const Pose& pose_j, WarmStart* warm, ContactGeometry& g) {
  return detail::common_normal_contact_if_overlapping(si, pose_i, sj, pose_j, warm, g);
}

}  // namespace shearjam
