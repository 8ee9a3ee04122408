// An odeint algebra that splits the element-wise state updates of a stepper (x <- x + dt dxdt and
// the like) over the system's threads, element ranges contiguous in the state.
//
// Each element is computed by the same operation from the same operands whatever the split, so
// the result is bit-identical to odeint's range_algebra for any number of threads. Below
// parallel_threshold elements, or with no runner set, it is range_algebra. The runner is the
// system's: FixedStepping sets it before each step from a system that has one
// (`run_state_ranges(count, f)` calling f(begin, end) on contiguous ranges; OverdampedSystem's
// uses the force field's worker pool), so the thread that computed a particle's velocity also
// moves it and its cache lines need not cross cores between the right-hand side and the update.
#pragma once

#include <boost/numeric/odeint/algebra/range_algebra.hpp>
#include <cstddef>
#include <functional>

namespace shearjam {

struct ParallelRangeAlgebra {
  /// runner(count, job): job(begin, end) over ranges covering [0, count); empty: serial.
  std::function<void(std::size_t, const std::function<void(std::size_t, std::size_t)>&)> runner;
  static constexpr std::size_t parallel_threshold = 3 * 4096;

  template <class Op, class... S>
  void for_each(Op op, S&... s) const {
    const std::size_t n = first_size(s...);
    auto job = [&](std::size_t b, std::size_t e) {
      for (std::size_t k = b; k < e; ++k) op(s[k]...);
    };
    if (!runner || n < parallel_threshold)
      job(0, n);
    else
      runner(n, std::cref(job));  // a reference_wrapper: the std::function does not allocate
  }
  // odeint's algebra interface (for_each1 .. for_each8).
  template <class S1, class Op>
  void for_each1(S1& s1, Op op) const {
    for_each(op, s1);
  }
  template <class S1, class S2, class Op>
  void for_each2(S1& s1, S2& s2, Op op) const {
    for_each(op, s1, s2);
  }
  template <class S1, class S2, class S3, class Op>
  void for_each3(S1& s1, S2& s2, S3& s3, Op op) const {
    for_each(op, s1, s2, s3);
  }
  template <class S1, class S2, class S3, class S4, class Op>
  void for_each4(S1& s1, S2& s2, S3& s3, S4& s4, Op op) const {
    for_each(op, s1, s2, s3, s4);
  }
  template <class S1, class S2, class S3, class S4, class S5, class Op>
  void for_each5(S1& s1, S2& s2, S3& s3, S4& s4, S5& s5, Op op) const {
    for_each(op, s1, s2, s3, s4, s5);
  }
  template <class S1, class S2, class S3, class S4, class S5, class S6, class Op>
  void for_each6(S1& s1, S2& s2, S3& s3, S4& s4, S5& s5, S6& s6, Op op) const {
    for_each(op, s1, s2, s3, s4, s5, s6);
  }
  /// The largest |x_k| (odeint's norm_inf; exact, so serial is as good as any split).
  template <class S>
  static auto norm_inf(const S& s) {
    return boost::numeric::odeint::range_algebra::norm_inf(s);
  }

 private:
  template <class S1, class... S>
  static std::size_t first_size(const S1& s1, const S&...) {
    return s1.size();
  }
};

}  // namespace shearjam
