// The observables of the paper's figures, measured from a simulation's current state.
//
//   strain           (x_top - x_top at the origin) / H  (walls); gammadot t (unbounded)
//   shear_rate       gammadot of the current right-hand side
//   pressure_top     F_y(particles on top wall) / L        (> 0 when the particles push it up)
//   pressure_bottom  -F_y(particles on bottom wall) / L    (> 0 when they push it down)
//   phi              (flowing area + the half of each wall particle inside) / (L H)
//   Z                contacts per flowing particle, (2 N_flowing-flowing + N_flowing-wall) / N:
//                    a contact with a wall particle counts once, for the flowing particle
//   theta_deg        director of Q (over the centre band) as an angle from y-hat, positive
//                    towards +x, in (-90, 90]; about +60 in forward steady shear at alpha = 3
//   theta_mean_deg   mean over the centre band of each particle's angle from y-hat (same sign
//                    convention, axis taken in the upper half plane)
//   S2               sqrt(Q_xx^2 + Q_xy^2), Q = <2 e e^T - I> over the centre band
//   max/mean_overlap overlap over the mean width <b> (max, and mean over contacts)
// The centre band excludes wall_band mean particle sizes sqrt(<ab>) next to each wall's line;
// if it holds no particle, all flowing particles are used.
#pragma once

#include <cmath>
#include <shearjam/core/vec.hpp>
#include <shearjam/overdamped_system.hpp>
#include <string>
#include <vector>

namespace shearjam {

struct Observables {
  double t = 0.0;
  double strain = 0.0;
  double shear_rate = 0.0;
  double sigma = 0.0;
  double pressure_top = 0.0;
  double pressure_bottom = 0.0;
  double phi = 0.0;
  double Z = 0.0;
  double theta_deg = 0.0;
  double theta_mean_deg = 0.0;
  double S2 = 0.0;
  double max_overlap = 0.0;
  double mean_overlap = 0.0;
  double dt = 0.0;

  static std::vector<std::string> columns() {
    return {"t", "strain",    "shear_rate",     "sigma", "pressure_top", "pressure_bottom", "phi",
            "Z", "theta_deg", "theta_mean_deg", "S2",    "max_overlap",  "mean_overlap",    "dt"};
  }
  std::vector<double> values() const {
    return {t, strain,    shear_rate,     sigma, pressure_top, pressure_bottom, phi,
            Z, theta_deg, theta_mean_deg, S2,    max_overlap,  mean_overlap,    dt};
  }
};

struct ObservableSettings {
  double wall_band = 5.0;     // excluded band next to each wall, in mean particle sizes sqrt(<ab>)
  double x_top_origin = 0.0;  // top wall x at zero strain
};

/// Angle of an axis direction (defined up to sign) from y-hat, positive towards +x, in (-90, 90].
inline double axis_angle_from_y_deg(double theta) {
  double ex = std::cos(theta), ey = std::sin(theta);
  if (ey < 0.0 || (ey == 0.0 && ex < 0.0)) {
    ex = -ex;
    ey = -ey;
  }
  double deg = std::atan2(ex, ey) * 180.0 / pi;
  return deg <= -90.0 ? deg + 180.0 : deg;
}

template <class Sim>
Observables measure(Sim& sim, const ObservableSettings& settings) {
  using system_type = typename Sim::system_type;
  const EvaluationRecord& rec = sim.evaluate_now();
  const auto& sys = sim.system();
  const auto& x = sim.state();
  const auto& particles = sys.particles();
  const std::int32_t n = sys.particle_count();
  Observables o;
  o.t = sim.time();
  o.shear_rate = rec.shear_rate;
  o.sigma = sys.driving().control == Control::stress ? sys.driving().sigma : 0.0;
  o.dt = sim.stepping().last_dt();
  const double L = sys.boundary().length();
  double height = 0.0;
  if constexpr (system_type::has_walls) {
    height = x[3 * n + 1];
    o.strain = (x[3 * n] - settings.x_top_origin) / height;
    o.pressure_top = rec.force_top.y() / L + 0.0;  // + 0.0: never write -0
    o.pressure_bottom = -rec.force_bottom.y() / L + 0.0;
    o.phi = (particles.total_area() + sys.boundary().area_inside()) / (L * height);
  } else {
    o.strain = rec.shear_rate * sim.time();
  }
  const long contacts = rec.contacts_flowing + rec.contacts_wall;
  o.Z = n > 0 ? (2.0 * rec.contacts_flowing + rec.contacts_wall) / n : 0.0;
  double mean_ab = 0.0, mean_b = 0.0;
  for (const auto& s : particles.shape) {
    mean_ab += s.length() * s.width();
    mean_b += s.width();
  }
  if (n > 0) {
    mean_ab /= n;
    mean_b /= n;
  }
  o.max_overlap = mean_b > 0.0 ? rec.overlap_max / mean_b : 0.0;
  o.mean_overlap = contacts > 0 && mean_b > 0.0 ? rec.overlap_sum / contacts / mean_b : 0.0;

  // Orientation over the centre band.
  const double band = settings.wall_band * std::sqrt(mean_ab);
  auto in_band = [&](std::int32_t i) {
    if constexpr (!system_type::has_walls) return true;
    const double y = x[3 * i + 1];
    return y >= band && y <= height - band;
  };
  long count = 0;
  for (std::int32_t i = 0; i < n; ++i) count += in_band(i) ? 1 : 0;
  const bool all = count == 0;
  double qxx = 0.0, qxy = 0.0, angle_sum = 0.0;
  long used = 0;
  for (std::int32_t i = 0; i < n; ++i) {
    if (!all && !in_band(i)) continue;
    const double th = x[3 * i + 2];
    qxx += std::cos(2.0 * th);
    qxy += std::sin(2.0 * th);
    angle_sum += axis_angle_from_y_deg(th);
    ++used;
  }
  if (used > 0) {
    qxx /= used;
    qxy /= used;
    o.S2 = std::sqrt(qxx * qxx + qxy * qxy);
    o.theta_mean_deg = angle_sum / used;
    // Director angle from x is psi = atan2(qxy, qxx) / 2.
    o.theta_deg = o.S2 > 0.0 ? axis_angle_from_y_deg(0.5 * std::atan2(qxy, qxx)) : 0.0;
  }
  return o;
}

}  // namespace shearjam
