// labels: stability
// Hard cases that must stay stable (issue 6): extreme stiffness, degenerate and extreme aspect
// ratios, near-parallel and tip-on-flank contacts, squeezed particles, a jammed packing under
// stress control, a reversal exactly at an output time, sigma = 0, contacts across the periodic
// seam (and a particle longer than the box rejected), and a non-finite number
// caught where it appears. Each case runs to completion without NaN and without a stalled
// adaptive stepper, and checks a physically sensible result. Lubrication cases (gap closing to
// zero, contact opening and closing) live with the lubrication tests (LubricationHardCases).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <policies/hydro/lubrication.hpp>
#include <policies/integrator/implicit_euler.hpp>
#include <policies/integrator/semi_implicit_euler.hpp>
#include <shearjam/newtonian_system.hpp>
#include <shearjam/observables/observables.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
#include <tuple>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

using testing::walled_scene;
using Walls = RoughWalls<Ellipse>;
using EllipseSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, Walls>;
template <class I>
using EllipseSim = Simulation<Ellipse, Hookean, StokesDrag, Walls, I>;
using FreeSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, Unbounded>;
template <class I>
using FreeSim = Simulation<Ellipse, Hookean, StokesDrag, Unbounded, I>;

Driving stress(double sigma) { return {Control::stress, 0.0, 0.0, sigma}; }
Driving rate(double g) { return {Control::rate, g, 0.0, 0.0}; }
Driving pressure(double g, double p) { return {Control::pressure, g, p, 0.0}; }

template <class Sim>
void expect_finite_state(const Sim& sim) {
  for (std::size_t k = 0; k < sim.state().size(); ++k)
    ASSERT_TRUE(std::isfinite(sim.state()[k])) << "state entry " << k << " at t = " << sim.time();
}

/// A dense packing: n ellipses of aspect alpha in a box of L / H = box_aspect (at placement)
/// compressed at P = 20 (k = 1e3) and relaxed at P = 1; then rebuilt with stiffness k (k / P) and
/// relaxed again at P = 1. Cached per case.
struct Packed {
  Particles<Ellipse, StokesDrag> particles;
  Walls walls;
  state_type x;
  double t = 0.0;
};
double placement_phi(double alpha) { return alpha >= 10.0 ? 0.3 : 0.4; }

const Packed& packed(int n, double alpha, unsigned seed, double box_aspect = 1.0) {
  static std::map<std::tuple<int, double, unsigned, double>, Packed> cache;
  auto it = cache.find({n, alpha, seed, box_aspect});
  if (it != cache.end()) return it->second;
  // Slender ellipses (alpha >= 10) are placed at phi 0.3: at 0.4 a thin box (L / H = 4) with
  // impermeable walls left no room for the last needles of a random placement.
  const double phi0 = placement_phi(alpha);
  const double t_compress = 10.0;
  auto sim = walled_scene<Ellipse, Ellipse, Dopri5>(n, alpha, phi0, seed, pressure(0.0, 20.0),
                                                    {.dt = 1e-4, .abs_tol = 1e-5, .rel_tol = 0},
                                                    1e3, box_aspect);
  sim.advance_to(t_compress);
  sim.set_driving(pressure(0.0, 1.0));
  sim.advance_to(t_compress + 10.0);
  Packed p{sim.system().particles(), sim.system().boundary(), sim.state(), sim.time()};
  return cache.emplace(std::tuple{n, alpha, seed, box_aspect}, std::move(p)).first->second;
}

template <class I>
EllipseSim<I> from_packed(const Packed& p, double k, Driving d, IntegratorSettings is) {
  StokesDrag hydro(StokesDrag::params{1.0});
  EllipseSystem sys(p.particles, p.walls, Hookean({k}), hydro, EllipseSystem::params{}, d);
  return EllipseSim<I>(std::move(sys), p.x, is, p.t);
}

/// From a packing: relax at P = 1 with stiffness k, then shear at constant sigma; returns the
/// observables at the end of each stage.
template <class Integrator>
std::pair<Observables, Observables> compress_then_shear(int n, double aspect, double k,
                                                        unsigned seed, double t_relax,
                                                        double t_shear, double sigma,
                                                        IntegratorSettings is,
                                                        double box_aspect = 1.0) {
  auto sim =
      from_packed<Integrator>(packed(n, aspect, seed, box_aspect), k, pressure(0.0, 1.0), is);
  sim.advance_to(sim.time() + t_relax);
  expect_finite_state(sim);
  const Observables compressed = measure(sim, {});
  sim.set_driving(stress(sigma));
  sim.advance_to(sim.time() + t_shear);
  expect_finite_state(sim);
  return {compressed, measure(sim, {})};
}

