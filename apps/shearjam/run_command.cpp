// `shearjam run`: the shear-reversal study on a scene, from preparation to figures.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/program_options.hpp>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "commands.hpp"
#include "default_scene.hpp"
#include "variants.hpp"

namespace shearjam::app {
namespace {

namespace fs = std::filesystem;
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::localtime(&now));
  return buf;
}

void write_meta(const RunContext& ctx, const Variant& v, const std::vector<RealizationResult>& r,
                double wall_seconds, const std::string& status) {
  nlohmann::json j;
  j["version"] = SHEARJAM_VERSION;
  j["git_revision"] = git_revision();
  j["variant"] = v.type_name;
  j["status"] = status;
  j["wall_clock_seconds"] = wall_seconds;
  double cpu = 0.0;
  nlohmann::json reals = nlohmann::json::array();
  for (std::size_t k = 0; k < r.size(); ++k) {
    cpu += r[k].cpu_seconds;
    reals.push_back({{"realization", k},
                     {"seed", r[k].seed},
                     {"cpu_seconds", r[k].cpu_seconds},
                     {"steps", r[k].steps},
                     {"ok", r[k].ok},
                     {"error", r[k].error}});
    if (!r[k].stepper.empty()) {
      nlohmann::json counts = nlohmann::json::object();
      for (const auto& [name, count] : r[k].stepper) counts[name] = count;
      reals.back()["stepper"] = counts;
    }
  }
  j["cpu_seconds"] = cpu;
  j["realizations"] = reals;
  const auto tmp = ctx.output / "meta.json.tmp";
  std::ofstream(tmp) << j.dump(2) << "\n";
  fs::rename(tmp, ctx.output / "meta.json");
}

void write_summary_csv(const RunContext& ctx, const std::vector<RealizationResult>& r) {
  std::ostringstream out;
  out.precision(10);
  out << "realization,seed,verdict,arrested,arrest_strain,mean_shear_rate,mean_pressure,mean_Z,"
         "mean_theta_deg,mean_S2,second_verdict\n";
  for (std::size_t k = 0; k < r.size(); ++k) {
    const auto& s = r[k].summary;
    out << k << "," << r[k].seed << "," << (r[k].ok ? s.verdict : "failed: see error.txt") << ","
        << (s.arrested ? 1 : 0) << "," << s.arrest_strain << "," << s.mean_rate << ","
        << s.mean_pressure << "," << s.mean_Z << "," << s.mean_theta << "," << s.mean_S2 << ","
        << s.second_verdict << "\n";
  }
  const auto tmp = ctx.output / "summary.csv.tmp";
  std::ofstream(tmp) << out.str();
  fs::rename(tmp, ctx.output / "summary.csv");
}

std::string plot_script() {
  for (const char* p :
       {SHEARJAM_SOURCE_DIR "/scripts/plot_run.py", SHEARJAM_INSTALL_DATADIR "/plot_run.py"})
    if (fs::exists(p)) return p;
  return {};
}

void make_figures(const RunContext& ctx) {
  const std::string script = plot_script();
  if (script.empty()) {
    std::cerr << "shearjam run: plot script not found; no figures\n";
    return;
  }
  // Debian's interpreter carries python3-matplotlib; a python3 earlier on PATH may not.
  const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd =
      python + " '" + script + "' '" + ctx.output.string() + "'" + (ctx.quiet ? " >/dev/null" : "");
  if (std::system(cmd.c_str()) != 0)
    std::cerr << "shearjam run: the plot script failed (python3 with matplotlib and numpy is "
                 "needed for figures); the data are complete\n";
}

const char* phase_name(int p) {
  switch (p) {
    case 0:
      return "preparing";
    case 1:
      return "forward";
    case 2:
      return "reversed";
    case 3:
      return "2nd reversal";
    case 4:
      return "done";
  }
  return "waiting";
}

}  // namespace

