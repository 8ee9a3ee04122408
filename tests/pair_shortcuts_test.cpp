// labels: unit dynamics
// The two shortcuts of the pair loop for oriented particles, each against a brute-force oracle
// over every pair of bodies (nearest periodic image, not the neighbour list):
// - the support-filtered neighbour list (ContactForceField::keep_pairs_within_support_reach):
//   every pair that touches is listed at every step of a sheared run, also a pair that a turn in
//   place brings into contact;
// - the cached separation certificates (geometry/separation_certificate.hpp, apart_deadline):
//   every pair the cache vouches for is apart, and a run with the cache is the run without it,
//   bit for bit, whatever the threads and the shape of the pair loop.
// And the gathered loops' own records of a pair (ContactForceField::DiscCandidate and
// EllipseCandidate): against the branching loop, the same sums and recorded contacts to the bit,
// concentric discs included, with the recording on and off.
#include <gtest/gtest.h>

#include <bench/peers/scene.hpp>
#include <bit>
#include <cstring>
#include <policies/boundary/unbounded.hpp>
#include <random>
#include <set>
#include <shearjam/geometry/contact.hpp>
#include <utility>
#include <vector>

namespace shearjam {
namespace {

/// A dense sheared scene (phi = 0.84, alpha = 3) under stress control, its placement overlaps
/// relaxing: particles that move and turn fast, many contacts.
template <class Shape>
auto sheared_scene(int particles = 400) {
  bench::SceneSettings s;
  s.particles = particles;
  s.aspect = 3.0;
  s.control = Control::stress;
  s.shear_rate = 0.5;
  s.dt = 1e-4;
  IntegratorSettings is;
  is.max_displacement = 0.02;
  return bench::make_scene<Shape, CappedEuler>(s, is);
}

/// Calls f(i, j, geometry) for every pair of bodies whose bounding circles overlap (j >= N: wall
/// body j - N), at state x, by contact() on the nearest image.
template <class Sim, class F>
void for_each_pair_by_brute_force(const Sim& sim, F&& f) {
  const auto& sys = sim.system();
  const auto& x = sim.state();
  const std::int32_t N = sys.particle_count();
  const double L = sys.boundary().length();
  const auto& shapes = sys.particles().shape;
  for (std::int32_t i = 0; i < N; ++i) {
    const Pose pose_i{Vec2{x[3 * i], x[3 * i + 1]}, x[3 * i + 2]};
    const auto& si = shapes[static_cast<std::size_t>(i)];
    auto visit = [&](std::int32_t j, const auto& sj, Pose pose_j) {
      pose_j.centre.x() -= L * std::nearbyint((pose_j.centre.x() - pose_i.centre.x()) / L);
      const double reach = si.bounding_radius() + sj.bounding_radius();
      if ((pose_j.centre - pose_i.centre).squaredNorm() >= reach * reach) return;
      f(i, j, contact(si, pose_i, sj, pose_j));
    };
    for (std::int32_t j = i + 1; j < N; ++j)
      visit(j, shapes[static_cast<std::size_t>(j)],
            Pose{Vec2{x[3 * j], x[3 * j + 1]}, x[3 * j + 2]});
    for (std::int32_t w = 0; w < sys.wall_count(); ++w)
      visit(N + w, sys.wall_shape(w), sys.wall_pose(x, w));
  }
}

std::set<std::pair<std::int32_t, std::int32_t>> listed_pairs(const NeighbourList& list) {
  std::set<std::pair<std::int32_t, std::int32_t>> listed;
  for (const NeighbourPair& p : list.pairs()) listed.insert({p.i, p.j});
  return listed;
}

template <class T>
class SupportFilteredList : public ::testing::Test {};
using OrientedShapes = ::testing::Types<Ellipse, Spherocylinder>;
TYPED_TEST_SUITE(SupportFilteredList, OrientedShapes);

TYPED_TEST(SupportFilteredList, HoldsEveryTouchingPairAtEveryStepOfAShearedRun) {
  auto sim = sheared_scene<TypeParam>();
  const long builds0 = sim.system().neighbours().builds();
  long touching = 0;
  for (int check = 0; check < 150; ++check) {
    sim.advance_to(sim.time() + 1e-3);
    sim.system().refresh_neighbours(sim.state());  // what the next step evaluates with
    const auto listed = listed_pairs(sim.system().neighbours());
    for_each_pair_by_brute_force(
        sim, [&](std::int32_t i, std::int32_t j, const ContactGeometry& g) {
          if (!(g.signed_distance < 0.0)) return;
          ++touching;
          EXPECT_TRUE(listed.count({i, j}))
              << "pair " << i << ", " << j << " overlaps by " << -g.signed_distance
              << " at t = " << sim.time() << " but is not listed";
        });
  }
  EXPECT_GT(touching, 150 * 300L) << "too few contacts: the check is nearly vacuous";
  EXPECT_GT(sim.system().neighbours().builds() - builds0, 3) << "too few rebuilds";
  // The filter is on: the list holds fewer pairs than the bounding circles (grown by the skin)
  // would list.
  sim.system().force_rebuild(sim.state());
  long circles = 0;
  const double skin = sim.system().parameters().skin;
  const auto& x = sim.state();
  const auto& sys = sim.system();
  const std::int32_t N = sys.particle_count();
  const double L = sys.boundary().length();
  const auto& radius = sys.contact_forces().bounding_radii();
  for (std::int32_t i = 0; i < N; ++i)
    for (std::int32_t j = i + 1; j < N + sys.wall_count(); ++j) {
      const Vec2 cj = j < N ? Vec2{x[3 * j], x[3 * j + 1]} : sys.wall_pose(x, j - N).centre;
      double dx = cj.x() - x[3 * i];
      dx -= L * std::nearbyint(dx / L);
      const double dy = cj.y() - x[3 * i + 1], reach = radius[i] + radius[j] + skin;
      circles += dx * dx + dy * dy < reach * reach;
    }
  EXPECT_LT(static_cast<double>(sys.neighbours().pairs().size()), 0.8 * circles);
}

TEST(SupportFilteredList, ListsAPairThatATurnInPlaceBringsIntoContact) {
  // Two ellipses (length 2, width 0.5) side by side, major axes along x, centres 0.9 apart in y:
  // their bounding circles (radius 1) grown by the skin 0.3 overlap, but along the line of
  // centres the gap is 0.9 - 0.25 - 0.25 = 0.4 > skin, so the filtered list drops the pair.
  // The upper one then turns by 90 degrees without moving and overlaps the lower one by 0.35.
  const std::vector<Ellipse> shapes{Ellipse(2.0, 0.5), Ellipse(2.0, 0.5)};
  ContactForceField<Ellipse, Hookean, Unbounded> forces(shapes, Unbounded{100.0}, Hookean({1.0}),
                                                        0.3);
  state_type x{50.0, 0.0, 0.0, 50.0, 0.9, 0.0};
  forces.force_rebuild(x);
  EXPECT_TRUE(forces.neighbours().pairs().empty());
  for (double turn : {0.3, 0.8, pi / 2}) {
    x[5] = turn;
    forces.refresh_neighbours(x);
    EvaluationRecord rec;
    forces.compute(shapes, x, rec);
    const Pose lower{Vec2{x[0], x[1]}, x[2]}, upper{Vec2{x[3], x[4]}, x[5]};
    const ContactGeometry g = contact(shapes[0], lower, shapes[1], upper);
    if (g.signed_distance < 0.0) {
      EXPECT_EQ(rec.contacts_flowing, 1) << "turned by " << turn;
      EXPECT_LT(forces.fy()[0], 0.0) << "turned by " << turn;
    } else {
      EXPECT_EQ(rec.contacts_flowing, 0) << "turned by " << turn;
    }
  }
  EXPECT_EQ(forces.neighbours().pairs().size(), 1u);  // listed again once it can touch
}

TEST(SupportFilteredList, KeepsThePairsWithinTheInteractionMarginAndTheWholeCircleListInAShortBox) {
  // The pair of the test above, its line-of-centres gap 0.4: dropped with skin 0.3 alone, kept
  // when an interaction margin (lubrication's reach) of 0.2 makes the threshold 0.5; and kept in
  // a box so short (L = 4 < 2 cell + 4 skin, cell = 2 + 0.3) that the image shifts are not fixed,
  // where the filter is off.
  const std::vector<Ellipse> shapes{Ellipse(2.0, 0.5), Ellipse(2.0, 0.5)};
  const state_type wide{50.0, 0.0, 0.0, 50.0, 0.9, 0.0}, short_box{1.0, 0.0, 0.0, 1.0, 0.9, 0.0};
  ContactForceField<Ellipse, Hookean, Unbounded> without_margin(shapes, Unbounded{100.0},
                                                                Hookean({1.0}), 0.3);
  without_margin.force_rebuild(wide);
  EXPECT_TRUE(without_margin.neighbours().shifts_cached());
  EXPECT_EQ(without_margin.neighbours().pairs().size(), 0u);
  ContactForceField<Ellipse, Hookean, Unbounded> with_margin(shapes, Unbounded{100.0},
                                                             Hookean({1.0}), 0.3, 0.2);
  with_margin.force_rebuild(wide);
  EXPECT_EQ(with_margin.neighbours().pairs().size(), 1u);
  ContactForceField<Ellipse, Hookean, Unbounded> short_one(shapes, Unbounded{4.0}, Hookean({1.0}),
                                                           0.3);
  short_one.force_rebuild(short_box);
  EXPECT_FALSE(short_one.neighbours().shifts_cached());
  EXPECT_EQ(short_one.neighbours().pairs().size(), 1u);
  EXPECT_FALSE(short_one.needs_rebuild(short_box)) << "the angles were not recorded";
}

template <class Sim>
state_type run_with_cache(Sim sim, bool cache, int threads, bool gather, double until) {
  sim.system().set_threads(threads, 0);
  sim.system().set_branching_pairs(gather ? 0 : std::size_t{1} << 30);
  sim.system().set_certificate_cache(cache);
  const long builds0 = sim.system().neighbours().builds();
  EXPECT_GT(sim.advance_to(until), 300);
  EXPECT_GE(sim.system().neighbours().builds() - builds0, 3) << "too few rebuilds";
  return sim.state();
}

TEST(CertificateCache, ARunWithItIsTheRunWithoutItBitForBit) {
  // Skipping a pair whose cached certificate holds skips exactly a pair the certificate would
  // have proved apart, leaving its warm start as it was: the same contacts, the same warm starts,
  // the same bits, over a run with rebuilds, in the branching and the gathered loop, with one
  // thread and with two.
  auto sim = sheared_scene<Ellipse>();
  sim.advance_to(0.02);
  for (const auto& [threads, gather] : {std::pair{1, false}, {1, true}, {2, false}, {2, true}}) {
    const state_type with = run_with_cache(sim, true, threads, gather, 0.2);
    const state_type without = run_with_cache(sim, false, threads, gather, 0.2);
    ASSERT_EQ(with.size(), without.size());
    EXPECT_EQ(std::memcmp(with.data(), without.data(), with.size() * sizeof(double)), 0)
        << threads << " threads, gather " << gather;
  }
}

TEST(CertificateCache, VouchesOnlyForPairsThatAreApart) {
  auto sim = sheared_scene<Ellipse>();
  long vouched = 0;
  for (int check = 0; check < 60; ++check) {
    sim.advance_to(sim.time() + 3e-3);
    sim.evaluate_now();  // the cache as the next evaluation at this state would use it
    const auto& forces = sim.system().contact_forces();
    const auto& pairs = forces.neighbours().pairs();
    std::set<std::pair<std::int32_t, std::int32_t>> cached;
    for (std::size_t p = 0; p < pairs.size(); ++p)
      if (forces.certificate_cached(p)) cached.insert({pairs[p].i, pairs[p].j});
    vouched += static_cast<long>(cached.size());
    for_each_pair_by_brute_force(sim, [&](std::int32_t i, std::int32_t j,
                                          const ContactGeometry& g) {
      if (cached.count({i, j})) {
        EXPECT_GT(g.signed_distance, 0.0) << "pair " << i << ", " << j << " at t = " << sim.time();
      }
    });
  }
  EXPECT_GT(vouched, 60L * 200) << "the cache vouched for too few pairs: the check is vacuous";
}

/// How many listed pairs have another nearest image of j at `now` than at `build` (box length L):
/// the pairs whose image shift a loop must take anew.
int flipped_images(const std::vector<NeighbourPair>& pairs, const state_type& build,
                   const state_type& now, double L) {
  int flipped = 0;
  for (const auto& p : pairs) {
    auto shift = [&](const state_type& y) {
      const double dx = y[3 * static_cast<std::size_t>(p.j)] - y[3 * static_cast<std::size_t>(p.i)];
      return std::nearbyint(dx / L);
    };
    flipped += shift(now) != shift(build);
  }
  return flipped;
}

/// The two boxes of the loop tests: the wide one (L > 5) caches its list's image shifts; the
/// short one cannot, and there some pairs' nearest image flips between the list's build and now
/// (else the short box would prove nothing more than the wide one).
template <class Field>
void expect_cached_shifts_or_flipping_images(const Field& field, const state_type& build,
                                             const state_type& now, double L) {
  EXPECT_EQ(field.neighbours().shifts_cached(), L > 5.0) << "box " << L;
  const int flipped = flipped_images(field.neighbours().pairs(), build, now, L);
  if (L < 5.0) {
    EXPECT_GT(flipped, 0) << "no image flips: the short box proves nothing more";
  }
}

/// The field's pair loop set up for a comparison: threads, gathered or branching, the recording
/// on or off, and its list built at x_build.
template <class Field>
void configure_loop(Field& field, int threads, bool gather, bool record,
                    const state_type& x_build) {
  field.set_threads(threads, 0);
  field.set_branching_pairs(gather ? 0 : std::size_t{1} << 30);
  field.set_contact_recording(record);
  field.force_rebuild(x_build);
}
/// A recorded contact as raw bits: its pair, b's image, normal and overlap.
void append_contact_bits(std::vector<std::uint64_t>& to, const NeighbourPair& p, const Pose& pose_b,
                         const Vec2& n, double overlap) {
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  to.insert(to.end(), {static_cast<std::uint64_t>(p.i), static_cast<std::uint64_t>(p.j),
                       bits(pose_b.centre.x()), bits(pose_b.centre.y()), bits(n.x()), bits(n.y()),
                       bits(overlap)});
}

/// What one evaluation of a disc field gives: the sums in user order, the statistics and the
/// recorded contacts (pair, image of b, normal, overlap), each as raw bits.
struct DiscEvaluation {
  std::vector<std::uint64_t> sums, contacts;
  long contacts_flowing = 0;
  int concentric = 0;  // recorded contacts of the pair (c, c + 1)
};

/// The field's list built at x_build, an evaluation there and then one at x (no rebuild in
/// between: what the first leaves in the field's buffers must not leak into the second).
/// record: with the contacts recorded (else DiscEvaluation::contacts stays empty). Discs c and
/// c + 1 are concentric at x_build.
DiscEvaluation evaluate_discs(ContactForceField<Disc, Hookean, Unbounded> field,
                              const std::vector<Disc>& shapes, std::size_t c,
                              const state_type& x_build, const state_type& x, int threads,
                              bool gather, bool record = true) {
  configure_loop(field, threads, gather, record, x_build);
  EvaluationRecord first, rec;
  field.compute(shapes, x_build, first);
  field.compute(shapes, x, rec);
  DiscEvaluation e;
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    e.sums.push_back(bits(field.fx()[i]));
    e.sums.push_back(bits(field.fy()[i]));
    e.sums.push_back(static_cast<std::uint64_t>(field.contact_counts()[i]));
  }
  e.sums.push_back(bits(rec.overlap_sum));
  e.sums.push_back(bits(rec.overlap_max));
  e.contacts_flowing = rec.contacts_flowing;
  if (!record) return e;
  const bool recorded = field.visit_recorded_contacts(
      x, [&](const NeighbourPair& p, const Pose&, const Pose& pose_b, const Vec2& n, double o) {
        append_contact_bits(e.contacts, p, pose_b, n, o);
        if (static_cast<std::size_t>(p.i) == c && static_cast<std::size_t>(p.j) == c + 1 &&
            x[3 * c + 1] == x[3 * c + 4]) {  // (at the build: disc c + 1 on disc c's image)
          ++e.concentric;
          // concentric discs: every direction is a common normal, disc_disc.hpp takes +x (no
          // warm start yet); the overlap is the sum of the radii
          EXPECT_EQ(n, Vec2(1.0, 0.0));
          EXPECT_EQ(o, 0.5 * shapes[c].diameter + 0.5 * shapes[c + 1].diameter);
        }
      });
  EXPECT_TRUE(recorded);
  return e;
}

TEST(DiscLoop, GatheringRecordsWhatBranchingRecordsAndGivesConcentricDiscsToTheGeneralPath) {
  // The gathered disc loop keeps less of each pair between its passes (DiscCandidate) and reads
  // the list index and the image shift again for the recording and for concentric discs (which
  // take the general path): the same sums, statistics and recorded contacts, bit for bit, as the
  // branching loop, with one thread and with two (deferred contributions). Two boxes: one whose
  // image shifts are cached, and one of two columns, too short for that, where the bodies then
  // move by up to 0.1 (under half the skin) and some pairs' nearest image flips. Two discs
  // start concentric across the periodic boundary (shift L).
  for (const auto& [L, columns] : {std::pair{9.0, 10}, {2.0, 2}}) {
    const int rows = 12;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> size(0.8, 1.2), jitter(-0.05, 0.05);
    std::vector<Disc> shapes;
    state_type x;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < columns; ++c) {
        shapes.emplace_back(size(rng));
        x.insert(x.end(), {(c + 0.5) * L / columns + jitter(rng), 0.9 * r + jitter(rng), 0.0});
      }
    // disc c + 1 onto the image of disc c one box to the right (exact sums), in the middle of
    // the list (the lookup of its list index must search)
    const std::size_t c = static_cast<std::size_t>(rows / 2 * columns + 1);
    x[3 * c] = 0.5;
    x[3 * c + 3] = 0.5 + L;
    x[3 * c + 4] = x[3 * c + 1];
    state_type moved = x;
    for (std::size_t k = 0; k < moved.size(); k += 3) {
      moved[k] += 2.0 * jitter(rng);
      moved[k + 1] += 2.0 * jitter(rng);
    }
    ContactForceField<Disc, Hookean, Unbounded> field(shapes, Unbounded{L}, Hookean({1.0}), 0.3);
    field.force_rebuild(x);
    expect_cached_shifts_or_flipping_images(field, x, moved, L);
    for (const bool at_build : {true, false}) {
      const state_type& at = at_build ? x : moved;
      const DiscEvaluation reference = evaluate_discs(field, shapes, c, x, at, 1, false);
      ASSERT_GT(reference.contacts_flowing, static_cast<long>(shapes.size()) / 2)
          << "too few contacts: the comparison is nearly vacuous";
      ASSERT_EQ(reference.concentric, at_build ? 1 : 0);
      for (const auto& [threads, gather] : {std::pair{1, true}, {2, false}, {2, true}}) {
        const DiscEvaluation e = evaluate_discs(field, shapes, c, x, at, threads, gather);
        EXPECT_EQ(e.sums, reference.sums) << "box " << L << ", " << threads << " threads, gather "
                                          << gather << ", at build " << at_build;
        EXPECT_EQ(e.contacts, reference.contacts)
            << "box " << L << ", " << threads << " threads, gather " << gather << ", at build "
            << at_build;
        EXPECT_EQ(e.concentric, reference.concentric);
        // and without the recording (a loop of its own, which looks the list index up for
        // the concentric pair instead of storing it)
        const DiscEvaluation plain =
            evaluate_discs(field, shapes, c, x, at, threads, gather, false);
        EXPECT_EQ(plain.sums, reference.sums)
            << "box " << L << ", " << threads << " threads, gather " << gather << ", at build "
            << at_build << ", not recording";
      }
    }
  }
}

