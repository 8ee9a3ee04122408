// A non-finite number found in the state or its derivative: where, when and what.
#pragma once

#include <cmath>
#include <cstddef>
#include <sstream>
#include <stdexcept>
#include <string>

namespace shearjam {

class NumericalError : public std::runtime_error {
 public:
  NumericalError(long particle, double time, const std::string& quantity, const std::string& cause)
      : std::runtime_error(format(particle, time, quantity, cause)),
        particle_(particle),
        time_(time),
        quantity_(quantity) {}
  long particle() const { return particle_; }
  double time() const { return time_; }
  const std::string& quantity() const { return quantity_; }

 private:
  static std::string format(long particle, double time, const std::string& quantity,
                            const std::string& cause) {
    std::ostringstream s;
    s.precision(17);
    s << "non-finite " << quantity << " of ";
    if (particle >= 0)
      s << "particle " << particle;
    else
      s << "the top wall";
    s << " at t = " << time << " (" << cause << ")";
    return s.str();
  }
  long particle_;
  double time_;
  std::string quantity_;
};

/// Throws NumericalError naming the first non-finite entry of a state laid out as
/// [x, y, theta per particle, (x_top, H)] followed, for Newtonian states, by the same block of
/// velocities (u, v, omega per particle). One summing pass when all is well, so hosts can call it
/// before every evaluation: a NaN must not reach the contact geometry.
template <class State>
void check_state_finite(const State& x, std::size_t particles, std::size_t position_size,
                        double t) {
  // v * 0 is 0 for a finite v and NaN otherwise; four independent sums (any order gives the same
  // verdict) so that the pass is not bound by the latency of one chain of additions.
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  const std::size_t n = x.size();
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    s0 += x[k] * 0.0;
    s1 += x[k + 1] * 0.0;
    s2 += x[k + 2] * 0.0;
    s3 += x[k + 3] * 0.0;
  }
  for (; k < n; ++k) s0 += x[k] * 0.0;
  if ((s0 + s1) + (s2 + s3) == 0.0) return;
  static constexpr const char* positions[3] = {"x", "y", "theta"};
  static constexpr const char* velocities[3] = {"u", "v", "omega"};
  const char* cause = "the state is not finite (it was written so by the last step)";
  for (k = 0; k < n; ++k) {
    if (std::isfinite(x[k])) continue;
    const bool velocity = k >= position_size;
    const std::size_t dof = velocity ? k - position_size : k;
    if (dof < 3 * particles)
      throw NumericalError(static_cast<long>(dof / 3), t,
                           (velocity ? velocities : positions)[dof % 3], cause);
    throw NumericalError(-1, t, dof == 3 * particles ? "x_top" : "H", cause);
  }
}

}  // namespace shearjam
