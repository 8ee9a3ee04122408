// ContactForceField<Shape, ContactLaw, Boundary>: the host that holds the pair loop.
//
// It owns the boundary (wall particles), the contact law and the neighbour list, and for a state
// x computes the contact force F_i, torque T_i and contact count of every flowing particle and
// the total contact force of the particles on each wall. The physics of a pair is
// contact(shape_i, pose_i, shape_j, pose_j) (geometry) and ContactLaw::force(delta) (law):
// a contact with overlap delta > 0 pushes j along +n with f = force(delta), i along -n, and
// exerts the torque (contact point - c) x F on each (no torque work for discs).
//
// Other pairwise effects (lubrication) reuse the same loop through visit_pairs().
#pragma once

#include <algorithm>
#include <cmath>
#include <policies/boundary/boundary_concept.hpp>
#include <policies/contact/contact_law_concept.hpp>
#include <shearjam/core/neighbour_list.hpp>
#include <shearjam/core/state.hpp>
#include <shearjam/geometry/contact.hpp>
#include <vector>

namespace shearjam {

/// What the last evaluation found, for observables and diagnostics.
struct EvaluationRecord {
  double time = 0.0;
  double shear_rate = 0.0;
  Vec2 force_top{0.0, 0.0};     // contact force of the particles on the top wall
  Vec2 force_bottom{0.0, 0.0};  // contact force of the particles on the bottom wall
  long contacts_flowing = 0;    // overlapping flowing-flowing pairs
  long contacts_wall = 0;       // overlapping flowing-wall pairs
  double overlap_sum = 0.0;
  double overlap_max = 0.0;
  long evaluations = 0;
};

template <ShapePolicy Shape, ContactLawPolicy Law, BoundaryPolicy Boundary>
requires ContactPair<Shape, Shape> && ContactPair<Shape, typename Boundary::wall_shape>
class ContactForceField {
 public:
  using wall_shape_type = typename Boundary::wall_shape;
  static constexpr bool has_walls = Boundary::has_walls;
  static constexpr bool contact_torques = Shape::has_orientation;

  ContactForceField(const std::vector<Shape>& shapes, Boundary boundary, Law law, double skin,
                    double margin = 0.0)
      : boundary_(std::move(boundary)), law_(law), skin_(skin), margin_(margin) {
    n_ = static_cast<std::int32_t>(shapes.size());
    if constexpr (has_walls) {
      n_bottom_ = static_cast<std::int32_t>(boundary_.bottom.size());
      n_top_ = static_cast<std::int32_t>(boundary_.top.size());
    }
    const std::size_t bodies = static_cast<std::size_t>(n_ + n_bottom_ + n_top_);
    radius_.resize(bodies);
    for (std::int32_t i = 0; i < n_; ++i) radius_[i] = shapes[i].bounding_radius();
    for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w)
      radius_[n_ + w] = wall_shape(w).bounding_radius();
    body_x_.resize(bodies);
    body_y_.resize(bodies);
    fx_.resize(n_);
    fy_.resize(n_);
    torque_.resize(n_);
    contact_count_.resize(n_);
  }

  // ---- neighbour list ------------------------------------------------------------------------
  /// Rebuild the list if any body moved more than skin / 2 since the last build. Between steps
  /// only, never inside a stepper stage. Returns true when it rebuilt.
  bool refresh_neighbours(const state_type& x) {
    body_positions(x);
    if (!neighbours_.needs_rebuild(body_x_, body_y_)) return false;
    neighbours_.build(body_x_, body_y_, radius_, n_, boundary_.length(), skin_, margin_);
    return true;
  }
  void force_rebuild(const state_type& x) {
    body_positions(x);
    neighbours_.build(body_x_, body_y_, radius_, n_, boundary_.length(), skin_, margin_);
  }

