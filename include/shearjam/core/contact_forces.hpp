// ContactForceField<Shape, ContactLaw, Boundary>: the host that holds the pair loop.
//
// It owns the boundary (wall particles), the contact law and the neighbour list, and for a state
// x computes the contact force F_i, torque T_i and contact count of every flowing particle and
// the total contact force of the particles on each wall. The physics of a pair is
// contact(shape_i, pose_i, shape_j, pose_j) (geometry) and ContactLaw::force(delta) (law):
// a contact with overlap delta > 0 pushes j along +n with f = force(delta), i along -n, and
// exerts the torque (contact point - c) x F on each (no torque work for discs).
//
// Other pairwise effects (lubrication) reuse the same loop through visit_pairs().
//
// Speed and determinism (compute()):
// - Poses are made once per body and evaluation (the trigonometry of an orientation is paid once
//   per particle, not once per pair; a disc's pose has none), in the neighbour list's rank order
//   (cells), so the pair loop walks memory almost linearly; the results are handed out in the
//   user's particle order.
// - The sum of the forces on a particle is taken in the order of the pair list, whatever the
//   number of threads: with T threads the pairs are cut into T contiguous chunks (sized by the
//   threads' shares, which follow the measured pair-loop times at each new list:
//   set_thread_shares, balance_threads); a chunk adds
//   its contributions directly to the particles that no earlier chunk touches and defers the
//   others into a small buffer, which is added afterwards in pair order. The wall forces and the
//   overlap statistics are summed per fixed block of pairs (independent of T), then over the
//   blocks in order. So the forces, the shear rate under stress control and every output are
//   bit-identical for any thread count (tests/thread_determinism_test.cpp).
// - A pair whose exact contact needs the iterative common-normal solver (any pair with an
//   ellipse) is first tested for separation along its last normal (two support functions): a
//   pair proved apart costs no solve. Exact, since only overlaps make forces here (lubrication,
//   which needs gaps, calls the geometry itself through visit_pairs).
// - While recording is on (set_contact_recording: implicit steppers turn it on), each contact
//   found is kept as its pair, image shift, normal and overlap, so that the contact stiffness at
//   the state just evaluated reuses it instead of solving the contact again
//   (visit_recorded_contacts; OverdampedSystem::contact_stiffness).
// - The pair loop either branches on whether each pair is within reach or gathers those pairs
//   first; the two give the same sums, and which is faster depends on the list's length and on
//   the CPU, so the host times both now and then and runs the faster (core/loop_choice.hpp,
//   set_measured_loop_choice; set_branching_pairs fixes it by a threshold instead).
// - The threads are a small persistent pool owned by the force field (no thread is created per
//   step); nothing is allocated per evaluation once the buffers have grown.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <policies/boundary/boundary_concept.hpp>
#include <policies/contact/contact_law_concept.hpp>
#include <shearjam/core/loop_choice.hpp>
#include <shearjam/core/max_displacement.hpp>
#include <shearjam/core/neighbour_list.hpp>
#include <shearjam/core/state.hpp>
#include <shearjam/core/unit_batch.hpp>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/geometry/ellipse_pair_batch.hpp>
#include <shearjam/geometry/separation_certificate.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