/// The overlap of two ellipses of the same contact at a time: geometry of a pair in a free sim.
template <class Sim>
double pair_overlap(const Sim& sim, int i, int j) {
  const auto& x = sim.state();
  const auto& sh = sim.system().particles().shape;
  const auto g = contact(sh[i], Pose{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]}, sh[j],
                         Pose{Vec2{x[3 * j], x[3 * j + 1]}, x[3 * j + 2]});
  return -g.signed_distance;
}

template <class I>
FreeSim<I> free_scene(const std::vector<std::pair<Ellipse, Pose>>& bodies, double k, Driving d,
                      IntegratorSettings is) {
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Ellipse, StokesDrag> particles;
  state_type x;
  for (const auto& [s, p] : bodies) {
    particles.add(s, hydro);
    x.insert(x.end(), {p.centre.x(), p.centre.y(), p.theta});
  }
  FreeSystem sys(std::move(particles), Unbounded{}, Hookean({k}), hydro, FreeSystem::params{}, d);
  return FreeSim<I>(std::move(sys), x, is);
}

IntegratorSettings tight() { return IntegratorSettings{.dt = 1e-4, .abs_tol = 1e-9, .rel_tol = 0}; }

// ---- contact stiffness -------------------------------------------------------------------------

TEST(Stiffness, VeryStiffContactsKOverP1e5CompressAndShearWithoutNaN) {
  const double k = 1e5;
  for (int pass = 0; pass < 2; ++pass) {
    const auto [c, s] =
        pass == 0 ? compress_then_shear<Dopri5>(24, 3.0, k, 11, 2.0, 2.0, 0.1,
                                                {.dt = 1e-5, .abs_tol = 1e-6, .rel_tol = 0})
                  : compress_then_shear<CappedEuler>(24, 3.0, k, 11, 2.0, 2.0, 0.1,
                                                     {.dt = 1e-5, .max_displacement = 0.005});
    EXPECT_GT(c.phi, 0.6) << "pass " << pass << ": the packing did not compress";
    // Overlaps scale as P <a> / k: at k / P = 1e5 far below a percent of a width.
    EXPECT_LT(c.max_overlap, 1e-2) << "pass " << pass;
    EXPECT_LT(s.max_overlap, 1e-2) << "pass " << pass;
    EXPECT_GT(s.strain, 0.0) << "pass " << pass << ": sigma > 0 must shear forward";
  }
}

// The implicit stepper at k / P = 1e5 (issue 8): the same checks, with steps far above the
// explicit limit (the first trial step is 1e-5, it grows by itself).
TEST(Stiffness, VeryStiffContactsKOverP1e5WithImplicitEuler) {
  IntegratorSettings is{.dt = 1e-5, .abs_tol = 1e-9};
  const auto [c, s] = compress_then_shear<ImplicitEuler>(24, 3.0, 1e5, 11, 2.0, 2.0, 0.1, is);
  EXPECT_GT(c.phi, 0.6) << "the packing did not compress";
  EXPECT_LT(c.max_overlap, 1e-2);
  EXPECT_LT(s.max_overlap, 1e-2);
  EXPECT_GT(s.strain, 0.0) << "sigma > 0 must shear forward";
}

TEST(Stiffness, VerySoftContactsKOverP1e1CompressAndShearWithoutNaN) {
  const auto [c, s] = compress_then_shear<Dopri5>(24, 3.0, 10.0, 11, 10.0, 10.0, 0.1,
                                                  {.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0});
  // Soft particles overlap much more (about P <a> / k = 0.1 <a> = 0.3 <b>), so the packing
  // compresses further than with hard ones, but no particle passes through another.
  EXPECT_GT(c.phi, 0.7);
  EXPECT_GT(c.max_overlap, 1e-2) << "k / P = 10 must give visible overlaps";
  EXPECT_LT(c.max_overlap, 1.0) << "a particle passed through another";
  EXPECT_LT(s.max_overlap, 1.0);
  EXPECT_GT(s.strain, 0.0);
}

