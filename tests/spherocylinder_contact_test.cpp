// labels: unit geometry
// Disc-spherocylinder and spherocylinder-spherocylinder contact: analytic cases, symmetry,
// continuity of the contact point through parallel flanks, force/torque = -grad U, and an
// independent brute-force maximisation of the support-function definition.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <shearjam/geometry/disc_disc.hpp>
#include <shearjam/geometry/spherocylinder_pairs.hpp>
#include <vector>

#if __has_include("support/contact_oracle.hpp")
#include "support/contact_oracle.hpp"
#define SHEARJAM_HAVE_SHARED_ORACLE 1
#endif
#if __has_include(<shearjam/geometry/ellipse_pairs.hpp>)
#include <shearjam/geometry/contact.hpp>
#define SHEARJAM_HAVE_CONTACT_UMBRELLA 1
#endif

namespace shearjam {
namespace {

using SC = Spherocylinder;

Pose pose(double x, double y, double theta) { return Pose{Vec2{x, y}, theta}; }

/// a in [0.5, 1.5], aspect ratio alpha = a / b in [alpha_min, 5].
SC random_sc(std::mt19937_64& rng, double alpha_min = 1.0) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double a = 0.5 + U(rng);
  return SC(a, a / (alpha_min + (5.0 - alpha_min) * U(rng)));
}

/// The angle of the contact normal, in (-pi, pi].
double angle_of(const ContactGeometry& g) { return std::atan2(g.normal.y(), g.normal.x()); }

double angle_between(const Vec2& u, const Vec2& v) {
  return std::abs(std::atan2(cross(u, v), u.dot(v)));
}

/// The invariants every result must satisfy, whatever the configuration.
void expect_consistent(const ContactGeometry& g, double tol = 1e-12) {
  EXPECT_NEAR(g.normal.norm(), 1.0, 1e-14);
  EXPECT_LT((g.point_j - g.point_i - g.signed_distance * g.normal).norm(), tol);
  EXPECT_LT((g.contact_point - 0.5 * (g.point_i + g.point_j)).norm(), tol);
}

// ---- independent brute force: maximise f(phi) = n.r - h_i(n) - h_j(n) over the normal angle ----

struct OracleBody {
  long double L, r, ex, ey, cx, cy;
};
OracleBody oracle_body(const SC& s, const Pose& p) {
  const long double th = p.theta;
  return {0.5L * ((long double)s.a - (long double)s.b),
          0.5L * (long double)s.b,
          std::cos(th),
          std::sin(th),
          (long double)p.centre.x(),
          (long double)p.centre.y()};
}

struct OracleResult {
  long double signed_distance;
  long double normal_angle;
  bool unique;
};

/// Samples phi on a fixed grid (in double), then refines every sampled local maximum that could
/// hold the global one by golden section in long double. f is concave where it is positive (a
/// minimum of sinusoids), so every bracket holds one maximum there; crossed cases have their maxima
/// at the kinks n = +-perp(e_k), far apart for the angles used below.
OracleResult oracle(const SC& si, const Pose& qi, const SC& sj, const Pose& qj) {
  constexpr int N = 1024;
  static const std::vector<std::array<double, 2>> table = [] {
    std::vector<std::array<double, 2>> t(N);
    for (int k = 0; k < N; ++k) {
      const long double phi = 2.0L * 3.14159265358979323846264338327950288L * k / N;
      t[k] = {(double)std::cos(phi), (double)std::sin(phi)};
    }
    return t;
  }();
  const OracleBody A = oracle_body(si, qi), B = oracle_body(sj, qj);
  const long double rx = B.cx - A.cx, ry = B.cy - A.cy;
  auto f = [&](long double phi) {
    const long double nx = std::cos(phi), ny = std::sin(phi);
    return nx * rx + ny * ry - A.L * std::abs(nx * A.ex + ny * A.ey) - A.r -
           B.L * std::abs(nx * B.ex + ny * B.ey) - B.r;
  };
  const double drx = (double)rx, dry = (double)ry, Li = (double)A.L, Lj = (double)B.L;
  const double eix = (double)A.ex, eiy = (double)A.ey, ejx = (double)B.ex, ejy = (double)B.ey;
  std::array<double, N> fs;
  double best_sample = -infinity;
  for (int k = 0; k < N; ++k) {
    const double nx = table[k][0], ny = table[k][1];
    fs[k] = nx * drx + ny * dry - Li * std::abs(nx * eix + ny * eiy) -
            Lj * std::abs(nx * ejx + ny * ejy);
    best_sample = std::max(best_sample, fs[k]);
  }
  const double lipschitz = std::hypot(drx, dry) + Li + Lj;
  const long double dphi = 2.0L * 3.14159265358979323846264338327950288L / N;
  std::vector<std::pair<long double, long double>> found;  // (value, angle)
  for (int k = 0; k < N; ++k) {
    const double fl = fs[(k + N - 1) % N], fr = fs[(k + 1) % N];
    if (!(fs[k] >= fl && fs[k] >= fr)) continue;
    if (fs[k] < best_sample - 2.0 * lipschitz * (double)dphi) continue;
    long double lo = (k - 1) * dphi, hi = (k + 1) * dphi;
    const long double g = 0.61803398874989484820458683436563811L;
    long double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    long double f1 = f(x1), f2 = f(x2);
    for (int it = 0; it < 90; ++it) {
      if (f1 < f2) {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + g * (hi - lo);
        f2 = f(x2);
      } else {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - g * (hi - lo);
        f1 = f(x1);
      }
    }
    const long double x = 0.5L * (lo + hi);
    found.push_back({f(x), x});
  }
  OracleResult res{-std::numeric_limits<long double>::infinity(), 0.0L, true};
  for (const auto& [v, x] : found)
    if (v > res.signed_distance) res = {v, x, true};
  const long double scale = std::min(si.b, sj.b);
  for (const auto& [v, x] : found) {
    const long double d = std::abs(std::remainder(x - res.normal_angle, 2.0L * (long double)pi));
    if (d > 1e-6L && v > res.signed_distance - 1e-9L * scale) res.unique = false;
  }
  res.normal_angle = std::remainder(res.normal_angle, 2.0L * (long double)pi);
  return res;
}

// Places j along direction psi from i so that the signed distance is `target` (s is convex in the
// offset and minimal at zero offset, so it grows monotonically along a ray).
template <class SI, class SJ>
Pose place(const SI& si, const Pose& qi, const SJ& sj, double theta_j, double psi, double target) {
  const Vec2 d = unit(psi);
  double lo = 0.0, hi = si.length() + sj.length() + std::abs(target) + 1.0;
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    const Pose p{qi.centre + mid * d, theta_j};
    (contact(si, qi, sj, p).signed_distance < target ? lo : hi) = mid;
  }
  return Pose{qi.centre + 0.5 * (lo + hi) * d, theta_j};
}

