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
#include <array>
#include <atomic>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <policies/boundary/boundary_concept.hpp>
#include <policies/contact/contact_law_concept.hpp>
#include <policies/hydro/hydrodynamics_concept.hpp>
#include <shearjam/core/contact_forces.hpp>
#include <shearjam/core/driving.hpp>
#include <shearjam/core/numerical_error.hpp>
#include <shearjam/core/particles.hpp>
#include <shearjam/core/state.hpp>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/geometry/separation_certificate.hpp>
#include <shearjam/jacobian/contact_stiffness.hpp>
#include <shearjam/jacobian/drag_jacobian.hpp>
#include <shearjam/jacobian/wall_coupling.hpp>
#include <stdexcept>
#include <utility>
#include <vector>

namespace shearjam {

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
  /// What a velocity needs of a particle's hydrodynamics constants (MobilityConstants).
  using mobility_constants = typename MobilityConstants<Hydro, Shape>::type;
  static constexpr bool has_walls = Boundary::has_walls;
  static constexpr bool contact_torques = Shape::has_orientation;

  struct params {
    double eta_f = 1.0;    // fluid viscosity (2D: force time / length)
    double skin = 0.3;     // Verlet skin, length units
    double wall_drag = 0;  // zeta_H of the top wall in y under pressure control (0: automatic)
    int threads = 1;       // threads of the right-hand side; results do not depend on it
  };

  OverdampedSystem(particles_type particles, Boundary boundary, Law law, Hydro hydro, params prm,
                   Driving driving)
      : particles_(std::move(particles)),
        forces_(particles_.shape, std::move(boundary), law, prm.skin, 0.0, prm.threads),
        hydro_(hydro),
        prm_(prm),
        driving_(driving) {
    n_ = static_cast<std::int32_t>(particles_.size());
    if constexpr (has_walls) {
      if (prm_.wall_drag <= 0.0) {
        // Automatic: the top wall resists motion in y like its particles would in the fluid.
        double z = 0.0;
        for (const auto& w : forces_.boundary().top) z += 3.0 * pi * prm_.eta_f * w.shape.length();
        prm_.wall_drag = z;
      }
    } else if (driving_.control != Control::rate) {
      throw std::invalid_argument("an unbounded boundary supports rate control only");
    }
    for (std::int32_t i = 0; i < n_; ++i) {
      const auto& c = particles_.hydro[i];
      if constexpr (requires { c.zeta_a + c.zeta_b + c.zeta_Mr; }) {
        const double R = particles_.shape[i].bounding_radius();
        drag_min_ = std::min({drag_min_, c.zeta_a, c.zeta_b, c.zeta_Mr / (R * R)});
      }
    }
  }

  /// The contact relaxation time t_c = min over particles of (zeta_a, zeta_b, zeta_Mr / R^2)
  /// divided by the contact stiffness (at the largest overlap of the last evaluation): explicit
  /// Euler is stable for steps below 2 t_c / z with z contacts on a particle. +infinity when the
  /// last evaluation found no contact (nothing to destabilise; the displacement cap of a stepper
  /// keeps the first contact shallow) or the hydrodynamics policy has no such drag constants.
  double contact_time() const {
    if (record_.contacts_flowing + record_.contacts_wall == 0) return infinity;
    const double k = forces_.contact_law().stiffness(std::max(record_.overlap_max, 1e-12));
    return k > 0.0 ? drag_min_ / k : infinity;
  }

  // ---- odeint system interface ---------------------------------------------------------------
  void operator()(const state_type& x, state_type& dxdt, double t) { evaluate(x, dxdt, t); }

  std::size_t state_size() const { return 3 * static_cast<std::size_t>(n_) + Boundary::wall_dofs; }
  std::int32_t particle_count() const { return n_; }

