// The inline unit vector of an angle (core/vec.hpp, unit): against libm's cos and sin, which are
// within an ulp of the exact values, and by the exact symmetries of cos and sin; the batched form
// (core/unit_batch.hpp) against unit() itself, to the bit, on every instruction set.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <shearjam/core/unit_batch.hpp>
#include <shearjam/core/vec.hpp>
#include <vector>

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

TEST(UnitBatch, IsUnitToTheBitOnEveryInstructionSet) {
  // Angles in every quadrant and at its edges (the multiples of pi/4 and their neighbours, where
  // j and the quadrant change), signed zeros, the end of the inline range (1e5) and beyond it
  // (libm), inf and NaN; batches of every length up to 37 at every offset, so the vector loops'
  // remainders and unaligned starts are run.
  std::mt19937_64 rng(6);
  std::vector<double> phi;
  for (const double range : {0.8, 4.0, 100.0, 1e5, 3e5}) {
    std::uniform_real_distribution<double> angle(-range, range);
    for (int k = 0; k < 4000; ++k) phi.push_back(angle(rng));
  }
  for (int m = -400; m <= 400; ++m) {
    const double edge = m * (pi / 4.0);
    phi.insert(phi.end(), {edge, std::nextafter(edge, -INFINITY), std::nextafter(edge, INFINITY)});
  }
  phi.insert(phi.end(), {0.0, -0.0, 1e5, -1e5, std::nextafter(1e5, INFINITY), INFINITY, -INFINITY,
                         std::nan("")});
  std::shuffle(phi.begin(), phi.end(), rng);
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  const detail::LaneIsa saved = detail::lane_isa();
  int isas = 0;
  for (detail::LaneIsa isa : {detail::LaneIsa::scalar, detail::LaneIsa::sse2, detail::LaneIsa::avx2,
                              detail::LaneIsa::avx512}) {
    if (detail::lane_isa(isa) != isa) continue;  // not on this CPU
    ++isas;
    std::vector<double> c(phi.size(), 7.0), s(phi.size(), 7.0);
    std::size_t p = 0;
    for (std::size_t len = 0; p < phi.size(); len = (len + 5) % 38) {
      const std::size_t n = std::min(len, phi.size() - p);
      unit_batch(phi.data() + p, n, c.data() + p, s.data() + p);
      p += n;
    }
    for (std::size_t k = 0; k < phi.size(); ++k) {
      const Vec2 e = unit(phi[k]);
      ASSERT_EQ(bits(c[k]), bits(e.x())) << "phi = " << phi[k] << " isa " << int(isa);
      ASSERT_EQ(bits(s[k]), bits(e.y())) << "phi = " << phi[k] << " isa " << int(isa);
    }
  }
  detail::lane_isa(saved);
  EXPECT_GE(isas, 2);  // the scalar loop and at least the x86-64 baseline's
}

}  // namespace
}  // namespace shearjam
