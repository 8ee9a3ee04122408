// unit(phi) of many angles at once (a host that loads the poses of all its bodies each step):
// the same bits as unit(), about 8x faster per angle with AVX-512 (1.0 against 7.8 ns on the
// project's VM; docs/performance.md, session 19). The branch-free body of unit(),
// detail::unit_in_range, is a loop GCC vectorises; the loop is compiled once per instruction set
// (core/lane_isa.hpp) and the run-time choice picks one. IEEE operations in the same order, no
// FMA (-ffp-contract=off), so every lane gives the scalar bits. Angles outside the inline range
// (|phi| > 1e5, inf, NaN) are then given libm's values, as unit() gives them.
#pragma once

#include <cmath>
#include <cstddef>
#include <shearjam/core/lane_isa.hpp>
#include <shearjam/core/vec.hpp>

namespace shearjam {

namespace detail {

[[gnu::always_inline]] inline void unit_loop(const double* __restrict phi, std::size_t n,
                                             double* __restrict c, double* __restrict s) {
  for (std::size_t k = 0; k < n; ++k) unit_in_range(phi[k], c[k], s[k]);
}
#if defined(SHEARJAM_LANES_TARGETS)
[[gnu::target("avx512f"), gnu::noinline]] inline void unit_loop_avx512(const double* __restrict phi,
                                                                       std::size_t n,
                                                                       double* __restrict c,
                                                                       double* __restrict s) {
  unit_loop(phi, n, c, s);
}
[[gnu::target("avx2"), gnu::noinline]] inline void unit_loop_avx2(const double* __restrict phi,
                                                                  std::size_t n,
                                                                  double* __restrict c,
                                                                  double* __restrict s) {
  unit_loop(phi, n, c, s);
}
#endif
/// The baseline instruction set (SSE2 on x86-64: two lanes).
[[gnu::noinline]] inline void unit_loop_baseline(const double* __restrict phi, std::size_t n,
                                                 double* __restrict c, double* __restrict s) {
  unit_loop(phi, n, c, s);
}

}  // namespace detail

/// (c[k], s[k]) = unit(phi[k]) for k < n, to the bit. phi must not overlap c or s.
inline void unit_batch(const double* phi, std::size_t n, double* c, double* s) {
  switch (detail::lane_isa()) {
#if defined(SHEARJAM_LANES_TARGETS)
    case detail::LaneIsa::avx512:
      detail::unit_loop_avx512(phi, n, c, s);
      break;
    case detail::LaneIsa::avx2:
      detail::unit_loop_avx2(phi, n, c, s);
      break;
#endif
    case detail::LaneIsa::scalar:
      for (std::size_t k = 0; k < n; ++k) {
        const Vec2 e = unit(phi[k]);
        c[k] = e.x();
        s[k] = e.y();
      }
      return;
    default:
      detail::unit_loop_baseline(phi, n, c, s);
  }
  for (std::size_t k = 0; k < n; ++k)
    if (!(std::abs(phi[k]) <= 1e5)) {  // unit()'s libm branch
      const Vec2 e = unit(phi[k]);
      c[k] = e.x();
      s[k] = e.y();
    }
}

}  // namespace shearjam