namespace shearjam {

namespace detail {

/// A fixed set of worker threads that run one job at a time: run(f) calls f(t) for t = 0..size-1,
/// f(0) on the calling thread, and returns when all have finished. Workers spin briefly between
/// jobs, then sleep on an atomic wait. An exception thrown by f(t) is rethrown by run(), the one
/// of the lowest t first (the one a serial loop over t would have met first).
class WorkerPool {
 public:
  explicit WorkerPool(int threads) : errors_(static_cast<std::size_t>(std::max(1, threads))) {
    for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
  }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;
  ~WorkerPool() {
    stop_.store(true, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
    generation_.notify_all();
    for (auto& w : workers_) w.join();
  }
  int size() const { return static_cast<int>(workers_.size()) + 1; }

  template <class F>
  void run(F& f) {
    job_ = [](void* c, int t) { (*static_cast<F*>(c))(t); };
    context_ = &f;
    pending_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
    generation_.notify_all();
    call(0);
    for (int spin = 0;; ++spin) {
      const int left = pending_.load(std::memory_order_acquire);
      if (left == 0) break;
      if (spin < spin_limit)
        pause();
      else
        pending_.wait(left, std::memory_order_acquire);
    }
    for (auto& e : errors_)
      if (e) {
        std::exception_ptr first = e;
        for (auto& x : errors_) x = nullptr;
        std::rethrow_exception(first);
      }
  }

 private:
  static constexpr int spin_limit = 4000;
  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  void call(int t) {
    try {
      job_(context_, t);
    } catch (...) {
      errors_[static_cast<std::size_t>(t)] = std::current_exception();
    }
  }
  void work(int t) {
    unsigned seen = 0;
    while (true) {
      unsigned g;
      for (int spin = 0;; ++spin) {
        g = generation_.load(std::memory_order_acquire);
        if (g != seen) break;
        if (spin < spin_limit)
          pause();
        else
          generation_.wait(seen, std::memory_order_acquire);
      }
      seen = g;
      if (stop_.load(std::memory_order_relaxed)) return;
      call(t);
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::vector<std::exception_ptr> errors_;
  std::atomic<unsigned> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
  void (*job_)(void*, int) = nullptr;
  void* context_ = nullptr;
};

}  // namespace detail

/// What the last evaluation found, for observables and diagnostics.
struct EvaluationRecord {
  double time = 0.0;
  double shear_rate = 0.0;
  Vec2 force_top{0.0, 0.0};     // contact force of the particles on the top wall
  Vec2 force_bottom{0.0, 0.0};  // contact force of the particles on the bottom wall
  long contacts_flowing = 0;    // overlapping flowing-flowing pairs
  long contacts_wall = 0;       // overlapping flowing-wall pairs
  double overlap_sum = 0.0;
  double overlap_max = 0.0;
  long evaluations = 0;
};

/// What ContactForceField::compute() hands its host for a flowing particle once its sums are
/// final: everything the host needs to turn them into a velocity without reading the state again
/// or computing the orientation's sincos a second time.
struct ParticleForces {
  Vec2 force{0.0, 0.0};  // sum of the contact forces on the particle
  double torque = 0.0;   // sum of their torques about its centre (0 for shapes without orientation)
  std::int32_t rank = 0;  // its rank in the neighbour list (the index of ranked per-particle data)
  Vec2 centre{0.0, 0.0};  // its centre, as in the state
  Vec2 axis{1.0, 0.0};    // unit(theta) of its orientation ((1, 0) for shapes without orientation)
};

/// compute()'s per-particle callback when the host needs none (the loop is then skipped).
struct NoParticleCallback {
  void operator()(std::int32_t, const ParticleForces&) const {}
};

template <ShapePolicy Shape, ContactLawPolicy Law, BoundaryPolicy Boundary>
requires ContactPair<Shape, Shape> && ContactPair<Shape, typename Boundary::wall_shape>
class ContactForceField {
 public:
  using wall_shape_type = typename Boundary::wall_shape;
  static constexpr bool has_walls = Boundary::has_walls;
  static constexpr bool contact_torques = Shape::has_orientation;
  /// Every pair is disc-disc: the pair loop evaluates the closed form inline.
  static constexpr bool disc_pairs =
      std::same_as<Shape, Disc> && std::same_as<wall_shape_type, Disc>;
  /// Ellipse particles: a block's candidate pairs go through one contact_if_overlapping_batch
  /// call (geometry/ellipse_pair_batch.hpp: SIMD lanes, the scalar call's results bit for bit)
  /// and are then added in pair order, as the scalar loop adds them. Wall pairs join the batch
  /// when the walls are ellipses too.
  static constexpr bool batched_pairs = std::same_as<Shape, Ellipse>;
  /// Spherocylinder pairs within reach are also tested by the axes certificate (both loops).
  static constexpr bool axes_certificate = std::same_as<Shape, Spherocylinder>;
  static constexpr bool batched_walls = batched_pairs && std::same_as<wall_shape_type, Ellipse>;
  /// Disc walls of ellipse particles: a block's wall pairs go through a batch of their own
  /// (certified_contact_if_overlapping_batch for ellipse-disc jobs, the scalar bits).
  static constexpr bool batched_disc_walls = batched_pairs && std::same_as<wall_shape_type, Disc>;
  /// Pairs that use the separation certificate (an ellipse in them) keep it cached along the
  /// bodies' odometers (geometry/separation_certificate.hpp, apart_deadline): a pair the cache
  /// vouches for costs no support function. Other shapes keep no odometers.
  static constexpr bool cached_certificates =
      separation::worthwhile<Shape, Shape> || separation::worthwhile<Shape, wall_shape_type>;
  /// Oriented particles (ellipses, spherocylinders) keep in the list only the pairs whose
  /// support functions along the line of centres leave a gap of at most skin + margin at the
  /// build (keep_pairs_within_support_reach), not every pair whose bounding circles come that
  /// close; the list's validity then counts the turns of the particles (displacement_since_build).
  /// Discs: the two criteria are the same, so nothing is done.
  static constexpr bool support_filtered = Shape::has_orientation;
  /// Pairs per block of the statistics sums (fixed: the sums must not depend on the threads).
  static constexpr std::size_t block_pairs = 256;
  /// Ellipses: blocks per batch of the contact lanes (batched_block), within one thread's chunk.
  /// Four, so that a batch's padded last groups (one each for the ellipse pairs and the disc
  /// walls: their lanes wasted, their jobs copied) come a quarter as often, with the same sums
  /// as one block per batch (docs/performance.md, session 21).
  static constexpr std::int32_t batch_blocks = 4;
  static constexpr std::size_t batch_pairs = batch_blocks * block_pairs;

  ContactForceField(const std::vector<Shape>& shapes, Boundary boundary, Law law, double skin,
                    double margin = 0.0, int threads = 1)
      : boundary_(std::move(boundary)), law_(law), skin_(skin), margin_(margin) {
    n_ = static_cast<std::int32_t>(shapes.size());
    if constexpr (has_walls) {
      n_bottom_ = static_cast<std::int32_t>(boundary_.bottom.size());
      n_top_ = static_cast<std::int32_t>(boundary_.top.size());
    }
    const std::size_t bodies = static_cast<std::size_t>(n_ + n_bottom_ + n_top_);
    radius_.resize(bodies);
    for (std::int32_t i = 0; i < n_; ++i) radius_[i] = shapes[i].bounding_radius();
    if constexpr (support_filtered) shapes_ = shapes;
    for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w) {
      radius_[n_ + w] = wall_shape(w).bounding_radius();
      wall_shapes_.push_back(wall_shape(w));
      if constexpr (has_walls) {
        const auto& p = w < n_bottom_ ? boundary_.bottom[w] : boundary_.top[w - n_bottom_];
        wall_base_.push_back(Pose{Vec2{p.x, p.y}, p.theta});
      }
    }
    body_x_.resize(bodies);
    body_y_.resize(bodies);
    fx_.resize(n_);
    fy_.resize(n_);
    torque_.resize(n_);
    contact_count_.resize(n_);
    body_.resize(bodies);
    if constexpr (cached_certificates) odometer_.resize(bodies);
    if constexpr (Shape::has_orientation) {
      ranked_theta_.resize(n_);
      ranked_axis_x_.resize(n_);
      ranked_axis_y_.resize(n_);
    }
    sum_.resize(n_);
    reach_max_ =
        2.0 * (radius_.empty() ? 0.0 : *std::max_element(radius_.begin(), radius_.end())) + margin_;
    set_threads(threads);
  }

  // ---- threads -------------------------------------------------------------------------------
  /// Threads used by compute() and the host's per-particle loops; the results do not depend on
  /// it. The pool is started at the first evaluation that needs it.
  /// Below min_particles flowing particles a single thread does the work (a step is then too
  /// short to share, and a shared machine may not schedule the worker in time); the results are
  /// the same either way.
  void set_threads(int threads, std::int32_t min_particles = 4096) {
    threads_ = n_ >= min_particles ? std::min(max_threads, std::max(1, threads)) : 1;
    requested_threads_ = std::max(1, threads);
    if (pool_.pool && pool_.pool->size() != threads_) pool_.pool.reset();
    prepared_generation_ = -1;
    double even[max_threads];
    std::fill(even, even + threads_, 1.0);
    set_thread_bounds(even);
    finish_.assign(static_cast<std::size_t>(threads_), FinishTime{});
    finish_samples_ = 0;
  }
  /// Each thread's share of the work: thread t takes a contiguous part of the pair blocks and of
  /// every per-particle range (the poses, the per-particle forces, the integrators' state
  /// updates), of relative size shares[t] (positive; even by default and after set_threads). The
  /// results do not depend on the shares (tests/thread_determinism_test.cpp); the pair chunks
  /// are cut anew at the next evaluation. With balancing on (the default) the shares then move
  /// at each new neighbour list towards the split at which every thread finishes its pair chunk
  /// at once (balance_threads).
  void set_thread_shares(const std::vector<double>& shares) {
    if (static_cast<int>(shares.size()) != threads_)
      throw std::invalid_argument("set_thread_shares: one share per thread (" +
                                  std::to_string(threads_) + "), got " +
                                  std::to_string(shares.size()));
    for (double w : shares)
      if (!(w > 0.0 && w < infinity))
        throw std::invalid_argument("set_thread_shares: each share must be positive and finite");
    set_thread_bounds(shares.data());
  }
  /// The threads' shares of the work, as fractions (summing to 1).
  std::vector<double> thread_shares() const {
    std::vector<double> shares;
    for (int t = 0; t < threads_; ++t) shares.push_back(share_of(t));
    return shares;
  }
  /// Whether the shares follow the threads' measured pair-loop times (speed only; on by
  /// default). Off, they stay as set.
  void set_thread_balancing(bool on) { balancing_ = on; }
  bool thread_balancing() const { return balancing_; }
  /// The pair loop either branches on whether a pair is within reach (and, for ellipses and
  /// spherocylinders, certified apart) or gathers the pairs to evaluate first (reach_block,
  /// batched_block). Either way the same sums: the choice is speed only. By default it is
  /// measured (core/loop_choice.hpp: the two timed alternately on the work at hand, now and
  /// then again), since where their costs cross depends on the CPU.
  /// set_branching_pairs fixes it instead: a thread branches when its chunk has at most `pairs`
  /// listed pairs, else gathers (0 always gathers). The default thresholds are where the two
  /// cost about the same on the family-25 VM of docs/performance.md (sessions 9-15): 2^13 for discs
  /// among disc walls (session 15: branching cheaper at N = 900, gathering at 1e4, 2.8 pairs each),
  /// 2^15 for other pairs that take the general path, 2^14 for ellipses (between N = 2000 and
  /// 4000, 7.7 pairs each), 2^13 for spherocylinders (branching cheaper at N = 900, gathering at
  /// 2000, 6.7 pairs each).
  void set_branching_pairs(std::size_t pairs) {
    branching_pairs_ = pairs;
    measured_loop_ = false;
  }
  std::size_t branching_pairs() const { return branching_pairs_; }
  /// On: the loop is chosen by measurement (the default); off: by branching_pairs().
  void set_measured_loop_choice(bool on) {
    measured_loop_ = on;
    loop_choice_ = LoopChoice{};
  }
  bool measured_loop_choice() const { return measured_loop_; }
  /// Whether the last evaluation's pair loop gathered (with several threads and a fixed
  /// threshold: thread 0's).
  bool gathered() const { return gathered_; }
  /// Whether the pair loop skips the pairs whose cached separation certificate still holds
  /// (cached_certificates; on by default). Speed only: the results are the same to the bit
  /// either way (tests/thread_determinism_test.cpp), so the switch is for tests and benchmarks.
  void set_certificate_cache(bool on) { certificate_cache_ = on; }
  bool certificate_cache() const { return certificate_cache_; }

  /// Whether the next evaluation would skip listed pair p by its cached separation certificate
  /// if the bodies did not move (for tests: such a pair must be apart).
  bool certificate_cached(std::size_t p) const {
    if constexpr (cached_certificates) {
      if (cache_generation_ != neighbours_.generation()) return false;  // restarts first
      return cached_apart(neighbours_.pairs()[p], neighbours_.slots()[p]);
    } else {
      (void)p;
      return false;
    }
  }

  /// Threads in use (1 below the particle threshold) and as requested.
  int threads() const { return threads_; }
  int requested_threads() const { return requested_threads_; }

  /// Calls f(begin, end) on T contiguous ranges of [0, count), in parallel.
  template <class F>
  void parallel_ranges(std::int32_t count, F&& f) {
    if (threads_ == 1 || count < 2 * threads_) {
      f(std::int32_t{0}, count);
      return;
    }
    auto job = [&](int t) { f(range_begin(count, t), range_begin(count, t + 1)); };
    pool().run(job);
  }
  /// max over i in [0, count) of f(i) (exact, so independent of the threads).
  template <class F>
  double parallel_max(std::int32_t count, F&& f) {
    return parallel_range_max(count, [&](std::int32_t b, std::int32_t e) {
      double m = 0.0;
      for (std::int32_t i = b; i < e; ++i) m = std::max(m, f(i));
      return m;
    });
  }
  /// max over the threads' contiguous ranges [b, e) of [0, count) of range_max(b, e).
  template <class F>
  double parallel_range_max(std::int32_t count, F&& range_max) {
    if (threads_ == 1 || count < 2 * threads_) return range_max(std::int32_t{0}, count);
    double part[max_threads] = {};
    auto job = [&](int t) {
      part[t] = range_max(range_begin(count, t), range_begin(count, t + 1));
    };
    pool().run(job);
    double m = 0.0;
    for (int t = 0; t < threads_; ++t) m = std::max(m, part[t]);
    return m;
  }

  // ---- contacts of the last evaluation ---------------------------------------------------------
  /// A contact found by an evaluation while recording is on: what a host that linearises at the
  /// state it has just evaluated (implicit Euler's contact stiffness) needs of it, so that it
  /// does not solve the contact geometry a second time.
  struct RecordedContact {
    std::uint32_t pair = 0;  // its index in the pair list
    double shift = 0.0;      // the image of b nearest to a is b shifted by -shift in x
    Vec2 normal{1.0, 0.0};   // unit normal from a to b
    double overlap = 0.0;    // > 0, length units
  };
  /// Whether compute() records the contacts it finds (off by default: a host that never asks
  /// for them, any explicit variant, runs the pair loop compiled without recording).
  void set_contact_recording(bool on) {
    if (on == record_contacts_) return;
    record_contacts_ = on;
    recorded_ = false;
  }
  /// Calls v(pair, pose_i, pose_j, normal, overlap) for every contact of the last evaluation, in
  /// pair order (pose_j the image of j nearest to i, as visit_pairs gives it), and returns true,
  /// when that evaluation completed with recording on, at this very state x (bit for bit), and
  /// the list has not changed since; otherwise returns false without a call.
  template <class Visitor>
  bool visit_recorded_contacts(const state_type& x, Visitor&& v) const {
    if (!recorded_ || recorded_generation_ != neighbours_.generation() ||
        x.size() != recorded_state_.size() ||
        !std::equal(x.begin(), x.end(), recorded_state_.begin(), [](double a, double b) {
          return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
        }))
      return false;
    const auto& pairs = neighbours_.pairs();
    const auto& slots = neighbours_.slots();
    for (const auto& part : contact_record_) {
      for (const RecordedContact& c : part) {
        const PairSlot& slot = slots[c.pair];
        const Pose pose_a = body_[slot.a].pose();
        const Pose pose_b = image_pose(slot.b, c.shift);
        v(pairs[c.pair], pose_a, pose_b, c.normal, c.overlap);
      }
    }
    return true;
  }

  // ---- neighbour list ------------------------------------------------------------------------
  /// Rebuild the list when the bodies outgrew it (needs_rebuild). Between steps only, never
  /// inside a stepper stage. Returns true when it rebuilt.
  bool refresh_neighbours(const state_type& x) {
    if (!needs_rebuild(x)) return false;
    force_rebuild(x);
    return true;
  }
  /// Whether refresh_neighbours(x) would rebuild. A non-finite centre either asks for no
  /// rebuild (its displacement compares false; the next evaluation's check reports it) or for
  /// one (the host checks the state before a rebuild reads it): NaN never reaches the cell list
  /// without a pass of its own per step.
  /// The displacements are taken relative to the affine shear field (dgamma y, 0) of the strain
  /// dgamma since the build, read off the top wall (the bottom wall lies on y = 0), so that a
  /// tall sheared box does not rebuild for the flow itself (NeighbourList::outgrown).
  bool needs_rebuild(const state_type& x) {
    if (neighbours_.skin() != skin_) return true;
    double dgamma = 0.0;
    if constexpr (has_walls) {
      if (n_top_ > 0 &&
          neighbours_.reference_y().size() == static_cast<std::size_t>(n_ + wall_count())) {
        const std::int32_t w = n_bottom_;  // the first top-wall body
        const double H0 = neighbours_.reference_y()[n_ + w] - boundary_.top[0].y;
        if (H0 > 0.0) dgamma = (wall_centre(x, w).x() - neighbours_.reference_x()[n_ + w]) / H0;
      }
    }
    return NeighbourList::outgrown(displacement_since_build(x, dgamma), dgamma, reach_max_, skin_);
  }
  /// Largest displacement of any body, flowing or wall, since the last build, less the affine
  /// shear field (dgamma y, 0) (dgamma = 0: the plain displacement); +infinity when the list was
  /// not built for these bodies. In parallel; a max is exact, so the same for any thread count.
  /// support_filtered: each flowing particle's displacement plus R |theta - theta_build| (R its
  /// bounding radius), the most by which its turn can have moved its support function along
  /// any direction (geometry/separation_certificate.hpp); +infinity without the build's angles.
  double displacement_since_build(const state_type& x, double dgamma = 0.0) {
    const auto& rx = neighbours_.reference_x();
    const auto& ry = neighbours_.reference_y();
    if (rx.size() != static_cast<std::size_t>(n_ + wall_count())) return infinity;
    double walls2 = 0.0;
    for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w) {
      const Vec2 c = wall_centre(x, w);
      const double dx = c.x() - rx[n_ + w] - dgamma * ry[n_ + w], dy = c.y() - ry[n_ + w];
      walls2 = std::max(walls2, dx * dx + dy * dy);
    }
    if constexpr (support_filtered) {
      const auto& rt = neighbours_.reference_angles();
      if (rt.size() != static_cast<std::size_t>(n_)) return infinity;
      const double u = parallel_range_max(n_, [&](std::int32_t b, std::int32_t e) {
        return max_support_displacement(x.data(), rx.data(), ry.data(), rt.data(), radius_.data(),
                                        dgamma, b, e);
      });
      return std::max(u, std::sqrt(walls2));
    } else {
      const double d2 = parallel_range_max(n_, [&](std::int32_t b, std::int32_t e) {
        return max_squared_displacement(x.data(), rx.data(), ry.data(), dgamma, b, e);
      });
      return std::sqrt(std::max(d2, walls2));
    }
  }
  void force_rebuild(const state_type& x) {
    publish_sums();  // by the ranks they were summed in
    body_positions(x);
    // The partner search in one chunk per thread (the same list for any thread count).
    neighbours_.build(body_x_, body_y_, radius_, n_, boundary_.length(), skin_, margin_, threads_,
                      [&](int chunks, auto&& job) {
                        if (chunks == 1) return job(0);
                        auto each = [&](int t) {
                          if (t < chunks) job(t);
                        };
                        pool().run(each);
                      });
    if constexpr (support_filtered) keep_pairs_within_support_reach(x);
  }

