// labels: unit dynamics
// Newtonian dynamics with particle mass (NewtonianSystem): the overdamped limit is the overdamped
// engine exactly, a free particle relaxes to the flow at its drag time, momentum decays at the
// drag rate through a collision (contact and lubrication forces are internal), the state layout
// keeps the overdamped observables working, and at small Stokes number a walled packing follows
// the drag-only overdamped run.
#include <gtest/gtest.h>

#include <limits>

#include <cmath>
#include <policies/hydro/lubrication.hpp>
#include <policies/integrator/semi_implicit_euler.hpp>
#include <shearjam/newtonian_system.hpp>
#include <shearjam/observables/observables.hpp>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

template <class Hydro, class Shape>
NewtonianSystem<Shape, Hookean, Hydro, Unbounded> free_system(const std::vector<Shape>& shapes,
                                                              double density, double gammadot,
                                                              Hydro hydro) {
  Particles<Shape, Hydro> particles;
  for (const auto& s : shapes) particles.add(s, hydro);
  typename NewtonianSystem<Shape, Hookean, Hydro, Unbounded>::params prm;
  prm.density = density;
  return {std::move(particles),
          Unbounded{},
          Hookean({1e3}),
          hydro,
          prm,
          Driving{Control::rate, gammadot, 0.0, 0.0}};
}

TEST(NewtonianLayout, PositionsComeFirstAsInTheOverdampedState) {
  auto sys = free_system<StokesDrag>(std::vector<Ellipse>(3, Ellipse{2.0, 1.0}), 1.0, 0.2,
                                     StokesDrag({1.0}));
  EXPECT_EQ(sys.position_size(), 9u);
  EXPECT_EQ(sys.state_size(), 18u);
  const state_type x = sys.initial_state({0.0, 1.0, 0.3, 2.0, -1.0, 0.1, 4.0, 2.0, 0.0});
  EXPECT_EQ(x[1], 1.0);
  EXPECT_EQ(x[9], 0.2 * 1.0);  // u of particle 0: the affine flow at its height
  EXPECT_EQ(x[10], 0.0);
  EXPECT_EQ(x[11], -0.1);  // omega = -gammadot / 2
}

TEST(OverdampedLimit, DensityZeroGivesTheOverdampedVelocitiesOnAWalledPacking) {
  auto od = testing::walled_scene<Ellipse, Ellipse, CappedEuler>(
      40, 2.0, 0.4, 3, Driving{Control::pressure, 0.05, 1.0, 0.0}, IntegratorSettings{});
  od.advance_to(100.0);  // compressed: many contacts, wall contacts included
  // sigma above the prepared state's shear stress (about 0.3 P at this rate between these walls),
  // so that the packing flows forward from the start
  od.set_driving(Driving{Control::stress, 0.0, 0.0, 0.6});
  state_type ref;
  od.system().force_rebuild(od.state());
  od.system().evaluate(od.state(), ref, od.time());
  ASSERT_GT(od.system().last_evaluation().contacts_flowing, 10);
  ASSERT_GT(od.system().last_evaluation().contacts_wall, 0);

  using Walls = RoughWalls<Ellipse>;
  NewtonianSystem<Ellipse, Hookean, StokesDrag, Walls>::params prm;
  prm.density = 0.0;
  NewtonianSystem<Ellipse, Hookean, StokesDrag, Walls> nw(
      od.system().particles(), od.system().boundary(), Hookean({1e3}), StokesDrag({1.0}), prm,
      od.system().driving());
  const state_type x = nw.initial_state(od.state());
  nw.force_rebuild(x);
  state_type out;
  nw.implicit_velocities(x, od.time(), 1e-3, out);
  double scale = 0.0;
  for (double v : ref) scale = std::max(scale, std::abs(v));
  // The implicit velocities come from conjugate gradients stopped at a relative residual of
  // 1e-12 (newtonian_system.hpp); the velocity error is then at most 1e-12 times the condition
  // number of the resistance matrix, here the spread of the drag constants.
  double zeta_min = infinity, zeta_max = 0.0;
  for (const auto& c : od.system().particles().hydro)
    for (double z : {c.zeta_a, c.zeta_b, c.zeta_Mr}) {
      zeta_min = std::min(zeta_min, z);
      zeta_max = std::max(zeta_max, z);
    }
  const double bound = 1e-12 * (zeta_max / zeta_min) * scale;
  for (std::size_t k = 0; k < ref.size(); ++k) EXPECT_NEAR(out[k], ref[k], bound) << k;
  const double g = od.system().last_evaluation().shear_rate;
  // gammadot = (sigma L + F_x) / (eta L): the two systems sum F_x in different orders, so they
  // agree to the rounding of sigma L + F_x, not of their (smaller) difference.
  const double L = od.system().boundary().length();
  const double fx = od.system().last_evaluation().force_top.x();
  EXPECT_NEAR(nw.last_evaluation().shear_rate, g, 1e-13 * (0.3 * L + std::abs(fx)) / L);
}

