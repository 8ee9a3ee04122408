// labels: unit dynamics stability
// Lubrication (SI "Effect of lubrication forces"): the pair law (zero at overlap, continuous at the
// cutoff, the paper's coefficients near contact, dissipative), the pair forces in the Newtonian
// host (equal and opposite, with torques), the analytic squeeze trajectory of two discs under a
// constant force, no tunnelling and no NaN as the gap closes, the squeeze force down to zero gap
// and a contact opening and closing repeatedly on the analytic cycle (hard cases, issue 6), and a
// dense lubricated packing through a stress reversal.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <policies/boundary/rough_walls.hpp>
#include <policies/boundary/unbounded.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/lubrication.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/semi_implicit_euler.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <random>
#include <shearjam/newtonian_system.hpp>
#include <shearjam/observables/observables.hpp>
#include <shearjam/protocol/placement.hpp>

namespace shearjam {
namespace {

constexpr double eta = 1.0, delta = 0.025, cutoff = 0.25;
LubricationLaw law() { return LubricationLaw({eta, delta, cutoff}); }

// ---- the pair law ------------------------------------------------------------------------------

TEST(LubricationLaw, IsZeroWhenTheSurfacesOverlap) {
  for (double h : {-1e-12, -1e-3, -0.1}) {
    const auto r = law().resistance(h, 0.5);
    EXPECT_EQ(r.squeeze, 0.0);
    EXPECT_EQ(r.shear, 0.0);
  }
  EXPECT_FALSE(law().resistance(std::numeric_limits<double>::quiet_NaN(), 0.5).active());
  // at contact it is finite (roughness) and positive
  const auto r0 = law().resistance(0.0, 0.5);
  EXPECT_GT(r0.squeeze, 0.0);
  EXPECT_TRUE(std::isfinite(r0.squeeze));
}

TEST(LubricationLaw, GoesToZeroContinuouslyAtTheCutoff) {
  for (double kappa_inv : {0.5, 2.0, 5.0, 0.3}) {
    EXPECT_FALSE(law().resistance(cutoff, kappa_inv).active());
    EXPECT_FALSE(law().resistance(cutoff + 1e-9, kappa_inv).active());
    // Lipschitz approach: the value just inside is O(epsilon), not a jump.
    for (double eps : {1e-4, 1e-6, 1e-8}) {
      const auto r = law().resistance(cutoff - eps, kappa_inv);
      EXPECT_LT(r.squeeze,
                3.0 * pi / 8.0 * eta * kappa_inv * eps / std::pow(cutoff + delta, 2) * 1.001);
      EXPECT_LE(r.shear, 0.5 * pi * eta * eps / (cutoff + delta) * 1.001);
    }
  }
  // A pair whose log changes sign before the cutoff switches its shear mode off there, also
  // continuously: kappa^-1 = 0.3 gives h_t = 0.15 - 0.025 = 0.125.
  const double h_t = 0.5 * 0.3 - delta;
  EXPECT_EQ(law().resistance(h_t, 0.3).shear, 0.0);
  EXPECT_GT(law().resistance(h_t - 1e-3, 0.3).shear, 0.0);
  EXPECT_LT(law().resistance(h_t - 1e-9, 0.3).shear, 1e-7);
  // too sharp for any shear mode: kappa^-1 <= 2 delta
  EXPECT_EQ(law().resistance(0.0, 2.0 * delta).shear, 0.0);
}

TEST(LubricationLaw, IsThePaperLawShiftedByItsValueAtTheCutoff) {
  for (double kappa_inv : {0.5, 3.0}) {
    for (double h : {0.0, 1e-3, 0.05, 0.2}) {
      const auto r = law().resistance(h, kappa_inv);
      const auto p = law().paper_resistance(h, kappa_inv);
      const auto pc = law().paper_resistance(cutoff, kappa_inv);
      EXPECT_NEAR(r.squeeze, p.squeeze - pc.squeeze, 1e-13 * p.squeeze);
      const double h_t = std::min(cutoff, 0.5 * kappa_inv - delta);
      const double shift = law().paper_resistance(h_t, kappa_inv).shear;
      if (h < h_t) {
        EXPECT_NEAR(r.shear, p.shear - shift, 1e-13 * std::abs(p.shear) + 1e-15);
      }
    }
  }
  // the squeeze mode near contact is the paper's to within the shift: (h + d) / (h_c + d)
  const auto r = law().resistance(0.0, 0.5);
  EXPECT_NEAR(r.squeeze, 3.0 * pi / 8.0 * 0.5 * (1.0 / delta - 1.0 / (cutoff + delta)), 1e-12);
}

TEST(LubricationLaw, OnlyDissipates) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), gap(-0.05, 0.3), k(0.02, 5.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const auto r = law().resistance(gap(rng), k(rng));
    EXPECT_GE(r.squeeze, 0.0);
    EXPECT_GE(r.shear, 0.0);
    const Vec2 n = unit(3.0 * u(rng));
    const Vec2 dV{u(rng), u(rng)};
    EXPECT_LE(LubricationLaw::force_on_i(r, n, dV).dot(dV), 0.0);
  }
}