  /// support_filtered: after a build, drops the pairs whose bodies are more than skin + margin
  /// apart along the line of centres (nearest image),
  ///   g = |r| - h_i(r / |r|) - h_j(-r / |r|) > skin + margin,   r = c_j - c_i,
  /// a lower bound of their gap (the signed distance is the max over all directions,
  /// contact_geometry.hpp), and records the particles' angles. A dropped pair stays apart, by
  /// more than margin, while every body's displacement plus its turn times its bounding radius
  /// stays below skin / 2 (NeighbourList::outgrown with displacement_since_build), the circle
  /// list's own criterion with the turns added. The pairs kept keep their order, so the sums of
  /// the forces add the same contacts in the same order. Poses in visit_poses_.
  /// Only while the list's image shifts are fixed (NeighbourList::shifts_cached): in a box so
  /// short that the pair loop takes the nearest image anew at each evaluation, a pair's other
  /// image may become the nearest, and the filter vouched for one image only; the circle list
  /// is kept whole there (the angles are still recorded).
  void keep_pairs_within_support_reach(const state_type& x) {
    neighbours_.set_reference_angles(n_, [&](std::int32_t i) { return x[3 * i + 2]; });
    if (!neighbours_.shifts_cached()) return;
    load_visit_poses(x);
    const double L = boundary_.length(), keep_below = skin_ + margin_;
    neighbours_.retain([&](const NeighbourPair& pair, const PairSlot&) {
      const Pose& pose_i = visit_poses_[pair.i];
      const Pose& pose_j = visit_poses_[pair.j];
      const double dx = (pose_j.centre.x() - pose_i.centre.x()) -
                        image_shift(L, pose_i.centre.x(), pose_j.centre.x());
      const Vec2 r{dx, pose_j.centre.y() - pose_i.centre.y()};
      const double d = r.norm();
      if (!(d > 0.0)) return true;  // concentric (or NaN): kept, the pair loop decides
      const Vec2 u = r / d;
      const double hi = separation::support(shapes_[pair.i], pose_i, u);
      const double hj = pair.j < n_ ? separation::support(shapes_[pair.j], pose_j, -u)
                                    : separation::support(wall_shape(pair.j - n_), pose_j, -u);
      return !((d - hi) - hj > keep_below);
    });
  }

  /// One pose per body of state x in visit_poses_, in the user's order (its orientation's
  /// sincos once, not once per pair it is in).
  void load_visit_poses(const state_type& x) {
    visit_poses_.resize(static_cast<std::size_t>(n_ + n_bottom_ + n_top_));
    for (std::int32_t i = 0; i < n_; ++i)
      visit_poses_[i] = make_pose(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w) visit_poses_[n_ + w] = wall_pose(x, w);
  }

  /// Calls v(pair, pose_i, shape_j, pose_j, wall) for every listed pair whose bounding circles,
  /// grown by `reach_margin`, overlap; pose_j is the periodic image nearest to pose_i.
  template <class Visitor>
  void visit_pairs(const std::vector<Shape>& shapes, const state_type& x, double reach_margin,
                   Visitor&& v) {
    const double L = boundary_.length();
    load_visit_poses(x);
    for (NeighbourPair& pair : neighbours_.pairs()) {
      const std::int32_t i = pair.i, j = pair.j;
      const Pose& pose_i = visit_poses_[i];
      auto visit = [&](const auto& shape_j, Pose pose_j, bool wall) {
        const double shift = image_shift(L, pose_i.centre.x(), pose_j.centre.x());
        const double dx = (pose_j.centre.x() - pose_i.centre.x()) - shift;
        const double dy = pose_j.centre.y() - pose_i.centre.y();
        const double reach = radius_[i] + radius_[j] + reach_margin;
        if (dx * dx + dy * dy >= reach * reach) return;  // bounding circles apart
        pose_j.centre.x() -= shift;
        v(pair, pose_i, shape_j, pose_j, wall);
      };
      if (j < n_) {
        visit(shapes[j], visit_poses_[j], false);
      } else if constexpr (has_walls) {
        visit(wall_shape(j - n_), visit_poses_[j], true);
      }
    }
  }

  /// Contact forces, torques and counts at state x; wall totals and statistics into rec. No
  /// finiteness check (the overload below takes one).
  void compute(const std::vector<Shape>& shapes, const state_type& x, EvaluationRecord& rec) {
    compute(
        shapes, x, rec, [](const EvaluationRecord&) {}, NoParticleCallback{}, [] {});
  }
  /// The same, then on_record(rec) once (serially), then per_particle(i, forces) for every
  /// flowing particle i once its sums are final (ParticleForces), in parallel over particles in
  /// rank order (per_particle must only write data of particle i; each range calls a copy of it).
  /// on_bad_state() is called, serially and before any geometry, when a coordinate of a flowing
  /// particle or any later entry of x (the top wall's; a Newtonian state's velocities) is not
  /// finite (the check rides on the loading of the poses, so the host need not pass over the
  /// state once more); it is expected to throw. Whether it is called does not depend on the
  /// threads.
  /// The sums are copied into fx(), fy(), torque() and contact_counts() (user order) only when
  /// one of those is first asked for after the evaluation: a step that does not look at them
  /// does not pay for the copy.
  template <class OnRecord, class PerParticle, class OnBadState>
  void compute(const std::vector<Shape>& shapes, const state_type& x, EvaluationRecord& rec,
               OnRecord&& on_record, PerParticle&& per_particle, OnBadState&& on_bad_state) {
    sums_pending_ = false;  // the ranked sums are about to be overwritten
    recorded_ = false;
    prepare();
    if (record_contacts_) {
      contact_record_.resize(static_cast<std::size_t>(threads_));
      for (auto& part : contact_record_) part.clear();
    }
    const std::int32_t P = static_cast<std::int32_t>(neighbours_.pairs().size());
    const std::int32_t blocks = static_cast<std::int32_t>((P + block_pairs - 1) / block_pairs);
    // v * 0 is 0 for a finite v and NaN otherwise (so is a sum of such products).
    double rest = 0.0;  // the entries after the particles' coordinates
    for (std::size_t k = 3 * static_cast<std::size_t>(n_); k < x.size(); ++k) rest += x[k] * 0.0;
    // A body's shape and bounding radius change only with its rank (a new list), or with the
    // shapes' owner (a copied force field evaluating its own copy of them).
    const bool shapes_too =
        shapes_generation_ != neighbours_.generation() || shapes_source_ != shapes.data();
    shapes_generation_ = neighbours_.generation();
    shapes_source_ = shapes.data();
    if (threads_ == 1) {
      const double finite = load_poses(shapes, x, 0, n_, true, shapes_too);
      odometers_fresh_ = false;
      if (!(finite == 0.0 && rest == 0.0)) {
        cache_generation_ = -1;  // the odometers read the bad state: restart them next time
        on_bad_state();
      }
      const bool timed = choose_loop(static_cast<std::size_t>(blocks) * block_pairs);
      const auto start = timed ? std::chrono::steady_clock::now() : clock_time{};
      pair_loop<false>(0, blocks, 0, 0);
      loop_done(timed, start);
    } else {
      double bad[max_threads] = {};
      auto load = [&](int t) {
        bad[t] =
            load_poses(shapes, x, range_begin(n_, t), range_begin(n_, t + 1), t == 0, shapes_too);
      };
      pool().run(load);
      odometers_fresh_ = false;
      for (int t = 0; t < threads_; ++t) rest += bad[t];
      if (!(rest == 0.0)) {
        cache_generation_ = -1;
        on_bad_state();
      }
      const bool timed =
          choose_loop(static_cast<std::size_t>(chunk_block_[1] - chunk_block_[0]) * block_pairs);
      const auto start = std::chrono::steady_clock::now();
      auto pairs = [&](int t) {
        pair_loop<true>(chunk_block_[t], chunk_block_[t + 1], defer_begin_[t], t);
        const std::chrono::duration<double> since = std::chrono::steady_clock::now() - start;
        finish_[static_cast<std::size_t>(t)].seconds += since.count();
      };
      pool().run(pairs);
      loop_done(timed, start);
      ++finish_samples_;
      apply_deferred();
    }
    for (std::int32_t k = 0; k < blocks; ++k) {
      const BlockStats& s = block_stats_[k];
      rec.overlap_sum += s.overlap_sum;
      rec.overlap_max = std::max(rec.overlap_max, s.overlap_max);
      rec.contacts_flowing += s.contacts_flowing;
      rec.contacts_wall += s.contacts_wall;
      rec.force_top += Vec2{s.top_x, s.top_y};
      rec.force_bottom += Vec2{s.bottom_x, s.bottom_y};
    }
    if (record_contacts_) {
      recorded_state_.assign(x.begin(), x.end());
      recorded_generation_ = neighbours_.generation();
      recorded_ = true;
    }
    on_record(static_cast<const EvaluationRecord&>(rec));
    if constexpr (!std::same_as<std::remove_cvref_t<PerParticle>, NoParticleCallback>) {
      parallel_ranges(n_, [&](std::int32_t b, std::int32_t e) {
        // Locals of the range: a copy of the callback (its captures) and the arrays' pointers.
        // Read through the closures, which sit in memory the pool can reach, the compiler
        // reloaded each of them after every store of the callback; these stay in registers.
        auto callback = per_particle;
        const bool identity = neighbours_.order().empty();
        const std::int32_t* const order = neighbours_.order().data();
        const RankedSum* const sums = sum_.data();
        const RankedBody* const bodies = body_.data();
        for (std::int32_t a = b; a < e; ++a) {
          const RankedSum& sum = sums[a];
          const RankedBody& body = bodies[a];
          ParticleForces f;
          f.force = Vec2{sum.fx, sum.fy};
          if constexpr (contact_torques) f.torque = sum.torque;
          f.rank = a;
          f.centre = body.centre();
          if constexpr (Shape::has_orientation) f.axis = body.pose().axis;
          callback(identity ? a : order[a], static_cast<const ParticleForces&>(f));
        }
      });
    }
    sums_pending_ = true;
  }

  // ---- access ----------------------------------------------------------------------------------
  /// Contact force, torque and count of each flowing particle (user order) at the last
  /// evaluation that completed. The first call after an evaluation copies them out of the
  /// ranked sums (serially; not to be called concurrently with another first call).
  const std::vector<double>& fx() const {
    publish_sums();
    return fx_;
  }
  const std::vector<double>& fy() const {
    publish_sums();
    return fy_;
  }
  const std::vector<double>& torque() const {
    publish_sums();
    return torque_;
  }
  const std::vector<std::int32_t>& contact_counts() const {
    publish_sums();
    return contact_count_;
  }
  const std::vector<double>& bounding_radii() const { return radius_; }
  const Boundary& boundary() const { return boundary_; }
  const Law& contact_law() const { return law_; }
  Law& contact_law() { return law_; }
  const NeighbourList& neighbours() const { return neighbours_; }
  /// The list itself (a restore changes the ranks: the last evaluation's sums are copied out
  /// first).
  NeighbourList& neighbours() {
    publish_sums();
    return neighbours_;
  }
  std::int32_t particle_count() const { return n_; }
  std::int32_t wall_count() const { return n_bottom_ + n_top_; }
  std::int32_t bottom_wall_count() const { return n_bottom_; }

