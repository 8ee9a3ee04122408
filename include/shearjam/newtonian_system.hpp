// Newtonian dynamics with particle mass (paper SI, "Effect of lubrication forces": the lubricated
// runs used Newtonian dynamics at St = rho gammadot sqrt(ab) / eta_f = 2.5e-3).
//
// State (the positions block exactly as the overdamped layout, then the velocities):
//   [x_0, y_0, theta_0, ..., x_{N-1}, y_{N-1}, theta_{N-1}, (x_top, y_top),
//    u_0, v_0, omega_0, ..., u_{N-1}, v_{N-1}, omega_{N-1}]
// so observables written for the overdamped layout read x[3i..3i+2], x[3N], x[3N+1] unchanged.
//
// Per flowing particle i (mass m_i = rho A_i, moment of inertia I_i = rho int r^2 dA), with
// U_i = (u_i, omega_i):
//   m_i du_i/dt     = F_c + F_ext - D_i (u_i - u_f(y_i)) + sum_pairs f_lub
//   I_i domega_i/dt = T_c - zeta_Mr,i (omega_i - omega_Jeffery(theta_i)) + sum_pairs (p - c) x
//   f_lub
// with the contact force and torque of ContactForceField, the Stokes drag of StokesDrag
// (u_f = (gammadot y, 0)) and, when Hydro is Lubrication, the pair forces of LubricationLaw.
// Lubrication is linear in the velocities: f_lub on i = -K (V_i - V_j), K = R_n n n^T + R_t t t^T,
// V the surface velocity at the closest point, so the hydrodynamic forces are -R (U - U_inf) with
// a sparse symmetric positive semi-definite resistance R (plus the drag, positive definite).
//
// Walls (top wall closure): the walls are massless and keep the overdamped force balance of
// OverdampedSystem, now with the lubrication force of the particles on the top wall included,
//   stress:   sigma L + F_x(top) - eta_f gammadot L = 0,   H fixed
//   pressure: zeta_H dH/dt = F_y(top) - P_ext L,          gammadot imposed
// where F(top) = F_contact + sum K (V_i - V_top) is linear in the wall velocity
// V_top = (gammadot H, dH/dt), so the closure stays explicit: for stress control
//   gammadot = (sigma L + F_c,x + sum [K V_i]_x) / (eta_f L + H sum K_xx).
// Why massless: the paper gives the wall no mass, the drag-only runs use this closure, and keeping
// it isolates the effect of lubrication and particle inertia (no wall-mass time scale to choose).
//
// density = 0 is the overdamped limit with lubrication solved exactly: only the semi-implicit
// stepper (policies/integrator/semi_implicit_euler.hpp) integrates it, since it solves
//   (M/h + D + R) U^{n+1} = M/h U^n + F_c + F_ext + D U_inf + R_wall V_wall
// which at M = 0 is the resistance problem R U = F of LF-DEM. The wall velocity is taken from the
// closure at the start of the step (with the state's particle velocities).
#pragma once

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <policies/boundary/boundary_concept.hpp>
#include <policies/contact/contact_law_concept.hpp>
#include <policies/hydro/hydrodynamics_concept.hpp>
#include <policies/hydro/lubrication.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/core/contact_forces.hpp>
#include <shearjam/core/driving.hpp>
#include <shearjam/core/numerical_error.hpp>
#include <shearjam/core/particles.hpp>
#include <shearjam/core/state.hpp>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/simulation.hpp>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace shearjam {

/// int r^2 dA about the centre (the moment of inertia per unit density).
template <ShapePolicy S>
double second_moment_of_area(const S& s) {
  const double a = s.length(), b = s.width();
  if constexpr (std::is_same_v<S, Disc>) {
    return pi * a * a * a * a / 32.0;
  } else if constexpr (std::is_same_v<S, Spherocylinder>) {
    // rectangle l x b plus two half discs of radius r at its ends
    const double l = a - b, r = 0.5 * b;
    return l * b * (l * l + b * b) / 12.0 + pi * r * r * r * r / 2.0 + 4.0 * l * r * r * r / 3.0 +
           pi * r * r * l * l / 4.0;
  } else {
    // ellipse with semi-axes a/2, b/2: A (A^2 + B^2) / 4 ... times pi A B
    const double A = 0.5 * a, B = 0.5 * b;
    return pi * A * B * (A * A + B * B) / 4.0;
  }
}

