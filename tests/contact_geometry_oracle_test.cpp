// labels: unit geometry
//
// Pair contacts of every shape pair against an independent brute-force oracle
// (support/contact_oracle.hpp), on random pairs and on the hard cases; symmetry and invariances;
// forces and torques against central differences of U = k delta^2 / 2; warm starts.
#include <gtest/gtest.h>

#include <cstring>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#if __has_include(<shearjam/geometry/spherocylinder_pairs.hpp>)
#define SHEARJAM_TEST_SPHEROCYLINDER_PAIRS 1
#include <shearjam/geometry/contact.hpp>
#else
#define SHEARJAM_TEST_SPHEROCYLINDER_PAIRS 0
#include <shearjam/geometry/disc_disc.hpp>
#include <shearjam/geometry/ellipse_pairs.hpp>
namespace shearjam {
// contact.hpp (which derives the reversed orders) needs spherocylinder_pairs.hpp
inline ContactGeometry contact(const Ellipse& si, const Pose& pi, const Disc& sj, const Pose& pj,
                               WarmStart* = nullptr) {
  ContactGeometry g = contact(sj, pj, si, pi);
  std::swap(g.point_i, g.point_j);
  std::swap(g.radius_i, g.radius_j);
  g.normal = -g.normal;
  return g;
}
}  // namespace shearjam
#endif
#include <support/contact_oracle.hpp>

namespace shearjam {
namespace {

using testing::oracle_contact;
using testing::OracleResult;

template <class SI, class SJ>
struct PairOf {
  using I = SI;
  using J = SJ;
};

using PairTypes =
    ::testing::Types<PairOf<Disc, Disc>, PairOf<Disc, Ellipse>, PairOf<Ellipse, Ellipse>
#if SHEARJAM_TEST_SPHEROCYLINDER_PAIRS
                     ,
                     PairOf<Spherocylinder, Spherocylinder>, PairOf<Disc, Spherocylinder>,
                     PairOf<Ellipse, Spherocylinder>
#endif
                     >;

template <class S>
S make_shape(double a, double alpha) {
  if constexpr (std::is_same_v<S, Disc>)
    return Disc(a);
  else
    return S(a, a / alpha);
}

double angle_diff(double x, double y) { return std::abs(std::remainder(x - y, 2.0 * pi)); }

/// The angle of the contact normal, in (-pi, pi].
double angle_of(const ContactGeometry& g) { return std::atan2(g.normal.y(), g.normal.x()); }

/// Smallest radius of curvature of a shape (a tip of an ellipse, a cap of a spherocylinder).
template <class S>
double min_curvature_radius(const S& s) {
  if constexpr (std::is_same_v<S, Ellipse>)
    return 0.5 * s.b * s.b / s.a;
  else
    return 0.5 * s.width();
}

template <class SI, class SJ>
struct Config {
  SI si;
  Pose pi;
  SJ sj;
  Pose pj;
  double wmin() const { return std::min(si.width(), sj.width()); }
  double lmax() const { return std::max(si.length(), sj.length()); }
};

template <class SI, class SJ>
void print(const char* what, const Config<SI, SJ>& c, const ContactGeometry& g,
           const OracleResult& o) {
  std::printf(
      "%s: %s(%.17g,%.17g) at (%.17g, %.17g, %.17g) / %s(%.17g,%.17g) at (%.17g, %.17g, %.17g)\n"
      "  solver s=%.17g angle=%.17g   oracle s=%.17g angle=%.17g unique=%d\n",
      what, std::string(SI::name).c_str(), c.si.length(), c.si.width(), c.pi.centre.x(),
      c.pi.centre.y(), c.pi.theta, std::string(SJ::name).c_str(), c.sj.length(), c.sj.width(),
      c.pj.centre.x(), c.pj.centre.y(), c.pj.theta, g.signed_distance, angle_of(g),
      o.signed_distance, o.normal_angle, int(o.unique));
}

template <class P>
class ContactGeometryOracle : public ::testing::Test {
 public:  // for the free test helpers below
  using SI = typename P::I;
  using SJ = typename P::J;
  using C = Config<SI, SJ>;

  std::mt19937_64 rng{20240611};
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  }