  /// Bytes held by the force field and its neighbour list (capacities), for memory reports.
  std::size_t memory_bytes() const {
    auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
    return neighbours_.memory_bytes() + bytes(radius_) + bytes(body_x_) + bytes(body_y_) +
           bytes(fx_) + bytes(fy_) + bytes(torque_) + bytes(contact_count_) + bytes(body_) +
           bytes(odometer_) + bytes(ranked_theta_) + bytes(ranked_axis_x_) + bytes(ranked_axis_y_) +
           bytes(shapes_) + bytes(sum_) + bytes(block_stats_) + bytes(first_chunk_) +
           bytes(defer_mask_) + bytes(block_defers_) + bytes(defer_pairs_) + bytes(defer_buffer_) +
           bytes(wall_base_) + bytes(wall_shapes_) + bytes(visit_poses_) + bytes(recorded_state_) +
           recorded_contacts_bytes() + batch_scratch_.size() * BatchScratch::bytes() +
           reach_scratch_.size() * block_pairs * sizeof(PairStart) +
           disc_scratch_.size() * block_pairs * sizeof(DiscCandidate);
  }

  std::size_t recorded_contacts_bytes() const {
    std::size_t b = 0;
    for (const auto& part : contact_record_) b += part.capacity() * sizeof(RecordedContact);
    return b;
  }

  /// Pose of wall body w (0.. bottom, then top) for a state x: its stored pose (axis made once,
  /// no trigonometry here), moved with the top wall.
  Pose wall_pose(const state_type& x, std::int32_t w) const {
    Pose p = wall_base_[w];
    p.centre = wall_centre(x, w);
    return p;
  }
  const wall_shape_type& wall_shape(std::int32_t w) const {
    if constexpr (has_walls) {
      return w < n_bottom_ ? boundary_.bottom[w].shape : boundary_.top[w - n_bottom_].shape;
    } else {
      (void)w;
      static const wall_shape_type none{};
      return none;
    }
  }

 private:
  static constexpr int max_threads = 64;

  // Rank-ordered working arrays (flowing particles by rank, then the walls): what the pair loop
  // reads of a body in one record (for ellipses 64 B: pose 40 B, radius, shape 16 B) and what it
  // adds to one in another, so that a pair touches two records per body, not six arrays
  // (docs/performance.md, session 7: the disc scene 1.12-1.18x faster, ellipses unchanged).
  // Discs among disc walls keep only the centre and the radius (24 B): their geometry never
  // reads an axis, and a disc's shape is its radius (Disc(2 r) gives back the diameter exactly,
  // halving and doubling being exact), so the shapes are not copied either.
  struct OrientedBody {
    Pose pose_;
    double radius = 0.0;  // bounding radius
    Shape shape_{};       // default for a wall body (its shape is in wall_shapes_)
    const Pose& pose() const { return pose_; }
    const Vec2& centre() const { return pose_.centre; }
    const Shape& shape() const { return shape_; }
    void set_pose(const Pose& p) { pose_ = p; }
    void set_shape(const Shape& s) { shape_ = s; }
  };
  struct DiscBody {
    Vec2 centre_{0.0, 0.0};
    double radius = 0.0;  // the disc's radius
    Pose pose() const {
      Pose p;
      p.centre = centre_;
      return p;
    }
    const Vec2& centre() const { return centre_; }
    Disc shape() const { return Disc(2.0 * radius); }
    void set_pose(const Pose& p) { centre_ = p.centre; }
    void set_shape(const Disc&) {}
  };
  using RankedBody = std::conditional_t<disc_pairs, DiscBody, OrientedBody>;
  // What the pair loop adds to a body: force, contact count and, where contacts exert torques,
  // the torque (24 B for discs, 32 B otherwise).
  struct ForceSum {
    double fx = 0.0, fy = 0.0;
    std::int32_t count = 0;
  };
  struct ForceTorqueSum {
    double fx = 0.0, fy = 0.0, torque = 0.0;
    std::int32_t count = 0;
  };
  using RankedSum = std::conditional_t<contact_torques, ForceTorqueSum, ForceSum>;

  /// A body's pose; a shape without orientation skips the trigonometry of the axis (its
  /// geometry never reads the axis).
  static Pose make_pose(double x, double y, double theta) {
    if constexpr (Shape::has_orientation) {
      return Pose{Vec2{x, y}, theta};
    } else {
      Pose p;
      p.centre = Vec2{x, y};
      p.theta = theta;
      return p;
    }
  }

  /// Copies the last evaluation's ranked sums into the user-ordered fx_, fy_, torque_ (which
  /// stays 0 without contact torques) and contact_count_, once.
  void publish_sums() const {
    if (!sums_pending_) return;
    sums_pending_ = false;
    const bool identity = neighbours_.order().empty();
    const std::int32_t* order = neighbours_.order().data();
    for (std::int32_t a = 0; a < n_; ++a) {
      const std::int32_t i = identity ? a : order[a];
      const RankedSum& sum = sum_[a];
      fx_[i] = sum.fx;
      fy_[i] = sum.fy;
      if constexpr (contact_torques) torque_[i] = sum.torque;
      contact_count_[i] = sum.count;
    }
  }

  /// Centre of wall body w for a state x (wall_pose without the orientation).
  Vec2 wall_centre(const state_type& x, std::int32_t w) const {
    Vec2 c = wall_base_[w].centre;
    if (w >= n_bottom_) c += Vec2{x[3 * n_], x[3 * n_ + 1]};
    return c;
  }

  struct BlockStats {
    double overlap_sum = 0.0, overlap_max = 0.0;
    long contacts_flowing = 0, contacts_wall = 0;
    double top_x = 0.0, top_y = 0.0, bottom_x = 0.0, bottom_y = 0.0;
    std::vector<RecordedContact>* record = nullptr;  // the thread's contacts (recording on)
  };
  /// A contribution held back because an earlier chunk adds to the same particle.
  struct Deferred {
    double fx = 0.0, fy = 0.0, torque_a = 0.0, torque_b = 0.0;
    bool contact = false;
  };
  /// Copyable holder: a copy of the force field starts its own pool when it needs one.
  struct PoolHolder {
    std::unique_ptr<detail::WorkerPool> pool;
    PoolHolder() = default;
    PoolHolder(const PoolHolder&) {}
    PoolHolder& operator=(const PoolHolder&) {
      pool.reset();
      return *this;
    }
    PoolHolder(PoolHolder&&) noexcept = default;
    PoolHolder& operator=(PoolHolder&&) noexcept = default;
  };

  detail::WorkerPool& pool() {
    if (!pool_.pool) pool_.pool = std::make_unique<detail::WorkerPool>(threads_);
    return *pool_.pool;
  }
  /// Where thread t's part of [0, count) begins (thread_bound_: the shares; count for t = T).
  std::int32_t range_begin(std::int32_t count, int t) const {
    if (t >= threads_) return count;
    return static_cast<std::int32_t>(static_cast<double>(count) * thread_bound_[t]);
  }

  /// The shares moved halfway towards those at which the threads' pair chunks would have
  /// finished together over the evaluations since the last cut: thread t, which took share s_t
  /// and finished F_t after the chunks started (on average), ran at s_t / F_t, and the shares in
  /// proportion to those speeds equalise the F_t when they are steady. Kept as they are without
  /// balancing, with fewer than 8 evaluations to go by, or when the finishes were within 1 %.
  void balance_threads() {
    const int samples = finish_samples_;
    double finish[max_threads];
    for (int t = 0; t < threads_; ++t) finish[t] = finish_[static_cast<std::size_t>(t)].seconds;
    finish_samples_ = 0;  // the next list's evaluations count afresh
    finish_.assign(finish_.size(), FinishTime{});
    if (!balancing_ || threads_ == 1 || samples < 8) return;
    double speed[max_threads], total = 0.0, first = infinity, last = 0.0;
    for (int t = 0; t < threads_; ++t) {
      first = std::min(first, finish[t]);
      last = std::max(last, finish[t]);
      speed[t] = share_of(t) / finish[t];
      total += speed[t];
    }
    if (!(first > 0.0 && last < infinity) || last - first <= 0.01 * last) return;
    double shares[max_threads];
    for (int t = 0; t < threads_; ++t) {
      // at most twice or half an even share, so that a thread held up once does not lose its work
      const double even = 1.0 / threads_;
      shares[t] = std::clamp(0.5 * (share_of(t) + speed[t] / total), 0.5 * even, 2.0 * even);
    }
    set_thread_bounds(shares);
  }
  /// Thread t's share of the work, a fraction.
  double share_of(int t) const { return thread_bound_[t + 1] - thread_bound_[t]; }
  /// thread_bound_ from threads_ positive shares (allocates nothing: balance_threads runs inside
  /// an evaluation); the pair chunks are cut anew at the next one.
  void set_thread_bounds(const double* shares) {
    double total = 0.0;
    for (int t = 0; t < threads_; ++t) total += shares[t];
    double sum = 0.0;
    thread_bound_[0] = 0.0;
    for (int t = 1; t < threads_; ++t) {
      sum += shares[t - 1];
      thread_bound_[t] = sum / total;
    }
    thread_bound_[threads_] = 1.0;
    prepared_generation_ = -1;
  }

  /// Derived data of a new list (or a new thread count): ranked radii, the chunks and which
  /// contributions each chunk defers. Allocates only when the list grew.
  void prepare() {
    if constexpr (cached_certificates) {
      if (cache_generation_ != neighbours_.generation()) restart_certificate_cache();
    }
    if (prepared_generation_ == neighbours_.generation() && prepared_threads_ == threads_) return;
    if (balanced_generation_ != neighbours_.generation()) {
      // a new list: its chunks cut by what the last one's took (not after set_thread_shares)
      if (prepared_threads_ == threads_) balance_threads();
      balanced_generation_ = neighbours_.generation();
    }
    prepared_generation_ = neighbours_.generation();
    prepared_threads_ = threads_;
    if constexpr (batched_pairs) {
      batch_scratch_.resize(static_cast<std::size_t>(threads_));
    } else if constexpr (disc_pairs) {
      disc_scratch_.resize(static_cast<std::size_t>(threads_),
                           std::vector<DiscCandidate>(block_pairs));
    } else {
      reach_scratch_.resize(static_cast<std::size_t>(threads_),
                            std::vector<PairStart>(block_pairs));
    }
    const auto& slots = neighbours_.slots();
    const std::size_t P = slots.size();
    const std::int32_t blocks = static_cast<std::int32_t>((P + block_pairs - 1) / block_pairs);
    block_stats_.resize(static_cast<std::size_t>(blocks));
    chunk_block_.assign(static_cast<std::size_t>(threads_) + 1, 0);
    defer_begin_.assign(static_cast<std::size_t>(threads_) + 1, 0);
    if (threads_ == 1) return;
    for (int t = 0; t <= threads_; ++t) chunk_block_[t] = range_begin(blocks, t);
    first_chunk_.assign(static_cast<std::size_t>(n_), -1);
    defer_mask_.assign(P, 0);
    block_defers_.assign(static_cast<std::size_t>(blocks), 0);
    defer_pairs_.clear();
    for (int t = 0; t < threads_; ++t) {
      defer_begin_[t] = static_cast<std::int32_t>(defer_pairs_.size());
      const std::size_t p0 = static_cast<std::size_t>(chunk_block_[t]) * block_pairs;
      const std::size_t p1 =
          std::min(P, static_cast<std::size_t>(chunk_block_[t + 1]) * block_pairs);
      for (std::size_t p = p0; p < p1; ++p) {
        const PairSlot& s = slots[p];
        std::uint8_t mask = 0;
        if (first_chunk_[s.a] < 0) first_chunk_[s.a] = t;
        if (first_chunk_[s.a] != t) mask |= 1;
        if (s.b < n_) {
          if (first_chunk_[s.b] < 0) first_chunk_[s.b] = t;
          if (first_chunk_[s.b] != t) mask |= 2;
        }
        defer_mask_[p] = mask;
        if (mask) {
          defer_pairs_.push_back(static_cast<std::int32_t>(p));
          block_defers_[p / block_pairs] = 1;
        }
      }
    }
    defer_begin_[threads_] = static_cast<std::int32_t>(defer_pairs_.size());
    defer_buffer_.resize(defer_pairs_.size());
  }

