// Fixed-step Runge-Kutta policies on Boost.Odeint: explicit Euler (order 1, one force evaluation
// per step, what LAMMPS-style DEM does) and classical RK4 (order 4, four evaluations). Their
// state updates run on the system's threads (parallel_algebra.hpp; the same bits for any count).
#pragma once

#include <boost/numeric/odeint/stepper/euler.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <functional>
#include <policies/integrator/integrator_concept.hpp>
#include <policies/integrator/parallel_algebra.hpp>

namespace shearjam {

namespace detail {
/// Steps of size dt; the last step before a limit is shortened to land on it exactly.
template <class OdeintStepper>
class FixedStepping {
 public:
  explicit FixedStepping(const IntegratorSettings& s) : dt_(std::min(s.dt, s.dt_max)) {
    if (!(dt_ > 0.0)) throw std::invalid_argument("dt must be > 0");
  }
  template <class System>
  void step(System& sys, state_type& x, double& t, double t_limit) {
    const double remaining = t_limit - t;
    const bool last = remaining <= dt_ * (1.0 + 1e-9);
    const double h = last ? remaining : dt_;
    if constexpr (requires {
                    sys.run_state_ranges(std::size_t{0}, [](std::size_t, std::size_t) {});
                  })
      stepper_.algebra().runner = [&sys](std::size_t n, const auto& job) {
        sys.run_state_ranges(n, job);
      };
    stepper_.do_step(std::ref(sys), x, t, h);
    t = last ? t_limit : t + h;
    last_dt_ = h;
  }
  void reset() {}
  double last_dt() const { return last_dt_; }
  double next_dt() const { return dt_; }
  void set_next_dt(double) {}

 private:
  OdeintStepper stepper_;
  double dt_;
  double last_dt_ = 0.0;
};
}  // namespace detail

/// Explicit Euler: x_{n+1} = x_n + dt f(x_n, t_n).
struct Euler {
  static constexpr std::string_view name = "euler";
  static constexpr bool is_adaptive = false;
  static constexpr int order = 1;
  using stepping = detail::FixedStepping<
      boost::numeric::odeint::euler<state_type, double, state_type, double, ParallelRangeAlgebra>>;
};

/// Classical fourth-order Runge-Kutta.
struct RungeKutta4 {
  static constexpr std::string_view name = "runge_kutta4";
  static constexpr bool is_adaptive = false;
  static constexpr int order = 4;
  using stepping =
      detail::FixedStepping<boost::numeric::odeint::runge_kutta4<state_type, double, state_type,
                                                                 double, ParallelRangeAlgebra>>;
};

static_assert(IntegratorPolicy<Euler> && IntegratorPolicy<RungeKutta4>);

}  // namespace shearjam
