// The ellipse-ellipse one-evaluation warm path (CommonNormal<EllipseModel, EllipseModel>::try_warm,
// accept, polish, certified, then finish) on lanes::W pairs at once, in SIMD lanes; optionally
// with the separation certificate along the warm-start normal (separation_certificate.hpp), made
// from the first stage's values. Ellipse-disc jobs take the path of
// CommonNormal<DiscModel, EllipseModel>, reversed as contact.hpp reverses them
// (ellipse_pair_group).
//
// Included once per instruction set by geometry/ellipse_pair_batch.hpp (through
// core/detail/each_lane_isa.ipp): for the baseline (each
// 4-lane operation becomes two SSE2 operations), and under `#pragma GCC target("avx2")` (4 lanes,
// one AVX operation) and `("avx512f")` (8 lanes, one AVX-512 operation). Every lane performs the
// scalar code's IEEE operations in the scalar code's order: the project builds with
// -ffp-contract=off, so no multiply and add is fused into an FMA (avx512f makes FMA available),
// and sqrt and division are correctly rounded on every set; so an accepted lane's results are the
// scalar call's to the last bit. The scalar code's early exits become a lane mask `ok`: a lane
// that fails any of them (no warm start, one that |n|^2 puts more than 1e-8 from unit, f not
// concave, a step the a-posteriori bound does not prove, an uncertified optimum, a non-finite
// result) is left untouched and marked in left[], and the caller makes the scalar call for it,
// which then takes the same branches as it would have without the batch. The scalar code's
// branches that stay on the fast path (the warm normal renormalised, the second stage) are
// evaluated for the whole group when any lane takes them, and blended into the lanes that do.
//
// core/lane_isa.hpp provides namespace lanes (W: lanes per group, V: W doubles, M: their lane
// mask, sqrt_into(x, out)) for each instruction set. |x|, std::min and std::max are
// written out as macros, not functions: with the baseline instruction set a function returning V
// draws GCC's -Wpsabi note (a 32-byte vector return), though none is ever called out of line.
#define SHEARJAM_LANES_ABS(x) ((V)((M)(x)&0x7fffffffffffffffL))
#define SHEARJAM_LANES_MIN(a, b) ((b) < (a) ? (b) : (a))  // std::min(a, b)
#define SHEARJAM_LANES_MAX(a, b) ((a) < (b) ? (b) : (a))  // std::max(a, b)

/// True when no lane of m is set.
[[gnu::always_inline]] inline bool no_lane(const lanes::M& m) {
  long any = 0;
  for (int k = 0; k < lanes::W; ++k) any |= m[k];
  return any == 0;
}