  /// Rebuild the neighbour list when the bodies outgrew it (ContactForceField::needs_rebuild).
  /// Called by the integration driver between steps only. Returns true when it rebuilt.
  /// The state is checked before a rebuild reads it; a step without a rebuild leaves the check
  /// to the next evaluation (which makes it before any geometry).
  bool refresh_neighbours(const state_type& x) {
    if (!forces_.needs_rebuild(x)) return false;
    force_rebuild(x);
    return true;
  }
  /// Largest displacement of any body since the last neighbour-list build (+infinity when the
  /// list was built for other bodies; ContactForceField::displacement_since_build).
  double displacement_since_build(const state_type& x) {
    return forces_.displacement_since_build(x);
  }
  void force_rebuild(const state_type& x) {
    check_state(x, record_.time);
    forces_.force_rebuild(x);
  }

  /// dx/dt at state x and time t.
  void evaluate(const state_type& x, state_type& dxdt, double t) {
    dxdt.resize(x.size());
    EvaluationRecord rec;
    rec.time = t;
    rec.evaluations = record_.evaluations + 1;
    // Driving closure: the shear rate and the motion of the top wall, from the wall forces.
    double gammadot = driving_.shear_rate;
    double height_rate = 0.0;
    auto closure = [&](const EvaluationRecord& r) {
      if constexpr (has_walls) {
        const double L = forces_.boundary().length();
        if (driving_.control == Control::stress) {
          gammadot = (driving_.sigma * L + r.force_top.x()) / (prm_.eta_f * L);
        } else if (driving_.control == Control::pressure) {
          height_rate = (r.force_top.y() - driving_.pressure * L) / prm_.wall_drag;
        }
      }
    };
    // Velocities, particle by particle as soon as its force is summed (in parallel).
    // Any non-finite velocity (set by any thread; only ever to 1). An int, not a byte: a byte
    // store may alias any object, and the loop over the particles then reloaded every pointer
    // it uses after each particle (as it did with the vectors' pointers, now held in locals).
    int bad = 0;
    std::atomic_ref<int> any_bad(bad);
    rank_mobilities();
    double* const out = dxdt.data();
    const auto* const mobility = ranked_mobility_.data();
    auto velocity = [&, out, mobility](std::int32_t i, const ParticleForces& f) {
      const BodyVelocity v = velocity_of(mobility[f.rank], f, gammadot);
      out[3 * i] = v.velocity.x();
      out[3 * i + 1] = v.velocity.y();
      out[3 * i + 2] = v.omega;
      if (!std::isfinite(v.velocity.x() + v.velocity.y() + v.omega))
        any_bad.store(1, std::memory_order_relaxed);
    };
    // A NaN must not reach the geometry: the force host checks the state as it loads the poses
    // and, before any pair, calls this, which names the first bad entry and throws.
    auto bad_state = [&] { check_state_finite(x, static_cast<std::size_t>(n_), x.size(), t); };
    forces_.compute(particles_.shape, x, rec, closure, velocity, bad_state);
    rec.shear_rate = gammadot;
    if constexpr (has_walls) {
      dxdt[3 * n_] = gammadot * x[3 * n_ + 1];
      dxdt[3 * n_ + 1] = height_rate;
      if (!std::isfinite(dxdt[3 * n_] + dxdt[3 * n_ + 1])) bad = 1;
    }
    if (bad) check_finite(dxdt, t);  // names the first bad entry and throws
    record_ = rec;
  }

  /// Largest speed of any body relative to the imposed flow, counting rotation at the bounding
  /// radius: max_i |u_i - u_f(y_i)| + |omega_i| R_i, and |dH/dt| of the top wall. Uses the shear
  /// rate of the evaluation that produced dxdt.
  double displacement_rate(const state_type& x, const state_type& dxdt) const {
    const double g = record_.shear_rate;
    const auto& radius = forces_.bounding_radii();
    // max is exact: the same for any number of threads.
    double rate = forces_.parallel_max(n_, [&](std::int32_t i) {
      const double vx = dxdt[3 * i] - g * x[3 * i + 1], vy = dxdt[3 * i + 1];
      return std::sqrt(vx * vx + vy * vy) + std::abs(dxdt[3 * i + 2]) * radius[i];
    });
    if constexpr (has_walls) rate = std::max(rate, std::abs(dxdt[3 * n_ + 1]));
    return rate;
  }

