// labels: unit hydro
//
// Chwang & Wu coefficients against an independent high-precision evaluation of the printed closed
// forms, the Jeffery orbit of a free particle integrated from the mobility, and the translational
// mobility against the analytic drag tensor.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <iostream>
#include <policies/hydro/drag_coefficients.hpp>
#include <policies/hydro/hydrodynamics_concept.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <vector>

namespace shearjam {
namespace {

// ---- the reference: printed closed forms in 113-bit arithmetic --------------------------------
// Only +, -, *, / of __float128 are used (libgcc), so no libquadmath is needed: sqrt by Newton,
// ln by argument reduction and the atanh series. Near alpha = 1 the printed forms cancel ~ 1/e^2
// digits; 113 bits leave > 20 correct digits even at alpha = 1 + 1e-12.
#ifdef __SIZEOF_FLOAT128__
using Quad = __float128;
constexpr bool kHaveQuad = true;
#else
using Quad = long double;
constexpr bool kHaveQuad = false;
#endif

Quad quad_sqrt(Quad x) {
  if (x == 0) return 0;
  Quad s = std::sqrt(static_cast<double>(x));
  for (int i = 0; i < 4; ++i) s = (s + x / s) / 2;
  return s;
}

// sum_k z^(2k+1) / (2k+1) = atanh(z), |z| < 1 (used for |z| <= 1/2).
Quad quad_atanh_series(Quad z) {
  const Quad z2 = z * z;
  Quad term = z, sum = 0;
  for (int k = 0; k < 400; ++k) {
    const Quad add = term / (2 * k + 1);
    sum += add;
    if (add < sum * Quad(1e-40)) break;
    term *= z2;
  }
  return sum;
}

Quad quad_log(Quad y) {
  const Quad ln2 = 2 * quad_atanh_series(Quad(1) / 3);
  int k = 0;
  while (y >= 2) y /= 2, ++k;
  while (y < 1) y *= 2, --k;
  return k * ln2 + 2 * quad_atanh_series((y - 1) / (y + 1));
}

struct QuadCoefficients {
  Quad fa, fb, Ma, Mb, Mr;
};

// The SI's formulas as printed, alpha > 1.
QuadCoefficients reference_coefficients(double alpha_d) {
  const Quad alpha = alpha_d;
  const Quad x = (alpha - 1) * (alpha + 1) / (alpha * alpha);
  const Quad e = quad_sqrt(x);
  const Quad L = e < Quad(0.5) ? 2 * quad_atanh_series(e) : quad_log((1 + e) / (1 - e));
  const Quad e3 = e * e * e;
  const Quad d_a = -2 * e + (1 + e * e) * L;
  const Quad fa = Quad(8) / 3 * e3 / d_a;
  const Quad fb = Quad(16) / 3 * e3 / (2 * e + (3 * e * e - 1) * L);
  return {fa, fb, fa, fa / (1 - e * e), 4 * e3 * (2 - e * e) / (3 * (1 - e * e)) / d_a};
}

// A second, plainer reference (long double, std::log) for checking the first one away from 1.
struct LongCoefficients {
  long double fa, fb, Mr;
};
LongCoefficients long_double_coefficients(long double alpha) {
  const long double e = std::sqrt(1.0L - 1.0L / (alpha * alpha));
  const long double L = std::log((1.0L + e) / (1.0L - e));
  const long double d_a = -2.0L * e + (1.0L + e * e) * L;
  return {8.0L / 3.0L * e * e * e / d_a,
          16.0L / 3.0L * e * e * e / (2.0L * e + (3.0L * e * e - 1.0L) * L),
          4.0L * e * e * e * (2.0L - e * e) / (3.0L * (1.0L - e * e)) / d_a};
}

double relative_error(double value, Quad ref) {
  const Quad d = (Quad(value) - ref) / ref;
  return static_cast<double>(d < 0 ? -d : d);
}

double max_relative_error(const DragCoefficients& c, const QuadCoefficients& r) {
  return std::max({relative_error(c.fa, r.fa), relative_error(c.fb, r.fb),
                   relative_error(c.Ma, r.Ma), relative_error(c.Mb, r.Mb),
                   relative_error(c.Mr, r.Mr)});
}

// alpha values near 1 need the 113-bit reference (long double would leave ~ 1e-8 at 1 + 1e-12).
void skip_without_quad() {
  if (!kHaveQuad) GTEST_SKIP() << "no __float128: no reference accurate near alpha = 1";
}

// alpha at which x = e^2 = 1 - 1/alpha^2 takes the value x.
double alpha_for_x(double x) { return 1.0 / std::sqrt(1.0 - x); }

// ---- coefficients ------------------------------------------------------------------------------

TEST(DragCoefficients, AreExactlyOneForADisc) {
  const DragCoefficients c = drag_coefficients(1.0);
  EXPECT_EQ(c.fa, 1.0);
  EXPECT_EQ(c.fb, 1.0);
  EXPECT_EQ(c.Ma, 1.0);
  EXPECT_EQ(c.Mb, 1.0);
  EXPECT_EQ(c.Mr, 1.0);
}

TEST(DragCoefficients, TheQuadReferenceAgreesWithALongDoubleEvaluationAwayFromADisc) {
  skip_without_quad();
  for (double alpha : {1.001, 1.2, 1.5, 2.04, 3.0, 7.0, 20.0}) {
    const QuadCoefficients q = reference_coefficients(alpha);
    const LongCoefficients l = long_double_coefficients(alpha);
    EXPECT_NEAR(static_cast<double>((Quad(l.fa) - q.fa) / q.fa), 0.0, 1e-15) << alpha;
    EXPECT_NEAR(static_cast<double>((Quad(l.fb) - q.fb) / q.fb), 0.0, 1e-15) << alpha;
    EXPECT_NEAR(static_cast<double>((Quad(l.Mr) - q.Mr) / q.Mr), 0.0, 1e-15) << alpha;
  }
}

TEST(DragCoefficients, MatchTheClosedFormsToOneInATrillionAtTheListedAspectRatios) {
  skip_without_quad();
  for (double alpha : {1.0 + 1e-12, 1.0 + 1e-9, 1.0 + 1e-6, 1.001, 1.01, 1.1, 1.5, 2.0, 2.04, 3.0,
                       5.0, 10.0, 20.0}) {
    const DragCoefficients c = drag_coefficients(alpha);
    const QuadCoefficients r = reference_coefficients(alpha);
    EXPECT_LT(relative_error(c.fa, r.fa), 1e-12) << "alpha " << alpha;
    EXPECT_LT(relative_error(c.fb, r.fb), 1e-12) << "alpha " << alpha;
    EXPECT_LT(relative_error(c.Ma, r.Ma), 1e-12) << "alpha " << alpha;
    EXPECT_LT(relative_error(c.Mb, r.Mb), 1e-12) << "alpha " << alpha;
    EXPECT_LT(relative_error(c.Mr, r.Mr), 1e-12) << "alpha " << alpha;
  }
}

TEST(DragCoefficients, MatchTheClosedFormsToOneInATrillionAcrossOneToTwenty) {
  skip_without_quad();
  std::vector<double> alphas;
  for (int i = 0; i <= 400; ++i) alphas.push_back(1.0 + std::pow(10.0, -12.0 + i * (13.28 / 400)));
  for (int i = 0; i <= 400; ++i) alphas.push_back(1.0 + 19.0 * i / 400.0);
  for (int i = -50; i <= 50; ++i) {  // across the series switch
    alphas.push_back(alpha_for_x(detail::kSeriesMaxX * (1.0 + 1e-3 * i)));
  }
  double worst = 0.0, worst_alpha = 1.0;
  for (double alpha : alphas) {
    if (alpha == 1.0 || alpha > 20.0) continue;
    const double err = max_relative_error(drag_coefficients(alpha), reference_coefficients(alpha));
    if (err > worst) worst = err, worst_alpha = alpha;
  }
  std::cout << "[ measured ] max relative error " << worst << " at alpha = " << worst_alpha
            << " over " << alphas.size() << " aspect ratios\n";
  RecordProperty("max_relative_error", std::to_string(worst));
  EXPECT_LT(worst, 1e-12);
}

TEST(DragCoefficients, SeriesAndClosedFormAreBothAccurateAtTheSwitch) {
  skip_without_quad();
  for (double f : {0.99, 1.0, 1.01}) {
    const double x = detail::kSeriesMaxX * f;
    const double alpha = alpha_for_x(x);
    const double xa = (alpha - 1.0) * (alpha + 1.0) / (alpha * alpha);
    const QuadCoefficients r = reference_coefficients(alpha);
    const auto s = detail::translation_coefficients_series(xa);
    const auto c = detail::translation_coefficients_closed(alpha, xa);
    EXPECT_LT(relative_error(s.fa, r.fa), 1e-14) << x;
    EXPECT_LT(relative_error(s.fb, r.fb), 1e-14) << x;
    EXPECT_LT(relative_error(c.fa, r.fa), 1e-14) << x;
    EXPECT_LT(relative_error(c.fb, r.fb), 1e-14) << x;
  }
}

// Why the series is there: even with a cancellation-free L, the printed forms in double precision
// miss the 1e-12 target near a disc (they lose ~ -log10(e^2) digits).
TEST(DragCoefficients, PrintedFormsInDoublePrecisionFailNearADiscWhereTheSeriesHolds) {
  skip_without_quad();
  const double alpha = 1.0 + 1e-9;
  const double x = (alpha - 1.0) * (alpha + 1.0) / (alpha * alpha);
  const QuadCoefficients r = reference_coefficients(alpha);
  EXPECT_GT(relative_error(detail::translation_coefficients_closed(alpha, x).fa, r.fa), 1e-12);
  EXPECT_LT(relative_error(detail::translation_coefficients_series(x).fa, r.fa), 1e-15);
}

TEST(DragCoefficients, SatisfyTheIdentitiesThatMakeJefferysOrbitExact) {
  for (int i = 0; i <= 1000; ++i) {
    const double alpha =
        i < 500 ? 1.0 + std::pow(10.0, -12.0 + i * (12.0 / 500)) : 1.0 + 19.0 * (i - 500) / 500.0;
    const DragCoefficients c = drag_coefficients(alpha);
    EXPECT_EQ(c.Ma, c.fa);
    EXPECT_NEAR(c.Mb / c.Ma / (alpha * alpha), 1.0, 1e-13) << alpha;
    EXPECT_NEAR(c.Mr / (0.5 * (c.Ma + c.Mb)), 1.0, 1e-13) << alpha;
  }
}

TEST(DragCoefficients, BroadsideDragExceedsEndOnDragAndBothFallBelowTheDiscValue) {
  for (double alpha : {1.0 + 1e-6, 1.5, 3.0, 20.0}) {
    const DragCoefficients c = drag_coefficients(alpha);
    EXPECT_GT(c.fb, c.fa) << alpha;
    EXPECT_LT(c.fb, 1.0) << alpha;
  }
}

// ---- the policy's interface --------------------------------------------------------------------

struct MissingMobility {
  struct params {};
  struct particle_constants {};
  static constexpr std::string_view name = "x";
  static constexpr bool needs_gap = false;
  static constexpr bool is_velocity_dependent_pairwise = false;
  explicit MissingMobility(params) {}
  particle_constants constants(double, double) const { return {}; }
};
static_assert(HydrodynamicsPolicy<StokesDrag>);
static_assert(!HydrodynamicsPolicy<MissingMobility>);
static_assert(!HydrodynamicsPolicy<int>);
static_assert(!StokesDrag::needs_gap && !StokesDrag::is_velocity_dependent_pairwise);

template <class S>
S make_shape(double a, double alpha) {
  if constexpr (S::has_orientation) {
    return S(a, a / alpha);
  } else {
    return S(a);
  }
}

// ---- Jeffery's orbit ---------------------------------------------------------------------------

template <class S>
class JefferyOrbit : public ::testing::Test {};
using OrientedShapes = ::testing::Types<Ellipse, Spherocylinder>;
TYPED_TEST_SUITE(JefferyOrbit, OrientedShapes);

// Strain gammadot t at which a torque-free particle starting along the flow has turned by -pi,
// from dtheta/dt = omega of StokesDrag::mobility (dopri5, dense output, root refined by bisection
// on the interpolant then one Newton step on the right-hand side). Returns +inf if it never does.
template <class S>
double half_turn_strain(const S& shape, double gammadot) {
  namespace odeint = boost::numeric::odeint;
  using State = std::vector<double>;
  const StokesDrag drag(StokesDrag::params{0.37});
  const StokesDrag::particle_constants k = drag.constants(shape);
  auto omega = [&](double theta) {
    return StokesDrag::mobility<S>(k, Vec2::Zero(), 0.0, unit(theta), Vec2(gammadot * 0.2, 0.0),
                                   gammadot)
        .omega;
  };
  auto rhs = [&](const State& s, State& ds, double) { ds[0] = omega(s[0]); };
  auto stepper = odeint::make_dense_output(1e-13, 1e-13, odeint::runge_kutta_dopri5<State>());
  stepper.initialize(State{0.0}, 0.0, 1e-3 / std::abs(gammadot));
  const double t_max = 100.0 / std::abs(gammadot);
  double previous = 0.0;
  while (stepper.current_time() < t_max) {
    const auto [t0, t1] = stepper.do_step(rhs);
    const double theta = stepper.current_state()[0];
    if (theta > previous) return -infinity;  // turned the wrong way
    previous = theta;
    if (theta > -pi) continue;
    double lo = t0, hi = t1;
    State s(1);
    for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      stepper.calc_state(mid, s);
      (s[0] > -pi ? lo : hi) = mid;
    }
    stepper.calc_state(lo, s);
    return gammadot * (lo + (-pi - s[0]) / omega(s[0]));
  }
  return infinity;
}

TYPED_TEST(JefferyOrbit, HalfTurnTakesAStrainOfPiTimesAlphaPlusOneOverAlpha) {
  for (double alpha : {1.0, 1.5, 2.0, 3.0, 5.0}) {
    for (double gammadot : {1.0, 0.25}) {
      const double strain = half_turn_strain(make_shape<TypeParam>(1.3, alpha), gammadot);
      const double expected = pi * (alpha + 1.0 / alpha);
      EXPECT_NEAR(strain / expected, 1.0, 1e-6) << "alpha " << alpha << " gammadot " << gammadot;
    }
  }
}

TYPED_TEST(JefferyOrbit, TurnsClockwiseInPositiveShearAndBackwardsWhenReversed) {
  const TypeParam shape = make_shape<TypeParam>(1.0, 3.0);
  const StokesDrag::particle_constants k = StokesDrag().constants(shape);
  for (int i = 0; i < 64; ++i) {
    const Vec2 e = unit(2.0 * pi * i / 64);
    EXPECT_LT(StokesDrag::mobility(k, Vec2::Zero(), 0.0, e, Vec2::Zero(), 1.0).omega, 0.0);
    EXPECT_GT(StokesDrag::mobility(k, Vec2::Zero(), 0.0, e, Vec2::Zero(), -1.0).omega, 0.0);
  }
}

TYPED_TEST(JefferyOrbit, AtAlphaThreeTurnsAtATenthOfTheShearRateAlongTheFlowAndNineTenthsAcross) {
  const StokesDrag::particle_constants k = StokesDrag().constants(make_shape<TypeParam>(2.1, 3.0));
  const double gammadot = 1.7;
  auto omega = [&](double theta) {
    return StokesDrag::mobility(k, Vec2::Zero(), 0.0, unit(theta), Vec2::Zero(), gammadot).omega;
  };
  EXPECT_NEAR(omega(0.0) / gammadot, -0.1, 1e-14);
  EXPECT_NEAR(omega(pi) / gammadot, -0.1, 1e-14);
  EXPECT_NEAR(omega(pi / 2) / gammadot, -0.9, 1e-14);
  EXPECT_NEAR(omega(-pi / 2) / gammadot, -0.9, 1e-14);
}

TYPED_TEST(JefferyOrbit, RateFollowsJefferysFormulaAtEveryOrientation) {
  for (double alpha : {1.0, 1.0 + 1e-9, 1.5, 3.0, 20.0}) {
    const StokesDrag::particle_constants k =
        StokesDrag(StokesDrag::params{2.5}).constants(make_shape<TypeParam>(0.8, alpha));
    for (int i = 0; i < 37; ++i) {
      const double theta = -pi + 2.0 * pi * i / 36, s = std::sin(theta), c = std::cos(theta);
      const double expected = -(alpha * alpha * s * s + c * c) / (alpha * alpha + 1.0);
      EXPECT_NEAR(StokesDrag::jeffery_rate(k, unit(theta), 1.0), expected, 1e-14);
    }
  }
}

TYPED_TEST(JefferyOrbit, TorqueAddsRotationAtTheInverseRotationalDrag) {
  const double eta = 0.6, a = 1.4, alpha = 2.04, b = a / alpha, T = 0.3;
  const StokesDrag::particle_constants k =
      StokesDrag(StokesDrag::params{eta}).constants(make_shape<TypeParam>(a, alpha));
  const Vec2 e = unit(0.7);
  const double free = StokesDrag::mobility(k, Vec2::Zero(), 0.0, e, Vec2::Zero(), 1.0).omega;
  const double driven = StokesDrag::mobility(k, Vec2::Zero(), T, e, Vec2::Zero(), 1.0).omega;
  const double expected = T / (4.0 * pi * eta * a * b * drag_coefficients(alpha).Mr);
  EXPECT_NEAR((driven - free) / expected, 1.0, 1e-14);
}

TEST(JefferyOrbitOfADisc, TurnsAtExactlyMinusHalfTheShearRate) {
  const StokesDrag::particle_constants k = StokesDrag().constants(Disc(1.3));
  for (double gammadot : {1.0, -0.3, 7.5}) {
    for (double theta : {0.0, 0.4, 2.0, -1.1}) {
      EXPECT_EQ(
          StokesDrag::mobility<Disc>(k, Vec2::Zero(), 0.0, unit(theta), Vec2::Zero(), gammadot)
              .omega,
          -gammadot / 2.0);
    }
  }
}

TEST(JefferyOrbitOfADisc, DiscConstantsAreStokesDragOfTheDiameter) {
  const double eta = 0.9, d = 1.3;
  const StokesDrag::particle_constants k = StokesDrag(StokesDrag::params{eta}).constants(Disc(d));
  EXPECT_EQ(k.zeta_a, 3.0 * pi * eta * d);
  EXPECT_EQ(k.zeta_b, 3.0 * pi * eta * d);
  EXPECT_EQ(k.zeta_Mr, 4.0 * pi * eta * d * d);
  EXPECT_EQ(k.zeta_Ma, k.zeta_Mr);
  EXPECT_EQ(k.zeta_Mb, k.zeta_Mr);
}

// ---- translation -------------------------------------------------------------------------------

template <class S>
class Translation : public ::testing::Test {};
using AllShapes = ::testing::Types<Disc, Ellipse, Spherocylinder>;
TYPED_TEST_SUITE(Translation, AllShapes);

constexpr double kEta = 0.45, kLength = 1.7, kAlpha = 3.0;
const double kThetas[] = {0.0, 0.3, pi / 2, 2.2, -0.9, pi};

template <class S>
double expected_c(bool along) {
  if constexpr (!S::has_orientation) {
    return 1.0;
  } else {
    const DragCoefficients c = drag_coefficients(kAlpha);
    return along ? c.fa : c.fb;
  }
}

template <class S>
StokesDrag::particle_constants test_constants() {
  return StokesDrag(StokesDrag::params{kEta}).constants(make_shape<S>(kLength, kAlpha));
}

template <class S>
BodyVelocity move(const Vec2& F, double T, double theta, const Vec2& u_f, double gammadot) {
  return StokesDrag::mobility<S>(test_constants<S>(), F, T, unit(theta), u_f, gammadot);
}

TYPED_TEST(Translation, ForceAlongTheAxisMovesAlongItAtOneOverThreePiEtaACfa) {
  const double mobility = 1.0 / (3.0 * pi * kEta * kLength * expected_c<TypeParam>(true));
  const Vec2 u_f(0.8, 0.0);
  for (double theta : kThetas) {
    const Vec2 e = unit(theta);
    const Vec2 u = move<TypeParam>(2.5 * e, 0.0, theta, u_f, 1.0).velocity;
    EXPECT_NEAR((u - u_f - 2.5 * mobility * e).norm(), 0.0, 1e-15) << theta;
  }
}

TYPED_TEST(Translation, ForceAcrossTheAxisMovesAcrossItAtOneOverThreePiEtaACfb) {
  const double mobility = 1.0 / (3.0 * pi * kEta * kLength * expected_c<TypeParam>(false));
  const Vec2 u_f(-0.2, 0.0);
  for (double theta : kThetas) {
    const Vec2 n = perp(unit(theta));
    const Vec2 u = move<TypeParam>(-1.5 * n, 0.0, theta, u_f, 1.0).velocity;
    EXPECT_NEAR((u - u_f + 1.5 * mobility * n).norm(), 0.0, 1e-15) << theta;
  }
}

// An oblique force: the analytic D^-1 = e e^T/(3 pi eta a c_fa) + e_perp e_perp^T/(3 pi eta a c_fb)
// in the lab frame; for an elongated body the velocity is turned from F towards the major axis.
TYPED_TEST(Translation, ObliqueForceGivesTheVelocityOfTheAnalyticDragTensor) {
  const double z_a = 3.0 * pi * kEta * kLength * expected_c<TypeParam>(true);
  const double z_b = 3.0 * pi * kEta * kLength * expected_c<TypeParam>(false);
  for (double theta : kThetas) {
    const double c = std::cos(theta), s = std::sin(theta);
    Eigen::Matrix2d mobility;
    mobility << c * c / z_a + s * s / z_b, c * s * (1.0 / z_a - 1.0 / z_b),
        c * s * (1.0 / z_a - 1.0 / z_b), s * s / z_a + c * c / z_b;
    const Vec2 F = 1.2 * unit(theta + pi / 4);  // 45 degrees from the axis
    const Vec2 w = move<TypeParam>(F, 0.0, theta, Vec2::Zero(), 1.0).velocity;
    EXPECT_NEAR((w - mobility * F).norm(), 0.0, 1e-14 * F.norm() / z_a) << theta;
    const double turn = cross(F, w) / (F.norm() * w.norm());  // sin of the angle F -> w
    if constexpr (TypeParam::has_orientation) {
      EXPECT_LT(turn, -0.05) << theta;  // clockwise, towards the axis at theta
    } else {
      EXPECT_NEAR(turn, 0.0, 1e-15) << theta;
    }
  }
}

TYPED_TEST(Translation, ForceFreeParticleMovesWithTheFluid) {
  for (double theta : kThetas) {
    for (double y : {-2.0, 0.0, 3.5}) {
      const double gammadot = 0.7;
      const Vec2 u_f(gammadot * y, 0.0);
      const BodyVelocity v = move<TypeParam>(Vec2::Zero(), 0.0, theta, u_f, gammadot);
      EXPECT_EQ(v.velocity, u_f);
    }
  }
}

TYPED_TEST(Translation, ViscousForceAndTorqueBalanceTheAppliedOnes) {
  const StokesDrag::particle_constants k = test_constants<TypeParam>();
  const Vec2 F(0.4, -1.1), u_f(0.3, 0.0);
  const double T = -0.25, gammadot = 1.3;
  for (double theta : kThetas) {
    const Vec2 e = unit(theta);
    const BodyVelocity v = move<TypeParam>(F, T, theta, u_f, gammadot);
    EXPECT_NEAR((StokesDrag::drag_force(k, v.velocity, e, u_f) + F).norm(), 0.0, 1e-14);
    EXPECT_NEAR(StokesDrag::drag_torque(k, v.omega, e, gammadot) + T, 0.0, 1e-14);
  }
}

TYPED_TEST(Translation, DragTensorIsTheInverseOfTheMobilityTensor) {
  const StokesDrag::particle_constants k = test_constants<TypeParam>();
  for (double theta : kThetas) {
    const Vec2 e = unit(theta);
    const StokesDrag::DragTensor D = StokesDrag::drag_tensor(k, e);
    const Eigen::Matrix2d product = D.translational * StokesDrag::translational_mobility(k, e);
    EXPECT_NEAR((product - Eigen::Matrix2d::Identity()).norm(), 0.0, 1e-15);
    EXPECT_NEAR(D.translational.determinant(), k.zeta_a * k.zeta_b, 1e-13 * k.zeta_a * k.zeta_b);
    EXPECT_EQ(D.rotational, k.zeta_Mr);
    EXPECT_EQ(k.zeta_a, 3.0 * pi * kEta * kLength * expected_c<TypeParam>(true));
  }
}

TYPED_TEST(Translation, ThetaDerivativeMatchesCentralDifferences) {
  const StokesDrag::particle_constants k = test_constants<TypeParam>();
  const Vec2 F(0.9, 0.35);
  const double gammadot = 1.1, h = 1e-5;
  for (double theta : kThetas) {
    auto at = [&](double t) {
      return StokesDrag::mobility(k, F, 0.2, unit(t), Vec2(0.1, 0.0), gammadot);
    };
    const BodyVelocity plus = at(theta + h), minus = at(theta - h);
    const BodyVelocity d = StokesDrag::mobility_theta_derivative(k, F, unit(theta), gammadot);
    const Vec2 du = (plus.velocity - minus.velocity) / (2.0 * h);
    const double dw = (plus.omega - minus.omega) / (2.0 * h);
    EXPECT_NEAR((d.velocity - du).norm(), 0.0, 1e-9) << theta;
    EXPECT_NEAR(d.omega, dw, 1e-9) << theta;
    if constexpr (TypeParam::has_orientation) {  // not trivially zero
      EXPECT_GT(std::abs(d.omega) + d.velocity.norm(), 1e-3) << theta;
    }
  }
}

}  // namespace
}  // namespace shearjam
