// labels: unit dynamics
// Thread-count independence: the right-hand side and whole runs are bit-identical for 1, 2 and 3
// threads (every force summed in pair order, statistics in fixed blocks), and the right-hand side
// allocates nothing once its buffers have grown.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>

#include <bench/peers/scene.hpp>
#include <boost/numeric/odeint/algebra/default_operations.hpp>
#include <policies/integrator/parallel_algebra.hpp>
#include <random>
#include <thread>
#include <utility>
#include <vector>

namespace {
std::atomic<long> allocations{0};
}  // namespace

// A counting replacement of the global allocation functions (malloc/free underneath, which GCC's
// -Wmismatched-new-delete cannot see through).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace shearjam {
namespace {

bool same_bits(const state_type& a, const state_type& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// A dense lattice scene (phi = 0.84) with its overlaps partly relaxed: enough pairs for many
/// blocks per chunk and many particles shared between the chunks.
template <class Shape>
auto dense_scene(Control control) {
  bench::SceneSettings s;
  s.particles = 600;
  s.aspect = 3.0;
  s.control = control;
  s.shear_rate = 0.5;
  s.dt = 1e-4;
  IntegratorSettings is;
  is.max_displacement = 0.02;
  return bench::make_scene<Shape, CappedEuler>(s, is);
}

template <class T>
class ThreadCount : public ::testing::Test {};
using Shapes = ::testing::Types<Disc, Spherocylinder, Ellipse>;
TYPED_TEST_SUITE(ThreadCount, Shapes);

TYPED_TEST(ThreadCount, TheRightHandSideIsBitIdenticalForAnyNumberOfThreads) {
  auto sim = dense_scene<TypeParam>(Control::stress);
  sim.advance_to(0.05);  // let the placement overlaps relax a little: many contacts, all kinds
  const auto& x = sim.state();
  state_type reference;
  EvaluationRecord ref_rec;
  std::vector<std::int32_t> ref_counts;
  for (int threads : {1, 2, 3}) {
    auto sys = sim.system();
    sys.set_threads(threads, 0);
    sys.force_rebuild(x);
    state_type dxdt(x.size());
    sys.evaluate(x, dxdt, 0.0);
    const EvaluationRecord& rec = sys.last_evaluation();
    ASSERT_GT(rec.contacts_flowing, 300);
    ASSERT_GT(rec.contacts_wall, 10);
    if (threads == 1) {
      reference = dxdt;
      ref_rec = rec;
      ref_counts = sys.contact_counts();
      continue;
    }
    EXPECT_TRUE(same_bits(dxdt, reference)) << threads << " threads";
    EXPECT_TRUE(same_bits(rec.shear_rate, ref_rec.shear_rate));
    EXPECT_TRUE(same_bits(rec.force_top.x(), ref_rec.force_top.x()));
    EXPECT_TRUE(same_bits(rec.force_bottom.y(), ref_rec.force_bottom.y()));
    EXPECT_TRUE(same_bits(rec.overlap_sum, ref_rec.overlap_sum));
    EXPECT_EQ(rec.contacts_flowing, ref_rec.contacts_flowing);
    EXPECT_EQ(sys.contact_counts(), ref_counts);
  }
}

TYPED_TEST(ThreadCount, TheRightHandSideIsBitIdenticalForAnySplitOfTheWork) {
  // The threads' shares move the chunk boundaries of the pair list and of every per-particle
  // range (balancing sets them from measured times, so a run cannot know its split): far from
  // even, the sums must still be those of one thread.
  auto sim = dense_scene<TypeParam>(Control::stress);
  sim.advance_to(0.05);
  const auto& x = sim.state();
  auto evaluate = [&](int threads, const std::vector<double>& shares) {
    auto sys = sim.system();
    sys.set_threads(threads, 0);
    sys.set_thread_balancing(false);
    if (!shares.empty()) sys.set_thread_shares(shares);
    sys.force_rebuild(x);
    state_type dxdt(x.size());
    sys.evaluate(x, dxdt, 0.0);
    return std::pair{dxdt, sys.last_evaluation()};
  };
  const auto [reference, ref_rec] = evaluate(1, {});
  for (const std::vector<double>& shares :
       {std::vector<double>{0.9, 0.1}, {0.2, 0.8}, {3.0, 1.0, 1.0}, {0.1, 0.1, 0.8}}) {
    const auto [dxdt, rec] = evaluate(static_cast<int>(shares.size()), shares);
    EXPECT_TRUE(same_bits(dxdt, reference))
        << shares.size() << " threads, first share " << shares[0];
    EXPECT_TRUE(same_bits(rec.shear_rate, ref_rec.shear_rate));
    EXPECT_TRUE(same_bits(rec.overlap_sum, ref_rec.overlap_sum));
    EXPECT_EQ(rec.contacts_flowing, ref_rec.contacts_flowing);
  }
}

TEST(ThreadShares, AreFractionsOfTheWorkAndRejectABadSplit) {
  auto sim = dense_scene<Disc>(Control::stress);
  auto& sys = sim.system();
  sys.set_threads(2, 0);
  EXPECT_EQ(sys.thread_shares(), (std::vector<double>{0.5, 0.5}));  // even after set_threads
  sys.set_thread_shares({3.0, 1.0});
  EXPECT_EQ(sys.thread_shares(), (std::vector<double>{0.75, 0.25}));
  EXPECT_THROW(sys.set_thread_shares({1.0}), std::invalid_argument);  // one per thread
  EXPECT_THROW(sys.set_thread_shares({1.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(sys.set_thread_shares({1.0, std::nan("")}), std::invalid_argument);
  EXPECT_EQ(sys.thread_shares(), (std::vector<double>{0.75, 0.25}));  // a bad split changes none
}

TYPED_TEST(ThreadCount, AStressControlledRunIsBitIdenticalForAnyNumberOfThreads) {
  state_type reference;
  for (int threads : {1, 2}) {
    auto sim = dense_scene<TypeParam>(Control::stress);
    sim.system().set_threads(threads, 0);
    sim.advance_to(0.3);  // many steps and several neighbour-list rebuilds
    ASSERT_GT(sim.system().neighbours().builds(), 2);
    if (threads == 1)
      reference = sim.state();
    else
      EXPECT_TRUE(same_bits(sim.state(), reference)) << threads << " threads";
  }
}

template <class T>
class PairLoop : public ::testing::Test {};
using AllShapes = ::testing::Types<Disc, Spherocylinder, Ellipse>;
TYPED_TEST_SUITE(PairLoop, AllShapes);

template <class T>
class ReachLoop : public ::testing::Test {};
using ReachLoopShapes = ::testing::Types<Disc, Spherocylinder, Ellipse>;
TYPED_TEST_SUITE(ReachLoop, ReachLoopShapes);

TYPED_TEST(ReachLoop, GatheringThePairsWithinReachChangesNoBitWhateverTheThreads) {
  // The pair loop branches on reach for short lists and gathers the pairs within reach first
  // for long ones (set_branching_pairs): the same forces, statistics and velocities, bit for
  // bit, with one thread and with two (whose deferred contributions the gathering carries).
  auto sim = dense_scene<TypeParam>(Control::stress);
  sim.advance_to(0.05);
  const auto& x = sim.state();
  for (int threads : {1, 2}) {
    state_type branching(x.size()), gathered(x.size());
    EvaluationRecord rec_branching, rec_gathered;
    for (bool gather : {false, true}) {
      auto sys = sim.system();
      sys.set_threads(threads, 0);
      sys.set_branching_pairs(gather ? 0 : std::size_t{1} << 30);
      sys.force_rebuild(x);
      sys.evaluate(x, gather ? gathered : branching, 0.0);
      (gather ? rec_gathered : rec_branching) = sys.last_evaluation();
    }
    ASSERT_GT(rec_branching.contacts_flowing, 300);
    ASSERT_GT(rec_branching.contacts_wall, 10);
    EXPECT_TRUE(same_bits(gathered, branching)) << threads << " threads";
    EXPECT_EQ(rec_gathered.contacts_flowing, rec_branching.contacts_flowing);
    EXPECT_EQ(rec_gathered.contacts_wall, rec_branching.contacts_wall);
    EXPECT_TRUE(same_bits(rec_gathered.overlap_sum, rec_branching.overlap_sum));
    EXPECT_TRUE(same_bits(rec_gathered.force_top.x(), rec_branching.force_top.x()));
    EXPECT_TRUE(same_bits(rec_gathered.shear_rate, rec_branching.shear_rate));
  }
}

TYPED_TEST(ReachLoop, TheMeasuredLoopChoiceRunsBothLoopsAndChangesNoBit) {
  // By default the host times the two loops on the scene (core/loop_choice.hpp): its first
  // evaluations alternate them, and each gives the fixed branching loop's velocities to the bit
  // (evaluation by evaluation: an ellipse pair's warm start is the last evaluation's normal).
  auto sim = dense_scene<TypeParam>(Control::stress);
  sim.advance_to(0.05);
  const auto& x = sim.state();
  for (int threads : {1, 2}) {
    auto branching = sim.system(), measured = sim.system();
    branching.set_branching_pairs(std::size_t{1} << 30);
    measured.set_measured_loop_choice(true);
    int gathered = 0;
    for (auto* sys : {&branching, &measured}) {
      sys->set_threads(threads, 0);
      sys->force_rebuild(x);
    }
    for (int e = 0; e < 6; ++e) {
      state_type v(x.size()), expected(x.size());
      branching.evaluate(x, expected, 0.0);
      measured.evaluate(x, v, 0.0);
      EXPECT_FALSE(branching.contact_forces().gathered());
      EXPECT_EQ(measured.contact_forces().gathered(), e % 2 == 1) << "evaluation " << e;
      gathered += measured.contact_forces().gathered();
      EXPECT_TRUE(same_bits(v, expected)) << threads << " threads, evaluation " << e;
    }
    EXPECT_EQ(gathered, 3);
  }
}

/// The smaller width of a body (the unit of the common-normal solver's tolerances).
double width(const Disc& d) { return d.diameter; }
double width(const Ellipse& e) { return std::min(e.a, e.b); }
double width(const Spherocylinder& s) { return s.b; }

TYPED_TEST(PairLoop, EveryParticlesForceAndTorqueIsTheSumOfContactCallsOverAllBodies) {
  // The host's shortcuts change no force: the reach test, the separation certificates (warm
  // start for ellipses, axes for spherocylinders), the inline disc-disc closed form and the
  // overlap-only calls, in the branching and the gathered loop, and the deferred contributions
  // of two threads really land. Oracle: every flowing pair and every particle-wall pair of the
  // scene (nearest periodic image, not the neighbour list), each by contact() and the contact
  // law, force -f n on i and the torque of the contact point.
  auto sim = dense_scene<TypeParam>(Control::stress);
  sim.advance_to(0.05);
  const auto& x = sim.state();
  const std::int32_t N = sim.system().particle_count();
  // and the bounds on the difference of the two, per particle
  std::vector<double> fx(static_cast<std::size_t>(N)), fy(fx), tq(fx), f_size(fx), t_size(fx);
  {
    const auto& sys = sim.system();
    const double L = sys.boundary().length();
    const auto& law = sys.contact_forces().contact_law();
    auto add = [&](std::int32_t i, const ContactGeometry& g, const Vec2& centre, double si_width,
                   double sj_width) {
      if (!(g.signed_distance < 0.0)) return;
      const Vec2 f = law.force(-g.signed_distance) * g.normal;  // on j
      const auto k = static_cast<std::size_t>(i);
      fx[k] -= f.x();
      fy[k] -= f.y();
      const double t = TypeParam::has_orientation ? cross(g.contact_point - centre, f) : 0.0;
      tq[k] -= t;
      // Round-off of the two summation orders; for ellipses also the common-normal solver's
      // guarantees (common_normal.hpp, accept: |s| to 1e-13, the normal's angle to 1e-11, the
      // support points to 1e-10, in units of the smaller width), twice (host and oracle each).
      f_size[k] += 1e-12 * f.norm();
      t_size[k] += 1e-12 * std::abs(t);
      if constexpr (std::same_as<TypeParam, Ellipse>) {
        const double w = std::min(si_width, sj_width), stiffness = f.norm() / -g.signed_distance;
        const double df = 2.0 * (1e-11 * f.norm() + 1e-13 * w * stiffness);
        f_size[k] += df;
        t_size[k] += 2.0 * 1e-10 * w * f.norm() + (g.contact_point - centre).norm() * df;
      }
    };
    for (std::int32_t i = 0; i < N; ++i) {
      const Pose pi_{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]};
      const auto& si = sys.particles().shape[static_cast<std::size_t>(i)];
      for (std::int32_t j = 0; j < N; ++j) {
        if (j == i) continue;
        Pose pj{Vec2{x[3 * j], x[3 * j + 1]}, x[3 * j + 2]};
        pj.centre.x() -= L * std::nearbyint((pj.centre.x() - pi_.centre.x()) / L);
        const auto& sj = sys.particles().shape[static_cast<std::size_t>(j)];
        add(i, contact(si, pi_, sj, pj), pi_.centre, width(si), width(sj));
      }
      for (std::int32_t w = 0; w < sys.wall_count(); ++w) {
        Pose pw = sys.wall_pose(x, w);
        pw.centre.x() -= L * std::nearbyint((pw.centre.x() - pi_.centre.x()) / L);
        add(i, contact(si, pi_, sys.wall_shape(w), pw), pi_.centre, width(si),
            width(sys.wall_shape(w)));
      }
    }
  }
  for (const auto& [threads, gather] : {std::pair{1, false}, {1, true}, {2, false}, {2, true}}) {
    auto sys = sim.system();
    sys.set_threads(threads, 0);
    sys.set_branching_pairs(gather ? 0 : std::size_t{1} << 30);
    sys.force_rebuild(x);
    state_type dxdt(x.size());
    sys.evaluate(x, dxdt, 0.0);
    const auto& forces = sys.contact_forces();
    int loaded = 0, twisted = 0;
    for (std::int32_t i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      EXPECT_NEAR(forces.fx()[k], fx[k], f_size[k])
          << "particle " << i << ", " << threads << " threads, gather " << gather;
      EXPECT_NEAR(forces.fy()[k], fy[k], f_size[k])
          << "particle " << i << ", " << threads << " threads, gather " << gather;
      EXPECT_NEAR(forces.torque()[k], tq[k], t_size[k])  // exactly 0 for discs
          << "particle " << i << ", " << threads << " threads, gather " << gather;
      loaded += fx[k] != 0.0 || fy[k] != 0.0;
      twisted += tq[k] != 0.0;
    }
    EXPECT_GT(loaded, N / 2) << "too few particles in contact: the oracle is nearly vacuous";
    if (TypeParam::has_orientation) {
      EXPECT_GT(twisted, N / 2) << "too few torques: the torque check is nearly vacuous";
    }
  }
}

// The host keeps per-particle data in the neighbour list's rank order (the sums, the mobility
// constants) and copies the sums into user order only when they are asked for. These tests read
// the results through the user's numbering, computed independently of the ranks.
template <class T>
class RankedData : public ::testing::Test {};
TYPED_TEST_SUITE(RankedData, AllShapes);

/// The state x with every flowing particle moved by half the box length along the flow: the
/// same packing (the strip is periodic), other cells, so other ranks.
template <class System>
state_type shifted_half_a_box(const System& sys, state_type x) {
  const double L = sys.boundary().length();
  for (std::int32_t i = 0; i < sys.particle_count(); ++i) x[3 * i] += 0.5 * L;
  return x;
}

TYPED_TEST(RankedData, EachVelocityIsItsOwnParticlesMobilityOfItsOwnForceAfterEveryRebuild) {
  // Overdamped balance particle by particle, with the constants of the particle's own shape in
  // the user's numbering: u_i = mobility(constants_i, F_i, T_i, e_i, u_f(y_i)), the same
  // operations, so bit for bit; again after a rebuild that changed every rank.
  using Sim = decltype(dense_scene<TypeParam>(Control::rate));
  using Hydro = typename Sim::system_type::hydrodynamics_type;
  auto sim = dense_scene<TypeParam>(Control::rate);
  sim.advance_to(0.05);
  auto sys = sim.system();
  state_type x = sim.state();
  for (int build = 0; build < 2; ++build) {
    const std::vector<std::int32_t> order_before = sys.neighbours().order();
    sys.force_rebuild(x);
    if (build == 1) {
      ASSERT_NE(sys.neighbours().order(), order_before) << "the ranks changed";
    }
    state_type dxdt(x.size());
    sys.evaluate(x, dxdt, 0.0);
    const double gammadot = sys.last_evaluation().shear_rate;
    const auto& forces = sys.contact_forces();
    const auto& hydro = sys.particles().hydro;
    std::int32_t moving = 0;
    for (std::int32_t i = 0; i < sys.particle_count(); ++i) {
      const Vec2 u_f{gammadot * x[3 * i + 1], 0.0};
      const BodyVelocity v = Hydro::template mobility<TypeParam>(
          hydro[i], Vec2{forces.fx()[i], forces.fy()[i]}, forces.torque()[i], unit(x[3 * i + 2]),
          u_f, gammadot);
      EXPECT_TRUE(same_bits(dxdt[3 * i], v.velocity.x())) << "particle " << i;
      EXPECT_TRUE(same_bits(dxdt[3 * i + 1], v.velocity.y())) << "particle " << i;
      EXPECT_TRUE(same_bits(dxdt[3 * i + 2], v.omega)) << "particle " << i;
      moving += forces.fx()[i] != 0.0;
    }
    ASSERT_GT(moving, sys.particle_count() / 2) << "most particles feel a contact force";
    x = shifted_half_a_box(sys, x);
  }
}

TYPED_TEST(RankedData, TheForcesReadAfterTheRanksChangedAreThoseOfTheLastEvaluation) {
  // Evaluate, then rebuild the list at another state before anyone reads the forces: they are
  // still the evaluation's, in the user's numbering (equal to a copy that read them at once).
  auto sim = dense_scene<TypeParam>(Control::rate);
  sim.advance_to(0.05);
  auto sys = sim.system();
  const state_type& x = sim.state();
  sys.force_rebuild(x);
  state_type dxdt(x.size());
  sys.evaluate(x, dxdt, 0.0);
  auto copy = sys;
  const std::vector<double> fx = copy.contact_forces().fx(), fy = copy.contact_forces().fy(),
                            torque = copy.contact_forces().torque();
  const std::vector<std::int32_t> counts = copy.contact_counts();
  // (std::as_const: the mutable access to the list copies the sums out by itself.)
  const std::vector<std::int32_t> order_before = std::as_const(sys).neighbours().order();
  sys.force_rebuild(shifted_half_a_box(sys, x));
  ASSERT_NE(std::as_const(sys).neighbours().order(), order_before) << "the ranks changed";
  EXPECT_EQ(sys.contact_forces().fx(), fx);
  EXPECT_EQ(sys.contact_forces().fy(), fy);
  EXPECT_EQ(sys.contact_forces().torque(), torque);
  EXPECT_EQ(sys.contact_counts(), counts);
  std::int32_t touching = 0;
  for (std::int32_t c : counts) touching += c > 0;
  EXPECT_GT(touching, sys.particle_count() / 2);
}

TEST(ParallelAlgebra, TheSplitStateUpdateEqualsOdeintsRangeAlgebraBitForBit) {
  // Euler's x <- x + dt f and RK4's last stage x <- x + dt (k1 + 2 k2 + 2 k3 + k4) / 6, split
  // over three threads in uneven ranges, against odeint's serial range_algebra.
  namespace ode = boost::numeric::odeint;
  using Ops = ode::default_operations;
  const std::size_t n = 3 * ParallelRangeAlgebra::parallel_threshold + 7;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<std::vector<double>> k(5, std::vector<double>(n));
  for (auto& v : k)
    for (double& e : v) e = g(rng);
  std::atomic<int> calls{0};
  ParallelRangeAlgebra par;
  par.runner = [&](std::size_t count, const std::function<void(std::size_t, std::size_t)>& job) {
    ++calls;
    const std::size_t c1 = count / 5, c2 = count / 2;
    std::thread a([&] { job(0, c1); }), b([&] { job(c1, c2); });
    job(c2, count);
    a.join();
    b.join();
  };
  const double dt = 0.0137;
  std::vector<double> x1 = k[0], x2 = k[0], y1(n), y2(n);
  ode::range_algebra::for_each3(x1, x1, k[1], Ops::scale_sum2<double, double>(1.0, dt));
  par.for_each3(x2, x2, k[1], Ops::scale_sum2<double, double>(1.0, dt));
  ode::range_algebra::for_each6(y1, x1, k[1], k[2], k[3], k[4],
                                Ops::scale_sum5<double, double, double, double, double>(
                                    1.0, dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0));
  par.for_each6(y2, x2, k[1], k[2], k[3], k[4],
                Ops::scale_sum5<double, double, double, double, double>(1.0, dt / 6.0, dt / 3.0,
                                                                        dt / 3.0, dt / 6.0));
  EXPECT_EQ(calls.load(), 2) << "both updates were split";
  EXPECT_TRUE(same_bits(x1, x2));
  EXPECT_TRUE(same_bits(y1, y2));
  // Below the threshold the runner is not used.
  std::vector<double> small(10, 1.0), d(10, 2.0);
  par.for_each3(small, small, d, Ops::scale_sum2<double, double>(1.0, dt));
  EXPECT_EQ(calls.load(), 2);
  EXPECT_EQ(small[3], 1.0 + dt * 2.0);
}

TEST(Allocation, TheRightHandSideAllocatesNothingOnceWarm) {
  for (int threads : {1, 2}) {
    auto sim = dense_scene<Ellipse>(Control::stress);
    sim.system().set_threads(threads, 0);
    sim.advance_to(0.02);  // buffers grown, pool started
    auto& sys = sim.system();
    state_type dxdt(sim.state().size());
    sys.evaluate(sim.state(), dxdt, 0.0);
    const long before = allocations.load();
    for (int k = 0; k < 20; ++k) {
      sys.evaluate(sim.state(), dxdt, 0.0);
      (void)sys.displacement_rate(sim.state(), dxdt);
      (void)sys.refresh_neighbours(sim.state());
    }
    EXPECT_EQ(allocations.load() - before, 0) << threads << " threads";
    // The counter counts: a vector that grows does allocate.
    const long probe = allocations.load();
    std::vector<double>* v = new std::vector<double>(10);
    delete v;
    EXPECT_GE(allocations.load() - probe, 1);
  }
}

}  // namespace
}  // namespace shearjam
