// `shearjam sweep`: a study file expanded into one run directory per point and realization, run
// by an engine: local processes, GNU parallel (also over ssh hosts) or a Slurm job array. Every
// engine runs the same task, `shearjam sweep --output DIR --run-task INDEX`, which skips a
// finished run, resumes an interrupted one from its checkpoints and starts one never started.
#include <fcntl.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <boost/program_options.hpp>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "study.hpp"
#include "variants.hpp"

extern char** environ;

namespace shearjam::app {
namespace {

namespace fs = std::filesystem;
using study::RunState;

volatile std::sig_atomic_t g_sweep_stop = 0;
extern "C" void on_sweep_signal(int) { g_sweep_stop = 1; }

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text_atomically(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  std::ofstream(tmp, std::ios::binary) << text;
  fs::rename(tmp, p);
}

std::string now_text() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&now));
  return buf;
}

std::string host_name() {
  char buf[256] = {};
  ::gethostname(buf, sizeof buf - 1);
  return buf;
}

fs::path this_binary() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the path of the shearjam binary");
  return p;
}

// ---- one run: what every engine's task does ---------------------------------------------------

int run_task(const fs::path& dir, int index) {
  const auto manifest = study::read_manifest(dir);
  const auto row = std::find_if(manifest.rows.begin(), manifest.rows.end(),
                                [&](const study::ManifestRow& r) { return r.index == index; });
  if (row == manifest.rows.end()) {
    std::cerr << "shearjam sweep --run-task " << index << ": no such run in " << dir
              << "/manifest.csv (allowed: 0 to " << manifest.rows.size() - 1 << ")\n";
    return 2;
  }
  const fs::path run_dir = dir / row->directory;
  const int lock =
      ::open((run_dir / study::lock_file_name).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock < 0) {
    std::cerr << "shearjam sweep: cannot open " << run_dir / study::lock_file_name << "\n";
    return 3;
  }
  if (::flock(lock, LOCK_EX | LOCK_NB) != 0) {
    std::cerr << "shearjam sweep: run " << row->id << " is being run by another task; skipped\n";
    return 0;
  }
  const auto status = study::run_status(run_dir, /*check_lock=*/false);  // the lock is ours
  if (status.state == RunState::done || status.state == RunState::failed) {
    std::cerr << "shearjam sweep: run " << row->id << " finished earlier ("
              << study::state_name(status.state) << "); skipped\n";
    return 0;
  }
  // From here on everything the run prints goes to its own log.
  const int log =
      ::open((run_dir / "task.log").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log >= 0) {
    std::cout.flush();
    std::cerr.flush();
    ::dup2(log, STDOUT_FILENO);
    ::dup2(log, STDERR_FILENO);
    ::close(log);
  }
  std::error_code ec;
  fs::remove(run_dir / "task_exit", ec);
  std::cerr << "== shearjam sweep task " << index << " (" << row->id << ") on " << host_name()
            << " at " << now_text() << ": "
            << (status.state == RunState::interrupted ? "continues (" + status.reason + ")"
                                                      : std::string("starts"))
            << "\n";
  int rc = 3;
  try {
    // The run directory holds the resolved scene.ini written by the sweep; --resume reads it,
    // resumes each realization from its checkpoint and starts one without a checkpoint afresh,
    // and (unlike a fresh run) keeps the directory when the scene fails at run time.
    rc = run_command({"--resume", run_dir.string(), "--quiet"});
  } catch (const std::exception& e) {
    std::cerr << "shearjam sweep task: " << e.what() << "\n";
    rc = 3;
  }
  std::cerr << "== task " << index << " ended at " << now_text() << " with exit code " << rc
            << "\n";
  std::ofstream(run_dir / "task_exit") << rc << "\n";
  return rc;
}

// ---- the sweep directory ----------------------------------------------------------------------

struct Counts {
  std::map<RunState, int> by_state;
  std::vector<int> to_run;  // indices of runs that are neither finished nor running
};

Counts count_states(const fs::path& dir, const std::vector<study::RunSpec>& runs) {
  Counts c;
  for (const auto& run : runs) {
    const auto s = study::run_status(study::run_directory(dir, run.id));
    ++c.by_state[s.state];
    if (s.state == RunState::not_started || s.state == RunState::interrupted)
      c.to_run.push_back(run.index);
  }
  return c;
}