/// Particle density from the Stokes number St = rho gammadot sqrt(<ab>) / eta_f.
inline double density_from_stokes(double stokes, double eta_f, double gammadot, double sqrt_ab) {
  return stokes * eta_f / (std::abs(gammadot) * sqrt_ab);
}

template <ShapePolicy Shape, ContactLawPolicy Law, HydrodynamicsPolicy Hydro,
          BoundaryPolicy Boundary>
requires ContactPair<Shape, Shape> && ContactPair<Shape, typename Boundary::wall_shape> &&
    std::is_same_v<typename Hydro::particle_constants, StokesDrag::particle_constants>
class NewtonianSystem {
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
  static constexpr bool has_lubrication = Hydro::is_velocity_dependent_pairwise;
  static constexpr bool is_newtonian = true;

  struct params {
    double eta_f = 1.0;    // fluid viscosity
    double skin = 0.3;     // Verlet skin, length units
    double wall_drag = 0;  // zeta_H of the top wall in y under pressure control (0: automatic)
    double density = 0.0;  // particle mass per area; 0: the overdamped limit (semi-implicit only)
  };

  /// One lubricated pair at the last evaluation: body j is a wall body when wall is true.
  struct LubricationLink {
    std::int32_t i = 0, j = 0;
    bool wall = false;
    Vec2 normal{1.0, 0.0};  // from i to j
    Vec2 arm_i{0.0, 0.0};   // p_i - c_i
    Vec2 arm_j{0.0, 0.0};   // p_j - c_j
    LubricationResistance r;
  };

  NewtonianSystem(particles_type particles, Boundary boundary, Law law, Hydro hydro, params prm,
                  Driving driving)
      : particles_(std::move(particles)),
        forces_(particles_.shape, std::move(boundary), law, prm.skin, reach_of(hydro)),
        hydro_(hydro),
        prm_(prm),
        driving_(driving) {
    n_ = static_cast<std::int32_t>(particles_.size());
    if (!(prm_.density >= 0.0)) throw std::invalid_argument("density must be >= 0");
    mass_.resize(n_);
    inertia_.resize(n_);
    for (std::int32_t i = 0; i < n_; ++i) {
      mass_[i] = prm_.density * particles_.shape[i].area();
      inertia_[i] = prm_.density * second_moment_of_area(particles_.shape[i]);
    }
    if constexpr (has_walls) {
      if (prm_.wall_drag <= 0.0) {
        double z = 0.0;
        for (const auto& w : forces_.boundary().top) z += 3.0 * pi * prm_.eta_f * w.shape.length();
        prm_.wall_drag = z;
      }
    } else if (driving_.control != Control::rate) {
      throw std::invalid_argument("an unbounded boundary supports rate control only");
    }
  }

  // ---- layout ----------------------------------------------------------------------------------
  std::size_t position_size() const {
    return 3 * static_cast<std::size_t>(n_) + Boundary::wall_dofs;
  }
  std::size_t state_size() const { return position_size() + 3 * static_cast<std::size_t>(n_); }
  std::int32_t particle_count() const { return n_; }
  bool overdamped_limit() const { return prm_.density == 0.0; }

  /// The initial state for positions x_pos (overdamped layout): velocities of the affine flow
  /// u_f(y) = (gammadot y, 0) and omega = -gammadot / 2 at the driving's shear rate.
  state_type initial_state(const state_type& x_pos) const {
    state_type x = x_pos;
    x.resize(state_size(), 0.0);
    const std::size_t v0 = position_size();
    const double g = driving_.control == Control::stress ? 0.0 : driving_.shear_rate;
    for (std::int32_t i = 0; i < n_; ++i) {
      x[v0 + 3 * i] = g * x_pos[3 * i + 1];
      x[v0 + 3 * i + 2] = StokesDrag::fluid_angular_velocity(g);
    }
    return x;
  }

