// labels: unit dynamics
// A specialised variant gives the results of the general one: the disc variant (closed-form
// contacts, no contact torques, no orientation work) against the ellipse variant with aspect
// ratio 1 (common-normal solver, torques computed) on the same scene. bench/composition_bench
// measures what the specialisation saves.
#include <gtest/gtest.h>

#include <policies/hydro/lubrication.hpp>
#include <shearjam/newtonian_system.hpp>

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

// The drag-only variant (OverdampedSystem<..., StokesDrag, ...>) contains no lubrication code and
// computes no gaps; the general variant (NewtonianSystem<..., Lubrication, ...>) at density 0 is
// the overdamped limit with lubrication solved implicitly. With a lubrication range of 1e-12 no
// pair is ever lubricated, and the two must give the same velocities (to the conjugate-gradient
// tolerance 1e-12 times the spread of the drag constants).
TEST(Composition, DragOnlyVariantMatchesTheLubricatedVariantWithLubricationOutOfRange) {
  auto sim = testing::walled_scene<Ellipse, Ellipse, Euler>(
      50, 2.0, 0.4, 9, {Control::pressure, 0.05, 1.0, 0.0}, {.dt = 5e-4});
  sim.advance_to(20.0);
  sim.set_driving({Control::stress, 0.0, 0.0, 0.2});
  const EvaluationRecord rec = sim.evaluate_now();
  ASSERT_GT(rec.contacts_flowing, 10);
  state_type drag_only;
  auto od = sim.system();
  od.force_rebuild(sim.state());
  od.evaluate(sim.state(), drag_only, sim.time());

  using General = NewtonianSystem<Ellipse, Hookean, Lubrication, RoughWalls<Ellipse>>;
  General::params prm;
  prm.density = 0.0;
  Particles<Ellipse, Lubrication> particles;  // the same particles and drag constants
  particles.shape = sim.system().particles().shape;
  particles.hydro = sim.system().particles().hydro;
  General general(particles, sim.system().boundary(), sim.system().contact_law(),
                  Lubrication({1.0, 1e-12, 1e-12}), prm, sim.system().driving());
  const state_type x = general.initial_state(sim.state());
  general.force_rebuild(x);
  state_type v;
  general.implicit_velocities(x, sim.time(), 1e-3, v);
  EXPECT_TRUE(general.lubrication_links().empty());
  double zeta_min = infinity, zeta_max = 0.0, scale = 0.0;
  for (const auto& c : sim.system().particles().hydro)
    for (double z : {c.zeta_a, c.zeta_b, c.zeta_Mr}) {
      zeta_min = std::min(zeta_min, z);
      zeta_max = std::max(zeta_max, z);
    }
  for (double d : drag_only) scale = std::max(scale, std::abs(d));
  const double bound = 1e-12 * (zeta_max / zeta_min) * scale;
  for (std::size_t k = 0; k < drag_only.size(); ++k) EXPECT_NEAR(v[k], drag_only[k], bound) << k;
}

}  // namespace
}  // namespace shearjam