  /// Calls v(pair, pose_i, shape_j, pose_j, wall) for every listed pair whose bounding circles,
  /// grown by `reach_margin`, overlap; pose_j is the periodic image nearest to pose_i.
  template <class Visitor>
  void visit_pairs(const std::vector<Shape>& shapes, const state_type& x, double reach_margin,
                   Visitor&& v) {
    const double L = boundary_.length();
    for (NeighbourPair& pair : neighbours_.pairs()) {
      const std::int32_t i = pair.i, j = pair.j;
      const Pose pose_i{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]};
      auto visit = [&](const auto& shape_j, Pose pose_j, bool wall) {
        double dx = pose_j.centre.x() - pose_i.centre.x();
        const double shift = L * std::nearbyint(dx / L);
        dx -= shift;
        const double dy = pose_j.centre.y() - pose_i.centre.y();
        const double reach = radius_[i] + radius_[j] + reach_margin;
        if (dx * dx + dy * dy >= reach * reach) return;  // bounding circles apart
        pose_j.centre.x() -= shift;
        v(pair, pose_i, shape_j, pose_j, wall);
      };
      if (j < n_) {
        visit(shapes[j], Pose{Vec2{x[3 * j], x[3 * j + 1]}, x[3 * j + 2]}, false);
      } else if constexpr (has_walls) {
        visit(wall_shape(j - n_), wall_pose(x, j - n_), true);
      }
    }
  }

  /// Contact forces, torques and counts at state x; wall totals and statistics into rec.
  void compute(const std::vector<Shape>& shapes, const state_type& x, EvaluationRecord& rec) {
    std::fill(fx_.begin(), fx_.end(), 0.0);
    std::fill(fy_.begin(), fy_.end(), 0.0);
    std::fill(torque_.begin(), torque_.end(), 0.0);
    std::fill(contact_count_.begin(), contact_count_.end(), 0);
    visit_pairs(shapes, x, 0.0,
                [&](NeighbourPair& pair, const Pose& pose_i, const auto& shape_j,
                    const Pose& pose_j, bool wall) {
                  const ContactGeometry g =
                      contact(shapes[pair.i], pose_i, shape_j, pose_j, &pair.warm);
                  if (g.signed_distance >= 0.0) return;
                  apply(pair, g, pose_i, pose_j, wall, rec);
                });
  }

  // ---- access ----------------------------------------------------------------------------------
  const std::vector<double>& fx() const { return fx_; }
  const std::vector<double>& fy() const { return fy_; }
  const std::vector<double>& torque() const { return torque_; }
  const std::vector<std::int32_t>& contact_counts() const { return contact_count_; }
  const std::vector<double>& bounding_radii() const { return radius_; }
  const Boundary& boundary() const { return boundary_; }
  const Law& contact_law() const { return law_; }
  Law& contact_law() { return law_; }
  const NeighbourList& neighbours() const { return neighbours_; }
  NeighbourList& neighbours() { return neighbours_; }
  std::int32_t particle_count() const { return n_; }
  std::int32_t wall_count() const { return n_bottom_ + n_top_; }
  std::int32_t bottom_wall_count() const { return n_bottom_; }

  /// Pose of wall body w (0.. bottom, then top) for a state x.
  Pose wall_pose(const state_type& x, std::int32_t w) const {
    if constexpr (has_walls) {
      if (w < n_bottom_) {
        const auto& p = boundary_.bottom[w];
        return {Vec2{p.x, p.y}, p.theta};
      }
      const auto& p = boundary_.top[w - n_bottom_];
      return {Vec2{x[3 * n_] + p.x, x[3 * n_ + 1] + p.y}, p.theta};
    } else {
      (void)x;
      (void)w;
      return {};
    }
  }
  const wall_shape_type& wall_shape(std::int32_t w) const {
    if constexpr (has_walls) {
      return w < n_bottom_ ? boundary_.bottom[w].shape : boundary_.top[w - n_bottom_].shape;
    } else {
      (void)w;
      static const wall_shape_type none{};
      return none;
    }
  }

 private:
  void body_positions(const state_type& x) {
    for (std::int32_t i = 0; i < n_; ++i) {
      body_x_[i] = x[3 * i];
      body_y_[i] = x[3 * i + 1];
    }
    for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w) {
      const Pose p = wall_pose(x, w);
      body_x_[n_ + w] = p.centre.x();
      body_y_[n_ + w] = p.centre.y();
    }
  }

  void apply(const NeighbourPair& pair, const ContactGeometry& g, const Pose& pose_i,
             const Pose& pose_j, bool wall, EvaluationRecord& rec) {
    const double delta = -g.signed_distance;
    const Vec2 f = law_.force(delta) * g.normal;  // force on j; -f on i
    const std::int32_t i = pair.i;
    fx_[i] -= f.x();
    fy_[i] -= f.y();
    if constexpr (contact_torques) torque_[i] -= cross(g.contact_point - pose_i.centre, f);
    rec.overlap_sum += delta;
    rec.overlap_max = std::max(rec.overlap_max, delta);
    ++contact_count_[i];
    if (!wall) {
      const std::int32_t j = pair.j;
      fx_[j] += f.x();
      fy_[j] += f.y();
      if constexpr (contact_torques) torque_[j] += cross(g.contact_point - pose_j.centre, f);
      ++contact_count_[j];
      ++rec.contacts_flowing;
    } else {
      ++rec.contacts_wall;
      if (pair.j - n_ < n_bottom_)
        rec.force_bottom += f;
      else
        rec.force_top += f;
    }
  }

  Boundary boundary_;
  Law law_;
  double skin_, margin_;
  std::int32_t n_ = 0, n_bottom_ = 0, n_top_ = 0;
  NeighbourList neighbours_;
  std::vector<double> radius_, body_x_, body_y_, fx_, fy_, torque_;
  std::vector<std::int32_t> contact_count_;
};

}  // namespace shearjam
