// One realization of the reversal protocol for a compiled variant: build the scene from its
// seed, run (or resume) the protocol, write time series, snapshots and checkpoints.
#pragma once

#include <time.h>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <policies/boundary/rough_walls.hpp>
#include <policies/hydro/lubrication.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <random>
#include <shearjam/io/checkpoint.hpp>
#include <shearjam/io/xyz.hpp>
#include <shearjam/newtonian_system.hpp>
#include <shearjam/observables/overlap_guard.hpp>
#include <shearjam/protocol/placement.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
#include <shearjam/simulation.hpp>
#include <sstream>
#include <type_traits>

#include "run_context.hpp"

namespace shearjam::app {

namespace fs = std::filesystem;

inline Control control_of(const std::string& c) {
  return c == "stress" ? Control::stress : c == "rate" ? Control::rate : Control::pressure;
}

inline ProtocolSettings protocol_settings(const Scene& s) {
  ProtocolSettings p;
  p.phi_target = s.phi;
  p.pressure = s.pressure;
  p.shear_rate = s.shear_rate;
  p.eta_f = s.eta_f;
  p.control = control_of(s.control);
  p.sigma = s.stress_sigma_auto() ? 0.0 : std::stod(s.sigma);
  p.preparation_strain = s.preparation_strain;
  p.preparation_max_strain = s.preparation_max_strain;
  p.steer_phi = s.preparation == "steer";
  p.strain_before_reversal = s.strain_before_reversal;
  p.strain_after_reversal = s.strain_after_reversal;
  p.reversals = s.reversals;
  p.arrest_window = s.arrest_window;
  p.arrest_threshold = s.arrest_threshold;
  p.output_every = s.output_every;
  p.snapshot_every = s.snapshot_every;
  p.observables.wall_band = s.wall_band;
  return p;
}

/// The seed of realization r: independent streams from (seed, r).
inline std::uint64_t realization_seed(long seed, int r) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(r)};
  std::uint64_t out[1];
  std::uint32_t words[2];
  seq.generate(words, words + 2);
  out[0] = (static_cast<std::uint64_t>(words[0]) << 32) | words[1];
  return out[0];
}

/// CPU time of the calling thread (realizations run on their own threads; std::clock would count
/// the whole process).
inline double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// A column of the time series must never hold NaN or Inf: stop where it first appears.
inline void check_row(const Observables& o, long realization) {
  const auto names = Observables::columns();
  const auto values = o.values();
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k]))
      throw NumericalError(-1, o.t, names[k] + " (observable)",
                           "realization " + std::to_string(realization));
}

/// Deepest overlap a run accepts, as a fraction of the smaller width of the pair
/// (observables/overlap_guard.hpp): checked at every output row.
inline constexpr double overlap_limit = 0.5;

/// The right-hand side a variant runs: drag-only variants the overdamped engine, lubricated ones
/// Newtonian dynamics with particle mass (docs/lubrication.md).
template <class Shape, class Law, class Hydro, class Boundary>
using system_for = std::conditional_t<Hydro::is_velocity_dependent_pairwise,
                                      NewtonianSystem<Shape, Law, Hydro, Boundary>,
                                      OverdampedSystem<Shape, Law, Hydro, Boundary>>;

template <class Shape, class WallShape, class Law, class Integrator, class Hydro = StokesDrag>
class RealizationRunner {
 public:
  using Boundary = RoughWalls<WallShape>;
  using Sim =
      Simulation<Shape, Law, Hydro, Boundary, Integrator, system_for<Shape, Law, Hydro, Boundary>>;
  using System = typename Sim::system_type;
  static constexpr bool newtonian = Hydro::is_velocity_dependent_pairwise;

  RealizationRunner(const RunContext& ctx, int index, RealizationStatus& status)
      : ctx_(ctx), index_(index), status_(status), dir_(ctx.output / realization_dir(index)) {}

  /// The smallest contact time t_c = min(zeta_a, zeta_b, zeta_Mr / R^2) / k any realization of
  /// the drag-only scene can have: that of a particle of the smallest allowed length
  /// a = size_min <a> (<a> = 1; zeta_a, zeta_b grow with a at fixed aspect ratio, zeta_Mr / R^2
  /// does not change with it), k = stiffness P_ext as in build(); in the app's time units.
  static double contact_time_floor(const Scene& s) {
    StokesDrag hydro(StokesDrag::params{s.eta_f});
    const double a = s.size_min;
    const Shape sh(a, a / (Shape::has_orientation ? s.aspect_ratio : 1.0));
    const auto c = hydro.constants(sh.length(), sh.width());
    const double R = sh.bounding_radius();
    return std::min({c.zeta_a, c.zeta_b, c.zeta_Mr / (R * R)}) / (s.stiffness * s.pressure);
  }