// ---- aspect ratios -----------------------------------------------------------------------------

class AspectRatio : public ::testing::TestWithParam<double> {};

TEST_P(AspectRatio, CompressesAndShearsWithSensibleObservables) {
  const double alpha = GetParam();
  // alpha = 10 with 12 particles needs a box of L / H = 4 at placement (L = 2.8). At L / H = 1
  // (L = 1.38, particles up to 1.3 long) a pair touched through two periodic images at once; the
  // nearest-image list saw only one contact, the force jumped whenever the nearer image flipped
  // (|dx| crossing L / 2), Dormand-Prince rejected about half its steps, and its stages landed on
  // deep overlaps that the common-normal solver resolved with its global safeguard (about 7 calls
  // per evaluation at P = 1, 60-100 us per evaluation for 12 particles): past 80 s of CPU.
  const bool slender = alpha >= 10.0;
  const auto [c, s] =
      compress_then_shear<Dopri5>(slender ? 12 : 24, alpha, 1e3, 5, 5.0, 5.0, 0.1,
                                  {.dt = 1e-4, .abs_tol = 1e-6, .rel_tol = 0}, slender ? 4.0 : 1.0);
  // compressed: 1.5 times the placement's packing fraction (0.6 from 0.4; slender needles from
  // 0.3 jam looser, at 0.59 here)
  EXPECT_GT(c.phi, 1.5 * placement_phi(alpha)) << "alpha = " << alpha;
  EXPECT_LT(c.phi, 1.0) << "alpha = " << alpha;
  EXPECT_LT(c.max_overlap, 0.1) << "alpha = " << alpha;
  EXPECT_GT(c.pressure_top, 0.0) << "alpha = " << alpha;
  EXPECT_GE(s.S2, 0.0);
  EXPECT_LE(s.S2, 1.0 + 1e-12);
  EXPECT_GT(s.strain, 0.0) << "alpha = " << alpha;
}

std::string aspect_name(const ::testing::TestParamInfo<double>& p) {
  static const char* const names[] = {"ExactlyOne", "OnePlus1em9", "Five", "Ten"};
  return names[p.index];
}
INSTANTIATE_TEST_SUITE_P(Stability, AspectRatio, ::testing::Values(1.0, 1.0 + 1e-9, 5.0, 10.0),
                         aspect_name);

TEST(AspectRatio, DragAndJefferyRateAreContinuousAtAlphaOne) {
  // alpha = 1 and alpha = 1 + 1e-9 are the same particle to 1e-9: their drag constants and their
  // free rotation rate must agree to about that, not jump (0/0 in closed forms near alpha = 1).
  StokesDrag hydro(StokesDrag::params{1.0});
  const auto c1 = hydro.constants(1.0, 1.0);
  const auto c2 = hydro.constants(1.0 + 1e-9, 1.0);
  for (auto [a, b] : {std::pair{c1.zeta_a, c2.zeta_a}, std::pair{c1.zeta_b, c2.zeta_b},
                      std::pair{c1.zeta_Mr, c2.zeta_Mr}, std::pair{c1.zeta_Ma, c2.zeta_Ma},
                      std::pair{c1.zeta_Mb, c2.zeta_Mb}}) {
    ASSERT_TRUE(std::isfinite(a) && std::isfinite(b));
    EXPECT_NEAR(a, b, 1e-6 * std::abs(a));
  }
}

// ---- awkward contacts --------------------------------------------------------------------------

