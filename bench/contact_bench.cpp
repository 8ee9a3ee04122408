// Cost of one pair-contact evaluation, per pair type, cold and warm-started.
//
// Each benchmark sweeps a fixed pool of random near-contact pairs (pregenerated, fixed seed:
// a in [0.5, 1.5], aspect ratio in [1, 5], any orientation, signed distance in [-0.1, 0.1] of the
// smaller width). Every sweep moves each pair one step around a small closed loop in
// (x_j, y_j, theta_j) (amplitude 1e-3 of the smaller width, 64 steps: ~1e-4 per call, like a
// dynamics step), so consecutive calls on a pair see slightly different configurations.
//   cold: no warm start (a new pair every call, as after a neighbour-list rebuild);
//   warm: each pair keeps its WarmStart from the previous sweep;
//   warm/batch_ISA: the warm ellipse-ellipse sweep through contact_batch, four pairs per SIMD
//   call on the lanes of that instruction set (the same results, bit for bit).
// As in a dynamics host, each step first builds one Pose per body (its constructor computes the
// unit axis: one sincos per body and step, shared by all the pairs of that body) and then
// evaluates the pairs with those poses; the warm-started runs pass a WarmStart per pair, and so
// does the disc-disc baseline (both sides of a ratio do what a host would make them do).
// Counters: per_pair_ns = time per contact evaluation (the reported Time is the contact sweeps
// only, manual timing by the thread's CPU clock, so that time descheduled on a shared machine is
// not counted); pose_per_body_ns = the pose update per body, timed apart; vs_disc_disc =
// per_pair_ns over the warm-started disc-disc time on its own pool, measured at start-up by the
// same loop in the same process. disc-disc is the simplest hand-written baseline.
//
//   cmake -S . -B build-bench -DSHEARJAM_BUILD_BENCH=ON -DSHEARJAM_BUILD_TESTS=OFF
//   cmake --build build-bench --target contact_bench && build-bench/bench/contact_bench
//   (docs/geometry.md: --benchmark_min_time=0.3 --benchmark_repetitions=7
//    --benchmark_report_aggregates_only=true, the "_min" rows)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <ctime>
#include <random>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/geometry/ellipse_pair_batch.hpp>
#include <string>
#include <vector>

namespace {

using namespace shearjam;

constexpr std::size_t kPoolSize = 1024;
constexpr unsigned kLoopSteps = 64;  // steps around the drift loop (a power of 2)

template <class S>
S random_shape(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double a = 0.5 + U(rng);
  if constexpr (std::is_same_v<S, Disc>) {
    return Disc(a);
  } else {
    return S(a, a / (1.0 + 4.0 * U(rng)));
  }
}

struct Drift {
  double dx, dy, dtheta;
};

/// Closed loop of small displacements, in units of the smaller width of the pair.
const std::array<Drift, kLoopSteps>& drift_loop() {
  static const std::array<Drift, kLoopSteps> loop = [] {
    std::array<Drift, kLoopSteps> l{};
    for (unsigned m = 0; m < kLoopSteps; ++m) {
      const double phi = 2.0 * pi * m / kLoopSteps;
      l[m] = {1e-3 * std::cos(phi), 1e-3 * std::sin(phi), 1e-3 * std::sin(phi + 1.0)};
    }
    return l;
  }();
  return loop;
}

template <class SI, class SJ>
struct Pool {
  std::vector<SI> si;
  std::vector<SJ> sj;
  std::vector<Pose> pi, pj;
  std::vector<double> scale;  // smaller width of the pair
};

template <class SI, class SJ>
Pool<SI, SJ> make_pool(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Pool<SI, SJ> pool;
  while (pool.si.size() < kPoolSize) {
    const SI si = random_shape<SI>(rng);
    const SJ sj = random_shape<SJ>(rng);
    const double bmin = std::min(si.width(), sj.width());
    const Pose pi_{Vec2{20.0 * U(rng) - 10.0, 20.0 * U(rng) - 10.0}, 2.0 * pi * U(rng)};
    const double theta_j = 2.0 * pi * U(rng);
    const Vec2 dir = unit(2.0 * pi * U(rng));
    const double target = (0.2 * U(rng) - 0.1) * bmin;
    // The signed distance grows monotonically along a ray from c_i: bisect for the target.
    double lo = 0.0, hi = si.length() + sj.length();
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (contact(si, pi_, sj, Pose{pi_.centre + mid * dir, theta_j}).signed_distance < target ? lo
                                                                                            : hi) =
          mid;
    }
    pool.si.push_back(si);
    pool.sj.push_back(sj);
    pool.pi.push_back(pi_);
    pool.pj.push_back(Pose{pi_.centre + 0.5 * (lo + hi) * dir, theta_j});
    pool.scale.push_back(bmin);
  }
  return pool;
}