// ---- analytic cases ---------------------------------------------------------------------------

TEST(SpherocylinderContact, TipToTipAlongTheAxisIsCentreDistanceMinusHalfLengths) {
  const SC s(1.0, 0.2);
  for (double x : {1.05, 0.98}) {
    for (double theta_j : {0.0, pi}) {
      const ContactGeometry g = contact(s, pose(0, 0, 0), s, pose(x, 0, theta_j));
      EXPECT_NEAR(g.signed_distance, x - 1.0, 1e-15);
      EXPECT_NEAR(angle_between(g.normal, Vec2{1, 0}), 0.0, 1e-15);
      EXPECT_NEAR((g.point_i - Vec2{0.5, 0}).norm(), 0.0, 1e-15);
      EXPECT_NEAR((g.point_j - Vec2{x - 0.5, 0}).norm(), 0.0, 1e-15);
      EXPECT_EQ(g.radius_i, 0.1);
      EXPECT_EQ(g.radius_j, 0.1);
      expect_consistent(g);
    }
  }
}

// Regression: ContactGeometryOracle/3.AgreesWithTheOracleTipToTip. theta_j = theta_i + pi leaves
// sin g = e_i x e_j ~ 1e-16, which made the parallelogram (crossed-segment) test pass on round-off:
// the bodies came back "crossed" with s = -(r_i + r_j) = -0.3028 and a normal across the axis.
TEST(SpherocylinderContact, CollinearOppositeTipsOverlapAlongTheAxisNotAcrossIt) {
  const SC si(0.64079936263821069, 0.39456302459126374);
  const SC sj(1.0210096382348384, 0.21100214062028241);
  const Pose pi_ = pose(-1.7247360596528043, -0.8734414053294397, 0.57634848124959959);
  const Pose pj = pose(-1.0285586323633087, -0.42095255743231885, 3.7179411348393927);
  // Exact aligned-tip answer: centre distance minus the two half lengths.
  const double expected = (pj.centre - pi_.centre).norm() - 0.5 * (si.a + sj.a);
  ASSERT_NEAR(expected, -5.98e-4, 1e-6);
  for (bool swap : {false, true}) {
    const ContactGeometry g = swap ? contact(sj, pj, si, pi_) : contact(si, pi_, sj, pj);
    EXPECT_NEAR(g.signed_distance, expected, 1e-14) << swap;
    EXPECT_LT(angle_between(swap ? Vec2(-g.normal) : g.normal, pi_.axis), 1e-7) << swap;
    EXPECT_EQ(g.radius_i, swap ? sj.cap_radius() : si.cap_radius());
    expect_consistent(g);
  }
  // The same along the other axis directions and with small tilts: tips meet end to end.
  for (double tilt : {0.0, 1e-15, -1e-12, 1e-9}) {
    for (double th : {0.0, 0.3, 1.0, 2.0, -2.5}) {
      for (double flip : {pi, -pi, 3.0 * pi}) {
        const Pose a = pose(0.7, -0.2, th);
        const Pose b{a.centre + (0.5 * (si.a + sj.a) - 1e-3) * a.axis, th + flip + tilt};
        const ContactGeometry g = contact(si, a, sj, b);
        EXPECT_NEAR(g.signed_distance, -1e-3, 1e-9) << th << " " << flip << " " << tilt;
        EXPECT_LT(angle_between(g.normal, a.axis), 1e-6) << th << " " << flip << " " << tilt;
      }
    }
  }
}