  static std::string realization_dir(int index) {
    std::ostringstream s;
    s << "realization_" << std::setw(3) << std::setfill('0') << index;
    return s.str();
  }

  RealizationResult run() {
    RealizationResult result;
    result.seed = static_cast<long>(realization_seed(ctx_.scene.seed, index_) & 0x7fffffffffffffff);
    const double cpu0 = thread_cpu_seconds();
    try {
      fs::create_directories(dir_);
      if (fs::exists(dir_ / "summary.json")) {  // finished earlier: never redo
        result.summary = read_summary();
        result.ok = true;
        return result;
      }
      fs::remove(dir_ / "error.txt");  // of an earlier attempt that this one continues
      Sim sim = build(result.seed);
      const double b_min = smallest_width(sim.system());  // overlap guard: its screen
      const std::string step_note = step_context();       // and what its message adds
      ProtocolProgress progress;
      std::deque<std::pair<double, double>> history;
      if (ctx_.resume && fs::exists(dir_ / "checkpoint.bin")) {
        restore(sim, progress, history);
      } else {
        for (const char* f : {"timeseries.csv", "preparation.csv", "snapshots.xyz"})
          fs::remove(dir_ / f);
        write_headers();
      }
      open_outputs();
      ProtocolSink sink;
      bool injected = false;
      sink.row = [&](const Observables& o, Phase ph, double rescaled) {
        check_row(o, index_);
        check_overlap_depth(sim, overlap_limit, b_min, step_note);
        write_values(series_, o);
        series_ << "," << static_cast<int>(ph) << "," << rescaled << "\n";
        series_.flush();
        if (ctx_.inject_nan.particle >= 0 && !injected && o.t >= ctx_.inject_nan.time) {
          inject_nan(sim);  // testing only (RunContext::inject_nan)
          injected = true;
        }
      };
      sink.preparation_row = [&](const Observables& o) {
        check_row(o, index_);
        check_overlap_depth(sim, overlap_limit, b_min, step_note);
        write_values(prep_, o);
        prep_ << "\n";
        prep_.flush();
      };
      sink.snapshot = [&] {
        check_finite_state(sim);  // never write a non-finite frame
        write_xyz_frame(xyz_, sim.system(), sim.state(), sim.time(),
                        (sim.state()[3 * sim.system().particle_count()] - progress.x_top_origin) /
                            sim.state()[3 * sim.system().particle_count() + 1]);
        xyz_.flush();
      };
      Phase last_phase = progress.phase;
      auto last_checkpoint = std::chrono::steady_clock::now();
      sink.checkpoint_due = [&](const ProtocolProgress& p) {
        const auto now = std::chrono::steady_clock::now();
        const double elapsed = std::chrono::duration<double>(now - last_checkpoint).count();
        if (elapsed >= ctx_.scene.checkpoint_every || p.phase != last_phase ||
            (ctx_.stop && ctx_.stop->load())) {
          write_checkpoint(sim, p, history);
          last_checkpoint = now;
          last_phase = p.phase;
        }
      };
      sink.progress = [&](const ProtocolProgress& p, const Observables& o) {
        status_.phase.store(static_cast<int>(p.phase));
        status_.strain.store(o.strain);
        status_.rate.store(o.shear_rate);
        status_.phi.store(o.phi);
      };
      static std::atomic<bool> never{false};
      result.summary = run_reversal_protocol(sim, protocol_settings(ctx_.scene), progress, sink,
                                             ctx_.stop ? *ctx_.stop : never, &history);
      status_.phase.store(static_cast<int>(Phase::done));
      write_checkpoint(sim, progress, history);
      series_.close();
      finalize_rescaled_time(progress);
      write_summary(result.summary, progress);
      result.steps = sim.steps();
      if constexpr (requires { sim.stepping().stats().named(); })
        for (const auto& [name, count] : sim.stepping().stats().named())
          result.stepper.emplace_back(std::string(name), count);
      result.ok = true;
    } catch (const PreparationFailed& e) {
      result.error = e.what();
      result.bad_input = true;
    } catch (const ProtocolInterrupted&) {
      result.error = "interrupted (checkpoint written)";
    } catch (const std::exception& e) {
      result.error = e.what();
      std::ofstream(dir_ / "error.txt") << e.what() << "\n";
    }
    result.cpu_seconds = thread_cpu_seconds() - cpu0;
    return result;
  }

