// Ellipse with major-axis length a and minor-axis length b (semi-axes a/2, b/2).
//
// With psi = phi - theta the normal angle in the body frame, A = (a/2)^2, B = (b/2)^2:
//   h(phi)^2 = A cos^2 psi + B sin^2 psi = (A + B)/2 + (A - B)/2 cos 2psi
//   support point = Sigma n / h, Sigma = R diag(A, B) R^T
//   radius of curvature rho = h + h'' = det(Sigma) / h^3 = A B / h^3.
#pragma once

#include <policies/shape/shape_concept.hpp>

namespace shearjam {

struct Ellipse {
  static constexpr std::string_view name = "ellipse";
  static constexpr bool has_orientation = true;
  static constexpr bool has_smooth_support = true;

  double a = 1.0;  // major-axis length
  double b = 1.0;  // minor-axis length

  Ellipse() = default;
  Ellipse(double a_, double b_) : a(a_), b(b_) {}

  double length() const { return a; }
  double width() const { return b; }
  double area() const { return pi * a * b / 4.0; }
  double bounding_radius() const { return a / 2.0; }

  double support(const Vec2& n, double theta) const {
    const Vec2 e = unit(theta);  // the major axis, as a Pose holds it
    const double c = e.x(), s = e.y();
    const double nu = c * n.x() + s * n.y();   // n along the major axis
    const double nv = -s * n.x() + c * n.y();  // n along the minor axis
    return std::sqrt(0.25 * (a * a * nu * nu + b * b * nv * nv));
  }
  Vec2 support_point(const Vec2& n, double theta) const {
    const Vec2 e = unit(theta);  // the major axis, as a Pose holds it
    const double c = e.x(), s = e.y();
    const double nu = c * n.x() + s * n.y();
    const double nv = -s * n.x() + c * n.y();
    const double pu = 0.25 * a * a * nu, pv = 0.25 * b * b * nv;
    const double h = std::sqrt(pu * nu + pv * nv);
    return Vec2{c * pu - s * pv, s * pu + c * pv} / h;
  }
  SupportDerivatives support_derivatives(double phi, double theta) const {
    const double psi2 = 2.0 * (phi - theta);
    return derivatives_at_double_angle(std::cos(psi2), std::sin(psi2));
  }
  /// The same at the normal n = (cos phi, sin phi) of a body with unit axis e = (cos theta,
  /// sin theta), without trigonometry: psi = phi - theta has cos psi = n.e and sin psi = e x n,
  /// so cos 2 psi = cos^2 psi - sin^2 psi and sin 2 psi = 2 sin psi cos psi.
  SupportDerivatives support_derivatives_along(const Vec2& n, const Vec2& e) const {
    const double c = n.dot(e), s = cross(e, n);
    return derivatives_at_double_angle(c * c - s * s, 2.0 * s * c);
  }
  double radius_of_curvature(const Vec2& n, double theta) const {
    const double h = support(n, theta);
    return (a * a * b * b / 16.0) / (h * h * h);
  }
  static Vec2 orientation(double theta) { return unit(theta); }

 private:
  /// h, h', h'' from c2 = cos 2 psi and s2 = sin 2 psi: h^2 = g = (A + B)/2 + (A - B)/2 c2
  /// (A = a^2/4, B = b^2/4), g' = -(A - B) s2, g'' = -2 (A - B) c2, h' = g'/(2h),
  /// h'' = (g''/2 - h'^2)/h.
  SupportDerivatives derivatives_at_double_angle(double c2, double s2) const {
    const double A = 0.25 * a * a, B = 0.25 * b * b;
    const double g = 0.5 * (A + B) + 0.5 * (A - B) * c2;  // h^2
    const double g1 = -(A - B) * s2;
    const double g2 = -2.0 * (A - B) * c2;
    const double h = std::sqrt(g);
    const double h1 = 0.5 * g1 / h;
    const double h2 = (0.5 * g2 - h1 * h1) / h;
    return {h, h1, h2};
  }
};

static_assert(ShapePolicy<Ellipse>);

}  // namespace shearjam