  /// Random shapes (a in [0.5, 1.5], alpha in [1, 5]) and poses at any orientation with
  /// |c_j - c_i| spanning every signed distance from a deep overlap to beyond a gap of 0.5.
  C random_config(double alpha_max = 5.0) {
    C c{make_shape<SI>(uniform(0.5, 1.5), uniform(1.0, alpha_max)), Pose{},
        make_shape<SJ>(uniform(0.5, 1.5), uniform(1.0, alpha_max)), Pose{}};
    c.pi = Pose{Vec2{uniform(-2.0, 2.0), uniform(-2.0, 2.0)}, uniform(-pi, pi)};
    const double lo = 0.5 * (c.si.width() + c.sj.width()) - 0.1 * c.wmin();
    const double hi = 0.5 * (c.si.length() + c.sj.length()) + 0.5;
    const double d = uniform(std::max(0.0, lo), hi), phi = uniform(-pi, pi);
    c.pj = Pose{c.pi.centre + d * unit(phi), uniform(-pi, pi)};
    return c;
  }

  /// A random configuration whose signed distance (by the oracle) is in [-0.1 w_min, 0.5].
  std::pair<C, OracleResult> random_in_range(int samples, double smin_rel = -0.1,
                                             double smax = 0.5) {
    for (;;) {
      const C c = random_config();
      const OracleResult o = oracle_contact(c.si, c.pi, c.sj, c.pj, samples);
      if (o.signed_distance >= smin_rel * c.wmin() && o.signed_distance <= smax) return {c, o};
    }
  }

  /// Compares with the oracle; returns false (and prints) on disagreement.
  bool agrees(const C& c, const ContactGeometry& g, const OracleResult& o, const char* what) {
    const bool ok_s = std::abs(g.signed_distance - o.signed_distance) <= 1e-10 * c.wmin();
    const bool ok_n = !o.unique || angle_diff(angle_of(g), o.normal_angle) <= 1e-7;
    const bool ok_v = std::abs(g.normal.norm() - 1.0) < 1e-12;
    if (!(ok_s && ok_n && ok_v)) print(what, c, g, o);
    return ok_s && ok_n && ok_v;
  }

  ContactGeometry solve(const C& c, WarmStart* w = nullptr) {
    return contact(c.si, c.pi, c.sj, c.pj, w);
  }

