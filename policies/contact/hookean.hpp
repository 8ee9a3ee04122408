// Hookean (linear) contact, the paper's law (SI eq. 1): f = k delta, U = k delta^2 / 2.
// k has units of force per length; delta is the overlap along the common normal.
#pragma once

#include <policies/contact/contact_law_concept.hpp>

namespace shearjam {

struct Hookean {
  static constexpr std::string_view name = "hookean";
  struct params {
    double k = 1.0;  // stiffness, force / length
  };
  params p;

  Hookean() = default;
  explicit Hookean(params prm) : p(prm) {}

  double force(double delta) const { return p.k * delta; }
  double stiffness(double /*delta*/) const { return p.k; }
  double energy(double delta) const { return 0.5 * p.k * delta * delta; }
};

static_assert(ContactLawPolicy<Hookean>);

}  // namespace shearjam
