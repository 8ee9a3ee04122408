// Accuracy against CPU time for every integrator policy and for the contact stiffness (issue 6).
//
// A plain main() program (bench/CMakeLists.txt links every *_bench.cpp against Google Benchmark;
// nothing of it is used here). The reference scene is the paper's kind: frictionless ellipses
// alpha = 3 between rough ellipse walls, prepared at imposed pressure P = 1 to phi, then sheared at
// constant sigma (the prepared state's), reversed, and checked for arrest (run_reversal_protocol).
// The first preparation rate is 1e-2 (I = 1e-2, ten times the app's default) so that the whole
// study runs in minutes. Units as in the app: eta_f = 1, <a> = 1, P = 1, k = stiffness P; abs_tol =
// tolerance <b>, rel_tol = 0; max_displacement in units of <b>; dt of fixed steppers in units of
// the contact relaxation time t_c = min over particles of (zeta_a, zeta_b, zeta_Mr / R^2) / k.
//
// For every case, starting from the same prepared state:
//   trajectory error  max over particles of |r - r_ref| / <b> (minimum image in x) and
//                     |theta - theta_ref| after a short strain window (before chaos takes over);
//   observables       <gammadot>, <P>, <Z>, <S2> over the second half of the forward phase
//                     (the protocol's own averages), each with a block-average standard error,
//                     and the strain at arrest after the reversal (0: still flowing);
//   cost              CPU time (std::clock, this process only) and right-hand-side evaluations.
//
//   accuracy_study_bench integrators OUT.csv [particles seeds strain_fwd strain_rev rate] [opts]
//   accuracy_study_bench stiffness   OUT.csv [particles seeds strain_fwd strain_rev rate] [opts]
//   accuracy_study_bench implicit    OUT.csv [particles seeds strain_fwd strain_rev rate [k
//   [seed]]]
//     (issue 8: Euler 0.2 t_c against implicit Euler at strain per step 1e-3, 3e-3, 3e-4; k/P
//     from the 8th argument, default 1e3; the first seed from the 9th, default 1000)
// Options (anywhere after the study name):
//   --only=LIST        run only these cases of the study (the reference always runs first, for
//                      the trajectory error): comma-separated integrator names, or name:value
//                      for one setting (runge_kutta_dopri5:1e-4,runge_kutta_dopri5_dense)
//   --phi=X            target packing fraction of the preparation (default 0.84)
//   --sigma-scale=X,.. forward sigma = X times the prepared state's (default 1); a list runs every
//                      case once per value, from the same prepared state
//   --arrest-window=W  the protocol's arrest window in strain (default 1)
//   --reference=N:V    the reference case (default runge_kutta_dopri5:1e-8)
// Rows are CSV; scripts/plot_accuracy.py turns them into docs/accuracy.md's table and figure.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <fstream>
#include <iostream>
#include <policies/boundary/rough_walls.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/capped_euler.hpp>
#include <policies/integrator/controlled.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/integrator/implicit_euler.hpp>
#include <policies/shape/ellipse.hpp>
#include <random>
#include <shearjam/protocol/placement.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
#include <shearjam/simulation.hpp>
#include <sstream>
#include <string>
#include <vector>
#include "support/block_mean.hpp"

namespace sj = shearjam;

