// Rough walls (policies/boundary/rough_walls.hpp) are impermeable: neighbouring wall particles,
// the pair across the periodic seam included, touch or overlap, checked with the exact contact
// geometry. Regression: the layer used to space neighbours by the mean of their extents along x,
// which leaves a hole between two tilted ellipses (their extreme points along x lie off the
// wall's line); flowing particles escaped through such holes under pressure (seen in the
// reproduction's alpha = 3 runs: up to 7 of 100 particles below the bottom wall).
#include <gtest/gtest.h>

#include <policies/boundary/rough_walls.hpp>
#include <random>
#include <shearjam/geometry/contact.hpp>

namespace shearjam {
namespace {

template <class S>
class RoughWallLayer : public ::testing::Test {};
using WallShapes = ::testing::Types<Ellipse, Spherocylinder, Disc>;
TYPED_TEST_SUITE(RoughWallLayer, WallShapes);

TYPED_TEST(RoughWallLayer, NeighboursTouchOrOverlapSoNoParticlePassesBetweenThem) {
  using W = RoughWalls<TypeParam>;
  const double aspect = std::is_same_v<TypeParam, Disc> ? 1.0 : 3.0;
  int tilted_pairs = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    std::mt19937_64 rng(seed);
    const double L = 6.0 + 0.5 * seed;
    const auto layer = W::make_layer(L, 1.0, aspect, 0.5, 1.5, rng);
    ASSERT_GE(layer.size(), 3u);
    for (std::size_t k = 0; k < layer.size(); ++k) {
      const auto& p = layer[k];
      const bool wrap = k + 1 == layer.size();
      const auto& q = wrap ? layer.front() : layer[k + 1];
      const double qx = wrap ? q.x + L : q.x;
      ASSERT_GT(qx, p.x) << "wall particles out of order";
      const ContactGeometry g =
          contact(p.shape, Pose(Vec2{p.x, 0.0}, p.theta), q.shape, Pose(Vec2{qx, 0.0}, q.theta));
      EXPECT_LE(g.signed_distance, 1e-12 * L)
          << "seed " << seed << ": a gap between wall particles " << k << " and the next";
      // the old spacing (mean of the extents along x) would have opened a gap here
      const double old_spacing =
          p.shape.support(Vec2{1.0, 0.0}, p.theta) + q.shape.support(Vec2{-1.0, 0.0}, q.theta);
      const ContactGeometry g_old = contact(p.shape, Pose(Vec2{0.0, 0.0}, p.theta), q.shape,
                                            Pose(Vec2{old_spacing, 0.0}, q.theta));
      if (g_old.signed_distance > 1e-3) ++tilted_pairs;
    }
  }
  if constexpr (!std::is_same_v<TypeParam, Disc>) {
    EXPECT_GT(tilted_pairs, 100) << "the test layers should include pairs the old rule left open";
  }
}

TYPED_TEST(RoughWallLayer, TouchingDistanceSeparatesOverlapFromGap) {
  using W = RoughWalls<TypeParam>;
  const double aspect = std::is_same_v<TypeParam, Disc> ? 1.0 : 3.0;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(0.0, pi), size(0.5, 1.5);
  for (int k = 0; k < 500; ++k) {
    const double a = size(rng), b = size(rng);
    const typename W::WallParticle p{TypeParam(a, a / aspect), 0.0, 0.0, angle(rng)};
    const typename W::WallParticle q{TypeParam(b, b / aspect), 0.0, 0.0, angle(rng)};
    const double d = W::touching_distance(p, q);
    const double eps = 1e-9;
    const Pose pp(Vec2{0.0, 0.0}, p.theta);
    EXPECT_LT(contact(p.shape, pp, q.shape, Pose(Vec2{d - eps, 0.0}, q.theta)).signed_distance,
              0.0);
    EXPECT_GT(contact(p.shape, pp, q.shape, Pose(Vec2{d + eps, 0.0}, q.theta)).signed_distance,
              0.0);
    if constexpr (std::is_same_v<TypeParam, Disc>) {
      EXPECT_NEAR(d, 0.5 * (a + b), 1e-12);
    }
  }
}

}  // namespace
}  // namespace shearjam