TEST(SpherocylinderContact, FlankRadiusOfCurvatureAgreesWithTheShapeUnderOneTolerance) {
  // Antiparallel flanks built from theta + pi: n.e_j is a few eps, not 0. The pair routine and
  // Spherocylinder::radius_of_curvature must both call it a flank (one shared tolerance).
  const SC si(1.0, 0.2), sj(1.4, 0.3);
  int flank_hits = 0;
  for (int k = 0; k < 200; ++k) {
    const double theta = -3.0 + 0.03 * k;
    const Pose pi_ = pose(0.0, 0.0, theta);
    // j shifted along the axis both ways, so either body can carry the flank normal
    const double along = k % 2 ? 0.1 : -0.5;
    const Pose pj{along * pi_.axis + 0.24 * perp(pi_.axis), theta + pi};
    const ContactGeometry g = contact(si, pi_, sj, pj);
    EXPECT_EQ(g.radius_i, si.radius_of_curvature(g.normal, pi_.theta)) << theta;
    EXPECT_EQ(g.radius_j, sj.radius_of_curvature(-g.normal, pj.theta)) << theta;
    EXPECT_EQ(g.radius_i, infinity) << theta;
    EXPECT_EQ(g.radius_j, infinity) << theta;
    flank_hits += g.normal.dot(pj.axis) != 0.0 || g.normal.dot(pi_.axis) != 0.0;
  }
  EXPECT_GT(flank_hits, 0);  // at least one case really has n.e_j != 0
  EXPECT_EQ(SC(1.0, 1.0).radius_of_curvature(Vec2{0.0, 1.0}, 0.0), 0.5);  // a = b: no flank
}

TEST(Pose, CachesTheUnitAxisOfItsAngle) {
  const Pose origin{};
  EXPECT_EQ(origin.centre, Vec2(0.0, 0.0));
  EXPECT_EQ(origin.theta, 0.0);
  EXPECT_EQ(origin.axis, Vec2(1.0, 0.0));
  for (double th : {0.0, 0.4, -2.0, pi, 7.5}) {
    Pose p{Vec2{1.0, 2.0}, th};
    EXPECT_EQ(p.axis, unit(th));
    p.set_theta(th + 1.0);
    EXPECT_EQ(p.theta, th + 1.0);
    EXPECT_EQ(p.axis, unit(th + 1.0));
    const Pose q = {{3.0, 4.0}, th};  // copy-list-initialisation, as hosts return poses
    EXPECT_EQ(q.axis, unit(th));
  }
}

TEST(SpherocylinderContact, ParallelFlanksGapIsAxisDistanceMinusHalfWidths) {
  const SC si(1.0, 0.2), sj(1.4, 0.3);
  const double theta = 0.3;
  const Vec2 e = unit(theta), u = perp(e);
  for (double dist : {0.3, 0.25, 0.22}) {
    for (double theta_j : {theta, theta + pi}) {
      // j shifted by 0.2 along the axis: projections [-0.4, 0.4] and [-0.35, 0.75].
      const Pose pj{0.2 * e + dist * u, theta_j};
      const ContactGeometry g = contact(si, pose(0, 0, theta), sj, pj);
      EXPECT_NEAR(g.signed_distance, dist - 0.25, 1e-15);
      EXPECT_NEAR(angle_between(g.normal, u), 0.0, 1e-15);
      EXPECT_EQ(g.radius_i, infinity);
      EXPECT_EQ(g.radius_j, infinity);
      // Contact point: middle of the overlap [-0.35, 0.4] of the projections, midway across.
      const Vec2 expected = 0.025 * e + (0.1 + 0.5 * (dist - 0.25)) * u;
      // theta + pi is antiparallel only to ~3e-16 rad; the blend moves cp by ~140 per radian here.
      EXPECT_LT((g.contact_point - expected).norm(), theta_j == theta ? 1e-15 : 1e-13);
      expect_consistent(g);
    }
  }
}

TEST(SpherocylinderContact, TipOnFlankTouchesAlongTheFlankNormal) {
  const SC si(2.0, 0.2), sj(1.0, 0.3);  // j: L = 0.35, r = 0.15, lowest point at y_c - 0.5
  for (double yc : {0.62, 0.58}) {
    const ContactGeometry g = contact(si, pose(0, 0, 0), sj, pose(0.3, yc, pi / 2));
    EXPECT_NEAR(g.signed_distance, yc - 0.6, 1e-15);
    EXPECT_NEAR(angle_between(g.normal, Vec2{0, 1}), 0.0, 1e-15);
    EXPECT_LT((g.point_i - Vec2{0.3, 0.1}).norm(), 1e-15);
    EXPECT_LT((g.point_j - Vec2{0.3, yc - 0.5}).norm(), 1e-15);
    EXPECT_EQ(g.radius_i, infinity);
    EXPECT_EQ(g.radius_j, 0.15);
    expect_consistent(g);
  }
}

TEST(SpherocylinderContact, CrossedSegmentsGiveTheParallelogramDepth) {
  // i: axis x, L = 0.9; j: axis y, L = 0.9, centre (0.1, 0.2). Pushing j up by 0.7 brings its
  // lower end onto the axis of i, pushing i left by 0.8 its right end onto the axis of j: the
  // minimum translation distance is 0.7 + r_i + r_j = 0.9, not 0 + r_i + r_j.
  const SC s(2.0, 0.2);
  const ContactGeometry g = contact(s, pose(0, 0, 0), s, pose(0.1, 0.2, pi / 2));
  EXPECT_NEAR(g.signed_distance, -0.9, 1e-15);
  EXPECT_NEAR(angle_between(g.normal, Vec2{0, 1}), 0.0, 1e-15);
  EXPECT_LT((g.point_i - Vec2{0.1, 0.1}).norm(), 1e-15);
  EXPECT_LT((g.point_j - Vec2{0.1, -0.8}).norm(), 1e-15);
  expect_consistent(g);
  // Moving j right makes pushing i shorter: depth 0.9 - 0.35 = 0.55 along -x... for i, +x for j.
  const ContactGeometry h = contact(s, pose(0, 0, 0), s, pose(0.35, 0.2, pi / 2));
  EXPECT_NEAR(h.signed_distance, -(0.9 - 0.35) - 0.2, 1e-15);
  EXPECT_NEAR(angle_between(h.normal, Vec2{1, 0}), 0.0, 1e-15);
  expect_consistent(h);
}