 private:
  Sim build(std::uint64_t seed) {
    const Scene& s = ctx_.scene;
    std::mt19937_64 rng(seed);
    PlacementSettings ps;
    ps.particles = s.particles;
    ps.aspect_ratio = Shape::has_orientation ? s.aspect_ratio : 1.0;
    ps.wall_aspect_ratio = WallShape::has_orientation ? s.resolved_wall_aspect_ratio() : 1.0;
    ps.size_min = s.size_min;
    ps.size_max = s.size_max;
    ps.phi_initial = s.phi_initial;
    // box_aspect is L / H of the prepared packing; the placement is taller by phi / phi_initial.
    ps.box_aspect = s.box_aspect * s.phi_initial / s.phi;
    auto placed = place_between_walls<Shape, WallShape>(ps, rng);
    if constexpr (newtonian) {
      return build_newtonian(placed);
    } else {
      StokesDrag hydro(StokesDrag::params{s.eta_f});
      Particles<Shape, StokesDrag> particles;
      double mean_b = 0.0, dt_auto = infinity;
      const double k = s.stiffness * s.pressure;
      for (const auto& sh : placed.shapes) {
        particles.add(sh, hydro);
        mean_b += sh.width();
        const auto& c = particles.hydro.back();
        // Contact relaxation times: translation zeta / k, rotation zeta_Mr / (k R^2).
        const double R = sh.bounding_radius();
        dt_auto = std::min({dt_auto, c.zeta_a / k, c.zeta_b / k, c.zeta_Mr / (k * R * R)});
      }
      mean_b /= static_cast<double>(placed.shapes.size());
      typename System::params prm;
      prm.eta_f = s.eta_f;
      prm.skin = s.skin;
      System sys(std::move(particles), placed.walls, Law({k}), hydro, prm,
                 Driving{Control::pressure, s.shear_rate, s.pressure, 0.0});
      IntegratorSettings is;
      // Automatic step: 0.2 t_c, the setting the accuracy study found within the statistical
      // error of every observable with a factor 4 of margin to the first failing step
      // (docs/accuracy.md).
      is.dt = s.dt > 0.0 ? s.dt : 0.2 * dt_auto;
      contact_time_ = dt_auto;
      dt_ = is.dt;
      is.abs_tol = s.tolerance * mean_b;
      is.rel_tol = 0.0;
      is.max_displacement = s.max_displacement * mean_b;
      return Sim(std::move(sys), placed.state, is);
    }
  }

  /// Lubricated variants: delta_rough and the cutoff in sqrt(<ab>), the particle density from the
  /// Stokes number at the preparation's first shear rate, velocities of the affine flow at t = 0.
  /// Automatic step: 1/20 of the stability limit 2 (c + sqrt(c^2 + k m)) / k of one contact
  /// (c the drag, m the mass or I / R^2), i.e. 0.2 zeta / k in the overdamped limit.
  template <class Placed>
  Sim build_newtonian(Placed& placed) {
    const Scene& s = ctx_.scene;
    double mean_ab = 0.0, mean_b = 0.0;
    for (const auto& sh : placed.shapes) {
      mean_ab += sh.length() * sh.width();
      mean_b += sh.width();
    }
    mean_ab /= static_cast<double>(placed.shapes.size());
    mean_b /= static_cast<double>(placed.shapes.size());
    const double sqrt_ab = std::sqrt(mean_ab);
    Hydro hydro({s.eta_f, s.roughness * sqrt_ab, s.lubrication_cutoff * sqrt_ab});
    Particles<Shape, Hydro> particles;
    typename System::params prm;
    prm.eta_f = s.eta_f;
    prm.skin = s.skin;
    prm.density = density_from_stokes(s.stokes_number, s.eta_f, s.shear_rate, sqrt_ab);
    const double k = s.stiffness * s.pressure;
    double dt_auto = infinity;
    auto limit = [&](double c, double m) { return 0.1 * (c + std::sqrt(c * c + k * m)) / k; };
    for (const auto& sh : placed.shapes) {
      particles.add(sh, hydro);
      const auto& c = particles.hydro.back();
      const double R = sh.bounding_radius();
      const double m = prm.density * sh.area(), I = prm.density * second_moment_of_area(sh);
      dt_auto = std::min({dt_auto, limit(std::min(c.zeta_a, c.zeta_b), m),
                          limit(c.zeta_Mr / (R * R), I / (R * R))});
    }
    System sys(std::move(particles), placed.walls, Law({k}), hydro, prm,
               Driving{Control::pressure, s.shear_rate, s.pressure, 0.0});
    IntegratorSettings is;
    is.dt = s.dt > 0.0 ? s.dt : dt_auto;
    dt_ = is.dt;
    is.abs_tol = s.tolerance * mean_b;
    is.rel_tol = 0.0;
    is.max_displacement = s.max_displacement * mean_b;
    state_type x0 = sys.initial_state(placed.state);
    return Sim(std::move(sys), std::move(x0), is);
  }

