// Brute-force reference for the signed distance and common normal of two convex, centrally
// symmetric shapes, independent of the library's solvers and of the shapes' support functions.
//
//   s = max_phi [ n(phi).r - h_i(phi) - h_j(phi) ],   r = c_j - c_i
//
// evaluated in long double with its own support functions (disc d/2; ellipse
// sqrt(A cos^2 psi + B sin^2 psi), A = a^2/4, B = b^2/4; spherocylinder (a-b)/2 |cos psi| + b/2,
// psi = phi - theta), by dense uniform sampling of phi (the count grows with the aspect ratios) and
// golden-section refinement of every sampled local maximum. unique is false when another local
// maximum comes within a tiny tolerance (1e-10 of the smaller width) of the global one at a
// distinct angle, i.e. when the common normal is not unique.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <policies/shape/spherocylinder.hpp>
#include <shearjam/core/vec.hpp>
#include <vector>

namespace shearjam::testing {

struct OracleResult {
  double signed_distance = 0.0;
  double normal_angle = 0.0;  // in (-pi, pi]
  bool unique = true;
};

namespace oracle_detail {

using ld = long double;
inline constexpr ld kPi = 3.141592653589793238462643383279502884L;

// Support function given c = cos psi, s = sin psi (psi = phi - theta, the body-frame angle).
template <class T>
T support(const Disc& d, T, T) {
  return T(0.5) * static_cast<T>(d.diameter);
}
template <class T>
T support(const Ellipse& e, T c, T s) {
  const T A = T(0.25) * static_cast<T>(e.a) * static_cast<T>(e.a);
  const T B = T(0.25) * static_cast<T>(e.b) * static_cast<T>(e.b);
  return std::sqrt(A * c * c + B * s * s);
}
template <class T>
T support(const Spherocylinder& sc, T c, T) {
  const T a = sc.a, b = sc.b;
  return T(0.5) * (a - b) * std::fabs(c) + T(0.5) * b;
}

/// cos and sin of 2 pi k / n, k < n (cached per n).
inline const std::vector<double>& angle_table(int n) {
  thread_local std::map<int, std::vector<double>> tables;
  std::vector<double>& table = tables[n];
  if (table.empty()) {
    table.resize(2 * static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      const ld phi = 2.0L * kPi * k / n;
      table[2 * k] = static_cast<double>(std::cos(phi));
      table[2 * k + 1] = static_cast<double>(std::sin(phi));
    }
  }
  return table;
}

inline ld aspect(const Disc&) { return 1.0L; }
inline ld aspect(const Ellipse& e) { return static_cast<ld>(e.a) / static_cast<ld>(e.b); }
inline ld aspect(const Spherocylinder& s) { return static_cast<ld>(s.a) / static_cast<ld>(s.b); }
inline ld width(const Disc& d) { return d.diameter; }
inline ld width(const Ellipse& e) { return e.b; }
inline ld width(const Spherocylinder& s) { return s.b; }

}  // namespace oracle_detail

template <class SI, class SJ>
OracleResult oracle_contact(const SI& si, const Pose& pi, const SJ& sj, const Pose& pj,
                            int samples = 1024) {
  using namespace oracle_detail;
  const ld rx = static_cast<ld>(pj.centre.x()) - static_cast<ld>(pi.centre.x());
  const ld ry = static_cast<ld>(pj.centre.y()) - static_cast<ld>(pi.centre.y());
  const ld ti = pi.theta, tj = pj.theta;
  const ld cti = std::cos(ti), sti = std::sin(ti), ctj = std::cos(tj), stj = std::sin(tj);
  // f in long double; cos(phi - theta) = cos phi cos theta + sin phi sin theta
  auto f_at = [&](ld phi) {
    const ld c = std::cos(phi), s = std::sin(phi);
    return c * rx + s * ry - support(si, c * cti + s * sti, s * cti - c * sti) -
           support(sj, c * ctj + s * stj, s * ctj - c * stj);
  };

  // Dense sampling (in double: only used to locate the maxima, each refined in long double).
  // Features of f have a width ~ b/a in phi, so the count grows with the aspect ratio.
  const ld alpha = std::max(aspect(si), aspect(sj));
  const int n = samples * static_cast<int>(std::ceil(std::max<ld>(1.0L, alpha / 2.0L)));
  const ld d = 2.0L * kPi / n;
  std::vector<double> f(n);
  {
    const std::vector<double>& cs = angle_table(n);
    const double x = static_cast<double>(rx), y = static_cast<double>(ry);
    const double ci = std::cos(pi.theta), s_i = std::sin(pi.theta);
    const double cj = std::cos(pj.theta), s_j = std::sin(pj.theta);
    for (int k = 0; k < n; ++k) {
      const double c = cs[2 * k], s = cs[2 * k + 1];
      f[k] = c * x + s * y - support(si, c * ci + s * s_i, s * ci - c * s_i) -
             support(sj, c * cj + s * s_j, s * cj - c * s_j);
    }
  }

  struct Max {
    ld phi, f;
  };
  std::vector<Max> maxima;
  std::vector<int> candidates;
  for (int k = 0; k < n; ++k) {
    const double fp = f[(k + n - 1) % n], fk = f[k], fn = f[(k + 1) % n];
    if (fk > fp && fk >= fn) candidates.push_back(k);
  }
  // Refine the best sampled candidates first. |f'| <= |r| + a_i/2 + a_j/2 (Lipschitz), so a
  // maximum within d of sample k exceeds f[k] by at most lip * d: a candidate whose bound stays
  // below the best refined maximum minus the tie tolerance cannot matter and is skipped.
  std::sort(candidates.begin(), candidates.end(), [&](int x, int y) { return f[x] > f[y]; });
  const ld lip = std::sqrt(rx * rx + ry * ry) +
                 0.5L * (static_cast<ld>(si.length()) + static_cast<ld>(sj.length()));
  const ld tol = 1e-10L * std::min(width(si), width(sj));
  const ld g = (std::sqrt(5.0L) - 1.0L) / 2.0L;
  for (const int k : candidates) {
    if (!maxima.empty()) {
      ld top = maxima.front().f;
      for (const Max& m : maxima) top = std::max(top, m.f);
      if (f[k] + lip * d < top - 2.0L * tol) continue;
    }
    // golden section on [phi_{k-1}, phi_{k+1}]
    ld a = (k - 1) * d, b = (k + 1) * d;
    ld x1 = b - g * (b - a), x2 = a + g * (b - a);
    ld f1 = f_at(x1), f2 = f_at(x2);
    for (int it = 0; it < 200 && b - a > 1e-13L; ++it) {
      if (f1 < f2) {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = f_at(x2);
      } else {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = f_at(x1);
      }
    }
    const ld x = 0.5L * (a + b);
    maxima.push_back({x, std::max({f_at(x), f1, f2})});
  }

  OracleResult out;
  if (maxima.empty()) {
    // flat f (concentric discs): every direction is a common normal
    const int k = static_cast<int>(std::max_element(f.begin(), f.end()) - f.begin());
    out.signed_distance = static_cast<double>(f_at(k * d));
    out.normal_angle = static_cast<double>(std::remainder(k * d, 2.0L * kPi));
    out.unique = false;
    return out;
  }
  const Max best = *std::max_element(maxima.begin(), maxima.end(),
                                     [](const Max& x, const Max& y) { return x.f < y.f; });
  out.signed_distance = static_cast<double>(best.f);
  ld angle = std::remainder(best.phi, 2.0L * kPi);
  out.normal_angle = static_cast<double>(angle);
  for (const Max& m : maxima) {
    const ld dphi = std::fabs(std::remainder(m.phi - best.phi, 2.0L * kPi));
    if (dphi > 1e-6L && m.f >= best.f - tol) out.unique = false;
  }
  return out;
}

}  // namespace shearjam::testing