  /// A new list (new ranks) or a bad state: every odometer back to 0 and every cached
  /// certificate dropped (an odometer restarts, so a deadline of the old count would not hold).
  void restart_certificate_cache() {
    cache_generation_ = neighbours_.generation();
    std::fill(odometer_.begin(), odometer_.end(), 0.0);
    odometers_fresh_ = true;  // the next loading starts them from its poses
    for (NeighbourPair& pair : neighbours_.pairs())
      pair.warm.apart_until = WarmStart::nothing_cached;
  }

  /// Body k's odometer after it moved by (dx, dy) and turned by dtheta since the last loading of
  /// this rank (bounding radius rho); 0 in the first loading after a restart, whose last pose
  /// may be another particle's, or not finite.
  void advance_odometer(std::int32_t k, double dx, double dy, double dtheta, double rho) {
    odometer_[k] = odometers_fresh_
                       ? 0.0
                       : separation::odometer_advance(
                             odometer_[k], separation::odometer_step(dx, dy, dtheta, rho));
  }

  /// Ranked bodies of flowing particles [a0, a1) (pose; and, shapes_too, bounding radius and
  /// shape; the walls' pose and radius), zeroed ranked sums; the axes of oriented shapes by one
  /// unit_batch call. Returns 0 when their coordinates are finite, NaN otherwise (the sum of every
  /// coordinate times 0).
  double load_poses(const std::vector<Shape>& shapes, const state_type& x, std::int32_t a0,
                    std::int32_t a1, bool walls, bool shapes_too) {
    const bool identity = neighbours_.order().empty();
    // The arrays' pointers in locals, loaded once (not after every store of the loop).
    const std::int32_t* const order = neighbours_.order().data();
    const double* const state = x.data();
    const double* const radius = radius_.data();
    RankedBody* const bodies = body_.data();
    RankedSum* const sums = sum_.data();
    double finite = 0.0;
    if constexpr (Shape::has_orientation) {
      // unit(theta) of the range's particles in one batch (SIMD lanes), by rank
      double* const theta = ranked_theta_.data();
      for (std::int32_t a = a0; a < a1; ++a)
        theta[a] = state[3 * static_cast<std::size_t>(identity ? a : order[a]) + 2];
      unit_batch(theta + a0, static_cast<std::size_t>(a1 - a0), ranked_axis_x_.data() + a0,
                 ranked_axis_y_.data() + a0);
    }
    for (std::int32_t a = a0; a < a1; ++a) {
      const std::size_t i = static_cast<std::size_t>(identity ? a : order[a]);
      RankedBody& body = bodies[a];
      const double xi = state[3 * i], yi = state[3 * i + 1], ti = state[3 * i + 2];
      finite += (xi * 0.0 + yi * 0.0) + ti * 0.0;
      if constexpr (cached_certificates) {
        const Pose& last = body.pose();
        advance_odometer(a, xi - last.centre.x(), yi - last.centre.y(),
                         Shape::has_orientation ? ti - last.theta : 0.0, radius[i]);
      }
      if constexpr (Shape::has_orientation) {
        body.set_pose(
            Pose::with_axis(Vec2{xi, yi}, ti, Vec2{ranked_axis_x_[a], ranked_axis_y_[a]}));
      } else {
        body.set_pose(make_pose(xi, yi, ti));
      }
      sums[a] = RankedSum{};
    }
    if (shapes_too) {
      for (std::int32_t a = a0; a < a1; ++a) {
        const std::size_t i = static_cast<std::size_t>(identity ? a : order[a]);
        bodies[a].radius = radius[i];
        bodies[a].set_shape(shapes[i]);
      }
    }
    if constexpr (has_walls) {
      if (!walls) return finite;
      for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w) {
        const Pose pose = wall_pose(x, w);  // a wall body moves with its wall and never turns
        if constexpr (cached_certificates) {
          const Vec2& last = body_[n_ + w].centre();
          advance_odometer(n_ + w, pose.centre.x() - last.x(), pose.centre.y() - last.y(), 0.0,
                           0.0);
        }
        body_[n_ + w].set_pose(pose);
        body_[n_ + w].radius = radius_[n_ + w];
      }
    }
    return finite;
  }

  /// What the pair loop knows of pair p once its bounding circles overlap.
  struct PairStart {
    PairSlot slot;
    std::uint32_t pair;  // its index p in the list
    std::uint8_t mask;
    Deferred* out;  // its deferred slot (Deferring and an earlier chunk adds to a body), or null
    double shift;   // the image of b nearest to a is b shifted by -shift in x
    double dx, dy, d2;
  };
  /// Pair p's slot, deferred slot (index d, then d + 1, zeroed) and offset; false when its
  /// bounding circles are apart.
  template <bool Deferring>
  [[gnu::always_inline]] bool pair_in_reach(std::size_t p, std::int32_t& d, PairStart& c) {
    c.slot = neighbours_.slots()[p];
    c.pair = static_cast<std::uint32_t>(p);
    const RankedBody& body_a = body_[c.slot.a];
    const RankedBody& body_b = body_[c.slot.b];
    const Vec2& centre_a = body_a.centre();
    const Vec2& centre_b = body_b.centre();
    c.shift = pair_shift(c.slot);
    c.dx = (centre_b.x() - c.shift) - centre_a.x();
    c.dy = centre_b.y() - centre_a.y();
    const double reach = body_a.radius + body_b.radius;
    c.mask = Deferring ? defer_mask_[p] : 0;
    c.out = (Deferring && c.mask) ? &defer_buffer_[static_cast<std::size_t>(d++)] : nullptr;
    if (Deferring && c.out) *c.out = Deferred{};
    c.d2 = c.dx * c.dx + c.dy * c.dy;
    return !(c.d2 >= reach * reach);  // not `<`: a NaN distance is not skipped here
  }

  /// The image shift of a listed pair with these ranks (slot): the list's while its shifts hold,
  /// else taken anew from the ranked centres.
  [[gnu::always_inline]] double pair_shift(const PairSlot& slot) const {
    return neighbours_.shifts_cached() ? slot.shift
                                       : image_shift(boundary_.length(), body_[slot.a].centre().x(),
                                                     body_[slot.b].centre().x());
  }
  /// The next deferred slot (index d, then d + 1), zeroed, for listed pair p where its chunk
  /// defers it (defer_mask_), else -1.
  [[gnu::always_inline]] std::int32_t take_deferred_slot(std::size_t p, std::int32_t& d) {
    if (!defer_mask_[p]) return -1;
    defer_buffer_[static_cast<std::size_t>(d)] = Deferred{};
    return d++;
  }
  /// x-offset of the periodic image of a body at x = xb nearest to one at xa in a box of length L:
  /// the image lies at xb - image_shift(L, xa, xb).
  [[gnu::always_inline]] static double image_shift(double L, double xa, double xb) {
    return L * nearest_integer((xb - xa) / L);
  }
  /// The image of body b nearest to a, built in registers (no partial store).
  [[gnu::always_inline]] Pose image_pose(const PairStart& c) const {
    return image_pose(c.slot.b, c.shift);
  }
  /// Ranked body b with its centre's x set to image_x (the x of its image, x_b - shift).
  [[gnu::always_inline]] Pose image_pose_at(std::int32_t b, double image_x) const {
    const auto& image_b = body_[b].pose();  // a reference, or a disc's centre-only pose
    Pose pose_b;
    pose_b.centre = Vec2{image_x, image_b.centre.y()};
    pose_b.theta = image_b.theta;
    pose_b.axis = image_b.axis;
    return pose_b;
  }
  /// Ranked body b shifted by -shift in x.
  [[gnu::always_inline]] Pose image_pose(std::int32_t b, double shift) const {
    return image_pose_at(b, body_[b].centre().x() - shift);
  }

  /// True when the separation certificate proves pair p apart along its last normal (exact;
  /// geometry/separation_certificate.hpp), for the pairs that need the common-normal solver:
  /// first by the certificate cached in the pair's warm start (cached_apart), else by the
  /// certificate itself, whose verdict is then cached (cache_certificate). slot: its bodies.
  [[gnu::always_inline]] bool certified_apart(NeighbourPair& pair, const PairSlot& slot,
                                              const Pose& pose_b) {
    if constexpr (cached_certificates) {
      if (cached_apart(pair, slot)) return true;
      const RankedBody& a = body_[slot.a];
      auto excess = [&](const auto& shape_b) {
        return separation::excess(a.shape(), a.pose(), shape_b, pose_b, pair.warm);
      };
      const double e =
          slot.b >= n_ ? excess(wall_shapes_[slot.b - n_]) : excess(body_[slot.b].shape());
      const bool apart = pair.warm.valid & (e > 0.0);  // certified_apart_unbranched's verdict
      if (apart) cache_certificate(pair, slot, e);
      return apart;
    } else {
      return false;
    }
  }
  /// Whether the pair's cached certificate still holds at the odometers of its bodies (slot)
  /// (only while the list's image shifts are fixed: the certificate is about one image of b).
  [[gnu::always_inline]] bool cached_apart(const NeighbourPair& pair, const PairSlot& slot) const {
    if constexpr (cached_certificates) {
      return certificate_cache_ && neighbours_.shifts_cached() &&
             separation::still_apart(pair.warm, odometer_[slot.a] + odometer_[slot.b]);
    } else {
      return false;
    }
  }
  /// Caches the certificate of a pair it proved apart with excess e > 0 (slot: its bodies): the
  /// odometer sum up to which it holds.
  [[gnu::always_inline]] void cache_certificate(NeighbourPair& pair, const PairSlot& slot,
                                                double e) {
    if constexpr (cached_certificates) {
      pair.warm.apart_until = separation::apart_deadline(
          odometer_[slot.a] + odometer_[slot.b], e, body_[slot.a].radius + body_[slot.b].radius);
    }
  }

