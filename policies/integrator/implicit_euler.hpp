// Implicit (backward) Euler for the overdamped system, for quasi-hard contacts (k / P >= 1e3)
// where an explicit step is bounded by the contact time drag / k (docs/implicit.md):
//   z^{n+1} = z^n + h v(z^{n+1}),
// v the system's right-hand side (contacts, drag, Jeffery rotation, the wall closure), so the
// result is backward Euler of exactly the ODE the explicit steppers integrate. Order 1.
//
// Newton in force form, E(z) = D [(z - z^n)/h - v(z)] = 0 (jacobian/backward_euler_jacobian.hpp):
// each iteration evaluates v once, assembles the symmetric part A = D/h + K (+ wall entry) on the
// neighbour-list pattern, factorises it (the LinearSolver policy, jacobian/linear_solvers.hpp;
// BlockLdltSolver by default, chosen by measurement), and solves (A + u k^T) dz = -E with the
// stress-control coupling u k^T by Sherman-Morrison. The orientation dependence of the drag and
// the derivatives of the affine velocity stay in the residual (their size relative to D/h is the
// strain per step). The geometric stiffness f hess(delta) is used while A stays positive
// definite and the line search along its direction needs no alpha below 0.1; otherwise it is
// dropped for the rest of the step (Gauss-Newton, A positive definite). Globalisation: backtracking
// on the merit E^T D^-1 E (Armijo). Converged when the largest correction (|dx|, |dy|, R |dtheta|,
// wall entries) is at most abs_tol (length). Predictor: the last step's velocity (affine plus
// non-affine motion), or the affine flow after a restart.
// Chord iterations (reuse_factorization, the default): the factorisation, most of a step's time
// at the paper's size (docs/performance.md), is kept for the step's later iterations while
// each correction is at most half the previous one; a chord correction that does not decrease
// the merit, or contracts less, sends the iteration back to a fresh factorisation (from the
// iterate before it). The same convergence test ends both kinds, so the converged step differs
// from the factorise-every-time one by about abs_tol (tests/implicit_euler_test.cpp).
//
// Step control (never a silent wrong step): a step is rejected and retried smaller when Newton
// does not converge in newton_max_iterations, a geometry or a number fails, the body
// displacement leaves the neighbour list's skin, or more than 3 x contact_change_target of the
// contacts open or close within it. The next step follows the contact changes (target
// contact_change_target, growth at most 1.5x), the strain per step |gammadot| h <=
// max_strain_step and dt_max. StepperStalled when the step falls below dt_min.
//
// Written to Boost.Odeint's ControlledStepper concept (try_step succeeds or fails and suggests
// the next step), wrapped for the Simulation host by ImplicitEuler::stepping. Its memory (the
// predictor velocity, the start contact set, the last strain rate) goes into checkpoints
// (RemembersSteps), so that a resumed run continues bit-identically.
#pragma once

#include <algorithm>
#include <array>
#include <boost/numeric/odeint/stepper/controlled_step_result.hpp>
#include <boost/numeric/odeint/stepper/stepper_categories.hpp>
#include <boost/numeric/odeint/util/unwrap_reference.hpp>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <functional>
#include <policies/integrator/integrator_concept.hpp>
#include <shearjam/core/bucket_sort.hpp>
#include <shearjam/core/numerical_error.hpp>
#include <shearjam/core/vec.hpp>
#include <shearjam/geometry/contact_geometry.hpp>
#include <shearjam/jacobian/backward_euler_jacobian.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace shearjam {

/// A system an implicit step can linearise: its right-hand side, the stiffness of its touching
/// pairs, its drag terms, the coupling of its walls and how far its bodies moved since the last
/// neighbour-list build.
template <class Sys>
concept ImplicitSystem = DisplacementRated<Sys> &&
    requires(Sys& s, const Sys& cs, const state_type& x, state_type& v,
             std::vector<PairStiffness>& k) {
  s.evaluate(x, v, 0.0);
  s.contact_stiffness(x, true, k);
  s.set_contact_recording(true);
  { cs.drag_terms(std::int32_t{0}, x, 0.0) } -> std::convertible_to<DragTerms>;
  { cs.wall_coupling(x) } -> std::convertible_to<WallCoupling>;
  { s.displacement_since_build(x) } -> std::convertible_to<double>;
  { cs.neighbours().skin() } -> std::convertible_to<double>;
  {
    cs.pair_dofs(std::int32_t{0}, std::int32_t{1})
    } -> std::convertible_to<std::array<std::int32_t, 6>>;
  { cs.last_evaluation().shear_rate } -> std::convertible_to<double>;
  { cs.particle_count() } -> std::convertible_to<std::int32_t>;
  s.force_rebuild(x);
};

