// labels: unit
// The neighbour list misses no pair: after random displacements below skin / 2, every pair whose
// bounding circles are within reach is listed (brute force over all pairs, periodic seam and wall
// bodies included), and the ranks are a permutation that maps each pair's slot to its bodies.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <set>
#include <shearjam/core/max_displacement.hpp>
#include <shearjam/core/neighbour_list.hpp>
#include <thread>
#include <utility>

namespace shearjam {
namespace {

/// Centres and bounding radii of n flowing bodies at random in a strip of length L and height H
/// (unwrapped x, some far outside [0, L), as states are never wrapped), then `walls` wall bodies
/// alternating between y = H and y = 0.
struct Bodies {
  std::vector<double> x, y, r;
};
Bodies random_strip(std::mt19937_64& rng, std::int32_t n, std::int32_t walls, double L, double H) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Bodies b;
  for (std::int32_t i = 0; i < n; ++i) {
    b.x.push_back(L * u(rng) + L * std::floor(4.0 * u(rng) - 2.0));
    b.y.push_back(0.5 + (H - 1.0) * u(rng));
    b.r.push_back(0.25 + 0.5 * u(rng));
  }
  for (std::int32_t w = 0; w < walls; ++w) {
    b.x.push_back((w + 0.5) * L / walls);
    b.y.push_back(w % 2 ? 0.0 : H);
    b.r.push_back(0.5);
  }
  return b;
}

/// Brute force: f(i, j, dx) for every flowing body i and every body j > i (walls included) whose
/// bounding circles overlap at the nearest periodic image, dx the x distance at that image.
template <class F>
void for_each_pair_in_reach(const std::vector<double>& x, const std::vector<double>& y,
                            const std::vector<double>& r, std::int32_t n, double L, F&& f) {
  const auto bodies = static_cast<std::int32_t>(x.size());
  for (std::int32_t i = 0; i < n; ++i)
    for (std::int32_t j = i + 1; j < bodies; ++j) {
      double dx = x[j] - x[i];
      dx -= L * std::nearbyint(dx / L);
      const double dy = y[j] - y[i], reach = r[i] + r[j];
      if (dx * dx + dy * dy < reach * reach) f(i, j, dx);
    }
}

TEST(NeighbourList, AfterDisplacementsBelowHalfTheSkinEveryPairInReachIsListed) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double L = 20.0, H = 15.0, skin = 0.4;
  const std::int32_t n = 300, walls = 20;
  auto [x, y, r] = random_strip(rng, n, walls, L, H);
  int seam_pairs = 0;
  for (int trial = 0; trial < 5; ++trial) {
    NeighbourList list;
    list.build(x, y, r, n, L, skin, 0.0);
    std::vector<double> xm = x, ym = y;
    for (std::int32_t k = 0; k < n + walls; ++k) {
      const double a = 2.0 * pi * u(rng), d = 0.499 * skin * u(rng);
      xm[k] += d * std::cos(a);
      ym[k] += d * std::sin(a);
    }
    ASSERT_FALSE(list.needs_rebuild(xm, ym));
    std::set<std::pair<int, int>> listed;
    const auto& pairs = list.pairs();
    const auto& slots = list.slots();
    ASSERT_EQ(pairs.size(), slots.size());
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const auto& q = pairs[p];
      EXPECT_TRUE(q.j >= n || q.i < q.j);
      EXPECT_TRUE(listed.insert({q.i, q.j}).second) << "pair listed twice";
      EXPECT_EQ(list.order()[slots[p].a], q.i);
      EXPECT_EQ(slots[p].b < n ? list.order()[slots[p].b] : slots[p].b, q.j);
      // The cached shift is the nearest image after the displacements too.
      const double dx = xm[q.j] - xm[q.i];
      ASSERT_TRUE(list.shifts_cached());
      EXPECT_EQ(slots[p].shift, L * std::nearbyint(dx / L));
    }
    for_each_pair_in_reach(xm, ym, r, n, L, [&](std::int32_t i, std::int32_t j, double dx) {
      EXPECT_TRUE(listed.count({i, j})) << "missed pair " << i << " " << j;
      if (std::abs(xm[j] - xm[i] - dx) > 0.5 * L) ++seam_pairs;
    });
    x = xm;
    y = ym;
  }
  EXPECT_GT(seam_pairs, 20) << "no pair met across the periodic seam: the test is vacuous";
}