  /// Calls f(begin, end) on contiguous ranges of [0, count) on the right-hand side's threads
  /// (serially below its particle threshold): the integrators' element-wise state updates.
  template <class F>
  void run_state_ranges(std::size_t count, F&& f) {
    forces_.parallel_ranges(static_cast<std::int32_t>(count), [&](std::int32_t b, std::int32_t e) {
      f(static_cast<std::size_t>(b), static_cast<std::size_t>(e));
    });
  }

  /// Threads of the right-hand side (the results do not depend on it).
  /// min_particles: below it one thread does the work (see ContactForceField::set_threads).
  void set_threads(int threads, std::int32_t min_particles = 4096) {
    prm_.threads = std::max(1, threads);
    forces_.set_threads(prm_.threads, min_particles);
  }
  /// The threads' shares of the work and whether they follow the measured times (speed only;
  /// see ContactForceField::set_thread_shares).
  void set_thread_shares(const std::vector<double>& shares) { forces_.set_thread_shares(shares); }
  std::vector<double> thread_shares() const { return forces_.thread_shares(); }
  void set_thread_balancing(bool on) { forces_.set_thread_balancing(on); }
  /// Listed pairs per thread up to which the pair loop branches on reach, instead of the loop
  /// chosen by measurement (speed only; see ContactForceField::set_branching_pairs).
  void set_branching_pairs(std::size_t pairs) { forces_.set_branching_pairs(pairs); }
  /// Whether the pair loop is chosen by measurement (the default; speed only).
  void set_measured_loop_choice(bool on) { forces_.set_measured_loop_choice(on); }
  /// Whether the pair loop skips the pairs whose cached separation certificate still holds
  /// (speed only; see ContactForceField::set_certificate_cache).
  void set_certificate_cache(bool on) { forces_.set_certificate_cache(on); }

  /// Bytes held by the system's per-particle and per-pair data (capacities).
  std::size_t memory_bytes() const {
    const auto& b = stiffness_scratch_;
    return forces_.memory_bytes() + particles_.shape.capacity() * sizeof(Shape) +
           particles_.hydro.capacity() * sizeof(typename Hydro::particle_constants) +
           ranked_mobility_.capacity() * sizeof(mobility_constants) +
           b.pairs.capacity() * sizeof(b.pairs[0]) + b.jobs.capacity() * sizeof(b.jobs[0]) +
           b.warm.capacity() * sizeof(WarmStart) + b.geometry.capacity() * sizeof(ContactGeometry) +
           b.scalar.capacity() * sizeof(b.scalar[0]);
  }

  // ---- implicit steppers (policies/integrator/implicit_euler.hpp) ----------------------------
  // Additive: a member of a class template is compiled only when a stepper calls it, so explicit
  // variants do not pay for any of this.

  /// The stiffness of every contact at state x (jacobian/contact_stiffness.hpp), in pair-list
  /// order, with the state entries of its coordinates: particle i -> 3i..3i+2, the top wall's
  /// (x_top, H) for its particles (it moves rigidly; a wall particle does not turn), none for the
  /// bottom wall. geometric = false drops the f hess(delta) part. Warm starts are not changed.
  /// At the state of the last evaluation, when it recorded its contacts
  /// (set_contact_recording), the contacts it found are used as they are, normal and overlap
  /// (a Newton iteration asks for the stiffness where it has just evaluated the forces); at any
  /// other state the contacts are solved here. The two agree to the contact solver's tolerance,
  /// not bit for bit.
  void contact_stiffness(const state_type& x, bool geometric, std::vector<PairStiffness>& out) {
    out.clear();
    const Law& law = forces_.contact_law();
    auto add = [&](const NeighbourPair& pair, const Pose& pose_i, const auto& shape_j,
                   const Pose& pose_j, const ContactGeometry& g) {
      if (!(g.signed_distance < 0.0)) return;
      const Shape& shape_i = particles_.shape[pair.i];
      const OverlapDerivatives d = overlap_derivatives(shape_i, pose_i, shape_j, pose_j, g);
      PairStiffness& p = out.emplace_back();  // filled in its place (PairStiffness())
      p.dof = pair_dofs(pair.i, pair.j);
      contact_stiffness_into(law, -g.signed_distance, d, geometric, p.K);
      p.i = pair.i;
      p.j = pair.j;
      p.overlap = -g.signed_distance;
    };
    if (forces_.visit_recorded_contacts(
            x, [&](const NeighbourPair& pair, const Pose& pose_i, const Pose& pose_j,
                   const Vec2& normal, double overlap) {
              ContactGeometry g;
              g.normal = normal;
              g.signed_distance = -overlap;
              if (pair.j < n_) {
                add(pair, pose_i, particles_.shape[pair.j], pose_j, g);
              } else if constexpr (has_walls) {
                add(pair, pose_i, forces_.wall_shape(pair.j - n_), pose_j, g);
              }
            })) {
      return;
    }
    if constexpr (ContactForceField<Shape, Law, Boundary>::batched_pairs) {
      stiffness_batch(x, add);
    } else {
      forces_.visit_pairs(particles_.shape, x, 0.0,
                          [&](NeighbourPair& pair, const Pose& pose_i, const auto& shape_j,
                              const Pose& pose_j, bool /*wall*/) {
                            if (certified_apart(pair, pose_i, shape_j, pose_j)) return;
                            WarmStart warm = pair.warm;
                            const Shape& shape_i = particles_.shape[pair.i];
                            add(pair, pose_i, shape_j, pose_j,
                                contact(shape_i, pose_i, shape_j, pose_j, &warm));
                          });
    }
  }