/// One group of lanes::W pairs: left[k] = 1 for the lanes the caller must evaluate with the
/// scalar call, 0 for those whose results are written here. Full: every field of
/// ContactGeometry (as contact()); otherwise signed_distance, normal and contact_point of an
/// overlapping lane and *overlapping (as contact_if_overlapping, which fills the rest too).
/// Certified (not Full): first the separation certificate along each warm-start normal
/// (separation::excess, operation for operation), into excess[k] and apart[k] = warm valid and
/// excess > 0; a lane it proves apart is not solved (not overlapping, its warm start untouched,
/// left[k] = 0).
/// A job of an ellipse and a disc (ContactJob<Ellipse, Disc>, not Full) is solved as the scalar
/// call solves it (contact.hpp, contact_if_overlapping_reversed): the disc as body i, the
/// ellipse as body j, the warm-start normal negated, DiscModel's support (h = r, no derivatives,
/// bound4 {0, r}, min radius r / 1), and the normal negated again on the way out; its
/// certificate in the job's own order, as separation::excess(ellipse, disc) computes it.
template <bool Full, bool Certified, class Job>
[[gnu::always_inline]] inline void ellipse_pair_group(const Job* jobs, ContactGeometry* out,
                                                      bool* overlapping, unsigned char* left,
                                                      double* excess, bool* apart) {
  static_assert(!(Full && Certified));
  constexpr bool disc_j = std::is_same_v<Job, ContactJob<Ellipse, Disc>>;
  static_assert(!(Full && disc_j));
  using lanes::M;
  using lanes::V;
  constexpr int W = lanes::W;
  // ---- gather (EllipseModel's constructor: A = 0.25 a a, ha = 0.5 a; r = c_j - c_i)
  V len_i, wid_i, len_j, wid_j, cix, ciy, eix, eiy, cjx, cjy, ejx, ejy, wnx, wny;
  M valid;
  // unrolled, so that each lane's value is inserted into its vector in registers: GCC left a
  // version of this loop rolled, and the lanes then went through memory (eight scalar stores,
  // one vector load: a store-forwarding stall per vector; docs/performance.md, session 21)
#pragma GCC unroll 8
  for (int k = 0; k < W; ++k) {
    const Job& q = jobs[k];
    if constexpr (disc_j) {  // reversed: the disc is body i (a = b = its diameter)
      len_i[k] = q.sj->diameter;
      wid_i[k] = q.sj->diameter;
      len_j[k] = q.si->a;
      wid_j[k] = q.si->b;
      cix[k] = q.pose_j.centre.x();
      ciy[k] = q.pose_j.centre.y();
      eix[k] = q.pose_j.axis.x();
      eiy[k] = q.pose_j.axis.y();
      cjx[k] = q.pose_i->centre.x();
      cjy[k] = q.pose_i->centre.y();
      ejx[k] = q.pose_i->axis.x();
      ejy[k] = q.pose_i->axis.y();
      wnx[k] = -q.warm->nx;  // flip_warm: exact
      wny[k] = -q.warm->ny;
    } else {
      len_i[k] = q.si->a;
      wid_i[k] = q.si->b;
      len_j[k] = q.sj->a;
      wid_j[k] = q.sj->b;
      cix[k] = q.pose_i->centre.x();
      ciy[k] = q.pose_i->centre.y();
      eix[k] = q.pose_i->axis.x();
      eiy[k] = q.pose_i->axis.y();
      cjx[k] = q.pose_j.centre.x();
      cjy[k] = q.pose_j.centre.y();
      ejx[k] = q.pose_j.axis.x();
      ejy[k] = q.pose_j.axis.y();
      wnx[k] = q.warm->nx;
      wny[k] = q.warm->ny;
    }
    valid[k] = q.warm->valid ? -1 : 0;
  }
  // (0.5 a)^2 is 0.25 a a to the bit (scaling by a power of two is exact), one product fewer
  const V hai = 0.5 * len_i, hbi = 0.5 * wid_i, Ai = hai * hai, Bi = hbi * hbi;
  const V haj = 0.5 * len_j, hbj = 0.5 * wid_j, Aj = haj * haj, Bj = hbj * hbj;
  const V rx = cjx - cix, ry = cjy - ciy;

  V nx = wnx, ny = wny;

  // ---- one stage of try_warm at the normal (mx, my): EllipseModel::eval for both bodies, f and
  // its derivatives, the series-reversion step d, and accept() with EllipseModel::bound4
  constexpr double tol_angle = 1e-11, tol_s = 1e-13, tol_point = 1e-10, max_d = 1e-2;
  // 2 x as x + x (exact either way) here and below: the lanes are bound by their products
  // (docs/performance.md, session 22), and a sum takes the other pipes
  const V hi = SHEARJAM_LANES_MIN(hai, hbi), hj = SHEARJAM_LANES_MIN(haj, hbj);
  const V wi = hi + hi, wj = hj + hj;
  const V w = SHEARJAM_LANES_MIN(wi, wj);
  struct Support {
    V h, h1, h2, h3, inv, c, s, k, kcs, k2;  // kcs = k c s, k2 = k (c c - s s)
  };
  struct Stage {
    Support si, sj;
    V ndr, f, f1, f2, f3, d, e_f;
    M concave, accepted;
  };
  auto stage = [&](const V& mx, const V& my) __attribute__((always_inline)) {
    auto support = [&](const V& A, const V& B, const V& ex, const V& ey)
        __attribute__((always_inline)) {
      Support v;
      v.c = mx * ex + my * ey;  // n.e
      v.s = ex * my - ey * mx;  // e x n
      v.k = B - A;
      v.kcs = v.k * v.c * v.s;
      v.k2 = v.k * (v.c * v.c - v.s * v.s);
      const V kcs = v.kcs, k2 = v.k2;
      const V g = A * v.c * v.c + B * v.s * v.s;
      lanes::sqrt_into(g, v.h);
      const V ig = 1.0 / g;
      v.inv = v.h * ig;
      v.h1 = kcs * v.inv;
      v.h2 = (k2 - kcs * kcs * ig) * v.inv;
      v.h3 = -v.h1 * (4.0 + 3.0 * (v.h2 * v.inv));
      return v;
    };
    Stage st;
    if constexpr (disc_j) {  // DiscModel::eval: h = r, no derivatives
      st.si = Support{hai, V{}, V{}, V{}, V{}, V{}, V{}, V{}, V{}, V{}};
    } else {
      st.si = support(Ai, Bi, eix, eiy);
    }
    st.sj = support(Aj, Bj, ejx, ejy);
    const V ndr = mx * rx + my * ry, pdr = (-my) * rx + mx * ry;  // n.r, perp(n).r
    st.ndr = ndr;
    st.f = ndr - st.si.h - st.sj.h;
    st.f1 = pdr - st.si.h1 - st.sj.h1;
    st.f2 = -ndr - st.si.h2 - st.sj.h2;
    st.f3 = -pdr - st.si.h3 - st.sj.h3;
    st.concave = st.f2 < 0.0;
    const V q = 1.0 / st.f2, u = -st.f1 * q, cu = 0.5 * st.f3 * q * u;  // reversion_step
    const V d = u * (1.0 - cu * (1.0 - (cu + cu)));
    st.d = d;
    // accept(); rotate_by's Taylor branch needs |d| < 1e-2, so a step of exactly 1e-2 goes to
    // the scalar call as well
    const V D = SHEARJAM_LANES_ABS(d), Dt = D + tol_angle, T = Dt + Dt;
    struct Bound {
      V d4, rho;
      M finite;
    };
    auto bound4 = [&](const Support& v, const V& A, const V& B) __attribute__((always_inline)) {
      const V akT = SHEARJAM_LANES_ABS(v.k) * T;
      const V g1 = SHEARJAM_LANES_ABS(v.kcs + v.kcs), g2 = SHEARJAM_LANES_ABS(v.k2 + v.k2);
      const V eps = (g1 + akT) * T * (v.inv * v.inv);
      const V akT2 = akT + akT, G1 = g1 + akT2, G2 = g2 + (akT2 + akT2), G1s = G1 * G1;
      const V I = v.inv * (1.0 + eps), I2 = I * I;
      const V d4 = I * ((G2 + G2) + I2 * (0.75 * (G2 * G2) +
                                          G1s * (4.0 + I2 * (2.25 * G2 + 0.9375 * (G1s * I2)))));
      return Bound{d4, A * B * (I * I2), eps <= 0.5};  // eps > 1/2: no bound, the scalar rejects
    };
    // DiscModel::bound4: {0, r}
    const Bound bd_i = disc_j ? Bound{V{}, hai, M{} == 0} : bound4(st.si, Ai, Bi);
    const Bound bd_j = bound4(st.sj, Aj, Bj);
    const V M4 = SHEARJAM_LANES_ABS(ndr) + T * SHEARJAM_LANES_ABS(pdr) + bd_i.d4 + bd_j.d4;
    const V a3T = SHEARJAM_LANES_ABS(st.f3) * T, M4T = 0.5 * M4 * T * T;
    const V m = -(st.f2 + a3T + M4T);
    const V D3 = D * D * D * (1.0 / 6.0);
    const V P = SHEARJAM_LANES_ABS(st.f1 + st.f2 * d + 0.5 * st.f3 * d * d) + M4 * D3;
    const V M2 = -st.f2 + a3T + M4T;
    st.e_f = 0.25 * M4 * D3 * D + 0.5 * M2 * tol_angle * tol_angle;
    const V e_h = SHEARJAM_LANES_MAX(bd_i.d4, bd_j.d4) * D3 * (1.0 + 0.25 * D);
    st.accepted = st.concave & (D < max_d) & bd_i.finite & bd_j.finite & (m > 0.0) &
                  (P <= tol_angle * m) & (st.e_f <= tol_s * w) &
                  (SHEARJAM_LANES_MAX(bd_i.rho, bd_j.rho) * P <= (tol_point * w - e_h) * m);
    return st;
  };
  // (mx, my) made unit again by one Newton step on |n|^2 = 1 (detail::unit_newton_step)
  auto unit_newton_step = [](V & mx, V & my) __attribute__((always_inline)) {
    const V scale = 0.5 * (3.0 - (mx * mx + my * my));
    mx = scale * mx;
    my = scale * my;
  };
  // n turned by d (rotate_by's Taylor branch, |d| < 1e-2)
  auto rotate = [](V & mx, V & my, const V& d) __attribute__((always_inline)) {
    const V t2 = d * d, t4 = t2 * t2;
    const V s = d * ((1.0 - t2 * (1.0 / 6.0)) + t4 * (1.0 / 120.0));
    const V c = (1.0 - 0.5 * t2) + t4 * ((1.0 / 24.0) - t2 * (1.0 / 720.0));
    const V rx_ = c * mx - s * my, ry_ = s * mx + c * my;
    mx = rx_;
    my = ry_;
  };

  Stage st = stage(nx, ny);

  // ---- Certified: separation::excess along the warm-start normal, f(n) - margin (h_i + h_j),
  // from the first stage's f and support values h. The certificate's own support function is
  // 0.5 sqrt(a a c c + b b s s) and the stage's sqrt(A c c + B s s) with A = 0.25 a a, B = 0.25 b
  // b: the factors 0.25 and 0.5 are powers of two, so each product is 0.25 times the certificate's
  // to the bit and the square roots agree to the bit (while a a and b b are normal numbers, i.e.
  // axes above 1e-150; c c + s s = 1, so the larger term is never tiny); body j's c and s are the
  // certificate's negated, with the same squares. f = (n.r - h_i) - h_j is the certificate's first
  // term, operation for operation.
  M proven_apart{};
  if constexpr (Certified) {
    // an ellipse-disc job in its own order: (n.r - h_ellipse) - h_disc (the lanes' r and n are
    // both negated, so their n.r is the job's)
    const V e = disc_j ? ((st.ndr - st.sj.h) - st.si.h) - separation::margin * (st.sj.h + st.si.h)
                       : st.f - separation::margin * (st.si.h + st.sj.h);
    proven_apart = valid & (e > 0.0);
    for (int k = 0; k < W; ++k) {
      excess[k] = e[k];
      apart[k] = proven_apart[k] != 0;
    }
  }

  // lanes `to` take the stage evaluated at (mx, my) in place of the first
  auto take = [&](const M& to, const V& mx, const V& my, const Stage& from)
      __attribute__((always_inline)) {
    nx = to ? mx : nx;
    ny = to ? my : ny;
    for (auto [a, b] : {std::pair{&st.si, &from.si}, std::pair{&st.sj, &from.sj}}) {
      a->h = to ? b->h : a->h;
      a->h1 = to ? b->h1 : a->h1;
      a->h2 = to ? b->h2 : a->h2;
      a->h3 = to ? b->h3 : a->h3;
    }
    st.f = to ? from.f : st.f;
    st.f1 = to ? from.f1 : st.f1;
    st.f2 = to ? from.f2 : st.f2;
    st.f3 = to ? from.f3 : st.f3;
    st.d = to ? from.d : st.d;
    st.e_f = to ? from.e_f : st.e_f;
    st.concave = to ? from.concave : st.concave;
    st.accepted = to ? from.accepted : st.accepted;
  };

  // ---- try_warm: the stored normal as it is when |n|^2 = 1 to 1e-15; within 1e-8, made unit
  // again by unit_warm_normal's Newton step and evaluated there (the first stage's values went to
  // the certificate only); else the scalar call
  M ok;
  {
    const V sq = nx * nx + ny * ny, dev = SHEARJAM_LANES_ABS(sq - 1.0);
    const M unit = dev <= 1e-15;
    ok = valid & unit & ~proven_apart;
    const M renormalise = valid & ~unit & (dev <= 1e-8) & ~proven_apart;
    if (!no_lane(renormalise)) {
      V mx = nx, my = ny;
      unit_newton_step(mx, my);
      take(renormalise, mx, my, stage(mx, my));
      ok |= renormalise;
    }
  }
  // the second stage where the first step was not proven but is below 1e-2 and f concave
  const M second = ok & st.concave & ~st.accepted & (SHEARJAM_LANES_ABS(st.d) < max_d);
  ok &= st.accepted;
  if (!no_lane(second)) {
    V mx = nx, my = ny;
    rotate(mx, my, st.d);
    const Stage nd = stage(mx, my);
    const M accepted = nd.accepted;
    take(second, mx, my, nd);
    ok |= second & accepted;
  }
  if (no_lane(ok)) {
    for (int k = 0; k < W; ++k) {
      left[k] = !proven_apart[k];
      if constexpr (Certified) {
        if (proven_apart[k]) overlapping[k] = false;
      }
    }
    return;
  }
  Support& si = st.si;
  Support& sj = st.sj;
  V f = st.f;
  const V f1 = st.f1, f2 = st.f2, f3 = st.f3, d = st.d, e_f = st.e_f;

  // ---- polish: rotate n by d (Taylor) and move h, h' by the third-order Taylor series of h
  const V dd2 = 0.5 * d * d, dd3 = dd2 * d * (1.0 / 3.0);
  rotate(nx, ny, d);
  for (Support* v : {&si, &sj}) {
    v->h = v->h + (v->h1 * d + v->h2 * dd2 + v->h3 * dd3);
    v->h1 = v->h1 + (v->h2 * d + v->h3 * dd2);
  }
  f = f + (f1 * d + f2 * dd2 + f3 * dd3);

  // ---- certified: (f_err - f) den_i den_j <= (num_i den_j + num_j den_i)(1 - 1e-9)
  {
    // min_radius_num / min_radius_den: min(A, B) / max(ha, hb), a disc's r / 1
    const V di = disc_j ? V{} + 1.0 : SHEARJAM_LANES_MAX(hai, hbi);
    const V ni = disc_j ? hai : SHEARJAM_LANES_MIN(Ai, Bi);
    const V dj = SHEARJAM_LANES_MAX(haj, hbj);
    ok &= (e_f - f) * (di * dj) <= (ni * dj + SHEARJAM_LANES_MIN(Aj, Bj) * di) * (1.0 - 1e-9);
  }

  // ---- finish: the surface points h n + h' perp(n), their midpoint, the radii A B / h^3
  const V pix = (cix + si.h * nx) + si.h1 * (-ny), piy = (ciy + si.h * ny) + si.h1 * nx;
  const V pjx = (cjx - sj.h * nx) - sj.h1 * (-ny), pjy = (cjy - sj.h * ny) - sj.h1 * nx;
  const V cpx = 0.5 * (pix + pjx), cpy = 0.5 * (piy + pjy);
  ok &= ((f - f) == 0.0) & ((cpx - cpx) == 0.0) & ((cpy - cpy) == 0.0);  // finite
  // the warm start stored unit (WarmStart::store_unit)
  V wx = nx, wy = ny;
  unit_newton_step(wx, wy);
  V rad_i{}, rad_j{};
  if constexpr (Full) {
    rad_i = Ai * Bi / (si.h * si.h * si.h);
    rad_j = Aj * Bj / (sj.h * sj.h * sj.h);
  }
  for (int k = 0; k < W; ++k) {
    left[k] = !ok[k] && !proven_apart[k];
    if (!ok[k]) {
      if constexpr (Certified) {
        if (proven_apart[k]) overlapping[k] = false;
      }
      continue;
    }
    WarmStart& warm = *jobs[k].warm;
    const double sign = disc_j ? -1.0 : 1.0;  // flip_warm and swapped(): exact
    warm.nx = sign * wx[k];                   // WarmStart::store_unit(g.normal)
    warm.ny = sign * wy[k];
    warm.valid = true;
    warm.apart_until = WarmStart::nothing_cached;
    ContactGeometry& g = out[k];
    if constexpr (!Full) {
      overlapping[k] = f[k] < 0.0;
      if (!(f[k] < 0.0)) continue;
    }
    g.signed_distance = f[k];
    g.normal = Vec2{sign * nx[k], sign * ny[k]};
    g.contact_point = Vec2{cpx[k], cpy[k]};
    if constexpr (Full) {
      g.point_i = Vec2{pix[k], piy[k]};
      g.point_j = Vec2{pjx[k], pjy[k]};
      g.radius_i = rad_i[k];
      g.radius_j = rad_j[k];
    }
  }
}

/// The first count - count % W jobs, group by group: left[p] = 1 for each job p left to the
/// scalar call. Out of line, compiled for the instruction set of the including region.
template <bool Full, bool Certified, class Job>
[[gnu::noinline]] void ellipse_pair_groups(const Job* jobs, std::size_t count, ContactGeometry* out,
                                           bool* overlapping, unsigned char* left, double* excess,
                                           bool* apart) {
  for (std::size_t p = 0; p + lanes::W <= count; p += lanes::W)
    ellipse_pair_group<Full, Certified>(jobs + p, out + p, overlapping ? overlapping + p : nullptr,
                                        left + p, Certified ? excess + p : nullptr,
                                        Certified ? apart + p : nullptr);
}

#undef SHEARJAM_LANES_ABS
#undef SHEARJAM_LANES_MIN
#undef SHEARJAM_LANES_MAX