/// What one evaluation of an ellipse field gives at x after two at x_build (the first leaves
/// warm starts, the second caches the certificates of the pairs they prove apart): the sums in user
/// order (forces, torques, counts), the statistics and, record, the recorded contacts, each as raw
/// bits; cached: how many listed pairs the cache vouched for before the second evaluation.
struct EllipseEvaluation {
  std::vector<std::uint64_t> sums, contacts;
  long contacts_flowing = 0;
  int cached = 0;
  long rebuilds = 0;  // by the evaluation at x (none: it runs on the list built at x_build)
};
EllipseEvaluation evaluate_ellipses(ContactForceField<Ellipse, Hookean, Unbounded> field,
                                    const std::vector<Ellipse>& shapes, const state_type& x_build,
                                    const state_type& x, int threads, bool gather, bool record) {
  configure_loop(field, threads, gather, record, x_build);
  EvaluationRecord first, rec;
  field.compute(shapes, x_build, first);  // the warm starts
  field.compute(shapes, x_build, first);  // the certificates they give, cached
  EllipseEvaluation e;
  for (std::size_t p = 0; p < field.neighbours().pairs().size(); ++p)
    e.cached += field.certificate_cached(p);
  const long builds = field.neighbours().builds();
  field.compute(shapes, x, rec);
  e.rebuilds = field.neighbours().builds() - builds;
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    e.sums.push_back(bits(field.fx()[i]));
    e.sums.push_back(bits(field.fy()[i]));
    e.sums.push_back(bits(field.torque()[i]));
    e.sums.push_back(static_cast<std::uint64_t>(field.contact_counts()[i]));
  }
  e.sums.push_back(bits(rec.overlap_sum));
  e.sums.push_back(bits(rec.overlap_max));
  e.contacts_flowing = rec.contacts_flowing;
  if (!record) return e;
  const bool recorded = field.visit_recorded_contacts(
      x,
      [&](const NeighbourPair& p, const Pose& pose_a, const Pose& pose_b, const Vec2& n, double o) {
        // the image of b nearest to a (an oracle of its own: the branching loop records through
        // the same final pass)
        const double L = field.boundary().length();
        EXPECT_LE(std::abs(pose_b.centre.x() - pose_a.centre.x()), 0.5 * L)
            << "pair " << p.i << ", " << p.j << ": not the nearest image";
        append_contact_bits(e.contacts, p, pose_b, n, o);
      });
  EXPECT_TRUE(recorded);
  return e;
}