  void write_headers() {
    std::ofstream series(dir_ / "timeseries.csv");
    for (const auto& c : Observables::columns()) series << c << ",";
    series << "phase,rescaled_time\n";
    std::ofstream prep(dir_ / "preparation.csv");
    bool first = true;
    for (const auto& c : Observables::columns()) {
      prep << (first ? "" : ",") << c;
      first = false;
    }
    prep << "\n";
  }
  void open_outputs() {
    series_.open(dir_ / "timeseries.csv", std::ios::app);
    prep_.open(dir_ / "preparation.csv", std::ios::app);
    xyz_.open(dir_ / "snapshots.xyz", std::ios::app);
    for (auto* f : {&series_, &prep_}) f->precision(12);
  }
  static void write_values(std::ofstream& out, const Observables& o) {
    bool first = true;
    for (double v : o.values()) {
      out << (first ? "" : ",") << v;
      first = false;
    }
  }

  void write_checkpoint(const Sim& sim, const ProtocolProgress& p,
                        const std::deque<std::pair<double, double>>& history) {
    // A non-finite state must never replace the last good checkpoint: stop here instead, naming
    // where it is (the error leaves the earlier checkpoint.bin as it was).
    check_finite_state(sim);
    series_.flush();
    prep_.flush();
    xyz_.flush();
    CheckpointWriter w;
    w.put(p);
    w.put(sim.time());
    w.put(sim.steps());
    w.put(sim.stepping().next_dt());
    w.put_vector(sim.state());
    w.put(sim.system().driving());
    w.put_neighbours(sim.system().neighbours().snapshot());
    const SteppingMemory memory = sim.stepping_memory();
    w.put_vector(memory.reals);
    w.put_vector(memory.integers);
    std::vector<double> h;  // (time, strain) pairs of the arrest window, flattened
    for (const auto& [ht, hs] : history) h.insert(h.end(), {ht, hs});
    w.put_vector(h);
    for (const char* f : {"timeseries.csv", "preparation.csv", "snapshots.xyz"})
      w.put<std::uint64_t>(fs::exists(dir_ / f) ? fs::file_size(dir_ / f) : 0);
    w.commit(dir_ / "checkpoint.bin");
  }

  void restore(Sim& sim, ProtocolProgress& p, std::deque<std::pair<double, double>>& history) {
    CheckpointReader r(dir_ / "checkpoint.bin");
    p = r.get<ProtocolProgress>();
    const double t = r.get<double>();
    const long steps = r.get<long>();
    const double next_dt = r.get<double>();
    state_type x = r.get_vector<double>();
    const Driving d = r.get<Driving>();
    auto neighbours = r.get_neighbours();
    SteppingMemory memory;
    memory.reals = r.get_vector<double>();
    memory.integers = r.get_vector<std::int64_t>();
    const auto h = r.get_vector<double>();
    history.clear();
    for (std::size_t k = 0; k + 1 < h.size(); k += 2) history.emplace_back(h[k], h[k + 1]);
    if (x.size() != sim.state().size())
      throw std::runtime_error("checkpoint does not match the scene (particle count differs)");
    sim.restore(std::move(x), t, steps, d, next_dt, std::move(neighbours), memory);
    for (const char* f : {"timeseries.csv", "preparation.csv", "snapshots.xyz"}) {
      const auto size = r.get<std::uint64_t>();
      if (fs::exists(dir_ / f)) fs::resize_file(dir_ / f, size);
    }
  }

