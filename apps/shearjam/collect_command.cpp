// `shearjam collect DIR`: the state of every run of a sweep and one merged table of their
// summaries, DIR/collected.csv (the swept values, then each run's summary.csv row).
#include <boost/program_options.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "study.hpp"

namespace shearjam::app {
namespace {

namespace fs = std::filesystem;
using study::RunState;

// The columns of `shearjam run`'s summary.csv, used as the header when no run has finished.
const char* default_summary_header =
    "realization,seed,verdict,arrested,arrest_strain,mean_shear_rate,mean_pressure,mean_Z,"
    "mean_theta_deg,mean_S2,second_verdict";

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c == '\n' ? ' ' : c;
  }
  return out + "\"";
}

/// The value of `key` as written in a resolved scene.ini ("" if absent).
std::string scene_value(const fs::path& scene_file, const std::string& key) {
  std::ifstream in(scene_file);
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (eq != std::string::npos && detail::trim(line.substr(0, eq)) == key)
      return detail::trim(line.substr(eq + 1));
  }
  return {};
}

/// The header and the one data row of a run's summary.csv.
bool read_summary(const fs::path& file, std::vector<std::string>& header,
                  std::vector<std::string>& row) {
  std::ifstream in(file);
  std::string head, line;
  if (!std::getline(in, head) || !std::getline(in, line)) return false;
  header = study::split_csv_line(head);
  row = study::split_csv_line(line);
  return header.size() == row.size();
}

std::string plot_script() {
  for (const char* p : {SHEARJAM_SOURCE_DIR "/scripts/plot_phase_diagram.py",
                        SHEARJAM_INSTALL_DATADIR "/plot_phase_diagram.py"})
    if (fs::exists(p)) return p;
  return {};
}

}  // namespace

