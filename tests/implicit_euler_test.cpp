// The implicit (backward) Euler stepper (issue 8): first order against a tight reference, the
// same physics as explicit Euler on a short run of a small ellipse scene between walls (rate and
// stress control), bit-identical results for any thread count, rejected steps instead of wrong
// ones, a loud stall, a resume from the stepper's memory that continues bit for bit, and the
// same steps whichever linear solver factorises the Newton matrix, and damped steps (backtracks,
// the geometric stiffness dropped) that still follow a tight reference. Arrest of a jammed packing
// and k / P = 1e5 are in stability_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <policies/integrator/implicit_euler.hpp>
#include <shearjam/observables/observables.hpp>
#include <type_traits>

#include "support/scenes.hpp"

namespace shearjam {
namespace {

using FreeSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, Unbounded>;
template <class I>
using FreeSim = Simulation<Ellipse, Hookean, StokesDrag, Unbounded, I>;
using Walls = RoughWalls<Ellipse>;
using WallSystem = OverdampedSystem<Ellipse, Hookean, StokesDrag, Walls>;
template <class I>
using WallSim = Simulation<Ellipse, Hookean, StokesDrag, Walls, I>;

static_assert(ImplicitSystem<WallSystem> && ImplicitSystem<FreeSystem>);
static_assert(ImplicitSystem<
              OverdampedSystem<Spherocylinder, Hookean, StokesDrag, RoughWalls<Spherocylinder>>>);

/// Three overlapping ellipses (alpha = 3) in unbounded shear: a smooth problem as long as no
/// contact opens.
template <class I>
FreeSim<I> cluster(double k, IntegratorSettings is) {
  StokesDrag hydro(StokesDrag::params{1.0});
  Particles<Ellipse, StokesDrag> particles;
  state_type x;
  const double bodies[3][4] = {
      {1.0, 0.0, 0.0, 0.3}, {1.2, 0.45, 0.2, 1.1}, {0.9, -0.25, 0.3, -0.6}};
  for (const auto& b : bodies) {
    particles.add(Ellipse(b[0], b[0] / 3.0), hydro);
    x.insert(x.end(), {b[1], b[2], b[3]});
  }
  FreeSystem sys(std::move(particles), Unbounded{}, Hookean({k}), hydro, FreeSystem::params{},
                 {Control::rate, 0.5, 0.0, 0.0});
  return FreeSim<I>(std::move(sys), x, is);
}

double max_difference(const state_type& a, const state_type& b) {
  double d = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

TEST(ImplicitEuler, ConvergesAtFirstOrderToATightReference) {
  const double k = 20.0, T = 1.0;
  auto ref = cluster<Dopri5>(k, {.dt = 1e-4, .abs_tol = 1e-12, .rel_tol = 0.0});
  const long contacts0 = ref.evaluate_now().contacts_flowing;
  ASSERT_GE(contacts0, 2) << "the cluster must start in contact";
  ref.advance_to(T);
  ASSERT_EQ(ref.evaluate_now().contacts_flowing, contacts0) << "a contact opened: not smooth";
  std::vector<double> error;
  for (int steps : {20, 40, 80, 160}) {
    const double h = T / steps;
    IntegratorSettings is{.dt = h, .abs_tol = 1e-12, .dt_max = h};
    is.max_strain_step = 1.0;
    is.contact_change_target = 1.0;
    is.newton_max_iterations = 40;  // abs_tol 1e-12 takes about 6 (linear rate ~ strain per step)
    auto sim = cluster<ImplicitEuler>(k, is);
    const long taken = sim.advance_to(T);
    EXPECT_EQ(taken, steps) << "fixed steps expected (no rejection, no growth)";
    error.push_back(max_difference(sim.state(), ref.state()));
  }
  for (std::size_t i = 1; i < error.size(); ++i) {
    const double ratio = error[i - 1] / error[i];
    EXPECT_GT(ratio, 1.8) << "halving h from T/" << (10 << i) << ": errors " << error[i - 1]
                          << " -> " << error[i];
    EXPECT_LT(ratio, 2.2) << "halving h from T/" << (10 << i) << ": errors " << error[i - 1]
                          << " -> " << error[i];
  }
}

/// 24 ellipses (alpha = 3) compressed at P = 1 with k / P = 1e3.
struct Packing {
  WallSystem sys;
  state_type x;
  double t;
};
const Packing& packing() {
  static const Packing p = [] {
    auto sim = testing::walled_scene<Ellipse, Ellipse, Dopri5>(
        24, 3.0, 0.4, 9, {Control::pressure, 0.0, 1.0, 0.0},
        {.dt = 1e-3, .abs_tol = 1e-7, .rel_tol = 0}, 1e3);
    sim.advance_to(30.0);
    return Packing{sim.system(), sim.state(), sim.time()};
  }();
  return p;
}

/// The contact relaxation time min (zeta_a, zeta_b, zeta_Mr / R^2) / k of the packing.
double contact_time(const WallSystem& sys) {
  double t = infinity;
  const auto& p = sys.particles();
  const double k = sys.contact_law().p.k;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& c = p.hydro[i];
    const double R = p.shape[i].bounding_radius();
    t = std::min({t, c.zeta_a / k, c.zeta_b / k, c.zeta_Mr / (k * R * R)});
  }
  return t;
}

template <class I>
WallSim<I> from_packing(Driving d, IntegratorSettings is) {
  WallSystem sys = packing().sys;
  sys.set_driving(d);
  return WallSim<I>(std::move(sys), packing().x, is, packing().t);
}

/// Largest distance between the particles of two states (minimum image in x).
double max_distance(const state_type& a, const state_type& b, std::int32_t n, double L) {
  double d = 0.0;
  for (std::int32_t i = 0; i < n; ++i) {
    double dx = a[3 * i] - b[3 * i];
    dx -= L * std::nearbyint(dx / L);
    d = std::max(d, std::hypot(dx, a[3 * i + 1] - b[3 * i + 1]));
  }
  return d;
}

/// Largest non-affine displacement over a run at shear rate g (x_top tracks the affine part).
double max_nonaffine(const state_type& x0, const state_type& x1, std::int32_t n) {
  const double strain = (x1[3 * n] - x0[3 * n]) / x0[3 * n + 1];
  double d = 0.0;
  for (std::int32_t i = 0; i < n; ++i) {
    const double dx = x1[3 * i] - x0[3 * i] - strain * x0[3 * i + 1];
    d = std::max(d, std::hypot(dx, x1[3 * i + 1] - x0[3 * i + 1]));
  }
  return d;
}

IntegratorSettings implicit_settings() {
  IntegratorSettings is{.dt = 1e-3, .abs_tol = 1e-9};
  is.max_strain_step = 1e-4;
  return is;
}

TEST(ImplicitEuler, AgreesWithExplicitEulerOnAShortRateControlledRun) {
  const Driving d{Control::rate, 1e-2, 0.0, 0.0};
  const double tc = contact_time(packing().sys);
  auto expl = from_packing<Euler>(d, {.dt = 0.2 * tc});
  auto impl = from_packing<ImplicitEuler>(d, implicit_settings());
  const double T = packing().t + 5.0;  // strain 0.05
  const long explicit_steps = expl.advance_to(T);
  const long implicit_steps = impl.advance_to(T);
  const std::int32_t n = expl.system().particle_count();
  const double L = expl.system().boundary().length();
  const double nonaffine = max_nonaffine(packing().x, expl.state(), n);
  ASSERT_GT(nonaffine, 1e-3) << "the run must rearrange the packing";
  // Both are first order; with the implicit step at a strain of 1e-4 the two trajectories agree
  // to a few per cent of the non-affine motion.
  EXPECT_LT(max_distance(expl.state(), impl.state(), n, L), 0.05 * nonaffine);
  const Observables oe = measure(expl, {}), oi = measure(impl, {});
  EXPECT_NEAR(oi.pressure_top, oe.pressure_top, 0.05 * std::abs(oe.pressure_top));
  EXPECT_EQ(oi.Z, oe.Z);
  EXPECT_LT(implicit_steps * 10, explicit_steps) << "the implicit steps must be much longer";
}

TEST(ImplicitEuler, AgreesWithExplicitEulerOnAShortStressControlledRun) {
  const Driving d{Control::stress, 0.0, 0.0, 0.5};
  const double tc = contact_time(packing().sys);
  auto expl = from_packing<Euler>(d, {.dt = 0.2 * tc});
  auto impl = from_packing<ImplicitEuler>(d, implicit_settings());
  const double T = packing().t + 2.0;
  expl.advance_to(T);
  impl.advance_to(T);
  const std::int32_t n = expl.system().particle_count();
  const double H = packing().x[3 * n + 1];
  const double strain_e = (expl.state()[3 * n] - packing().x[3 * n]) / H;
  const double strain_i = (impl.state()[3 * n] - packing().x[3 * n]) / H;
  ASSERT_GT(strain_e, 1e-3) << "sigma = 0.5 P must shear the packing";
  EXPECT_NEAR(strain_i, strain_e, 0.03 * strain_e);
  const double L = expl.system().boundary().length();
  EXPECT_LT(max_distance(expl.state(), impl.state(), n, L),
            0.05 * max_nonaffine(packing().x, expl.state(), n));
}

TEST(ImplicitEuler, ResultsDoNotDependOnTheThreadCount) {
  const Driving d{Control::stress, 0.0, 0.0, 0.5};
  auto one = from_packing<ImplicitEuler>(d, implicit_settings());
  auto two = from_packing<ImplicitEuler>(d, implicit_settings());
  one.system().set_threads(1);
  two.system().set_threads(2, 1);
  const double T = packing().t + 0.5;
  one.advance_to(T);
  two.advance_to(T);
  ASSERT_EQ(one.steps(), two.steps());
  for (std::size_t k = 0; k < one.state().size(); ++k)
    ASSERT_EQ(one.state()[k], two.state()[k]) << "entry " << k;
}

TEST(ImplicitEuler, ATooLongFirstStepIsRejectedAndRetriedNotTakenWrong) {
  // A first trial step of 100 time units (strain 1 at this rate): the stepper must shorten it.
  const Driving d{Control::rate, 1e-2, 0.0, 0.0};
  IntegratorSettings is = implicit_settings();
  is.dt = 100.0;
  auto impl = from_packing<ImplicitEuler>(d, is);
  auto ref = from_packing<ImplicitEuler>(d, implicit_settings());
  const double T = packing().t + 1.0;
  impl.advance_to(T);
  ref.advance_to(T);
  const auto& st = impl.stepping().stats();
  EXPECT_GT(st.rejected_newton + st.rejected_contacts + st.rejected_strain, 0);
  const std::int32_t n = impl.system().particle_count();
  EXPECT_LT(max_distance(impl.state(), ref.state(), n, impl.system().boundary().length()),
            0.05 * max_nonaffine(packing().x, ref.state(), n));
}

TEST(ImplicitEuler, StallsLoudlyWhenNoStepAboveDtMinConverges) {
  const Driving d{Control::rate, 1e-2, 0.0, 0.0};
  IntegratorSettings is = implicit_settings();
  is.dt = 10.0;
  is.dt_min = 5.0;  // far above any step that keeps the contacts
  is.newton_max_iterations = 1;
  auto impl = from_packing<ImplicitEuler>(d, is);
  try {
    impl.advance_to(packing().t + 100.0);
    FAIL() << "expected StepperStalled";
  } catch (const StepperStalled& e) {
    EXPECT_NE(std::string(e.what()).find("implicit Euler"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("last rejection"), std::string::npos) << e.what();
  }
  for (double v : impl.state()) ASSERT_TRUE(std::isfinite(v));
}

/// Continues `from` in a fresh simulation: state, time, steps, driving, next step, neighbour
/// list and (when remember is true) the stepper memory, as a checkpoint restores them.
template <class I>
WallSim<I> continued(const WallSim<I>& from, bool remember) {
  auto c = from_packing<I>(from.system().driving(), implicit_settings());
  c.restore(from.state(), from.time(), from.steps(), from.system().driving(),
            from.stepping().next_dt(), from.system().neighbours().snapshot(),
            remember ? from.stepping_memory() : SteppingMemory{});
  return c;
}

TEST(ImplicitEuler, ResumedFromItsMemoryContinuesBitIdentically) {
  const Driving d{Control::stress, 0.0, 0.0, 0.5};
  auto whole = from_packing<ImplicitEuler>(d, implicit_settings());
  auto first = from_packing<ImplicitEuler>(d, implicit_settings());
  const double T = packing().t + 1.0, half = packing().t + 0.5;
  // Both stop at `half` (a step is shortened to land there), as a run stops at its checkpoints.
  whole.advance_to(half);
  whole.advance_to(T);
  first.advance_to(half);
  auto resumed = continued(first, true);
  resumed.advance_to(T);
  ASSERT_EQ(resumed.steps(), whole.steps());
  for (std::size_t k = 0; k < whole.state().size(); ++k)
    ASSERT_EQ(resumed.state()[k], whole.state()[k]) << "entry " << k;
  // Control: without the memory (the predictor restarts from the affine flow) the same resume
  // is not bit-identical, so the memory is what makes the continuation exact.
  auto forgetful = continued(first, false);
  forgetful.advance_to(T);
  EXPECT_NE(forgetful.state(), whole.state());
}

TEST(ImplicitEuler, RecallRefusesAMalformedMemory) {
  auto sim = from_packing<ImplicitEuler>({Control::stress, 0.0, 0.0, 0.5}, implicit_settings());
  sim.advance_to(packing().t + 0.1);
  SteppingMemory m = sim.stepping_memory();
  m.integers.pop_back();
  EXPECT_THROW(sim.stepping().recall(m), std::runtime_error);
}

/// Newton stops once its correction is below abs_tol = 1e-9 whatever solves or approximates the
/// linear system, so two runs that differ only there take steps that agree to about abs_tol
/// each: over a dissipative short run the states differ by at most steps x abs_tol. Returns the
/// number of steps of ref.
template <class A, class B>
long expect_same_steps_to_newton_tolerance(A& ref, B& sim, double T) {
  const long steps = ref.advance_to(T);
  sim.advance_to(T);
  const std::int32_t n = ref.system().particle_count();
  const double L = ref.system().boundary().length();
  EXPECT_GT(steps, 5);
  EXPECT_LT(max_distance(sim.state(), ref.state(), n, L),
            static_cast<double>(steps) * implicit_settings().abs_tol);
  EXPECT_EQ(measure(sim, {}).Z, measure(ref, {}).Z);
  return steps;
}

TEST(ImplicitEuler, ChordIterationsTakeTheStepsOfFullNewtonToItsTolerance) {
  // Reusing a step's factorisation (reuse_factorization) changes how Newton gets to its
  // tolerance, not where: the converged steps agree to about abs_tol each, as for a change of
  // linear solver, and the run factorises less often.
  const Driving d{Control::stress, 0.0, 0.0, 0.5};
  IntegratorSettings full = implicit_settings();
  full.reuse_factorization = false;
  auto ref = from_packing<ImplicitEuler>(d, full);
  auto sim = from_packing<ImplicitEuler>(d, implicit_settings());
  expect_same_steps_to_newton_tolerance(ref, sim, packing().t + 2.0);
  const ImplicitEulerStats &a = sim.stepping().stats(), &b = ref.stepping().stats();
  EXPECT_EQ(b.chord_iterations, 0);
  EXPECT_GT(a.chord_iterations, 0);
  EXPECT_LT(a.newton_iterations, b.newton_iterations) << "fewer factorisations with reuse";
}

TEST(ImplicitEuler, DampedStepsOfACompressionFromALoosePlacementFollowDopri5) {
  // 60 ellipses placed at phi = 0.4 and compressed at P = 1, Newton tolerance 1e-6 (the app's
  // 1e-6 <b> is 3.3e-7 here): particles pushed into new contacts make Newton's full correction
  // overshoot, so the run backtracks, gives up the geometric stiffness inside line searches
  // (which then go on along their direction) and takes no chord iteration after a damped step.
  // Its trajectory must still be backward Euler's: against Dopri5 at tolerance 1e-8 it agrees to
  // within about one step's motion (first order; 65 steps here, about 1.5 % of the motion each
  // on average).
  const Driving d{Control::pressure, 0.0, 1.0, 0.0};
  auto impl = testing::walled_scene<Ellipse, Ellipse, ImplicitEuler>(
      60, 3.0, 0.4, 9, d, {.dt = 1e-3, .abs_tol = 1e-6}, 1e3);
  auto ref = testing::walled_scene<Ellipse, Ellipse, Dopri5>(
      60, 3.0, 0.4, 9, d, {.dt = 1e-4, .abs_tol = 1e-8, .rel_tol = 0}, 1e3);
  const state_type x0 = ref.state();
  impl.advance_to(20.0);
  ref.advance_to(20.0);
  const ImplicitEulerStats& s = impl.stepping().stats();
  EXPECT_GT(s.backtracks, 0) << "the run must take damped steps";
  EXPECT_GT(s.geometric_dropped, 0) << "the run must give up the geometric stiffness";
  const std::int32_t n = ref.system().particle_count();
  const double L = ref.system().boundary().length();
  const double moved = max_distance(ref.state(), x0, n, L);
  ASSERT_GT(moved, 0.5) << "the compression must move the particles";
  EXPECT_LT(max_distance(impl.state(), ref.state(), n, L), 0.02 * moved);
  EXPECT_NEAR(impl.state()[3 * n + 1], ref.state()[3 * n + 1], 1e-3 * ref.state()[3 * n + 1]);
}

TEST(ImplicitEuler, APatternWithSlackTakesTheStepsOfTheTouchingPairsPatternToItsTolerance) {
  // Keeping pairs that came apart in the Newton matrix's pattern (pattern_slack) adds zeros to
  // A, which changes only the ordering and so the round-off: the converged steps agree to about
  // abs_tol each, and fewer patterns are made.
  const Driving d{Control::stress, 0.0, 0.0, 0.5};
  IntegratorSettings tight = implicit_settings();
  tight.pattern_slack = 0.0;
  IntegratorSettings slack = implicit_settings();
  slack.pattern_slack = 0.5;
  auto ref = from_packing<ImplicitEuler>(d, tight);
  auto sim = from_packing<ImplicitEuler>(d, slack);
  expect_same_steps_to_newton_tolerance(ref, sim, packing().t + 2.0);
  EXPECT_LT(sim.stepping().stats().patterns, ref.stepping().stats().patterns);
  IntegratorSettings bad = implicit_settings();
  bad.pattern_slack = -1.0;
  EXPECT_THROW(implicit_euler_stepper<>{bad}, std::invalid_argument);
}

/// Every linear solver for the Newton matrix (jacobian/linear_solvers.hpp).
template <class S>
class ImplicitEulerLinearSolver : public ::testing::Test {};
using LinearSolvers = ::testing::Types<BlockLdltSolver, SimplicialLdltSolver, SimplicialLltSolver,
                                       CgIncompleteCholeskySolver, CgDiagonalSolver>;
TYPED_TEST_SUITE(ImplicitEulerLinearSolver, LinearSolvers);

TYPED_TEST(ImplicitEulerLinearSolver, TakesTheStepsOfAnotherDirectSolverToNewtonsTolerance) {
  // The reference is the block LDL^T (the default), and for the block LDL^T itself Eigen's
  // scalar one: every solver is compared with a different factorisation.
  using Reference = std::conditional_t<std::is_same_v<TypeParam, BlockLdltSolver>,
                                       SimplicialLdltSolver, BlockLdltSolver>;
  const Driving d{Control::rate, 1e-2, 0.0, 0.0};
  auto ref = from_packing<ImplicitEulerWith<Reference>>(d, implicit_settings());
  auto sim = from_packing<ImplicitEulerWith<TypeParam>>(d, implicit_settings());
  expect_same_steps_to_newton_tolerance(ref, sim, packing().t + 2.0);
}

}  // namespace
}  // namespace shearjam