TEST(ReducedInverseCurvature, IsTheHarmonicMeanAndTakesTheFlatFaceLimit) {
  EXPECT_DOUBLE_EQ(reduced_inverse_curvature(0.5, 0.5, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(reduced_inverse_curvature(1.0, 3.0, 1.0), 1.5);
  EXPECT_DOUBLE_EQ(reduced_inverse_curvature(infinity, 0.4, 1.0), 0.8);
  EXPECT_DOUBLE_EQ(reduced_inverse_curvature(0.4, infinity, 1.0), 0.8);
  EXPECT_DOUBLE_EQ(reduced_inverse_curvature(infinity, infinity, 0.7), 0.7);
  // the limit is continuous: a very flat face gives nearly 2 rho_other
  EXPECT_NEAR(reduced_inverse_curvature(1e12, 0.4, 1.0), 0.8, 1e-12);
}

// ---- the pair forces in the host ---------------------------------------------------------------

template <class Shape>
using FreeSystem = NewtonianSystem<Shape, Hookean, Lubrication, Unbounded>;

template <class Shape>
FreeSystem<Shape> free_system(const std::vector<Shape>& shapes, double density, Driving d,
                              double k = 1e3) {
  Lubrication hydro({eta, delta, cutoff});
  Particles<Shape, Lubrication> particles;
  for (const auto& s : shapes) particles.add(s, hydro);
  typename FreeSystem<Shape>::params prm;
  prm.eta_f = eta;
  prm.density = density;
  return FreeSystem<Shape>(std::move(particles), Unbounded{}, Hookean({k}), hydro, prm, d);
}

TEST(LubricationForces, AreEqualAndOppositeAndDissipateForEllipses) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::vector<Ellipse> shapes{Ellipse{1.5, 0.5}, Ellipse{1.2, 0.6}};
  auto sys = free_system<Ellipse>(shapes, 1.0, Driving{Control::rate, 0.0, 0.0, 0.0});
  int lubricated = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // ellipse 1 placed at a random direction, then moved so that the gap is in [0, cutoff)
    const double th0 = 3.0 * u(rng), th1 = 3.0 * u(rng), phi = 3.0 * u(rng);
    const Pose p0{Vec2{0.0, 0.0}, th0};
    Vec2 dir = unit(phi);
    double dist = 2.0;
    const double target = 0.5 * cutoff * (1.0 + u(rng));
    for (int it = 0; it < 60; ++it) {  // secant on the signed distance along dir
      const auto g = contact(shapes[0], p0, shapes[1], Pose{dist * dir, th1});
      dist -= g.signed_distance - target;
    }
    state_type x{0.0, 0.0, th0, dist * dir.x(), dist * dir.y(), th1};
    x.resize(sys.state_size());
    for (std::size_t k = 6; k < 12; ++k) x[k] = u(rng);
    sys.force_rebuild(x);
    state_type dxdt;
    sys.evaluate(x, dxdt, 0.0);
    if (sys.lubrication_links().empty()) continue;
    ++lubricated;
    // lubrication = total - drag (no contact at a positive gap; the fluid is at rest)
    Vec2 sum{0.0, 0.0};
    double power = 0.0;
    for (int i = 0; i < 2; ++i) {
      const auto& k = sys.particles().hydro[i];
      const Vec2 v{x[6 + 3 * i], x[7 + 3 * i]};
      const double w = x[8 + 3 * i];
      const Vec2 e = unit(x[3 * i + 2]);
      const Vec2 f = Vec2{sys.total_fx()[i], sys.total_fy()[i]} -
                     StokesDrag::drag_force(k, v, e, Vec2{0.0, 0.0});
      const double t = sys.total_torque()[i] - StokesDrag::drag_torque(k, w, e, 0.0);
      sum += f;
      power += f.dot(v) + t * w;
    }
    const double scale = 3.0 * pi / 8.0 * eta * 10.0 / delta;
    EXPECT_NEAR(sum.x(), 0.0, 1e-13 * scale);
    EXPECT_NEAR(sum.y(), 0.0, 1e-13 * scale);
    EXPECT_LE(power, 1e-13 * scale);
  }
  EXPECT_GT(lubricated, 150);
}

