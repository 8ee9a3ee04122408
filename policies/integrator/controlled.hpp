// Adaptive Runge-Kutta policies on Boost.Odeint's controlled steppers (error per step below
// abs_tol + rel_tol |x|): Cash-Karp 5(4), Dormand-Prince 5(4) (FSAL, reset after every
// discontinuity), and Dormand-Prince with dense output.
#pragma once

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/dense_output_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_cash_karp54.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <cmath>
#include <functional>
#include <policies/integrator/integrator_concept.hpp>
#include <sstream>

namespace shearjam {

namespace detail {

inline void throw_stalled(const char* who, double t, double dt) {
  std::ostringstream s;
  s.precision(17);
  s << who << ": the step size fell to " << dt << " at t = " << t
    << " (stiff or discontinuous right-hand side)";
  throw StepperStalled(s.str());
}

/// One accepted step of an odeint controlled stepper, truncated at the limit without letting the
/// truncation shrink the next suggestion.
template <class Controlled>
class ControlledStepping {
 public:
  explicit ControlledStepping(const IntegratorSettings& s)
      : stepper_(make(s)), dt_(std::min(s.dt, s.dt_max)), settings_(s) {}
  template <class System>
  void step(System& sys, state_type& x, double& t, double t_limit) {
    namespace odeint = boost::numeric::odeint;
    for (int trial = 0; trial < 200; ++trial) {
      const double remaining = t_limit - t;
      const bool truncated = dt_ >= remaining;
      double h = truncated ? remaining : dt_;
      const double t_before = t;
      if (stepper_.try_step(std::ref(sys), x, t, h) == odeint::success) {
        last_dt_ = t - t_before;
        if (truncated) t = t_limit;
        // h is now odeint's suggestion for the next step.
        if (!truncated || h > dt_) dt_ = std::min(h, settings_.dt_max);
        return;
      }
      dt_ = h;
      if (dt_ < settings_.dt_min) throw_stalled("controlled stepper", t, dt_);
    }
    throw_stalled("controlled stepper (200 rejections in a row)", t, dt_);
  }
  void reset() {
    if constexpr (requires { stepper_.reset(); }) stepper_.reset();  // FSAL: drop the cached f
  }
  double last_dt() const { return last_dt_; }
  double next_dt() const { return dt_; }
  void set_next_dt(double dt) { dt_ = dt; }

 private:
  static Controlled make(const IntegratorSettings& s) {
    using error_stepper = typename Controlled::stepper_type;
    return boost::numeric::odeint::make_controlled(s.abs_tol, s.rel_tol, error_stepper());
  }
  Controlled stepper_;
  double dt_;
  IntegratorSettings settings_;
  double last_dt_ = 0.0;
};

/// Dense output: the stepper runs ahead freely; states at limits are interpolated, so output
/// times do not shorten its steps. A discontinuity (reset) restarts it from the current state.
template <class Dense>
class DenseStepping {
 public:
  explicit DenseStepping(const IntegratorSettings& s)
      : stepper_(boost::numeric::odeint::make_dense_output(
            s.abs_tol, s.rel_tol, typename Dense::stepper_type::stepper_type())),
        dt_(std::min(s.dt, s.dt_max)),
        settings_(s) {}
  template <class System>
  void step(System& sys, state_type& x, double& t, double t_limit) {
    if (!initialised_) {
      stepper_.initialize(x, t, dt_);
      initialised_ = true;
    }
    if (stepper_.current_time() < t_limit) {
      const auto [t0, t1] = stepper_.do_step(std::ref(sys));
      last_dt_ = t1 - t0;
      if (last_dt_ < settings_.dt_min) throw_stalled("dense-output stepper", t0, last_dt_);
    }
    if (stepper_.current_time() >= t_limit) {
      stepper_.calc_state(t_limit, x);
      t = t_limit;
    } else {
      x = stepper_.current_state();
      t = stepper_.current_time();
    }
  }
  /// The state the next step starts from (ahead of the returned state after interpolation).
  const state_type& lead_state(const state_type& x) const {
    return initialised_ ? stepper_.current_state() : x;
  }
  void reset() {
    if (initialised_) dt_ = stepper_.current_time_step();
    initialised_ = false;
  }
  double last_dt() const { return last_dt_; }
  double next_dt() const { return initialised_ ? stepper_.current_time_step() : dt_; }
  void set_next_dt(double dt) { dt_ = dt; }

 private:
  Dense stepper_;
  double dt_;
  IntegratorSettings settings_;
  bool initialised_ = false;
  double last_dt_ = 0.0;
};

}  // namespace detail

struct CashKarp54 {
  static constexpr std::string_view name = "runge_kutta_cash_karp54";
  static constexpr bool is_adaptive = true;
  static constexpr int order = 5;
  using stepping = detail::ControlledStepping<boost::numeric::odeint::controlled_runge_kutta<
      boost::numeric::odeint::runge_kutta_cash_karp54<state_type>>>;
};

struct Dopri5 {
  static constexpr std::string_view name = "runge_kutta_dopri5";
  static constexpr bool is_adaptive = true;
  static constexpr int order = 5;
  using stepping = detail::ControlledStepping<boost::numeric::odeint::controlled_runge_kutta<
      boost::numeric::odeint::runge_kutta_dopri5<state_type>>>;
};

struct Dopri5Dense {
  static constexpr std::string_view name = "runge_kutta_dopri5_dense";
  static constexpr bool is_adaptive = true;
  static constexpr int order = 5;
  using stepping = detail::DenseStepping<boost::numeric::odeint::dense_output_runge_kutta<
      boost::numeric::odeint::controlled_runge_kutta<
          boost::numeric::odeint::runge_kutta_dopri5<state_type>>>>;
};

static_assert(IntegratorPolicy<CashKarp54> && IntegratorPolicy<Dopri5> &&
              IntegratorPolicy<Dopri5Dense>);

}  // namespace shearjam