TEST(SpherocylinderContact, CrossedAtAnAngleMatchesTheParallelogramFormula) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const SC a = random_sc(rng, 1.5), b = random_sc(rng, 1.5);
    const double Li = 0.5 * (a.a - a.b), Lj = 0.5 * (b.a - b.b);
    const double thi = 2 * pi * U(rng);
    const double gam = (U(rng) < 0.5 ? 1 : -1) * (pi / 18 + (pi - pi / 9) * U(rng));
    const Vec2 ei = unit(thi), ej = unit(thi + gam);
    // Crossing at t_i of i and t_j of j.
    const double ti = (2 * U(rng) - 1) * Li, tj = (2 * U(rng) - 1) * Lj;
    const Pose pi_{Vec2{3.0, -2.0}, thi};
    const Pose pj{pi_.centre + ti * ei - tj * ej, thi + gam};
    const ContactGeometry g = contact(a, pi_, b, pj);
    const Vec2 r = pj.centre - pi_.centre;
    const double sg = std::abs(cross(ei, ej));
    const double depth =
        std::min(Lj * sg - std::abs(perp(ei).dot(r)), Li * sg - std::abs(perp(ej).dot(r)));
    ASSERT_GT(depth, 0.0);
    EXPECT_NEAR(g.signed_distance, -depth - 0.5 * (a.b + b.b), 1e-14) << k;
    const OracleResult o = oracle(a, pi_, b, pj);
    EXPECT_NEAR(g.signed_distance, (double)o.signed_distance, 1e-10 * std::min(a.b, b.b)) << k;
    if (o.unique) {
      EXPECT_LT(std::abs(std::remainder(angle_of(g) - (double)o.normal_angle, 2 * pi)), 1e-7) << k;
    }
    expect_consistent(g, 1e-12);
  }
}

TEST(DiscSpherocylinderContact, DiscOnFlankAndOnCap) {
  const Disc d(0.4);
  const SC s(1.2, 0.3);  // L = 0.45, r = 0.15
  {
    const ContactGeometry g = contact(d, pose(0.2, 0.5, 0), s, pose(0, 0, 0));
    EXPECT_NEAR(g.signed_distance, 0.15, 1e-15);
    EXPECT_NEAR(angle_between(g.normal, Vec2{0, -1}), 0.0, 1e-15);
    EXPECT_LT((g.point_i - Vec2{0.2, 0.3}).norm(), 1e-15);
    EXPECT_LT((g.point_j - Vec2{0.2, 0.15}).norm(), 1e-15);
    EXPECT_EQ(g.radius_i, 0.2);
    EXPECT_EQ(g.radius_j, infinity);
    expect_consistent(g);
  }
  {
    const double c = std::cos(0.7), sn = std::sin(0.7);
    const ContactGeometry g = contact(d, pose(0.45 + 0.3 * c, 0.3 * sn, 0), s, pose(0, 0, 0));
    EXPECT_NEAR(g.signed_distance, -0.05, 1e-15);
    EXPECT_NEAR(angle_between(g.normal, Vec2{-c, -sn}), 0.0, 1e-15);
    EXPECT_LT((g.point_j - Vec2{0.45 + 0.15 * c, 0.15 * sn}).norm(), 1e-15);
    EXPECT_EQ(g.radius_j, 0.15);
    expect_consistent(g);
  }
  {
    // Disc centre on the axis: pushed out sideways by r_i + r_j.
    const ContactGeometry g = contact(d, pose(0.1, 0.0, 0), s, pose(0, 0, 0.0));
    EXPECT_NEAR(g.signed_distance, -0.35, 1e-15);
    EXPECT_NEAR(std::abs(g.normal.y()), 1.0, 1e-15);
    expect_consistent(g);
  }
}

TEST(SpherocylinderContact, EqualLengthAndWidthReducesToDiscs) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    const double da = 0.5 + U(rng), db = 0.5 + U(rng);
    const Pose pi_ = pose(4 * U(rng) - 2, 4 * U(rng) - 2, 2 * pi * U(rng));
    const Pose pj =
        pose(pi_.centre.x() + 2 * U(rng) - 1, pi_.centre.y() + 2 * U(rng) - 1, 2 * pi * U(rng));
    const ContactGeometry ref = contact(Disc(da), pi_, Disc(db), pj);
    for (const ContactGeometry& g :
         {contact(SC(da, da), pi_, SC(db, db), pj), contact(Disc(da), pi_, SC(db, db), pj)}) {
      EXPECT_NEAR(g.signed_distance, ref.signed_distance, 1e-14);
      EXPECT_LT((g.normal - ref.normal).norm(), 1e-14);
      EXPECT_LT((g.contact_point - ref.contact_point).norm(), 1e-14);
      EXPECT_LT((g.point_i - ref.point_i).norm(), 1e-14);
      EXPECT_EQ(g.radius_i, ref.radius_i);
      EXPECT_EQ(g.radius_j, ref.radius_j);
    }
  }
}