/// Counters of an implicit stepper, for studies and diagnostics.
struct ImplicitEulerStats {
  long accepted = 0;
  long rejected_newton = 0;    // no convergence, a failed geometry or a non-finite number
  long rejected_contacts = 0;  // too many contacts changed within the step
  long rejected_strain = 0;    // the strain per step came out above twice the cap
  long newton_iterations = 0;  // factorisations, accepted and rejected steps
  long chord_iterations = 0;   // iterations solved with an earlier factorisation
  long chord_restarts = 0;     // chord corrections refused (slow contraction or merit)
  long evaluations = 0;        // right-hand-side evaluations
  long backtracks = 0;
  long geometric_dropped = 0;  // steps that fell back to Gauss-Newton
  long rebuilds = 0;           // neighbour-list rebuilds forced at the start of a step
  long patterns = 0;           // Newton-matrix patterns made (a contact outside the last one)
  double last_change_fraction = 0.0;

  /// The counters by name, for a run's report (the app's meta.json).
  std::vector<std::pair<std::string_view, long>> named() const {
    return {{"accepted", accepted},
            {"rejected_newton", rejected_newton},
            {"rejected_contacts", rejected_contacts},
            {"rejected_strain", rejected_strain},
            {"factorisations", newton_iterations},
            {"chord_iterations", chord_iterations},
            {"chord_restarts", chord_restarts},
            {"evaluations", evaluations},
            {"backtracks", backtracks},
            {"geometric_dropped", geometric_dropped},
            {"rebuilds", rebuilds},
            {"patterns", patterns}};
  }
};

template <NewtonLinearSolver LinearSolver = BlockLdltSolver>
class implicit_euler_stepper {
 public:
  using state_type = shearjam::state_type;
  using deriv_type = shearjam::state_type;
  using value_type = double;
  using time_type = double;
  using order_type = unsigned short;
  using stepper_category = boost::numeric::odeint::controlled_stepper_tag;
  static constexpr order_type order_value = 1;

  explicit implicit_euler_stepper(const IntegratorSettings& s) : s_(s) {
    if (!(s_.abs_tol > 0.0)) throw std::invalid_argument("implicit Euler: abs_tol must be > 0");
    if (!(s_.contact_change_target > 0.0))
      throw std::invalid_argument("implicit Euler: contact_change_target must be > 0");
    if (!(s_.max_strain_step > 0.0))
      throw std::invalid_argument("implicit Euler: max_strain_step must be > 0");
    if (s_.newton_max_iterations < 1)
      throw std::invalid_argument("implicit Euler: newton_max_iterations must be >= 1");
    if (!(s_.pattern_slack >= 0.0))
      throw std::invalid_argument("implicit Euler: pattern_slack must be >= 0");
    matrix_ = BackwardEulerMatrix<LinearSolver>(s_.pattern_slack);
  }

