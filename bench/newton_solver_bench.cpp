// Micro-benchmarks of the implicit step's linear algebra on the Newton matrix A of a sheared
// packing (bench/peers/scene.hpp's ellipses, alpha = 3, phi = 0.84, under stress control after
// a strain of 0.02 of explicit flow), for the solvers of jacobian/ side by side:
//   Analyze<S>: ordering and symbolic factorisation (once per pattern)
//   Factorize<S>: the numeric factorisation (2.5 per accepted step in the paper's scene,
//                 docs/performance.md); PortableBlockLdlt is BlockLdltSolver with its portable
//                 update kernel instead of the AVX2 one (the same factors to the bit)
//   Solve<S>: one solve with that factorisation
// Counters: dofs (A's size), nonzeros (A's lower triangle). Argument: N. Compare rows of one run.
//   newton_solver_bench --benchmark_filter=Factorize
#include <benchmark/benchmark.h>

#include <map>
#include <shearjam/jacobian/backward_euler_jacobian.hpp>
#include <shearjam/jacobian/block_ldlt.hpp>

#include "peers/scene.hpp"

namespace shearjam::bench {
namespace {

/// A (lower triangle) of a backward Euler step of size h = 1e-2 at the scene's sheared state,
/// with the geometric stiffness.
const NewtonSparseMatrix& newton_matrix(int particles) {
  static std::map<int, NewtonSparseMatrix> made;
  if (auto it = made.find(particles); it != made.end()) return it->second;
  SceneSettings s;
  s.particles = particles;
  s.aspect = 3.0;
  s.control = Control::stress;
  auto sim = make_scene<Ellipse>(s);
  sim.advance_to(0.02 / s.shear_rate);
  auto sys = sim.system();
  const state_type& z = sim.state();
  sys.force_rebuild(z);
  BackwardEulerMatrix<SimplicialLdltSolver> M;
  M.assemble(sys, z, 1e-2, s.shear_rate, true, sys.wall_coupling(z));
  return made.emplace(particles, M.matrix()).first->second;
}

void counters(benchmark::State& state, const NewtonSparseMatrix& A) {
  state.counters["dofs"] = static_cast<double>(A.rows());
  state.counters["nonzeros"] = static_cast<double>(A.nonZeros());
}

template <class Solver>
void Analyze(benchmark::State& state) {
  const NewtonSparseMatrix& A = newton_matrix(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    Solver s;
    s.analyze(A);
    benchmark::DoNotOptimize(s);
  }
  counters(state, A);
}

template <class Solver>
void Factorize(benchmark::State& state) {
  const NewtonSparseMatrix& A = newton_matrix(static_cast<int>(state.range(0)));
  Solver s;
  s.analyze(A);
  bool positive = true;
  for (auto _ : state) positive = s.factorize(A) && positive;
  if (!positive) state.SkipWithError("A is not positive definite");
  counters(state, A);
}

template <class Solver>
void Solve(benchmark::State& state) {
  const NewtonSparseMatrix& A = newton_matrix(static_cast<int>(state.range(0)));
  Solver s;
  s.analyze(A);
  if (!s.factorize(A)) state.SkipWithError("A is not positive definite");
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(A.rows(), -1.0, 1.0), x;
  for (auto _ : state) {
    s.solve(b, x);
    benchmark::DoNotOptimize(x.data());
  }
  counters(state, A);
}

/// BlockLdltSolver held to its portable (Eigen) update kernel.
struct PortableBlockLdlt : BlockLdltSolver {
  PortableBlockLdlt() { set_kernel(Kernel::portable); }
};

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {900, 10000}) b->Arg(n);
  b->Unit(benchmark::kMicrosecond);
}
BENCHMARK(Analyze<SimplicialLdltSolver>)->Apply(sizes);
BENCHMARK(Analyze<BlockLdltSolver>)->Apply(sizes);
BENCHMARK(Factorize<SimplicialLdltSolver>)->Apply(sizes);
BENCHMARK(Factorize<BlockLdltSolver>)->Apply(sizes);
BENCHMARK(Factorize<PortableBlockLdlt>)->Apply(sizes);
BENCHMARK(Solve<SimplicialLdltSolver>)->Apply(sizes);
BENCHMARK(Solve<BlockLdltSolver>)->Apply(sizes);

}  // namespace
}  // namespace shearjam::bench

BENCHMARK_MAIN();
