// The shearjam side of the peer benchmark (bench/peers/run_peers.py runs it next to LAMMPS):
// Euler steps (one force evaluation per step) of the scenes in bench/peers/scene.hpp. Counters:
// ns_per_particle_step (wall time per step / N), pairs_per_particle (listed pairs / N),
// contacts_per_particle, rebuild_every (steps per neighbour-list rebuild).
//   peer_bench --benchmark_filter='Discs/1000'  (argument: N; second argument: threads)
#include <benchmark/benchmark.h>

#include <chrono>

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

}  // namespace
}  // namespace shearjam::bench

BENCHMARK_MAIN();
