// bucket_sort: std::sort's result for values whose order begins with a small integer, such as
// pairs (i, j) of particles sorted by i, then j: one counting pass over the buckets i, then each
// bucket (a particle's few pairs) sorted by insertion. O(n + buckets) where std::sort is
// O(n log n) with a mispredicted branch per comparison (the implicit stepper's contact sets:
// docs/performance.md, session 20).
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace shearjam {

/// What bucket_sort keeps between calls (its buffers grow once).
template <class T>
struct BucketSortScratch {
  std::vector<std::size_t> start;  // where each bucket begins in out
  std::vector<T> out;
};

/// Sorts v ascending by operator< (std::sort's result: equal values are interchangeable), given
/// bucket(x) >= 0 that never decreases along that order (x < y implies bucket(x) <= bucket(y));
/// the buckets run up to the largest bucket(x) (a particle index: as many as the particles).
/// A bucket of more than 32 values is sorted by std::sort.
template <class T, class Bucket>
void bucket_sort(std::vector<T>& v, Bucket&& bucket, BucketSortScratch<T>& scratch) {
  const std::size_t n = v.size();
  if (n < 2) return;
  std::vector<std::size_t>& start = scratch.start;
  start.assign(1, 0);  // start[b + 1]: the count of bucket b, grown to the largest bucket
  for (const T& x : v) {
    const auto b = static_cast<std::size_t>(bucket(x));
    if (b + 1 >= start.size()) start.resize(b + 2, 0);
    ++start[b + 1];
  }
  const std::size_t buckets = start.size() - 1;
  for (std::size_t b = 0; b < buckets; ++b) start[b + 1] += start[b];
  scratch.out.resize(n);
  T* const out = scratch.out.data();
  for (const T& x : v) out[start[static_cast<std::size_t>(bucket(x))]++] = x;  // to bucket ends
  // start[b] is now where bucket b ends (bucket b + 1 begins): each bucket sorted in place
  std::size_t first = 0;
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t last = start[b];
    if (last - first > 32) {
      std::sort(out + first, out + last);
    } else {
      for (std::size_t k = first + 1; k < last; ++k) {
        const T x = out[k];
        std::size_t q = k;
        for (; q > first && x < out[q - 1]; --q) out[q] = out[q - 1];
        out[q] = x;
      }
    }
    first = last;
  }
  v.swap(scratch.out);
}

}  // namespace shearjam
