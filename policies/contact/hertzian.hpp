// Hertz-like contact: f = k delta^(3/2), U = (2/5) k delta^(5/2), df/ddelta = (3/2) k delta^(1/2).
// In 2D the true Hertz law is nearly linear (with a log); this 3/2 law is the common DEM choice
// for a softening-free stiffening contact and exists to show that the contact law is a policy.
// k has units of force / length^(3/2).
#pragma once

#include <cmath>
#include <policies/contact/contact_law_concept.hpp>

namespace shearjam {

struct Hertzian {
  static constexpr std::string_view name = "hertzian";
  struct params {
    double k = 1.0;  // force / length^(3/2)
  };
  params p;

  Hertzian() = default;
  explicit Hertzian(params prm) : p(prm) {}

  double force(double delta) const { return p.k * delta * std::sqrt(delta); }
  double stiffness(double delta) const { return 1.5 * p.k * std::sqrt(delta); }
  double energy(double delta) const { return 0.4 * p.k * delta * delta * std::sqrt(delta); }
};

static_assert(ContactLawPolicy<Hertzian>);

}  // namespace shearjam