int run_command(const std::vector<std::string>& args) {
  namespace po = boost::program_options;
  po::options_description opts(
      "Usage: shearjam run [--config scene.ini] [--set KEY=VALUE ...] [--output DIR]\n"
      "       shearjam run --resume DIR\n\n"
      "Runs the paper's protocol: random placement, preparation at imposed pressure until phi is\n"
      "reached, constant-stress shear, reversal(s), arrest detection; writes scene.ini,\n"
      "meta.json, summary.csv, realization_NNN/{timeseries.csv, preparation.csv, snapshots.xyz,\n"
      "summary.json} and figures. Without --config it runs the embedded default scene.\n\n"
      "Options");
  opts.add_options()("help,h", "show this help and the scene keys")(
      "config,c", po::value<std::string>(), "scene file (INI: key = value)")(
      "set,s", po::value<std::vector<std::string>>()->composing(), "override a key: KEY=VALUE")(
      "output,o", po::value<std::string>(), "run directory (default runs/run-DATE-TIME)")(
      "resume", po::value<std::string>(), "continue the run in DIR from its checkpoints")(
      "force", "replace an existing run directory")("quiet,q", "no progress line");
  // Not in --help: for the end-to-end test of the non-finite-number path only
  // (tests/app_end_to_end.sh). PARTICLE@TIME: after the first time-series row at or after TIME,
  // the x of PARTICLE is set to NaN between two steps.
  po::options_description hidden;
  hidden.add_options()("test-inject-nan", po::value<std::string>());
  po::options_description all;
  all.add(opts).add(hidden);
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(args).options(all).run(), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "shearjam run: " << e.what() << "\n";
    return 2;
  }
  if (vm.count("help")) {
    std::cout << opts << "\nScene keys (name = default, meaning):\n"
              << scene_keys_help() << "\nThe embedded default scene (used without --config):\n"
              << default_scene_ini;
    return 0;
  }

  RunContext ctx;
  ctx.quiet = vm.count("quiet") > 0 || !isatty(STDERR_FILENO);
  if (vm.count("test-inject-nan")) {
    const std::string v = vm["test-inject-nan"].as<std::string>();
    const auto at = v.find('@');
    try {
      std::size_t used = 0;
      ctx.inject_nan.particle = std::stol(v.substr(0, at), &used);
      if (at == std::string::npos || used != at || ctx.inject_nan.particle < 0)
        throw std::invalid_argument(v);
      ctx.inject_nan.time = std::stod(v.substr(at + 1));
    } catch (const std::exception&) {
      std::cerr << "shearjam run: --test-inject-nan = '" << v
                << "' (allowed: PARTICLE@TIME, PARTICLE >= 0)\n";
      return 2;
    }
  }
  try {
    if (vm.count("resume")) {
      if (vm.count("config") || vm.count("set") || vm.count("output")) {
        std::cerr << "shearjam run: --resume takes the scene from DIR/scene.ini; --config, --set "
                     "and --output are not allowed with it\n";
        return 2;
      }
      ctx.output = vm["resume"].as<std::string>();
      if (!fs::exists(ctx.output / "scene.ini")) {
        std::cerr << "shearjam run: --resume " << ctx.output << ": no scene.ini there\n";
        return 2;
      }
      read_scene_file(ctx.scene, (ctx.output / "scene.ini").string());
      ctx.resume = true;
    } else {
      if (vm.count("config")) {
        read_scene_file(ctx.scene, vm["config"].as<std::string>());
      } else {
        const auto tmp =
            fs::temp_directory_path() / ("shearjam-default-" + std::to_string(::getpid()) + ".ini");
        std::ofstream(tmp) << default_scene_ini;
        try {
          read_scene_file(ctx.scene, tmp.string());
        } catch (...) {
          fs::remove(tmp);
          throw;
        }
        fs::remove(tmp);
      }
      if (vm.count("set"))
        for (const auto& a : vm["set"].as<std::vector<std::string>>()) apply_override(ctx.scene, a);
      ctx.output = vm.count("output") ? fs::path(vm["output"].as<std::string>())
                                      : fs::path("runs") / ("run-" + timestamp());
    }
    validate_scene(ctx.scene);
  } catch (const SceneError& e) {
    std::cerr << "shearjam run: " << e.what() << "\n";
    return 2;
  }
  std::string nearest;
  const Variant* variant = find_variant(ctx.scene, nearest);
  if (!variant) {
    std::cerr << "shearjam run: the combination shape = " << ctx.scene.shape
              << ", wall_shape = " << ctx.scene.resolved_wall_shape()
              << ", hydrodynamics = " << ctx.scene.hydrodynamics
              << ", contact_law = " << ctx.scene.contact_law
              << ", integrator = " << ctx.scene.integrator
              << " is not compiled in.\nNearest compiled variant: " << nearest
              << "\nTo compile it, build a custom variant (examples/custom_variant: one line "
                 "naming Simulation<Shape, ContactLaw, Hydrodynamics, Boundary, Integrator>); "
                 "'shearjam info' lists the compiled variants.\n";
    return 2;
  }
  if (variant->dt_limit_tc > 0.0 && ctx.scene.dt > 0.0) {
    const double t_c = variant->contact_time_floor(ctx.scene);
    const double limit = variant->dt_limit_tc * t_c;
    if (ctx.scene.dt > limit) {
      std::ostringstream msg;
      msg.precision(4);
      msg << "key 'dt' = " << ctx.scene.dt
          << " is above the stability limit of integrator = " << ctx.scene.resolved_integrator()
          << " (allowed: 0 (automatic, 0.2 t_c) or (0, " << variant->dt_limit_tc << " t_c] = (0, "
          << limit << "]; t_c = min drag / k = " << t_c
          << " for the smallest allowed particle, a = size_min <a> = " << ctx.scene.size_min
          << ", k = stiffness x pressure = " << ctx.scene.stiffness * ctx.scene.pressure
          << "; a larger step lets contacts overshoot and bodies tunnel into the packing)";
      std::cerr << "shearjam run: " << msg.str() << "\n";
      return 2;
    }
  }
  if (ctx.scene.boundary == "none") {
    std::cerr << "shearjam run: boundary = none runs no reversal protocol (it has no walls to "
                 "load); use the library's Unbounded boundary for single-particle studies\n";
    return 2;
  }

  // ---- the run directory ------------------------------------------------------------------------
  if (!ctx.resume) {
    if (fs::exists(ctx.output)) {
      if (!vm.count("force")) {
        std::cerr << "shearjam run: " << ctx.output
                  << " exists; use --resume to continue it or --force to replace it\n";
        return 2;
      }
      fs::remove_all(ctx.output);
    }
    fs::create_directories(ctx.output);
    std::ofstream(ctx.output / "scene.ini") << scene_to_ini(ctx.scene);
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ctx.stop = &g_stop;

  const int n = ctx.scene.realizations;
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int workers = std::min(n, ctx.scene.threads > 0 ? ctx.scene.threads : hw);
  std::vector<RealizationResult> results(n);
  std::vector<RealizationStatus> status(n);
  std::atomic<int> next{0};
  const auto t0 = std::chrono::steady_clock::now();
  if (!ctx.quiet)
    std::cerr << "shearjam run: " << variant->type_name << ", " << n << " realization(s) on "
              << workers << " thread(s) -> " << ctx.output.string() << "\n";
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (int k = next++; k < n && !g_stop.load(); k = next++)
        results[k] = variant->run(ctx, k, status[k]);
    });
  std::atomic<bool> finished{false};
  std::thread progress;
  if (!ctx.quiet)
    progress = std::thread([&] {
      while (!finished.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        int done = 0;
        std::ostringstream line;
        line.precision(3);
        for (int k = 0; k < n; ++k) {
          const int ph = status[k].phase.load();
          if (ph == 4) ++done;
          if (ph >= 0 && ph < 4)
            line << " | #" << k << " " << phase_name(ph) << " strain " << status[k].strain.load()
                 << " rate " << status[k].rate.load() << " phi " << status[k].phi.load();
        }
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::string text =
            "\r[" + std::to_string(done) + "/" + std::to_string(n) + " done, " +
            std::to_string(static_cast<int>(el)) + " s" +
            (done > 0
                 ? ", about " + std::to_string(static_cast<int>(el * (n - done) / done)) + " s left"
                 : std::string()) +
            "]" + line.str();
        if (text.size() > 160) text.resize(160);
        std::cerr << text << "\033[K" << std::flush;
      }
      std::cerr << "\n";
    });
  for (auto& t : pool) t.join();
  finished.store(true);
  if (progress.joinable()) progress.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  int failed = 0;
  for (int k = 0; k < n; ++k) {
    if (!results[k].ok) {
      ++failed;
      if (!g_stop.load())
        std::cerr << "shearjam run: realization " << k << " failed: " << results[k].error << "\n";
    }
  }
  if (g_stop.load()) {
    write_meta(ctx, *variant, results, wall, "interrupted");
    std::cerr << "shearjam run: interrupted; checkpoints written. Continue with: shearjam run "
                 "--resume "
              << ctx.output.string() << "\n";
    return 130;
  }
  const bool all_bad_input = std::all_of(results.begin(), results.end(),
                                         [](const RealizationResult& r) { return r.bad_input; });
  if (all_bad_input && !ctx.resume) {
    // The scene cannot be run at all: report it like any invalid key and leave nothing behind.
    std::error_code ec;
    fs::remove_all(ctx.output, ec);
    std::cerr << "shearjam run: " << results.front().error << "\n";
    return 2;
  }
  write_summary_csv(ctx, results);
  write_meta(ctx, *variant, results, wall, failed ? "failed" : "done");
  if (ctx.scene.figures) make_figures(ctx);
  if (!ctx.quiet) {
    std::cerr << "shearjam run: done in " << std::fixed << std::setprecision(1) << wall
              << " s; verdicts:\n";
    for (int k = 0; k < n; ++k)
      std::cerr << "  realization " << k << ": "
                << (results[k].ok ? results[k].summary.verdict : "failed") << "\n";
  }
  return failed ? 3 : 0;
}

}  // namespace shearjam::app