TEST(LubricationForces, RigidRotationOfAPairShearsOnlyByTheGapTimesTheRate) {
  // Two discs turning together at rate w about their common centre: the closest points are h
  // apart, so their surface velocities differ by w h along the tangent (the paper's V_i - V_j at
  // the two closest points) and by nothing along the normal: a pure shear-mode force R_t w h.
  const std::vector<Disc> shapes{Disc{1.0}, Disc{1.0}};
  auto sys = free_system<Disc>(shapes, 1.0, Driving{Control::rate, 0.0, 0.0, 0.0});
  const double h = 0.05, w = 0.3, r = 0.5 * (1.0 + h);
  state_type x{-r, 0.0, 0.0, r, 0.0, 0.0, 0.0, -w * r, w, 0.0, w * r, w};
  sys.force_rebuild(x);
  state_type dxdt;
  sys.evaluate(x, dxdt, 0.0);
  ASSERT_EQ(sys.lubrication_links().size(), 1u);
  const double R_t = law().resistance(h, 0.5).shear;
  for (int i = 0; i < 2; ++i) {
    const auto& k = sys.particles().hydro[i];
    const Vec2 v{x[6 + 3 * i], x[7 + 3 * i]};
    const Vec2 f = Vec2{sys.total_fx()[i], sys.total_fy()[i]} -
                   StokesDrag::drag_force(k, v, Vec2{1.0, 0.0}, Vec2{0.0, 0.0});
    EXPECT_NEAR(f.x(), 0.0, 1e-15);  // no squeeze
    // V_0 - V_1 = (0, -w h): the force on 0 is +R_t w h along y, on 1 the opposite
    EXPECT_NEAR(f.y(), (i == 0 ? 1.0 : -1.0) * R_t * w * h, 1e-15);
  }
}

