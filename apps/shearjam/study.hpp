// A study: a base scene plus sweep axes, expanded into one run per point and realization; and the
// state of each run directory. Shared by `shearjam sweep` (which writes and dispatches the runs)
// and `shearjam collect` (which reports and merges them).
//
// Study file (INI; '#' or ';' starts a comment):
//   [scene]   any scene key = value, as in `shearjam run` scene files (keys before any section
//             belong here too); `realizations` is the number of realizations per point and
//             `seed` the study seed from which every run's own seed is derived.
//   [sweep]   scene key = v1, v2, ...  one axis per key; the points are the Cartesian product,
//             the first axis varying slowest.
//   [slurm]   time, cpus_per_task, partition, mem, account: resources of each array task.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <shearjam/io/scene.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace shearjam::app::study {

namespace fs = std::filesystem;

struct SweepAxis {
  std::string key;
  std::vector<std::string> values;  // as written in the study file (each one validated)
};

struct SlurmSettings {
  std::string time, cpus_per_task, partition, mem, account;
};

struct Study {
  std::vector<std::pair<std::string, std::string>> base_keys;  // [scene], in file order
  std::vector<SweepAxis> axes;
  SlurmSettings slurm;
  int realizations = 1;  // per point
  long seed = 1;         // the study seed
};

/// One run: a point of the sweep and one realization of it.
struct RunSpec {
  int index = 0;  // row of manifest.csv, the Slurm array index
  std::string id;
  int point = 0;
  int realization = 0;
  std::vector<std::string> values;  // one per axis
  long seed = 0;                    // the run's scene seed
  Scene scene;
};

/// Keys that are the study's own (per point) and cannot be swept.
inline bool is_study_level_key(const std::string& key) {
  return key == "realizations" || key == "seed" || key == "threads";
}

/// The Slurm time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S.
inline bool valid_slurm_time(const std::string& t) {
  static const std::regex format(
      R"(^(\d+|\d+:\d+|\d+:\d+:\d+|\d+-\d+|\d+-\d+:\d+|\d+-\d+:\d+:\d+)$)");
  return std::regex_match(t, format);
}

inline void set_slurm_key(SlurmSettings& s, const std::string& key, const std::string& value) {
  if (key == "time") {
    if (!valid_slurm_time(value))
      throw SceneError("key 'time' = '" + value +
                       "' is not a Slurm time (allowed: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, "
                       "D-HH:MM:SS)");
    s.time = value;
  } else if (key == "cpus_per_task") {
    detail::parse_integer("cpus_per_task", value, 1, 1024, "[1, 1024]");
    s.cpus_per_task = value;
  } else if (key == "partition" || key == "mem" || key == "account") {
    static const std::regex word(R"(^[A-Za-z0-9_.,:+-]+$)");
    if (!std::regex_match(value, word))
      throw SceneError("key '" + key + "' = '" + value +
                       "' is not allowed (allowed: letters, digits and _ . , : + -)");
    (key == "partition" ? s.partition : key == "mem" ? s.mem : s.account) = value;
  } else {
    throw SceneError("unknown key '" + key +
                     "' in [slurm] (allowed: time, cpus_per_task, partition, mem, account)");
  }
}

inline std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item, ',')) out.push_back(detail::trim(item));
  return out;
}

/// Reads and checks a study file; every error names the file, line and key.
inline Study read_study(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SceneError("cannot read study file '" + path + "'");
  Study study;
  Scene probe;  // each [scene] value is checked as it is read
  std::string section = "scene", line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string where = path + ":" + std::to_string(number) + ": ";
    const auto hash = line.find_first_of("#;");
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = detail::trim(line);
    if (line.empty()) continue;
    if (line.front() == '[') {
      if (line.back() != ']') throw SceneError(where + "expected '[section]'");
      section = detail::trim(line.substr(1, line.size() - 2));
      if (section != "scene" && section != "sweep" && section != "slurm")
        throw SceneError(where + "unknown section '[" + section +
                         "]' (allowed: [scene], [sweep], [slurm])");
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw SceneError(where + "expected 'key = value'");
    const std::string key = detail::trim(line.substr(0, eq));
    const std::string value = detail::trim(line.substr(eq + 1));
    try {
      if (section == "scene") {
        set_scene_key(probe, key, value);
        study.base_keys.emplace_back(key, value);
      } else if (section == "slurm") {
        set_slurm_key(study.slurm, key, value);
      } else {
        if (is_study_level_key(key))
          throw SceneError("key '" + key + "' cannot be swept (set it once in [scene]: it is " +
                           (key == "threads" ? "one per run" : "the study's own") + ")");
        for (const auto& axis : study.axes)
          if (axis.key == key) throw SceneError("key '" + key + "' is swept twice");
        SweepAxis axis{key, split_list(value)};
        for (const auto& v : axis.values) {
          if (v.empty())
            throw SceneError("key '" + key + "': an empty value in the list '" + value + "'");
          Scene scratch;
          set_scene_key(scratch, key, v);
          if (std::count(axis.values.begin(), axis.values.end(), v) > 1)
            throw SceneError("key '" + key + "': the value '" + v + "' is listed twice");
        }
        study.axes.push_back(axis);
      }
    } catch (const SceneError& e) {
      throw SceneError(where + e.what());
    }
  }
  study.realizations = probe.realizations;
  study.seed = probe.seed;
  return study;
}