TEST(NeighbourList, UnderShearEveryPairInReachIsListedUntilTheAffineCriterionAsksForARebuild) {
  // A tall box between walls on y = 0 and y = H, sheared by the affine field (dgamma y, 0) plus
  // random non-affine displacements of at most u, with 2u + |dgamma| (reach_max + skin) just
  // below the skin (NeighbourList::outgrown): the list must still hold every pair in reach, with
  // the nearest periodic image, although the plain test (2 max |displacement| <= skin) rebuilt
  // long before.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double L = 20.0, H = 60.0, skin = 0.4;
  const std::int32_t n = 900, walls = 40;
  std::vector<double> x, y, r;
  for (std::int32_t i = 0; i < n; ++i) {
    x.push_back(L * u01(rng));
    y.push_back(0.5 + (H - 1.0) * u01(rng));
    r.push_back(0.25 + 0.5 * u01(rng));
  }
  for (std::int32_t w = 0; w < walls; ++w) {
    x.push_back((w / 2 + 0.5) * 2.0 * L / walls);
    y.push_back(w % 2 ? 0.0 : H);
    r.push_back(0.5);
  }
  const double reach_max = 2.0 * *std::max_element(r.begin(), r.end());
  int checked = 0;
  for (double u_fraction : {0.0, 0.1, 0.2, 0.3}) {
    NeighbourList list;
    list.build(x, y, r, n, L, skin, 0.0);
    // The largest strain the criterion allows with non-affine moves up to u (bisection on
    // outgrown itself, so that a too lax criterion lets the pairs escape), alternating sign.
    const double u = u_fraction * skin;
    double lo = 0.0, hi = 10.0;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (NeighbourList::outgrown(u, mid, reach_max, skin) ? hi : lo) = mid;
    }
    const double dgamma = (u_fraction == 0.1 || u_fraction == 0.3 ? -0.999 : 0.999) * lo;
    ASSERT_GT(lo, 0.0);
    std::vector<double> xm = x, ym = y;
    for (std::int32_t k = 0; k < n + walls; ++k) {
      const double a = 2.0 * pi * u01(rng), d = u * u01(rng);
      xm[k] += dgamma * y[k] + d * std::cos(a);
      ym[k] += d * std::sin(a);
    }
    ASSERT_FALSE(list.needs_rebuild(xm, ym, dgamma, reach_max));
    ASSERT_TRUE(list.needs_rebuild(xm, ym)) << "the plain test must have asked for a rebuild";
    std::set<std::pair<int, int>> listed;
    const auto& pairs = list.pairs();
    const auto& slots = list.slots();
    ASSERT_TRUE(list.shifts_cached());
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      listed.insert({pairs[p].i, pairs[p].j});
      const double dx = xm[pairs[p].j] - xm[pairs[p].i];
      EXPECT_EQ(slots[p].shift, L * std::nearbyint(dx / L)) << "stale periodic image";
    }
    for_each_pair_in_reach(xm, ym, r, n, L, [&](std::int32_t i, std::int32_t j, double) {
      ++checked;
      EXPECT_TRUE(listed.count({i, j}))
          << "missed pair " << i << " " << j << " at strain " << dgamma;
    });
  }
  EXPECT_GT(checked, 1000) << "too few pairs in reach: the test is vacuous";
}

TEST(NeighbourList, AStrainBeyondTheAffineCriterionAsksForARebuild) {
  // The criterion itself: at no non-affine motion a strain above skin / (reach_max + skin)
  // outgrows the list, one below does not.
  const double skin = 0.3, reach_max = 1.5, limit = skin / (reach_max + skin);
  EXPECT_FALSE(NeighbourList::outgrown(0.0, 0.99 * limit, reach_max, skin));
  EXPECT_TRUE(NeighbourList::outgrown(0.0, 1.01 * limit, reach_max, skin));
  EXPECT_TRUE(NeighbourList::outgrown(0.0, -1.01 * limit, reach_max, skin));
  EXPECT_TRUE(NeighbourList::outgrown(0.51 * skin, 0.0, reach_max, skin));
  EXPECT_TRUE(NeighbourList::outgrown(std::nan(""), 0.0, reach_max, skin));
}