  /// Whether evaluations record the contacts they find for contact_stiffness (off by default:
  /// an explicit variant never records; an implicit stepper turns it on before its first
  /// evaluation, so that whether a stiffness reuses an evaluation's contacts depends on the
  /// sequence of evaluations alone, which a resumed run repeats).
  void set_contact_recording(bool on) { forces_.set_contact_recording(on); }

  /// State entries of the coordinates of pair (i, j) (j >= n_: wall body j - n_): particle i ->
  /// 3i..3i+2, a top-wall body -> (x_top, H), a bottom-wall body -> none (-1).
  std::array<std::int32_t, 6> pair_dofs(std::int32_t i, std::int32_t j) const {
    std::array<std::int32_t, 6> d{3 * i, 3 * i + 1, 3 * i + 2, -1, -1, -1};
    if (j < n_) {
      d[3] = 3 * j;
      d[4] = 3 * j + 1;
      d[5] = 3 * j + 2;
    } else if (j - n_ >= forces_.bottom_wall_count()) {
      d[3] = 3 * n_;
      d[4] = 3 * n_ + 1;
    }
    return d;
  }

  /// Drag matrix, affine velocity and their derivatives of particle i at state x and shear rate
  /// gammadot (jacobian/drag_jacobian.hpp).
  DragTerms drag_terms(std::int32_t i, const state_type& x,
                       double gammadot) const requires std::same_as<Hydro, StokesDrag> {
    return stokes_drag_terms(particles_.hydro[i], x[3 * i + 1], unit(x[3 * i + 2]), gammadot);
  }

  /// How the wall's degrees of freedom enter an implicit step (jacobian/wall_coupling.hpp).
  WallCoupling wall_coupling(const state_type& x) const {
    WallCoupling w;
    w.control = driving_.control;
    w.shear_rate = driving_.shear_rate;
    w.particles = n_;
    if constexpr (has_walls) {
      w.has_walls = true;
      const double L = forces_.boundary().length();
      w.eta_L = prm_.eta_f * L;
      w.zeta_x = prm_.eta_f * L / x[3 * n_ + 1];
      w.zeta_H = prm_.wall_drag;
    } else {
      (void)x;
    }
    return w;
  }

  // ---- access ----------------------------------------------------------------------------------
  const EvaluationRecord& last_evaluation() const { return record_; }
  /// Contacts of each flowing particle at the last evaluation (wall contacts included).
  const std::vector<std::int32_t>& contact_counts() const { return forces_.contact_counts(); }
  const particles_type& particles() const { return particles_; }
  const Boundary& boundary() const { return forces_.boundary(); }
  const Law& contact_law() const { return forces_.contact_law(); }
  const Hydro& hydrodynamics() const { return hydro_; }
  const params& parameters() const { return prm_; }
  const Driving& driving() const { return driving_; }
  void set_driving(const Driving& d) { driving_ = d; }
  const NeighbourList& neighbours() const { return std::as_const(forces_).neighbours(); }
  NeighbourList& neighbours() { return forces_.neighbours(); }
  const ContactForceField<Shape, Law, Boundary>& contact_forces() const { return forces_; }
  Pose wall_pose(const state_type& x, std::int32_t w) const { return forces_.wall_pose(x, w); }
  const wall_shape_type& wall_shape(std::int32_t w) const { return forces_.wall_shape(w); }
  std::int32_t wall_count() const { return forces_.wall_count(); }
  std::int32_t bottom_wall_count() const { return forces_.bottom_wall_count(); }

