// A contact overlap too deep to be physical: the sign of a time step above the explicit stability
// limit (a body overshoots into its neighbour, or the top wall tunnels into the packing) or of
// contacts far too soft for the load. Quasi-hard contacts (k / P >= 1e2) overlap by about
// P <a> / k, a few per cent of a width; an overlap of half the smaller width of the pair means the
// contact geometry no longer describes two touching bodies.
//
// check_overlap_depth(sim, fraction) is meant for output times: it costs one comparison of the
// last evaluation's largest overlap with fraction x (smallest width of any body); only when that
// screen fails does it walk the neighbour list to name the pair, and throws OverlapTooDeep when a
// pair's overlap delta = -signed distance exceeds fraction x min(b_i, b_j) (b the width, the
// minor axis 2 x semi-minor of an ellipse, the diameter of a disc; length units).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <shearjam/geometry/contact.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

namespace shearjam {

class OverlapTooDeep : public std::runtime_error {
 public:
  OverlapTooDeep(const std::string& what, long i, long j, double time, double overlap_fraction)
      : std::runtime_error(what), i_(i), j_(j), time_(time), fraction_(overlap_fraction) {}
  long first() const { return i_; }   // flowing particle
  long second() const { return j_; }  // flowing particle, or -1 - w for wall particle w
  double time() const { return time_; }
  double overlap_fraction() const { return fraction_; }  // delta / min(b_i, b_j)

 private:
  long i_, j_;
  double time_, fraction_;
};

/// Smallest width of any flowing or wall body of the system (length units).
template <class System>
double smallest_width(const System& sys) {
  double b = std::numeric_limits<double>::infinity();
  for (const auto& s : sys.particles().shape) b = std::min(b, s.width());
  if constexpr (System::has_walls)
    for (std::int32_t w = 0; w < sys.wall_count(); ++w) b = std::min(b, sys.wall_shape(w).width());
  return b;
}

/// Throws OverlapTooDeep naming the deepest pair whose overlap exceeds fraction x the smaller
/// width of the two, at the simulation's current state; needs sim.system().last_evaluation() to be
/// of that state (measure() evaluates it). `b_min`: smallest_width(sim.system()), cached by the
/// caller. `context` is appended to the message (e.g. the time step against t_c).
template <class Sim>
void check_overlap_depth(const Sim& sim, double fraction, double b_min,
                         const std::string& context = {}) {
  const auto& sys = sim.system();
  if (!(sys.last_evaluation().overlap_max > fraction * b_min)) return;  // the screen: no pair can
  const auto& x = sim.state();
  const auto& shapes = sys.particles().shape;
  const std::int32_t n = sys.particle_count();
  const double L = sys.boundary().length();
  long worst_i = -1, worst_j = -1;
  double worst = 0.0, worst_delta = 0.0, worst_width = 0.0;
  for (const auto& pair : sys.neighbours().pairs()) {
    const std::int32_t i = pair.i, j = pair.j;
    const Pose pose_i{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]};
    auto test = [&](const auto& shape_j, Pose pose_j, long id_j) {
      pose_j.centre.x() -= L * nearest_integer((pose_j.centre.x() - pose_i.centre.x()) / L);
      WarmStart warm = pair.warm;
      const ContactGeometry g = contact(shapes[i], pose_i, shape_j, pose_j, &warm);
      const double delta = -g.signed_distance;
      const double width = std::min(shapes[i].width(), shape_j.width());
      if (delta > fraction * width && delta / width > worst) {
        worst = delta / width;
        worst_i = i;
        worst_j = id_j;
        worst_delta = delta;
        worst_width = width;
      }
    };
    if (j < n) {
      test(shapes[j], Pose{Vec2{x[3 * j], x[3 * j + 1]}, x[3 * j + 2]}, j);
    } else if constexpr (Sim::system_type::has_walls) {
      test(sys.wall_shape(j - n), sys.wall_pose(x, j - n), -1 - (j - n));
    }
  }
  if (worst_i < 0) return;
  std::ostringstream s;
  s.precision(6);
  s << "overlap of particle " << worst_i << " and ";
  if (worst_j >= 0)
    s << "particle " << worst_j;
  else
    s << "wall particle " << (-1 - worst_j);
  s << " is " << worst_delta << " = " << worst << " x the smaller width " << worst_width
    << " (limit " << fraction << ") at t = " << sim.time()
    << ": time step too large or contacts too soft";
  if (!context.empty()) s << " (" << context << ")";
  throw OverlapTooDeep(s.str(), worst_i, worst_j, sim.time(), worst);
}

}  // namespace shearjam