TEST(NeighbourList, WarmStartsOfPersistingPairsSurviveARebuild) {
  std::vector<double> x{0.0, 0.9, 5.0}, y{0.0, 0.0, 0.0}, r{0.5, 0.5, 0.5};
  NeighbourList list;
  list.build(x, y, r, 3, 50.0, 0.3, 0.0);
  ASSERT_EQ(list.pairs().size(), 1u);
  list.pairs()[0].warm.store(Vec2{0.6, 0.8});
  x[2] = 1.7;  // a new pair (1, 2) appears
  list.build(x, y, r, 3, 50.0, 0.3, 0.0);
  ASSERT_EQ(list.pairs().size(), 2u);
  for (const auto& p : list.pairs()) {
    if (p.i == 0 && p.j == 1) {
      EXPECT_TRUE(p.warm.valid);
      EXPECT_EQ(p.warm.ny, 0.8);
    } else {
      EXPECT_FALSE(p.warm.valid);
    }
  }
}

TEST(NearestInteger, EqualsNearbyintBitForBit) {
  // Oracle: std::nearbyint in the default rounding mode. Ties (k + 1/2), signed zeros, values
  // just below and above 2^52 and 2^53, random values over 60 binades, infinities and NaN.
  std::vector<double> v{0.0,
                        -0.0,
                        0.3,
                        -0.3,
                        0.5,
                        -0.5,
                        1.5,
                        -1.5,
                        2.5,
                        -2.5,
                        0.49999999999999994,
                        -0.49999999999999994,
                        4503599627370495.5,
                        -4503599627370495.5,
                        4503599627370496.0,
                        4503599627370497.0,
                        9007199254740993.0,
                        std::numeric_limits<double>::denorm_min(),
                        std::numeric_limits<double>::max(),
                        -std::numeric_limits<double>::max(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (int k = -2000; k <= 2000; ++k) {
    v.push_back(k + 0.5);
    v.push_back(std::nextafter(k + 0.5, 1e300));
    v.push_back(std::nextafter(k + 0.5, -1e300));
  }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> e(-10, 50);
  for (int k = 0; k < 200000; ++k) v.push_back(std::ldexp(u(rng), e(rng)));
  for (double a : v)
    ASSERT_EQ(std::bit_cast<std::uint64_t>(nearest_integer(a)),
              std::bit_cast<std::uint64_t>(std::nearbyint(a)))
        << "v = " << a;
  EXPECT_TRUE(std::isnan(nearest_integer(std::nan(""))));
}

TEST(MaxSquaredDisplacement, IsTheLargestTermOfEveryRangeBitForBitSkippingNaN) {
  // The validity test's kernel (two particles per instruction where it can) against the terms
  // written out here one by one, (x - rx - g ry)^2 + (y - ry)^2 for each particle of the range,
  // and their largest by std::max_element over the finite ones: every start and length up to 13
  // (the tails of the paired loop), a long range, a zero and a non-zero strain, NaN terms.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  const std::int32_t n = 1000;
  std::vector<double> x(3 * static_cast<std::size_t>(n)), rx(n), ry(n);
  for (auto& v : x) v = u(rng);
  for (std::int32_t i = 0; i < n; ++i) {
    rx[i] = x[3 * i] + 0.1 * u(rng);
    ry[i] = x[3 * i + 1] + 0.1 * u(rng);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto oracle = [&](double g, std::int32_t b, std::int32_t e) {
    std::vector<double> terms;
    for (std::int32_t i = b; i < e; ++i) {
      const double dx = x[3 * i] - rx[i] - g * ry[i], dy = x[3 * i + 1] - ry[i];
      const double t = dx * dx + dy * dy;
      if (!std::isnan(t)) terms.push_back(t);
    }
    return terms.empty() ? 0.0 : *std::max_element(terms.begin(), terms.end());
  };
  auto check = [&](const char* what) {
    for (double g : {0.0, 0.037}) {
      for (std::int32_t b = 0; b < 8; ++b)
        for (std::int32_t len = 0; len <= 13; ++len)
          ASSERT_EQ(std::bit_cast<std::uint64_t>(
                        max_squared_displacement(x.data(), rx.data(), ry.data(), g, b, b + len)),
                    std::bit_cast<std::uint64_t>(oracle(g, b, b + len)))
              << what << ": strain " << g << ", range [" << b << ", " << b + len << ")";
      for (auto [b, e] : {std::pair{0, n}, std::pair{1, n}, std::pair{3, n - 2}})
        ASSERT_EQ(std::bit_cast<std::uint64_t>(
                      max_squared_displacement(x.data(), rx.data(), ry.data(), g, b, e)),
                  std::bit_cast<std::uint64_t>(oracle(g, b, e)))
            << what << ": strain " << g << ", range [" << b << ", " << e << ")";
    }
  };
  check("finite");
  // The largest term first, last and in the middle of a pair of lanes.
  for (std::int32_t k : {0, 5, 6, 12, n - 1}) {
    const double keep = x[3 * k];
    x[3 * k] += 50.0;
    check("one large term");
    x[3 * k] = keep;
  }
  x[3 * 2] = nan;        // an x in the first lane of a pair
  x[3 * 7 + 1] = nan;    // a y in the second lane
  ry[400] = nan;         // a reference
  x[3 * (n - 1)] = nan;  // the scalar tail
  check("NaN terms");
  for (std::int32_t i = 0; i < 4; ++i) x[3 * i] = nan;
  EXPECT_EQ(max_squared_displacement(x.data(), rx.data(), ry.data(), 0.0, 0, 4), 0.0);
}

TEST(NeighbourList, SupportDisplacementInLanesIsTheScalarMaximumOnEveryInstructionSet) {
  // max_support_displacement (|d_i| + R_i |dtheta_i|, the test of the support-filtered lists) on
  // every instruction set the CPU has: the maximum of the terms, to the bit, NaN terms skipped,
  // for every offset and length around the lanes' widths.
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-3.0, 3.0), size(0.2, 1.5);
  const std::int32_t n = 1000;
  std::vector<double> x(3 * static_cast<std::size_t>(n)), rx(n), ry(n), rt(n), radius(n);
  for (auto& v : x) v = u(rng);
  for (std::int32_t i = 0; i < n; ++i) {
    rx[i] = x[3 * i] + 0.1 * u(rng);
    ry[i] = x[3 * i + 1] + 0.1 * u(rng);
    rt[i] = x[3 * i + 2] + 0.1 * u(rng);
    radius[i] = size(rng);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto oracle = [&](double g, std::int32_t b, std::int32_t e) {
    std::vector<double> terms;
    for (std::int32_t i = b; i < e; ++i) {
      const double dx = x[3 * i] - rx[i] - g * ry[i], dy = x[3 * i + 1] - ry[i];
      const double t = std::sqrt(dx * dx + dy * dy) + radius[i] * std::abs(x[3 * i + 2] - rt[i]);
      if (!std::isnan(t)) terms.push_back(t);
    }
    return terms.empty() ? 0.0 : *std::max_element(terms.begin(), terms.end());
  };
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  const detail::LaneIsa saved = detail::lane_isa();
  int isas = 0;
  auto check = [&](const char* what) {
    for (double g : {0.0, 0.037}) {
      for (std::int32_t b = 0; b < 9; ++b)
        for (std::int32_t len = 0; len <= 19; ++len)
          ASSERT_EQ(bits(max_support_displacement(x.data(), rx.data(), ry.data(), rt.data(),
                                                  radius.data(), g, b, b + len)),
                    bits(oracle(g, b, b + len)))
              << what << ": strain " << g << ", range [" << b << ", " << b + len << ")";
      ASSERT_EQ(bits(max_support_displacement(x.data(), rx.data(), ry.data(), rt.data(),
                                              radius.data(), g, 3, n - 2)),
                bits(oracle(g, 3, n - 2)))
          << what << ": strain " << g;
    }
  };
  for (detail::LaneIsa isa : {detail::LaneIsa::scalar, detail::LaneIsa::sse2, detail::LaneIsa::avx2,
                              detail::LaneIsa::avx512}) {
    if (detail::lane_isa(isa) != isa) continue;  // not on this CPU
    ++isas;
    check("finite");
    for (std::int32_t k : {0, 5, 6, 12, 507, n - 1}) {  // the largest term in each lane position
      const double keep = x[3 * k + 2];
      x[3 * k + 2] += 50.0;
      check("one large turn");
      x[3 * k + 2] = keep;
    }
    const std::vector<double> x0 = x;
    x[3 * 2] = nan;        // an x
    x[3 * 7 + 1] = nan;    // a y
    x[3 * 9 + 2] = nan;    // an angle
    rt[400] = nan;         // a reference angle
    x[3 * (n - 1)] = nan;  // the scalar tail
    check("NaN terms");
    // the largest term before a NaN term in its lane (particle 1, then 9 in the lanes of 4 and 8)
    x[3 * 1 + 2] += 50.0;
    check("NaN terms after the largest");
    x = x0;
    rt[400] = rt[401];
  }
  detail::lane_isa(saved);
  EXPECT_GE(isas, 2);
}

TEST(NeighbourList, TheListIsTheSameForAnyNumberOfChunksAndRunner) {
  // The partner search split into chunks (run serially or on threads) gives the serial list:
  // the same pairs, slots and carried-over warm starts, in the same order, bit for bit.
  std::mt19937_64 rng(11);
  const double L = 30.0, H = 20.0, skin = 0.3;
  const std::int32_t n = 900, walls = 30;
  const auto [x, y, r] = random_strip(rng, n, walls, L, H);
  auto threaded = [](int chunks, auto&& job) {
    std::vector<std::thread> t;
    for (int c = 1; c < chunks; ++c) t.emplace_back([&job, c] { job(c); });
    job(0);
    for (auto& th : t) th.join();
  };
  auto build_twice = [&](NeighbourList& list, int chunks, bool on_threads) {
    // Two builds: the second carries the first's warm starts over (set here by pair index).
    std::vector<double> xm = x;
    for (int pass = 0; pass < 2; ++pass) {
      if (on_threads)
        list.build(xm, y, r, n, L, skin, 0.1, chunks, threaded);
      else
        list.build(xm, y, r, n, L, skin, 0.1, chunks);
      if (pass == 0) {
        for (auto& p : list.pairs())
          if ((p.i + p.j) % 3 == 0) p.warm.store(Vec2{0.6, 0.8 * (p.i % 2 ? 1.0 : -1.0)});
        for (std::int32_t i = 0; i < n; ++i) xm[i] += 0.1 * skin * std::sin(1.3 * i);
      }
    }
  };
  NeighbourList serial;
  build_twice(serial, 1, false);
  ASSERT_GT(serial.pairs().size(), static_cast<std::size_t>(n));
  for (int chunks : {2, 3, 7, 64}) {
    for (bool on_threads : {false, true}) {
      NeighbourList list;
      build_twice(list, chunks, on_threads);
      ASSERT_EQ(list.pairs().size(), serial.pairs().size()) << chunks;
      for (std::size_t p = 0; p < serial.pairs().size(); ++p) {
        const auto &a = list.pairs()[p], &b = serial.pairs()[p];
        ASSERT_TRUE(a.i == b.i && a.j == b.j) << "pair " << p << ", " << chunks << " chunks";
        ASSERT_EQ(a.warm.valid, b.warm.valid);
        ASSERT_EQ(a.warm.ny, b.warm.ny);
        ASSERT_EQ(list.slots()[p].a, serial.slots()[p].a);
        ASSERT_EQ(list.slots()[p].b, serial.slots()[p].b);
        ASSERT_EQ(list.slots()[p].shift, serial.slots()[p].shift);
      }
      EXPECT_EQ(list.order(), serial.order());
    }
  }
}

}  // namespace
}  // namespace shearjam