TEST(EllipseLoop, GatheringRecordsWhatBranchingRecordsWithTheCacheAndWithoutCachedShifts) {
  // The gathered ellipse loop keeps a pair between its passes as an EllipseCandidate (the ranks,
  // the list index, the deferred slot and the x of b's image), tests the cached certificate in
  // the same pass as the reach, and reads the slot and the image shift again for the recording:
  // the same sums, torques, statistics and recorded contacts, bit for bit, as the branching
  // loop, with one thread and with two and four (deferred contributions), recording on and off;
  // and every recorded contact is with the image of b nearest to a. Two boxes: one whose image
  // shifts are cached (and so the certificates), and one of two columns, too short for that,
  // where some pairs' nearest image flips between the build and the evaluation compared (the
  // bodies move by up to 0.09 and turn by up to 0.03 in between, within the list's reach).
  for (const auto& [L, columns] : {std::pair{20.0, 10}, {4.0, 2}}) {
    const int rows = 24;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> size(1.6, 2.4), jitter(-0.04, 0.04), turn(-0.2, 0.2);
    std::vector<Ellipse> shapes;
    state_type x;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < columns; ++c) {
        const double a = size(rng);
        shapes.emplace_back(a, a / 3.0);
        x.insert(x.end(),
                 {(c + 0.5) * L / columns + jitter(rng), 0.6 * r + jitter(rng), turn(rng)});
      }
    // The list built (and the first two evaluations made) with the rows drawn together in
    // pairs by 0.1 (rows 2m and 2m + 1), so that the evaluation compared loses contacts, some
    // of them deferred, whose deferred slots it must clear.
    state_type squeezed = x, moved = x;
    for (std::size_t k = 0; k < x.size(); k += 3)
      squeezed[k + 1] += (k / 3 / columns) % 2 ? -0.05 : 0.05;
    for (std::size_t k = 0; k < moved.size(); k += 3) {
      moved[k] += jitter(rng);
      moved[k + 1] += jitter(rng);
      moved[k + 2] += 0.15 * turn(rng);
    }
    ContactForceField<Ellipse, Hookean, Unbounded> field(shapes, Unbounded{L}, Hookean({1.0}), 0.3);
    field.force_rebuild(squeezed);
    expect_cached_shifts_or_flipping_images(field, squeezed, moved, L);
    const EllipseEvaluation reference =
        evaluate_ellipses(field, shapes, squeezed, moved, 1, false, true);
    ASSERT_GT(reference.contacts_flowing, static_cast<long>(shapes.size()) / 2)
        << "too few contacts: the comparison is nearly vacuous";
    ASSERT_EQ(reference.rebuilds, 0) << "box " << L << ": the moves outgrew the list";
    if (L > 5.0) {
      EXPECT_GT(reference.cached, static_cast<int>(shapes.size()) / 4)
          << "the cache vouched for too few pairs: its pass is barely exercised";
    } else {
      EXPECT_EQ(reference.cached, 0) << "a certificate cached without cached shifts";
    }
    for (const auto& [threads, gather] : {std::pair{1, true}, {2, false}, {2, true}, {4, true}}) {
      for (const bool record : {true, false}) {
        const EllipseEvaluation e =
            evaluate_ellipses(field, shapes, squeezed, moved, threads, gather, record);
        EXPECT_EQ(e.sums, reference.sums) << "box " << L << ", " << threads << " threads, gather "
                                          << gather << ", record " << record;
        if (record) {
          EXPECT_EQ(e.contacts, reference.contacts)
              << "box " << L << ", " << threads << " threads, gather " << gather;
        }
      }
    }
  }
}

}  // namespace
}  // namespace shearjam