  // ---- odeint system interface ---------------------------------------------------------------
  void operator()(const state_type& x, state_type& dxdt, double t) {
    if (overdamped_limit())
      throw std::logic_error(
          "NewtonianSystem with density 0 (overdamped limit) needs the semi-implicit stepper");
    evaluate(x, dxdt, t);
  }

  /// The state is checked before a rebuild reads it; a step without a rebuild leaves the check
  /// to the next evaluation (which makes it before any geometry).
  bool refresh_neighbours(const state_type& x) {
    if (!forces_.needs_rebuild(x)) return false;
    force_rebuild(x);
    return true;
  }
  void force_rebuild(const state_type& x) {
    check_state(x, record_.time);
    forces_.force_rebuild(x);
  }

  /// dx/dt at state x: position rates are the state's velocities, accelerations from the forces
  /// (zero in the overdamped limit, where there are none to take).
  void evaluate(const state_type& x, state_type& dxdt, double t) {
    dxdt.resize(x.size());
    EvaluationRecord rec;
    begin_evaluation(x, t, rec);
    const std::size_t v0 = position_size();
    const WallMotion wall = wall_motion(x, rec);
    rec.shear_rate = wall.gammadot;
    // forces: contact, external, drag, lubrication
    std::vector<double>& fx = fx_;
    std::vector<double>& fy = fy_;
    std::vector<double>& tq = tq_;
    for (std::int32_t i = 0; i < n_; ++i) {
      const Vec2 u{x[v0 + 3 * i], x[v0 + 3 * i + 1]};
      const double omega = x[v0 + 3 * i + 2];
      const Vec2 e = orientation(x, i);
      const Vec2 u_f{wall.gammadot * x[3 * i + 1], 0.0};
      const auto& k = particles_.hydro[i];
      const Vec2 f = Vec2{forces_.fx()[i], forces_.fy()[i]} + external(i) +
                     StokesDrag::drag_force(k, u, e, u_f);
      fx[i] = f.x();
      fy[i] = f.y();
      tq[i] = forces_.torque()[i] + StokesDrag::drag_torque(k, omega, e, wall.gammadot);
    }
    if constexpr (has_lubrication) {
      for (const auto& l : links_) {
        const Vec2 vi = surface_velocity(x, l.i, l.arm_i);
        const Vec2 vj = l.wall ? wall_velocity(l.j, wall) : surface_velocity(x, l.j, l.arm_j);
        const Vec2 f = LubricationLaw::force_on_i(l.r, l.normal, vi - vj);
        fx[l.i] += f.x();
        fy[l.i] += f.y();
        tq[l.i] += cross(l.arm_i, f);
        if (!l.wall) {
          fx[l.j] -= f.x();
          fy[l.j] -= f.y();
          tq[l.j] -= cross(l.arm_j, f);
        } else {
          add_wall_force(rec, l.j, -f);
        }
      }
    }
    for (std::int32_t i = 0; i < n_; ++i) {
      dxdt[3 * i] = x[v0 + 3 * i];
      dxdt[3 * i + 1] = x[v0 + 3 * i + 1];
      dxdt[3 * i + 2] = x[v0 + 3 * i + 2];
      const bool massive = mass_[i] > 0.0;
      dxdt[v0 + 3 * i] = massive ? fx[i] / mass_[i] : 0.0;
      dxdt[v0 + 3 * i + 1] = massive ? fy[i] / mass_[i] : 0.0;
      dxdt[v0 + 3 * i + 2] = massive ? tq[i] / inertia_[i] : 0.0;
    }
    if constexpr (has_walls) {
      dxdt[3 * n_] = wall.gammadot * x[3 * n_ + 1];
      dxdt[3 * n_ + 1] = wall.height_rate;
    }
    check_finite(dxdt, t);
    record_ = rec;
  }