TEST(SpherocylinderContact, SwappingArgumentsFlipsTheNormal) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int checked = 0;
  for (int k = 0; k < 5000; ++k) {
    const SC a = random_sc(rng), b = random_sc(rng);
    const Pose pi_ = pose(0, 0, 2 * pi * U(rng));
    const Pose pj = place(a, pi_, b, 2 * pi * U(rng), 2 * pi * U(rng), (0.6 * U(rng) - 0.1) * a.a);
    const ContactGeometry g = contact(a, pi_, b, pj), h = contact(b, pj, a, pi_);
    EXPECT_NEAR(g.signed_distance, h.signed_distance, 1e-14);
    EXPECT_LT((g.normal + h.normal).norm(), 1e-14);
    // Contact point: the same except at exact ties (not drawn here).
    EXPECT_LT((g.contact_point - h.contact_point).norm(), 1e-12);
    EXPECT_EQ(g.radius_i, h.radius_j);
    EXPECT_EQ(g.radius_j, h.radius_i);
    ++checked;
  }
  EXPECT_EQ(checked, 5000);
}

#ifdef SHEARJAM_HAVE_CONTACT_UMBRELLA
TEST(DiscSpherocylinderContact, SwappingArgumentsFlipsTheNormal) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const Disc d(0.5 + U(rng));
    const SC s(0.5 + U(rng), 0.3);
    const Pose pd = pose(U(rng), U(rng), 0), ps = pose(U(rng), U(rng), 2 * pi * U(rng));
    const ContactGeometry g = contact(d, pd, s, ps), h = contact(s, ps, d, pd);
    EXPECT_NEAR(g.signed_distance, h.signed_distance, 1e-15);
    EXPECT_LT((g.normal + h.normal).norm(), 1e-15);
    EXPECT_LT((g.contact_point - h.contact_point).norm(), 1e-15);
  }
}
#endif

#ifdef SHEARJAM_HAVE_CONTACT_UMBRELLA
// ---- ellipse on a spherocylinder: continuity along the flank and through cap <-> flank -------

/// Largest |change| per unit of the parameter of the contact point and of the contact torques
/// (k = 1: F_j = delta n) along a one-parameter family of configurations sampled at `n` steps of
/// `step` from `start`.
struct Slopes {
  double point = 0.0, torque = 0.0;
  int flank = 0, cap = 0;  // samples with the contact on the flank / on a cap of j
};
template <class Family>
Slopes max_slopes(const Ellipse& e, const SC& s, Family family, double start, double step, int n) {
  Slopes out;
  auto torques = [&](const Pose& pe, const Pose& ps, const ContactGeometry& g) {
    const Vec2 Fj = g.overlap() * g.normal;
    return std::array<double, 2>{cross(g.contact_point - pe.centre, -Fj),
                                 cross(g.contact_point - ps.centre, Fj)};
  };
  auto [pe0, ps0] = family(start);
  ContactGeometry prev = contact(e, pe0, s, ps0);
  std::array<double, 2> tprev = torques(pe0, ps0, prev);
  for (int k = 1; k <= n; ++k) {
    const auto [pe, ps] = family(start + k * step);
    const ContactGeometry g = contact(e, pe, s, ps);
    const std::array<double, 2> t = torques(pe, ps, g);
    out.point = std::max(out.point, (g.contact_point - prev.contact_point).norm() / step);
    out.torque =
        std::max(out.torque, std::max(std::abs(t[0] - tprev[0]), std::abs(t[1] - tprev[1])) / step);
    (g.radius_j == infinity ? out.flank : out.cap) += g.overlap() > 0.0;
    prev = g;
    tprev = t;
  }
  return out;
}