  /// Checks a list of hand-made configurations against the oracle (dense sampling).
  void check_cases(const std::vector<C>& cases, const char* what) {
    int failures = 0;
    for (const C& c : cases) {
      const OracleResult o = oracle_contact(c.si, c.pi, c.sj, c.pj, 4096);
      if (!agrees(c, solve(c), o, what) && ++failures > 10) break;
    }
    EXPECT_EQ(failures, 0) << what;
  }
};

TYPED_TEST_SUITE(ContactGeometryOracle, PairTypes);

// ---- agreement with the oracle -----------------------------------------------------------------

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleOnRandomPairs) {
  // Every generated pair is checked (deeper overlaps too); it runs until 1e5 of them lie in the
  // range of the requirement, signed distance in [-0.1 w_min, 0.5].
  constexpr int kPairs = 100000;
  int failures = 0, unique = 0, in_range = 0;
  while (in_range < kPairs) {
    const auto c = this->random_config();
    const OracleResult o = oracle_contact(c.si, c.pi, c.sj, c.pj, 256);
    if (o.signed_distance >= -0.1 * c.wmin() && o.signed_distance <= 0.5) {
      ++in_range;
      unique += o.unique;
    }
    if (!this->agrees(c, this->solve(c), o, "random") && ++failures > 10) break;
  }
  EXPECT_EQ(failures, 0);
  EXPECT_GT(unique, kPairs * 99 / 100);  // the normal is unique almost everywhere in this range
}

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleTipToTip) {
  using Cf = typename TestFixture::C;
  std::vector<Cf> cases;
  for (int k = 0; k < 400; ++k) {
    Cf c = this->random_config();
    const Vec2 e = unit(c.pi.theta);
    const double rho = min_curvature_radius(c.si) + min_curvature_radius(c.sj);
    // overlap / (rho_i + rho_j) from 1e-12 to 0.5, and gaps
    const double q = k % 2 ? std::pow(10.0, this->uniform(-12.0, std::log10(0.5)))
                           : -this->uniform(0.0, 0.5) / rho;
    const double tilt = k % 4 < 2 ? 0.0 : this->uniform(-1e-3, 1e-3);
    c.pj.set_theta(c.pi.theta + (k % 3 == 0 ? pi : 0.0) + tilt);
    c.pj.centre = c.pi.centre + (0.5 * (c.si.length() + c.sj.length()) - q * rho) * e;
    cases.push_back(c);
    if (tilt == 0.0) {
      // aligned tips: the signed distance is exact and the normal is the axis
      const ContactGeometry g = this->solve(c);
      EXPECT_NEAR(g.signed_distance, -q * rho, 1e-10 * c.wmin() + 1e-15);
      EXPECT_LT(angle_diff(angle_of(g), c.pi.theta), 1e-7);
    }
  }
  this->check_cases(cases, "tip to tip");
}

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleTipToFlank) {
  using Cf = typename TestFixture::C;
  std::vector<Cf> cases;
  for (int k = 0; k < 400; ++k) {
    Cf c = this->random_config();
    const Vec2 e = unit(c.pi.theta);
    c.pj.set_theta(c.pi.theta + 0.5 * pi + this->uniform(-1e-3, 1e-3) * (k % 2));
    const double along = this->uniform(-0.45, 0.45) * (c.sj.length() - c.sj.width());
    const double s = this->uniform(-0.1 * c.wmin(), 0.5);
    c.pj.centre =
        c.pi.centre + (0.5 * (c.si.length() + c.sj.width()) + s) * e + along * unit(c.pj.theta);
    cases.push_back(c);
  }
  this->check_cases(cases, "tip to flank");
}

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleOnNearParallelFlanks) {
  using Cf = typename TestFixture::C;
  std::vector<Cf> cases;
  const double tilts[] = {0.0, 1e-12, -1e-9, 1e-6, -1e-4, 1e-3};
  for (int k = 0; k < 600; ++k) {
    Cf c = this->random_config();
    const Vec2 e = unit(c.pi.theta);
    c.pj.set_theta(c.pi.theta + tilts[k % 6] + (k % 12 < 6 ? 0.0 : pi));
    const double along = this->uniform(-0.5, 0.5) * std::min(c.si.length(), c.sj.length());
    const double s = this->uniform(-0.1 * c.wmin(), 0.5);
    c.pj.centre = c.pi.centre + (0.5 * (c.si.width() + c.sj.width()) + s) * perp(e) + along * e;
    cases.push_back(c);
  }
  this->check_cases(cases, "near-parallel flanks");
}

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleWhenCrossed) {
  using Cf = typename TestFixture::C;
  std::vector<Cf> cases;
  for (int k = 0; k < 400; ++k) {
    Cf c = this->random_config();
    c.pj.set_theta(c.pi.theta + 0.5 * pi + this->uniform(-0.3, 0.3));
    c.pj.centre = c.pi.centre + this->uniform(0.0, 0.3) * c.wmin() * unit(this->uniform(-pi, pi));
    cases.push_back(c);
  }
  this->check_cases(cases, "crossed");
}

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleForSizeRatioOneToThree) {
  using Cf = typename TestFixture::C;
  using TI = typename TestFixture::SI;
  using TJ = typename TestFixture::SJ;
  std::vector<Cf> cases;
  for (int k = 0; k < 400; ++k) {
    const double a = this->uniform(0.5, 1.5);
    Cf c{make_shape<TI>(a, this->uniform(1.0, 5.0)), Pose{Vec2{0.3, -0.2}, this->uniform(-pi, pi)},
         make_shape<TJ>(3.0 * a, this->uniform(1.0, 5.0)), Pose{}};
    const double d = this->uniform(0.45, 0.5 * (c.si.length() + c.sj.length()) + 0.5);
    c.pj = Pose{c.pi.centre + d * unit(this->uniform(-pi, pi)), this->uniform(-pi, pi)};
    if (k % 2) std::swap(c.pi, c.pj);
    cases.push_back(c);
  }
  this->check_cases(cases, "size ratio 1:3");
}