  /// Tries a step of size dt from (x, t). Success: x, t advanced, dt = the next step. Fail: x and
  /// t unchanged, dt = a smaller step to retry with (why: last_failure()).
  template <class System>
  boost::numeric::odeint::controlled_step_result try_step(System system, state_type& x,
                                                          time_type& t, time_type& dt) {
    namespace odeint = boost::numeric::odeint;
    auto& sys =
        static_cast<typename boost::numeric::odeint::unwrap_reference<System>::type&>(system);
    const double h = dt;
    // Every evaluation from here on records its contacts, which the stiffness at the state just
    // evaluated reuses (OverdampedSystem::contact_stiffness); the start state is evaluated
    // before its contacts are taken, so that they too come from an evaluation, whatever was
    // evaluated before this step (a resumed run's first step does the same as the whole run's).
    sys.set_contact_recording(true);
    if (!have_contacts_) {
      v_.resize(x.size());
      sys.evaluate(x, v_, t);
      ++stats_.evaluations;
      sys.contact_stiffness(x, false, scratch_contacts_);
      contact_set(scratch_contacts_, start_);
      have_contacts_ = true;
    }
    // A step whose strain would exceed the cap is shortened before it is tried.
    if (known_rate_ > 0.0 && known_rate_ * h > s_.max_strain_step * (1.0 + 1e-12)) {
      dt = s_.max_strain_step / known_rate_;
      failure_ = "strain per step above max_strain_step";
      return odeint::fail;
    }
    if (!solve(sys, x, t, h)) {
      ++stats_.rejected_newton;
      dt = 0.25 * h;
      return odeint::fail;
    }
    // Contacts that opened or closed within the step (contact_set: a contact is counted as
    // closed or opened only from or to an overlap above 1% of the mean one).
    contact_set(end_from_scratch_ ? scratch_end_ : matrix_.contacts(), end_);
    const double changed =
        static_cast<double>(changes(start_.strong, end_.all) + changes(end_.strong, start_.all));
    const double base =
        std::max({static_cast<double>(start_.all.size()), static_cast<double>(end_.all.size()),
                  0.5 * static_cast<double>(sys.particle_count())});
    const double allowed = std::max(1.0, s_.contact_change_target * base);
    stats_.last_change_fraction = changed / std::max(base, 1.0);
    if (changed > 3.0 * allowed) {
      ++stats_.rejected_contacts;
      dt = h * std::max(0.1, 0.7 * allowed / changed);
      failure_ = "too many contacts changed within the step";
      return odeint::fail;
    }
    const double rate = std::abs(sys.last_evaluation().shear_rate);
    if (rate * h > 2.0 * s_.max_strain_step) {
      ++stats_.rejected_strain;
      dt = s_.max_strain_step / rate;
      failure_ = "strain per step above twice max_strain_step";
      known_rate_ = rate;
      return odeint::fail;
    }
    // Accept.
    velocity_.resize(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) velocity_[k] = (z_[k] - x[k]) / h;
    have_velocity_ = true;
    x = z_;
    t += h;
    std::swap(start_, end_);
    known_rate_ = rate;
    ++stats_.accepted;
    double factor = changed > 0.0 ? std::clamp(0.9 * allowed / changed, 0.5, 1.5) : 1.5;
    if (last_iterations_ > s_.newton_max_iterations / 2) factor = std::min(factor, 0.8);
    double next = h * factor;
    if (rate > 0.0) next = std::min(next, s_.max_strain_step / rate);
    dt = std::min(next, s_.dt_max);
    return odeint::success;
  }

  /// After a discontinuity or a change of the state from outside: no predictor from the past.
  void reset() {
    have_velocity_ = false;
    have_contacts_ = false;
    known_rate_ = 0.0;
  }
  const ImplicitEulerStats& stats() const { return stats_; }
  const std::string& last_failure() const { return failure_; }