TEST(EllipseSpherocylinderContact, ContactPointAndTorqueAreContinuousAlongTheFlankAndOntoTheCaps) {
  // j: L = 0.8, r = 0.2, tilted; i: an ellipse at a fixed angle to it, pressed onto the flank with
  // an overlap of 0.01 and slid from beyond one end to beyond the other (the contact goes cap ->
  // flank -> cap). The contact point moves with the ellipse (slope ~1 along the flank, at most
  // ~(rho_i + r_j) / (rho_i + r_j - delta) round a cap) and the torques with it; a rule that
  // jumped at the end of the flank (an end point, or the flank midpoint) changes the contact
  // point by O(0.1) in one step: a slope of 1e3 at the coarse step and 1e8 at the fine one.
  const SC s(2.0, 0.4);
  const Ellipse e(0.8, 0.3);
  const Pose ps = pose(0.3, -0.1, 0.2);
  const Vec2 ej = ps.axis, uj = perp(ej);
  const double rel = 0.5, delta = 0.01;
  const Pose flat{Vec2{0.0, 0.0}, ps.theta + rel};
  const double lift = s.cap_radius() + e.support(uj, flat.theta) - delta;
  auto slide = [&](double t) {
    return std::pair<Pose, Pose>{Pose{ps.centre + t * ej + lift * uj, flat.theta}, ps};
  };
  // The ellipse's lowest point leaves the flank when its projection passes an end (t = +-L - p).
  const double p = e.support_point(-uj, flat.theta).dot(ej);
  const double ends[2] = {0.8 - p, -0.8 - p};
  constexpr double kBound = 5.0;
  {
    const Slopes sl = max_slopes(e, s, slide, -1.3, 2.6 / 20000, 20000);
    EXPECT_LT(sl.point, kBound);
    EXPECT_LT(sl.torque, kBound);
    EXPECT_GT(sl.flank, 1000);  // the sweep really covers the flank and the caps
    EXPECT_GT(sl.cap, 100);
  }
  for (double t0 : ends) {
    for (double step : {1e-8, 1e-12}) {
      const Slopes sl = max_slopes(e, s, slide, t0 - 5000 * step, step, 10000);
      EXPECT_LT(sl.point, kBound) << t0 << " " << step;
      EXPECT_LT(sl.torque, kBound) << t0 << " " << step;
      EXPECT_GT(sl.flank, 0) << t0 << " " << step;
      EXPECT_GT(sl.cap, 0) << t0 << " " << step;
    }
  }
  // Rotating j about its centre with the ellipse held near one end: as the relative angle
  // changes the contact passes from the flank onto the cap and back. Slope bound per radian:
  // the contact point moves at about the distance from c_j (~1) times the same curvature factor.
  const Pose near_end{ps.centre + (ends[0] - 0.01) * ej + lift * uj, flat.theta};
  auto turn = [&](double gamma) {
    return std::pair<Pose, Pose>{near_end, Pose{ps.centre, ps.theta + gamma}};
  };
  const Slopes coarse = max_slopes(e, s, turn, -0.3, 0.6 / 20000, 20000);
  EXPECT_LT(coarse.point, kBound);
  EXPECT_LT(coarse.torque, kBound);
  EXPECT_GT(coarse.flank, 100);
  EXPECT_GT(coarse.cap, 100);
  // Locate the flank -> cap transitions of the turn by bisection, then sweep through each finely.
  double lo = -0.3, hi = 0.3;
  const bool flank_lo = contact(e, turn(lo).first, s, turn(lo).second).radius_j == infinity;
  ASSERT_NE(flank_lo, contact(e, turn(hi).first, s, turn(hi).second).radius_j == infinity);
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    const bool f = contact(e, turn(mid).first, s, turn(mid).second).radius_j == infinity;
    (f == flank_lo ? lo : hi) = mid;
  }
  for (double step : {1e-8, 1e-12}) {
    const Slopes sl = max_slopes(e, s, turn, lo - 5000 * step, step, 10000);
    EXPECT_LT(sl.point, kBound) << step;
    EXPECT_LT(sl.torque, kBound) << step;
    EXPECT_GT(sl.flank, 0) << step;
    EXPECT_GT(sl.cap, 0) << step;
  }
}

#endif

TEST(SpherocylinderContact, InvariantUnderRigidMotionAndHalfTurnOfTheAxis) {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const SC a = random_sc(rng), b = random_sc(rng);
    const Pose pi_ = pose(0, 0, 2 * pi * U(rng));
    const Pose pj = place(a, pi_, b, 2 * pi * U(rng), 2 * pi * U(rng), (0.6 * U(rng) - 0.2) * a.b);
    const ContactGeometry g = contact(a, pi_, b, pj);
    const double beta = 2 * pi * U(rng);
    const Vec2 shift{10 * U(rng) - 5, 10 * U(rng) - 5};
    auto R = [&](const Vec2& v) {
      return Vec2{std::cos(beta) * v.x() - std::sin(beta) * v.y(),
                  std::sin(beta) * v.x() + std::cos(beta) * v.y()};
    };
    const ContactGeometry h = contact(a, Pose{R(pi_.centre) + shift, pi_.theta + beta + pi}, b,
                                      Pose{R(pj.centre) + shift, pj.theta + beta});
    EXPECT_NEAR(g.signed_distance, h.signed_distance, 1e-13);
    EXPECT_LT((R(g.normal) - h.normal).norm(), 1e-12);
    EXPECT_LT((R(g.contact_point) + shift - h.contact_point).norm(), 1e-12);
  }
}

// ---- continuity through parallel flanks -------------------------------------------------------