  /// Force and torques of an overlapping pair from its geometry, added as add_contact does.
  template <bool Recording>
  [[gnu::always_inline]] void add_geometry(BlockStats& s, const PairStart& c, const Vec2& centre_b,
                                           const ContactGeometry& g) {
    const double delta = -g.signed_distance;
    const Vec2 f = law_.force(delta) * g.normal;  // force on j; -f on i
    if constexpr (Recording) s.record->push_back({c.pair, c.shift, g.normal, delta});
    double ta = 0.0, tb = 0.0;
    if constexpr (contact_torques) {
      ta = cross(g.contact_point - body_[c.slot.a].centre(), f);
      tb = cross(g.contact_point - centre_b, f);
    }
    add_contact(s, c.slot, c.mask, c.out, delta, f, ta, tb);
  }

  using clock_time = std::chrono::steady_clock::time_point;
  /// Sets gathered_, the loop of this evaluation (thread 0's chunk has `pairs` listed pairs);
  /// returns whether its time goes to the measured choice (loop_done).
  bool choose_loop(std::size_t pairs) {
    gathered_ = measured_loop_ ? loop_choice_.loop() == 1 : pairs > branching_pairs_;
    return measured_loop_ && loop_choice_.timing();
  }
  void loop_done(bool timed, clock_time start) {
    if (!measured_loop_) return;
    const std::chrono::duration<double> took =
        timed ? std::chrono::steady_clock::now() - start : std::chrono::duration<double>{};
    loop_choice_.done(took.count());
  }

  /// pairs_in_blocks with or without recording, as set_contact_recording left it.
  template <bool Deferring>
  void pair_loop(std::int32_t k0, std::int32_t k1, std::int32_t d, int t) {
    if (record_contacts_)
      pairs_in_blocks<Deferring, true>(k0, k1, d, t);
    else
      pairs_in_blocks<Deferring, false>(k0, k1, d, t);
  }

  /// The pair loop over blocks [k0, k1) on thread t. Deferring: contributions flagged in
  /// defer_mask_ go to defer_buffer_ from index d, in pair order; a block with no flagged pair
  /// (block_defers_: every block of the first chunk, and all but two or three of the second's
  /// in the disc scene at N = 1e4) runs the loop that does not defer, the same sums without
  /// reading the masks (docs/performance.md, session 20). Recording: each contact is also kept
  /// in the thread's contact_record_ (a loop of its own, so that the loop without recording is
  /// the one it was: a run-time test per contact made the disc scene's loop slower, measured).
  template <bool Deferring, bool Recording>
  void pairs_in_blocks(std::int32_t k0, std::int32_t k1, std::int32_t d, int t) {
    auto& pairs = neighbours_.pairs();
    const std::size_t P = pairs.size();
    const bool gather = measured_loop_
                            ? gathered_
                            : static_cast<std::size_t>(k1 - k0) * block_pairs > branching_pairs_;
    if constexpr (batched_pairs) {
      for (std::int32_t k = k0; k < k1; k += batch_blocks) {
        const std::int32_t k_end = std::min(k1, k + batch_blocks);
        BlockStats s[batch_blocks];
        bool defers = false;
        for (std::int32_t m = k; m < k_end; ++m) {
          if constexpr (Recording) s[m - k].record = &contact_record_[static_cast<std::size_t>(t)];
          defers |= Deferring && block_defers_[static_cast<std::size_t>(m)];
        }
        const std::size_t p0 = static_cast<std::size_t>(k) * block_pairs;
        const std::size_t p1 = std::min(P, static_cast<std::size_t>(k_end) * block_pairs);
        BatchScratch& scratch = batch_scratch_[static_cast<std::size_t>(t)];
        if (defers)
          batched_block<Deferring, Recording>(p0, p1, d, gather, scratch, s);
        else
          batched_block<false, Recording>(p0, p1, d, gather, scratch, s);
        for (std::int32_t m = k; m < k_end; ++m)
          block_stats_[static_cast<std::size_t>(m)] = s[m - k];
      }
      return;
    }
    for (std::int32_t k = k0; k < k1; ++k) {
      BlockStats s;
      if constexpr (Recording) s.record = &contact_record_[static_cast<std::size_t>(t)];
      const std::size_t p0 = static_cast<std::size_t>(k) * block_pairs;
      const std::size_t p1 = std::min(P, p0 + block_pairs);
      if (Deferring && block_defers_[static_cast<std::size_t>(k)])
        pair_block<Deferring, Recording>(p0, p1, d, gather, t, s);
      else
        pair_block<false, Recording>(p0, p1, d, gather, t, s);
      block_stats_[static_cast<std::size_t>(k)] = s;
    }
  }
  /// The listed pairs [p0, p1) of one block on thread t, by the shape's loop.
  template <bool Deferring, bool Recording>
  [[gnu::always_inline]] void pair_block(std::size_t p0, std::size_t p1, std::int32_t& d,
                                         bool gather, int t, BlockStats& s) {
    if constexpr (disc_pairs) {
      disc_block<Deferring, Recording>(p0, p1, d, gather,
                                       disc_scratch_[static_cast<std::size_t>(t)].data(), s);
    } else {
      PairStart* const scratch = reach_scratch_[static_cast<std::size_t>(t)].data();
      reach_block<Deferring>(p0, p1, d, gather, scratch, s, [&](BlockStats& b, const PairStart& c) {
        general_pair<Recording>(b, c);
      });
    }
  }

  /// A pair whose bounding circles overlap, by the shapes' contact geometry: unless the
  /// separation certificate proves it apart, its overlap-only contact call and, if it overlaps,
  /// its force and torques.
  template <bool Recording>
  [[gnu::always_inline]] void general_pair(BlockStats& s, const PairStart& c) {
    const Pose pose_b = image_pose(c);
    NeighbourPair& pair = neighbours_.pairs()[c.pair];
    if (certified_apart(pair, c.slot, pose_b)) return;
    const RankedBody& a = body_[c.slot.a];
    ContactGeometry g;
    if (!(c.slot.b >= n_ ? contact_if_overlapping(a.shape(), a.pose(), wall_shapes_[c.slot.b - n_],
                                                  pose_b, &pair.warm, g)
                         : contact_if_overlapping(a.shape(), a.pose(), body_[c.slot.b].shape(),
                                                  pose_b, &pair.warm, g)))
      return;
    add_geometry<Recording>(s, c, pose_b.centre, g);
  }

  /// The pairs [p0, p1) whose bounding circles overlap, each handed to evaluate(s, c) in pair
  /// order. gather = false: one pass with a branch on that test. gather = true: two passes, the
  /// pairs within reach first gathered into cand without a branch on it, then evaluated. The
  /// test's outcome is close to random along the list, and a branch on it mispredicts every few
  /// pairs once the list is too long for the branch predictor to learn its pattern (the disc
  /// scene's pair loop on this machine: 9.4 ns per particle at N = 1e4, 25 at 1e5 with the
  /// branch; 13.5 and 13.4 gathered; docs/performance.md, session 8). Same sums either way.
  template <bool Deferring, class Evaluate>
  [[gnu::always_inline]] void reach_block(std::size_t p0, std::size_t p1, std::int32_t& d,
                                          bool gather, PairStart* cand, BlockStats& s,
                                          Evaluate&& evaluate) {
    if (!gather) {
      for (std::size_t p = p0; p < p1; ++p) {
        PairStart c;
        if (pair_in_reach<Deferring>(p, d, c) && !axes_certified_apart(c)) evaluate(s, c);
      }
      return;
    }
    std::size_t nc = gather_in_reach<Deferring>(p0, p1, d, cand);
    if constexpr (axes_certificate) {
      // Second stage: the pairs within reach that the axes certificate does not prove apart,
      // compacted in place without a branch on its outcome (what is left is mostly touching).
      std::size_t kept = 0;
      for (std::size_t q = 0; q < nc; ++q) {
        const PairStart c = cand[q];
        cand[kept] = c;
        kept += !axes_certified_apart(c);
      }
      nc = kept;
    }
    for (std::size_t q = 0; q < nc; ++q) evaluate(s, cand[q]);
  }

  /// Spherocylinder pairs: whether the certificate along the two bodies' axes and normals proves
  /// pair c apart (geometry/separation_certificate.hpp); wall pairs are not tested (a wall body's
  /// ranked record holds its pose, not its shape).
  [[gnu::always_inline]] bool axes_certified_apart(const PairStart& c) const {
    if constexpr (axes_certificate) {
      const RankedBody& a = body_[c.slot.a];
      return c.slot.b < n_ && separation::axes_certified_apart(
                                  a.shape(), a.pose(), body_[c.slot.b].shape(), image_pose(c));
    } else {
      return false;
    }
  }

  /// The starts of the pairs [p0, p1) whose bounding circles overlap, into out in pair order,
  /// without a branch on that test (every start is written at the next free place and kept by
  /// advancing the count); returns their number.
  template <bool Deferring>
  [[gnu::always_inline]] std::size_t gather_in_reach(std::size_t p0, std::size_t p1,
                                                     std::int32_t& d, PairStart* out) {
    std::size_t n = 0;
    for (std::size_t p = p0; p < p1; ++p) {
      PairStart c;  // in registers: no load waits for the address of the previous store
      const bool in_reach = pair_in_reach<Deferring>(p, d, c);
      out[n] = c;
      n += in_reach;
    }
    return n;
  }

  /// Where add_contact adds: the ranked sums, and the counts that tell a wall body.
  struct SumTarget {
    RankedSum* sums;
    std::int32_t flowing, bottom;  // n_ and n_bottom_
  };
  SumTarget sum_target() { return {sum_.data(), n_, n_bottom_}; }
  /// What the disc loop reads of the field, as locals of the loop: read through `this`, the
  /// compiler reloads each after every store into the sums.
  struct DiscLocals {
    const RankedBody* bodies;
    SumTarget to;
    Law law;
  };
  DiscLocals disc_locals() { return {body_.data(), sum_target(), law_}; }
  /// A disc pair whose bounding circles overlap (geometry/disc_disc.hpp, the same operations):
  /// s = |r| - r_a - r_b with the ranked radii, n = r / |r|. No shape, pair record or warm start
  /// is touched (a disc's warm start is read only for concentric discs, which take the general
  /// path, as does a NaN distance), from the pieces the pair loop has: ranks (slot.a, slot.b), r =
  /// (dx, dy), d2 = |r|^2 (not negative, or NaN), deferral mask and slot; start() gives the whole
  /// PairStart (list index, image shift) where the recording or the general path needs it.
  template <bool Recording, class Start>
  [[gnu::always_inline]] void disc_pair(BlockStats& s, const DiscLocals& l, const PairSlot& slot,
                                        double dx, double dy, double d2, std::uint8_t mask,
                                        Deferred* out, Start&& start) {
    const double dist = sqrt_nonnegative(d2);
    if (!(dist > 0.0)) [[unlikely]] {
      general_pair<Recording>(s, start());
      return;
    }
    const double delta = -((dist - l.bodies[slot.a].radius) - l.bodies[slot.b].radius);
    const Vec2 n{dx / dist, dy / dist};
    const Vec2 f = l.law.force(delta) * n;  // force on j
    if constexpr (Recording) {
      const PairStart c = start();
      s.record->push_back({c.pair, c.shift, n, delta});
    }
    add_contact(l.to, s, slot, mask, out, delta, f, 0.0, 0.0);
  }

