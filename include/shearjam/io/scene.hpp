// A scene: every run-time choice of a run, parsed from an INI file plus KEY=VALUE overrides,
// validated as a whole before anything is written, and written back with every default resolved.
//
// File format: "key = value" lines; '#' or ';' starts a comment; "[section]" headers are allowed
// and ignored (keys are global). An unknown key, a value of the wrong type or out of its range,
// or an inconsistent combination is a SceneError naming the key and what is allowed.
#pragma once

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace shearjam {

class SceneError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct Scene {
  // particles
  std::string shape = "ellipse";  // disc, ellipse, spherocylinder
  double aspect_ratio = 3.0;      // a / b of the flowing particles
  double size_min = 0.5;          // a / <a>
  double size_max = 1.5;
  std::string wall_shape = "same";  // same, disc, ellipse, spherocylinder
  double wall_aspect_ratio = 0.0;   // 0: that of the flowing particles (1 for disc walls)
  std::string boundary = "walls";   // walls, none
  int particles = 300;
  double phi = 0.86;         // target packing fraction of the constant-volume runs
  double phi_initial = 0.4;  // random placement
  double box_aspect = 1.0;   // L / H of the prepared packing
  // contacts and fluid
  std::string contact_law = "hookean";  // hookean, hertzian
  double stiffness = 1e3;               // k / P (preparation pressure)
  double eta_f = 1.0;
  std::string hydrodynamics = "drag";  // drag, lubrication
  // lubrication (docs/lubrication.md): Newtonian dynamics with particle mass
  double stokes_number = 2.5e-3;     // St = rho gammadot sqrt(<ab>) / eta_f, gammadot = shear_rate
  double roughness = 0.025;          // delta_rough / sqrt(<ab>)
  double lubrication_cutoff = 0.25;  // outer cutoff on the gap h_c / sqrt(<ab>)
  // driving
  std::string control = "stress";  // stress, rate, pressure (the main runs)
  std::string sigma = "auto";      // stress control: auto (the prepared state's) or > 0
  double shear_rate = 1e-3;        // rate control; also the first preparation rate
  double pressure = 1.0;           // P_ext of the preparation, the stress unit
  // integration
  std::string integrator = "auto";  // docs/accuracy.md, docs/implicit.md
  double tolerance = 1e-6;          // controlled steppers (abs and rel)
  double dt = 0.0;                  // fixed steppers; 0: 0.2 t_c (docs/accuracy.md)
  double max_displacement = 0.02;   // capped Euler, in units of <b>
  double skin = 0.3;                // Verlet skin in units of <a>
  // protocol
  // steer: shear at P_ext, then steer the shear rate until phi is reached; steady: shear at
  // P_ext and the imposed shear_rate for preparation_strain and lock H at the phi of that
  // steady flow (the viscous number J = eta_f shear_rate / P_ext sets the density; phi then
  // only sizes the box)
  std::string preparation = "steer";
  double preparation_strain = 3.0;  // shear at imposed pressure before phi is steered
  double preparation_max_strain = 60.0;
  double strain_before_reversal = 10.0;
  double strain_after_reversal = 10.0;
  int reversals = 1;               // 0, 1 or 2
  double arrest_window = 1.0;      // strain window (at the steady rate) for arrest detection
  double arrest_threshold = 0.01;  // arrested when the window gains less strain than this
  int realizations = 1;
  long seed = 1;
  int threads = 0;  // 0: all cores
  // outputs
  double output_every = 0.02;      // strain between time-series rows (at the steady rate)
  double snapshot_every = 1.0;     // strain between snapshots; 0: none
  double checkpoint_every = 60.0;  // wall-clock seconds between checkpoints
  double wall_band = 5.0;          // excluded band for orientation, in sizes sqrt(<ab>)
  bool figures = true;             // run the plotting script at the end

  bool stress_sigma_auto() const { return sigma == "auto"; }
  std::string resolved_wall_shape() const { return wall_shape == "same" ? shape : wall_shape; }
  /// integrator = auto (the default; docs/implicit.md): implicit Euler where it was measured
  /// faster than explicit Euler at 0.2 t_c with the same observables (drag only, k / P >= 1e3),
  /// for the variants that have it (discs or ellipses between walls of discs or ellipses);
  /// explicit Euler at 0.2 t_c otherwise (lubrication: the semi-implicit stepper it answers to).
  std::string resolved_integrator() const {
    if (integrator != "auto") return integrator;
    auto disc_or_ellipse = [](const std::string& s) { return s == "disc" || s == "ellipse"; };
    const bool has_implicit =
        hydrodynamics == "drag" && disc_or_ellipse(shape) && disc_or_ellipse(resolved_wall_shape());
    return has_implicit && stiffness >= 1e3 ? "implicit_euler" : "euler";
  }
  double resolved_wall_aspect_ratio() const {
    if (resolved_wall_shape() == "disc") return 1.0;
    return wall_aspect_ratio > 0.0 ? wall_aspect_ratio : aspect_ratio;
  }
};

namespace detail {

struct KeySpec {
  std::string name;
  std::string help;
  std::function<void(Scene&, const std::string&)> set;
  std::function<std::string(const Scene&)> get;
};

inline std::string format_double(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

inline double parse_double(const std::string& key, const std::string& v, double lo, double hi,
                           bool lo_open, const std::string& range) {
  std::size_t used = 0;
  double d;
  try {
    d = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !std::isfinite(d))
    throw SceneError("key '" + key + "': '" + v + "' is not a number (allowed: " + range + ")");
  if ((lo_open ? d <= lo : d < lo) || d > hi)
    throw SceneError("key '" + key + "' = " + v + " is out of range (allowed: " + range + ")");
  return d;
}

inline long parse_integer(const std::string& key, const std::string& v, long lo, long hi,
                          const std::string& range) {
  std::size_t used = 0;
  long d = 0;
  try {
    d = std::stol(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != v.size())
    throw SceneError("key '" + key + "': '" + v + "' is not an integer (allowed: " + range + ")");
  if (d < lo || d > hi)
    throw SceneError("key '" + key + "' = " + v + " is out of range (allowed: " + range + ")");
  return d;
}

inline std::string parse_choice(const std::string& key, const std::string& v,
                                const std::vector<std::string>& allowed) {
  if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return v;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  throw SceneError("key '" + key + "' = '" + v + "' is not allowed (allowed: " + list + ")");
}

// clang-format off
#define SJ_DOUBLE(field, lo, hi, lo_open, range, help)                                        \
  KeySpec{#field, help,                                                                       \
          [](Scene& s, const std::string& v) {                                                \
            s.field = parse_double(#field, v, lo, hi, lo_open, range);                        \
          },                                                                                  \
          [](const Scene& s) { return format_double(s.field); }}
#define SJ_INT(field, lo, hi, range, help)                                                    \
  KeySpec{#field, help,                                                                       \
          [](Scene& s, const std::string& v) {                                                \
            s.field = static_cast<decltype(s.field)>(parse_integer(#field, v, lo, hi, range)); \
          },                                                                                  \
          [](const Scene& s) { return std::to_string(s.field); }}
#define SJ_CHOICE(field, help, ...)                                                           \
  KeySpec{#field, help,                                                                       \
          [](Scene& s, const std::string& v) { s.field = parse_choice(#field, v, __VA_ARGS__); }, \
          [](const Scene& s) { return s.field; }}
// clang-format on

inline const std::vector<KeySpec>& key_specs() {
  static const std::vector<KeySpec> specs = {
      SJ_CHOICE(shape, "flowing particle shape", {"disc", "ellipse", "spherocylinder"}),
      SJ_DOUBLE(aspect_ratio, 1.0, 20.0, false, "[1, 20]", "a / b of the flowing particles"),
      SJ_DOUBLE(size_min, 0.0, 1.0, true, "(0, 1]", "smallest a / <a>"),
      SJ_DOUBLE(size_max, 1.0, 10.0, false, "[1, 10]", "largest a / <a>"),
      SJ_CHOICE(wall_shape, "wall particle shape", {"same", "disc", "ellipse", "spherocylinder"}),
      SJ_DOUBLE(wall_aspect_ratio, 0.0, 20.0, false, "0 (same as the particles) or [1, 20]",
                "a / b of the wall particles"),
      SJ_CHOICE(boundary, "rough walls or none (unbounded, rate control)", {"walls", "none"}),
      SJ_INT(particles, 1, 10000000, "[1, 1e7]", "number of flowing particles"),
      SJ_DOUBLE(phi, 0.0, 0.95, true, "(0, 0.95]", "target packing fraction"),
      SJ_DOUBLE(phi_initial, 0.0, 0.5, true, "(0, 0.5]", "packing fraction of the placement"),
      SJ_DOUBLE(box_aspect, 0.1, 10.0, false, "[0.1, 10]", "L / H of the prepared packing"),
      SJ_CHOICE(contact_law, "normal contact law", {"hookean", "hertzian"}),
      SJ_DOUBLE(stiffness, 0.0, 1e9, true, "(0, 1e9]", "k / P_ext"),
      SJ_DOUBLE(eta_f, 0.0, 1e9, true, "(0, 1e9]", "fluid viscosity (the viscosity unit)"),
      SJ_CHOICE(hydrodynamics, "drag only, or drag plus lubrication", {"drag", "lubrication"}),
      SJ_DOUBLE(stokes_number, 0.0, 1.0, false, "[0, 1]",
                "lubrication: St = rho gammadot sqrt(<ab>) / eta_f (0: overdamped limit)"),
      SJ_DOUBLE(roughness, 0.0, 0.5, true, "(0, 0.5]", "lubrication: delta_rough / sqrt(<ab>)"),
      SJ_DOUBLE(lubrication_cutoff, 0.0, 5.0, true, "(0, 5]",
                "lubrication: outer cutoff on the gap / sqrt(<ab>)"),
      SJ_CHOICE(control, "driving of the main runs", {"stress", "rate", "pressure"}),
      KeySpec{"sigma", "shear stress of the stress-controlled runs: auto or > 0",
              [](Scene& s, const std::string& v) {
                if (v == "auto") {
                  s.sigma = v;
                  return;
                }
                parse_double("sigma", v, 0.0, 1e12, true, "auto or a number > 0");
                s.sigma = v;
              },
              [](const Scene& s) { return s.sigma; }},
      SJ_DOUBLE(shear_rate, 0.0, 1e6, true, "(0, 1e6]", "imposed shear rate (rate control)"),
      SJ_DOUBLE(pressure, 0.0, 1e9, true, "(0, 1e9]", "P_ext of the preparation"),
      SJ_CHOICE(
          integrator,
          "odeint stepper policy: euler (dt = 0.2 t_c), capped_euler, runge_kutta4, "
          "runge_kutta_cash_karp54, runge_kutta_dopri5(_dense), semi_implicit_euler "
          "(lubrication), implicit_euler (backward Euler, drag only, disc and ellipse "
          "variants; Newton tolerance = tolerance <b>; docs/implicit.md), auto (implicit_euler "
          "for drag-only disc or ellipse variants at stiffness >= 1e3, else euler)",
          {"capped_euler", "euler", "runge_kutta4", "runge_kutta_cash_karp54", "runge_kutta_dopri5",
           "runge_kutta_dopri5_dense", "semi_implicit_euler", "implicit_euler", "auto"}),
      SJ_DOUBLE(tolerance, 0.0, 1e-1, true, "(0, 0.1]", "error tolerance of controlled steppers"),
      SJ_DOUBLE(dt, 0.0, 1e6, false, "0 (automatic) or > 0",
                "time step of fixed steppers; 0: 0.2 t_c (t_c = min drag / k); at most 1 t_c for "
                "euler, 1.39 t_c for runge_kutta4 (checked against the smallest allowed particle)"),
      SJ_DOUBLE(max_displacement, 0.0, 0.5, true, "(0, 0.5]", "capped Euler: step cap / <b>"),
      SJ_DOUBLE(skin, 0.0, 5.0, true, "(0, 5]", "Verlet skin / <a>"),
      SJ_CHOICE(preparation, "steer phi to its target, or lock H after steady shear at shear_rate",
                {"steer", "steady"}),
      SJ_DOUBLE(preparation_strain, 0.0, 1e6, false, "[0, 1e6]", "pressure-controlled shear"),
      SJ_DOUBLE(preparation_max_strain, 0.0, 1e7, true, "(0, 1e7]", "give up steering phi after"),
      SJ_DOUBLE(strain_before_reversal, 0.0, 1e6, false, "[0, 1e6]", "strain before reversal"),
      SJ_DOUBLE(strain_after_reversal, 0.0, 1e6, false, "[0, 1e6]", "strain after a reversal"),
      SJ_INT(reversals, 0, 2, "0, 1 or 2", "stress reversals (the 2nd: of arrested runs only)"),
      SJ_DOUBLE(arrest_window, 0.0, 1e3, true, "(0, 1e3]", "arrest window, in steady strain"),
      SJ_DOUBLE(arrest_threshold, 0.0, 1e3, true, "(0, 1e3]", "strain per window below arrest"),
      SJ_INT(realizations, 1, 100000, "[1, 100000]", "independent realizations"),
      SJ_INT(seed, 0, 4000000000L, "[0, 4e9]", "random seed of realization 0"),
      SJ_INT(threads, 0, 1024, "0 (all cores) or [1, 1024]", "realizations run at once"),
      SJ_DOUBLE(output_every, 0.0, 1e3, true, "(0, 1e3]", "strain between time-series rows"),
      SJ_DOUBLE(snapshot_every, 0.0, 1e6, false, "0 (none) or > 0", "strain between snapshots"),
      SJ_DOUBLE(checkpoint_every, 0.0, 1e7, true, "(0, 1e7]", "seconds between checkpoints"),
      SJ_DOUBLE(wall_band, 0.0, 1e3, false, "[0, 1e3]", "excluded band / sqrt(<ab>)"),
      KeySpec{"figures", "run the plotting script: true or false",
              [](Scene& s, const std::string& v) {
                s.figures = parse_choice("figures", v, {"true", "false"}) == "true";
              },
              [](const Scene& s) { return std::string(s.figures ? "true" : "false"); }},
  };
  return specs;
}

#undef SJ_DOUBLE
#undef SJ_INT
#undef SJ_CHOICE

inline std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace detail

/// Sets one key; throws SceneError for an unknown key or a bad value.
inline void set_scene_key(Scene& scene, const std::string& key, const std::string& value) {
  for (const auto& spec : detail::key_specs()) {
    if (spec.name == key) {
      spec.set(scene, value);
      return;
    }
  }
  throw SceneError("unknown key '" + key + "' (see 'shearjam run --help' for the keys)");
}

/// Checks the combination of keys (each key alone is checked when it is set).
inline void validate_scene(const Scene& s) {
  if (s.size_min > s.size_max)
    throw SceneError("keys 'size_min' and 'size_max': need size_min <= size_max");
  if (s.shape == "disc" && s.aspect_ratio != 1.0)
    throw SceneError("key 'aspect_ratio' = " + detail::format_double(s.aspect_ratio) +
                     " with shape = disc (allowed: 1)");
  if (s.shape != "disc" && s.aspect_ratio == 1.0 && s.shape == "spherocylinder")
    throw SceneError(
        "key 'aspect_ratio' = 1 with shape = spherocylinder (allowed: > 1; use "
        "shape = disc)");
  if (s.wall_aspect_ratio != 0.0 && s.wall_aspect_ratio < 1.0)
    throw SceneError("key 'wall_aspect_ratio' out of range (allowed: 0 or [1, 20])");
  if (s.boundary == "none" && s.control != "rate")
    throw SceneError("key 'control' = " + s.control +
                     " with boundary = none (allowed: rate; stress and pressure need walls)");
  if (s.phi <= s.phi_initial)
    throw SceneError("key 'phi' = " + detail::format_double(s.phi) + " must exceed phi_initial = " +
                     detail::format_double(s.phi_initial) + " (the preparation compresses)");
  // Above its shear-jamming point no shear rate prepares a flowing packing; these bounds lie a
  // little above the frictionless phi_c of each shape (discs ~0.84 for this polydispersity,
  // ellipses and spherocylinders up to ~0.90), so a hopeless phi is refused before any work.
  const double phi_max = s.shape == "disc" ? 0.86 : 0.92;
  if (s.phi > phi_max)
    throw SceneError("key 'phi' = " + detail::format_double(s.phi) + " cannot be prepared for " +
                     s.shape + " (allowed: (phi_initial, " + detail::format_double(phi_max) +
                     "]; above shear jamming no shear rate reaches it)");
  if (s.boundary == "walls" && s.particles < 4)
    throw SceneError("key 'particles' = " + std::to_string(s.particles) +
                     " is too few for walls (allowed: >= 4)");
  if (s.hydrodynamics == "lubrication" && s.boundary != "walls")
    throw SceneError("key 'hydrodynamics' = lubrication with boundary = " + s.boundary +
                     " (allowed: walls)");
  if (s.hydrodynamics == "lubrication" && s.resolved_integrator() == "implicit_euler")
    throw SceneError(
        "key 'integrator' = implicit_euler with hydrodynamics = lubrication (allowed: with "
        "hydrodynamics = drag, the overdamped runs)");
  if (s.hydrodynamics == "drag" && s.integrator == "semi_implicit_euler")
    throw SceneError(
        "key 'integrator' = semi_implicit_euler with hydrodynamics = drag (allowed: with "
        "hydrodynamics = lubrication, the Newtonian runs)");
}

/// Reads "key = value" lines into the scene; errors name the file and line.
inline void read_scene_file(Scene& scene, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SceneError("cannot read scene file '" + path + "'");
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find_first_of("#;");
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = detail::trim(line);
    if (line.empty() || line.front() == '[') continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      throw SceneError(path + ":" + std::to_string(number) + ": expected 'key = value'");
    try {
      set_scene_key(scene, detail::trim(line.substr(0, eq)), detail::trim(line.substr(eq + 1)));
    } catch (const SceneError& e) {
      throw SceneError(path + ":" + std::to_string(number) + ": " + e.what());
    }
  }
}

/// Applies a "KEY=VALUE" override.
inline void apply_override(Scene& scene, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) throw SceneError("--set '" + assignment + "': expected KEY=VALUE");
  set_scene_key(scene, detail::trim(assignment.substr(0, eq)),
                detail::trim(assignment.substr(eq + 1)));
}

/// Every key with its resolved value, in INI form.
inline std::string scene_to_ini(const Scene& scene) {
  std::ostringstream out;
  out << "# shearjam scene, every key resolved\n";
  for (const auto& spec : detail::key_specs()) out << spec.name << " = " << spec.get(scene) << "\n";
  return out.str();
}

/// One line per key: name, default and meaning (for --help).
inline std::string scene_keys_help() {
  const Scene defaults;
  std::ostringstream out;
  for (const auto& spec : detail::key_specs()) {
    std::string name = spec.name + " = " + spec.get(defaults);
    if (name.size() < 38) name.resize(38, ' ');
    out << "  " << name << " " << spec.help << "\n";
  }
  return out.str();
}

}  // namespace shearjam