TEST(AwkwardContacts, NearParallelElongatedEllipsesPressedTogetherSeparateCleanly) {
  // Two alpha = 10 ellipses side by side, 1e-7 rad from parallel, overlapping by 5 % of a width.
  const Ellipse e(2.0, 0.2);
  auto sim = free_scene<Dopri5>({{e, Pose{Vec2{0.0, 0.0}, 1e-7}}, {e, Pose{Vec2{0.0, 0.19}, 0.0}}},
                                1e3, rate(0.0), tight());
  const double delta0 = pair_overlap(sim, 0, 1);
  ASSERT_NEAR(delta0, 0.01, 1e-6);
  const auto& rec = sim.evaluate_now();
  (void)rec;
  const auto& f = sim.system().contact_forces();
  EXPECT_NEAR(f.fx()[0] + f.fx()[1], 0.0, 1e-12) << "contact forces are not equal and opposite";
  EXPECT_NEAR(f.fy()[0] + f.fy()[1], 0.0, 1e-12);
  EXPECT_LT(f.fy()[0], 0.0) << "the lower ellipse must be pushed down";
  EXPECT_LT(std::abs(f.fx()[0]), 1e-3 * std::abs(f.fy()[0])) << "the normal must be about y";
  double previous = delta0;
  for (int k = 1; k <= 20; ++k) {
    sim.advance_to(0.05 * k);
    expect_finite_state(sim);
    const double d = pair_overlap(sim, 0, 1);
    EXPECT_LE(d, previous + 1e-12) << "the overlap grew at t = " << sim.time();
    previous = d;
  }
  EXPECT_LT(previous, 1e-3 * delta0) << "the pair did not separate";
  EXPECT_LT(std::abs(sim.state()[2] - 1e-7), 1e-4) << "a symmetric push must not spin them";
}

TEST(AwkwardContacts, TipOnFlankContactPushesAlongTheFlankNormalAndTurnsTheFlank) {
  // The tip of a vertical alpha = 5 ellipse pressed into the flank of a horizontal one, off its
  // centre at x0: the force is along the flank's normal (x0 / A^2, y0 / B^2) there and turns the
  // horizontal one clockwise.
  const Ellipse e(1.5, 0.3);
  const double A = 0.75, B = 0.15, x0 = 0.4, y0 = B * std::sqrt(1.0 - x0 * x0 / (A * A));
  const double overlap = 0.005;
  auto sim = free_scene<CashKarp54>(
      {{e, Pose{Vec2{0.0, 0.0}, 0.0}}, {e, Pose{Vec2{x0, y0 + A - overlap}, 0.5 * pi}}}, 1e3,
      rate(0.0), tight());
  ASSERT_GT(pair_overlap(sim, 0, 1), 0.5 * overlap);
  ASSERT_LT(pair_overlap(sim, 0, 1), 2.0 * overlap);
  sim.evaluate_now();
  const auto& f = sim.system().contact_forces();
  const double nx = x0 / (A * A), ny = y0 / (B * B);
  EXPECT_NEAR(f.fx()[1] / f.fy()[1], nx / ny, 0.05 * nx / ny) << "not along the flank normal";
  EXPECT_GT(f.fy()[1], 0.0) << "the tip is pushed up";
  EXPECT_NEAR(f.fx()[0] + f.fx()[1], 0.0, 1e-12);
  EXPECT_LT(f.torque()[0], 0.0) << "a push down at x > 0 turns the flank clockwise";
  sim.advance_to(2.0);
  expect_finite_state(sim);
  EXPECT_LT(pair_overlap(sim, 0, 1), 1e-3 * overlap);
}

TEST(AwkwardContacts, SmallParticleSqueezedBetweenTwoLargeOnesIsExpelledNotPassedThrough) {
  // A small disc-like ellipse overlapping two large ones on either side in a line: it is pushed
  // out sideways, or the large ones apart, never through one of them.
  const Ellipse big(3.0, 1.0), small(0.3, 0.25);
  auto sim = free_scene<Dopri5>({{big, Pose{Vec2{-0.62, 0.0}, 0.5 * pi}},
                                 {small, Pose{Vec2{0.0, 0.01}, 0.0}},
                                 {big, Pose{Vec2{0.62, 0.0}, 0.5 * pi}}},
                                1e3, rate(0.0), tight());
  ASSERT_GT(pair_overlap(sim, 0, 1), 0.0);
  ASSERT_GT(pair_overlap(sim, 1, 2), 0.0);
  sim.advance_to(5.0);
  expect_finite_state(sim);
  const auto& x = sim.state();
  EXPECT_LT(x[0], x[3]) << "the small particle passed through the left one";
  EXPECT_LT(x[3], x[6]) << "the small particle passed through the right one";
  EXPECT_LT(pair_overlap(sim, 0, 1), 1e-4);
  EXPECT_LT(pair_overlap(sim, 1, 2), 1e-4);
}

