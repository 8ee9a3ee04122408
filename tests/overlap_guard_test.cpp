// The overlap guard (observables/overlap_guard.hpp): a pair overlapping by more than a fraction of
// the smaller width of the two is named with its overlap and time; shallower ones pass. Expected
// overlaps from the geometry of two parallel ellipses stacked along their minor axes: they touch
// at a centre distance of (b_i + b_j) / 2, so the overlap is (b_i + b_j) / 2 - d exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <shearjam/observables/observables.hpp>
#include <shearjam/observables/overlap_guard.hpp>
#include <string>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

using FreeSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, Unbounded>;
using FreeSim = Simulation<Ellipse, Hookean, StokesDrag, Unbounded, Euler>;

/// Three ellipses along x (theta = 0): 0 (b = 0.5) at the origin, 1 (b = 0.5) far away, 2 (b = 1)
/// at (0, d), so that only the pair (0, 2) can touch.
FreeSim three_ellipses(double d) {
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Ellipse, StokesDrag> particles;
  particles.add(Ellipse(2.0, 0.5), hydro);
  particles.add(Ellipse(2.0, 0.5), hydro);
  particles.add(Ellipse(2.0, 1.0), hydro);
  const state_type x{0.0, 0.0, 0.0, 20.0, 0.0, 0.0, 0.0, d, 0.0};
  FreeSystem sys(std::move(particles), Unbounded{}, Hookean({100.0}), hydro, FreeSystem::params{},
                 Driving{Control::rate, 0.0, 0.0, 0.0});
  return FreeSim(std::move(sys), x, IntegratorSettings{.dt = 1e-3});
}

TEST(OverlapGuard, ADeepOverlapIsNamedWithThePairTheFractionOfTheSmallerWidthAndTheTime) {
  // Contact distance (0.5 + 1) / 2 = 0.75; d = 0.45: overlap 0.3 = 0.6 x the smaller width 0.5
  // (only 0.3 of the larger one, which must not be the reference).
  auto sim = three_ellipses(0.45);
  measure(sim, {});
  const double b_min = smallest_width(sim.system());
  EXPECT_DOUBLE_EQ(b_min, 0.5);
  try {
    check_overlap_depth(sim, 0.5, b_min, "dt = 1");
    FAIL() << "an overlap of 0.6 x the smaller width passed the guard";
  } catch (const OverlapTooDeep& e) {
    EXPECT_EQ(e.first(), 0);
    EXPECT_EQ(e.second(), 2);
    EXPECT_NEAR(e.overlap_fraction(), 0.6, 1e-9);
    EXPECT_EQ(e.time(), 0.0);
    const std::string what = e.what();
    EXPECT_NE(what.find("particle 0 and particle 2"), std::string::npos) << what;
    EXPECT_NE(what.find("time step too large or contacts too soft"), std::string::npos) << what;
    EXPECT_NE(what.find("(dt = 1)"), std::string::npos) << what;
  }
}

TEST(OverlapGuard, AnOverlapBelowTheLimitPasses) {
  // d = 0.55: overlap 0.2 = 0.4 x the smaller width; a real contact (the screen must not skip
  // it for being absent) that is within the limit.
  auto sim = three_ellipses(0.55);
  measure(sim, {});
  EXPECT_NEAR(sim.system().last_evaluation().overlap_max, 0.2, 1e-9);
  EXPECT_NO_THROW(check_overlap_depth(sim, 0.5, smallest_width(sim.system())));
  // The same pair against a limit of 0.3 x the smaller width is too deep.
  EXPECT_THROW(check_overlap_depth(sim, 0.3, smallest_width(sim.system())), OverlapTooDeep);
}

/// t_c = min over particles of (zeta_a, zeta_b, zeta_Mr / R^2) / k, as the app computes it.
template <class System>
double contact_time_of(const System& sys, double k) {
  double t_c = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < sys.particles().shape.size(); ++i) {
    const auto& c = sys.particles().hydro[i];
    const double R = sys.particles().shape[i].bounding_radius();
    t_c = std::min({t_c, c.zeta_a / k, c.zeta_b / k, c.zeta_Mr / (k * R * R)});
  }
  return t_c;
}

/// The app's tiny preparation (tests/app_end_to_end.sh): 16 ellipses alpha = 2 placed at phi 0.4
/// between ellipse walls, compressed at P = 1 under shear rate 0.05, k / P = 100, explicit Euler at
/// dt = dt_over_tc t_c; the guard checked once per time unit (0.05 strain, an output row) up to
/// t_end. Returns the guard's message, or "" when it never fired.
std::string guard_message(double dt_over_tc, double t_end) {
  const double k = 100.0;
  const Driving compress{Control::pressure, 0.05, 1.0, 0.0};
  const double t_c = contact_time_of(
      testing::walled_scene<Ellipse, Ellipse, Euler>(16, 2.0, 0.4, 5, compress, {.dt = 1.0}, k)
          .system(),
      k);
  auto sim = testing::walled_scene<Ellipse, Ellipse, Euler>(16, 2.0, 0.4, 5, compress,
                                                            {.dt = dt_over_tc * t_c}, k);
  const double b_min = smallest_width(sim.system());
  for (double t = 1.0; t <= t_end; t += 1.0) {
    sim.advance_to(t);
    measure(sim, {});
    try {
      check_overlap_depth(sim, 0.5, b_min);
    } catch (const OverlapTooDeep& e) {
      return e.what();
    }
  }
  return {};
}

TEST(OverlapGuard, ATimeStepFarAboveTheExplicitLimitIsStoppedAndTheAutomaticOneIsNot) {
  // 3 t_c: above the limit of one contact between two particles (t_c), the preparation lets
  // bodies pass into each other (phi above 1 without the guard); 0.2 t_c is the app's default.
  const std::string large = guard_message(3.0, 300.0);
  EXPECT_NE(large.find("time step too large or contacts too soft"), std::string::npos)
      << "dt = 3 t_c was not stopped within t = 300";
  EXPECT_EQ(guard_message(0.2, 300.0), "") << "the default step was stopped";
}

}  // namespace
}  // namespace shearjam
