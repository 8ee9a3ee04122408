// Snapshots in extended XYZ, the format OVITO reads: one frame per snapshot, every flowing and
// wall particle one line with its species, position (z = 0), orientation as a quaternion about z
// (OVITO's x y z w order), aspherical shape as semi-axes (a/2, b/2, b/2) and contact count.
#pragma once

#include <cmath>
#include <ostream>
#include <shearjam/core/state.hpp>

namespace shearjam {

template <class System>
void write_xyz_frame(std::ostream& out, const System& sys, const state_type& x, double t,
                     double strain) {
  const std::int32_t n = sys.particle_count();
  const std::int32_t nw = sys.wall_count();
  const double L = sys.boundary().length();
  double H = 0.0;
  if constexpr (System::has_walls) H = x[3 * n + 1];
  out << (n + nw) << "\n";
  out.precision(10);
  out << "Lattice=\"" << L << " 0 0 0 " << (H > 0 ? H : 1.0) << " 0 0 0 1\" "
      << "Properties=species:S:1:pos:R:3:orientation:R:4:aspherical_shape:R:3:contacts:I:1 "
      << "Time=" << t << " Strain=" << strain << " pbc=\"T F F\"\n";
  auto line = [&](const char* species, double px, double py, double theta, double a, double b,
                  int contacts) {
    const double xw = px - L * std::floor(px / L);
    out << species << " " << xw << " " << py << " 0 0 0 " << std::sin(0.5 * theta) << " "
        << std::cos(0.5 * theta) << " " << 0.5 * a << " " << 0.5 * b << " " << 0.5 * b << " "
        << contacts << "\n";
  };
  const auto& counts = sys.contact_counts();
  for (std::int32_t i = 0; i < n; ++i) {
    const auto& s = sys.particles().shape[i];
    line("P", x[3 * i], x[3 * i + 1], x[3 * i + 2], s.length(), s.width(),
         i < static_cast<std::int32_t>(counts.size()) ? counts[i] : 0);
  }
  for (std::int32_t w = 0; w < nw; ++w) {
    const auto p = sys.wall_pose(x, w);
    const auto& s = sys.wall_shape(w);
    line("W", p.centre.x(), p.centre.y(), p.theta, s.length(), s.width(), 0);
  }
}

}  // namespace shearjam
