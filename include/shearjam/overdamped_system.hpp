// The right-hand side of the overdamped equations of motion: a host that loops over the
// neighbour list, asks the contact geometry and the contact law for each pair, closes the wall
// driving, and turns forces into velocities through the hydrodynamics policy.
//
// Per flowing particle i (force and torque balance, SI "Model and simulations"):
//   (u_i, omega_i) = Hydro::mobility(F_i, T_i, e_i, u_f(y_i), gammadot),  u_f(y) = (gammadot y, 0)
// with F_i, T_i the sums of the contact forces and their torques (contact point - c_i) x F.
// A contact with overlap delta > 0 pushes j along +n with magnitude Law::force(delta).
// Walls: see driving.hpp for the three closures of the top wall.
#pragma once

#include <algorithm>
#include <cmath>
#include <policies/boundary/boundary_concept.hpp>
#include <policies/contact/contact_law_concept.hpp>
#include <policies/hydro/hydrodynamics_concept.hpp>
#include <shearjam/core/driving.hpp>
#include <shearjam/core/neighbour_list.hpp>
#include <shearjam/core/numerical_error.hpp>
#include <shearjam/core/particles.hpp>
#include <shearjam/core/state.hpp>
#include <shearjam/geometry/contact.hpp>
#include <stdexcept>
#include <vector>

namespace shearjam {

/// What the last right-hand-side evaluation found, for observables and diagnostics.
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

template <ShapePolicy Shape, ContactLawPolicy Law, HydrodynamicsPolicy Hydro,
          BoundaryPolicy Boundary>
  requires ContactPair<Shape, Shape> && ContactPair<Shape, typename Boundary::wall_shape>
class OverdampedSystem {
 public:
  // ---- what this system is made of -----------------------------------------------------------
  using shape_type = Shape;
  using contact_law_type = Law;
  using hydrodynamics_type = Hydro;
  using boundary_type = Boundary;
  using wall_shape_type = typename Boundary::wall_shape;
  using particles_type = Particles<Shape, Hydro>;
  static constexpr bool has_walls = Boundary::has_walls;
  static constexpr bool contact_torques = Shape::has_orientation;

  struct params {
    double eta_f = 1.0;    // fluid viscosity (2D: force time / length)
    double skin = 0.3;     // Verlet skin, length units
    double wall_drag = 0;  // zeta_H of the top wall in y under pressure control (0: automatic)
  };

  OverdampedSystem(particles_type particles, Boundary boundary, Law law, Hydro hydro,
                   params prm, Driving driving)
      : particles_(std::move(particles)),
        boundary_(std::move(boundary)),
        law_(law),
        hydro_(hydro),
        prm_(prm),
        driving_(driving) {
    n_ = static_cast<std::int32_t>(particles_.size());
    if constexpr (has_walls) {
      n_bottom_ = static_cast<std::int32_t>(boundary_.bottom.size());
      n_top_ = static_cast<std::int32_t>(boundary_.top.size());
      if (prm_.wall_drag <= 0.0) {
        // Automatic: the top wall resists motion in y like its particles would in the fluid.
        double z = 0.0;
        for (const auto& w : boundary_.top) z += 3.0 * pi * prm_.eta_f * w.shape.length();
        prm_.wall_drag = z;
      }
    } else if (driving_.control != Control::rate) {
      throw std::invalid_argument("an unbounded boundary supports rate control only");
    }
    const std::size_t bodies = static_cast<std::size_t>(n_ + n_bottom_ + n_top_);
    radius_.resize(bodies);
    for (std::int32_t i = 0; i < n_; ++i) radius_[i] = particles_.shape[i].bounding_radius();
    if constexpr (has_walls) {
      for (std::int32_t w = 0; w < n_bottom_; ++w)
        radius_[n_ + w] = boundary_.bottom[w].shape.bounding_radius();
      for (std::int32_t w = 0; w < n_top_; ++w)
        radius_[n_ + n_bottom_ + w] = boundary_.top[w].shape.bounding_radius();
    }
    body_x_.resize(bodies);
    body_y_.resize(bodies);
    fx_.resize(n_);
    fy_.resize(n_);
    contact_count_.resize(n_);
    torque_.resize(n_);
  }