int collect_command(const std::vector<std::string>& args) {
  namespace po = boost::program_options;
  po::options_description opts(
      "Usage: shearjam collect DIR [--plot] [--quiet]\n\n"
      "Reports the state of every run of the sweep in DIR (done; running; interrupted, which\n"
      "the next 'shearjam sweep' on DIR resumes; failed, with its reason and the tail of its\n"
      "error.txt or task.log; not started) and writes DIR/collected.csv: one row per run with\n"
      "its swept values, aspect_ratio and phi, its state and seed, its summary.csv columns\n"
      "(realization_seed, verdict, arrested, ...) and the reason of a failure.\n"
      "Exit codes: 0 no run failed, 2 DIR is not a sweep, 3 some run failed.\n\n"
      "Options");
  opts.add_options()("help,h", "show this help")("dir", po::value<std::string>(),
                                                 "the sweep directory")(
      "plot", "also draw DIR/phase_diagram.png (scripts/plot_phase_diagram.py)")(
      "quiet,q", "no table, only the totals");
  po::positional_options_description positional;
  positional.add("dir", 1);
  po::variables_map vm;
  try {
    po::store(po::command_line_parser(args).options(opts).positional(positional).run(), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "shearjam collect: " << e.what() << "\n";
    return 2;
  }
  if (vm.count("help")) {
    std::cout << opts;
    return 0;
  }
  if (!vm.count("dir")) {
    std::cerr << "shearjam collect: the sweep directory DIR is required\n";
    return 2;
  }
  const fs::path dir = vm["dir"].as<std::string>();
  study::Manifest manifest;
  try {
    manifest = study::read_manifest(dir);
  } catch (const SceneError& e) {
    std::cerr << "shearjam collect: " << e.what() << "\n";
    return 2;
  }
  const bool quiet = vm.count("quiet") > 0;

  std::vector<std::string> extra_keys;  // aspect_ratio and phi, when they are not swept
  for (const char* key : {"aspect_ratio", "phi"})
    if (std::find(manifest.axes.begin(), manifest.axes.end(), key) == manifest.axes.end())
      extra_keys.push_back(key);

  std::vector<std::string> summary_header;
  struct Collected {
    study::RunStatus status;
    std::vector<std::string> summary;  // empty when the run wrote none
    std::vector<std::string> extra;
  };
  std::vector<Collected> collected;
  std::map<RunState, int> counts;
  for (const auto& row : manifest.rows) {
    const fs::path run_dir = dir / row.directory;
    Collected c;
    c.status = study::run_status(run_dir);
    ++counts[c.status.state];
    for (const auto& key : extra_keys) c.extra.push_back(scene_value(run_dir / "scene.ini", key));
    std::vector<std::string> header;
    if ((c.status.state == RunState::done || c.status.state == RunState::failed) &&
        read_summary(run_dir / "summary.csv", header, c.summary)) {
      if (summary_header.empty()) summary_header = header;
      if (header != summary_header) {
        std::cerr << "shearjam collect: " << (run_dir / "summary.csv").string()
                  << " has other columns than the runs before it\n";
        return 3;
      }
    } else {
      c.summary.clear();
    }
    collected.push_back(c);
  }
  if (summary_header.empty()) summary_header = study::split_csv_line(default_summary_header);

  // ---- the merged table -----------------------------------------------------------------------
  std::ostringstream out;
  out << "run_id,point,realization";
  for (const auto& axis : manifest.axes) out << "," << axis;
  for (const auto& key : extra_keys) out << "," << key;
  out << ",status,run_seed";
  for (const auto& column : summary_header) {
    if (column == "realization") continue;  // always 0: each run has one realization
    out << "," << (column == "seed" ? "realization_seed" : column);
  }
  out << ",reason\n";
  for (std::size_t k = 0; k < manifest.rows.size(); ++k) {
    const auto& row = manifest.rows[k];
    const auto& c = collected[k];
    out << row.id << "," << row.point << "," << row.realization;
    for (const auto& v : row.values) out << "," << v;
    for (const auto& v : c.extra) out << "," << v;
    out << "," << csv_field(study::state_name(c.status.state)) << "," << row.seed;
    for (std::size_t f = 0; f < summary_header.size(); ++f) {
      if (summary_header[f] == "realization") continue;
      out << "," << (c.summary.empty() ? "" : c.summary[f]);
    }
    out << "," << csv_field(c.status.reason) << "\n";
  }
  const fs::path table = dir / "collected.csv";
  {
    const fs::path tmp = dir / "collected.csv.tmp";
    std::ofstream(tmp, std::ios::binary) << out.str();
    fs::rename(tmp, table);
  }

  // ---- the report -----------------------------------------------------------------------------
  if (!quiet) {
    std::size_t verdict_column = summary_header.size();
    for (std::size_t f = 0; f < summary_header.size(); ++f)
      if (summary_header[f] == "verdict") verdict_column = f;
    for (std::size_t k = 0; k < manifest.rows.size(); ++k) {
      const auto& row = manifest.rows[k];
      const auto& c = collected[k];
      std::string values;
      for (std::size_t a = 0; a < manifest.axes.size(); ++a)
        values += (a ? ", " : "") + manifest.axes[a] + " = " + row.values[a];
      std::string state = study::state_name(c.status.state);
      state.resize(std::max<std::size_t>(state.size(), 12), ' ');
      std::cout << row.id << "  " << state << "  " << values;
      if (c.status.state == RunState::done && verdict_column < c.summary.size())
        std::cout << "  -> " << c.summary[verdict_column];
      if (!c.status.reason.empty()) std::cout << "  -> " << c.status.reason;
      std::cout << "\n";
      if (c.status.state == RunState::failed && !c.status.log_tail.empty()) {
        std::istringstream tail(c.status.log_tail);
        std::string line;
        while (std::getline(tail, line)) std::cout << "      | " << line << "\n";
      }
    }
  }
  std::cout << manifest.rows.size() << " runs:";
  bool first = true;
  for (auto state : {RunState::done, RunState::failed, RunState::running, RunState::interrupted,
                     RunState::not_started}) {
    std::cout << (first ? " " : ", ") << (counts.count(state) ? counts.at(state) : 0) << " "
              << study::state_name(state);
    first = false;
  }
  std::cout << "; merged table: " << table.string() << "\n";

  if (vm.count("plot")) {
    const std::string script = plot_script();
    if (script.empty()) {
      std::cerr << "shearjam collect: scripts/plot_phase_diagram.py not found; no plot\n";
    } else {
      const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
      const std::string cmd = python + " '" + script + "' '" + dir.string() + "'";
      if (std::system(cmd.c_str()) != 0)
        std::cerr << "shearjam collect: the plot script failed (python3 with matplotlib is "
                     "needed); collected.csv is complete\n";
    }
  }
  return counts.count(RunState::failed) ? 3 : 0;
}

}  // namespace shearjam::app
