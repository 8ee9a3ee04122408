// The neighbour list's validity test, the hot part: the largest squared displacement of the
// flowing particles [b, e) since the build, less the affine shear field of strain dgamma,
//   max_i (x_i - rx_i - dgamma ry_i)^2 + (y_i - ry_i)^2,
// x the state (x, y, theta per particle, length units), rx and ry the build's centres.
//
// Every step of every variant runs it over all particles, so on x86-64 it takes two particles
// per SSE2 instruction (the state's stride of 3 is unpacked from two loads per pair of
// particles). The result is the scalar loop's to the bit: each particle's square is formed by
// the same operations in the same order, a max is exact whatever the grouping, and a NaN term is
// skipped in either (std::max(m, v) keeps m; maxpd(v, m) returns m when either is NaN), so it
// asks for no rebuild and the next evaluation's state check reports it.
//
// Oriented shapes whose pairs the list filters by their support functions add each particle's
// turn times its bounding radius R, max_i |d_i| + R_i |theta_i - rt_i| (max_support_displacement),
// in lanes of the instruction set in force (core/lane_isa.hpp): again the scalar loop's result to
// the bit, by the same argument.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <shearjam/core/lane_isa.hpp>
#include <shearjam/core/vec.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace shearjam {

/// The scalar form of the test, term by term (the reference of max_squared_displacement).
inline double max_squared_displacement_scalar(const double* x, const double* rx, const double* ry,
                                              double dgamma, std::int32_t b, std::int32_t e) {
  double m = 0.0;
  for (std::int32_t i = b; i < e; ++i) {
    const double dx = x[3 * i] - rx[i] - dgamma * ry[i], dy = x[3 * i + 1] - ry[i];
    m = std::max(m, dx * dx + dy * dy);
  }
  return m;
}

/// max over i in [b, e) of |displacement of i less the affine field|^2 (0 for an empty range).
inline double max_squared_displacement(const double* x, const double* rx, const double* ry,
                                       double dgamma, std::int32_t b, std::int32_t e) {
#if defined(__SSE2__)
  const __m128d g = _mm_set1_pd(dgamma);
  __m128d m0 = _mm_setzero_pd(), m1 = _mm_setzero_pd();  // two chains of maxpd
  std::int32_t i = b;
  auto two = [&](std::int32_t k) {
    const __m128d p = _mm_loadu_pd(x + 3 * k);      // x_k, y_k
    const __m128d q = _mm_loadu_pd(x + 3 * k + 3);  // x_k+1, y_k+1
    const __m128d xs = _mm_unpacklo_pd(p, q), ys = _mm_unpackhi_pd(p, q);
    const __m128d r = _mm_loadu_pd(rx + k), s = _mm_loadu_pd(ry + k);
    const __m128d dx = _mm_sub_pd(_mm_sub_pd(xs, r), _mm_mul_pd(g, s));
    const __m128d dy = _mm_sub_pd(ys, s);
    return _mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy));
  };
  for (; i + 4 <= e; i += 4) {
    m0 = _mm_max_pd(two(i), m0);
    m1 = _mm_max_pd(two(i + 2), m1);
  }
  if (i + 2 <= e) {
    m0 = _mm_max_pd(two(i), m0);
    i += 2;
  }
  m0 = _mm_max_pd(m1, m0);
  double lanes[2];
  _mm_storeu_pd(lanes, m0);
  return std::max(std::max(lanes[0], lanes[1]),
                  max_squared_displacement_scalar(x, rx, ry, dgamma, i, e));
#else
  return max_squared_displacement_scalar(x, rx, ry, dgamma, b, e);
#endif
}

/// The scalar form of the support-filtered test: max over i in [b, e) of
/// |x_i - rx_i - dgamma ry_i, y_i - ry_i| + R_i |theta_i - rt_i| (0 for an empty range).
inline double max_support_displacement_scalar(const double* x, const double* rx, const double* ry,
                                              const double* rt, const double* radius, double dgamma,
                                              std::int32_t b, std::int32_t e) {
  double m = 0.0;
  for (std::int32_t i = b; i < e; ++i) {
    const double dx = x[3 * i] - rx[i] - dgamma * ry[i], dy = x[3 * i + 1] - ry[i];
    m = std::max(m,
                 sqrt_nonnegative(dx * dx + dy * dy) + radius[i] * std::abs(x[3 * i + 2] - rt[i]));
  }
  return m;
}

namespace detail {
// The groups of lanes, once per instruction set (core/lane_isa.hpp).
#define SHEARJAM_LANES_KERNEL <shearjam/core/detail/support_displacement_lanes.ipp>
#include <shearjam/core/detail/each_lane_isa.ipp>
}  // namespace detail

/// max over i in [b, e) of |displacement of i less the affine field| + R_i |theta_i - rt_i|
/// (0 for an empty range): max_support_displacement_scalar's value to the bit.
inline double max_support_displacement(const double* x, const double* rx, const double* ry,
                                       const double* rt, const double* radius, double dgamma,
                                       std::int32_t b, std::int32_t e) {
  std::int32_t end = b;  // the particles [b, end) done in lanes
  double m = 0.0;
  switch (detail::lane_isa()) {
#if defined(SHEARJAM_LANES_TARGETS)
    case detail::LaneIsa::avx512:
      m = detail::lanes_avx512::max_support_displacement_groups(x, rx, ry, rt, radius, dgamma, b, e,
                                                                end);
      break;
    case detail::LaneIsa::avx2:
      m = detail::lanes_avx2::max_support_displacement_groups(x, rx, ry, rt, radius, dgamma, b, e,
                                                              end);
      break;
#endif
#if defined(SHEARJAM_LANES)
    case detail::LaneIsa::sse2:
      m = detail::lanes_sse2::max_support_displacement_groups(x, rx, ry, rt, radius, dgamma, b, e,
                                                              end);
      break;
#endif
    default:
      break;
  }
  return std::max(m, max_support_displacement_scalar(x, rx, ry, rt, radius, dgamma, end, e));
}

}  // namespace shearjam
