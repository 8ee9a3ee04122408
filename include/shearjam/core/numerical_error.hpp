// A non-finite number found in the state or its derivative: where, when and what.
#pragma once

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

}  // namespace shearjam