TYPED_TEST(ContactGeometryOracle, AgreesWithTheOracleAtAlphaOneAndJustAbove) {
  using Cf = typename TestFixture::C;
  using TI = typename TestFixture::SI;
  using TJ = typename TestFixture::SJ;
  std::vector<Cf> cases;
  for (int k = 0; k < 400; ++k) {
    const double alpha = k % 2 ? 1.0 : 1.0 + 1e-9;
    Cf c{make_shape<TI>(this->uniform(0.5, 1.5), alpha), Pose{{0.0, 0.0}, this->uniform(-pi, pi)},
         make_shape<TJ>(this->uniform(0.5, 1.5), alpha), Pose{}};
    const double d = this->uniform(0.45 * (c.si.width() + c.sj.width()),
                                   0.5 * (c.si.length() + c.sj.length()) + 0.5);
    c.pj = Pose{d * unit(this->uniform(-pi, pi)), this->uniform(-pi, pi)};
    cases.push_back(c);
  }
  this->check_cases(cases, "alpha = 1");
}

TYPED_TEST(ContactGeometryOracle, ConcentricBodiesGiveAFiniteAnswer) {
  using Cf = typename TestFixture::C;
  for (int k = 0; k < 50; ++k) {
    Cf c = this->random_config();
    c.pj.centre = c.pi.centre;
    const ContactGeometry g = this->solve(c);
    const OracleResult o = oracle_contact(c.si, c.pi, c.sj, c.pj, 4096);
    EXPECT_TRUE(std::isfinite(g.signed_distance) && std::isfinite(g.contact_point.x()) &&
                std::isfinite(g.normal.x()) && std::isfinite(g.normal.y()));
    EXPECT_TRUE(this->agrees(c, g, o, "concentric"));
  }
}

// ---- symmetry and invariances ------------------------------------------------------------------

TYPED_TEST(ContactGeometryOracle, SwappingParticlesFlipsTheNormal) {
  for (int k = 0; k < 5000; ++k) {
    const auto c = this->random_config();
    const ContactGeometry g = contact(c.si, c.pi, c.sj, c.pj);
    const ContactGeometry h = contact(c.sj, c.pj, c.si, c.pi);
    ASSERT_NEAR(g.signed_distance, h.signed_distance, 1e-12 * c.lmax());
    ASSERT_LT(angle_diff(angle_of(g), angle_of(h) + pi), 1e-9);
    ASSERT_LT((g.contact_point - h.contact_point).norm(), 1e-9 * c.lmax());
    ASSERT_LT((g.point_i - h.point_j).norm(), 1e-9 * c.lmax());
    ASSERT_TRUE(g.radius_i == h.radius_j ||
                std::abs(g.radius_i - h.radius_j) <= 1e-9 * std::max(g.radius_i, h.radius_j))
        << g.radius_i << " vs " << h.radius_j;
    ASSERT_TRUE(g.radius_j == h.radius_i ||
                std::abs(g.radius_j - h.radius_i) <= 1e-9 * std::max(g.radius_j, h.radius_i))
        << g.radius_j << " vs " << h.radius_i;
  }
}

TYPED_TEST(ContactGeometryOracle, InvariantUnderGlobalRotationTranslationAndPeriodicShift) {
  using Cf = typename TestFixture::C;
  for (int k = 0; k < 5000; ++k) {
    const Cf c = this->random_config();
    const ContactGeometry g = this->solve(c);
    const double beta = this->uniform(-pi, pi);
    const Vec2 shift{this->uniform(-5.0, 5.0), this->uniform(-5.0, 5.0)};
    Eigen::Matrix2d rot;
    rot << std::cos(beta), -std::sin(beta), std::sin(beta), std::cos(beta);
    struct Move {
      Eigen::Matrix2d R;
      Vec2 t;
      double dtheta;
    };
    const Move moves[] = {{rot, Vec2::Zero(), beta},
                          {Eigen::Matrix2d::Identity(), shift, 0.0},
                          {Eigen::Matrix2d::Identity(), Vec2{37.3, 0.0}, 0.0}};
    for (const Move& m : moves) {
      Cf d = c;
      d.pi = Pose{m.R * c.pi.centre + m.t, c.pi.theta + m.dtheta};
      d.pj = Pose{m.R * c.pj.centre + m.t, c.pj.theta + m.dtheta};
      const ContactGeometry h = this->solve(d);
      ASSERT_NEAR(h.signed_distance, g.signed_distance, 1e-12 * c.lmax() * (1.0 + m.t.norm()));
      ASSERT_LT(angle_diff(angle_of(h), angle_of(g) + m.dtheta), 1e-9);
      ASSERT_LT((h.contact_point - (m.R * g.contact_point + m.t)).norm(), 1e-9 * c.lmax());
    }
  }
}