// ---- two discs squeezed together by a constant force ----------------------------------------
//
// Discs of diameter d, drag zeta = 3 pi eta d each, pushed together by F (on 0 along +x, -F on 1),
// overdamped, squeeze only (no tangential motion by symmetry). With u the speed of each,
//   F = zeta u + R_n(h) 2u,   dh/dt = -2u = -2F / (zeta + 2 R_n(h))
//   R_n(h) = c [1/(h + delta) - 1/(h_c + delta)],  c = (3 pi / 8) eta kappa^-1,  kappa^-1 = d/2
// so for h0 < h_c the time to reach gap h is
//   t(h) = [ zeta (h0 - h) + 2c ( ln((h0 + delta)/(h + delta)) - (h0 - h)/(h_c + delta) ) ] / (2F).
struct SqueezeReference {
  double d = 1.0, F = 0.5, h0 = 0.2;
  double zeta() const { return 3.0 * pi * eta * d; }
  double c() const { return 3.0 * pi / 8.0 * eta * 0.5 * d; }
  double time_to(double h) const {
    return (zeta() * (h0 - h) +
            2.0 * c() * (std::log((h0 + delta) / (h + delta)) - (h0 - h) / (cutoff + delta))) /
           (2.0 * F);
  }
  double gap_at(double t) const {  // bisection on the monotonic t(h)
    double lo = 0.0, hi = h0;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (time_to(mid) > t ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }
};

using DiscPairSim = NewtonianSimulation<Disc, Hookean, Lubrication, Unbounded, SemiImplicitEuler>;

DiscPairSim squeezed_pair(const SqueezeReference& ref, double density, double dt,
                          double max_displacement, double k = 1e3) {
  auto sys = free_system<Disc>({Disc{ref.d}, Disc{ref.d}}, density,
                               Driving{Control::rate, 0.0, 0.0, 0.0}, k);
  sys.set_external_force(0, Vec2{ref.F, 0.0});
  sys.set_external_force(1, Vec2{-ref.F, 0.0});
  state_type x{0.0, 0.0, 0.0, ref.d + ref.h0, 0.0, 0.0};
  x = sys.initial_state(x);
  IntegratorSettings s;
  s.dt = dt;
  s.max_displacement = max_displacement;
  return DiscPairSim(std::move(sys), x, s);
}

double gap_of(const DiscPairSim& sim) { return sim.state()[3] - sim.state()[0] - 1.0; }

/// Largest |h(t) - h_ref(t)| over 20 times up to where the reference gap is 0.01.
double trajectory_error(const SqueezeReference& ref, double density, double dt) {
  auto sim = squeezed_pair(ref, density, dt, 1.0);
  const double t_end = ref.time_to(0.01);
  double err = 0.0;
  for (int k = 1; k <= 20; ++k) {
    const double t = t_end * k / 20.0;
    sim.advance_to(t);
    err = std::max(err, std::abs(gap_of(sim) - ref.gap_at(t)));
  }
  return err;
}

TEST(SqueezeTrajectory, OverdampedLimitApproachesTheAnalyticGapAtFirstOrder) {
  const SqueezeReference ref;
  const double t_end = ref.time_to(0.01);
  const double e1 = trajectory_error(ref, 0.0, t_end / 200.0);
  const double e2 = trajectory_error(ref, 0.0, t_end / 400.0);
  const double e3 = trajectory_error(ref, 0.0, t_end / 800.0);
  EXPECT_LT(e3, 2e-3 * ref.h0);
  EXPECT_NEAR(e1 / e2, 2.0, 0.25);
  EXPECT_NEAR(e2 / e3, 2.0, 0.25);
}

TEST(SqueezeTrajectory, SmallStokesNumberApproachesTheOverdampedGap) {
  // Inertia adds an O(m / zeta) lag; m / zeta = rho d / 12 for a disc, St = rho F... take rho d
  // values whose lag shrinks tenfold.
  const SqueezeReference ref;
  const double t_end = ref.time_to(0.01);
  const double dt = t_end / 4000.0;
  const double e_od = trajectory_error(ref, 0.0, dt);
  const double e_a = trajectory_error(ref, 0.05, dt);
  const double e_b = trajectory_error(ref, 0.005, dt);
  EXPECT_GT(e_a, 2.0 * e_od);  // inertia is visible at the larger density
  EXPECT_LT(std::abs(e_b - e_od), 0.2 * std::abs(e_a - e_od));
  EXPECT_LT(e_b, 2e-3 * ref.h0);
}

TEST(SqueezeTrajectory, NewtonianSemiImplicitMatchesATightDormandPrinceReference) {
  // Same Newtonian system, integrated explicitly at tolerance 1e-11 (a reference for the
  // semi-implicit stepper at a Stokes-number-like density 0.05).
  const SqueezeReference ref;
  const double t_end = ref.time_to(0.01);
  auto coarse = squeezed_pair(ref, 0.05, t_end / 8000.0, 1.0);
  auto sys = free_system<Disc>({Disc{1.0}, Disc{1.0}}, 0.05, Driving{Control::rate, 0, 0, 0});
  sys.set_external_force(0, Vec2{ref.F, 0.0});
  sys.set_external_force(1, Vec2{-ref.F, 0.0});
  IntegratorSettings tight{.dt = 1e-4, .abs_tol = 1e-11, .rel_tol = 1e-11};
  NewtonianSimulation<Disc, Hookean, Lubrication, Unbounded, Dopri5> fine(std::move(sys),
                                                                          coarse.state(), tight);
  for (int k = 1; k <= 10; ++k) {
    const double t = t_end * k / 10.0;
    coarse.advance_to(t);
    fine.advance_to(t);
    EXPECT_NEAR(coarse.state()[3] - coarse.state()[0], fine.state()[3] - fine.state()[0],
                5e-4 * ref.h0);
  }
}

TEST(SqueezeTrajectory, ClosingGapNeverTunnelsNorProducesNaN) {
  // A force 20 times larger, coarse steps, long after contact: the pair settles at the contact
  // overlap F / k, approaching it without overshooting far past it, and nothing is ever NaN
  // (densities of St ~ 1e-3 and the overdamped limit; heavier particles overshoot physically,
  // see the next test).
  for (double density : {0.0, 0.05}) {
    SqueezeReference ref;
    ref.F = 10.0;
    const double k = 1e3;
    auto sim = squeezed_pair(ref, density, 1e-3, 0.01, k);
    double min_gap = infinity;
    for (int step = 0; step < 400; ++step) {
      sim.advance_to(sim.time() + 0.01);
      for (double v : sim.state()) ASSERT_TRUE(std::isfinite(v));
      min_gap = std::min(min_gap, gap_of(sim));
    }
    const double overlap = ref.F / k;
    EXPECT_NEAR(gap_of(sim), -overlap, 1e-6) << "density " << density;
    EXPECT_GT(min_gap, -1.5 * overlap) << "density " << density;
  }
}

TEST(SqueezeTrajectory, HeavyParticlesOvershootOnlyAsTheReferenceDoes) {
  // density 1: an underdamped contact; the deepest overlap of the semi-implicit run matches that of
  // a tight Dormand-Prince run of the same equations (the overshoot is inertia, not tunnelling).
  SqueezeReference ref;
  ref.F = 10.0;
  auto coarse = squeezed_pair(ref, 1.0, 1e-3, 0.01, 1e3);
  auto sys = free_system<Disc>({Disc{1.0}, Disc{1.0}}, 1.0, Driving{Control::rate, 0, 0, 0});
  sys.set_external_force(0, Vec2{ref.F, 0.0});
  sys.set_external_force(1, Vec2{-ref.F, 0.0});
  NewtonianSimulation<Disc, Hookean, Lubrication, Unbounded, Dopri5> fine(
      std::move(sys), coarse.state(),
      IntegratorSettings{.dt = 1e-5, .abs_tol = 1e-10, .rel_tol = 1e-10});
  double min_coarse = infinity, min_fine = infinity;
  for (int step = 0; step < 2000; ++step) {
    coarse.advance_to(coarse.time() + 1e-3);
    fine.advance_to(coarse.time());
    min_coarse = std::min(min_coarse, gap_of(coarse));
    min_fine = std::min(min_fine, fine.state()[3] - fine.state()[0] - 1.0);
  }
  const double overlap = ref.F / 1e3;
  EXPECT_LT(min_fine, -1.5 * overlap);  // the reference does overshoot
  EXPECT_NEAR(min_coarse, min_fine, 0.05 * overlap);
}

// ---- hard cases: the gap closing to zero, contact opening and closing ---------------------------

TEST(LubricationHardCases, SqueezeForceOfApproachingDiscsFollowsTheLawDownToZeroGapAndStaysFinite) {
  // Two discs (d = 1, rho = 0.5 each, kappa^-1 = 0.5) approaching at v each, gap h: the
  // lubrication force on 0 is -R_n(h) 2v along x with R_n = (3 pi / 8) eta kappa^-1
  // [1/(h + delta) - 1/(h_c + delta)], finite at h = 0 because of the roughness; at overlap the
  // contact (k delta) replaces it (the paper's rule).
  const std::vector<Disc> shapes{Disc{1.0}, Disc{1.0}};
  auto sys = free_system<Disc>(shapes, 1.0, Driving{Control::rate, 0.0, 0.0, 0.0});
  const double v = 0.7, k = 1e3;
  auto lubrication_on_0 = [&](double h) {
    state_type x{-0.5 - 0.5 * h, 0.0, 0.0, 0.5 + 0.5 * h, 0.0, 0.0, v, 0.0, 0.0, -v, 0.0, 0.0};
    sys.force_rebuild(x);
    state_type dxdt;
    sys.evaluate(x, dxdt, 0.0);
    for (double r : dxdt) EXPECT_TRUE(std::isfinite(r)) << "h = " << h;
    const auto& kd = sys.particles().hydro[0];
    const Vec2 drag = StokesDrag::drag_force(kd, Vec2{v, 0.0}, Vec2{1.0, 0.0}, Vec2{0.0, 0.0});
    EXPECT_NEAR(sys.total_fy()[0], 0.0, 1e-12) << "h = " << h;
    return sys.total_fx()[0] - drag.x();
  };
  const double c = 3.0 * pi / 8.0 * eta * 0.5;
  double previous = 0.0;
  for (double h : {0.24, 0.2, 0.1, 0.03, 1e-2, 1e-3, 1e-6, 1e-12, 0.0}) {
    const double expected = -c * (1.0 / (h + delta) - 1.0 / (cutoff + delta)) * 2.0 * v;
    const double f = lubrication_on_0(h);
    EXPECT_NEAR(f, expected, 1e-9 * std::abs(expected)) << "h = " << h;
    EXPECT_LT(f, previous) << "the resistance must grow as the gap closes, h = " << h;
    previous = f;
  }
  // the limit at contact is finite: (3 pi / 8) eta kappa^-1 (1/delta - 1/(h_c + delta)) 2 v
  EXPECT_NEAR(lubrication_on_0(0.0), -c * (1.0 / delta - 1.0 / (cutoff + delta)) * 2.0 * v, 1e-9);
  // continuous from above at h = 0: the change over 1e-9 of gap is the law's slope times 1e-9
  EXPECT_NEAR(lubrication_on_0(1e-9) - lubrication_on_0(0.0), c * 2.0 * v * 1e-9 / (delta * delta),
              1e-3 * c * 2.0 * v * 1e-9 / (delta * delta));
  // overlapping: no lubrication, only the contact spring pushing 0 back (-x)
  const double overlap = 1e-6;
  EXPECT_NEAR(lubrication_on_0(-overlap), -k * overlap, 1e-9 * k * overlap);
  EXPECT_TRUE(sys.lubrication_links().empty());
}

/// Overdamped lubricated opening and closing of two discs pushed together (-F) and pulled apart
/// (+F) by external forces, piecewise analytic in the gap h (drag zeta each, contact k, squeeze
/// mode only by symmetry; c = (3 pi / 8) eta kappa^-1, kappa^-1 = d / 2):
///   h > h_c:        dh/dt = +-2F / zeta
///   0 <= h < h_c:   dh/dt = +-2F / (zeta + 2 R_n(h))
///   h < 0:          dh/dt = 2(+-F - k h) / zeta
struct OscillationReference {
  double d = 1.0, F = 0.5, k = 1e3;
  double zeta() const { return 3.0 * pi * eta * d; }
  double c() const { return 3.0 * pi / 8.0 * eta * 0.5 * d; }
  /// Time for the gap to move (either way) between a and b inside [0, h_c] under the force F.
  double lubricated_time(double a, double b) const {
    const double lo = std::min(a, b), hi = std::max(a, b);
    return (zeta() * (hi - lo) +
            2.0 * c() * (std::log((hi + delta) / (lo + delta)) - (hi - lo) / (cutoff + delta))) /
           (2.0 * F);
  }
  /// Time to close from gap g > 0 to contact under -F.
  double closing_time(double g) const {
    const double free = g > cutoff ? (g - cutoff) * zeta() / (2.0 * F) : 0.0;
    return free + lubricated_time(std::min(g, cutoff), 0.0);
  }
  /// Gap after pulling for a time T from the contact equilibrium overlap F / k.
  double gap_after_pull(double T) const {
    const double t_spring = zeta() / (2.0 * k) * std::log(2.0);  // from -F/k to 0
    const double t_lub = lubricated_time(0.0, cutoff);
    return cutoff + 2.0 * F / zeta() * (T - t_spring - t_lub);  // valid when T > t_spring + t_lub
  }
};

TEST(LubricationHardCases, ContactOpensAndClosesRepeatedlyOnTheAnalyticCycleWithoutNaN) {
  // Push (-F) for 8 time units: the gap closes through the lubricated range, contact takes over
  // and the pair settles at the overlap F / k; pull (+F) for 6: it opens past the cutoff. Four
  // cycles, overdamped limit and a small Stokes-number-like density; both must follow the
  // analytic cycle (first-order stepping at dt = 1e-3; the inertial lag at density 0.05 is
  // m / zeta = 4e-3 in time, 6e-5 in the gap).
  const OscillationReference ref;
  const double T_push = 8.0, T_pull = 6.0;
  const double h_open = ref.gap_after_pull(T_pull);
  ASSERT_GT(h_open, cutoff);
  const double t_close = ref.closing_time(h_open);
  ASSERT_LT(t_close + 10.0 * ref.zeta() / (2.0 * ref.k), T_push);
  for (double density : {0.0, 0.05}) {
    SqueezeReference start;
    start.F = ref.F;
    start.h0 = h_open;
    auto sim = squeezed_pair(start, density, 1e-3, 1.0, ref.k);
    double t = 0.0;
    for (int cycle = 0; cycle < 4; ++cycle) {
      // push
      sim.system().set_external_force(0, Vec2{ref.F, 0.0});
      sim.system().set_external_force(1, Vec2{-ref.F, 0.0});
      sim.stepping().reset();
      double touched = -1.0;
      const double t0 = t;
      for (int k = 1; k <= 800; ++k) {
        sim.advance_to(t0 + 0.01 * k);
        for (double v : sim.state()) ASSERT_TRUE(std::isfinite(v)) << "t = " << sim.time();
        if (touched < 0.0 && gap_of(sim) <= 0.0) touched = sim.time() - t0;
      }
      t = t0 + T_push;
      if (cycle > 0) {  // the first push starts at rest, later ones from the pulled state
        // sampled every 0.01: two samples of slack
        EXPECT_NEAR(touched, t_close, 0.02) << "density " << density << " cycle " << cycle;
      }
      EXPECT_NEAR(gap_of(sim), -ref.F / ref.k, 1e-3 * ref.F / ref.k)
          << "density " << density << " cycle " << cycle << ": contact did not take over";
      // pull
      sim.system().set_external_force(0, Vec2{-ref.F, 0.0});
      sim.system().set_external_force(1, Vec2{ref.F, 0.0});
      sim.stepping().reset();
      sim.advance_to(t + T_pull);
      t += T_pull;
      for (double v : sim.state()) ASSERT_TRUE(std::isfinite(v));
      EXPECT_NEAR(gap_of(sim), h_open, 2e-4 * h_open)
          << "density " << density << " cycle " << cycle;
      EXPECT_NEAR(sim.state()[1], 0.0, 1e-12) << "a head-on pair must not move sideways";
    }
    // fixed steps of 1e-3: no stalled or shrinking stepper
    EXPECT_LE(sim.steps(), static_cast<long>(4 * (T_push + T_pull) / 1e-3 * 1.01 + 8 * 801))
        << "density " << density;
  }
}

// ---- a dense lubricated packing under stress control -------------------------------------------

template <class Shape, class WallShape>
using LubricatedWalls =
    NewtonianSimulation<Shape, Hookean, Lubrication, RoughWalls<WallShape>, SemiImplicitEuler>;

template <class Shape, class WallShape>
LubricatedWalls<Shape, WallShape> lubricated_scene(int n, double aspect, unsigned seed,
                                                   double stokes, double gammadot,
                                                   double pressure) {
  std::mt19937_64 rng(seed);
  PlacementSettings ps;
  ps.particles = n;
  ps.aspect_ratio = Shape::has_orientation ? aspect : 1.0;
  ps.wall_aspect_ratio = WallShape::has_orientation ? aspect : 1.0;
  ps.phi_initial = 0.5;
  auto placed = place_between_walls<Shape, WallShape>(ps, rng);
  double ab = 0.0;
  for (const auto& s : placed.shapes) ab += s.length() * s.width();
  const double sqrt_ab = std::sqrt(ab / n);
  Lubrication hydro({eta, 0.025 * sqrt_ab, 0.25 * sqrt_ab});
  Particles<Shape, Lubrication> particles;
  for (const auto& s : placed.shapes) particles.add(s, hydro);
  using System = NewtonianSystem<Shape, Hookean, Lubrication, RoughWalls<WallShape>>;
  typename System::params prm;
  prm.eta_f = eta;
  prm.density = density_from_stokes(stokes, eta, gammadot, sqrt_ab);
  System sys(std::move(particles), placed.walls, Hookean({1e3}), hydro, prm,
             Driving{Control::pressure, gammadot, pressure, 0.0});
  const state_type x0 = sys.initial_state(placed.state);
  IntegratorSettings is;
  is.dt = 4e-3;
  is.max_displacement = 0.02 * 0.6;
  return LubricatedWalls<Shape, WallShape>(std::move(sys), x0, is);
}

TEST(LubricatedPacking, DenseEllipsesRunThroughAStressReversalWithoutBlowUp) {
  auto sim = lubricated_scene<Ellipse, Ellipse>(60, 2.0, 7, 2.5e-3, 0.05, 3.0);
  sim.advance_to(30.0);  // compress under P = 3 while shearing at 0.05
  const std::int32_t n = sim.system().particle_count();
  const double L = sim.system().boundary().length();
  const double phi =
      (sim.system().particles().total_area() + sim.system().boundary().area_inside()) /
      (L * sim.state()[3 * n + 1]);
  EXPECT_GT(phi, 0.7);
  EXPECT_GT(sim.system().lubrication_links().size(), static_cast<std::size_t>(n / 2));
  // forward stress, then reversed
  const double sigma = 0.6;
  sim.set_driving({Control::stress, 0.0, 0.0, sigma});
  const double x_fwd = sim.state()[3 * n];
  sim.advance_to(sim.time() + 10.0);
  const double gained_fwd = sim.state()[3 * n] - x_fwd;
  sim.set_driving({Control::stress, 0.0, 0.0, -sigma});
  const double x_rev = sim.state()[3 * n];
  double max_overlap = 0.0;
  for (int k = 0; k < 10; ++k) {
    sim.advance_to(sim.time() + 1.0);
    const auto& rec = sim.evaluate_now();
    max_overlap = std::max(max_overlap, rec.overlap_max);
    for (double v : sim.state()) ASSERT_TRUE(std::isfinite(v));
    // the closure with lubrication on the top wall included holds at every evaluation
    EXPECT_NEAR(-sigma * L + rec.force_top.x() - eta * rec.shear_rate * L, 0.0,
                1e-10 * (sigma * L + std::abs(rec.force_top.x())));
  }
  EXPECT_GT(gained_fwd, 0.0);
  EXPECT_LT(sim.state()[3 * n] - x_rev, 0.0);  // the wall goes back
  EXPECT_LT(max_overlap, 0.05 * 0.6);          // quasi-hard: overlaps stay a few % of b
}

}  // namespace
}  // namespace shearjam
