// The shearjam side of the peer benchmark (bench/peers/run_peers.py runs it next to LAMMPS):
// Euler steps (one force evaluation per step) of the scenes in bench/peers/scene.hpp. Counters:
// ns_per_particle_step (wall time per step / N), pairs_per_particle (listed pairs / N),
// contacts_per_particle, rebuild_every (steps per neighbour-list rebuild). EllipsesOverDiscs,
// DiscsOver900 and TwoThreadsOverOne: the targets between shearjam's own runs, as ratios
// measured in one process (below).
//   peer_bench --benchmark_filter='Discs/1000'  (argument: N; second argument: threads)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "peers/scene.hpp"

namespace shearjam::bench {
namespace {

template <class Shape>
void run_scene(benchmark::State& state, double aspect) {
  SceneSettings s;
  s.particles = static_cast<int>(state.range(0));
  s.threads = static_cast<int>(state.range(1));
  s.aspect = aspect;
  auto sim = make_scene<Shape>(s);
  sim.advance_to(warm_up_steps(s) * s.dt);  // relax the lattice, let the flow settle
  const long builds0 = sim.system().neighbours().builds();
  long steps = 0;
  const int chunk = std::max(1, static_cast<int>(2e5 / s.particles));
  for (auto _ : state) {
    sim.advance_to(sim.time() + chunk * s.dt);
    steps += chunk;
  }
  const auto& rec = sim.evaluate_now();
  state.SetItemsProcessed(steps * s.particles);
  state.counters["ns_per_particle_step"] =
      benchmark::Counter(static_cast<double>(steps * s.particles),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["pairs_per_particle"] = pairs_per_particle(sim);
  state.counters["contacts_per_particle"] =
      2.0 * static_cast<double>(rec.contacts_flowing) / s.particles;
  // The untimed warm-up, for bench/peers/run_peers.py to check that LAMMPS got the same one.
  state.counters["warm_up_steps"] = warm_up_steps(s);
  state.counters["rebuild_every"] =
      static_cast<double>(steps) / std::max(1L, sim.system().neighbours().builds() - builds0);
}

/// The targets that compare two of shearjam's own runs (ellipses against discs, two threads
/// against one, N = 1e5 against 900) as ratios measured in one process: both runs' scenes are
/// built and warmed up, then each benchmark iteration times a round of steps of each, one after
/// the other, so that the VM's drift (up to 2x within minutes; docs/performance.md, session 23)
/// slows both alike. Counters: each run's ns per particle-step over all rounds, and their ratio
/// (second over first).
struct TimedRun {
  std::function<void(int)> advance;  // advance(steps)
  int particles = 0, steps = 0;      // steps per round
  double seconds = 0.0;
  void round() {
    const auto start = std::chrono::steady_clock::now();
    advance(steps);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  double ns_per_particle_step(long rounds) const {
    return 1e9 * seconds / (static_cast<double>(rounds) * steps * particles);
  }
};
template <class Shape>
TimedRun timed_run(int particles, int threads, double aspect) {
  SceneSettings s;
  s.particles = particles;
  s.threads = threads;
  s.aspect = aspect;
  auto sim = std::make_shared<SceneSimulation<Shape>>(make_scene<Shape>(s));
  sim->advance_to(warm_up_steps(s) * s.dt);
  const double dt = s.dt;
  return {[sim, dt](int steps) { sim->advance_to(sim->time() + steps * dt); }, particles,
          std::max(1, static_cast<int>(2e6 / particles))};
}
void report_ratio(benchmark::State& state, const TimedRun& a, const TimedRun& b, long rounds,
                  const char* name_a, const char* name_b) {
  const double ta = a.ns_per_particle_step(rounds), tb = b.ns_per_particle_step(rounds);
  state.counters[std::string(name_a) + "_ns"] = ta;
  state.counters[std::string(name_b) + "_ns"] = tb;
  state.counters["ratio"] = tb / ta;
}
template <class F>
void alternate(benchmark::State& state, TimedRun& a, TimedRun& b, F&& between) {
  long rounds = 0;
  for (auto _ : state) {
    between(0);
    a.round();
    between(1);
    b.round();
    ++rounds;
  }
  state.counters["rounds"] = static_cast<double>(rounds);
  state.SetItemsProcessed(rounds);
}
// Ellipses (alpha = 3) over discs at N (target: within 4x).
void EllipsesOverDiscs(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  TimedRun discs = timed_run<Disc>(n, 1, 1.0), ellipses = timed_run<Ellipse>(n, 1, 3.0);
  alternate(state, discs, ellipses, [](int) {});
  report_ratio(state, discs, ellipses, static_cast<long>(state.counters["rounds"]), "discs",
               "ellipses");
}
// Discs at N over discs at 900 (target: within 1.5x at 1e5).
void DiscsOver900(benchmark::State& state) {
  TimedRun small = timed_run<Disc>(900, 1, 1.0);
  TimedRun large = timed_run<Disc>(static_cast<int>(state.range(0)), 1, 1.0);
  alternate(state, small, large, [](int) {});
  report_ratio(state, small, large, static_cast<long>(state.counters["rounds"]), "n900", "large");
}
// One thread over two: two copies of the disc scene of N (the same steps to the bit), one run on
// each thread count (target: two threads at least 1.7x one at N >= 1e4; ratio = one / two).
void TwoThreadsOverOne(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  TimedRun two = timed_run<Disc>(n, 2, 1.0), one = timed_run<Disc>(n, 1, 1.0);
  alternate(state, two, one, [](int) {});
  report_ratio(state, two, one, static_cast<long>(state.counters["rounds"]), "two_threads",
               "one_thread");
}

void Discs(benchmark::State& state) { run_scene<Disc>(state, 1.0); }
void Spherocylinders(benchmark::State& state) { run_scene<Spherocylinder>(state, 3.0); }
void Ellipses(benchmark::State& state) { run_scene<Ellipse>(state, 3.0); }

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {900, 10000, 100000})
    for (int t : {1, 2}) b->Args({n, t});
  b->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);
}
BENCHMARK(Discs)->Apply(sizes);
BENCHMARK(Spherocylinders)->Apply(sizes);
BENCHMARK(Ellipses)->Apply(sizes);
BENCHMARK(EllipsesOverDiscs)->Arg(900)->Arg(10000)->Unit(benchmark::kMillisecond)->MinTime(8.0);
BENCHMARK(DiscsOver900)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)->MinTime(8.0);
BENCHMARK(TwoThreadsOverOne)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)->MinTime(8.0);

}  // namespace
}  // namespace shearjam::bench

BENCHMARK_MAIN();
