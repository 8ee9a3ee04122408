// The inline unit vector of an angle (core/vec.hpp, unit): against libm's cos and sin, which are
// within an ulp of the exact values, and by the exact symmetries of cos and sin.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <shearjam/core/vec.hpp>

namespace shearjam {
namespace {

TEST(UnitVector, IsWithinHalfAnUlpOfOneOfLibmsCosineAndSine) {
  // 1.2e-16: the documented bound (1.11e-16 = 2^-53, half an ulp of 1, was the largest difference
  // seen over 2e7 angles), checked over angles up to the inline range's end (1e5) and beyond it.
  std::mt19937_64 rng(3);
  long differing = 0, total = 0;
  for (const double range : {0.8, 4.0, 100.0, 1e5, 1e7}) {
    std::uniform_real_distribution<double> angle(-range, range);
    for (int k = 0; k < 200000; ++k) {
      const double phi = angle(rng);
      const Vec2 e = unit(phi);
      ASSERT_LE(std::abs(e.x() - std::cos(phi)), 1.2e-16) << "phi = " << phi;
      ASSERT_LE(std::abs(e.y() - std::sin(phi)), 1.2e-16) << "phi = " << phi;
      differing += (e.x() != std::cos(phi)) + (e.y() != std::sin(phi));
      total += 2;
    }
  }
  // Not libm itself in disguise: the polynomials round differently in a fraction of the cases.
  EXPECT_GT(differing, total / 100);
}

TEST(UnitVector, IsEvenInCosineAndOddInSineToTheBit) {
  // cos(-phi) = cos(phi) and sin(-phi) = -sin(phi): the reduction and the polynomials are odd
  // in phi operation by operation, so the symmetry holds exactly, in every quadrant.
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> angle(0.0, 1e3);
  for (int k = 0; k < 100000; ++k) {
    const double phi = angle(rng);
    const Vec2 plus = unit(phi), minus = unit(-phi);
    ASSERT_EQ(minus.x(), plus.x()) << "phi = " << phi;
    ASSERT_EQ(minus.y(), -plus.y()) << "phi = " << phi;
  }
}

TEST(UnitVector, IsAUnitVectorWithExactValuesWhereTheyAreExact) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(-50.0, 50.0);
  for (int k = 0; k < 100000; ++k) {
    const Vec2 e = unit(angle(rng));
    ASSERT_LE(std::abs(e.squaredNorm() - 1.0), 4.5e-16);  // two components each within 1.2e-16
  }
  EXPECT_EQ(unit(0.0), Vec2(1.0, 0.0));
  EXPECT_EQ(unit(1e-300), Vec2(1.0, 1e-300));  // sin x = x below the square root of an ulp
  EXPECT_EQ(unit(pi / 2.0).y(), 1.0);
  EXPECT_EQ(unit(pi).x(), -1.0);
  EXPECT_EQ(unit(-pi / 2.0).y(), -1.0);
  // cos(pi/2) is the error of the double pi/2 (6.1232e-17), which the three-part reduction keeps
  EXPECT_NEAR(unit(pi / 2.0).x(), 6.123233995736766e-17, 1e-31);
  EXPECT_TRUE(std::isnan(unit(std::nan("")).x()));
  EXPECT_TRUE(std::isnan(unit(INFINITY).y()));
}

}  // namespace
}  // namespace shearjam
