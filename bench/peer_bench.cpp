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

SceneSettings settings(int particles, int threads, double aspect) {
  SceneSettings s;
  s.particles = particles;
  s.threads = threads;
  s.aspect = aspect;
  return s;
}
/// The scene after its untimed warm-up (the lattice relaxed, the flow settled).
template <class Shape>
SceneSimulation<Shape> warmed_scene(const SceneSettings& s) {
  auto sim = make_scene<Shape>(s);
  sim.advance_to(warm_up_steps(s) * s.dt);
  return sim;
}

template <class Shape>
void run_scene(benchmark::State& state, double aspect) {
  const SceneSettings s =
      settings(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), aspect);
  auto sim = warmed_scene<Shape>(s);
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
};
template <class Shape>
TimedRun timed_run(int particles, int threads, double aspect) {
  const SceneSettings s = settings(particles, threads, aspect);
  auto sim = std::make_shared<SceneSimulation<Shape>>(warmed_scene<Shape>(s));
  const double dt = s.dt;
  return {[sim, dt](int steps) { sim->advance_to(sim->time() + steps * dt); }, particles,
          std::max(1, static_cast<int>(2e6 / particles))};
}
/// Rounds of a and b in turn for the benchmark's iterations, then the counters.
void alternate(benchmark::State& state, TimedRun a, TimedRun b, const std::string& name_a,
               const std::string& name_b) {
  long rounds = 0;
  for (auto _ : state) {
    a.round();
    b.round();
    ++rounds;
  }
  auto ns = [&](const TimedRun& r) {
    return 1e9 * r.seconds / (static_cast<double>(rounds) * r.steps * r.particles);
  };
  state.SetItemsProcessed(rounds);
  state.counters["rounds"] = static_cast<double>(rounds);
  state.counters[name_a + "_ns"] = ns(a);
  state.counters[name_b + "_ns"] = ns(b);
  state.counters["ratio"] = ns(b) / ns(a);
}
// Ellipses (alpha = 3) over discs at N (target: within 4x).
void EllipsesOverDiscs(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  alternate(state, timed_run<Disc>(n, 1, 1.0), timed_run<Ellipse>(n, 1, 3.0), "discs", "ellipses");
}
// Discs at N over discs at 900 (target: within 1.5x at 1e5).
void DiscsOver900(benchmark::State& state) {
  alternate(state, timed_run<Disc>(900, 1, 1.0),
            timed_run<Disc>(static_cast<int>(state.range(0)), 1, 1.0), "n900", "large");
}
// One thread over two: two copies of the disc scene of N (the same steps to the bit), one run on
// each thread count (target: two threads at least 1.7x one at N >= 1e4; ratio = one / two).
void TwoThreadsOverOne(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  alternate(state, timed_run<Disc>(n, 2, 1.0), timed_run<Disc>(n, 1, 1.0), "two_threads",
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
