// Implicit against explicit Euler as a function of the viscous number J and of k / P (issue 8).
//
// A plain main() program (bench/CMakeLists.txt links every *_bench.cpp against Google Benchmark;
// nothing of it is used here). Scene of the accuracy study (accuracy_study_bench.cpp): ellipses
// alpha = 3 between rough walls of alpha = 3 ellipses, a/<a> uniform in [0.5, 1.5], eta_f = 1,
// <a> = 1. Driving: pressure control, P_ext = 1 and an imposed shear rate, so that
//   J = eta_f gammadot <a> / P_ext = gammadot
// is set directly (the packing fraction follows: denser at lower J), at k / P_ext = k.
//
// Per k: one placement (seed), compressed at J = the largest J for a strain of 3 with the
// implicit stepper; then for every J in decreasing order, from the previous J's end state: a
// warm-up strain of 0.5 (implicit), then from that same state
//   implicit  ImplicitEuler (max_strain_step from the list strain_caps, contact_change_target
//             0.015, abs_tol 1e-6 <b>) for `strain` strain units,
//   explicit  Euler at dt = 0.2 t_c (the app's default) for the same strain or until
//             `explicit_budget` CPU seconds are spent (then only its cost per strain is
//             meaningful),
// with a row every 0.01 strain: phi, the shear stress s = -F_top,x / L, the wall pressure
// P = F_top,y / L, Z (wall contacts counted once), S2 (centre band). Means and block standard
// errors (10 blocks) over the rows; CPU time by std::clock (this process, one thread).
//
// With a solver list (block_ldlt, ldlt, llt, cg_ichol, cg_diagonal: jacobian/block_ldlt.hpp,
// jacobian/linear_solvers.hpp) the implicit runs are repeated from the same state with each
// linear solver for the Newton matrix; their rows are named implicit_euler:SOLVER (plain
// implicit_euler is block_ldlt, the default). A
// solver name ending in _full factorises at every Newton iteration (reuse_factorization off;
// the default reuses a step's factorisation for its chord iterations). An explicit budget of 0
// skips the explicit runs.
//
//   implicit_study_bench OUT.csv [particles strain explicit_budget k_list J_list strain_caps
//                                 solver_list]
//   e.g. implicit_study_bench out.csv 100 1.0 60 1e3,1e4 1e-2,1e-3,1e-4 1e-3
//        implicit_study_bench solvers.csv 400 0.1 0 1e3 1e-3 3e-4 ldlt,llt,cg_ichol,cg_diagonal
//        implicit_study_bench chord.csv 900 0.05 0 1e3 1e-3 3e-4 block_ldlt_full,block_ldlt
#include <algorithm>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iostream>
#include <policies/boundary/rough_walls.hpp>
#include <policies/contact/hookean.hpp>
#include <policies/hydro/stokes_drag.hpp>
#include <policies/integrator/fixed_step.hpp>
#include <policies/integrator/implicit_euler.hpp>
#include <policies/shape/ellipse.hpp>
#include <random>
#include <shearjam/observables/observables.hpp>
#include <shearjam/protocol/placement.hpp>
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

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) v.push_back(std::stod(item));
  return v;
}

struct Scene {
  std::vector<sj::Ellipse> shapes;
  Walls walls;
  double mean_b = 0.0, t_contact = 0.0;
};

System make_system(const Scene& sc, double k, sj::Driving d) {
  sj::StokesDrag hydro(sj::StokesDrag::params{1.0});
  sj::Particles<sj::Ellipse, sj::StokesDrag> particles;
  for (const auto& s : sc.shapes) particles.add(s, hydro);
  System::params prm;
  prm.eta_f = 1.0;
  prm.skin = 0.3;
  return System(std::move(particles), sc.walls, sj::Hookean({k}), hydro, prm, d);
}

sj::IntegratorSettings implicit_settings(const Scene& sc, double cap) {
  sj::IntegratorSettings is;
  is.dt = 0.2 * sc.t_contact;
  is.abs_tol = 1e-6 * sc.mean_b;
  is.rel_tol = 0.0;
  is.max_strain_step = cap;
  return is;
}

/// Block-averaged mean and standard error (bench/support/block_mean.hpp); {NAN, NAN} when short.
std::pair<double, double> block_mean(const std::vector<double>& v) {
  return shearjam::bench::block_mean(v, {NAN, NAN});
}

struct Outcome {
  double strain = 0.0, cpu = 0.0;
  long steps = 0, evaluations = 0;
  std::vector<double> phi, s, P, Z, S2;
  std::string error;
  sj::ImplicitEulerStats stats;
};

