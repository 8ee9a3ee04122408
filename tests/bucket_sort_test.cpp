// bucket_sort (core/bucket_sort.hpp) against std::sort, its oracle: the same sequence, value for
// value, for the two kinds of keys the implicit stepper sorts (pairs (i, j) and i << 32 | j), on
// random sets with few pairs per particle, with repeats, with a bucket long enough for std::sort,
// with empty buckets, and for zero, one and two values.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <shearjam/core/bucket_sort.hpp>
#include <utility>
#include <vector>

namespace shearjam {
namespace {

using IndexPair = std::pair<std::int32_t, std::int32_t>;

/// A pair (i, j) as the value type T keeps it, and the bucket of a value (its i).
template <class T>
struct Keys;
template <>
struct Keys<std::int64_t> {
  static std::int64_t make(std::int32_t i, std::int32_t j) {
    return (static_cast<std::int64_t>(i) << 32) | static_cast<std::uint32_t>(j);
  }
  static std::size_t bucket(std::int64_t k) { return static_cast<std::size_t>(k >> 32); }
};
template <>
struct Keys<IndexPair> {
  static IndexPair make(std::int32_t i, std::int32_t j) { return {i, j}; }
  static std::size_t bucket(const IndexPair& p) { return static_cast<std::size_t>(p.first); }
};

template <class T>
class BucketSort : public ::testing::Test {};
using KeyTypes = ::testing::Types<std::int64_t, IndexPair>;
TYPED_TEST_SUITE(BucketSort, KeyTypes);

/// bucket_sort's result against std::sort's for v.
template <class T>
void expect_sorted_as_std_sort(std::vector<T> v, BucketSortScratch<T>& s) {
  std::vector<T> oracle = v;
  std::sort(oracle.begin(), oracle.end());
  bucket_sort(
      v, [](const T& x) { return Keys<T>::bucket(x); }, s);
  EXPECT_EQ(v, oracle);
}

TYPED_TEST(BucketSort, GivesTheSequenceOfStdSort) {
  using T = TypeParam;
  std::mt19937_64 rng(7);
  BucketSortScratch<T> scratch;  // reused: its buffers must not carry one call into the next
  for (int trial = 0; trial < 200; ++trial) {
    const std::int32_t particles = 1 + static_cast<std::int32_t>(rng() % 300);
    const std::size_t count = rng() % (6 * static_cast<std::size_t>(particles) + 1);
    std::vector<T> v;
    for (std::size_t k = 0; k < count; ++k) {
      const auto i = static_cast<std::int32_t>(rng() % static_cast<std::uint64_t>(particles));
      const auto j = i + 1 + static_cast<std::int32_t>(rng() % 1000);
      v.push_back(Keys<T>::make(i, j));
      if (rng() % 8 == 0) v.push_back(v.back());  // a repeat
    }
    expect_sorted_as_std_sort(v, scratch);
  }
}

TYPED_TEST(BucketSort, SortsALongBucketAndLeavesEmptyOnesEmpty) {
  using T = TypeParam;
  std::mt19937_64 rng(11);
  BucketSortScratch<T> scratch;
  std::vector<T> v;
  for (int k = 0; k < 500; ++k)  // particle 3: far more than 32 pairs; particles 0-2, 4-8: none
    v.push_back(Keys<T>::make(3, static_cast<std::int32_t>(rng() % 100000)));
  for (int k = 0; k < 33; ++k)  // particle 9: exactly one more than the insertion limit
    v.push_back(Keys<T>::make(9, 40 - k));
  std::shuffle(v.begin(), v.end(), rng);
  expect_sorted_as_std_sort(v, scratch);
}

TYPED_TEST(BucketSort, SortsNoneOneAndTwoValues) {
  using T = TypeParam;
  BucketSortScratch<T> scratch;
  expect_sorted_as_std_sort(std::vector<T>{}, scratch);
  expect_sorted_as_std_sort(std::vector<T>{Keys<T>::make(4, 9)}, scratch);
  expect_sorted_as_std_sort(std::vector<T>{Keys<T>::make(4, 9), Keys<T>::make(4, 5)}, scratch);
  expect_sorted_as_std_sort(std::vector<T>{Keys<T>::make(4, 9), Keys<T>::make(0, 5)}, scratch);
}

}  // namespace
}  // namespace shearjam
