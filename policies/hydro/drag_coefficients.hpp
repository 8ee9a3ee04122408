// Chwang & Wu drag coefficients of an elongated body of aspect ratio alpha = a / b >= 1.
//
// Paper SI, "viscous drag" (Chwang & Wu, J. Fluid Mech. 67, 787 (1975), prolate spheroid), with
// e = sqrt(1 - alpha^-2) the eccentricity and L = ln((1+e)/(1-e)) = 2 atanh(e):
//   c_fa = (8/3) e^3 [-2e + (1+e^2) L]^-1            translation along the major axis
//   c_fb = (16/3) e^3 [2e + (3e^2-1) L]^-1           translation across it
//   c_Ma = c_fa,  c_Mb = c_fa / (1-e^2)              coupling of the body to the fluid vorticity
//   c_Mr = 4 e^3 (2-e^2) / (3(1-e^2)) [-2e + (1+e^2) L]^-1   rotation
// Since 1 - e^2 = alpha^-2 exactly, c_Mb = alpha^2 c_fa and c_Mr = (c_Ma + c_Mb)/2 =
// (1 + alpha^2)/2 c_fa; they are computed in this form, so both identities (which make a free
// particle follow Jeffery's orbit exactly) hold to rounding. All coefficients are 1 at e = 0 (a
// disc) and dimensionless; the lengths enter through the prefactors in stokes_drag.hpp.
//
// Evaluation. As printed, c_fa and c_fb are 0/0 at e = 0: the brackets are O(e^3) differences of
// O(e) terms, so they lose ~ -log10(e^2) digits near alpha = 1. With x = e^2 and the series
// L = 2 sum_k e^(2k+1)/(2k+1) the brackets are, term by term (no cancellation left),
//   -2e + (1+e^2) L = (8/3) e^3 sum_m 3(m+1) / ((2m+1)(2m+3)) x^m
//   2e + (3e^2-1) L = (16/3) e^3 sum_m 3(m+2) / (2(2m+1)(2m+3)) x^m,
// so c_fa = 1 / S_a(x), c_fb = 1 / S_b(x) with positive-term series S_a = 1 + (2/5) x + ...,
// S_b = 1 + (3/10) x + ... . Below x = kSeriesMaxX (e = 0.25, alpha = 1.0328) the series is
// summed with kSeriesTerms terms (truncation < 1e-18 relative); above it the closed form is used,
// whose cancellation there costs at most a factor ~ 12 in rounding (~1e-15). x is formed as
// (alpha-1)(alpha+1)/alpha^2 (no 1 - 1/alpha^2 cancellation) and L = 2 [log1p(e) + ln(alpha)],
// from (1+e)/(1-e) = (1+e)^2 alpha^2: no 1 - e for alpha -> infinity either.
#pragma once

#include <cassert>
#include <cmath>

namespace shearjam {

/// Dimensionless drag coefficients (all 1 for a disc). See the block above for the formulas.
struct DragCoefficients {
  double fa = 1.0;  // translation along the major axis
  double fb = 1.0;  // translation across the major axis
  double Ma = 1.0;  // vorticity coupling, weight of e_x^2
  double Mb = 1.0;  // vorticity coupling, weight of e_y^2
  double Mr = 1.0;  // rotation
};

namespace detail {

/// The series is used for x = e^2 <= kSeriesMaxX.
inline constexpr double kSeriesMaxX = 0.0625;
inline constexpr int kSeriesTerms = 15;

/// 1 / S_a(x) and 1 / S_b(x) by Horner's rule (all terms positive).
struct TranslationCoefficients {
  double fa, fb;
};

inline TranslationCoefficients translation_coefficients_series(double x) {
  double sa = 0.0, sb = 0.0;
  for (int m = kSeriesTerms - 1; m >= 0; --m) {
    const double den = double(2 * m + 1) * double(2 * m + 3);
    sa = sa * x + 3.0 * (m + 1) / den;
    sb = sb * x + 3.0 * (m + 2) / (2.0 * den);
  }
  return {1.0 / sa, 1.0 / sb};
}

/// The printed closed forms; accurate for x well above 0 (see the header comment).
inline TranslationCoefficients translation_coefficients_closed(double alpha, double x) {
  const double e = std::sqrt(x);
  const double L = 2.0 * (std::log1p(e) + std::log(alpha));
  const double e3 = e * x;
  return {(8.0 / 3.0) * e3 / (-2.0 * e + (1.0 + x) * L),
          (16.0 / 3.0) * e3 / (2.0 * e + (3.0 * x - 1.0) * L)};
}

}  // namespace detail

/// Chwang & Wu coefficients for aspect ratio alpha = a / b >= 1 (1e-15-ish relative accuracy on
/// [1, 20], exactly 1 at alpha = 1).
inline DragCoefficients drag_coefficients(double alpha) {
  assert(alpha >= 1.0);
  const double x = (alpha - 1.0) * (alpha + 1.0) / (alpha * alpha);  // e^2
  const detail::TranslationCoefficients t = x <= detail::kSeriesMaxX
                                                ? detail::translation_coefficients_series(x)
                                                : detail::translation_coefficients_closed(alpha, x);
  const double alpha2 = alpha * alpha;
  return {t.fa, t.fb, t.fa, alpha2 * t.fa, 0.5 * (1.0 + alpha2) * t.fa};
}

}  // namespace shearjam