/// Runs sim at shear rate J for `strain` (or until budget CPU seconds), a row per 0.01 strain.
template <class S>
Outcome run(S& sim, double J, double strain, double budget) {
  Outcome o;
  const double L = sim.system().boundary().length();
  const double row = 0.01 / J;
  const int rows = static_cast<int>(std::lround(strain / 0.01));
  const long evals0 = sim.system().last_evaluation().evaluations;
  const double c0 = cpu_seconds();
  try {
    for (int r = 0; r < rows; ++r) {
      o.steps += sim.advance_to(sim.time() + row);
      o.strain += 0.01;
      const sj::Observables ob = sj::measure(sim, {});
      const auto& rec = sim.system().last_evaluation();
      o.phi.push_back(ob.phi);
      o.s.push_back(-rec.force_top.x() / L);
      o.P.push_back(ob.pressure_top);
      o.Z.push_back(ob.Z);
      o.S2.push_back(ob.S2);
      if (cpu_seconds() - c0 > budget) break;
    }
  } catch (const std::exception& e) {
    o.error = e.what();
  }
  o.cpu = cpu_seconds() - c0;
  o.evaluations = sim.system().last_evaluation().evaluations - evals0;
  if constexpr (requires { sim.stepping().stats(); }) o.stats = sim.stepping().stats();
  return o;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "na";
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

/// The first `rows` rows of an outcome (the window another run covered).
Outcome first_rows(const Outcome& o, std::size_t rows) {
  Outcome w = o;
  for (auto* v : {&w.phi, &w.s, &w.P, &w.Z, &w.S2}) v->resize(std::min(rows, v->size()));
  w.strain = 0.01 * static_cast<double>(w.phi.size());
  w.cpu = o.cpu * w.strain / o.strain;  // pro rata
  return w;
}

void row(std::ostream& out, double k, double J, const std::string& method, double knob,
         const Outcome& o) {
  std::string e = o.error;
  std::replace(e.begin(), e.end(), ',', ';');
  std::replace(e.begin(), e.end(), '\n', ' ');
  out << num(k) << "," << num(J) << "," << method << "," << num(knob) << "," << num(o.strain) << ","
      << num(o.cpu) << "," << num(o.strain > 0 ? o.cpu / o.strain : NAN) << "," << o.steps << ","
      << o.evaluations << "," << o.stats.newton_iterations << ","
      << o.stats.rejected_newton + o.stats.rejected_contacts + o.stats.rejected_strain;
  for (const auto* v : {&o.phi, &o.s, &o.P, &o.Z, &o.S2}) {
    const auto [m, se] = block_mean(*v);
    out << "," << num(m) << "," << num(se);
  }
  out << "," << e << "\n";
  out.flush();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr
        << "usage: " << argv[0]
        << " OUT.csv [particles strain explicit_budget_s k_list J_list strain_caps solver_list]\n";
    return 2;
  }
  int particles = argc > 2 ? std::stoi(argv[2]) : 100;
  const double strain = argc > 3 ? std::stod(argv[3]) : 1.0;
  const double budget = argc > 4 ? std::stod(argv[4]) : 60.0;
  const auto ks = parse_list(argc > 5 ? argv[5] : "1e3,1e4");
  const auto Js = parse_list(argc > 6 ? argv[6] : "1e-2,1e-3,1e-4");
  const auto caps = parse_list(argc > 7 ? argv[7] : "3e-4");
  std::vector<std::string> solvers;
  {
    std::stringstream in(argc > 8 ? argv[8] : "block_ldlt");
    std::string item;
    while (std::getline(in, item, ',')) solvers.push_back(item);
  }
  auto base_of = [](const std::string& name) {
    const std::string suffix = "_full";
    return name.size() > suffix.size() && name.ends_with(suffix)
               ? name.substr(0, name.size() - suffix.size())
               : name;
  };
  for (const auto& name : solvers)
    if (const std::string b = base_of(name);
        b != "block_ldlt" && b != "ldlt" && b != "llt" && b != "cg_ichol" && b != "cg_diagonal") {
      std::cerr << "unknown solver '" << name
                << "' (block_ldlt, ldlt, llt, cg_ichol, cg_diagonal, each optionally with _full)\n";
      return 2;
    }
  std::ofstream out(argv[1]);
  out << "k_over_P,J,method,knob,strain,cpu,cpu_per_strain,steps,evaluations,newton_iterations,"
         "rejected,phi,se_phi,shear_stress,se_shear_stress,P,se_P,Z,se_Z,S2,se_S2,error\n";
  for (double k : ks) {
    std::mt19937_64 rng(1000);
    sj::PlacementSettings pls;
    pls.particles = particles;
    pls.aspect_ratio = 3.0;
    pls.wall_aspect_ratio = 3.0;
    pls.phi_initial = 0.4;
    pls.box_aspect = 0.4 / 0.84;
    auto placed = sj::place_between_walls<sj::Ellipse, sj::Ellipse>(pls, rng);
    Scene sc{placed.shapes, placed.walls, 0.0, sj::infinity};
    sj::StokesDrag hydro(sj::StokesDrag::params{1.0});
    for (const auto& s : sc.shapes) {
      const auto c = hydro.constants(s.length(), s.width());
      const double R = s.bounding_radius();
      sc.t_contact = std::min({sc.t_contact, c.zeta_a / k, c.zeta_b / k, c.zeta_Mr / (k * R * R)});
      sc.mean_b += s.width();
    }
    sc.mean_b /= static_cast<double>(sc.shapes.size());
    // Compression at the largest J.
    const double J0 = Js.front();
    Sim<sj::ImplicitEuler> prep(make_system(sc, k, {sj::Control::pressure, J0, 1.0, 0.0}),
                                placed.state, implicit_settings(sc, 1e-3));
    const double c0 = cpu_seconds();
    prep.advance_to(3.0 / J0);
    sj::state_type x = prep.state();
    double t = prep.time();
    std::cerr << "k/P " << k << ": compressed in " << cpu_seconds() - c0 << " s CPU, phi "
              << sj::measure(prep, {}).phi << ", t_c " << sc.t_contact << "\n";
    for (double J : Js) {
      const sj::Driving d{sj::Control::pressure, J, 1.0, 0.0};
      Sim<sj::ImplicitEuler> warm(make_system(sc, k, d), x, implicit_settings(sc, 1e-3), t);
      warm.advance_to(t + 0.5 / J);
      x = warm.state();
      t = warm.time();
      Outcome oe;
      if (budget > 0.0) {
        sj::IntegratorSettings es;
        es.dt = 0.2 * sc.t_contact;
        Sim<sj::Euler> expl(make_system(sc, k, d), x, es, t);
        oe = run(expl, J, strain, budget);
        row(out, k, J, "euler", 0.2, oe);
        std::cerr << "  J " << J << " euler 0.2 t_c: " << oe.cpu / oe.strain << " s/strain over "
                  << oe.strain << " strain, phi " << block_mean(oe.phi).first << " " << oe.error
                  << "\n";
      }
      for (double cap : caps) {
        for (const auto& name : solvers) {
          const std::string base = base_of(name);
          sj::IntegratorSettings is = implicit_settings(sc, cap);
          is.reuse_factorization = base == name;
          auto implicit_run = [&]<class Solver>() {
            Sim<sj::ImplicitEulerWith<Solver>> impl(make_system(sc, k, d), x, is, t);
            return run(impl, J, strain, 1e9);
          };
          const Outcome oi =
              base == "ldlt"          ? implicit_run.operator()<sj::SimplicialLdltSolver>()
              : base == "llt"         ? implicit_run.operator()<sj::SimplicialLltSolver>()
              : base == "cg_ichol"    ? implicit_run.operator()<sj::CgIncompleteCholeskySolver>()
              : base == "cg_diagonal" ? implicit_run.operator()<sj::CgDiagonalSolver>()
                                      : implicit_run.operator()<sj::BlockLdltSolver>();
          const std::string method =
              name == "block_ldlt" ? "implicit_euler" : "implicit_euler:" + name;
          row(out, k, J, method, cap, oi);
          // The same strain window as the explicit run, for a like-for-like comparison.
          if (budget > 0.0 && oe.phi.size() < oi.phi.size())
            row(out, k, J, method + "_window", cap, first_rows(oi, oe.phi.size()));
          std::cerr << "  J " << J << " " << method << " cap " << cap << ": " << oi.cpu / oi.strain
                    << " s/strain, steps " << oi.steps << ", factorisations "
                    << oi.stats.newton_iterations << ", patterns " << oi.stats.patterns
                    << ", chord iterations " << oi.stats.chord_iterations << " ("
                    << oi.stats.chord_restarts << " refused), backtracks " << oi.stats.backtracks
                    << ", geometric dropped " << oi.stats.geometric_dropped << ", rejected "
                    << oi.stats.rejected_newton + oi.stats.rejected_contacts +
                           oi.stats.rejected_strain
                    << ", phi " << block_mean(oi.phi).first << " " << oi.error << "\n";
        }
      }
    }
  }
  return 0;
}