/// The poses of one step: every body of the pool moved to drift phase `phase` (the host's
/// once-per-body work: one Pose, i.e. one sincos for its axis, per body and step).
template <class SI, class SJ>
void update_poses(const Pool<SI, SJ>& pool, unsigned phase, std::vector<Pose>& pi_now,
                  std::vector<Pose>& pj_now) {
  const auto& loop = drift_loop();
  for (std::size_t p = 0; p < kPoolSize; ++p) {
    const Drift& d = loop[(phase + p) & (kLoopSteps - 1)];
    const double s = pool.scale[p];
    pi_now[p] = pool.pi[p];
    pj_now[p] = Pose{pool.pj[p].centre + Vec2{s * d.dx, s * d.dy}, pool.pj[p].theta + s * d.dtheta};
  }
}

/// One sweep of contact evaluations over the pool; returns a checksum so nothing is elided.
template <class SI, class SJ>
double sweep(const Pool<SI, SJ>& pool, const std::vector<Pose>& pi_now,
             const std::vector<Pose>& pj_now, WarmStart* warm) {
  double sum = 0.0;
  for (std::size_t p = 0; p < kPoolSize; ++p) {
    const ContactGeometry g =
        contact(pool.si[p], pi_now[p], pool.sj[p], pj_now[p], warm ? warm + p : nullptr);
    benchmark::DoNotOptimize(g);
    sum += g.signed_distance;
  }
  return sum;
}

/// CPU time of this thread: on a shared machine, time spent descheduled is not counted.
struct Clock {
  using time_point = double;  // ns
  static time_point now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e9 * double(ts.tv_sec) + double(ts.tv_nsec);
  }
};
double ns_between(Clock::time_point a, Clock::time_point b) { return b - a; }

double g_disc_disc_ns = 0.0;  // per pair, warm-started, measured at start-up

/// Best of 5 runs of `sweeps` sweeps: contact time per pair (pose updates not counted).
template <class SI, class SJ>
double time_per_pair_ns(const Pool<SI, SJ>& pool, WarmStart* warm, int sweeps) {
  std::vector<Pose> pi_now(kPoolSize), pj_now(kPoolSize);
  unsigned phase = 0;
  update_poses(pool, phase++, pi_now, pj_now);
  if (warm) sweep(pool, pi_now, pj_now, warm);  // the first call of a pair is cold
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    double ns = 0.0, sum = 0.0;
    for (int k = 0; k < sweeps; ++k) {
      update_poses(pool, phase++, pi_now, pj_now);
      const auto t0 = Clock::now();
      sum += sweep(pool, pi_now, pj_now, warm);
      ns += ns_between(t0, Clock::now());
    }
    benchmark::DoNotOptimize(sum);
    best = std::min(best, ns / (double(sweeps) * kPoolSize));
  }
  return best;
}

/// Manual time = the contact sweeps only; the pose updates between them are timed apart and
/// reported per body (pose_per_body).
template <class SI, class SJ>
void bm_contact(benchmark::State& state, bool warm_started, std::uint64_t seed) {
  const Pool<SI, SJ> pool = make_pool<SI, SJ>(seed);
  std::vector<WarmStart> warm(kPoolSize);
  std::vector<Pose> pi_now(kPoolSize), pj_now(kPoolSize);
  WarmStart* w = warm_started ? warm.data() : nullptr;
  unsigned phase = 0;
  update_poses(pool, phase++, pi_now, pj_now);
  if (w) sweep(pool, pi_now, pj_now, w);  // the first call of a pair is cold
  double contact_ns = 0.0, pose_ns = 0.0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    update_poses(pool, phase++, pi_now, pj_now);
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(sweep(pool, pi_now, pj_now, w));
    const auto t2 = Clock::now();
    pose_ns += ns_between(t0, t1);
    contact_ns += ns_between(t1, t2);
    state.SetIterationTime(1e-9 * ns_between(t1, t2));
  }
  const double calls =
      double(std::max<benchmark::IterationCount>(state.iterations(), 1)) * kPoolSize;
  state.counters["per_pair_ns"] = contact_ns / calls;
  state.counters["pose_per_body_ns"] = pose_ns / (2.0 * calls);
  state.counters["vs_disc_disc"] = g_disc_disc_ns > 0.0 ? contact_ns / calls / g_disc_disc_ns : 0.0;
}