  /// Layout: reals = (known_rate, velocity...), integers = (have_velocity, have_contacts,
  /// |all|, |strong|, all..., strong..., the Newton matrix's pattern...). The pattern decides
  /// the ordering of every factorisation, so it travels too (a memory without it, as written
  /// before it was kept, recalls as no pattern).
  SteppingMemory memory() const {
    SteppingMemory m;
    m.reals.push_back(known_rate_);
    if (have_velocity_) m.reals.insert(m.reals.end(), velocity_.begin(), velocity_.end());
    m.integers = {have_velocity_, have_contacts_, static_cast<std::int64_t>(start_.all.size()),
                  static_cast<std::int64_t>(start_.strong.size())};
    m.integers.insert(m.integers.end(), start_.all.begin(), start_.all.end());
    m.integers.insert(m.integers.end(), start_.strong.begin(), start_.strong.end());
    const std::vector<std::int64_t> pattern = matrix_.pattern_memory();
    m.integers.insert(m.integers.end(), pattern.begin(), pattern.end());
    return m;
  }
  void recall(const SteppingMemory& m) {
    const auto bad = [] { throw std::runtime_error("implicit Euler: malformed stepper memory"); };
    if (m.reals.empty() || m.integers.size() < 4) bad();
    const auto n_all = static_cast<std::size_t>(m.integers[2]);
    const auto n_strong = static_cast<std::size_t>(m.integers[3]);
    if (m.integers.size() < 4 + n_all + n_strong) bad();
    known_rate_ = m.reals[0];
    have_velocity_ = m.integers[0] != 0;
    have_contacts_ = m.integers[1] != 0;
    velocity_.assign(m.reals.begin() + 1, m.reals.end());
    if (have_velocity_ == velocity_.empty()) bad();
    start_.all.assign(m.integers.begin() + 4, m.integers.begin() + 4 + n_all);
    const auto strong_end = m.integers.begin() + static_cast<std::ptrdiff_t>(4 + n_all + n_strong);
    start_.strong.assign(m.integers.begin() + 4 + n_all, strong_end);
    matrix_.restore_pattern(std::vector<std::int64_t>(strong_end, m.integers.end()));
  }

 private:
  /// Newton for one step of size h from (x0, t); the solution in z_. False (with failure_) when
  /// it must be retried smaller.
  template <class Sys>
  bool solve(Sys& sys, const state_type& x0, double t, double h) {
    for (int attempt = 0; attempt < 2; ++attempt) {
      bool ok;
      try {
        ok = newton(sys, x0, t, h);
      } catch (const ContactGeometryError& e) {
        failure_ = std::string("contact geometry failed in a Newton iterate: ") + e.what();
        ok = false;
      } catch (const NumericalError& e) {
        failure_ = std::string("non-finite number in a Newton iterate: ") + e.what();
        ok = false;
      }
      if (!ok) return false;
      if (inside_skin(sys, z_)) return true;
      if (attempt == 0) {
        // The list was built too long ago for this step: rebuild at the start state, redo.
        sys.force_rebuild(x0);
        ++stats_.rebuilds;
      }
    }
    failure_ = "the step moved a body by more than half the neighbour-list skin";
    return false;
  }

