// What a specialised variant saves: one right-hand-side evaluation of the disc variant
// (closed-form contacts, no contact torques) against the general variant (ellipses of aspect
// ratio 1: common-normal solver, torques) on the same dense disc scene. The results agree
// (tests/composition_test.cpp). Counter `vs_disc`: time relative to the disc variant, measured
// in the same process.
#include <benchmark/benchmark.h>

#include <chrono>

#include "../tests/support/disc_scene_as_ellipses.hpp"

namespace {

using namespace shearjam;

testing::TwinScenes& twins() {
  static testing::TwinScenes t = [] {
    auto s = testing::disc_scene_two_ways(400, 0.4, 5, {Control::pressure, 0.05, 1.0, 0.0});
    // Compress to a dense, contact-rich state once; both variants then start from it.
    Simulation<Disc, Hookean, StokesDrag, RoughWalls<Disc>, CappedEuler> prep(
        s.discs, s.x0, {.dt = 1.0, .max_displacement = 0.01});
    prep.advance_to(30.0);
    s.x0 = prep.state();
    return s;
  }();
  return t;
}

template <class System>
double seconds_per_evaluation(System sys, const state_type& x, int reps) {
  state_type d(x.size());
  sys.force_rebuild(x);
  sys.evaluate(x, d, 0.0);  // warm starts
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r) sys.evaluate(x, d, 0.0);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
}

double disc_reference() {
  static const double t = seconds_per_evaluation(twins().discs, twins().x0, 2000);
  return t;
}

template <class System>
void evaluate(benchmark::State& state, System sys) {
  const state_type& x = twins().x0;
  state_type d(x.size());
  sys.force_rebuild(x);
  sys.evaluate(x, d, 0.0);
  for (auto _ : state) {
    sys.evaluate(x, d, 0.0);
    benchmark::DoNotOptimize(d.data());
  }
  const double per_eval =
      seconds_per_evaluation(sys, x, 1000);  // same loop as the reference, same process
  state.counters["contacts"] = static_cast<double>(sys.last_evaluation().contacts_flowing);
  state.counters["vs_disc"] = per_eval / disc_reference();
}

void DiscVariant(benchmark::State& state) { evaluate(state, twins().discs); }
void GeneralVariantEllipsesAlphaOne(benchmark::State& state) { evaluate(state, twins().ellipses); }

BENCHMARK(DiscVariant)->Unit(benchmark::kMicrosecond);
BENCHMARK(GeneralVariantEllipsesAlphaOne)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