std::string counts_text(const Counts& c, std::size_t total) {
  std::ostringstream s;
  s << total << " runs:";
  bool first = true;
  for (auto state : {RunState::done, RunState::failed, RunState::running, RunState::interrupted,
                     RunState::not_started}) {
    s << (first ? " " : ", ") << (c.by_state.count(state) ? c.by_state.at(state) : 0) << " "
      << study::state_name(state);
    first = false;
  }
  return s.str();
}

/// Indices as Slurm's --array list: "0-3,7,9-10".
std::string array_list(const std::vector<int>& indices) {
  std::string out;
  for (std::size_t k = 0; k < indices.size();) {
    std::size_t e = k;
    while (e + 1 < indices.size() && indices[e + 1] == indices[e] + 1) ++e;
    if (!out.empty()) out += ',';
    out += std::to_string(indices[k]);
    if (e > k) {
      out += '-';
      out += std::to_string(indices[e]);
    }
    k = e + 1;
  }
  return out;
}

// ---- engines ----------------------------------------------------------------------------------

pid_t spawn(const std::vector<std::string>& argv) {
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawnp(&pid, cargv[0], nullptr, nullptr, cargv.data(), environ) != 0) return -1;
  return pid;
}

int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return 127;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Runs the tasks as processes on this machine, at most `jobs` at once.
void run_local(const fs::path& dir, const fs::path& binary, const std::vector<int>& tasks, int jobs,
               const std::map<int, std::string>& ids, bool quiet) {
  std::map<pid_t, int> active;
  std::size_t next = 0, finished = 0;
  while (finished < tasks.size()) {
    while (!g_sweep_stop && next < tasks.size() && static_cast<int>(active.size()) < jobs) {
      const int index = tasks[next++];
      const pid_t pid = spawn({binary.string(), "sweep", "--output", dir.string(), "--run-task",
                               std::to_string(index)});
      if (pid < 0) throw std::runtime_error("cannot start " + binary.string());
      active[pid] = index;
    }
    if (active.empty()) break;  // stopped: nothing more starts
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) {
        if (g_sweep_stop)
          for (const auto& [child, index] : active) ::kill(child, SIGTERM);
        continue;
      }
      throw std::runtime_error("waitpid failed");
    }
    const auto it = active.find(pid);
    if (it == active.end()) continue;
    const int index = it->second;
    active.erase(it);
    ++finished;
    if (!quiet) {
      const auto s = study::run_status(dir / "runs" / ids.at(index));
      std::cerr << "[" << finished << "/" << tasks.size() << "] " << ids.at(index) << " "
                << study::state_name(s.state) << (s.reason.empty() ? "" : ": " + s.reason) << "\n";
    }
  }
}

bool is_gnu_parallel() {
  FILE* p = ::popen("parallel --version 2>/dev/null", "r");
  if (!p) return false;
  char buf[256] = {};
  const bool gnu = std::fgets(buf, sizeof buf, p) && std::string(buf).find("GNU parallel") == 0;
  ::pclose(p);
  return gnu;
}

std::string sbatch_script(const fs::path& dir, const fs::path& binary,
                          const study::SlurmSettings& slurm, std::size_t runs, int jobs) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
       "# One array task per run of the sweep in this directory (the task index is the row of\n"
       "# manifest.csv). Written by `shearjam sweep --engine slurm`, which submits it with the\n"
       "# unfinished runs only (--array on the sbatch line overrides the one below). You may edit\n"
       "# it and submit it yourself: a task skips a finished run, resumes an interrupted one\n"
       "# from its checkpoints (a task that hits its time limit is stopped with SIGTERM, writes\n"
       "# its checkpoints and resumes when submitted again) and starts one never started.\n"
    << "#SBATCH --job-name=shearjam-sweep\n"
    << "#SBATCH --array=0-" << runs - 1 << (jobs > 0 ? "%" + std::to_string(jobs) : "") << "\n"
    << "#SBATCH --ntasks=1\n"
    << "#SBATCH --output=" << (dir / "logs" / "slurm-%A_%a.out").string() << "\n";
  if (!slurm.time.empty()) s << "#SBATCH --time=" << slurm.time << "\n";
  if (!slurm.cpus_per_task.empty()) s << "#SBATCH --cpus-per-task=" << slurm.cpus_per_task << "\n";
  if (!slurm.partition.empty()) s << "#SBATCH --partition=" << slurm.partition << "\n";
  if (!slurm.mem.empty()) s << "#SBATCH --mem=" << slurm.mem << "\n";
  if (!slurm.account.empty()) s << "#SBATCH --account=" << slurm.account << "\n";
  s << "\nexec " << shell_quote(binary.string()) << " sweep --output " << shell_quote(dir.string())
    << " --run-task \"$SLURM_ARRAY_TASK_ID\"\n";
  return s.str();
}