TEST(FreeParticle, RelaxesToTheFlowAtItsDragTime) {
  // One disc in u_f = (gammadot y, 0), started at rest: u(t) = u_f (1 - exp(-t zeta / m)),
  // omega(t) = -gammadot/2 (1 - exp(-t zeta_r / I)); with y fixed (v = 0) u_f is constant.
  const double density = 2.0, g = 0.4, y = 1.5;
  auto make = [&] {
    return free_system<StokesDrag, Disc>({Disc{1.0}}, density, g, StokesDrag({1.0}));
  };
  auto sys = make();
  const double m = sys.masses()[0], I = sys.inertias()[0];
  const auto& k = sys.particles().hydro[0];
  EXPECT_NEAR(m, density * pi / 4.0, 1e-15);
  EXPECT_NEAR(I, m / 8.0, 1e-15);  // m R^2 / 2
  const state_type x0{0.0, y, 0.0, 0.0, 0.0, 0.0};
  const double t_end = 2.0 * m / k.zeta_a;
  auto exact_u = [&](double t) { return g * y * (1.0 - std::exp(-t * k.zeta_a / m)); };
  auto exact_w = [&](double t) { return -0.5 * g * (1.0 - std::exp(-t * k.zeta_Mr / I)); };

  NewtonianSimulation<Disc, Hookean, StokesDrag, Unbounded, Dopri5> fine(
      make(), x0, IntegratorSettings{.dt = 1e-4, .abs_tol = 1e-12, .rel_tol = 1e-12});
  fine.advance_to(t_end);
  EXPECT_NEAR(fine.state()[3], exact_u(t_end), 1e-10);
  EXPECT_NEAR(fine.state()[5], exact_w(t_end), 1e-10);
  EXPECT_EQ(fine.state()[1], y);

  auto error_at = [&](double dt) {
    IntegratorSettings s;
    s.dt = dt;
    s.max_displacement = 1.0;
    NewtonianSimulation<Disc, Hookean, StokesDrag, Unbounded, SemiImplicitEuler> sim(make(), x0, s);
    sim.advance_to(t_end);
    return std::abs(sim.state()[3] - exact_u(t_end));
  };
  const double e1 = error_at(t_end / 100.0), e2 = error_at(t_end / 200.0);
  EXPECT_NEAR(e1 / e2, 2.0, 0.1);  // backward Euler in the velocity: first order
  EXPECT_LT(e2, 2e-3 * g * y);
}

template <class Hydro>
void momentum_decays_at_the_drag_rate(Hydro hydro) {
  // Two equal discs colliding head-on in a fluid at rest: contact and lubrication forces cancel
  // pairwise, so the total momentum obeys dP/dt = -zeta P / m exactly, P(t) = P0 exp(-zeta t / m).
  auto sys = free_system<Hydro, Disc>({Disc{1.0}, Disc{1.0}}, 5.0, 0.0, hydro);
  const double m = sys.masses()[0], zeta = sys.particles().hydro[0].zeta_a;
  const state_type x0{0.0, 0.0, 0.0, 1.3, 0.1, 0.0, 2.0, 0.0, 0.0, -1.0, 0.0, 0.0};
  NewtonianSimulation<Disc, Hookean, Hydro, Unbounded, Dopri5> sim(
      std::move(sys), x0, IntegratorSettings{.dt = 1e-5, .abs_tol = 1e-11, .rel_tol = 1e-11});
  bool touched = false;
  for (int k = 1; k <= 40; ++k) {
    const double t = 0.01 * k;
    sim.advance_to(t);
    touched = touched || sim.evaluate_now().contacts_flowing > 0;
    const double p = m * (sim.state()[6] + sim.state()[9]);
    const double py = m * (sim.state()[7] + sim.state()[10]);
    EXPECT_NEAR(p, m * 1.0 * std::exp(-zeta * t / m), 1e-8) << t;
    EXPECT_NEAR(py, 0.0, 1e-8) << t;
  }
  EXPECT_TRUE(touched);
}

TEST(Momentum, DecaysAtTheDragRateThroughADragOnlyCollision) {
  momentum_decays_at_the_drag_rate(StokesDrag({1.0}));
}
TEST(Momentum, DecaysAtTheDragRateThroughALubricatedCollision) {
  momentum_decays_at_the_drag_rate(Lubrication({1.0, 0.025, 0.25}));
}

TEST(KineticEnergy, OnlyDecreasesInAQuiescentFluid) {
  // No driving, no external force: drag and lubrication dissipate, contacts store and return
  // energy; kinetic plus contact energy never grows (semi-implicit stepping at a fine step).
  auto sys = free_system<Lubrication, Disc>({Disc{1.0}, Disc{1.0}}, 5.0, 0.0,
                                            Lubrication({1.0, 0.025, 0.25}));
  const state_type x0{0.0, 0.0, 0.0, 1.3, 0.1, 0.0, 2.0, 0.0, 0.5, -1.0, 0.0, -0.5};
  IntegratorSettings s;
  s.dt = 1e-5;
  s.max_displacement = 1.0;
  NewtonianSimulation<Disc, Hookean, Lubrication, Unbounded, SemiImplicitEuler> sim(std::move(sys),
                                                                                    x0, s);
  double last = sim.system().kinetic_energy(sim.state());
  for (int k = 1; k <= 40; ++k) {
    sim.advance_to(0.01 * k);
    const auto& rec = sim.evaluate_now();
    const double e =
        sim.system().kinetic_energy(sim.state()) + 0.5 * 1e3 * rec.overlap_max * rec.overlap_max;
    EXPECT_LE(e, last * (1.0 + 1e-3)) << k;
    last = e;
  }
}

