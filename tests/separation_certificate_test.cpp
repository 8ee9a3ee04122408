// The separation certificate (include/shearjam/geometry/separation_certificate.hpp) against the
// exact contact geometry (itself checked against a brute-force oracle in
// contact_geometry_oracle_test): it never certifies a touching pair, whatever direction it is
// given, and it certifies every pair apart by more than the margin when given the exact normal.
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

}  // namespace
}  // namespace shearjam
