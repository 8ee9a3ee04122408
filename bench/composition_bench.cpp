// What a specialised variant saves, on the same dense scene, results agreeing
// (tests/composition_test.cpp):
// - the disc variant (closed-form contacts, no contact torques) against the general variant
//   (ellipses of aspect ratio 1: common-normal solver, torques); counter `vs_disc`;
// - the drag-only variant (no lubrication code, no gaps) against the general lubricated variant
//   (NewtonianSystem with Lubrication at density 0, velocities from the implicit solve) with its
//   lubrication range set out of reach (1e-12), and with the default range; counter `vs_drag`,
//   relative to DiscVariant, which is the drag-only variant of this scene.
// Ratios are measured in the same process.
#include <benchmark/benchmark.h>

#include <chrono>
#include <policies/hydro/lubrication.hpp>
#include <shearjam/newtonian_system.hpp>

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

// ---- drag only against the lubricated general variant ---------------------------------------
using General = NewtonianSystem<Disc, Hookean, Lubrication, RoughWalls<Disc>>;

General general_variant(double range) {
  const auto& d = twins().discs;
  Particles<Disc, Lubrication> particles;
  particles.shape = d.particles().shape;
  particles.hydro = d.particles().hydro;
  General::params prm;
  prm.density = 0.0;
  return General(particles, d.boundary(), d.contact_law(), Lubrication({1.0, 0.025, range}), prm,
                 d.driving());
}

double general_seconds(General sys, int reps) {
  const state_type x = sys.initial_state(twins().x0);
  state_type v;
  sys.force_rebuild(x);
  sys.implicit_velocities(x, 0.0, 1e-3, v);
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r) sys.implicit_velocities(x, 0.0, 1e-3, v);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
}

void LubricatedVariant(benchmark::State& state, double range) {
  General sys = general_variant(range);
  const state_type x = sys.initial_state(twins().x0);
  state_type v;
  sys.force_rebuild(x);
  for (auto _ : state) {
    sys.implicit_velocities(x, 0.0, 1e-3, v);
    benchmark::DoNotOptimize(v.data());
  }
  state.counters["lubricated_pairs"] = static_cast<double>(sys.lubrication_links().size());
  state.counters["vs_drag"] = general_seconds(general_variant(range), 300) / disc_reference();
}
void LubricatedVariantOutOfRange(benchmark::State& state) { LubricatedVariant(state, 1e-12); }
void LubricatedVariantDefaultRange(benchmark::State& state) { LubricatedVariant(state, 0.25); }

BENCHMARK(DiscVariant)->Unit(benchmark::kMicrosecond);
BENCHMARK(LubricatedVariantOutOfRange)->Unit(benchmark::kMicrosecond);
BENCHMARK(LubricatedVariantDefaultRange)->Unit(benchmark::kMicrosecond);
BENCHMARK(GeneralVariantEllipsesAlphaOne)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
