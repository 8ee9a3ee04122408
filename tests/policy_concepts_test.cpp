// labels: unit
// The policy concepts accept the shipped policies and reject types that lack what a host needs
// (the compile-must-fail checks, written as negative static_asserts).
#include <gtest/gtest.h>

#include <policies/boundary/rough_walls.hpp>
#include <policies/boundary/unbounded.hpp>
#include <policies/contact/hertzian.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/shearjam.hpp>

namespace shearjam {
namespace {

struct NotAShape {
  double a = 1.0;
};
struct ShapeWithoutSupport {
  static constexpr std::string_view name = "broken";
  static constexpr bool has_orientation = true;
  static constexpr bool has_smooth_support = true;
  double length() const { return 1.0; }
  double width() const { return 1.0; }
  double area() const { return 1.0; }
  double bounding_radius() const { return 1.0; }
};
struct LawWithoutEnergy {
  struct params {};
  static constexpr std::string_view name = "broken";
  double force(double d) const { return d; }
  double stiffness(double) const { return 1.0; }
};

TEST(PolicyConcepts, ShippedShapesSatisfyTheShapeConcept) {
  static_assert(ShapePolicy<Disc> && ShapePolicy<Ellipse> && ShapePolicy<Spherocylinder>);
  static_assert(!ShapePolicy<NotAShape>);
  static_assert(!ShapePolicy<ShapeWithoutSupport>);
  static_assert(!ShapePolicy<int>);
  SUCCEED();
}

TEST(PolicyConcepts, ContactLawsNeedForceStiffnessAndEnergy) {
  static_assert(ContactLawPolicy<Hookean> && ContactLawPolicy<Hertzian>);
  static_assert(!ContactLawPolicy<LawWithoutEnergy>);
  EXPECT_DOUBLE_EQ(Hertzian({2.0}).force(0.04), 2.0 * 0.008);
  EXPECT_DOUBLE_EQ(Hookean({3.0}).energy(0.5), 0.375);
}

TEST(PolicyConcepts, EveryShapePairHasAContactInBothOrders) {
  static_assert(ContactPair<Disc, Disc> && ContactPair<Ellipse, Ellipse> &&
                ContactPair<Spherocylinder, Spherocylinder>);
  static_assert(ContactPair<Disc, Ellipse> && ContactPair<Ellipse, Disc>);
  static_assert(ContactPair<Disc, Spherocylinder> && ContactPair<Spherocylinder, Disc>);
  static_assert(ContactPair<Ellipse, Spherocylinder> && ContactPair<Spherocylinder, Ellipse>);
  static_assert(!ContactPair<Disc, NotAShape>);
  SUCCEED();
}

TEST(PolicyConcepts, BoundariesHydrodynamicsAndIntegrators) {
  static_assert(BoundaryPolicy<RoughWalls<Ellipse>> && BoundaryPolicy<Unbounded>);
  static_assert(!BoundaryPolicy<NotAShape>);
  static_assert(HydrodynamicsPolicy<StokesDrag>);
  static_assert(IntegratorPolicy<Euler> && IntegratorPolicy<RungeKutta4> &&
                IntegratorPolicy<CashKarp54> && IntegratorPolicy<Dopri5> &&
                IntegratorPolicy<Dopri5Dense> && IntegratorPolicy<CappedEuler>);
  static_assert(!IntegratorPolicy<NotAShape>);
  SUCCEED();
}

TEST(PolicyConcepts, NamedVariantsComposeTheirPolicies) {
  static_assert(std::is_same_v<PaperEllipses::shape_type, Ellipse>);
  static_assert(std::is_same_v<PaperEllipses::wall_shape_type, Ellipse>);
  static_assert(std::is_same_v<DiscsInEllipseWalls::wall_shape_type, Ellipse>);
  static_assert(std::is_same_v<EllipsesInDiscWalls::shape_type, Ellipse>);
  static_assert(!PaperDiscs::system_type::contact_torques);
  static_assert(std::is_same_v<LubricatedEllipses::hydrodynamics_type, Lubrication>);
  static_assert(!std::is_same_v<LubricatedEllipses::system_type, PaperEllipses::system_type>);
  static_assert(!FreeEllipses::system_type::has_walls);
  SUCCEED();
}

}  // namespace
}  // namespace shearjam