  /// A disc pair within reach as the gathered disc loop keeps it between its two passes: 32 B,
  /// half a PairStart, so that the first pass, which visits every listed pair, stores half as
  /// much (the list index and the image shift are read again only where needed).
  struct DiscCandidate {
    std::int32_t a, b;      // ranks (b: or a wall body's index)
    std::uint32_t pair;     // its index p in the list (Deferring or Recording)
    std::int32_t deferred;  // its slot in defer_buffer_ (Deferring), or -1
    double dx, dy;          // r = c_b - c_a, b's image nearest to a
  };
  static_assert(offsetof(DiscCandidate, b) == offsetof(DiscCandidate, a) + 4 &&
                offsetof(PairSlot, b) == offsetof(PairSlot, a) + 4);  // (a, b) copied as 8 bytes
  /// The disc pairs [p0, p1) whose bounding circles overlap, each evaluated by disc_pair in pair
  /// order: as reach_block (the same tests on the same numbers, so the same sums), with the
  /// gathered pass writing DiscCandidates and the image-shift test taken out of its loop.
  template <bool Deferring, bool Recording>
  [[gnu::always_inline]] void disc_block(std::size_t p0, std::size_t p1, std::int32_t& d,
                                         bool gather, DiscCandidate* cand, BlockStats& s) {
    const DiscLocals l = disc_locals();
    if (!gather) {
      for (std::size_t p = p0; p < p1; ++p) {
        PairStart c;
        if (pair_in_reach<Deferring>(p, d, c))
          disc_pair<Recording>(s, l, c.slot, c.dx, c.dy, c.d2, c.mask, c.out, [&] { return c; });
      }
      return;
    }
    const std::size_t n =
        neighbours_.shifts_cached()
            ? gather_disc_candidates<Deferring, Recording, true>(p0, p1, d, cand)
            : gather_disc_candidates<Deferring, Recording, false>(p0, p1, d, cand);
    const PairSlot* const slots = neighbours_.slots().data();
    for (std::size_t q = 0; q < n; ++q) {
      const DiscCandidate& k = cand[q];
      const PairSlot slot{k.a, k.b, 0.0};
      const double d2 = k.dx * k.dx + k.dy * k.dy;
      const bool deferred = Deferring && k.deferred >= 0;
      const std::uint8_t mask = deferred ? defer_mask_[k.pair] : 0;
      Deferred* const out =
          deferred ? &defer_buffer_[static_cast<std::size_t>(k.deferred)] : nullptr;
      auto start = [&] {  // the PairStart pair_in_reach gave this pair
        PairStart c;
        c.pair = static_cast<std::uint32_t>(p0);
        if constexpr (Deferring || Recording) {
          c.pair = k.pair;
        } else {  // not stored: the pair of these ranks in the block (a list holds a pair once)
          while (slots[c.pair].a != k.a || slots[c.pair].b != k.b) ++c.pair;
        }
        c.slot = slots[c.pair];
        c.mask = mask;
        c.out = out;
        c.shift = pair_shift(c.slot);
        c.dx = k.dx;
        c.dy = k.dy;
        c.d2 = d2;
        return c;
      };
      disc_pair<Recording>(s, l, slot, k.dx, k.dy, d2, mask, out, start);
    }
  }
  /// gather_in_reach for discs: the DiscCandidates of the pairs [p0, p1) whose bounding circles
  /// overlap, without a branch on that test, by pair_in_reach's operations; returns their number.
  /// ShiftsCached: whether the list's image shifts hold (NeighbourList::shifts_cached). The list
  /// index is stored only where the deferral or the recording reads it (a store per listed pair
  /// less; the general path of concentric discs looks it up).
  template <bool Deferring, bool Recording, bool ShiftsCached>
  [[gnu::always_inline]] std::size_t gather_disc_candidates(std::size_t p0, std::size_t p1,
                                                            std::int32_t& d, DiscCandidate* out) {
    const PairSlot* const slots = neighbours_.slots().data();
    const RankedBody* const bodies = body_.data();
    const double L = boundary_.length();
    std::size_t n = 0;
    for (std::size_t p = p0; p < p1; ++p) {
      const PairSlot& slot = slots[p];
      // a and b in one 8-byte load and store through a general register (member by member,
      // GCC loads them into a vector register and takes them apart there: three instructions
      // more per pair)
      std::uint64_t ab;
      std::memcpy(&ab, &slot.a, sizeof ab);
      const auto low = static_cast<std::int32_t>(ab & 0xffffffffu);
      const auto high = static_cast<std::int32_t>(ab >> 32);
      constexpr bool little = std::endian::native == std::endian::little;  // a at the lower address
      const std::int32_t a = little ? low : high, b = little ? high : low;
      const RankedBody& body_a = bodies[a];
      const RankedBody& body_b = bodies[b];
      const Vec2& centre_a = body_a.centre();
      const Vec2& centre_b = body_b.centre();
      const double shift = ShiftsCached ? slot.shift : image_shift(L, centre_a.x(), centre_b.x());
      const double dx = (centre_b.x() - shift) - centre_a.x();
      const double dy = centre_b.y() - centre_a.y();
      const double reach = body_a.radius + body_b.radius;
      DiscCandidate& c = out[n];  // field by field: no deferred slot stored when not Deferring
      std::memcpy(&c.a, &ab, sizeof ab);  // a, b
      if constexpr (Deferring || Recording) c.pair = static_cast<std::uint32_t>(p);
      if constexpr (Deferring) c.deferred = take_deferred_slot(p, d);
      c.dx = dx;
      c.dy = dy;
      n += !(dx * dx + dy * dy >= reach * reach);  // not `<`: a NaN distance is kept
    }
    return n;
  }

  /// An ellipse pair as the batched loop keeps it between its passes: 32 B (a PairStart is 64),
  /// the list index, the ranks, the deferred slot and x of b's image nearest to a; the rest is
  /// read again where needed.
  struct EllipseCandidate {
    std::int32_t a, b;      // ranks (b: or a wall body's index)
    std::uint32_t pair;     // its index p in the list
    std::int32_t deferred;  // its slot in defer_buffer_ (Deferring), or -1
    double image_x;         // x_b - shift: x of b's image nearest to a
    std::int32_t result;    // >= 0: its ellipse-ellipse job; < 0: -1 - its wall result
  };
  static_assert(sizeof(EllipseCandidate) == 32);
  /// One thread's work arrays for batched_block, sized for a block (allocated once).
  struct BatchScratch {
    std::vector<EllipseCandidate> candidates;
    std::vector<ContactJob<Ellipse, Ellipse>> jobs;
    // ellipse-disc wall pairs (batched_disc_walls): their jobs and certificates; their results,
    // as those of the wall pairs of another shape (solved one by one), go to wall_geometry and
    // wall_overlapping
    std::vector<ContactJob<Ellipse, Disc>> wall_jobs;
    std::vector<double> wall_excess;
    std::unique_ptr<bool[]> wall_apart;
    std::vector<ContactGeometry> geometry, wall_geometry;
    std::vector<double> excess;  // the jobs' certificates (certified_contact_if_overlapping_batch)
    std::unique_ptr<bool[]> overlapping, wall_overlapping, apart;
    BatchScratch()
        : candidates(batch_pairs),
          jobs(batch_pairs),
          wall_jobs(batched_disc_walls ? batch_pairs : 0),
          wall_excess(batched_disc_walls ? batch_pairs : 0),
          wall_apart(batched_disc_walls ? new bool[batch_pairs] : nullptr),
          geometry(batch_pairs),
          wall_geometry(batch_pairs),
          excess(batch_pairs),
          overlapping(new bool[batch_pairs]),
          wall_overlapping(new bool[batch_pairs]),
          apart(new bool[batch_pairs]) {}
    BatchScratch(const BatchScratch&) : BatchScratch() {}
    BatchScratch& operator=(const BatchScratch&) { return *this; }
    static constexpr std::size_t bytes() {
      return batch_pairs * (sizeof(EllipseCandidate) + sizeof(ContactJob<Ellipse, Ellipse>) +
                            2 * sizeof(ContactGeometry) + sizeof(double) + 3 * sizeof(bool)) +
             (batched_disc_walls ? batch_pairs * (sizeof(ContactJob<Ellipse, Disc>) +
                                                  sizeof(double) + sizeof(bool))
                                 : 0);
    }
  };
  /// The ellipse pairs [p0, p1) of up to batch_blocks blocks (p0 a block's first pair, stats
  /// their statistics in block order): the candidates (bounding circles overlap, not certified
  /// apart) in pair order, the ellipse-ellipse ones evaluated in one batch, those with disc walls
  /// in another, the others (walls of another shape) by the scalar call, then every overlapping
  /// candidate added in pair order, to its own block's statistics.
  /// gather: the candidates are picked without a branch on the two tests (as in reach_block).
  template <bool Deferring, bool Recording>
  void batched_block(std::size_t p0, std::size_t p1, std::int32_t& d, bool gather, BatchScratch& b,
                     BlockStats* stats) {
    auto& pairs = neighbours_.pairs();
    EllipseCandidate* const cand = b.candidates.data();
    std::size_t nc = 0, nj = 0, ns = 0;
    // Candidate k (within reach, not vouched apart by a cached certificate), whose image of b
    // has pose pose_b: an ellipse pair becomes a job of the certified batch, which tests its
    // certificate in the lanes, and so does a disc wall body in the ellipse-disc batch; a wall
    // body of another shape is certified and solved here.
    auto add_candidate = [&](EllipseCandidate k, const Pose& pose_b) {
      NeighbourPair& pair = pairs[k.pair];
      const RankedBody& a = body_[k.a];
      if (k.b < n_) {
        b.jobs[nj] = {&a.shape(), &a.pose(), &body_[k.b].shape(), pose_b, &pair.warm};
        k.result = static_cast<std::int32_t>(nj++);
      } else if constexpr (batched_walls) {
        b.jobs[nj] = {&a.shape(), &a.pose(), &wall_shapes_[k.b - n_], pose_b, &pair.warm};
        k.result = static_cast<std::int32_t>(nj++);
      } else if constexpr (batched_disc_walls) {
        b.wall_jobs[ns] = {&a.shape(), &a.pose(), &wall_shapes_[k.b - n_], pose_b, &pair.warm};
        k.result = -1 - static_cast<std::int32_t>(ns++);
      } else {
        // few, a predictable branch on the wall
        if (certified_apart(pair, PairSlot{k.a, k.b, 0.0}, pose_b)) return;
        b.wall_overlapping[ns] = contact_if_overlapping(a.shape(), a.pose(), wall_shapes_[k.b - n_],
                                                        pose_b, &pair.warm, b.wall_geometry[ns]);
        k.result = -1 - static_cast<std::int32_t>(ns++);
      }
      cand[nc++] = k;
    };
    if (!gather) {
      for (std::size_t p = p0; p < p1; ++p) {
        PairStart c;
        // The cached certificate first where nothing defers (it reads the pair and two
        // odometers, not the bodies: a third of the listed pairs then costs no body record;
        // docs/performance.md, session 20); else the reach first, which takes the pair's
        // deferred slot whatever the certificate says.
        if (Deferring ? !pair_in_reach<Deferring>(p, d, c) || cached_apart(pairs[p], c.slot)
                      : cached_apart(pairs[p], neighbours_.slots()[p]) ||
                            !pair_in_reach<Deferring>(p, d, c))
          continue;
        const Pose pose_b = image_pose(c);
        const std::int32_t deferred =
            Deferring && c.out ? static_cast<std::int32_t>(c.out - defer_buffer_.data()) : -1;
        add_candidate({c.slot.a, c.slot.b, c.pair, deferred, pose_b.centre.x(), 0}, pose_b);
      }
    } else {
      // The pairs within reach that no cached certificate vouches for, gathered without a
      // branch on either test (reach_block says why).
      const bool cached = cached_certificates && certificate_cache_;
      const std::size_t nr =
          neighbours_.shifts_cached()
              ? (cached ? gather_ellipse_candidates<Deferring, true, true>(p0, p1, d, cand)
                        : gather_ellipse_candidates<Deferring, true, false>(p0, p1, d, cand))
              : gather_ellipse_candidates<Deferring, false, false>(p0, p1, d, cand);
      for (std::size_t q = 0; q < nr; ++q) {
        const EllipseCandidate k = cand[q];
        add_candidate(k, image_pose_at(k.b, k.image_x));
      }
    }
    certified_contact_if_overlapping_batch(std::span(b.jobs.data(), nj), b.geometry.data(),
                                           b.overlapping.get(), b.excess.data(), b.apart.get());
    if constexpr (batched_disc_walls) {
      certified_contact_if_overlapping_batch(std::span(b.wall_jobs.data(), ns),
                                             b.wall_geometry.data(), b.wall_overlapping.get(),
                                             b.wall_excess.data(), b.wall_apart.get());
    }
    const PairSlot* const slots = neighbours_.slots().data();
    for (std::size_t q = 0; q < nc; ++q) {
      const EllipseCandidate& k = cand[q];
      const std::size_t r = static_cast<std::size_t>(k.result >= 0 ? k.result : -1 - k.result);
      // proved apart in a batch: its certificate cached, nothing solved (a wall pair solved here
      // was certified before it became a candidate)
      const bool job = k.result >= 0;
      if (job ? b.apart[r] : batched_disc_walls && b.wall_apart[r]) {
        cache_certificate(pairs[k.pair], PairSlot{k.a, k.b, 0.0},
                          job ? b.excess[r] : b.wall_excess[r]);
        continue;
      }
      const bool overlapping = job ? b.overlapping[r] : b.wall_overlapping[r];
      if (!overlapping) continue;
      PairStart c;  // what add_geometry reads of the PairStart pair_in_reach gave this pair
      c.slot = slots[k.pair];
      c.pair = k.pair;
      const bool deferred = Deferring && k.deferred >= 0;
      c.mask = deferred ? defer_mask_[k.pair] : 0;
      c.out = deferred ? &defer_buffer_[static_cast<std::size_t>(k.deferred)] : nullptr;
      if constexpr (Recording) c.shift = pair_shift(c.slot);
      add_geometry<Recording>(stats[(k.pair - p0) / block_pairs], c,
                              Vec2{k.image_x, body_[k.b].centre().y()},
                              job ? b.geometry[r] : b.wall_geometry[r]);
    }
  }
  /// The EllipseCandidates of the pairs [p0, p1) whose bounding circles overlap and, Cached,
  /// whose cached certificate does not hold (cached_apart), without a branch on either test, by
  /// pair_in_reach's and cached_apart's operations; returns their number. ShiftsCached: whether
  /// the list's image shifts hold (Cached implies it: a cached certificate is about one image).
  template <bool Deferring, bool ShiftsCached, bool Cached>
  [[gnu::always_inline]] std::size_t gather_ellipse_candidates(std::size_t p0, std::size_t p1,
                                                               std::int32_t& d,
                                                               EllipseCandidate* out) {
    static_assert(ShiftsCached || !Cached);
    const PairSlot* const slots = neighbours_.slots().data();
    const NeighbourPair* const pairs = neighbours_.pairs().data();
    const RankedBody* const bodies = body_.data();
    const double* const odometer = cached_certificates && Cached ? odometer_.data() : nullptr;
    const double L = boundary_.length();
    std::size_t n = 0;
    for (std::size_t p = p0; p < p1; ++p) {
      const PairSlot& slot = slots[p];
      const std::int32_t a = slot.a, b = slot.b;
      const RankedBody& body_a = bodies[a];
      const RankedBody& body_b = bodies[b];
      const Vec2& centre_a = body_a.centre();
      const Vec2& centre_b = body_b.centre();
      const double shift = ShiftsCached ? slot.shift : image_shift(L, centre_a.x(), centre_b.x());
      const double image_x = centre_b.x() - shift;
      const double dx = image_x - centre_a.x();
      const double dy = centre_b.y() - centre_a.y();
      const double reach = body_a.radius + body_b.radius;
      EllipseCandidate& c = out[n];
      c.a = a;
      c.b = b;
      c.pair = static_cast<std::uint32_t>(p);
      if constexpr (Deferring) c.deferred = take_deferred_slot(p, d);
      c.image_x = image_x;
      bool keep = !(dx * dx + dy * dy >= reach * reach);  // not `<`: a NaN distance is kept
      if constexpr (Cached)
        keep &= !separation::still_apart(pairs[p].warm, odometer[a] + odometer[b]);
      n += keep;
    }
    return n;
  }