  template <class Sys>
  bool newton(Sys& sys, const state_type& x0, double t, double h) {
    const WallCoupling wc = sys.wall_coupling(x0);
    const std::size_t n = x0.size();
    const std::int32_t N = sys.particle_count();
    const std::vector<char> free = BackwardEulerMatrix<LinearSolver>::free_entries(n, wc);
    const auto& radius = sys.contact_forces().bounding_radii();
    z_.resize(n);
    if (have_velocity_ && velocity_.size() == n) {
      for (std::size_t k = 0; k < n; ++k) z_[k] = x0[k] + h * velocity_[k];
    } else {
      // Affine flow at the start state's shear rate.
      v_.resize(n);
      sys.evaluate(x0, v_, t);
      ++stats_.evaluations;
      const double g = sys.last_evaluation().shear_rate;
      z_ = x0;
      for (std::int32_t i = 0; i < N; ++i) {
        const DragTerms d = sys.drag_terms(i, x0, g);
        for (int a = 0; a < 3; ++a) z_[3 * i + a] += h * d.w[a];
      }
      if (wc.has_walls) z_[3 * N] += h * g * x0[3 * N + 1];
    }
    auto enforce = [&](state_type& z) {
      if (!wc.has_walls) return;
      const std::size_t w = 3 * static_cast<std::size_t>(N);
      if (wc.control == Control::rate) {
        z[w] = x0[w] + h * wc.shear_rate * x0[w + 1];
        z[w + 1] = x0[w + 1];
      } else if (wc.control == Control::stress) {
        z[w + 1] = x0[w + 1];
      } else {
        z[w] = x0[w] + h * wc.shear_rate * z[w + 1];
      }
    };
    enforce(z_);
    Eigen::VectorXd b(static_cast<Eigen::Index>(n)), dz(static_cast<Eigen::Index>(n));
    state_type z_prev = z_;
    double merit_prev = infinity, alpha = 1.0;
    bool geometric = true, have_direction = false;
    // Whether the factorisation in matrix_, and so the last direction (none is taken between a
    // factorisation and the directions it serves), holds the geometric stiffness.
    bool factorised_geometric = false;
    // Chord iterations: whether the factorisation in matrix_ may serve the next iteration, and
    // whether the last correction came from an earlier factorisation.
    bool chord_ok = false, last_chord = false;
    double last_size = infinity;
    last_iterations_ = 0;
    for (int pass = 0; pass < 4 * s_.newton_max_iterations; ++pass) {
      v_.resize(n);
      sys.evaluate(z_, v_, t + h);
      ++stats_.evaluations;
      const double g = sys.last_evaluation().shear_rate;
      // Force-form residual b = D r, r = (z - x0)/h - v, and the merit r^T D r.
      double merit = 0.0;
      for (std::int32_t i = 0; i < N; ++i) {
        const Eigen::Matrix3d D = sys.drag_terms(i, z_, g).D;
        Eigen::Vector3d r;
        for (int a = 0; a < 3; ++a) r[a] = (z_[3 * i + a] - x0[3 * i + a]) / h - v_[3 * i + a];
        const Eigen::Vector3d e = D * r;
        b.segment<3>(3 * i) = e;
        merit += r.dot(e);
      }
      for (std::size_t k = 3 * static_cast<std::size_t>(N); k < n; ++k) {
        const double r = free[k] ? (z_[k] - x0[k]) / h - v_[k] : 0.0;
        const double zeta = k == 3 * static_cast<std::size_t>(N) ? wc.zeta_x : wc.zeta_H;
        b[static_cast<Eigen::Index>(k)] = free[k] ? zeta * r : 0.0;
        merit += free[k] ? zeta * r * r : 0.0;
      }
      if (!std::isfinite(merit)) {
        failure_ = "non-finite Newton residual";
        return false;
      }
      if (have_direction && last_chord && !(merit <= (1.0 - 1e-4) * merit_prev)) {
        // A chord correction that did not pay: back to the iterate before it, factorised anew.
        ++stats_.chord_restarts;
        z_ = z_prev;
        have_direction = false;
        chord_ok = last_chord = false;
        continue;
      }
      if (have_direction && !(merit <= (1.0 - 1e-4 * alpha) * merit_prev)) {
        // Backtrack along the last direction. Below alpha = 0.1 the geometric stiffness is
        // given up for the step's later factorisations, but the search goes on along this
        // direction: the Gauss-Newton direction from the same iterate came out nearly the same
        // (the paper's scene: the same merits at every alpha), so restarting from it cost a
        // factorisation and the same backtracks again (docs/performance.md, session 24). Only
        // a search that fails along a direction with the geometric stiffness restarts there.
        ++stats_.backtracks;
        alpha *= 0.5;
        if (alpha < 0.1 && geometric) {
          geometric = false;
          ++stats_.geometric_dropped;
          chord_ok = false;  // the factorisation holds the geometric stiffness
        }
        if (alpha < 1.0 / 256.0) {
          if (factorised_geometric) {
            alpha = 1.0;
            have_direction = false;
            z_ = z_prev;
            continue;
          }
          failure_ = "Newton line search failed";
          return false;
        }
        for (std::size_t k = 0; k < n; ++k)
          z_[k] = z_prev[k] + alpha * dz[static_cast<Eigen::Index>(k)];
        enforce(z_);
        continue;
      }
      if (last_iterations_ >= s_.newton_max_iterations) {
        failure_ = "Newton did not converge in newton_max_iterations";
        return false;
      }
      ++last_iterations_;
      auto factorize_here = [&]() {
        ++stats_.newton_iterations;
        matrix_.assemble(sys, z_, h, g, geometric, wc);
        stats_.patterns = matrix_.pattern_builds();
        factorised_geometric = geometric;
        if (matrix_.factorize()) return true;
        if (geometric) {
          geometric = false;
          factorised_geometric = false;
          ++stats_.geometric_dropped;
          matrix_.assemble(sys, z_, h, g, false, wc);
        }
        if (!geometric && matrix_.factorize()) return true;
        failure_ = "Newton matrix not positive definite";
        return false;
      };
      auto correction = [&]() {
        if (!matrix_.solve(b, dz)) {
          failure_ = "linear solver did not converge";
          return -1.0;
        }
        double size = 0.0;
        for (std::int32_t i = 0; i < N; ++i)
          size = std::max({size, std::abs(dz[3 * i]), std::abs(dz[3 * i + 1]),
                           std::abs(dz[3 * i + 2]) * radius[i]});
        for (std::size_t k = 3 * static_cast<std::size_t>(N); k < n; ++k)
          size = std::max(size, std::abs(dz[static_cast<Eigen::Index>(k)]));
        if (!std::isfinite(size)) {
          failure_ = "non-finite Newton correction";
          return -1.0;
        }
        return size;
      };
      // No chord iteration after a damped step: its correction is then about (1 - alpha) of the
      // last one, which fails the contraction test below (in the paper's scene, 7652 of the
      // 16489 chord restarts followed a damped step); it would cost a solve for nothing.
      bool chord = s_.reuse_factorization && chord_ok && alpha == 1.0;
      if (!chord && !factorize_here()) return false;
      b = -b;
      double size = correction();
      if (size < 0.0) return false;
      if (chord) {
        ++stats_.chord_iterations;
        if (!(size <= 0.5 * last_size || size <= s_.abs_tol)) {
          // Too slow a contraction with the old factorisation: factorise here, solve again.
          ++stats_.chord_restarts;
          chord = false;
          if (!factorize_here()) return false;
          size = correction();
          if (size < 0.0) return false;
        }
      }
      z_prev = z_;
      merit_prev = merit;
      alpha = 1.0;
      have_direction = true;
      last_chord = chord;
      chord_ok = true;
      last_size = size;
      for (std::size_t k = 0; k < n; ++k) z_[k] += dz[static_cast<Eigen::Index>(k)];
      enforce(z_);
      if (size <= s_.abs_tol) {
        // The contacts the step controller compares are those of the iterate that made the
        // final correction (what the matrix holds after a Newton iteration).
        end_from_scratch_ = last_chord;
        if (last_chord) sys.contact_stiffness(z_prev, false, scratch_end_);
        return true;
      }
    }
    failure_ = "Newton did not converge (line search)";
    return false;
  }