  /// The semi-implicit velocity update of one step h from state x (see the header comment):
  /// out[0, position_size) are the position rates (the new velocities and the wall's rates),
  /// out[position_size, state_size) the new particle velocities.
  void implicit_velocities(const state_type& x, double t, double h, state_type& out) {
    out.resize(x.size());
    EvaluationRecord rec;
    begin_evaluation(x, t, rec);
    const std::size_t v0 = position_size();
    const WallMotion wall = wall_motion(x, rec);
    rec.shear_rate = wall.gammadot;
    const std::size_t dofs = 3 * static_cast<std::size_t>(n_);
    rhs_.resize(static_cast<Eigen::Index>(dofs));
    // Diagonal blocks: M/h + drag. rhs: M/h U^n + F_c + F_ext + D U_inf.
    diag_.assign(static_cast<std::size_t>(n_), Block{});
    for (std::int32_t i = 0; i < n_; ++i) {
      const Vec2 e = orientation(x, i);
      const auto& k = particles_.hydro[i];
      const auto D = StokesDrag::drag_tensor(k, e);
      const double mh = mass_[i] / h, ih = inertia_[i] / h;
      const Vec2 u_f{wall.gammadot * x[3 * i + 1], 0.0};
      const double omega_f = StokesDrag::jeffery_rate(k, e, wall.gammadot);
      Block& b = diag_[i];
      b.m.setZero();
      b.m.template topLeftCorner<2, 2>() = D.translational;
      b.m(0, 0) += mh;
      b.m(1, 1) += mh;
      b.m(2, 2) = D.rotational + ih;
      const Vec2 f = Vec2{forces_.fx()[i], forces_.fy()[i]} + external(i) + D.translational * u_f;
      rhs_[3 * i] = mh * x[v0 + 3 * i] + f.x();
      rhs_[3 * i + 1] = mh * x[v0 + 3 * i + 1] + f.y();
      rhs_[3 * i + 2] = ih * x[v0 + 3 * i + 2] + forces_.torque()[i] + D.rotational * omega_f;
    }
    solution_.resize(static_cast<Eigen::Index>(dofs));
    if constexpr (has_lubrication) {
      if (!links_.empty()) {
        solve_coupled(x, wall);
      } else {
        solve_diagonal();
      }
    } else {
      solve_diagonal();
    }
    for (std::size_t k = 0; k < dofs; ++k) {
      out[k] = solution_[static_cast<Eigen::Index>(k)];
      out[v0 + k] = out[k];
    }
    if constexpr (has_walls) {
      out[3 * n_] = wall.gammadot * x[3 * n_ + 1];
      out[3 * n_ + 1] = wall.height_rate;
    }
    if constexpr (has_lubrication) {  // lubrication force on the walls, with the new velocities
      for (const auto& l : links_) {
        if (!l.wall) continue;
        const Vec2 vi = velocity_at(out, l.i, l.arm_i);
        const Vec2 f = LubricationLaw::force_on_i(l.r, l.normal, vi - wall_velocity(l.j, wall));
        add_wall_force(rec, l.j, -f);
      }
    }
    check_finite(out, t);
    record_ = rec;
  }

  /// Largest speed of any body relative to the imposed flow, counting rotation at the bounding
  /// radius (as OverdampedSystem), from position rates dxdt[0, position_size).
  double displacement_rate(const state_type& x, const state_type& dxdt) const {
    const double g = record_.shear_rate;
    double rate = 0.0;
    for (std::int32_t i = 0; i < n_; ++i) {
      const double vx = dxdt[3 * i] - g * x[3 * i + 1], vy = dxdt[3 * i + 1];
      rate = std::max(rate, std::sqrt(vx * vx + vy * vy) +
                                std::abs(dxdt[3 * i + 2]) * forces_.bounding_radii()[i]);
    }
    if constexpr (has_walls) rate = std::max(rate, std::abs(dxdt[3 * n_ + 1]));
    return rate;
  }

  /// A constant external force on particle i (tests, body forces); zero unless set.
  void set_external_force(std::int32_t i, const Vec2& f) {
    if (external_.empty()) external_.assign(static_cast<std::size_t>(n_), Vec2{0.0, 0.0});
    external_[i] = f;
  }

  /// Translational and rotational kinetic energy of the flowing particles.
  double kinetic_energy(const state_type& x) const {
    const std::size_t v0 = position_size();
    double e = 0.0;
    for (std::int32_t i = 0; i < n_; ++i) {
      const double u = x[v0 + 3 * i], v = x[v0 + 3 * i + 1], w = x[v0 + 3 * i + 2];
      e += 0.5 * mass_[i] * (u * u + v * v) + 0.5 * inertia_[i] * w * w;
    }
    return e;
  }

