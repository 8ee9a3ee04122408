// Micro-benchmarks of the hot kernels of a step, on the relaxed scenes of bench/peers/scene.hpp:
//   ContactForces: ContactForceField::compute (poses, pair loop, sums), per listed pair
//   RightHandSide: OverdampedSystem::evaluate (compute + drag + closure), per particle
//   NeighbourBuild: NeighbourList rebuild (cells, pairs, warm-start carry-over), per particle
//   DisplacementCheck: refresh_neighbours without a rebuild, per particle
//   MaxSquaredDisplacementKernel<paired>: the validity test's kernel alone (core/
//     max_displacement.hpp), two particles per SSE2 instruction (true) or its scalar form
//   PlainDiscLoop: the simplest hand-written half-list disc loop over the same pairs (reference)
// Arguments: N, threads. Compare rows of one run only; the machine is shared.
#include <benchmark/benchmark.h>

#include <random>
#include <shearjam/core/max_displacement.hpp>
#include <vector>

#include "peers/scene.hpp"

namespace shearjam::bench {
namespace {

template <class Shape>
auto relaxed_scene(benchmark::State& state) {
  SceneSettings s;
  s.particles = static_cast<int>(state.range(0));
  s.threads = static_cast<int>(state.range(1));
  s.aspect = 3.0;
  auto sim = make_scene<Shape>(s);
  sim.advance_to(std::max(200, static_cast<int>(2e6 / s.particles)) * s.dt);
  return sim;
}

template <class Shape>
void ContactForces(benchmark::State& state) {
  auto sim = relaxed_scene<Shape>(state);
  auto forces = sim.system().contact_forces();  // a copy: its own pool
  forces.set_threads(static_cast<int>(state.range(1)));
  forces.force_rebuild(sim.state());
  EvaluationRecord rec;
  for (auto _ : state) {
    rec = EvaluationRecord{};
    forces.compute(sim.system().particles().shape, sim.state(), rec);
    benchmark::DoNotOptimize(rec);
  }
  state.SetItemsProcessed(state.iterations() * forces.neighbours().pairs().size());
  state.counters["pairs_per_particle"] =
      static_cast<double>(forces.neighbours().pairs().size()) / forces.particle_count();
}

template <class Shape>
void RightHandSide(benchmark::State& state) {
  auto sim = relaxed_scene<Shape>(state);
  auto sys = sim.system();
  sys.set_threads(static_cast<int>(state.range(1)));
  sys.force_rebuild(sim.state());
  state_type dxdt(sim.state().size());
  for (auto _ : state) {
    sys.evaluate(sim.state(), dxdt, 0.0);
    benchmark::DoNotOptimize(dxdt.data());
  }
  state.SetItemsProcessed(state.iterations() * sys.particle_count());
  state.counters["bytes_per_particle"] =
      static_cast<double>(sys.memory_bytes()) / sys.particle_count();
}

template <class Shape>
void NeighbourBuild(benchmark::State& state) {
  auto sim = relaxed_scene<Shape>(state);
  auto sys = sim.system();
  for (auto _ : state) sys.force_rebuild(sim.state());
  state.SetItemsProcessed(state.iterations() * sys.particle_count());
}

void DisplacementCheck(benchmark::State& state) {
  auto sim = relaxed_scene<Disc>(state);
  auto sys = sim.system();
  sys.set_threads(static_cast<int>(state.range(1)));
  sys.force_rebuild(sim.state());
  for (auto _ : state) benchmark::DoNotOptimize(sys.refresh_neighbours(sim.state()));
  state.SetItemsProcessed(state.iterations() * sys.particle_count());
}

/// The simplest loop that does the same work for discs: half list, user order, one sqrt per
/// contact, forces scattered to both particles.
void PlainDiscLoop(benchmark::State& state) {
  auto sim = relaxed_scene<Disc>(state);
  const auto& sys = sim.system();
  const auto& x = sim.state();
  const auto& pairs = sys.neighbours().pairs();
  const auto& shapes = sys.particles().shape;
  const std::int32_t n = sys.particle_count();
  const double L = sys.boundary().length(), k = sys.contact_law().p.k;
  std::vector<double> fx(n), fy(n), wx, wy, wd;
  for (std::int32_t w = 0; w < sys.wall_count(); ++w) {
    wx.push_back(sys.wall_pose(x, w).centre.x());
    wy.push_back(sys.wall_pose(x, w).centre.y());
    wd.push_back(sys.wall_shape(w).diameter);
  }
  for (auto _ : state) {
    std::fill(fx.begin(), fx.end(), 0.0);
    std::fill(fy.begin(), fy.end(), 0.0);
    for (const auto& p : pairs) {
      const bool wall = p.j >= n;
      const double xj = wall ? wx[p.j - n] : x[3 * p.j], yj = wall ? wy[p.j - n] : x[3 * p.j + 1];
      const double dj = wall ? wd[p.j - n] : shapes[p.j].diameter;
      double dx = xj - x[3 * p.i];
      dx -= L * std::round(dx / L);
      const double dy = yj - x[3 * p.i + 1];
      const double r2 = dx * dx + dy * dy, s = 0.5 * (shapes[p.i].diameter + dj);
      if (r2 >= s * s) continue;
      const double r = std::sqrt(r2), f = k * (s - r) / r;
      fx[p.i] -= f * dx;
      fy[p.i] -= f * dy;
      if (!wall) {
        fx[p.j] += f * dx;
        fy[p.j] += f * dy;
      }
    }
    benchmark::DoNotOptimize(fx.data());
    benchmark::DoNotOptimize(fy.data());
  }
  state.SetItemsProcessed(state.iterations() * pairs.size());
}

template <bool Paired>
void MaxSquaredDisplacementKernel(benchmark::State& state) {
  const auto n = static_cast<std::int32_t>(state.range(0));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> x(3 * static_cast<std::size_t>(n)), rx(n), ry(n);
  for (auto& v : x) v = 30.0 * u(rng);
  for (std::int32_t i = 0; i < n; ++i) {
    rx[i] = x[3 * i] + 0.1 * u(rng);
    ry[i] = x[3 * i + 1] + 0.1 * u(rng);
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(x.data());  // the inputs may have changed: no hoisting
    const double m =
        Paired ? max_squared_displacement(x.data(), rx.data(), ry.data(), 0.01, 0, n)
               : max_squared_displacement_scalar(x.data(), rx.data(), ry.data(), 0.01, 0, n);
    benchmark::DoNotOptimize(m);
  }
  state.SetItemsProcessed(state.iterations() * n);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {900, 10000, 100000})
    for (int t : {1, 2}) b->Args({n, t});
  b->UseRealTime();
}
void serial_sizes(benchmark::internal::Benchmark* b) {
  for (int n : {900, 10000, 100000}) b->Args({n, 1});
}
BENCHMARK(ContactForces<Disc>)->Apply(sizes);
BENCHMARK(ContactForces<Ellipse>)->Apply(sizes);
BENCHMARK(ContactForces<Spherocylinder>)->Apply(sizes);
BENCHMARK(RightHandSide<Disc>)->Apply(sizes);
BENCHMARK(RightHandSide<Ellipse>)->Apply(sizes);
BENCHMARK(NeighbourBuild<Disc>)->Apply(serial_sizes);
BENCHMARK(DisplacementCheck)->Apply(sizes);
BENCHMARK(PlainDiscLoop)->Apply(serial_sizes);
BENCHMARK(MaxSquaredDisplacementKernel<false>)->Apply(serial_sizes);
BENCHMARK(MaxSquaredDisplacementKernel<true>)->Apply(serial_sizes);

}  // namespace
}  // namespace shearjam::bench

BENCHMARK_MAIN();
