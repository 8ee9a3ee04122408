// What the run command hands to a compiled variant: the validated scene, where to write, and the
// flags shared by all realizations.
#pragma once

#include <atomic>
#include <filesystem>
#include <shearjam/io/scene.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
#include <string>
#include <utility>
#include <vector>

namespace shearjam::app {

struct RunContext {
  Scene scene;
  std::filesystem::path output;
  bool resume = false;
  bool quiet = false;
  std::atomic<bool>* stop = nullptr;
  /// Testing only, the hidden option --test-inject-nan=PARTICLE@TIME (tests/app_end_to_end.sh):
  /// after the first time-series row at or after TIME the x of PARTICLE is set to NaN, as a step
  /// that produced a NaN would leave it. particle < 0: off.
  struct InjectNan {
    long particle = -1;
    double time = 0.0;
  } inject_nan;
};

/// Per-realization status shown on the progress line.
struct RealizationStatus {
  std::atomic<int> phase{-1};
  std::atomic<double> strain{0.0};
  std::atomic<double> rate{0.0};
  std::atomic<double> phi{0.0};
};

struct RealizationResult {
  RealizationSummary summary;
  long seed = 0;
  double cpu_seconds = 0.0;
  long steps = 0;
  bool ok = false;
  bool bad_input = false;  // the scene cannot be run (e.g. its phi cannot be prepared)
  std::string error;
  // The stepper's counters (implicit Euler: steps, rejections, factorisations, evaluations...)
  // of this process's run of the realization; empty for steppers that keep none.
  std::vector<std::pair<std::string, long>> stepper;
};

}  // namespace shearjam::app