/// The seed of one run: an independent stream from (study seed, point, realization), within the
/// scene key's range [0, 4e9].
inline long run_seed(long study_seed, int point, int realization) {
  std::seed_seq seq{static_cast<std::uint32_t>(study_seed),
                    static_cast<std::uint32_t>(static_cast<std::uint64_t>(study_seed) >> 32),
                    static_cast<std::uint32_t>(point), static_cast<std::uint32_t>(realization),
                    0x53574550u /* "SWEP" */};
  std::uint32_t words[2];
  seq.generate(words, words + 2);
  const std::uint64_t value = (static_cast<std::uint64_t>(words[0]) << 32) | words[1];
  return static_cast<long>(value % 4000000001ull);
}

inline std::string padded(int value, int width) {
  std::ostringstream s;
  s << std::setw(width) << std::setfill('0') << value;
  return s.str();
}

/// The point's values as "phi = 0.8, aspect_ratio = 2" (for messages).
inline std::string describe_point(const Study& study, const std::vector<std::string>& values) {
  std::string out;
  for (std::size_t a = 0; a < study.axes.size(); ++a)
    out += (a ? ", " : "") + study.axes[a].key + " = " + values[a];
  return out.empty() ? "the base scene" : out;
}

/// Every run of the study; throws SceneError naming the point and key of an invalid scene.
inline std::vector<RunSpec> expand(const Study& study) {
  std::size_t points = 1;
  for (const auto& axis : study.axes) points *= axis.values.size();
  const int point_width = std::max(3, static_cast<int>(std::to_string(points - 1).size()));
  const int realization_width =
      std::max(2, static_cast<int>(std::to_string(study.realizations - 1).size()));
  std::vector<RunSpec> runs;
  for (std::size_t p = 0; p < points; ++p) {
    std::vector<std::string> values(study.axes.size());
    std::size_t rest = p;
    for (std::size_t a = study.axes.size(); a-- > 0;) {
      values[a] = study.axes[a].values[rest % study.axes[a].values.size()];
      rest /= study.axes[a].values.size();
    }
    Scene scene;
    try {
      for (const auto& [key, value] : study.base_keys) set_scene_key(scene, key, value);
      for (std::size_t a = 0; a < study.axes.size(); ++a)
        set_scene_key(scene, study.axes[a].key, values[a]);
      set_scene_key(scene, "realizations", "1");
      validate_scene(scene);
    } catch (const SceneError& e) {
      throw SceneError("point " + std::to_string(p) + " (" + describe_point(study, values) +
                       "): " + e.what());
    }
    for (int r = 0; r < study.realizations; ++r) {
      RunSpec run;
      run.index = static_cast<int>(runs.size());
      run.point = static_cast<int>(p);
      run.realization = r;
      run.id = std::string("p")
                   .append(padded(run.point, point_width))
                   .append("-r")
                   .append(padded(r, realization_width));
      run.values = values;
      run.seed = run_seed(study.seed, run.point, r);
      run.scene = scene;
      run.scene.seed = run.seed;
      runs.push_back(run);
    }
  }
  return runs;
}

inline fs::path run_directory(const fs::path& sweep_dir, const std::string& id) {
  return sweep_dir / "runs" / id;
}

inline std::string manifest_csv(const Study& study, const std::vector<RunSpec>& runs) {
  std::ostringstream out;
  out << "index,run_id,directory,point,realization";
  for (const auto& axis : study.axes) out << "," << axis.key;
  out << ",seed\n";
  for (const auto& run : runs) {
    out << run.index << "," << run.id << ",runs/" << run.id << "," << run.point << ","
        << run.realization;
    for (const auto& v : run.values) out << "," << v;
    out << "," << run.seed << "\n";
  }
  return out.str();
}

/// A row of manifest.csv.
struct ManifestRow {
  int index = 0;
  std::string id, directory;
  int point = 0, realization = 0;
  std::vector<std::string> values;  // one per axis
  std::string seed;
};

struct Manifest {
  std::vector<std::string> axes;
  std::vector<ManifestRow> rows;
};

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(line);
  while (std::getline(in, item, ',')) out.push_back(item);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