  // ---- odeint system interface ---------------------------------------------------------------
  void operator()(const state_type& x, state_type& dxdt, double t) { evaluate(x, dxdt, t); }

  std::size_t state_size() const { return 3 * static_cast<std::size_t>(n_) + Boundary::wall_dofs; }
  std::int32_t particle_count() const { return n_; }

  /// Rebuild the neighbour list if any body moved more than skin / 2 since the last build.
  /// Called by the integration driver between steps only. Returns true when it rebuilt.
  bool refresh_neighbours(const state_type& x) {
    body_positions(x);
    if (!neighbours_.needs_rebuild(body_x_, body_y_)) return false;
    neighbours_.build(body_x_, body_y_, radius_, n_, boundary_.length(), prm_.skin, 0.0);
    return true;
  }
  void force_rebuild(const state_type& x) {
    body_positions(x);
    neighbours_.build(body_x_, body_y_, radius_, n_, boundary_.length(), prm_.skin, 0.0);
  }

  /// dx/dt at state x and time t.
  void evaluate(const state_type& x, state_type& dxdt, double t) {
    dxdt.resize(x.size());
    std::fill(fx_.begin(), fx_.end(), 0.0);
    std::fill(fy_.begin(), fy_.end(), 0.0);
    std::fill(torque_.begin(), torque_.end(), 0.0);
    std::fill(contact_count_.begin(), contact_count_.end(), 0);
    EvaluationRecord rec;
    rec.time = t;
    rec.evaluations = record_.evaluations + 1;
    contact_forces(x, rec);

    // Driving closure: the shear rate and the motion of the top wall.
    double gammadot = driving_.shear_rate;
    double height_rate = 0.0;
    double height = 0.0;
    if constexpr (has_walls) {
      height = x[3 * n_ + 1];
      const double L = boundary_.length();
      if (driving_.control == Control::stress) {
        gammadot = (driving_.sigma * L + rec.force_top.x()) / (prm_.eta_f * L);
      } else if (driving_.control == Control::pressure) {
        height_rate = (rec.force_top.y() - driving_.pressure * L) / prm_.wall_drag;
      }
    }
    rec.shear_rate = gammadot;

    for (std::int32_t i = 0; i < n_; ++i) {
      const double yi = x[3 * i + 1];
      const BodyVelocity v = velocity_of(i, x[3 * i + 2], yi, gammadot);
      dxdt[3 * i] = v.velocity.x();
      dxdt[3 * i + 1] = v.velocity.y();
      dxdt[3 * i + 2] = v.omega;
    }
    if constexpr (has_walls) {
      dxdt[3 * n_] = gammadot * height;
      dxdt[3 * n_ + 1] = height_rate;
    }
    check_finite(dxdt, t);
    record_ = rec;
  }

  /// Largest speed of any body relative to the imposed flow, counting rotation at the bounding
  /// radius: max_i |u_i - u_f(y_i)| + |omega_i| R_i, and |dH/dt| of the top wall. Uses the shear
  /// rate of the evaluation that produced dxdt.
  double displacement_rate(const state_type& x, const state_type& dxdt) const {
    const double g = record_.shear_rate;
    double rate = 0.0;
    for (std::int32_t i = 0; i < n_; ++i) {
      const double vx = dxdt[3 * i] - g * x[3 * i + 1], vy = dxdt[3 * i + 1];
      rate = std::max(rate, std::sqrt(vx * vx + vy * vy) + std::abs(dxdt[3 * i + 2]) * radius_[i]);
    }
    if constexpr (has_walls) rate = std::max(rate, std::abs(dxdt[3 * n_ + 1]));
    return rate;
  }

  // ---- access ----------------------------------------------------------------------------------
  const EvaluationRecord& last_evaluation() const { return record_; }
  /// Contacts of each flowing particle at the last evaluation (wall contacts included).
  const std::vector<std::int32_t>& contact_counts() const { return contact_count_; }
  const particles_type& particles() const { return particles_; }
  const Boundary& boundary() const { return boundary_; }
  const Law& contact_law() const { return law_; }
  Law& contact_law() { return law_; }
  const Hydro& hydrodynamics() const { return hydro_; }
  const params& parameters() const { return prm_; }
  const Driving& driving() const { return driving_; }
  void set_driving(const Driving& d) { driving_ = d; }
  const NeighbourList& neighbours() const { return neighbours_; }
  NeighbourList& neighbours() { return neighbours_; }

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
  std::int32_t wall_count() const { return n_bottom_ + n_top_; }
  std::int32_t bottom_wall_count() const { return n_bottom_; }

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