  // ---- access ----------------------------------------------------------------------------------
  const EvaluationRecord& last_evaluation() const { return record_; }
  const std::vector<std::int32_t>& contact_counts() const { return forces_.contact_counts(); }
  const particles_type& particles() const { return particles_; }
  const Boundary& boundary() const { return forces_.boundary(); }
  const Law& contact_law() const { return forces_.contact_law(); }
  const Hydro& hydrodynamics() const { return hydro_; }
  const params& parameters() const { return prm_; }
  const Driving& driving() const { return driving_; }
  void set_driving(const Driving& d) { driving_ = d; }
  const NeighbourList& neighbours() const { return forces_.neighbours(); }
  NeighbourList& neighbours() { return forces_.neighbours(); }
  const ContactForceField<Shape, Law, Boundary>& contact_forces() const { return forces_; }
  Pose wall_pose(const state_type& x, std::int32_t w) const { return forces_.wall_pose(x, w); }
  const wall_shape_type& wall_shape(std::int32_t w) const { return forces_.wall_shape(w); }
  std::int32_t wall_count() const { return forces_.wall_count(); }
  std::int32_t bottom_wall_count() const { return forces_.bottom_wall_count(); }
  const std::vector<LubricationLink>& lubrication_links() const { return links_; }
  const std::vector<double>& masses() const { return mass_; }
  const std::vector<double>& inertias() const { return inertia_; }
  /// Total force and torque on each particle at the last evaluate() (not implicit_velocities).
  const std::vector<double>& total_fx() const { return fx_; }
  const std::vector<double>& total_fy() const { return fy_; }
  const std::vector<double>& total_torque() const { return tq_; }

 private:
  struct WallMotion {
    double gammadot = 0.0;
    double height_rate = 0.0;
    Vec2 velocity_top{0.0, 0.0};
  };
  struct Block {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  };

  static double reach_of(const Hydro& hydro) {
    if constexpr (Hydro::is_velocity_dependent_pairwise) {
      return hydro.law().cutoff();
    } else {
      (void)hydro;
      return 0.0;
    }
  }

  Vec2 orientation(const state_type& x, std::int32_t i) const {
    if constexpr (Shape::has_orientation) {
      return unit(x[3 * i + 2]);
    } else {
      (void)x;
      (void)i;
      return Vec2{1.0, 0.0};
    }
  }
  Vec2 external(std::int32_t i) const { return external_.empty() ? Vec2{0.0, 0.0} : external_[i]; }

  /// Contacts, and the lubricated pairs when Hydro has lubrication.
  void check_state(const state_type& x, double t) const {
    check_state_finite(x, static_cast<std::size_t>(n_), position_size(), t);
  }

  void begin_evaluation(const state_type& x, double t, EvaluationRecord& rec) {
    rec.time = t;
    rec.evaluations = record_.evaluations + 1;
    // A NaN must not reach the geometry: the force host checks the state (positions as it loads
    // the poses, the velocities after them) and, before any pair, calls check_state, which names
    // the first bad entry and throws.
    forces_.compute(
        particles_.shape, x, rec, [](const EvaluationRecord&) {}, NoParticleCallback{},
        [&] { check_state(x, t); });
    fx_.resize(n_);
    fy_.resize(n_);
    tq_.resize(n_);
    if constexpr (has_lubrication) collect_links(x);
  }

  void collect_links(const state_type& x) {
    links_.clear();
    const LubricationLaw& law = hydro_.law();
    forces_.visit_pairs(
        particles_.shape, x, law.cutoff(),
        [&](NeighbourPair& pair, const Pose& pose_i, const auto& shape_j, const Pose& pose_j,
            bool wall) {
          const auto& shape_i = particles_.shape[pair.i];
          const ContactGeometry g = contact(shape_i, pose_i, shape_j, pose_j, &pair.warm);
          const double h = g.signed_distance;
          if (!(h >= 0.0) || h >= law.cutoff()) return;
          const double flats = std::max(
              std::min(shape_i.length() - shape_i.width(), shape_j.length() - shape_j.width()),
              std::min(shape_i.width(), shape_j.width()));
          LubricationLink l;
          l.r = law.resistance(h, reduced_inverse_curvature(g.radius_i, g.radius_j, flats));
          if (!l.r.active()) return;
          l.i = pair.i;
          l.j = wall ? pair.j - n_ : pair.j;
          l.wall = wall;
          l.normal = g.normal;
          l.arm_i = g.point_i - pose_i.centre;
          l.arm_j = g.point_j - pose_j.centre;
          links_.push_back(l);
        });
  }

