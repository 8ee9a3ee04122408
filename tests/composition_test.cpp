// labels: unit dynamics
// A specialised variant gives the results of the general one: the disc variant (closed-form
// contacts, no contact torques, no orientation work) against the ellipse variant with aspect
// ratio 1 (common-normal solver, torques computed) on the same scene. bench/composition_bench
// measures what the specialisation saves.
#include <gtest/gtest.h>

#include "support/disc_scene_as_ellipses.hpp"

namespace shearjam {
namespace {

TEST(Composition, DiscVariantMatchesTheGeneralVariantOnADiscScene) {
  auto twins = testing::disc_scene_two_ways(60, 0.4, 17, {Control::pressure, 0.05, 1.0, 0.0});
  const IntegratorSettings s{.dt = 2e-3};
  Simulation<Disc, Hookean, StokesDrag, RoughWalls<Disc>, RungeKutta4> discs(twins.discs, twins.x0,
                                                                             s);
  Simulation<Ellipse, Hookean, StokesDrag, RoughWalls<Ellipse>, RungeKutta4> ellipses(
      twins.ellipses, twins.x0, s);
  discs.advance_to(30.0);
  ellipses.advance_to(30.0);
  const auto& a = discs.state();
  const auto& b = ellipses.state();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_GT(discs.evaluate_now().contacts_flowing, 20) << "the scene should be in contact";
  EXPECT_EQ(discs.evaluate_now().contacts_flowing, ellipses.evaluate_now().contacts_flowing);
  const std::size_t n = (a.size() - 2) / 3;
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(a[3 * i], b[3 * i], 1e-9) << "x of particle " << i;
    EXPECT_NEAR(a[3 * i + 1], b[3 * i + 1], 1e-9) << "y of particle " << i;
    // Both turn with the fluid at -gammadot/2; the ellipse variant's contact torques on circles
    // vanish (the contact point lies on the line of centres) up to round-off.
    EXPECT_NEAR(a[3 * i + 2], b[3 * i + 2], 1e-9) << "theta of particle " << i;
  }
  EXPECT_NEAR(a[3 * n + 1], b[3 * n + 1], 1e-9) << "H";
}

TEST(Composition, DiscVariantRecordsNoContactTorque) {
  static_assert(!OverdampedSystem<Disc, Hookean, StokesDrag, RoughWalls<Disc>>::contact_torques);
  static_assert(
      OverdampedSystem<Ellipse, Hookean, StokesDrag, RoughWalls<Ellipse>>::contact_torques);
  auto twins = testing::disc_scene_two_ways(40, 0.4, 3, {Control::pressure, 0.05, 1.0, 0.0});
  Simulation<Disc, Hookean, StokesDrag, RoughWalls<Disc>, Euler> discs(twins.discs, twins.x0,
                                                                       {.dt = 2e-3});
  discs.advance_to(5.0);
  discs.evaluate_now();
  const auto& torque = discs.system().contact_forces().torque();
  ASSERT_GT(discs.system().last_evaluation().contacts_flowing, 5);
  for (double t : torque) EXPECT_EQ(t, 0.0);
}

}  // namespace
}  // namespace shearjam