namespace {

using Walls = sj::RoughWalls<sj::Ellipse>;
using System = sj::OverdampedSystem<sj::Ellipse, sj::Hookean, sj::StokesDrag, Walls>;
template <class I>
using Sim = sj::Simulation<sj::Ellipse, sj::Hookean, sj::StokesDrag, Walls, I>;

double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

struct StudyScene {
  int particles = 100;
  double aspect = 3.0;
  double phi = 0.84;  // below the paper's 0.877: a denser packing flows slower and costs more
  double phi_initial = 0.4;
  double stiffness = 1e3;    // k / P
  double shear_rate = 1e-2;  // the first preparation rate, I = eta_f gammadot / P
  double preparation_strain = 1.0;
  double strain_fwd = 2.0;
  double strain_rev = 1.5;
  double short_strain = 0.01;  // trajectory window
  double output_every = 0.02;
  std::vector<double> sigma_scales{1.0};  // forward sigma / the prepared state's, one run each
  double arrest_window = 1.0;             // strain (the protocol's)
};

/// A prepared packing: everything a case needs to start from the same state.
struct Prepared {
  std::vector<sj::Ellipse> shapes;
  Walls walls;
  sj::state_type x;
  double t = 0.0;
  double k = 1e3;
  double mean_b = 0.0;
  double t_contact = 0.0;  // min contact relaxation time
  sj::ProtocolProgress progress;
  double prep_cpu = 0.0;
};

System make_system(const Prepared& p, sj::Driving d) {
  sj::StokesDrag hydro(sj::StokesDrag::params{1.0});
  sj::Particles<sj::Ellipse, sj::StokesDrag> particles;
  for (const auto& s : p.shapes) particles.add(s, hydro);
  System::params prm;
  prm.eta_f = 1.0;
  prm.skin = 0.3;
  return System(std::move(particles), p.walls, sj::Hookean({p.k}), hydro, prm, d);
}

sj::ProtocolSettings protocol(const StudyScene& sc) {
  sj::ProtocolSettings ps;
  ps.phi_target = sc.phi;
  ps.pressure = 1.0;
  ps.shear_rate = sc.shear_rate;
  ps.control = sj::Control::stress;
  ps.preparation_strain = sc.preparation_strain;
  ps.strain_before_reversal = sc.strain_fwd;
  ps.strain_after_reversal = sc.strain_rev;
  ps.reversals = 1;
  ps.output_every = sc.output_every;
  ps.snapshot_every = 0.0;
  ps.arrest_window = sc.arrest_window;
  return ps;
}

/// Placement and preparation (pressure control, phi steered) with capped Euler at a tight cap.
Prepared prepare(const StudyScene& sc, unsigned seed) {
  Prepared p;
  std::mt19937_64 rng(seed);
  sj::PlacementSettings pls;
  pls.particles = sc.particles;
  pls.aspect_ratio = sc.aspect;
  pls.wall_aspect_ratio = sc.aspect;
  pls.phi_initial = sc.phi_initial;
  pls.box_aspect = sc.phi_initial / sc.phi;
  auto placed = sj::place_between_walls<sj::Ellipse, sj::Ellipse>(pls, rng);
  p.shapes = placed.shapes;
  p.walls = placed.walls;
  p.k = sc.stiffness;
  sj::StokesDrag hydro(sj::StokesDrag::params{1.0});
  p.t_contact = sj::infinity;
  for (const auto& s : p.shapes) {
    const auto c = hydro.constants(s.length(), s.width());
    const double R = s.bounding_radius();
    p.t_contact =
        std::min({p.t_contact, c.zeta_a / p.k, c.zeta_b / p.k, c.zeta_Mr / (p.k * R * R)});
    p.mean_b += s.width();
  }
  p.mean_b /= static_cast<double>(p.shapes.size());
  sj::IntegratorSettings is;
  is.max_displacement = 0.01 * p.mean_b;
  is.dt = 0.1 * p.t_contact;
  Sim<sj::CappedEuler> sim(make_system(p, {sj::Control::pressure, sc.shear_rate, 1.0, 0.0}),
                           placed.state, is);
  std::atomic<bool> stop{false};
  sj::ProtocolSink sink;
  sink.checkpoint_due = [&](const sj::ProtocolProgress& pr) {
    if (pr.phase == sj::Phase::forward) {
      p.progress = pr;
      stop = true;
    }
  };
  if (std::getenv("STUDY_VERBOSE"))
    sink.progress = [&](const sj::ProtocolProgress& pr, const sj::Observables& o) {
      std::cerr << "    prep strain " << pr.prep_strain << " phi " << o.phi << " rate "
                << pr.shear_rate << " steps " << sim.steps() << " cpu " << cpu_seconds() << "\n";
    };
  const double c0 = cpu_seconds();
  try {
    sj::run_reversal_protocol(sim, protocol(sc), p.progress, sink, stop);
  } catch (const sj::ProtocolInterrupted&) {
  }
  p.prep_cpu = cpu_seconds() - c0;
  p.x = sim.state();
  p.t = sim.time();
  return p;
}

struct Case {
  std::string integrator;
  std::string knob;  // dt/t_c, tolerance/<b> or max_displacement/<b>
  double value = 0.0;
};

struct Trajectory {
  sj::state_type x;  // state at the end of the short window
  double cpu = 0.0;
  long evaluations = 0;
  bool ok = true;
  std::string error;
};

/// Block-averaged mean and standard error (bench/support/block_mean.hpp); {0.0, 0.0} when short.
std::pair<double, double> block_mean(const std::vector<double>& v) {
  return shearjam::bench::block_mean(v, {0.0, 0.0});
}

struct Outcome {
  bool ok = true;
  std::string error;
  double cpu = 0.0;
  long evaluations = 0;
  long steps = 0;
  sj::RealizationSummary summary;
  double se_rate = 0, se_P = 0, se_Z = 0, se_S2 = 0;  // block standard errors
  double max_overlap = 0.0;                           // forward phase, / <b>
  double sigma = 0.0;                                 // the forward sigma
};

template <class I>
sj::IntegratorSettings settings_for(const Prepared& p, const Case& c) {
  sj::IntegratorSettings is;
  is.rel_tol = 0.0;
  is.abs_tol = 1e-6 * p.mean_b;
  is.dt = 0.1 * p.t_contact;
  if (c.knob == "dt/t_c") is.dt = c.value * p.t_contact;
  if (c.knob == "tol/<b>") is.abs_tol = c.value * p.mean_b;
  if (c.knob == "cap/<b>") is.max_displacement = c.value * p.mean_b;
  if (c.knob == "strain/step") {
    is.max_strain_step = c.value;
    is.dt = 0.2 * p.t_contact;  // the first trial step; it grows by itself
  }
  return is;
}

template <class I>
Trajectory run_short(const Prepared& p, const StudyScene& sc, const Case& c) {
  Trajectory tr;
  Sim<I> sim(make_system(p, {sj::Control::stress, 0.0, 0.0, p.progress.sigma}), p.x,
             settings_for<I>(p, c), p.t);
  const double t_end = p.t + sc.short_strain / p.progress.reference_rate;
  const double c0 = cpu_seconds();
  try {
    sim.advance_to(t_end);
  } catch (const std::exception& e) {
    tr.ok = false;
    tr.error = e.what();
  }
  tr.cpu = cpu_seconds() - c0;
  tr.evaluations = sim.system().last_evaluation().evaluations;
  tr.x = sim.state();
  return tr;
}

template <class I>
Outcome run_protocol(const Prepared& p, const StudyScene& sc, const Case& c) {
  Outcome out;
  Sim<I> sim(make_system(p, {sj::Control::stress, 0.0, 0.0, p.progress.sigma}), p.x,
             settings_for<I>(p, c), p.t);
  sj::ProtocolProgress pr = p.progress;
  std::vector<double> rate, P, Z, S2;
  double last_t = p.t, last_strain = 0.0;
  sj::ProtocolSink sink;
  sink.row = [&](const sj::Observables& o, sj::Phase ph, double) {
    if (ph == sj::Phase::forward &&
        std::abs(o.strain - pr.phase_start_strain) >= 0.5 * sc.strain_fwd) {
      rate.push_back((o.strain - last_strain) / (o.t - last_t));  // the row's mean rate
      P.push_back(0.5 * (o.pressure_top + o.pressure_bottom));
      Z.push_back(o.Z);
      S2.push_back(o.S2);
    }
    if (ph == sj::Phase::forward) out.max_overlap = std::max(out.max_overlap, o.max_overlap);
    last_t = o.t;
    last_strain = o.strain;
  };
  std::atomic<bool> never{false};
  const double c0 = cpu_seconds();
  try {
    out.summary = sj::run_reversal_protocol(sim, protocol(sc), pr, sink, never);
  } catch (const std::exception& e) {
    out.ok = false;
    out.error = e.what();
  }
  out.cpu = cpu_seconds() - c0;
  out.sigma = p.progress.sigma;
  out.evaluations = sim.system().last_evaluation().evaluations;
  out.steps = sim.steps();
  out.se_rate = block_mean(rate).second;
  out.se_P = block_mean(P).second;
  out.se_Z = block_mean(Z).second;
  out.se_S2 = block_mean(S2).second;
  return out;
}

template <class F>
void dispatch(const std::string& name, F&& f) {
  if (name == "capped_euler") return f.template operator()<sj::CappedEuler>();
  if (name == "euler") return f.template operator()<sj::Euler>();
  if (name == "runge_kutta4") return f.template operator()<sj::RungeKutta4>();
  if (name == "runge_kutta_cash_karp54") return f.template operator()<sj::CashKarp54>();
  if (name == "runge_kutta_dopri5") return f.template operator()<sj::Dopri5>();
  if (name == "runge_kutta_dopri5_dense") return f.template operator()<sj::Dopri5Dense>();
  if (name == "implicit_euler") return f.template operator()<sj::ImplicitEuler>();
  throw std::invalid_argument("unknown integrator " + name);
}

/// Largest particle displacement / <b> and rotation (rad) between two states.
std::pair<double, double> trajectory_error(const Prepared& p, const sj::state_type& a,
                                           const sj::state_type& b) {
  const double L = p.walls.length();
  double dr = 0.0, dth = 0.0;
  for (std::size_t i = 0; i < p.shapes.size(); ++i) {
    double dx = a[3 * i] - b[3 * i];
    dx -= L * std::nearbyint(dx / L);
    const double dy = a[3 * i + 1] - b[3 * i + 1];
    dr = std::max(dr, std::hypot(dx, dy));
    double d = a[3 * i + 2] - b[3 * i + 2];
    d -= sj::pi * std::nearbyint(d / sj::pi);  // an axis: theta and theta + pi are the same
    dth = std::max(dth, std::abs(d));
  }
  return {dr / p.mean_b, dth};
}

std::vector<Case> integrator_cases() {
  std::vector<Case> cs;
  for (double v : {0.08, 0.04, 0.02, 0.01, 0.005}) cs.push_back({"capped_euler", "cap/<b>", v});
  for (double v : {1.6, 0.8, 0.4, 0.2}) cs.push_back({"euler", "dt/t_c", v});
  for (double v : {3.2, 1.6, 0.8}) cs.push_back({"runge_kutta4", "dt/t_c", v});
  for (const char* n :
       {"runge_kutta_cash_karp54", "runge_kutta_dopri5", "runge_kutta_dopri5_dense"})
    for (double v : {1e-2, 1e-3, 1e-4, 1e-5}) cs.push_back({n, "tol/<b>", v});
  return cs;
}

void header(std::ostream& out) {
  out << "study,seed,stiffness,integrator,knob,value,ok,traj_cpu,traj_evals,traj_err_r,"
         "traj_err_theta,cpu,evals,steps,mean_rate,se_rate,mean_P,se_P,mean_Z,se_Z,mean_S2,"
         "se_S2,arrested,arrest_strain,max_overlap,error,sigma,verdict\n";
}

void row(std::ostream& out, const std::string& study, unsigned seed, double k, const Case& c,
         const Trajectory& tr, std::pair<double, double> err, const Outcome& o) {
  std::string e = tr.error.empty() ? o.error : tr.error;
  std::replace(e.begin(), e.end(), ',', ';');
  std::replace(e.begin(), e.end(), '\n', ' ');
  out << study << "," << seed << "," << k << "," << c.integrator << "," << c.knob << "," << c.value
      << "," << ((tr.ok && o.ok) ? 1 : 0) << "," << tr.cpu << "," << tr.evaluations << ","
      << err.first << "," << err.second << "," << o.cpu << "," << o.evaluations << "," << o.steps
      << "," << o.summary.mean_rate << "," << o.se_rate << "," << o.summary.mean_pressure << ","
      << o.se_P << "," << o.summary.mean_Z << "," << o.se_Z << "," << o.summary.mean_S2 << ","
      << o.se_S2 << "," << (o.summary.arrested ? 1 : 0) << "," << o.summary.arrest_strain << ","
      << o.max_overlap << "," << e << "," << o.sigma << "," << o.summary.verdict << "\n";
  out.flush();
}

}  // namespace