TEST(SpherocylinderContact, ContactPointIsContinuousWhenRotatedThroughParallel) {
  const SC s(1.0, 0.25);  // L = 0.375; j shifted by 0.3: projections overlap on [-0.075, 0.375]
  const Pose pi_ = pose(0, 0, 0);
  // Bound on |d cp / d gamma| in length units per radian: the blend slides cp by half the
  // overlap (0.225) over |gamma| < kFlankBlend b / overlap = 5.6e-3, a slope of 40; an end-point
  // rule jumps by 0.225 in one step, ratio 1e5 and more.
  // Other axial shifts x0 (overlap 0.75 - x0): slope overlap^2 / (2 kFlankBlend b) <= 113.
  for (double x0 : {0.3, 0.0, 0.6, 0.74, 0.75, 0.76}) {
    const double bound = x0 == 0.3 ? 100.0 : 250.0;
    for (double step : {1e-6, 1e-12}) {
      const int n = 20000;
      const double start = -0.5 * n * step;
      ContactGeometry prev = contact(s, pi_, s, pose(x0, 0.24, start));
      for (int k = 1; k <= n; ++k) {
        const ContactGeometry g = contact(s, pi_, s, pose(x0, 0.24, start + k * step));
        ASSERT_LT((g.contact_point - prev.contact_point).norm(), bound * step + 1e-15)
            << "x0 " << x0 << " step " << step << " k " << k;
        ASSERT_LT(std::abs(g.signed_distance - prev.signed_distance), 1.0 * step + 1e-15) << k;
        ASSERT_LT((g.normal - prev.normal).norm(), 2.0 * step + 1e-15) << k;
        prev = g;
      }
    }
  }
  // Exactly parallel: the contact point is the middle of the overlap, midway between the flanks.
  for (double th : {0.0, pi}) {
    const ContactGeometry g = contact(s, pi_, s, pose(0.3, 0.24, th));
    EXPECT_NEAR(g.signed_distance, -0.01, 1e-15);
    // pi is antiparallel only to ~1e-16 rad; the blend moves cp by ~40 per radian here.
    EXPECT_LT((g.contact_point - Vec2{0.15, 0.12}).norm(), th == 0.0 ? 1e-15 : 2e-14);
  }
  // Well outside the blend the end-point rule holds again: the left end of j over i.
  const double gam = 0.05;
  const ContactGeometry g = contact(s, pi_, s, pose(0.3, 0.24, gam));
  const Vec2 end = Vec2{0.3, 0.24} - 0.375 * unit(gam);
  EXPECT_LT((g.point_j - (end - Vec2{0, 0.125})).norm(), 1e-15);
}

// ---- forces and torques are minus the gradient of U = k delta^2 / 2 ---------------------------

template <class SI, class SJ>
double energy(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj) {
  const double delta = contact(si, pi_, sj, pj).overlap();
  return 0.5 * delta * delta;
}

template <class SI, class SJ>
void expect_force_is_minus_gradient(const SI& si, const Pose& pi_, const SJ& sj, const Pose& pj,
                                    const char* what) {
  const ContactGeometry g = contact(si, pi_, sj, pj);
  ASSERT_GT(g.overlap(), 0.0) << what;
  const Vec2 Fj = g.overlap() * g.normal, Fi = -Fj;
  const std::array<double, 6> analytic = {Fi.x(), Fi.y(), cross(g.contact_point - pi_.centre, Fi),
                                          Fj.x(), Fj.y(), cross(g.contact_point - pj.centre, Fj)};
  const double h = 1e-6;
  std::array<double, 6> numeric;
  for (int q = 0; q < 6; ++q) {
    auto shifted = [&](double eps) {
      Pose a = pi_, b = pj;
      Pose& p = q < 3 ? a : b;
      const int c = q % 3;
      if (c == 0) p.centre.x() += eps;
      if (c == 1) p.centre.y() += eps;
      if (c == 2) p.set_theta(p.theta + eps);
      return energy(si, a, sj, b);
    };
    numeric[q] = -(shifted(h) - shifted(-h)) / (2 * h);
  }
  double scale = 0.0;
  for (double v : analytic) scale = std::max(scale, std::abs(v));
  for (int q = 0; q < 6; ++q)
    EXPECT_NEAR(numeric[q], analytic[q], 1e-6 * scale) << what << " q=" << q;
}

TEST(SpherocylinderContact, ForcesAndTorquesAreMinusTheEnergyGradient) {
  const SC rod(2.0, 0.2), stub(1.0, 0.3), fat(0.9, 0.6), disc_like(0.5, 0.5);
  const Pose o = pose(0.3, -0.2, 0.1);
  expect_force_is_minus_gradient(rod, o, stub, place(rod, o, stub, 1.4, 1.5, -0.02),
                                 "tip on flank");
  expect_force_is_minus_gradient(rod, o, stub, place(rod, o, stub, 0.9, 0.3, -0.03), "cap on cap");
  expect_force_is_minus_gradient(rod, o, rod, Pose{o.centre + Vec2{0.2, 0.1}, 1.0},
                                 "crossed, deep");
  expect_force_is_minus_gradient(stub, o, fat, place(stub, o, fat, 2.5, 2.0, -0.05), "stub-fat");
  expect_force_is_minus_gradient(rod, o, rod, place(rod, o, rod, 0.15, 0.1 + pi / 2 + 0.2, -0.02),
                                 "near parallel, outside the blend");
  expect_force_is_minus_gradient(rod, o, disc_like, place(rod, o, disc_like, 0.4, 1.2, -0.02),
                                 "a = b on a flank");
  expect_force_is_minus_gradient(Disc(0.4), o, stub, place(Disc(0.4), o, stub, 0.3, 1.9, -0.02),
                                 "disc on flank");
  expect_force_is_minus_gradient(Disc(0.4), o, stub, place(Disc(0.4), o, stub, 0.3, 0.1, -0.02),
                                 "disc on cap");
}

TEST(SpherocylinderContact, ForcesAreMinusTheEnergyGradientOnRandomOverlaps) {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int n = 0;
  while (n < 300) {
    const SC a = random_sc(rng), b = random_sc(rng);
    const double thi = 2 * pi * U(rng), thj = 2 * pi * U(rng);
    if (std::abs(std::sin(thi - thj)) < 0.05) continue;  // the blend region and its neighbourhood
    const Pose pi_ = pose(0, 0, thi);
    const Pose pj =
        place(a, pi_, b, thj, 2 * pi * U(rng), -0.1 * std::min(a.b, b.b) * (0.05 + U(rng)));
    expect_force_is_minus_gradient(a, pi_, b, pj, "random");
    ++n;
  }
}

