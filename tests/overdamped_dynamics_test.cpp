// labels: unit dynamics
// The overdamped engine: wall driving closures, periodicity, rigid walls, reversals, determinism
// and the convergence order of every integrator policy.
#include <gtest/gtest.h>

#include <boost/numeric/odeint/stepper/runge_kutta_cash_karp54.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <shearjam/observables/observables.hpp>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

using testing::walled_scene;

Driving stress(double sigma) { return {Control::stress, 0.0, 0.0, sigma}; }
Driving rate(double g) { return {Control::rate, g, 0.0, 0.0}; }
Driving pressure(double g, double p) { return {Control::pressure, g, p, 0.0}; }

TEST(StressControl, WithoutParticlesTheShearRateIsSigmaOverEta) {
  std::mt19937_64 rng(3);
  using Walls = RoughWalls<Disc>;
  Walls walls = Walls::generate(12.0, 1.0, 1.0, 0.5, 1.5, rng);
  StokesDrag hydro(StokesDrag::params{2.5});
  using System = OverdampedSystem<Disc, Hookean, StokesDrag, Walls>;
  System::params prm;
  prm.eta_f = 2.5;
  System sys(Particles<Disc, StokesDrag>{}, walls, Hookean({1e3}), hydro, prm, stress(0.7));
  const double H = 10.0;
  Simulation<Disc, Hookean, StokesDrag, Walls, Euler> sim(std::move(sys), {0.0, H},
                                                          IntegratorSettings{.dt = 0.25});
  const EvaluationRecord& rec = sim.evaluate_now();
  EXPECT_EQ(rec.shear_rate, 0.7 / 2.5);
  sim.advance_to(2.0);
  EXPECT_DOUBLE_EQ(sim.state()[0], 0.7 / 2.5 * H * 2.0);
  EXPECT_EQ(sim.state()[1], H);
}

/// Contact force of all flowing particles on the top wall, by brute force over every pair.
template <class Sim>
Vec2 brute_force_top_wall_force(const Sim& sim) {
  const auto& sys = sim.system();
  const auto& x = sim.state();
  const double L = sys.boundary().length();
  Vec2 f{0.0, 0.0};
  for (std::int32_t i = 0; i < sys.particle_count(); ++i) {
    const Pose pi{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]};
    for (std::int32_t w = sys.bottom_wall_count(); w < sys.wall_count(); ++w) {
      Pose pw = sys.wall_pose(x, w);
      pw.centre.x() -= L * std::nearbyint((pw.centre.x() - pi.centre.x()) / L);
      const auto g = contact(sys.particles().shape[i], pi, sys.wall_shape(w), pw);
      if (g.signed_distance < 0.0) f += sys.contact_law().force(-g.signed_distance) * g.normal;
    }
  }
  return f;
}

TEST(StressControl, TopWallForceBalanceHoldsToRoundOff) {
  auto sim = walled_scene<Ellipse, Ellipse, CashKarp54>(
      60, 2.0, 0.4, 11, pressure(0.05, 1.0),
      IntegratorSettings{.dt = 1e-3, .abs_tol = 1e-7, .rel_tol = 1e-7});
  sim.advance_to(60.0);  // compress until the particles press on the walls
  sim.set_driving(stress(0.2));
  const double L = sim.system().boundary().length();
  int loaded = 0;
  for (int k = 1; k <= 10; ++k) {
    sim.advance_to(sim.time() + 0.5);
    const EvaluationRecord rec = sim.evaluate_now();
    // The neighbour list misses no contact: the force equals a brute-force sum over all pairs.
    const Vec2 f = brute_force_top_wall_force(sim);
    EXPECT_NEAR(rec.force_top.x(), f.x(), 1e-12 * (f.norm() + 1.0));
    EXPECT_NEAR(rec.force_top.y(), f.y(), 1e-12 * (f.norm() + 1.0));
    // The closure: sigma L + F_x - eta gammadot L = 0 up to the rounding of its own terms.
    const double residual = 0.2 * L + rec.force_top.x() - 1.0 * rec.shear_rate * L;
    EXPECT_LE(std::abs(residual),
              8 * std::numeric_limits<double>::epsilon() * (0.2 * L + std::abs(rec.force_top.x())));
    loaded += std::abs(f.x()) > 0.0 ? 1 : 0;
  }
  EXPECT_GE(loaded, 8) << "the particles hardly touch the top wall: the test is nearly vacuous";
}