 private:
  /// Whether the separation certificate proves a pair apart along its warm-start normal, where
  /// it is worthwhile (a pair with an ellipse): such a pair's contact() is apart (the force host
  /// skips the same pairs), so contact_stiffness spares its solve; it adds nothing either way.
  template <class SJ>
  bool certified_apart(const NeighbourPair& pair, const Pose& pose_i, const SJ& shape_j,
                       const Pose& pose_j) const {
    if constexpr (separation::worthwhile<Shape, SJ>) {
      return separation::certified_apart(particles_.shape[pair.i], pose_i, shape_j, pose_j,
                                         pair.warm);
    } else {
      return false;
    }
  }

  /// contact_stiffness for ellipse particles: the pairs in reach and not certified apart gathered,
  /// their ellipse-ellipse contacts made in one contact_batch call
  /// (geometry/ellipse_pair_batch.hpp: the scalar results bit for bit) on copies of the warm
  /// starts, then add(...) for each in pair order.
  template <class Add>
  void stiffness_batch(const state_type& x, Add&& add) {
    using Field = ContactForceField<Shape, Law, Boundary>;
    auto& b = stiffness_scratch_;
    b.pairs.clear();
    b.jobs.clear();
    b.warm.clear();
    b.scalar.clear();
    forces_.visit_pairs(
        particles_.shape, x, 0.0,
        [&](NeighbourPair& pair, const Pose& pose_i, const auto& shape_j, const Pose& pose_j,
            bool /*wall*/) {
          using SJ = std::decay_t<decltype(shape_j)>;
          if (certified_apart(pair, pose_i, shape_j, pose_j)) return;
          if constexpr (std::same_as<SJ, Ellipse>) {
            b.pairs.push_back({&pair, static_cast<std::int32_t>(b.jobs.size())});
            b.jobs.push_back({&particles_.shape[pair.i], &pose_i, &shape_j, pose_j, nullptr});
            b.warm.push_back(pair.warm);
          } else {
            static_assert(!Field::batched_walls);
            WarmStart warm = pair.warm;
            b.pairs.push_back({&pair, -1 - static_cast<std::int32_t>(b.scalar.size())});
            b.scalar.push_back({&pose_i, pose_j,
                                contact(particles_.shape[pair.i], pose_i, shape_j, pose_j, &warm)});
          }
        });
    for (std::size_t k = 0; k < b.jobs.size(); ++k) b.jobs[k].warm = &b.warm[k];
    b.geometry.resize(b.jobs.size());
    contact_batch(b.jobs, b.geometry.data());
    for (const auto& [pair, r] : b.pairs) {
      if (r >= 0) {
        const auto& job = b.jobs[static_cast<std::size_t>(r)];
        add(*pair, *job.pose_i, *job.sj, job.pose_j, b.geometry[static_cast<std::size_t>(r)]);
      } else if constexpr (!Field::batched_walls && Field::has_walls) {
        const auto& sc = b.scalar[static_cast<std::size_t>(-1 - r)];
        add(*pair, *sc.pose_i, forces_.wall_shape(pair->j - n_), sc.pose_j, sc.g);
      }
    }
  }
  struct StiffnessScratch {
    struct Scalar {
      const Pose* pose_i;
      Pose pose_j;
      ContactGeometry g;
    };
    std::vector<std::pair<NeighbourPair*, std::int32_t>> pairs;  // r >= 0: job; < 0: -1 - scalar
    std::vector<ContactJob<Ellipse, Ellipse>> jobs;
    std::vector<WarmStart> warm;
    std::vector<ContactGeometry> geometry;
    std::vector<Scalar> scalar;
  };
  StiffnessScratch stiffness_scratch_;  // contact_stiffness' work arrays (ellipse particles)