// ---- independent brute force on random pairs ---------------------------------------------------

TEST(SpherocylinderContact, MatchesBruteForceOnRandomNearContactPairs) {
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int unique = 0, worst_k = -1;
  double worst_s = 0.0, worst_n = 0.0;
  const int pairs = 100000;
  for (int k = 0; k < pairs; ++k) {
    const SC a = random_sc(rng), b = random_sc(rng);
    const double bmin = std::min(a.b, b.b);
    const Pose pi_ = pose(20 * U(rng) - 10, 20 * U(rng) - 10, 2 * pi * U(rng));
    const double target = 0.5 - (0.5 + 0.1 * bmin) * U(rng);  // gap 0.5 to overlap 0.1 b_min
    const Pose pj = place(a, pi_, b, 2 * pi * U(rng), 2 * pi * U(rng), target);
    const ContactGeometry g = contact(a, pi_, b, pj);
    const OracleResult o = oracle(a, pi_, b, pj);
    const double es = std::abs(g.signed_distance - (double)o.signed_distance) / bmin;
    if (es > worst_s) worst_s = es, worst_k = k;
    ASSERT_LT(es, 1e-10) << "pair " << k << " s=" << g.signed_distance << " oracle "
                         << (double)o.signed_distance;
    if (o.unique) {
      ++unique;
      const double en = std::abs(std::remainder(angle_of(g) - (double)o.normal_angle, 2 * pi));
      worst_n = std::max(worst_n, en);
      ASSERT_LT(en, 1e-7) << "pair " << k;
    }
  }
  EXPECT_GT(unique, pairs * 99 / 100);
  RecordProperty("unique", unique);
  RecordProperty("worst_signed_distance_error_over_bmin", ::testing::PrintToString(worst_s));
  RecordProperty("worst_normal_error_rad", ::testing::PrintToString(worst_n));
  (void)worst_k;
}

TEST(SpherocylinderContact, MatchesBruteForceOnDeepOverlapsOfDisjointSegments) {
  // Overlap from 10% of the smaller width up to r_i + r_j - 5% of it: the caps and flanks sink
  // deep into each other while the segments stay apart.
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int pairs = 20000;
  int unique = 0;
  for (int k = 0; k < pairs; ++k) {
    const SC a = random_sc(rng), b = random_sc(rng);
    const double bmin = std::min(a.b, b.b);
    const double deepest = 0.5 * (a.b + b.b) - 0.05 * bmin;
    const double target = -(0.1 * bmin + (deepest - 0.1 * bmin) * U(rng));
    const Pose pi_ = pose(0, 0, 2 * pi * U(rng));
    const Pose pj = place(a, pi_, b, 2 * pi * U(rng), 2 * pi * U(rng), target);
    const ContactGeometry g = contact(a, pi_, b, pj);
    const OracleResult o = oracle(a, pi_, b, pj);
    ASSERT_LT(std::abs(g.signed_distance - (double)o.signed_distance), 1e-10 * bmin) << k;
    if (o.unique) {
      ++unique;
      ASSERT_LT(std::abs(std::remainder(angle_of(g) - (double)o.normal_angle, 2 * pi)), 1e-7) << k;
    }
    expect_consistent(g);
  }
  EXPECT_GT(unique, pairs * 99 / 100);
}

#ifdef SHEARJAM_HAVE_SHARED_ORACLE
TEST(SpherocylinderContact, MatchesTheSharedOracleFromGapsToCrossedSegments) {
  std::mt19937_64 rng(37);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 3000; ++k) {
    const SC a = random_sc(rng), b = random_sc(rng);
    const double bmin = std::min(a.b, b.b);
    const Pose pi_ = pose(0, 0, 2 * pi * U(rng));
    // From a gap of 0.5 down to deeper than the radii (crossed segments when long enough).
    const double target = 0.5 - (0.5 + 0.5 * (a.a + b.a)) * U(rng);
    const Pose pj = place(a, pi_, b, 2 * pi * U(rng), 2 * pi * U(rng), target);
    const ContactGeometry g = contact(a, pi_, b, pj);
    const auto o = shearjam::testing::oracle_contact(a, pi_, b, pj);
    ASSERT_LT(std::abs(g.signed_distance - o.signed_distance), 1e-10 * bmin) << k;
    if (o.unique) {
      ASSERT_LT(std::abs(std::remainder(angle_of(g) - o.normal_angle, 2 * pi)), 1e-7) << k;
    }
  }
  for (int k = 0; k < 1000; ++k) {
    const Disc d(0.5 + U(rng));
    const SC b = random_sc(rng);
    const Pose pd = pose(0, 0, 0);
    const Pose pj = place(d, pd, b, 2 * pi * U(rng), 2 * pi * U(rng), 0.5 - (1.0 + b.b) * U(rng));
    const ContactGeometry g = contact(d, pd, b, pj);
    const auto o = shearjam::testing::oracle_contact(d, pd, b, pj);
    ASSERT_LT(std::abs(g.signed_distance - o.signed_distance), 1e-10 * std::min(d.diameter, b.b))
        << k;
    if (o.unique) {
      ASSERT_LT(std::abs(std::remainder(angle_of(g) - o.normal_angle, 2 * pi)), 1e-7) << k;
    }
  }
}
#endif

}  // namespace
}  // namespace shearjam