  /// Force and torque balance of particle i; a disc variant skips its orientation entirely.
  BodyVelocity velocity_of(std::int32_t i, double theta, double y, double gammadot) const {
    const Vec2 force{fx_[i], fy_[i]};
    const Vec2 u_f{gammadot * y, 0.0};
    if constexpr (!Shape::has_orientation &&
                  requires { Hydro::template mobility<Shape>(particles_.hydro[i], force, 0.0,
                                                             u_f, u_f, gammadot); }) {
      (void)theta;
      return Hydro::template mobility<Shape>(particles_.hydro[i], force, torque_[i], Vec2{1.0, 0.0},
                                             u_f, gammadot);
    } else {
      return Hydro::mobility(particles_.hydro[i], force, torque_[i], unit(theta), u_f, gammadot);
    }
  }

  template <class SJ>
  void apply_pair(NeighbourPair& pair, const Pose& pose_i, const SJ& sj, Pose pj, double reach,
                  EvaluationRecord& rec, bool wall) {
    const double L = boundary_.length();
    double dx = pj.centre.x() - pose_i.centre.x();
    const double shift = L * std::nearbyint(dx / L);
    dx -= shift;
    const double dy = pj.centre.y() - pose_i.centre.y();
    if (dx * dx + dy * dy >= reach * reach) return;  // bounding circles apart: no contact
    pj.centre.x() -= shift;
    const ContactGeometry g = contact(particles_.shape[pair.i], pose_i, sj, pj, &pair.warm);
    if (g.signed_distance >= 0.0) return;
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
      if constexpr (contact_torques) torque_[j] += cross(g.contact_point - pj.centre, f);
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

  void contact_forces(const state_type& x, EvaluationRecord& rec) {
    for (NeighbourPair& pair : neighbours_.pairs()) {
      const std::int32_t i = pair.i, j = pair.j;
      const Pose pose_i{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]};
      if (j < n_) {
        apply_pair(pair, pose_i, particles_.shape[j], Pose{Vec2{x[3 * j], x[3 * j + 1]}, x[3 * j + 2]},
                   radius_[i] + radius_[j], rec, false);
      } else if constexpr (has_walls) {
        const std::int32_t w = j - n_;
        apply_pair(pair, pose_i, wall_shape(w), wall_pose(x, w), radius_[i] + radius_[j], rec, true);
      }
    }
  }

  void check_finite(const state_type& dxdt, double t) const {
    static constexpr const char* names[3] = {"x velocity", "y velocity", "angular velocity"};
    for (std::size_t k = 0; k < dxdt.size(); ++k) {
      if (std::isfinite(dxdt[k])) continue;
      const std::size_t particle = k / 3;
      if (particle < static_cast<std::size_t>(n_)) {
        const bool force_bad = !std::isfinite(fx_[particle]) || !std::isfinite(fy_[particle]) ||
                               !std::isfinite(torque_[particle]);
        throw NumericalError(static_cast<long>(particle), t, names[k % 3],
                             force_bad ? "contact force or torque is not finite"
                                       : "the state or the mobility is not finite");
      }
      throw NumericalError(-1, t, k == 3 * static_cast<std::size_t>(n_) ? "x velocity" : "H rate",
                           "the wall force balance is not finite");
    }
  }

  particles_type particles_;
  Boundary boundary_;
  Law law_;
  Hydro hydro_;
  params prm_;
  Driving driving_;
  std::int32_t n_ = 0, n_bottom_ = 0, n_top_ = 0;
  NeighbourList neighbours_;
  std::vector<double> radius_, body_x_, body_y_, fx_, fy_, torque_;
  std::vector<std::int32_t> contact_count_;
  EvaluationRecord record_;
};

}  // namespace shearjam