TEST(AwkwardContacts, SmallParticleSqueezedBetweenALargeOneAndTheWallStaysInside) {
  // Walls of flat ellipses; a small particle on the bottom wall under a large one pressed by the
  // top wall at P = 1: the small one stays between the bottom wall and the large one, and the
  // pressure on the top wall relaxes to P_ext.
  const double L = 4.0;
  Walls walls;
  walls.box_length = L;
  for (int k = 0; k < 4; ++k) {
    walls.bottom.push_back({Ellipse(1.0, 0.2), 0.5 + k, 0.0, 0.0});
    walls.top.push_back({Ellipse(1.0, 0.2), 0.5 + k, 0.0, 0.0});
  }
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Ellipse, StokesDrag> particles;
  particles.add(Ellipse(0.2, 0.2), hydro);  // small, on the bottom wall
  particles.add(Ellipse(3.0, 1.0), hydro);  // large, lying flat above it
  const double H = 0.1 + 0.2 + 0.5 + 0.1 - 0.01;
  state_type x0 = {1.5, 0.1 + 0.1 - 0.002, 0.0, 1.5, 0.3 + 0.5 - 0.004, 0.0, 0.0, H};
  EllipseSystem sys(std::move(particles), walls, Hookean({1e3}), hydro, EllipseSystem::params{},
                    pressure(0.0, 1.0));
  EllipseSim<Dopri5> sim(std::move(sys), x0, tight());
  sim.advance_to(200.0);
  expect_finite_state(sim);
  const auto& x = sim.state();
  EXPECT_GT(x[1], 0.0) << "the small particle went through the bottom wall";
  EXPECT_LT(x[1], x[4]) << "the small particle passed through the large one";
  const Observables o = measure(sim, {});
  EXPECT_NEAR(o.pressure_top, 1.0, 0.05) << "the top wall is not at rest under P_ext";
  EXPECT_LT(o.max_overlap, 0.05);
}

// ---- stress control, reversal, sigma = 0 -----------------------------------------------------

/// A jammed packing: 40 ellipses compressed at P = 1 without shear.
template <class I>
EllipseSim<I> jammed_packing(IntegratorSettings is) {
  auto sim = from_packed<I>(packed(40, 3.0, 21), 1e3, pressure(0.0, 1.0), is);
  sim.advance_to(sim.time() + 10.0);
  return sim;
}

template <class I>
void jammed_packing_reports_arrest(IntegratorSettings is) {
  auto sim = jammed_packing<I>(is);
  ASSERT_GT(measure(sim, {}).phi, 0.8) << "the packing did not compress";
  ProtocolSettings ps;
  ps.strain_before_reversal = 1.0;
  ps.output_every = 0.02;
  ps.arrest_window = 0.5;
  ProtocolProgress pr =
      testing::progress_from_here(sim, Phase::forward, 1e-3, 1e-2);  // sigma far below yield
  std::atomic<bool> never{false};
  const RealizationSummary s = run_reversal_protocol(sim, ps, pr, ProtocolSink{}, never);
  EXPECT_EQ(s.verdict, "arrested before reversal");
  EXPECT_EQ(pr.phase, Phase::done);
  expect_finite_state(sim);
  // Arrest means less than arrest_threshold of strain over the window W = 0.5 / 1e-2 = 50: a
  // mean rate below 2e-4, five times below sigma / eta_f. The instantaneous rate must agree.
  EXPECT_LT(std::abs(sim.evaluate_now().shear_rate), 0.01 / 50.0);
}

TEST(StressControl, JammedPackingReportsArrestWithDopri5) {
  jammed_packing_reports_arrest<Dopri5>({.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0});
}
// Regression: capped Euler used to limit only the displacement per step; as the packing arrested
// the displacement rate fell, the step grew past the contact stability limit dt < 2 zeta / (z k)
// and Euler oscillated with an amplitude set by max_displacement, so the arrested packing kept an
// instantaneous shear rate of 3.7e-3 (18 times the arrest bound) and flowing packings lost
// contacts (<Z> 2.1 against 4.74). The step is now also bounded by 0.2 contact_time().
TEST(StressControl, CappedEulerKeepsAnArrestedPackingArrested) {
  jammed_packing_reports_arrest<CappedEuler>({.dt = 1e-3, .max_displacement = 0.006});
}

// The implicit stepper (issue 8) reports the arrest without stalling: its step grows as the
// packing stops, bounded by the contact changes and the strain per step.
TEST(StressControl, JammedPackingReportsArrestWithImplicitEuler) {
  jammed_packing_reports_arrest<ImplicitEuler>({.dt = 1e-3, .abs_tol = 1e-8});
}