TEST(StressControl, JammedPackingArrestsWithoutStallingTheStepper) {
  auto sim = walled_scene<Disc, Disc, Dopri5>(
      40, 1.0, 0.4, 5, pressure(0.0, 20.0),
      IntegratorSettings{.dt = 1e-3, .abs_tol = 1e-8, .rel_tol = 1e-8});
  // A jammed packing: compress at 20 P, then relax at P = 1 (k = 1e3 P), no shear. (Compressed
  // at P = 1 only, the packing of these impermeable walls had Z = 2.7 and yielded at sigma =
  // 0.01 P for a strain of 0.5 before it arrested: not yet jammed.)
  sim.advance_to(100.0);
  sim.set_driving(pressure(0.0, 1.0));
  sim.advance_to(200.0);
  auto obs = measure(sim, {});
  ASSERT_GT(obs.phi, 0.8) << "the packing did not compress";
  ASSERT_GT(obs.pressure_top, 0.5);
  sim.set_driving(stress(0.01));  // far below the yield stress of frictionless discs
  const long steps_before = sim.steps();
  sim.advance_to(sim.time() + 500.0);
  const double gdot = sim.evaluate_now().shear_rate;
  EXPECT_LT(std::abs(gdot), 1e-3 * 0.01) << "a jammed packing should not flow";
  EXPECT_LT(sim.steps() - steps_before, 200000) << "the stepper crawled instead of stepping out";
}

TEST(PeriodicBoundary, TranslatingTheSceneByHalfTheBoxChangesNoDerivative) {
  auto sim = walled_scene<Ellipse, Ellipse, CashKarp54>(
      80, 3.0, 0.4, 21, pressure(0.05, 1.0),
      IntegratorSettings{.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 1e-6});
  sim.advance_to(40.0);
  sim.set_driving(stress(0.3));
  const EvaluationRecord ra = sim.evaluate_now();
  ASSERT_GT(ra.contacts_flowing, 10);
  state_type da(sim.state().size());
  auto sys_a = sim.system();
  sys_a.force_rebuild(sim.state());
  sys_a.evaluate(sim.state(), da, 0.0);

  // The same scene with every body shifted by L/2: the particles that straddled x = 0 now sit in
  // the middle of the box and vice versa.
  const double L = sim.system().boundary().length();
  auto walls = sim.system().boundary();
  for (auto& w : walls.bottom) w.x += 0.5 * L;
  for (auto& w : walls.top) w.x += 0.5 * L;
  state_type xb = sim.state();
  const std::int32_t n = sim.system().particle_count();
  for (std::int32_t i = 0; i < n; ++i) xb[3 * i] += 0.5 * L;
  using System = typename decltype(sim)::system_type;
  System sys_b(sim.system().particles(), walls, sim.system().contact_law(),
               sim.system().hydrodynamics(), sim.system().parameters(), stress(0.3));
  sys_b.force_rebuild(xb);
  state_type db(xb.size());
  sys_b.evaluate(xb, db, 0.0);
  EXPECT_EQ(sys_b.last_evaluation().contacts_flowing, ra.contacts_flowing);
  EXPECT_EQ(sys_b.last_evaluation().contacts_wall, ra.contacts_wall);
  double scale = 0.0;
  for (double v : da) scale = std::max(scale, std::abs(v));
  for (std::size_t k = 0; k < da.size(); ++k) EXPECT_NEAR(da[k], db[k], 1e-9 * scale) << k;
}

TEST(PeriodicBoundary, DiscsInContactAcrossTheSeamFeelTheSameForce) {
  using System = OverdampedSystem<Disc, Hookean, StokesDrag, Unbounded>;
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Disc, StokesDrag> p;
  p.add(Disc(1.0), hydro);
  p.add(Disc(1.2), hydro);
  System sys(p, Unbounded{10.0}, Hookean({100.0}), hydro, {}, rate(0.0));
  auto derivative = [&](double xa, double xb) {
    state_type x{xa, 0.3, 0.0, xb, 0.1, 0.0}, d(6);
    sys.force_rebuild(x);
    sys.evaluate(x, d, 0.0);
    return d;
  };
  const state_type across = derivative(0.2, 9.4);  // 0.8 apart through the seam
  const state_type inside = derivative(5.2, 4.4);
  ASSERT_GT(std::abs(across[0]), 1.0) << "the discs should overlap by 0.3";
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(across[k], inside[k], 1e-12) << k;
}

TEST(RoughWalls, WallParticlesMoveRigidlyWithTheirWall) {
  auto sim = walled_scene<Ellipse, Ellipse, RungeKutta4>(30, 2.0, 0.5, 8, rate(0.5),
                                                         IntegratorSettings{.dt = 1e-3});
  const auto& sys = sim.system();
  const state_type x0 = sim.state();
  sim.advance_to(1.0);
  const state_type& x1 = sim.state();
  const std::int32_t n = sys.particle_count();
  const double H = x0[3 * n + 1];
  EXPECT_NEAR(x1[3 * n], 0.5 * H * 1.0, 1e-12 * H);  // top wall at gammadot H t
  EXPECT_EQ(x1[3 * n + 1], H);                       // rate control: H fixed
  for (std::int32_t w = 0; w < sys.wall_count(); ++w) {
    const Pose p0 = sys.wall_pose(x0, w), p1 = sys.wall_pose(x1, w);
    const Vec2 expected = w < sys.bottom_wall_count() ? p0.centre : p0.centre + Vec2{0.5 * H, 0.0};
    EXPECT_NEAR((p1.centre - expected).norm(), 0.0, 1e-12 * H) << w;
    EXPECT_EQ(p1.theta, p0.theta);
  }
}