TEST(SmallStokesNumber, AWalledPackingFollowsTheDragOnlyOverdampedRun) {
  // The same compressed drag-only packing under stress control, overdamped (explicit Euler) and
  // Newtonian at St = 1e-2, 1e-3 (semi-implicit Euler, same step), started from the overdamped
  // velocities: the wall's strain after 5 time units differs by O(St).
  auto od = testing::walled_scene<Ellipse, Ellipse, Euler>(
      40, 2.0, 0.4, 3, Driving{Control::pressure, 0.05, 1.0, 0.0}, IntegratorSettings{.dt = 2e-3});
  od.advance_to(40.0);
  // sigma above the prepared state's shear stress (about 0.3 P at this rate between these walls),
  // so that the packing flows forward from the start
  od.set_driving(Driving{Control::stress, 0.0, 0.0, 0.6});
  state_type v0;
  od.system().force_rebuild(od.state());
  od.system().evaluate(od.state(), v0, od.time());
  const double gammadot = od.system().last_evaluation().shear_rate;
  ASSERT_GT(gammadot, 0.0);
  double ab = 0.0;
  for (const auto& s : od.system().particles().shape) ab += s.length() * s.width();
  const double sqrt_ab = std::sqrt(ab / 40.0);
  const std::int32_t n = od.system().particle_count();
  const double x_top0 = od.state()[3 * n];

  using Walls = RoughWalls<Ellipse>;
  using Sys = NewtonianSystem<Ellipse, Hookean, StokesDrag, Walls>;
  auto newtonian_strain = [&](double stokes) {
    Sys::params prm;
    prm.density = density_from_stokes(stokes, 1.0, gammadot, sqrt_ab);
    Sys sys(od.system().particles(), od.system().boundary(), Hookean({1e3}), StokesDrag({1.0}), prm,
            od.system().driving());
    state_type x = sys.initial_state(od.state());
    for (std::int32_t k = 0; k < 3 * n; ++k) x[sys.position_size() + k] = v0[k];
    IntegratorSettings s;
    s.dt = 2e-3;
    s.max_displacement = 1.0;
    NewtonianSimulation<Ellipse, Hookean, StokesDrag, Walls, SemiImplicitEuler> sim(
        std::move(sys), x, s, od.time());
    sim.advance_to(od.time() + 5.0);
    return sim.state()[3 * n] - x_top0;
  };
  const double s_od = [&] {
    auto copy = od;
    copy.advance_to(od.time() + 5.0);
    return copy.state()[3 * n] - x_top0;
  }();
  ASSERT_GT(s_od, 0.05);
  const double d0 = std::abs(newtonian_strain(0.0) - s_od);
  const double d2 = std::abs(newtonian_strain(1e-2) - s_od);
  const double d3 = std::abs(newtonian_strain(1e-3) - s_od);
  EXPECT_LT(d0, 1e-9 * s_od);  // density 0 is the overdamped Euler step
  EXPECT_GT(d2, 0.0);
  EXPECT_LT(d3, 0.3 * d2);  // O(St): ten times smaller St, several times closer
  EXPECT_LT(d3, 0.02 * s_od);
}

TEST(NumericalError, ANaNVelocityInTheStateIsReportedWithItsParticleBeforeTheGeometry) {
  auto od = testing::walled_scene<Ellipse, Ellipse, Euler>(
      20, 2.0, 0.4, 5, Driving{Control::pressure, 0.05, 1.0, 0.0}, IntegratorSettings{.dt = 1e-3});
  using Walls = RoughWalls<Ellipse>;
  NewtonianSystem<Ellipse, Hookean, StokesDrag, Walls>::params prm;
  prm.density = 1.0;
  NewtonianSystem<Ellipse, Hookean, StokesDrag, Walls> nw(
      od.system().particles(), od.system().boundary(), Hookean({1e3}), StokesDrag({1.0}), prm,
      od.system().driving());
  state_type x = nw.initial_state(od.state());
  nw.force_rebuild(x);
  x[nw.position_size() + 3 * 4] = std::numeric_limits<double>::quiet_NaN();  // u of particle 4
  state_type dxdt;
  try {
    nw.evaluate(x, dxdt, 2.5);
    ADD_FAILURE() << "no NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.particle(), 4);
    EXPECT_EQ(e.time(), 2.5);
    EXPECT_EQ(e.quantity(), "u");
  }
  x = nw.initial_state(od.state());
  x[3 * 6 + 1] = std::numeric_limits<double>::infinity();  // y of particle 6
  try {
    nw.force_rebuild(x);  // before any cell index is computed from it
    ADD_FAILURE() << "no NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.particle(), 6);
    EXPECT_EQ(e.quantity(), "y");
  }
}

}  // namespace
}  // namespace shearjam