TEST(Reversal, ReversalExactlyAtAnOutputTimeComesAfterExactlyTheScheduledRows) {
  // Rate control at the reference rate: every row adds output_every of strain, so a reversal
  // after 5 rows' worth of strain falls exactly on the fifth row.
  auto sim = walled_scene<Ellipse, Ellipse, Dopri5Dense>(
      20, 3.0, 0.4, 3, rate(0.1), {.dt = 1e-3, .abs_tol = 1e-7, .rel_tol = 0});
  ProtocolSettings ps;
  ps.control = Control::rate;
  ps.output_every = 0.02;
  ps.strain_before_reversal = 0.1;
  ps.strain_after_reversal = 0.06;
  ps.arrest_threshold = 0.0;  // never arrest: the rate is imposed
  ProtocolProgress pr = testing::progress_from_here(sim, Phase::forward, 0.0, 0.1);
  int forward_rows = 0, reversed_rows = 0;
  std::vector<double> strains;
  ProtocolSink sink;
  sink.row = [&](const Observables& o, Phase ph, double) {
    (ph == Phase::forward ? forward_rows : reversed_rows) += 1;
    strains.push_back(o.strain);
  };
  std::atomic<bool> never{false};
  const RealizationSummary s = run_reversal_protocol(sim, ps, pr, sink, never);
  EXPECT_EQ(s.verdict, "flowing");
  EXPECT_EQ(forward_rows, 5);
  EXPECT_EQ(reversed_rows, 3);
  ASSERT_EQ(strains.size(), 8u);
  EXPECT_NEAR(strains[4], 0.1, 1e-9) << "the reversal is not at the scheduled strain";
  EXPECT_NEAR(strains[7], 0.04, 1e-9) << "the reversed phase did not retrace the strain";
  expect_finite_state(sim);
}

TEST(StressControl, ZeroSigmaOnALooseSceneDoesNotMoveTheWallAndDoesNotStall) {
  for (int pass = 0; pass < 2; ++pass) {
    auto run = [&]<class I>(IntegratorSettings is) {
      auto sim = walled_scene<Ellipse, Ellipse, I>(20, 3.0, 0.3, 4, stress(0.0), is);
      sim.advance_to(100.0);
      expect_finite_state(sim);
      const std::int32_t n = sim.system().particle_count();
      // No contacts in a loose placement: nothing drives the wall.
      EXPECT_EQ(sim.state()[3 * n], 0.0);
      EXPECT_LT(sim.steps(), 1000) << "a system at rest must be crossed in a few steps";
    };
    if (pass == 0) run.template operator()<Dopri5>({.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0});
    if (pass == 1) run.template operator()<CappedEuler>({.dt = 1e-3, .max_displacement = 0.01});
  }
}

TEST(StressControl, ZeroSigmaOnAJammedPackingArrestsInTheProtocol) {
  auto sim = jammed_packing<Dopri5>({.dt = 1e-3, .abs_tol = 1e-6, .rel_tol = 0});
  ProtocolSettings ps;
  ps.strain_before_reversal = 1.0;
  ps.arrest_window = 0.5;
  ProtocolProgress pr = testing::progress_from_here(sim, Phase::forward, 0.0, 1e-2);
  std::atomic<bool> never{false};
  const RealizationSummary s = run_reversal_protocol(sim, ps, pr, ProtocolSink{}, never);
  EXPECT_EQ(s.verdict, "arrested before reversal");
  expect_finite_state(sim);
}

// ---- periodic seam -----------------------------------------------------------------------------