/// The warm-started ellipse-ellipse sweep through contact_batch (geometry/ellipse_pair_batch.hpp)
/// on the lanes of instruction set `isa`: the same pool, drift and poses as bm_contact; the timed
/// part is what a host does per step, building the pairs' jobs and the batch call (same results
/// as the scalar calls, bit for bit: tests/ellipse_pair_batch_test.cpp).
void bm_ellipse_batch(benchmark::State& state, detail::LaneIsa isa, std::uint64_t seed) {
  const detail::LaneIsa saved = detail::lane_isa();
  if (detail::lane_isa(isa) != isa) {
    detail::lane_isa(saved);
    state.SkipWithError("instruction set not available on this CPU");
    return;
  }
  const Pool<Ellipse, Ellipse> pool = make_pool<Ellipse, Ellipse>(seed);
  std::vector<WarmStart> warm(kPoolSize);
  std::vector<Pose> pi_now(kPoolSize), pj_now(kPoolSize);
  std::vector<ContactJob<Ellipse, Ellipse>> jobs(kPoolSize);
  std::vector<ContactGeometry> out(kPoolSize);
  unsigned phase = 0;
  update_poses(pool, phase++, pi_now, pj_now);
  sweep(pool, pi_now, pj_now, warm.data());  // the first call of a pair is cold
  double contact_ns = 0.0;
  for (auto _ : state) {
    update_poses(pool, phase++, pi_now, pj_now);
    const auto t1 = Clock::now();
    for (std::size_t p = 0; p < kPoolSize; ++p)
      jobs[p] = {&pool.si[p], &pi_now[p], &pool.sj[p], pj_now[p], &warm[p]};
    contact_batch(jobs, out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    const auto t2 = Clock::now();
    contact_ns += ns_between(t1, t2);
    state.SetIterationTime(1e-9 * ns_between(t1, t2));
  }
  detail::lane_isa(saved);
  const double calls =
      double(std::max<benchmark::IterationCount>(state.iterations(), 1)) * kPoolSize;
  state.counters["per_pair_ns"] = contact_ns / calls;
  state.counters["vs_disc_disc"] = g_disc_disc_ns > 0.0 ? contact_ns / calls / g_disc_disc_ns : 0.0;
}

template <class SI, class SJ>
void register_pair(const char* name, std::uint64_t seed) {
  for (bool warm : {false, true}) {
    const std::string full = std::string("contact/") + name + (warm ? "/warm" : "/cold");
    benchmark::RegisterBenchmark(
        full.c_str(), [warm, seed](benchmark::State& s) { bm_contact<SI, SJ>(s, warm, seed); })
        ->UseManualTime()
        ->ComputeStatistics("min", [](const std::vector<double>& v) {
          return *std::min_element(v.begin(), v.end());
        });
  }
}

}  // namespace

int main(int argc, char** argv) {
  {
    const Pool<Disc, Disc> pool = make_pool<Disc, Disc>(1);
    std::vector<WarmStart> warm(kPoolSize);
    g_disc_disc_ns = time_per_pair_ns(pool, warm.data(), 400);
    std::printf(
        "disc-disc baseline (warm start passed): %.2f ns per contact (min of 5 x 400 sweeps of "
        "%zu pairs)\n",
        g_disc_disc_ns, kPoolSize);
  }
  register_pair<Disc, Disc>("disc-disc", 1);
  register_pair<Disc, Ellipse>("disc-ellipse", 2);
  register_pair<Ellipse, Ellipse>("ellipse-ellipse", 3);
  for (const auto& [isa, name] :
       {std::pair{detail::LaneIsa::sse2, "sse2"}, std::pair{detail::LaneIsa::avx2, "avx2"},
        std::pair{detail::LaneIsa::avx512, "avx512"}}) {
    const std::string full = std::string("contact/ellipse-ellipse/warm/batch_") + name;
    benchmark::RegisterBenchmark(full.c_str(),
                                 [isa = isa](benchmark::State& s) { bm_ellipse_batch(s, isa, 3); })
        ->UseManualTime()
        ->ComputeStatistics("min", [](const std::vector<double>& v) {
          return *std::min_element(v.begin(), v.end());
        });
  }
  register_pair<Disc, Spherocylinder>("disc-sc", 4);
  register_pair<Spherocylinder, Spherocylinder>("sc-sc", 5);
  register_pair<Ellipse, Spherocylinder>("ellipse-sc", 6);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