TYPED_TEST(ContactGeometryOracle, InvariantUnderThetaPlusPi) {
  using Cf = typename TestFixture::C;
  for (int k = 0; k < 5000; ++k) {
    const Cf c = this->random_config();
    const ContactGeometry g = this->solve(c);
    for (int which = 1; which <= 3; ++which) {
      Cf d = c;
      if (which & 1) d.pi.set_theta(c.pi.theta + pi);
      if (which & 2) d.pj.set_theta(c.pj.theta - pi);
      const ContactGeometry h = this->solve(d);
      ASSERT_NEAR(h.signed_distance, g.signed_distance, 1e-12 * c.lmax());
      ASSERT_LT(angle_diff(angle_of(h), angle_of(g)), 1e-9);
      ASSERT_LT((h.contact_point - g.contact_point).norm(), 1e-9 * c.lmax());
    }
  }
}

// ---- forces and torques ------------------------------------------------------------------------

/// |n . e| for the spherocylinders of the pair (a flank normal gives 0); +inf when there are none.
template <class TI, class TJ>
double distance_from_flank_normal(const Config<TI, TJ>& c, const Vec2& n) {
  double d = infinity;
  if constexpr (std::is_same_v<TI, Spherocylinder>)
    d = std::min(d, std::abs(n.dot(unit(c.pi.theta))));
  if constexpr (std::is_same_v<TJ, Spherocylinder>)
    d = std::min(d, std::abs(n.dot(unit(c.pj.theta))));
  return d;
}

TYPED_TEST(ContactGeometryOracle, ForcesAndTorquesAreMinusTheEnergyGradient) {
  using Cf = typename TestFixture::C;
  using TI = typename TestFixture::SI;
  using TJ = typename TestFixture::SJ;
  constexpr double k_n = 1.0, eps = 1e-7;
  auto energy = [&](const Cf& c) {
    const double delta = contact(c.si, c.pi, c.sj, c.pj).overlap();
    return 0.5 * k_n * delta * delta;
  };
  int tested = 0;
  for (int it = 0; it < 2000 && tested < 500; ++it) {
    const auto [c, o] = this->random_in_range(256, -0.1, 0.0);
    const ContactGeometry g = this->solve(c);
    const double delta = g.overlap();
    if (delta < 0.01 * c.wmin()) continue;
    if constexpr (!TI::has_smooth_support || !TJ::has_smooth_support) {
      // not on (or next to) a flank kink, and away from the parallel-flank blend of sc-sc
      if (distance_from_flank_normal(c, g.normal) < 2e-2) continue;
    }
    ++tested;
    const Vec2 Fj = k_n * delta * g.normal, Fi = -Fj;
    const double Ti = cross(g.contact_point - c.pi.centre, Fi);
    const double Tj = cross(g.contact_point - c.pj.centre, Fj);
    const double L = c.lmax();
    const double analytic[6] = {Fi.x(), Fi.y(), Ti / L, Fj.x(), Fj.y(), Tj / L};
    double numeric[6];
    for (int q = 0; q < 6; ++q) {
      Cf p = c, m = c;
      Pose& pp = q < 3 ? p.pi : p.pj;
      Pose& mm = q < 3 ? m.pi : m.pj;
      const int axis = q % 3;
      if (axis == 2) {
        pp.set_theta(pp.theta + eps);
        mm.set_theta(mm.theta - eps);
      } else {
        pp.centre[axis] += eps;
        mm.centre[axis] -= eps;
      }
      numeric[q] = -(energy(p) - energy(m)) / (2.0 * eps) / (axis == 2 ? L : 1.0);
    }
    double scale = 0.0;
    for (double x : analytic) scale = std::max(scale, std::abs(x));
    for (int q = 0; q < 6; ++q)
      ASSERT_NEAR(numeric[q], analytic[q], 1e-6 * scale)
          << "component " << q << ", overlap " << delta << ", normal " << angle_of(g) << ", "
          << TI::name << " (" << c.si.length() << "," << c.si.width() << ") at "
          << c.pi.centre.transpose() << " " << c.pi.theta << " / " << TJ::name << " ("
          << c.sj.length() << "," << c.sj.width() << ") at " << c.pj.centre.transpose() << " "
          << c.pj.theta;
  }
  EXPECT_GE(tested, 250);
}

