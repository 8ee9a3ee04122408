// Displacement-capped adaptive Euler, the usual DEM rule: every step is an explicit Euler step
// whose size is chosen so that no body moves more than max_displacement relative to the imposed
// flow, and never above the explicit stability limit of the contacts:
//   dt = min(dt_max, max_displacement / rate, stability_fraction t_c),
// rate = the system's displacement_rate(x, f), the largest |u_i - u_f(y_i)| + |omega_i| R_i, and
// t_c = the system's contact_time() (drag over contact stiffness). Without the t_c bound the step
// grows as a packing slows down until Euler oscillates with an amplitude set by the cap, breaking
// contacts (docs/accuracy.md; tests/stability_test.cpp keeps that case). One force evaluation
// per step.
//
// Written to Boost.Odeint's ControlledStepper concept (try_step shortens the step it is offered
// and always succeeds), so odeint's integrate_adaptive can drive it like any controlled stepper.
#pragma once

#include <algorithm>
#include <boost/numeric/odeint/stepper/controlled_step_result.hpp>
#include <boost/numeric/odeint/stepper/stepper_categories.hpp>
#include <boost/numeric/odeint/util/unwrap_reference.hpp>
#include <policies/integrator/integrator_concept.hpp>

namespace shearjam {

class capped_euler_stepper {
 public:
  using state_type = shearjam::state_type;
  using deriv_type = shearjam::state_type;
  using value_type = double;
  using time_type = double;
  using order_type = unsigned short;
  using stepper_category = boost::numeric::odeint::controlled_stepper_tag;

  capped_euler_stepper(double max_displacement, double dt_max, double stability_fraction = 0.2)
      : max_displacement_(max_displacement),
        dt_max_(dt_max),
        stability_fraction_(stability_fraction) {
    if (!(max_displacement_ > 0.0)) throw std::invalid_argument("max_displacement must be > 0");
  }

  /// Takes an Euler step of at most dt; on return t is advanced by the step taken and dt holds
  /// the capped size for the next step.
  template <class System>
  boost::numeric::odeint::controlled_step_result try_step(System system, state_type& x,
                                                          time_type& t, time_type& dt) {
    auto& sys =
        static_cast<typename boost::numeric::odeint::unwrap_reference<System>::type&>(system);
    dxdt_.resize(x.size());
    sys(x, dxdt_, t);
    const double rate = sys.displacement_rate(x, dxdt_);
    const double stable = std::min(dt_max_, stability_fraction_ * sys.contact_time());
    const double cap = rate > 0.0 ? std::min(stable, max_displacement_ / rate) : stable;
    const double h = std::min(dt, cap);
    for (std::size_t k = 0; k < x.size(); ++k) x[k] += h * dxdt_[k];
    t += h;
    dt = cap;
    return boost::numeric::odeint::success;
  }
  void reset() {}

 private:
  double max_displacement_;
  double dt_max_;
  double stability_fraction_;
  deriv_type dxdt_;
};

namespace detail {
class CappedEulerStepping {
 public:
  explicit CappedEulerStepping(const IntegratorSettings& s)
      : stepper_(s.max_displacement, s.dt_max, s.stability_fraction),
        dt_(std::min(s.dt, s.dt_max)),
        settings_(s) {}
  template <class System>
  requires DisplacementRated<System>
  void step(System& sys, state_type& x, double& t, double t_limit) {
    const double remaining = t_limit - t;
    const bool truncated = dt_ >= remaining;
    double h = truncated ? remaining : dt_;
    const double t_before = t;
    stepper_.try_step(std::ref(sys), x, t, h);
    last_dt_ = t - t_before;
    if (truncated && last_dt_ >= remaining) t = t_limit;
    if (last_dt_ < settings_.dt_min && t < t_limit)
      throw StepperStalled("capped Euler: the displacement cap forced a step below dt_min");
    dt_ = h;  // the capped size for the next step
  }
  void reset() {}
  double last_dt() const { return last_dt_; }
  double next_dt() const { return dt_; }
  void set_next_dt(double dt) { dt_ = dt; }

 private:
  capped_euler_stepper stepper_;
  double dt_;
  IntegratorSettings settings_;
  double last_dt_ = 0.0;
};
}  // namespace detail

struct CappedEuler {
  static constexpr std::string_view name = "capped_euler";
  static constexpr bool is_adaptive = true;
  static constexpr int order = 1;
  using stepping = detail::CappedEulerStepping;
};

static_assert(IntegratorPolicy<CappedEuler>);

}  // namespace shearjam