  /// Rewrites the rescaled-time column with the final <gammadot> and reversal time.
  void finalize_rescaled_time(const ProtocolProgress& p) {
    std::ifstream in(dir_ / "timeseries.csv");
    std::ostringstream out;
    out.precision(12);
    std::string line;
    std::getline(in, line);
    out << line << "\n";
    while (std::getline(in, line)) {
      const auto t_end = line.find(',');
      const double t = std::stod(line.substr(0, t_end));
      const auto last = line.rfind(',');
      out << line.substr(0, last + 1) << (t - p.reversal_time) * std::abs(p.reference_rate) << "\n";
    }
    in.close();
    const auto tmp = dir_ / "timeseries.csv.tmp";
    std::ofstream(tmp) << out.str();
    fs::rename(tmp, dir_ / "timeseries.csv");
  }

  void write_summary(const RealizationSummary& s, const ProtocolProgress& p) {
    nlohmann::json j;
    j["verdict"] = s.verdict;
    j["second_verdict"] = s.second_verdict;
    j["arrested"] = s.arrested;
    j["arrest_strain"] = s.arrest_strain;
    j["mean_shear_rate"] = s.mean_rate;
    j["mean_pressure"] = s.mean_pressure;
    j["mean_Z"] = s.mean_Z;
    j["mean_theta_deg"] = s.mean_theta;
    j["mean_S2"] = s.mean_S2;
    j["sigma"] = p.sigma;
    j["reversal_time"] = p.reversal_time;
    const auto tmp = dir_ / "summary.json.tmp";
    std::ofstream(tmp) << j.dump(2) << "\n";
    fs::rename(tmp, dir_ / "summary.json");
  }
  RealizationSummary read_summary() const {
    std::ifstream in(dir_ / "summary.json");
    const auto j = nlohmann::json::parse(in);
    RealizationSummary s;
    s.verdict = j.at("verdict");
    s.second_verdict = j.at("second_verdict");
    s.arrested = j.at("arrested");
    s.arrest_strain = j.at("arrest_strain");
    s.mean_rate = j.at("mean_shear_rate");
    s.mean_pressure = j.at("mean_pressure");
    s.mean_Z = j.at("mean_Z");
    s.mean_theta = j.at("mean_theta_deg");
    s.mean_S2 = j.at("mean_S2");
    return s;
  }

  /// Throws NumericalError naming the first non-finite entry of the simulation's state.
  static void check_finite_state(const Sim& sim) {
    const auto& sys = sim.system();
    std::size_t positions = sim.state().size();
    if constexpr (newtonian) positions = sys.position_size();
    check_state_finite(sim.state(), static_cast<std::size_t>(sys.particle_count()), positions,
                       sim.time());
  }

  /// The time step against the contact time, for the deep-overlap message.
  std::string step_context() const {
    std::ostringstream s;
    s.precision(4);
    s << "integrator = " << ctx_.scene.resolved_integrator() << ", dt = " << dt_;
    if (contact_time_ > 0.0 && std::isfinite(contact_time_))
      s << " = " << dt_ / contact_time_ << " t_c, t_c = min drag / k = " << contact_time_;
    return s.str();
  }

  /// Testing only: sets the x of particle ctx_.inject_nan.particle to NaN between steps, as a
  /// step that produced a NaN would leave it, without the check a step's next evaluation makes.
  void inject_nan(Sim& sim) const {
    state_type x = sim.state();
    const auto i = static_cast<std::size_t>(ctx_.inject_nan.particle);
    if (3 * i >= x.size()) return;
    x[3 * i] = std::numeric_limits<double>::quiet_NaN();
    sim.restore(std::move(x), sim.time(), sim.steps(), sim.system().driving(),
                sim.stepping().next_dt(), sim.system().neighbours().snapshot());
  }

  const RunContext& ctx_;
  int index_;
  RealizationStatus& status_;
  fs::path dir_;
  std::ofstream series_, prep_, xyz_;
  double dt_ = 0.0;            // the (first) time step of the stepper
  double contact_time_ = 0.0;  // t_c of the drag-only engine (0: not computed)
};

}  // namespace shearjam::app