// ---- the overlap-only entry point of the hosts -------------------------------------------------

/// Same bits: a pair call that the hosts make instead of contact() must not change a result.
bool same_contact(const ContactGeometry& a, const ContactGeometry& b) {
  const double x[] = {a.signed_distance,   a.normal.x(),  a.normal.y(),  a.contact_point.x(),
                      a.contact_point.y(), a.point_i.x(), a.point_i.y(), a.point_j.x(),
                      a.point_j.y(),       a.radius_i,    a.radius_j};
  const double y[] = {b.signed_distance,   b.normal.x(),  b.normal.y(),  b.contact_point.x(),
                      b.contact_point.y(), b.point_i.x(), b.point_i.y(), b.point_j.x(),
                      b.point_j.y(),       b.radius_i,    b.radius_j};
  return std::memcmp(x, y, sizeof x) == 0;
}
bool same_warm(const WarmStart& a, const WarmStart& b) {
  return a.valid == b.valid && std::memcmp(&a.nx, &b.nx, sizeof a.nx) == 0 &&
         std::memcmp(&a.ny, &b.ny, sizeof a.ny) == 0;
}

TYPED_TEST(ContactGeometryOracle, OverlapOnlyCallsGiveTheFullContactAndWarmStartBitForBit) {
  // contact_if_overlapping (what the force hosts call) against contact(), both argument orders,
  // cold and along warm-started trajectories that go in and out of contact.
  using Cf = typename TestFixture::C;
  int overlapping = 0, apart = 0;
  for (int traj = 0; traj < 400; ++traj) {
    const Cf c0 = this->random_config();
    const Vec2 amp{this->uniform(-0.2, 0.2), this->uniform(-0.2, 0.2)};
    WarmStart full_ij, fast_ij, full_ji, fast_ji;
    for (int step = 0; step < 40; ++step) {
      Cf c = c0;
      c.pj.centre += amp * std::sin(0.1 * step);
      c.pj.set_theta(c0.pj.theta + 0.3 * std::sin(0.07 * step));
      const bool cold = step == 0;
      const ContactGeometry g = contact(c.si, c.pi, c.sj, c.pj, cold ? nullptr : &full_ij);
      ContactGeometry h;
      const bool touching =
          contact_if_overlapping(c.si, c.pi, c.sj, c.pj, cold ? nullptr : &fast_ij, h);
      ASSERT_EQ(touching, g.signed_distance < 0.0) << "trajectory " << traj << " step " << step;
      if (touching) {
        ASSERT_TRUE(same_contact(g, h)) << "trajectory " << traj << " step " << step;
        ++overlapping;
      } else {
        ++apart;
      }
      ASSERT_TRUE(same_warm(full_ij, fast_ij)) << "trajectory " << traj << " step " << step;
      const ContactGeometry gr = contact(c.sj, c.pj, c.si, c.pi, cold ? nullptr : &full_ji);
      ContactGeometry hr;
      const bool touching_r =
          contact_if_overlapping(c.sj, c.pj, c.si, c.pi, cold ? nullptr : &fast_ji, hr);
      ASSERT_EQ(touching_r, gr.signed_distance < 0.0);
      if (touching_r) {
        ASSERT_TRUE(same_contact(gr, hr)) << "reversed, trajectory " << traj;
      }
      ASSERT_TRUE(same_warm(full_ji, fast_ji)) << "reversed, trajectory " << traj;
    }
  }
  EXPECT_GT(overlapping, 1000);
  EXPECT_GT(apart, 1000);
}

// ---- warm starts -------------------------------------------------------------------------------

TEST(WarmStartStore, StoreUnitMakesANearlyUnitNormalUnitTo1e15) {
  // One Newton step on |n|^2 = 1 leaves 3/4 e^2 of an error e in |n|^2, plus round-off: normals
  // off unit by up to 1e-8 (as far as the warm paths renormalise) come back within 1e-15.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 100000; ++k) {
    const double e = (2.0 * U(rng) - 1.0) * std::pow(10.0, -8.0 - 8.0 * U(rng));
    const Vec2 n = std::sqrt(1.0 + e) * unit(2.0 * pi * U(rng));
    WarmStart w;
    w.store_unit(n);
    ASSERT_TRUE(w.valid);
    ASSERT_LE(std::abs(w.normal().squaredNorm() - 1.0), 1e-15) << "e " << e;
    ASSERT_LE((w.normal() - n).norm(), 1e-8) << "e " << e;  // n only rescaled
  }
}