  /// Force and torque balance of a particle with mobility constants k, its contact forces f (its
  /// centre and axis among them) at shear rate gammadot; a disc variant skips its orientation
  /// entirely.
  static BodyVelocity velocity_of(const mobility_constants& k, const ParticleForces& f,
                                  double gammadot) {
    const Vec2 u_f{gammadot * f.centre.y(), 0.0};
    if constexpr (!Shape::has_orientation && requires {
                    Hydro::template mobility<Shape>(k, f.force, 0.0, u_f, u_f, gammadot);
                  }) {
      return Hydro::template mobility<Shape>(k, f.force, f.torque, Vec2{1.0, 0.0}, u_f, gammadot);
    } else {
      return Hydro::mobility(k, f.force, f.torque, f.axis, u_f, gammadot);
    }
  }

  /// ranked_mobility_ for the current neighbour list (remade when the list's ranks changed).
  void rank_mobilities() {
    const NeighbourList& list = std::as_const(forces_).neighbours();
    if (ranked_generation_ == list.generation() &&
        ranked_mobility_.size() == static_cast<std::size_t>(n_))
      return;
    ranked_generation_ = list.generation();
    ranked_mobility_.resize(static_cast<std::size_t>(n_));
    const auto& order = list.order();
    for (std::int32_t a = 0; a < n_; ++a)
      ranked_mobility_[a] =
          MobilityConstants<Hydro, Shape>::of(particles_.hydro[order.empty() ? a : order[a]]);
  }

  /// Throws NumericalError at the first non-finite entry of x. The pass that finds none is
  /// shared between the threads (v * 0 is 0 for finite v, NaN otherwise; max is exact).
  void check_state(const state_type& x, double t) const {
    const double bad = forces_.parallel_max(n_, [&](std::int32_t i) {
      return (x[3 * i] * 0.0 + x[3 * i + 1] * 0.0) + x[3 * i + 2] * 0.0 == 0.0 ? 0.0 : 1.0;
    });
    double walls = 0.0;
    for (std::size_t k = 3 * static_cast<std::size_t>(n_); k < x.size(); ++k) walls += x[k] * 0.0;
    if (bad == 0.0 && walls == 0.0) return;
    check_state_finite(x, static_cast<std::size_t>(n_), x.size(), t);  // names the entry
  }

  void check_finite(const state_type& dxdt, double t) const {
    static constexpr const char* names[3] = {"x velocity", "y velocity", "angular velocity"};
    for (std::size_t k = 0; k < dxdt.size(); ++k) {
      if (std::isfinite(dxdt[k])) continue;
      const std::size_t particle = k / 3;
      if (particle < static_cast<std::size_t>(n_)) {
        const bool force_bad = !std::isfinite(forces_.fx()[particle]) ||
                               !std::isfinite(forces_.fy()[particle]) ||
                               !std::isfinite(forces_.torque()[particle]);
        throw NumericalError(static_cast<long>(particle), t, names[k % 3],
                             force_bad ? "contact force or torque is not finite"
                                       : "the state or the mobility is not finite");
      }
      throw NumericalError(-1, t, k == 3 * static_cast<std::size_t>(n_) ? "x velocity" : "H rate",
                           "the wall force balance is not finite");
    }
  }

  particles_type particles_;
  // What the velocities need of particles_.hydro (16 B per disc with StokesDrag), in the neighbour
  // list's rank order: the per-particle pass reads it as it walks the ranked sums.
  std::vector<mobility_constants> ranked_mobility_;
  long ranked_generation_ = -1;  // the list generation ranked_mobility_ was made for
  mutable ContactForceField<Shape, Law, Boundary> forces_;  // mutable: its thread pool
  Hydro hydro_;
  params prm_;
  Driving driving_;
  std::int32_t n_ = 0;
  double drag_min_ = infinity;  // min over particles of zeta_a, zeta_b, zeta_Mr / R^2
  EvaluationRecord record_;
};

}  // namespace shearjam
