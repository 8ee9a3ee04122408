// max_support_displacement (core/max_displacement.hpp) over the whole groups of lanes::W
// particles in [b, e): returns their largest term and sets end to the first particle after them.
// Included once per instruction set in the namespaces lanes_* of core/lane_isa.hpp. Each lane
// forms its term by the scalar form's operations in its order, and keeps (m < u) ? u : m, which
// is std::max(m, u)'s choice, NaN included; so the maximum is the scalar loop's to the bit.
[[gnu::noinline]] inline double max_support_displacement_groups(const double* x, const double* rx,
                                                                const double* ry, const double* rt,
                                                                const double* radius, double dgamma,
                                                                std::int32_t b, std::int32_t e,
                                                                std::int32_t& end) {
  using lanes::M;
  using lanes::V;
  constexpr int W = lanes::W;
  V m{};
  std::int32_t i = b;
  for (; i + W <= e; i += W) {
    V px, py, pt, r, s, t, R;
#pragma GCC unroll 16  // lane k written with a constant k: in registers, not through the stack
    for (int k = 0; k < W; ++k) {
      px[k] = x[3 * (i + k)];
      py[k] = x[3 * (i + k) + 1];
      pt[k] = x[3 * (i + k) + 2];
      r[k] = rx[i + k];
      s[k] = ry[i + k];
      t[k] = rt[i + k];
      R[k] = radius[i + k];
    }
    const V dx = px - r - dgamma * s, dy = py - s;
    const V turn = (V)((M)(pt - t) & 0x7fffffffffffffffL);  // |theta - rt|
    V d;
    lanes::sqrt_into(dx * dx + dy * dy, d);
    const V u = d + R * turn;
    m = (m < u) ? u : m;
  }
  end = i;
  double out = 0.0;
  for (int k = 0; k < W; ++k) out = std::max(out, m[k]);
  return out;
}