TYPED_TEST(ContactGeometryOracle, WarmStartedCallsMatchColdCallsAlongSlowTrajectories) {
  using Cf = typename TestFixture::C;
  for (int traj = 0; traj < 100; ++traj) {
    const Cf c0 = this->random_in_range(256).first;
    const Vec2 amp{this->uniform(-0.05, 0.05), this->uniform(-0.05, 0.05)};
    const double th_amp = this->uniform(-0.5, 0.5), w1 = this->uniform(0.5, 2.0);
    WarmStart warm;
    for (int step = 0; step < 300; ++step) {
      const double t = 0.01 * step;
      Cf c = c0;
      c.pj.centre += amp * std::sin(w1 * t);
      c.pj.set_theta(c0.pj.theta + th_amp * std::sin(1.3 * t));
      c.pi.set_theta(c0.pi.theta - 0.5 * th_amp * std::sin(0.7 * t));
      const ContactGeometry gw = this->solve(c, &warm);
      const ContactGeometry gc = this->solve(c);
      ASSERT_TRUE(warm.valid);
      // the warm start holds the returned normal or (the common-normal pairs) that normal made
      // unit again by WarmStart::store_unit; either way unit to 1e-15, so that the next call's
      // fast path takes it as it is
      WarmStart unit;
      unit.store_unit(gw.normal);
      ASSERT_TRUE(warm.normal() == gw.normal || warm.normal() == unit.normal());
      ASSERT_LE(std::abs(warm.normal().squaredNorm() - 1.0), 1e-15)
          << "trajectory " << traj << " step " << step;
      ASSERT_NEAR(gw.signed_distance, gc.signed_distance, 1e-12 * c.lmax());
      ASSERT_LT(angle_diff(angle_of(gw), angle_of(gc)), 1e-9)
          << "trajectory " << traj << " step " << step;
      ASSERT_LT((gw.contact_point - gc.contact_point).norm(), 1e-9 * c.lmax());
    }
  }
}

TYPED_TEST(ContactGeometryOracle, WarmStartsAtControlledDistancesFromTheOptimumMeetTheAccuracy) {
  // The warm normal is the oracle's normal turned by 1e-6 ... 1e-2 rad (either way): the range
  // where a single step is accepted without a second evaluation (CommonNormal::accept) and where
  // it is not. Every answer must meet the oracle's tolerances and equal the cold call.
  const double offsets[] = {1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 1e-2};
  int failures = 0;
  for (int k = 0; k < 2000 && failures <= 10; ++k) {
    const auto [c, o] = this->random_in_range(256);
    if (!o.unique) continue;
    const ContactGeometry gc = this->solve(c);
    for (double offset : offsets) {
      for (double sign : {1.0, -1.0}) {
        WarmStart warm;
        warm.store(unit(o.normal_angle + sign * offset));
        const ContactGeometry gw = this->solve(c, &warm);
        const bool same = std::abs(gw.signed_distance - gc.signed_distance) <= 1e-12 * c.lmax() &&
                          angle_diff(angle_of(gw), angle_of(gc)) <= 1e-9 &&
                          (gw.contact_point - gc.contact_point).norm() <= 1e-9 * c.lmax();
        if (!same) {
          std::printf("warm offset %g: warm s=%.17g angle=%.17g, cold s=%.17g angle=%.17g\n",
                      sign * offset, gw.signed_distance, angle_of(gw), gc.signed_distance,
                      angle_of(gc));
        }
        if (!(this->agrees(c, gw, o, "controlled warm start") && same)) ++failures;
      }
    }
  }
  EXPECT_EQ(failures, 0);
}