  /// Every body within half the skin of its position at the last neighbour-list build (the
  /// plain test, stricter than the hosts' affine one, NeighbourList::outgrown: a tall sheared
  /// box rebuilds more often under implicit Euler than it must; never too seldom).
  template <class Sys>
  static bool inside_skin(Sys& sys, const state_type& z) {
    return 2.0 * sys.displacement_since_build(z) <= sys.neighbours().skin();
  }

  /// The contacts of a state: all (overlap > 0) and the established ones (overlap above 1% of the
  /// mean), as sorted keys (i, j). A contact relaxing towards zero overlap flickers between
  /// iterates; only an established contact that opens, or a new one that becomes established,
  /// counts as a change.
  struct ContactSet {
    std::vector<std::int64_t> all, strong;
  };
  /// The keys sorted by bucket_sort with i as the bucket (a particle's few contacts each).
  void contact_set(const std::vector<PairStiffness>& c, ContactSet& out) {
    out.all.clear();
    out.strong.clear();
    double mean = 0.0;
    for (const auto& p : c) mean += p.overlap;
    mean /= std::max<std::size_t>(c.size(), 1);
    for (const auto& p : c) {
      const std::int64_t key =
          (static_cast<std::int64_t>(p.i) << 32) | static_cast<std::uint32_t>(p.j);
      out.all.push_back(key);
      if (p.overlap > 0.01 * mean) out.strong.push_back(key);
    }
    const auto row = [](std::int64_t key) { return static_cast<std::size_t>(key >> 32); };
    bucket_sort(out.all, row, key_sort_);
    bucket_sort(out.strong, row, key_sort_);
  }
  /// How many keys of a (sorted) are not in b (sorted).
  static std::size_t changes(const std::vector<std::int64_t>& a,
                             const std::vector<std::int64_t>& b) {
    std::size_t missing = 0, j = 0;
    for (std::int64_t key : a) {
      while (j < b.size() && b[j] < key) ++j;
      if (j == b.size() || b[j] != key) ++missing;
    }
    return missing;
  }

