// Integrator policies: each wraps a Boost.Odeint stepper (or one written to odeint's stepper
// concepts) and takes one accepted step of a system at a time, never stepping past a limit the
// driver sets (an output time, a reversal, the end of a segment). The driver keeps the neighbour
// list valid between steps; a policy never rebuilds anything inside a step.
#pragma once

#include <concepts>
#include <cstdint>
#include <limits>
#include <shearjam/core/state.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace shearjam {

struct IntegratorSettings {
  double dt = 1e-3;                // fixed steppers: the step; adaptive: the first trial step
  double abs_tol = 1e-6;           // controlled steppers (absolute error per step, length units)
  double rel_tol = 1e-6;           // controlled steppers (relative error per step)
  double max_displacement = 0.01;  // capped Euler: largest non-affine displacement per step
  double dt_max = std::numeric_limits<double>::infinity();  // cap on any step
  double stability_fraction = 0.2;  // capped Euler: steps below this fraction of contact_time()
  double dt_min = 1e-14;            // a smaller accepted step means the stepper stalled
  // implicit Euler (implicit_euler.hpp)
  double contact_change_target = 0.015;  // fraction of contacts that open or close per step
  double max_strain_step = 3e-4;         // largest strain |gammadot| dt per step (docs/implicit.md)
  int newton_max_iterations = 12;        // Newton iterations before the step is rejected
  // Later Newton iterations of a step solve with the step's last factorisation (chord) while
  // the corrections shrink by at least half per iteration; false: factorise every iteration.
  bool reuse_factorization = true;
  // A new Newton-matrix pattern keeps the last one's pairs (those that came apart too) while
  // they are at most this fraction more than the touching pairs (jacobian/
  // backward_euler_jacobian.hpp); 0: the touching pairs alone.
  double pattern_slack = 0.1;
};

/// The stepper could not make progress (step size underflow or endless rejections).
class StepperStalled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A system the capped Euler stepper can bound: how fast the bodies move relative to the flow.
template <class Sys>
concept DisplacementRated = requires(const Sys& s, const state_type& x, const state_type& dxdt) {
  { s.displacement_rate(x, dxdt) } -> std::convertible_to<double>;
  // the contact relaxation time t_c that bounds a stable explicit step (about 2 t_c / z)
  { s.contact_time() } -> std::convertible_to<double>;
};

/// What a stepper remembers between steps beyond the state, the time and the next step size (a
/// predictor, the contact set a step-size controller compares against), as plain numbers a
/// checkpoint stores byte for byte, so that a resumed run continues bit-identically.
struct SteppingMemory {
  std::vector<double> reals;
  std::vector<std::int64_t> integers;
};

/// A stepping whose later steps depend on such a memory (the fixed and the odeint-controlled
/// steppers restart from the state alone and do not model this).
template <class S>
concept RemembersSteps = requires(S& s, const S& cs, const SteppingMemory& m) {
  { cs.memory() } -> std::same_as<SteppingMemory>;
  s.recall(m);
};

template <class I>
concept IntegratorPolicy = requires {
  { I::name } -> std::convertible_to<std::string_view>;
  { I::is_adaptive } -> std::convertible_to<bool>;
  { I::order } -> std::convertible_to<int>;
};

}  // namespace shearjam