TYPED_TEST(ContactGeometryOracle, WarmStartFromABadAngleStillGivesTheRightAnswer) {
  int failures = 0;
  for (int k = 0; k < 3000; ++k) {
    const auto [c, o] = this->random_in_range(256);
    WarmStart warm;
    // the worst (k % 3 == 0): exactly backwards
    warm.store(unit(k % 3 == 0 ? o.normal_angle + pi : this->uniform(-pi, pi)));
    if (!this->agrees(c, this->solve(c, &warm), o, "bad warm start") && ++failures > 10) break;
  }
  EXPECT_EQ(failures, 0);
}

/// White box, for pairs with a common-normal solver: over random pairs with a unique normal, how
/// many warm starts `offset` rad off the oracle's normal the fast path
/// (detail::CommonNormal::try_warm) takes, and how many of its answers miss the oracle.
struct FastPathCount {
  int tried = 0, taken = 0, failures = 0;
};
template <class Fixture>
FastPathCount fast_path_count(Fixture& fx, std::initializer_list<double> offsets,
                              const char* what) {
  using TI = typename Fixture::SI;
  using TJ = typename Fixture::SJ;
  using MI = typename detail::ModelOf<TI>::type;
  using MJ = typename detail::ModelOf<TJ>::type;
  FastPathCount n;
  for (int k = 0; k < 2000 && n.failures <= 10; ++k) {
    const auto [c, o] = fx.random_in_range(256);
    if (!o.unique) continue;
    const detail::CommonNormal<MI, MJ> solver(MI(c.si, c.pi), MJ(c.sj, c.pj),
                                              c.pj.centre - c.pi.centre);
    for (double offset : offsets) {
      WarmStart warm;
      warm.store(unit(o.normal_angle + offset));
      typename detail::CommonNormal<MI, MJ>::Eval e;
      ++n.tried;
      if (!solver.try_warm(&warm, e)) continue;
      ++n.taken;
      if (!fx.agrees(c, solver.finish(e, c.pi, c.pj), o, what)) ++n.failures;
    }
  }
  std::printf("%s taken in %d of %d warm starts\n", what, n.taken, n.tried);
  return n;
}

TYPED_TEST(ContactGeometryOracle, SmallWarmOffsetsTakeTheOneEvaluationPathAndMeetTheAccuracy) {
  // The pairs solved by the common-normal solver accept one step from a warm normal within 1e-6
  // and 1e-5 rad of the optimum (the drift of an explicit dynamics step) without a second
  // evaluation, and that answer itself meets the oracle's tolerances. Spherocylinder flank
  // contacts (the optimum on a kink) are left to the general path.
  using TI = typename TestFixture::SI;
  using TJ = typename TestFixture::SJ;
  if constexpr (!std::is_same_v<TI, Ellipse> && !std::is_same_v<TJ, Ellipse>) {
    GTEST_SKIP() << "closed form, no common-normal solver";
  } else {
    const FastPathCount n = fast_path_count(*this, {1e-6, -1e-5}, "one-evaluation path");
    EXPECT_EQ(n.failures, 0);
    EXPECT_GT(n.taken, (std::is_same_v<TJ, Spherocylinder> ? 5 : 9) * n.tried / 10);
  }
}

TYPED_TEST(ContactGeometryOracle, WarmOffsetsUpTo1e3TakeTheTwoEvaluationPathAndMeetTheAccuracy) {
  // From a warm normal 1e-4 or 1e-3 rad off the first step is too long for accept() to prove,
  // but it is third order (series reversion), so the second evaluation is within ~1e-9 rad or
  // less and its step is proven (try_warm's second stage): nearly every pair off a kink takes
  // it, and its answer meets the oracle's tolerances. From 3e-2 rad the first step is above
  // 1e-2 and the call must go to the general path.
  using TI = typename TestFixture::SI;
  using TJ = typename TestFixture::SJ;
  if constexpr (!std::is_same_v<TI, Ellipse> && !std::is_same_v<TJ, Ellipse>) {
    GTEST_SKIP() << "closed form, no common-normal solver";
  } else {
    const FastPathCount n = fast_path_count(*this, {1e-4, -1e-3}, "two-evaluation path");
    EXPECT_EQ(n.failures, 0);
    EXPECT_GT(n.taken, (std::is_same_v<TJ, Spherocylinder> ? 5 : 9) * n.tried / 10);
    EXPECT_EQ(fast_path_count(*this, {3e-2}, "fast path from 3e-2 rad").taken, 0);
  }
}

}  // namespace
}  // namespace shearjam