TEST(PeriodicBoundary, ContactsCrossingTheSeamDuringARunMatchTheSameRunShiftedByHalfTheBox) {
  // A dense sheared scene run twice, once with every body shifted by L/2 in x: particles that
  // cross x = 0 (mod L) while in contact in one run do so mid-box in the other. Positions agree
  // modulo L to round-off over a short run.
  auto a = from_packed<RungeKutta4>(packed(40, 3.0, 21), 1e3, rate(0.5), {.dt = 2e-4});
  const std::int32_t n = a.system().particle_count();
  const double L = a.system().boundary().length();
  auto walls = a.system().boundary();
  for (auto& w : walls.bottom) w.x += 0.5 * L;
  for (auto& w : walls.top) w.x += 0.5 * L;
  state_type xb = a.state();
  for (std::int32_t i = 0; i < n; ++i) xb[3 * i] += 0.5 * L;
  using System = typename decltype(a)::system_type;
  System sys_b(a.system().particles(), walls, a.system().contact_law(), a.system().hydrodynamics(),
               a.system().parameters(), rate(0.5));
  decltype(a) b(std::move(sys_b), xb, {.dt = 2e-4}, a.time());
  long crossings_in_contact = 0;
  std::vector<double> cell(n);
  for (std::int32_t i = 0; i < n; ++i) cell[i] = std::floor(a.state()[3 * i] / L);
  for (int k = 1; k <= 20; ++k) {
    a.advance_to(a.time() + 0.05);
    b.advance_to(b.time() + 0.05);
    a.evaluate_now();
    for (std::int32_t i = 0; i < n; ++i) {
      const double c = std::floor(a.state()[3 * i] / L);
      if (c != cell[i] && a.system().contact_counts()[i] > 0) ++crossings_in_contact;
      cell[i] = c;
    }
  }
  expect_finite_state(a);
  expect_finite_state(b);
  EXPECT_GT(crossings_in_contact, 0) << "no particle crossed the seam in contact: a weak test";
  for (std::int32_t i = 0; i < n; ++i) {
    double dx = (b.state()[3 * i] - 0.5 * L) - a.state()[3 * i];
    dx -= L * std::nearbyint(dx / L);
    EXPECT_NEAR(dx, 0.0, 1e-8) << "particle " << i;
    EXPECT_NEAR(b.state()[3 * i + 1], a.state()[3 * i + 1], 1e-8) << "particle " << i;
    EXPECT_NEAR(b.state()[3 * i + 2], a.state()[3 * i + 2], 1e-8) << "particle " << i;
  }
}

TEST(PeriodicBoundary, AParticleLongerThanTheBoxIsRejected) {
  // A flowing ellipse of length 2 (bounding radius 1) reaches its own periodic image when L < 2.
  auto build = [](double L) {
    Walls walls;
    walls.box_length = L;
    for (int k = 0; k < 4; ++k) {
      walls.bottom.push_back({Ellipse(0.4, 0.2), (0.5 + k) * L / 4.0, 0.0, 0.0});
      walls.top.push_back({Ellipse(0.4, 0.2), (0.5 + k) * L / 4.0, 0.0, 0.0});
    }
    StokesDrag hydro(StokesDrag::params{1.0});
    Particles<Ellipse, StokesDrag> particles;
    particles.add(Ellipse(2.0, 0.4), hydro);
    state_type x0 = {0.5 * L, 1.5, 0.0, 0.0, 3.0};
    EllipseSystem sys(std::move(particles), walls, Hookean({1e3}), hydro, EllipseSystem::params{},
                      rate(0.1));
    return EllipseSim<Euler>(std::move(sys), x0, {.dt = 1e-3});
  };
  EXPECT_NO_THROW(build(2.0 * (1.0 + 1e-9)));
  EXPECT_THROW(build(2.0 * (1.0 - 1e-9)), std::invalid_argument);
}

// ---- non-finite numbers ----------------------------------------------------------------------

/// A Hookean law that starts returning NaN once armed (an injected defect).
struct ArmedLaw {
  static constexpr std::string_view name = "armed";
  struct params {
    double k = 1e3;
  };
  params p;
  static inline bool armed = false;
  ArmedLaw() = default;
  explicit ArmedLaw(params q) : p(q) {}
  double force(double d) const {
    return armed ? std::numeric_limits<double>::quiet_NaN() : p.k * d;
  }
  double stiffness(double) const { return p.k; }
  double energy(double d) const { return 0.5 * p.k * d * d; }
};

