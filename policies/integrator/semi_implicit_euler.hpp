// Semi-implicit (velocity-implicit) Euler for Newtonian systems with stiff linear resistance:
// contact forces explicit, drag and lubrication implicit in the velocities,
//   (M/h + D + R(x_n)) U_{n+1} = M/h U_n + F_c(x_n) + F_ext + D U_inf + R_wall V_wall
//   x_{n+1} = x_n + h U_{n+1}
// (the system solves the first line: NewtonianSystem::implicit_velocities). Order 1.
//
// Why this stepper: the squeeze resistance grows as 1/(h + delta_rough) when the gap closes and
// the drag relaxation time m/zeta = St / (12 gammadot) (discs) is tiny at St = 2.5e-3; treated
// implicitly neither limits the step (a 1-D oscillator m x'' = -c x' - k x stepped this way is
// stable for h < 2 (c + sqrt(c^2 + k m)) / k, which grows with c), and at M = 0 the same step is
// the overdamped resistance solve R U = F. What limits the step is accuracy: the step is
//   h = min(dt, remaining, max_displacement / rate(U_{n+1}))
// with rate the largest speed relative to the imposed flow (displacement_rate, as capped Euler),
// so no body moves more than max_displacement per step whatever the forces; dt (the scene's, or
// 0.1 of the contact time) is the cap from the explicit contact forces. When the cap binds, the
// step is recomputed at the capped size; the next step then starts from 1.25 times it.
#pragma once

#include <algorithm>
#include <concepts>
#include <policies/integrator/integrator_concept.hpp>
#include <stdexcept>
#include <string_view>

namespace shearjam {

/// A Newtonian system whose velocity update the semi-implicit stepper can ask for.
template <class Sys>
concept SemiImplicitSystem = requires(Sys& s, const state_type& x, state_type& out, double t) {
  { s.position_size() } -> std::convertible_to<std::size_t>;
  s.implicit_velocities(x, t, t, out);
  { s.displacement_rate(x, out) } -> std::convertible_to<double>;
};

namespace detail {
class SemiImplicitEulerStepping {
 public:
  explicit SemiImplicitEulerStepping(const IntegratorSettings& s)
      : dt_base_(std::min(s.dt, s.dt_max)), next_(dt_base_), settings_(s) {
    if (!(dt_base_ > 0.0)) throw std::invalid_argument("dt must be > 0");
    if (!(s.max_displacement > 0.0)) throw std::invalid_argument("max_displacement must be > 0");
  }

  template <class System>
  requires SemiImplicitSystem<System>
  void step(System& sys, state_type& x, double& t, double t_limit) {
    const double remaining = t_limit - t;
    double h = std::min(next_, remaining);
    bool capped = false;
    for (int trial = 0; trial < 30; ++trial) {
      sys.implicit_velocities(x, t, h, rates_);
      const double rate = sys.displacement_rate(x, rates_);
      if (!(h * rate > settings_.max_displacement * (1.0 + 1e-12))) break;
      h = 0.9 * settings_.max_displacement / rate;
      capped = true;
      if (h < settings_.dt_min)
        throw StepperStalled(
            "semi-implicit Euler: the displacement cap forced a step below dt_min");
    }
    const std::size_t p = sys.position_size();
    for (std::size_t k = 0; k < p; ++k) x[k] += h * rates_[k];
    for (std::size_t k = p; k < x.size(); ++k) x[k] = rates_[k];
    t = h >= remaining ? t_limit : t + h;
    last_dt_ = h;
    if (capped)
      next_ = std::min(dt_base_, 1.25 * h);
    else if (h >= next_)
      next_ = std::min(dt_base_, 1.25 * next_);
  }
  void reset() {}
  double last_dt() const { return last_dt_; }
  double next_dt() const { return next_; }
  void set_next_dt(double dt) { next_ = std::min(dt, dt_base_); }

 private:
  double dt_base_;
  double next_;
  IntegratorSettings settings_;
  double last_dt_ = 0.0;
  state_type rates_;
};
}  // namespace detail

struct SemiImplicitEuler {
  static constexpr std::string_view name = "semi_implicit_euler";
  static constexpr bool is_adaptive = true;
  static constexpr int order = 1;
  using stepping = detail::SemiImplicitEulerStepping;
};

static_assert(IntegratorPolicy<SemiImplicitEuler>);

}  // namespace shearjam