  /// Adds one contact of overlap delta, force f on b (-f on a) and torques ta, tb to the ranked
  /// sums (or to its deferred slot out) and to the block's statistics.
  void add_contact(BlockStats& s, const PairSlot& slot, std::uint8_t mask, Deferred* out,
                   double delta, const Vec2& f, double ta, double tb) {
    add_contact(sum_target(), s, slot, mask, out, delta, f, ta, tb);
  }
  /// The same into the sums of `to` (a loop's locals).
  [[gnu::always_inline]] static void add_contact(const SumTarget& to, BlockStats& s,
                                                 const PairSlot& slot, std::uint8_t mask,
                                                 Deferred* out, double delta, const Vec2& f,
                                                 double ta, double tb) {
    s.overlap_sum += delta;
    s.overlap_max = std::max(s.overlap_max, delta);
    if (out) *out = Deferred{f.x(), f.y(), ta, tb, true};
    if (!(mask & 1)) {
      RankedSum& sa = to.sums[slot.a];
      sa.fx -= f.x();
      sa.fy -= f.y();
      if constexpr (contact_torques) sa.torque -= ta;
      ++sa.count;
    }
    if (slot.b < to.flowing) {
      if (!(mask & 2)) {
        RankedSum& sb = to.sums[slot.b];
        sb.fx += f.x();
        sb.fy += f.y();
        if constexpr (contact_torques) sb.torque += tb;
        ++sb.count;
      }
      ++s.contacts_flowing;
    } else {
      ++s.contacts_wall;
      if (slot.b - to.flowing < to.bottom) {
        s.bottom_x += f.x();
        s.bottom_y += f.y();
      } else {
        s.top_x += f.x();
        s.top_y += f.y();
      }
    }
  }

  /// Adds the deferred contributions in pair order (chunk by chunk, so after every direct one).
  void apply_deferred() {
    const PairSlot* slots = neighbours_.slots().data();
    for (std::size_t q = 0; q < defer_pairs_.size(); ++q) {
      const Deferred& c = defer_buffer_[q];
      if (!c.contact) continue;
      const std::int32_t p = defer_pairs_[q];
      const PairSlot& s = slots[p];
      const std::uint8_t mask = defer_mask_[static_cast<std::size_t>(p)];
      if (mask & 1) {
        RankedSum& sa = sum_[s.a];
        sa.fx -= c.fx;
        sa.fy -= c.fy;
        if constexpr (contact_torques) sa.torque -= c.torque_a;
        ++sa.count;
      }
      if (mask & 2) {
        RankedSum& sb = sum_[s.b];
        sb.fx += c.fx;
        sb.fy += c.fy;
        if constexpr (contact_torques) sb.torque += c.torque_b;
        ++sb.count;
      }
    }
  }

  void body_positions(const state_type& x) {
    for (std::int32_t i = 0; i < n_; ++i) {
      body_x_[i] = x[3 * i];
      body_y_[i] = x[3 * i + 1];
    }
    for (std::int32_t w = 0; w < n_bottom_ + n_top_; ++w) {
      const Vec2 c = wall_centre(x, w);
      body_x_[n_ + w] = c.x();
      body_y_[n_ + w] = c.y();
    }
  }

  Boundary boundary_;
  Law law_;
  double skin_, margin_;
  double reach_max_ = 0.0;  // the largest pair reach r_i + r_j + margin
  std::int32_t n_ = 0, n_bottom_ = 0, n_top_ = 0;
  NeighbourList neighbours_;
  std::vector<double> radius_, body_x_, body_y_;
  std::vector<Shape> shapes_;  // the particles' shapes (support_filtered only)
  // The user-ordered copies of the sums (publish_sums) and whether they lag the last evaluation.
  mutable std::vector<double> fx_, fy_, torque_;
  mutable std::vector<std::int32_t> contact_count_;
  mutable bool sums_pending_ = false;
  std::vector<RankedBody> body_;
  // Ranked like body_: each body's odometer since the cache's restart (cached_certificates),
  // and the list generation it counts for (-1: restart at the next evaluation).
  std::vector<double> odometer_;
  long cache_generation_ = -1;
  bool odometers_fresh_ = true;  // restarted since the last loading of the poses
  bool certificate_cache_ = true;
  // Ranked: the orientations of the flowing particles and their unit(theta), computed in one
  // unit_batch call per loading of the poses (Shape::has_orientation only).
  std::vector<double> ranked_theta_, ranked_axis_x_, ranked_axis_y_;
  std::vector<RankedSum> sum_;
  std::vector<Pose> wall_base_;
  // Poses by body in the user's order, for visit_pairs and the support filter of a rebuild
  // (empty unless one of them is used).
  std::vector<Pose> visit_poses_;
  std::vector<wall_shape_type> wall_shapes_;
  // Blocks, chunks and deferred contributions.
  std::vector<BlockStats> block_stats_;
  std::vector<std::int32_t> chunk_block_, defer_begin_, first_chunk_, defer_pairs_;
  std::vector<std::uint8_t> defer_mask_;
  std::vector<std::uint8_t> block_defers_;  // per block: whether any of its pairs defers
  std::vector<Deferred> defer_buffer_;
  std::vector<BatchScratch> batch_scratch_;  // per thread (ellipse particles only)
  // Per thread, a block's pairs within reach (the other shapes' two-pass loop).
  std::vector<std::vector<PairStart>> reach_scratch_;
  std::vector<std::vector<DiscCandidate>> disc_scratch_;  // the same for the disc loop
  int threads_ = 1, requested_threads_ = 1, prepared_threads_ = 0;
  // Where each thread's part begins, as a fraction (thread_bound_[threads_] = 1), and each
  // thread's time from the start of the pair chunks to the end of its own, summed over the
  // evaluations since the chunks were cut (each in a cache line of its own).
  std::array<double, max_threads + 1> thread_bound_{0.0, 1.0};
  struct alignas(64) FinishTime {
    double seconds = 0.0;
  };
  std::vector<FinishTime> finish_ = std::vector<FinishTime>(1);
  int finish_samples_ = 0;
  bool balancing_ = true;
  long balanced_generation_ = -1;  // the list whose chunks the shares were last balanced for
  std::size_t branching_pairs_ = std::size_t{1} << (batched_pairs                    ? 14
                                                    : axes_certificate || disc_pairs ? 13
                                                                                     : 15);
  // The loop chosen by measurement (set_measured_loop_choice), and the one of the last evaluation.
  bool measured_loop_ = true, gathered_ = false;
  LoopChoice loop_choice_;
  long prepared_generation_ = -1;
  // The list generation and the shapes whose radii and shapes the ranked bodies hold.
  long shapes_generation_ = -1;
  const Shape* shapes_source_ = nullptr;
  // Contacts of the last evaluation, per thread in pair order (set_contact_recording), and the
  // state and list they were found for.
  bool record_contacts_ = false, recorded_ = false;
  long recorded_generation_ = -1;
  std::vector<std::vector<RecordedContact>> contact_record_;
  std::vector<double> recorded_state_;
  PoolHolder pool_;
};

}  // namespace shearjam