TEST(NumericalError, AnInjectedNaNForceIsReportedWithItsParticleTimeAndQuantity) {
  std::mt19937_64 rng(2);
  PlacementSettings pls;
  pls.particles = 30;
  pls.aspect_ratio = 3.0;
  pls.wall_aspect_ratio = 3.0;
  pls.phi_initial = 0.45;
  auto placed = place_between_walls<Ellipse, Ellipse>(pls, rng);
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Ellipse, StokesDrag> particles;
  for (const auto& s : placed.shapes) particles.add(s, hydro);
  using System = OverdampedSystem<Ellipse, ArmedLaw, StokesDrag, Walls>;
  System sys(std::move(particles), placed.walls, ArmedLaw({1e3}), hydro, System::params{},
             pressure(0.1, 1.0));
  Simulation<Ellipse, ArmedLaw, StokesDrag, Walls, Euler> sim(std::move(sys), placed.state,
                                                              {.dt = 1e-3});
  ArmedLaw::armed = false;
  sim.advance_to(0.5);
  // Compress until some particle touches something.
  while (sim.system().last_evaluation().contacts_flowing +
             sim.system().last_evaluation().contacts_wall ==
         0)
    sim.advance_to(sim.time() + 0.5);
  const auto counts = sim.system().contact_counts();
  long first = -1;
  for (std::size_t i = 0; i < counts.size() && first < 0; ++i)
    if (counts[i] > 0) first = static_cast<long>(i);
  ASSERT_GE(first, 0);
  const state_type before = sim.state();
  const double t_armed = sim.time();
  ArmedLaw::armed = true;
  try {
    sim.advance_to(t_armed + 1.0);
    ADD_FAILURE() << "no NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.particle(), first);
    EXPECT_EQ(e.time(), t_armed);
    EXPECT_EQ(e.quantity(), "x velocity");
    EXPECT_NE(std::string(e.what()).find("contact force"), std::string::npos) << e.what();
  }
  ArmedLaw::armed = false;
  EXPECT_EQ(sim.state(), before) << "the state must stay at the last good step";
}

// Regression: a NaN in the state used to reach the contact geometry before the derivative was
// checked, and the common-normal solver threw a plain runtime_error; the state is now checked at
// the top of every evaluation.
TEST(NumericalError, ANaNInTheStateIsReportedWithItsParticleAndTime) {
  auto sim = walled_scene<Ellipse, Ellipse, Euler>(20, 3.0, 0.4, 6, rate(0.1), {.dt = 1e-3});
  sim.advance_to(0.1);
  state_type x = sim.state();
  x[3 * 7 + 2] = std::numeric_limits<double>::quiet_NaN();  // theta of particle 7
  const double t = sim.time();
  try {
    sim.set_state(x);  // the first place the NaN meets the engine
    sim.advance_to(t + 0.1);
    ADD_FAILURE() << "no NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.particle(), 7);
    // the time of the last evaluation before the NaN was seen: within the last step
    EXPECT_LE(e.time(), t);
    EXPECT_GE(e.time(), t - 1e-3 * (1.0 + 1e-9));
    EXPECT_EQ(e.quantity(), "theta");
  }
}

TEST(NumericalError, ANaNReachingTheRightHandSideIsReportedBeforeAnyGeometryWhateverTheThreads) {
  // The right-hand side checks the state as the force host loads the poses (no pass of its own):
  // a NaN put straight into an evaluation is named with its particle, quantity and time, for one
  // thread and for two (the check then runs in two chunks).
  for (int threads : {1, 2}) {
    auto sim = walled_scene<Ellipse, Ellipse, Euler>(20, 3.0, 0.4, 6, rate(0.1), {.dt = 1e-3});
    sim.system().set_threads(threads, 1);
    sim.advance_to(0.05);
    for (std::size_t entry : {3 * 13 + 0, 3 * 4 + 1, 3 * 19 + 2}) {
      state_type x = sim.state(), dxdt;
      x[entry] = std::numeric_limits<double>::quiet_NaN();
      try {
        sim.system().evaluate(x, dxdt, 0.125);
        ADD_FAILURE() << "no NumericalError for entry " << entry << ", threads " << threads;
      } catch (const NumericalError& e) {
        EXPECT_EQ(e.particle(), static_cast<long>(entry / 3)) << threads;
        EXPECT_EQ(e.time(), 0.125);
        static constexpr const char* names[3] = {"x", "y", "theta"};
        EXPECT_EQ(e.quantity(), names[entry % 3]) << threads;
      }
    }
    // The top wall's entries too.
    state_type x = sim.state(), dxdt;
    x[x.size() - 1] = std::numeric_limits<double>::infinity();
    EXPECT_THROW(sim.system().evaluate(x, dxdt, 0.125), NumericalError);
  }
}

}  // namespace
}  // namespace shearjam
