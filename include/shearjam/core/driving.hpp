// How the walls are driven; chosen at run time and changeable between integration segments.
//
//   rate      imposed shear rate gammadot (top wall velocity gammadot H, H fixed)
//   pressure  imposed shear rate and imposed normal stress P_ext on the top wall, H free:
//             zeta_H dH/dt = F_contact,y(top) - P_ext L
//   stress    imposed shear stress sigma on the top wall at fixed H, bottom wall fixed; gammadot
//             follows from the top wall's force balance at every right-hand-side evaluation,
//             sigma L + F_contact,x(top) - eta_f gammadot L = 0 (docs/model.md)
// Units: stresses are forces per unit length (2D), shear rate 1 / time.
#pragma once

#include <string>
#include <string_view>

namespace shearjam {

enum class Control { rate, pressure, stress };

inline std::string_view to_string(Control c) {
  switch (c) {
    case Control::rate:
      return "rate";
    case Control::pressure:
      return "pressure";
    case Control::stress:
      return "stress";
  }
  return "?";
}

struct Driving {
  Control control = Control::rate;
  double shear_rate = 1.0;  // imposed gammadot (rate, pressure)
  double pressure = 1.0;    // imposed P_ext (pressure)
  double sigma = 0.0;       // imposed shear stress on the top wall (stress)
  friend bool operator==(const Driving&, const Driving&) = default;
};

}  // namespace shearjam