  IntegratorSettings s_;
  BackwardEulerMatrix<LinearSolver> matrix_;
  state_type z_, v_, velocity_;
  std::vector<PairStiffness> scratch_contacts_, scratch_end_;
  bool end_from_scratch_ = false;  // the last step ended on a chord iteration
  ContactSet start_, end_;
  BucketSortScratch<std::int64_t> key_sort_;
  bool have_velocity_ = false, have_contacts_ = false;
  double known_rate_ = 0.0;
  int last_iterations_ = 0;
  std::string failure_;
  ImplicitEulerStats stats_;
};

namespace detail {
template <NewtonLinearSolver LinearSolver>
class ImplicitEulerStepping {
 public:
  explicit ImplicitEulerStepping(const IntegratorSettings& s)
      : stepper_(s), dt_(std::min(s.dt, s.dt_max)), settings_(s) {
    if (!(dt_ > 0.0)) throw std::invalid_argument("implicit Euler: dt must be > 0");
  }
  template <class System>
  requires ImplicitSystem<System>
  void step(System& sys, state_type& x, double& t, double t_limit) {
    namespace odeint = boost::numeric::odeint;
    for (int trial = 0; trial < 200; ++trial) {
      const double remaining = t_limit - t;
      const bool truncated = dt_ * (1.0 + 1e-9) >= remaining;
      double h = truncated ? remaining : dt_;
      const double t_before = t;
      if (stepper_.try_step(std::ref(sys), x, t, h) == odeint::success) {
        last_dt_ = t - t_before;
        if (truncated) t = t_limit;
        if (!truncated || h > dt_) dt_ = std::min(h, settings_.dt_max);
        return;
      }
      dt_ = h;
      if (dt_ < settings_.dt_min) stalled(t, "step below dt_min");
    }
    stalled(t, "200 rejections in a row");
  }
  void reset() { stepper_.reset(); }
  double last_dt() const { return last_dt_; }
  double next_dt() const { return dt_; }
  void set_next_dt(double dt) { dt_ = std::min(dt, settings_.dt_max); }
  const ImplicitEulerStats& stats() const { return stepper_.stats(); }
  /// The stepper's memory and the last step (the next step travels as next_dt()).
  SteppingMemory memory() const {
    SteppingMemory m = stepper_.memory();
    m.reals.push_back(last_dt_);
    return m;
  }
  /// An empty memory is a fresh start (as after reset()).
  void recall(SteppingMemory m) {
    if (m.reals.empty() && m.integers.empty()) return;
    if (m.reals.empty()) throw std::runtime_error("implicit Euler: malformed stepper memory");
    last_dt_ = m.reals.back();
    m.reals.pop_back();
    stepper_.recall(m);
  }

 private:
  [[noreturn]] void stalled(double t, const char* what) const {
    std::ostringstream s;
    s.precision(17);
    s << "implicit Euler: " << what << " at t = " << t << " (dt = " << dt_
      << "); last rejection: " << stepper_.last_failure();
    throw StepperStalled(s.str());
  }
  implicit_euler_stepper<LinearSolver> stepper_;
  double dt_;
  IntegratorSettings settings_;
  double last_dt_ = 0.0;
};
}  // namespace detail

/// Implicit Euler with a chosen linear solver for the Newton matrix (jacobian/linear_solvers.hpp).
template <NewtonLinearSolver LinearSolver>
struct ImplicitEulerWith {
  static constexpr std::string_view name = "implicit_euler";
  static constexpr bool is_adaptive = true;
  static constexpr int order = 1;
  using linear_solver = LinearSolver;
  using stepping = detail::ImplicitEulerStepping<LinearSolver>;
};

/// The default: BlockLdltSolver, the fastest of the solvers measured (docs/implicit.md, section 9).
using ImplicitEuler = ImplicitEulerWith<BlockLdltSolver>;

static_assert(IntegratorPolicy<ImplicitEuler>);
static_assert(RemembersSteps<ImplicitEuler::stepping>);

}  // namespace shearjam