  Vec2 surface_velocity(const state_type& x, std::int32_t i, const Vec2& arm) const {
    const std::size_t v0 = position_size();
    return Vec2{x[v0 + 3 * i], x[v0 + 3 * i + 1]} + x[v0 + 3 * i + 2] * perp(arm);
  }
  static Vec2 velocity_at(const state_type& rates, std::int32_t i, const Vec2& arm) {
    return Vec2{rates[3 * i], rates[3 * i + 1]} + rates[3 * i + 2] * perp(arm);
  }
  bool is_top(std::int32_t w) const { return w >= forces_.bottom_wall_count(); }
  Vec2 wall_velocity(std::int32_t w, const WallMotion& m) const {
    return is_top(w) ? m.velocity_top : Vec2{0.0, 0.0};
  }
  void add_wall_force(EvaluationRecord& rec, std::int32_t w, const Vec2& f) const {
    if (is_top(w))
      rec.force_top += f;
    else
      rec.force_bottom += f;
  }

  /// The top wall's velocity from its force balance, with the state's particle velocities; rec
  /// holds the contact forces on the walls (lubrication is added by the caller).
  WallMotion wall_motion(const state_type& x, const EvaluationRecord& rec) const {
    WallMotion m;
    m.gammadot = driving_.shear_rate;
    if constexpr (has_walls) {
      const double H = x[3 * n_ + 1];
      const double L = forces_.boundary().length();
      // lubrication of the particles on the top wall: F_lub = A - S V_top
      Vec2 A{0.0, 0.0};
      Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
      if constexpr (has_lubrication) {
        for (const auto& l : links_) {
          if (!l.wall || !is_top(l.j)) continue;
          const Vec2 t = perp(l.normal);
          const Eigen::Matrix2d K =
              l.r.squeeze * l.normal * l.normal.transpose() + l.r.shear * t * t.transpose();
          A += K * surface_velocity(x, l.i, l.arm_i);
          S += K;
        }
      }
      if (driving_.control == Control::stress) {
        m.gammadot =
            (driving_.sigma * L + rec.force_top.x() + A.x()) / (prm_.eta_f * L + H * S(0, 0));
      } else if (driving_.control == Control::pressure) {
        m.height_rate =
            (rec.force_top.y() + A.y() - S(1, 0) * m.gammadot * H - driving_.pressure * L) /
            (prm_.wall_drag + S(1, 1));
      }
      m.velocity_top = Vec2{m.gammadot * H, m.height_rate};
    } else {
      (void)x;
      (void)rec;
    }
    return m;
  }

  void solve_diagonal() {
    for (std::int32_t i = 0; i < n_; ++i) {
      const Eigen::Matrix3d& m = diag_[i].m;
      const Eigen::Vector3d b{rhs_[3 * i], rhs_[3 * i + 1], rhs_[3 * i + 2]};
      // 2x2 translational block, then the rotational scalar (no coupling without lubrication)
      const double det = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
      solution_[3 * i] = (m(1, 1) * b.x() - m(0, 1) * b.y()) / det;
      solution_[3 * i + 1] = (m(0, 0) * b.y() - m(1, 0) * b.x()) / det;
      solution_[3 * i + 2] = b.z() / m(2, 2);
    }
  }

