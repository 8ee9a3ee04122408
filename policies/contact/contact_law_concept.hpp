// What a host needs from a normal contact law: the magnitude of the repulsive normal force as a
// function of the overlap delta >= 0 (length), its derivative (for implicit steppers) and the
// energy (for tests and diagnostics). The force acts along the common normal, pushing j along +n
// and i along -n. Laws are frictionless: no tangential force, so disc contacts exert no torque.
#pragma once

#include <concepts>
#include <string_view>

namespace shearjam {

template <class L>
concept ContactLawPolicy = requires(const L& law, double delta) {
  typename L::params;
  { L::name } -> std::convertible_to<std::string_view>;
  { law.force(delta) } -> std::convertible_to<double>;
  { law.stiffness(delta) } -> std::convertible_to<double>;  // d force / d delta
  { law.energy(delta) } -> std::convertible_to<double>;
};

}  // namespace shearjam