inline Manifest read_manifest(const fs::path& sweep_dir) {
  std::ifstream in(sweep_dir / "manifest.csv");
  if (!in) throw SceneError(sweep_dir.string() + " is not a sweep directory (no manifest.csv)");
  Manifest m;
  std::string line;
  std::getline(in, line);
  const auto header = split_csv_line(line);
  if (header.size() < 6 || header[0] != "index" || header.back() != "seed")
    throw SceneError((sweep_dir / "manifest.csv").string() + ": unexpected header");
  m.axes.assign(header.begin() + 5, header.end() - 1);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto f = split_csv_line(line);
    if (f.size() != header.size())
      throw SceneError((sweep_dir / "manifest.csv").string() + ": a row with " +
                       std::to_string(f.size()) + " fields (expected " +
                       std::to_string(header.size()) + ")");
    ManifestRow row;
    row.index = std::stoi(f[0]);
    row.id = f[1];
    row.directory = f[2];
    row.point = std::stoi(f[3]);
    row.realization = std::stoi(f[4]);
    row.values.assign(f.begin() + 5, f.end() - 1);
    row.seed = f.back();
    m.rows.push_back(row);
  }
  return m;
}

// ---- the state of a run directory -------------------------------------------------------------

enum class RunState { not_started, running, interrupted, failed, done };

inline const char* state_name(RunState s) {
  switch (s) {
    case RunState::not_started:
      return "not started";
    case RunState::running:
      return "running";
    case RunState::interrupted:
      return "interrupted";
    case RunState::failed:
      return "failed";
    case RunState::done:
      return "done";
  }
  return "?";
}

/// The lock a task holds on its run while it works on it (flock: released when the process ends,
/// however it ends; works across hosts on NFS).
inline const char* lock_file_name = "task.lock";

/// True when some process holds the run's lock now.
inline bool run_is_locked(const fs::path& run_dir) {
  const int fd = ::open((run_dir / lock_file_name).c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // also releases the lock if we took it
  return held;
}

inline std::string last_lines(const fs::path& file, std::size_t count) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line))
    if (!detail::trim(line).empty()) lines.push_back(line);
  std::string out;
  for (std::size_t k = lines.size() > count ? lines.size() - count : 0; k < lines.size(); ++k)
    out += lines[k] + "\n";
  return out;
}

struct RunStatus {
  RunState state = RunState::not_started;
  std::string reason;    // why it failed (first error), or what is left to do
  std::string log_tail;  // the last lines of error.txt or task.log when it failed
};

/// The state of one run from its files; `check_lock` false for the task that holds the lock.
inline RunStatus run_status(const fs::path& run_dir, bool check_lock = true) {
  RunStatus s;
  if (check_lock && run_is_locked(run_dir)) {
    s.state = RunState::running;
    return s;
  }
  std::string meta_status;
  nlohmann::json meta;
  if (std::ifstream in(run_dir / "meta.json"); in) {
    try {
      meta = nlohmann::json::parse(in);
      meta_status = meta.value("status", "");
    } catch (const std::exception&) {
      meta_status.clear();
    }
  }
  const bool has_summary = fs::exists(run_dir / "summary.csv");
  if (has_summary && meta_status == "done") {
    s.state = RunState::done;
    return s;
  }
  std::string tail;
  if (fs::exists(run_dir))
    for (const auto& entry : fs::directory_iterator(run_dir))
      if (entry.is_directory() && fs::exists(entry.path() / "error.txt"))
        tail += last_lines(entry.path() / "error.txt", 5);
  if (tail.empty()) tail = last_lines(run_dir / "task.log", 5);
  if (has_summary && meta_status == "failed") {
    s.state = RunState::failed;
    for (const auto& r : meta.value("realizations", nlohmann::json::array()))
      if (!r.value("ok", true) && !r.value("error", std::string()).empty()) {
        s.reason = r.value("error", std::string());
        break;
      }
    s.log_tail = tail;
    return s;
  }
  bool checkpoint = false;
  if (fs::exists(run_dir))
    for (const auto& entry : fs::directory_iterator(run_dir))
      if (entry.is_directory() && fs::exists(entry.path() / "checkpoint.bin")) checkpoint = true;
  int task_exit = -1;
  if (std::ifstream in(run_dir / "task_exit"); in) in >> task_exit;
  if (!checkpoint && meta_status.empty() && task_exit != -1 && task_exit != 0 &&
      task_exit != 130) {  // the task stopped before the run wrote anything
    s.state = RunState::failed;
    s.reason = "the task ended with exit code " + std::to_string(task_exit) + " (see task.log)";
    s.log_tail = tail;
    return s;
  }
  if (checkpoint || !meta_status.empty() || fs::exists(run_dir / "task.log")) {
    s.state = RunState::interrupted;
    s.reason = checkpoint ? "resumes from its checkpoint" : "restarts (no checkpoint)";
    return s;
  }
  return s;
}

}  // namespace shearjam::app::study