/// Whether case c is selected by --only (empty: every case).
bool selected(const std::vector<std::string>& only, const Case& c) {
  if (only.empty()) return true;
  for (const std::string& o : only) {
    const auto colon = o.find(':');
    if (o.substr(0, colon) != c.integrator) continue;
    if (colon == std::string::npos) return true;
    if (std::abs(std::stod(o.substr(colon + 1)) - c.value) <= 1e-9 * std::abs(c.value)) return true;
  }
  return false;
}

int main(int argc, char** argv) {
  StudyScene sc;
  std::vector<std::string> only;
  Case reference{"runge_kutta_dopri5", "tol/<b>", 1e-8};
  {  // options first, then the positional arguments
    std::vector<char*> rest;
    for (int a = 0; a < argc; ++a) {
      const std::string arg = argv[a];
      auto value = [&](const char* key) -> const char* {
        const std::string k = key;
        return arg.rfind(k, 0) == 0 ? argv[a] + k.size() : nullptr;
      };
      if (const char* v = value("--only=")) {
        std::stringstream list(v);
        for (std::string item; std::getline(list, item, ',');)
          if (!item.empty()) only.push_back(item);
      } else if (const char* v2 = value("--phi=")) {
        sc.phi = std::stod(v2);
      } else if (const char* v3 = value("--sigma-scale=")) {
        sc.sigma_scales.clear();
        std::stringstream list(v3);
        for (std::string item; std::getline(list, item, ',');)
          if (!item.empty()) sc.sigma_scales.push_back(std::stod(item));
      } else if (const char* v4 = value("--arrest-window=")) {
        sc.arrest_window = std::stod(v4);
      } else if (const char* v5 = value("--reference=")) {
        const std::string r = v5;
        const auto colon = r.find(':');
        if (colon == std::string::npos) {
          std::cerr << "--reference needs name:value\n";
          return 2;
        }
        reference.integrator = r.substr(0, colon);
        reference.value = std::stod(r.substr(colon + 1));
        for (const Case& c : integrator_cases())
          if (c.integrator == reference.integrator) reference.knob = c.knob;
      } else if (arg.rfind("--", 0) == 0) {
        std::cerr << "unknown option " << arg << "\n";
        return 2;
      } else {
        rest.push_back(argv[a]);
      }
    }
    argc = static_cast<int>(rest.size());
    for (int a = 0; a < argc; ++a) argv[a] = rest[a];
  }
  if (argc < 3) {
    std::cerr
        << "usage: " << argv[0]
        << " integrators|stiffness|implicit OUT.csv [particles seeds strain_fwd strain_rev "
           "shear_rate [k seed]] [--only=LIST] [--phi=X] [--sigma-scale=X,...] [--arrest-window=W] "
           "[--reference=N:V]\n";
    return 2;
  }
  const std::string study = argv[1];
  int seeds = 2;
  if (argc > 3) sc.particles = std::stoi(argv[3]);
  if (argc > 4) seeds = std::stoi(argv[4]);
  if (argc > 5) sc.strain_fwd = std::stod(argv[5]);
  if (argc > 6) sc.strain_rev = std::stod(argv[6]);
  if (argc > 7) sc.shear_rate = std::stod(argv[7]);
  std::ofstream out(argv[2]);
  out.precision(10);
  header(out);
  std::vector<double> stiffnesses = {1e3};
  if (study == "stiffness") stiffnesses = {1e2, 1e3, 1e4};
  if (study == "implicit" && argc > 8) stiffnesses = {std::stod(argv[8])};
  for (int s = 0; s < seeds; ++s) {
    const unsigned first_seed = argc > 9 ? static_cast<unsigned>(std::stoul(argv[9])) : 1000u;
    const unsigned seed = first_seed + static_cast<unsigned>(s);
    for (double k : stiffnesses) {
      sc.stiffness = k;
      const Prepared prepared = prepare(sc, seed);
      std::cerr << "seed " << seed << " k/P " << k << ": prepared in " << prepared.prep_cpu
                << " s CPU, sigma " << prepared.progress.sigma << ", rate "
                << prepared.progress.reference_rate << ", t_c " << prepared.t_contact << "\n";
      for (double scale : sc.sigma_scales) {
        Prepared p = prepared;
        p.progress.sigma *= scale;
        if (sc.sigma_scales.size() > 1 || scale != 1.0)
          std::cerr << " sigma = " << scale << " x prepared = " << p.progress.sigma << "\n";
        std::vector<Case> cases;
        if (study == "integrators") {
          for (const Case& c : integrator_cases())
            if (selected(only, c)) cases.push_back(c);
        } else if (study == "implicit") {
          // Issue 8: explicit Euler at the default 0.2 t_c (the reference of the trajectory
          // error) against implicit Euler at three caps on the strain per step.
          cases = {{"euler", "dt/t_c", 0.2},
                   {"implicit_euler", "strain/step", 1e-3},
                   {"implicit_euler", "strain/step", 3e-3},
                   {"implicit_euler", "strain/step", 3e-4}};
        } else {
          // The app's default integrator at every stiffness: Euler at 0.2 t_c.
          cases = {{"euler", "dt/t_c", 0.2}};
        }
        if (study == "integrators") cases.insert(cases.begin(), reference);
        Trajectory ref_tr;
        for (const Case& c : cases) {
          Trajectory tr;
          Outcome o;
          dispatch(c.integrator, [&]<class I>() {
            tr = run_short<I>(p, sc, c);
            o = run_protocol<I>(p, sc, c);
          });
          if (&c == &cases.front()) ref_tr = tr;
          const auto err = trajectory_error(p, tr.x, ref_tr.x);
          row(out, study, seed, k, c, tr, err, o);
          std::cerr << "  " << c.integrator << " " << c.knob << "=" << c.value << ": cpu "
                    << tr.cpu + o.cpu << " s, traj err " << err.first << ", rate "
                    << o.summary.mean_rate << ", Z " << o.summary.mean_Z << ", "
                    << o.summary.verdict << (o.ok && tr.ok ? "" : " FAILED: " + o.error + tr.error)
                    << "\n";
        }
      }
    }
  }
  return 0;
}