TEST(Reversal, FlippingSigmaRestartsTheFsalStepperExactly) {
  IntegratorSettings s{.dt = 1e-3, .abs_tol = 1e-9, .rel_tol = 1e-9};
  auto a = walled_scene<Disc, Disc, Dopri5>(50, 1.0, 0.4, 4, pressure(0.1, 1.0), s);
  a.advance_to(5.0);
  a.set_driving(stress(0.3));
  a.advance_to(7.0);
  // Run B starts from A's state at the reversal with the reversed stress and a fresh stepper.
  auto b = a;
  b.set_driving(stress(-0.3));
  a.set_driving(stress(-0.3));
  b.stepping().set_next_dt(a.stepping().next_dt());
  b.set_state(a.state());
  a.advance_to(8.0);
  b.advance_to(8.0);
  ASSERT_EQ(a.state().size(), b.state().size());
  EXPECT_EQ(0, std::memcmp(a.state().data(), b.state().data(), a.state().size() * sizeof(double)))
      << "after a reversal the stepper must not reuse the derivative cached before it";
  EXPECT_LT(a.evaluate_now().shear_rate, 0.0);
}

TEST(Determinism, TheSameSeedGivesABitIdenticalTimeSeries) {
  auto run = [] {
    auto sim = walled_scene<Ellipse, Ellipse, CashKarp54>(
        60, 3.0, 0.4, 99, pressure(0.1, 1.0),
        IntegratorSettings{.dt = 1e-3, .abs_tol = 1e-7, .rel_tol = 1e-7});
    std::vector<double> series;
    for (int k = 1; k <= 20; ++k) {
      sim.advance_to(0.25 * k);
      const auto v = measure(sim, {}).values();
      series.insert(series.end(), v.begin(), v.end());
    }
    return series;
  };
  const auto first = run(), second = run();
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(0, std::memcmp(first.data(), second.data(), first.size() * sizeof(double)));
}

// ---- convergence order
// --------------------------------------------------------------------------- A small smooth scene:
// three ellipses in unbounded shear, two of them overlapping softly for the whole window (Hookean
// contacts are smooth while they persist).
using SmoothSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, Unbounded>;

SmoothSystem smooth_system() {
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Ellipse, StokesDrag> p;
  p.add(Ellipse(1.2, 0.5), hydro);
  p.add(Ellipse(1.0, 0.4), hydro);
  p.add(Ellipse(0.9, 0.3), hydro);
  return SmoothSystem(p, Unbounded{50.0}, Hookean({5.0}), hydro, {}, rate(1.0));
}
const state_type smooth_x0{0.0, 0.0, 0.3, 0.3, 0.35, -0.4, 3.0, 1.0, 1.0};
constexpr double smooth_T = 0.4;

template <class Integrator>
state_type run_smooth(IntegratorSettings s) {
  Simulation<Ellipse, Hookean, StokesDrag, Unbounded, Integrator> sim(smooth_system(), smooth_x0,
                                                                      s);
  sim.advance_to(smooth_T);
  return sim.state();
}