std::string task_script(const fs::path& dir, const fs::path& binary) {
  return "#!/bin/sh\n# One run of the sweep in this directory: task.sh INDEX (the row of "
         "manifest.csv).\nexec " +
         shell_quote(binary.string()) + " sweep --output " + shell_quote(dir.string()) +
         " --run-task \"$1\"\n";
}

}  // namespace

int sweep_command(const std::vector<std::string>& args) {
  namespace po = boost::program_options;
  po::options_description opts(
      "Usage: shearjam sweep --config study.ini --output DIR [--engine local|parallel|slurm]\n"
      "                      [engine options] [--dry-run] [--retry-failed] [--force]\n"
      "       shearjam sweep --output DIR [...]   continue the sweep in DIR (its study.ini)\n\n"
      "Expands a study (a base scene in [scene], axes 'key = v1, v2, ...' in [sweep], Slurm\n"
      "resources in [slurm]) into one run per point and realization: DIR/runs/ID/scene.ini\n"
      "(every key resolved, realizations = 1, a seed derived from the study seed, point and\n"
      "realization) and DIR/manifest.csv (index, run id, directory, swept values, seed). Every\n"
      "point is validated as `shearjam run` validates a scene before anything is written.\n"
      "Running the same study on DIR again continues it: finished runs are never redone,\n"
      "interrupted ones resume from their checkpoints. 'shearjam collect DIR' reports and "
      "merges.\n\n"
      "Engines: local     processes on this machine (--jobs at once, default: all cores)\n"
      "         parallel  GNU parallel, on this machine or the hosts of --sshloginfile (DIR and\n"
      "                   the binary must be at the same paths on every host)\n"
      "         slurm     a job array, one task per run: DIR/sweep.sbatch, submitted with "
      "sbatch\n\n"
      "Options");
  opts.add_options()("help,h", "show this help")("config,c", po::value<std::string>(),
                                                 "study file (INI: [scene], [sweep], [slurm])")(
      "output,o", po::value<std::string>(), "sweep directory")(
      "engine,e", po::value<std::string>()->default_value("local"), "local, parallel or slurm")(
      "jobs,j", po::value<int>(),
      "runs at once (local: default all cores; parallel: per host; slurm: array throttle)")(
      "sshloginfile", po::value<std::string>(), "parallel: GNU parallel's ssh login file")(
      "time", po::value<std::string>(), "slurm: time limit of each task (overrides [slurm])")(
      "cpus-per-task", po::value<std::string>(), "slurm: CPUs of each task")(
      "partition", po::value<std::string>(), "slurm: partition")("mem", po::value<std::string>(),
                                                                 "slurm: memory of each task")(
      "account", po::value<std::string>(), "slurm: account")(
      "sbatch-arg", po::value<std::vector<std::string>>()->composing(),
      "slurm: one more argument for sbatch (repeatable)")(
      "wait", "slurm: wait until the job array has ended (sbatch --wait)")(
      "dry-run", "write DIR (and the sbatch or parallel script) but run nothing")(
      "retry-failed", "start the failed runs again from scratch")(
      "force", "replace DIR if it holds a different study")("quiet,q", "no progress lines")(
      "run-task", po::value<int>(), "run one run of DIR (what each engine's task calls)");
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(args).options(opts).run(), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "shearjam sweep: " << e.what() << "\n";
    return 2;
  }
  if (vm.count("help")) {
    std::cout << opts
              << "\nStudy file example:\n"
                 "  [scene]\n  aspect_ratio = 3\n  particles = 900\n  realizations = 10\n"
                 "  seed = 1\n  [sweep]\n  phi = 0.862, 0.867, 0.872, 0.877\n"
                 "  [slurm]\n  time = 12:00:00\n  cpus_per_task = 1\n\n"
                 "[scene] takes every key of 'shearjam run --help'; realizations is per point.\n"
                 "Exit codes: 0 done (or submitted), 2 bad input (nothing written), 3 a run "
                 "failed, 130 interrupted.\n";
    return 0;
  }
  if (!vm.count("output")) {
    std::cerr << "shearjam sweep: --output DIR is required\n";
    return 2;
  }
  const fs::path dir = fs::absolute(vm["output"].as<std::string>()).lexically_normal();
  if (vm.count("run-task")) {
    try {
      return run_task(dir, vm["run-task"].as<int>());
    } catch (const SceneError& e) {
      std::cerr << "shearjam sweep: " << e.what() << "\n";
      return 2;
    }
  }

  // ---- the study, validated as a whole before anything is written ------------------------------
  const std::string engine = vm["engine"].as<std::string>();
  if (engine != "local" && engine != "parallel" && engine != "slurm") {
    std::cerr << "shearjam sweep: --engine '" << engine
              << "' is not allowed (allowed: local, parallel, slurm)\n";
    return 2;
  }
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int jobs = engine == "local" ? hw : 0;
  if (vm.count("jobs")) {
    jobs = vm["jobs"].as<int>();
    if (jobs < 1 || jobs > 100000) {
      std::cerr << "shearjam sweep: --jobs " << jobs << " is out of range (allowed: [1, 100000])\n";
      return 2;
    }
  }
  for (const char* only_slurm :
       {"time", "cpus-per-task", "partition", "mem", "account", "sbatch-arg", "wait"})
    if (vm.count(only_slurm) && engine != "slurm") {
      std::cerr << "shearjam sweep: --" << only_slurm << " needs --engine slurm\n";
      return 2;
    }
  if (vm.count("sshloginfile") && engine != "parallel") {
    std::cerr << "shearjam sweep: --sshloginfile needs --engine parallel\n";
    return 2;
  }
  fs::path config;
  if (vm.count("config")) {
    config = vm["config"].as<std::string>();
  } else if (fs::exists(dir / "study.ini")) {
    config = dir / "study.ini";
  } else {
    std::cerr << "shearjam sweep: --config study.ini is required (" << dir
              << " holds no sweep to continue)\n";
    return 2;
  }
  study::Study st;
  std::vector<study::RunSpec> runs;
  try {
    st = study::read_study(config.string());
    const std::map<std::string, std::string> slurm_flags = {{"time", "time"},
                                                            {"cpus-per-task", "cpus_per_task"},
                                                            {"partition", "partition"},
                                                            {"mem", "mem"},
                                                            {"account", "account"}};
    for (const auto& [flag, key] : slurm_flags)
      if (vm.count(flag)) {
        try {
          study::set_slurm_key(st.slurm, key, vm[flag].as<std::string>());
        } catch (const SceneError& e) {
          throw SceneError("--" + flag + ": " + e.what());
        }
      }
    runs = study::expand(st);
    for (const auto& run : runs) {
      if (run.realization != 0) continue;  // every realization of a point has the same scene
      std::string nearest;
      if (!find_variant(run.scene, nearest))
        throw SceneError(
            "point " + std::to_string(run.point) + " (" + study::describe_point(st, run.values) +
            "): the combination shape = " + run.scene.shape + ", wall_shape = " +
            run.scene.resolved_wall_shape() + ", hydrodynamics = " + run.scene.hydrodynamics +
            ", contact_law = " + run.scene.contact_law + ", integrator = " + run.scene.integrator +
            " is not compiled in (nearest: " + nearest + "; 'shearjam info' lists them)");
      if (run.scene.boundary == "none")
        throw SceneError("point " + std::to_string(run.point) +
                         ": key 'boundary' = none runs no reversal protocol (allowed: walls)");
    }
  } catch (const SceneError& e) {
    std::cerr << "shearjam sweep: " << e.what() << "\n";
    return 2;
  }
  if (engine == "parallel" && !is_gnu_parallel()) {
    std::cerr << "shearjam sweep: --engine parallel needs GNU parallel on PATH (Debian: apt-get "
                 "install parallel)\n";
    return 2;
  }
  if (vm.count("sshloginfile") && !fs::exists(vm["sshloginfile"].as<std::string>())) {
    std::cerr << "shearjam sweep: --sshloginfile " << vm["sshloginfile"].as<std::string>()
              << ": no such file\n";
    return 2;
  }

  const std::string manifest = study::manifest_csv(st, runs);
  const std::string study_text = read_text(config);
  const bool quiet = vm.count("quiet") > 0;

  // ---- DIR: new, or the same study continued, or (--force) a different study replaced ---------
  if (fs::exists(dir) && !fs::is_directory(dir)) {
    std::cerr << "shearjam sweep: " << dir << " exists and is not a directory\n";
    return 2;
  }
  bool fresh = !fs::exists(dir) || fs::is_empty(dir);
  if (!fresh) {
    if (!fs::exists(dir / "manifest.csv")) {
      std::cerr << "shearjam sweep: " << dir
                << " exists and is not a sweep directory (no manifest.csv); choose another "
                   "--output\n";
      return 2;
    }
    bool same = read_text(dir / "manifest.csv") == manifest;
    for (std::size_t k = 0; same && k < runs.size(); ++k) {
      const auto scene_file = study::run_directory(dir, runs[k].id) / "scene.ini";
      same = read_text(scene_file) == scene_to_ini(runs[k].scene);
    }
    if (!same) {
      if (!vm.count("force")) {
        std::cerr << "shearjam sweep: " << dir
                  << " holds a different study (its manifest or a run's scene differs); use "
                     "another --output, or --force to replace it\n";
        return 2;
      }
      fs::remove_all(dir);
      fresh = true;
    }
  }
  const fs::path binary = this_binary();
  if (fresh) {
    fs::create_directories(dir / "runs");
    fs::create_directories(dir / "logs");
    for (const auto& run : runs) {
      const auto run_dir = study::run_directory(dir, run.id);
      fs::create_directories(run_dir);
      write_text_atomically(run_dir / "scene.ini", scene_to_ini(run.scene));
    }
    write_text_atomically(dir / "study.ini", study_text);
    write_text_atomically(dir / "manifest.csv", manifest);
    if (!quiet)
      std::cerr << "shearjam sweep: " << runs.size() << " runs (" << runs.size() / st.realizations
                << " points x " << st.realizations << " realizations) in " << dir.string() << "\n";
  }
  {
    nlohmann::json j;
    if (fs::exists(dir / "sweep.json")) j = nlohmann::json::parse(read_text(dir / "sweep.json"));
    if (j.contains("binary") && j["binary"] != binary.string() && !quiet)
      std::cerr << "shearjam sweep: " << dir.string() << " was started with "
                << j["binary"].get<std::string>() << "; it continues with " << binary.string()
                << "\n";
    j["binary"] = binary.string();
    j["version"] = SHEARJAM_VERSION;
    j["git_revision"] = git_revision();
    j["runs"] = runs.size();
    j["realizations_per_point"] = st.realizations;
    j["study_seed"] = st.seed;
    nlohmann::json axes = nlohmann::json::object();
    for (const auto& axis : st.axes) axes[axis.key] = axis.values;
    j["axes"] = axes;
    j["submissions"].push_back({{"engine", engine}, {"at", now_text()}, {"host", host_name()}});
    write_text_atomically(dir / "sweep.json", j.dump(2) + "\n");
  }
  write_text_atomically(dir / "task.sh", task_script(dir, binary));
  fs::permissions(dir / "task.sh", fs::perms::owner_exec | fs::perms::group_exec,
                  fs::perm_options::add);

  if (vm.count("retry-failed"))
    for (const auto& run : runs) {
      const auto run_dir = study::run_directory(dir, run.id);
      if (study::run_status(run_dir).state != RunState::failed) continue;
      for (const auto& entry : fs::directory_iterator(run_dir))
        if (entry.path().filename() != "scene.ini") fs::remove_all(entry.path());
    }

  Counts before = count_states(dir, runs);
  std::map<int, std::string> ids;
  for (const auto& run : runs) ids[run.index] = run.id;
  if (!quiet) std::cerr << "shearjam sweep: " << counts_text(before, runs.size()) << "\n";
  std::string pending;
  for (int index : before.to_run) pending += std::to_string(index) + "\n";
  write_text_atomically(dir / "pending.txt", pending);

  {  // no SA_RESTART: waitpid returns EINTR, and the local engine passes SIGTERM on to its tasks
    struct sigaction action = {};
    action.sa_handler = on_sweep_signal;
    sigemptyset(&action.sa_mask);
    ::sigaction(SIGINT, &action, nullptr);
    ::sigaction(SIGTERM, &action, nullptr);
  }
  if (engine == "slurm") {
    const std::string script = sbatch_script(dir, binary, st.slurm, runs.size(), jobs);
    write_text_atomically(dir / "sweep.sbatch", script);
    if (before.to_run.empty()) {
      if (!quiet) std::cerr << "shearjam sweep: nothing to submit\n";
    } else {
      std::vector<std::string> argv = {
          "sbatch", "--parsable",
          "--array=" + array_list(before.to_run) + (jobs > 0 ? "%" + std::to_string(jobs) : "")};
      if (vm.count("wait")) argv.push_back("--wait");
      if (vm.count("sbatch-arg"))
        for (const auto& a : vm["sbatch-arg"].as<std::vector<std::string>>()) argv.push_back(a);
      argv.push_back((dir / "sweep.sbatch").string());
      std::string line;
      for (const auto& a : argv) line += (line.empty() ? "" : " ") + shell_quote(a);
      if (vm.count("dry-run")) {
        std::cout << line << "\n";
        return 0;
      }
      if (!quiet) std::cerr << "shearjam sweep: " << line << "\n";
      // sbatch prints the job id (--parsable) on stdout: keep it in DIR/slurm_jobs.txt.
      FILE* p = ::popen((line + " 2>&1").c_str(), "r");
      if (!p) {
        std::cerr << "shearjam sweep: cannot run sbatch\n";
        return 3;
      }
      std::string out;
      char buf[512];
      while (std::fgets(buf, sizeof buf, p)) out += buf;
      const int status = ::pclose(p);
      const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
      std::ofstream(dir / "slurm_jobs.txt", std::ios::app)
          << now_text() << " " << array_list(before.to_run) << " " << out;
      if (rc != 0 && out.find_first_of("0123456789") != 0) {
        std::cerr << "shearjam sweep: sbatch failed (exit code " << rc << "): " << out;
        return 3;
      }
      if (!quiet) std::cerr << "shearjam sweep: submitted job " << out;
      if (!vm.count("wait")) return 0;
    }
  } else if (engine == "parallel") {
    std::vector<std::string> argv = {"parallel", "--will-cite", "--halt", "never"};
    if (jobs > 0) argv.insert(argv.end(), {"--jobs", std::to_string(jobs)});
    if (vm.count("sshloginfile"))
      argv.insert(argv.end(),
                  {"--sshloginfile", fs::absolute(vm["sshloginfile"].as<std::string>()).string()});
    argv.insert(argv.end(), {"--arg-file", (dir / "pending.txt").string(),
                             shell_quote((dir / "task.sh").string()) + " {}"});
    std::string line;
    for (const auto& a : argv) line += (line.empty() ? "" : " ") + shell_quote(a);
    write_text_atomically(dir / "parallel.sh",
                          "#!/bin/sh\n# The unfinished runs of this sweep through GNU parallel "
                          "(written by shearjam sweep --engine parallel).\n" +
                              line + "\n");
    if (vm.count("dry-run")) {
      std::cout << line << "\n";
      return 0;
    }
    if (!before.to_run.empty()) {
      if (!quiet) std::cerr << "shearjam sweep: " << line << "\n";
      const pid_t pid = spawn(argv);
      if (pid < 0) {
        std::cerr << "shearjam sweep: cannot start GNU parallel\n";
        return 3;
      }
      wait_for(pid);  // its exit code counts failed tasks; the run directories tell which
    }
  } else {
    if (vm.count("dry-run")) {
      for (int index : before.to_run)
        std::cout << shell_quote((dir / "task.sh").string()) << " " << index << "\n";
      return 0;
    }
    run_local(dir, binary, before.to_run, jobs, ids, quiet);
  }

  const Counts after = count_states(dir, runs);
  if (!quiet)
    std::cerr << "shearjam sweep: " << counts_text(after, runs.size()) << "; 'shearjam collect "
              << dir.string() << "' reports and merges them\n";
  if (g_sweep_stop) return 130;
  if (after.by_state.count(RunState::failed)) return 3;
  if (after.by_state.count(RunState::interrupted) || after.by_state.count(RunState::not_started))
    return 3;
  return 0;
}

}  // namespace shearjam::app