  /// (M/h + D + R) U = rhs + R_wall V_wall, by conjugate gradients (symmetric positive definite),
  /// started from the state's velocities.
  void solve_coupled(const state_type& x, const WallMotion& wall) {
    triplets_.clear();
    for (std::int32_t i = 0; i < n_; ++i)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          if (diag_[i].m(r, c) != 0.0)
            triplets_.emplace_back(3 * i + r, 3 * i + c, diag_[i].m(r, c));
    for (const auto& l : links_) {
      const Vec2 t = perp(l.normal);
      const Eigen::Matrix2d K =
          l.r.squeeze * l.normal * l.normal.transpose() + l.r.shear * t * t.transpose();
      // V = J U with J = [1 0 -arm_y; 0 1 arm_x]
      Eigen::Matrix<double, 2, 3> Ji;
      Ji << 1.0, 0.0, -l.arm_i.y(), 0.0, 1.0, l.arm_i.x();
      const Eigen::Matrix3d Kii = Ji.transpose() * K * Ji;
      add_block(3 * l.i, 3 * l.i, Kii);
      if (l.wall) {
        const Eigen::Vector3d b = Ji.transpose() * (K * wall_velocity(l.j, wall));
        for (int r = 0; r < 3; ++r) rhs_[3 * l.i + r] += b[r];
      } else {
        Eigen::Matrix<double, 2, 3> Jj;
        Jj << 1.0, 0.0, -l.arm_j.y(), 0.0, 1.0, l.arm_j.x();
        const Eigen::Matrix3d Kij = -(Ji.transpose() * K * Jj);
        add_block(3 * l.j, 3 * l.j, Jj.transpose() * K * Jj);
        add_block(3 * l.i, 3 * l.j, Kij);
        add_block(3 * l.j, 3 * l.i, Kij.transpose());
      }
    }
    const Eigen::Index dofs = 3 * static_cast<Eigen::Index>(n_);
    matrix_.resize(dofs, dofs);
    matrix_.setFromTriplets(triplets_.begin(), triplets_.end());
    Eigen::VectorXd guess(dofs);
    const std::size_t v0 = position_size();
    for (Eigen::Index k = 0; k < dofs; ++k) guess[k] = x[v0 + static_cast<std::size_t>(k)];
    // (the solver holds only a diagonal preconditioner: cheap to make per solve, and the system
    // stays movable)
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
    cg.setTolerance(1e-12);
    cg.setMaxIterations(std::max<Eigen::Index>(200, 4 * dofs));
    cg.compute(matrix_);
    solution_ = cg.solveWithGuess(rhs_, guess);
    if (cg.info() != Eigen::Success)
      throw NumericalError(-1, record_.time, "velocities",
                           "the lubrication resistance solve did not converge");
  }
  void add_block(std::int32_t r0, std::int32_t c0, const Eigen::Matrix3d& m) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        if (m(r, c) != 0.0) triplets_.emplace_back(r0 + r, c0 + c, m(r, c));
  }

  void check_finite(const state_type& dxdt, double t) const {
    for (std::size_t k = 0; k < dxdt.size(); ++k) {
      if (std::isfinite(dxdt[k])) continue;
      const std::size_t v0 = position_size();
      const std::size_t dof = k < v0 ? k : k - v0;
      const long particle =
          dof < 3 * static_cast<std::size_t>(n_) ? static_cast<long>(dof / 3) : -1;
      throw NumericalError(particle, t, k < v0 ? "position rate" : "acceleration",
                           "force, lubrication or wall balance is not finite");
    }
  }

  particles_type particles_;
  ContactForceField<Shape, Law, Boundary> forces_;
  Hydro hydro_;
  params prm_;
  Driving driving_;
  std::int32_t n_ = 0;
  EvaluationRecord record_;
  std::vector<double> mass_, inertia_, fx_, fy_, tq_;
  std::vector<Vec2> external_;
  std::vector<LubricationLink> links_;
  std::vector<Block> diag_;
  Eigen::VectorXd rhs_, solution_;
  std::vector<Eigen::Triplet<double>> triplets_;
  Eigen::SparseMatrix<double> matrix_;
};

/// A composed Newtonian run: Simulation hosting a NewtonianSystem.
template <ShapePolicy Shape, ContactLawPolicy ContactLaw, HydrodynamicsPolicy Hydrodynamics,
          BoundaryPolicy Boundary, IntegratorPolicy Integrator>
using NewtonianSimulation = Simulation<Shape, ContactLaw, Hydrodynamics, Boundary, Integrator,
                                       NewtonianSystem<Shape, ContactLaw, Hydrodynamics, Boundary>>;

}  // namespace shearjam