double distance(const state_type& a, const state_type& b) {
  double d = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

const state_type& smooth_reference() {
  static const state_type ref = run_smooth<RungeKutta4>({.dt = smooth_T / 4096});
  return ref;
}

TEST(ConvergenceOrder, SmoothSceneKeepsItsContactThroughTheWindow) {
  auto sys = smooth_system();
  state_type d(9);
  sys.force_rebuild(smooth_reference());
  sys.evaluate(smooth_reference(), d, smooth_T);
  EXPECT_EQ(sys.last_evaluation().contacts_flowing, 1);
}

template <class Integrator>
double observed_order(double dt) {
  const double e1 = distance(run_smooth<Integrator>({.dt = dt}), smooth_reference());
  const double e2 = distance(run_smooth<Integrator>({.dt = dt / 2}), smooth_reference());
  return std::log2(e1 / e2);
}

TEST(ConvergenceOrder, EulerIsFirstOrder) {
  EXPECT_NEAR(observed_order<Euler>(smooth_T / 64), 1.0, 0.1);
}
TEST(ConvergenceOrder, RungeKutta4IsFourthOrder) {
  EXPECT_NEAR(observed_order<RungeKutta4>(smooth_T / 8), 4.0, 0.3);
}

template <class ErrorStepper>
double fixed_step_order(double dt) {
  auto run = [](double h) {
    auto sys = smooth_system();
    state_type x = smooth_x0;
    ErrorStepper stepper;
    sys.force_rebuild(x);
    const int n = static_cast<int>(std::lround(smooth_T / h));
    for (int k = 0; k < n; ++k) {
      sys.refresh_neighbours(x);
      stepper.do_step(std::ref(sys), x, k * h, h);
    }
    return x;
  };
  const double e1 = distance(run(dt), smooth_reference());
  const double e2 = distance(run(dt / 2), smooth_reference());
  return std::log2(e1 / e2);
}

// Measured between h = T/4 and T/8, where both errors are well above round-off (at T/8 the
// errors approach 1e-15 and the ratio flattens). Dormand-Prince's leading error term is small on
// this scene, so its observed order is pre-asymptotically above 5 (6.6 at T, 5.8 at T/4); the
// check is that it is at least fifth order.
TEST(ConvergenceOrder, CashKarpAndDormandPrinceStepsAreFifthOrder) {
  namespace odeint = boost::numeric::odeint;
  EXPECT_NEAR(fixed_step_order<odeint::runge_kutta_cash_karp54<state_type>>(smooth_T / 4), 5.0,
              0.3);
  const double dp = fixed_step_order<odeint::runge_kutta_dopri5<state_type>>(smooth_T / 4);
  EXPECT_GE(dp, 4.7);
  EXPECT_LE(dp, 6.0);
}

template <class Integrator>
void expect_error_follows_tolerance() {
  const double e_loose = distance(
      run_smooth<Integrator>({.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 1e-6}), smooth_reference());
  const double e_tight = distance(
      run_smooth<Integrator>({.dt = 1e-3, .abs_tol = 1e-8, .rel_tol = 1e-8}), smooth_reference());
  EXPECT_LT(e_loose, 1e-5);
  EXPECT_LT(e_tight, e_loose / 10.0);
}

TEST(ConvergenceOrder, ControlledSteppersMeetTheirTolerance) {
  expect_error_follows_tolerance<CashKarp54>();
  expect_error_follows_tolerance<Dopri5>();
  expect_error_follows_tolerance<Dopri5Dense>();
}

TEST(ConvergenceOrder, CappedEulerIsFirstOrderInTheDisplacementCap) {
  auto run = [](double cap) {
    return run_smooth<CappedEuler>({.dt = 1.0, .max_displacement = cap});
  };
  const double e1 = distance(run(2e-4), smooth_reference());
  const double e2 = distance(run(1e-4), smooth_reference());
  EXPECT_NEAR(std::log2(e1 / e2), 1.0, 0.15);
}

// ---- Jeffery orbit through the whole engine --------------------------------------------------
TEST(JefferyOrbit, AFreeEllipseTurnsHalfWayInStrainPiAlphaPlusInverse) {
  for (double alpha : {1.5, 3.0, 5.0}) {
    StokesDrag hydro(StokesDrag::params{1.0});
    Particles<Ellipse, StokesDrag> p;
    p.add(Ellipse(1.0, 1.0 / alpha), hydro);
    using System = OverdampedSystem<Ellipse, Hookean, StokesDrag, Unbounded>;
    const double gdot = 0.8;
    System sys(p, Unbounded{100.0}, Hookean({1.0}), hydro, {}, rate(gdot));
    Simulation<Ellipse, Hookean, StokesDrag, Unbounded, Dopri5> sim(
        sys, {0.0, 0.0, 0.5 * pi}, {.dt = 1e-3, .abs_tol = 1e-13, .rel_tol = 1e-13});
    const double T = pi * (alpha + 1.0 / alpha) / gdot;
    sim.advance_to(T);
    EXPECT_NEAR(sim.state()[2], 0.5 * pi - pi, 1e-7) << alpha;  // clockwise half turn
    EXPECT_EQ(sim.state()[1], 0.0);
  }
}

TEST(JefferyOrbit, AFreeDiscTurnsAtMinusHalfTheShearRate) {
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Disc, StokesDrag> p;
  p.add(Disc(1.0), hydro);
  using System = OverdampedSystem<Disc, Hookean, StokesDrag, Unbounded>;
  System sys(p, Unbounded{100.0}, Hookean({1.0}), hydro, {}, rate(2.0));
  state_type d(3);
  sys.force_rebuild({0.0, 1.5, 0.0});
  sys.evaluate({0.0, 1.5, 0.0}, d, 0.0);
  EXPECT_EQ(d[2], -1.0);
  EXPECT_EQ(d[0], 3.0);  // moves with the fluid, u = gammadot y
}

}  // namespace
}  // namespace shearjam
