// Which SIMD instruction set the hand-vectorised kernels run (the ellipse contact lanes,
// geometry/ellipse_pair_batch.hpp; the batched unit vectors, core/unit_batch.hpp). Each kernel is
// compiled once per instruction set from one source (under `#pragma GCC target` or
// [[gnu::target]]), so the build needs no -march flag and runs on any x86-64; the choice is made
// once at run time, the best the CPU has: AVX-512F, AVX2, else the x86-64 baseline SSE2; other
// compilers or CPUs get the scalar code. Every kernel gives the scalar code's results to the bit
// on every instruction set, and the tests run each one the CPU has (detail::lane_isa(want)).
#pragma once

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define SHEARJAM_LANES 1  // GCC's vector extensions on x86
#if !defined(__clang__)
#define SHEARJAM_LANES_TARGETS 1  // copies for AVX2 and AVX-512F under #pragma GCC target
#endif
#endif

namespace shearjam::detail {

enum class LaneIsa : int { scalar = 0, sse2 = 1, avx2 = 2, avx512 = 3 };

/// The instruction set of the lanes: the best the CPU runs at the first call; tests may set a
/// lower one (a higher one than the CPU has is refused: the setter returns the one in force).
inline LaneIsa& lane_isa_slot() {
  static LaneIsa isa = [] {
#if defined(SHEARJAM_LANES_TARGETS)
    if (__builtin_cpu_supports("avx512f")) return LaneIsa::avx512;
    if (__builtin_cpu_supports("avx2")) return LaneIsa::avx2;
#endif
#if defined(SHEARJAM_LANES)
    return LaneIsa::sse2;
#else
    return LaneIsa::scalar;
#endif
  }();
  return isa;
}
inline LaneIsa best_lane_isa() {
  static const LaneIsa best = lane_isa_slot();
  return best;
}
inline LaneIsa lane_isa() { return lane_isa_slot(); }
inline LaneIsa lane_isa(LaneIsa want) {
  const LaneIsa best = best_lane_isa();
  lane_isa_slot() = static_cast<int>(want) <= static_cast<int>(best) ? want : best;
  return lane_isa_slot();
}

// Each instruction set's lanes, for the kernels compiled once per set (a kernel's source is
// included in namespace lanes_sse2, lanes_avx2 and lanes_avx512 under the same #pragma GCC
// target): W doubles per group in V, their lane mask M, and the square root of each lane,
// sqrt_into(x, out) (correctly rounded on every set, as std::sqrt).
#if defined(SHEARJAM_LANES)
namespace lanes_sse2 {
namespace lanes {
constexpr int W = 4;  // each operation in two halves
typedef double V __attribute__((vector_size(8 * W)));
typedef long M __attribute__((vector_size(8 * W)));
typedef double V2 __attribute__((vector_size(16)));
[[gnu::always_inline]] inline void sqrt_into(const V& x, V& out) {
  for (int k = 0; k < W; k += 2) {
    const V2 r = _mm_sqrt_pd(V2{x[k], x[k + 1]});
    out[k] = r[0];
    out[k + 1] = r[1];
  }
}
}  // namespace lanes
}  // namespace lanes_sse2
#endif

#if defined(SHEARJAM_LANES_TARGETS)
#pragma GCC push_options
#pragma GCC target("avx2")
namespace lanes_avx2 {
namespace lanes {
constexpr int W = 4;
typedef double V __attribute__((vector_size(8 * W)));
typedef long M __attribute__((vector_size(8 * W)));
typedef double V4 __attribute__((vector_size(32)));
[[gnu::always_inline]] inline void sqrt_into(const V& x, V& out) {
  for (int k = 0; k < W; k += 4) {
    const V4 r = _mm256_sqrt_pd(V4{x[k], x[k + 1], x[k + 2], x[k + 3]});
    for (int l = 0; l < 4; ++l) out[k + l] = r[l];
  }
}
}  // namespace lanes
}  // namespace lanes_avx2
#pragma GCC pop_options
#endif

#if defined(SHEARJAM_LANES_TARGETS)
#pragma GCC push_options
#pragma GCC target("avx512f")
namespace lanes_avx512 {
namespace lanes {
constexpr int W = 8;
typedef double V __attribute__((vector_size(8 * W)));
typedef long M __attribute__((vector_size(8 * W)));
// (the masked form: the plain one starts from _mm512_undefined_pd, which GCC 12 flags as
// maybe uninitialised)
[[gnu::always_inline]] inline void sqrt_into(const V& x, V& out) {
  out = _mm512_mask_sqrt_pd(x, static_cast<__mmask8>(0xFF), x);
}
}  // namespace lanes
}  // namespace lanes_avx512
#pragma GCC pop_options
#endif

}  // namespace shearjam::detail
