// The separation certificate (include/shearjam/geometry/separation_certificate.hpp) against the
// exact contact geometry (itself checked against a brute-force oracle in
// contact_geometry_oracle_test): it never certifies a touching pair, whatever direction it is
// given, and it certifies every pair apart by more than the margin when given the exact normal;
// the spherocylinders' axes certificate likewise, for the gaps normal to a flank.
#include <gtest/gtest.h>

#include <random>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/geometry/separation_certificate.hpp>

namespace shearjam {
namespace {

template <class S>
S random_shape(std::mt19937_64& rng);
template <>
Disc random_shape<Disc>(std::mt19937_64& rng) {
  return Disc(std::uniform_real_distribution<double>(0.5, 1.5)(rng));
}
template <>
Ellipse random_shape<Ellipse>(std::mt19937_64& rng) {
  const double a = std::uniform_real_distribution<double>(0.5, 1.5)(rng);
  const double alpha = std::uniform_real_distribution<double>(1.0, 5.0)(rng);
  return Ellipse(a, a / alpha);
}
template <>
Spherocylinder random_shape<Spherocylinder>(std::mt19937_64& rng) {
  const double a = std::uniform_real_distribution<double>(0.5, 1.5)(rng);
  const double alpha = std::uniform_real_distribution<double>(1.2, 5.0)(rng);
  return Spherocylinder(a, a / alpha);
}

template <class Pair>
class SeparationCertificate : public ::testing::Test {};
using Pairs = ::testing::Types<std::pair<Ellipse, Ellipse>, std::pair<Disc, Ellipse>,
                               std::pair<Ellipse, Disc>, std::pair<Ellipse, Spherocylinder>,
                               std::pair<Spherocylinder, Ellipse>>;
TYPED_TEST_SUITE(SeparationCertificate, Pairs);

TYPED_TEST(SeparationCertificate, NeverCertifiesATouchingPairAndCertifiesEveryPairApart) {
  using SI = typename TypeParam::first_type;
  using SJ = typename TypeParam::second_type;
  static_assert(separation::worthwhile<SI, SJ>);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> angle(-pi, pi), u(0.0, 1.0);
  int touching = 0, apart = 0;
  for (int k = 0; k < 20000; ++k) {
    const SI si = random_shape<SI>(rng);
    const SJ sj = random_shape<SJ>(rng);
    const Pose pi_(Vec2{0.0, 0.0}, angle(rng));
    // centre distance from deep overlap to a clear gap, in units of the two bounding radii
    const double reach = si.bounding_radius() + sj.bounding_radius();
    const double phi = angle(rng);
    const Pose pj(Vec2{std::cos(phi), std::sin(phi)} * (reach * (0.2 + 1.0 * u(rng))), angle(rng));
    const ContactGeometry g = contact(si, pi_, sj, pj);
    // any direction: a random one, a near-optimal one and the exact normal
    WarmStart random_dir, tilted, exact;
    random_dir.store(unit(angle(rng)));
    tilted.store(unit(std::atan2(g.normal.y(), g.normal.x()) + 0.05 * (u(rng) - 0.5)));
    exact.store(g.normal);
    if (g.signed_distance <= 0.0) {
      ++touching;
      EXPECT_FALSE(separation::certified_apart(si, pi_, sj, pj, random_dir)) << k;
      EXPECT_FALSE(separation::certified_apart(si, pi_, sj, pj, tilted)) << k;
      EXPECT_FALSE(separation::certified_apart(si, pi_, sj, pj, exact)) << k;
    } else if (g.signed_distance > 1e-6) {
      ++apart;
      EXPECT_TRUE(separation::certified_apart(si, pi_, sj, pj, exact))
          << k << ": gap " << g.signed_distance << " not certified along the exact normal";
    }
    WarmStart none;
    EXPECT_FALSE(separation::certified_apart(si, pi_, sj, pj, none));
  }
  EXPECT_GT(touching, 2000);
  EXPECT_GT(apart, 2000);
}

// The axes certificate of two spherocylinders (no warm start): never a touching pair, also
// right at contact (pairs moved along their exact normal to a gap within +-1e-3 of touching,
// crossing and parallel ones included), and every pair apart beyond the margin whose exact
// normal is normal to a flank of either body (then the certificate's axis is that normal).
TEST(AxesCertificate, NeverCertifiesATouchingSpherocylinderPairAndCertifiesEveryFlankGap) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-pi, pi), u(0.0, 1.0);
  int touching = 0, flank_gaps = 0, certified = 0;
  for (int k = 0; k < 40000; ++k) {
    const Spherocylinder si = random_shape<Spherocylinder>(rng);
    const Spherocylinder sj = random_shape<Spherocylinder>(rng);
    const Pose pi_(Vec2{0.0, 0.0}, angle(rng));
    const double reach = si.bounding_radius() + sj.bounding_radius();
    const double phi = angle(rng);
    // a quarter of the pairs parallel or antiparallel (flank on flank)
    const double theta_j = k % 4 == 0 ? pi_.theta + (k % 8 == 0 ? 0.0 : pi) : angle(rng);
    Pose pj(Vec2{std::cos(phi), std::sin(phi)} * (reach * (0.1 + 1.1 * u(rng))), theta_j);
    if (k % 2 == 1) {
      // near contact: along the exact normal to a gap within +-1e-3
      const ContactGeometry g0 = contact(si, pi_, sj, pj);
      pj = Pose(pj.centre + (1e-3 * (2.0 * u(rng) - 1.0) - g0.signed_distance) * g0.normal,
                pj.theta);
    }
    const ContactGeometry g = contact(si, pi_, sj, pj);
    const bool says_apart = separation::axes_certified_apart(si, pi_, sj, pj);
    certified += says_apart;
    if (g.signed_distance <= 0.0) {
      ++touching;
      EXPECT_FALSE(says_apart) << k << ": overlap " << -g.signed_distance << " certified apart";
    } else if (g.signed_distance > 1e-6 &&
               (si.is_flank_normal(g.normal, pi_.axis) || sj.is_flank_normal(g.normal, pj.axis))) {
      ++flank_gaps;
      EXPECT_TRUE(says_apart) << k << ": flank gap " << g.signed_distance << " not certified";
    }
  }
  EXPECT_GT(touching, 10000);
  EXPECT_GT(flank_gaps, 3000);
  EXPECT_GT(certified, 5000);
}

}  // namespace
}  // namespace shearjam
