// The batched ellipse-ellipse contacts (geometry/ellipse_pair_batch.hpp) against the scalar
// calls, pair by pair and bit for bit, on every instruction set the machine runs: the lanes must
// give contact()'s and contact_if_overlapping()'s results and warm starts exactly, for any batch
// length, with the pairs the lanes cannot settle left to the scalar call; and the certified batch
// gives the separation certificate's verdict (separation_certificate.hpp) exactly before it.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/geometry/ellipse_pair_batch.hpp>
#include <shearjam/geometry/separation_certificate.hpp>
#include <type_traits>
#include <vector>

namespace {

using namespace shearjam;
using detail::LaneIsa;

/// Random ellipse pairs near contact (signed distance in [-0.1, 0.1] of the smaller width, any
/// orientation, a in [0.5, 1.5], alpha in [1, 5]), the signed distance bisected along a ray;
/// SJ = Disc: body j a disc of diameter in [0.5, 1.5] (a host's disc wall). A share `deep` of
/// the pairs overlap by 0.3 to 0.7 of body j's size instead, where the certificate of the local
/// optimum fails and the global search decides.
template <class SJ = Ellipse>
struct PairSetOf {
  std::vector<Ellipse> si;
  std::vector<SJ> sj;
  std::vector<Pose> pi, pj;
};
using PairSet = PairSetOf<Ellipse>;

template <class SJ = Ellipse>
PairSetOf<SJ> near_contact_pairs(std::size_t count, std::uint64_t seed, double deep = 0.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  PairSetOf<SJ> set;
  for (std::size_t p = 0; p < count; ++p) {
    const double ai = 0.5 + U(rng), aj = 0.5 + U(rng);
    const Ellipse si(ai, ai / (1.0 + 4.0 * U(rng)));
    const double alpha_j = 1.0 + 4.0 * U(rng);
    SJ sj = [&] {
      if constexpr (std::is_same_v<SJ, Disc>) {
        return Disc(aj);
      } else {
        return Ellipse(aj, aj / alpha_j);
      }
    }();
    const double width_j = [&] {
      if constexpr (std::is_same_v<SJ, Disc>) {
        return sj.diameter;
      } else {
        return sj.b;
      }
    }();
    const Pose pi_{Vec2{20.0 * U(rng) - 10.0, 20.0 * U(rng) - 10.0}, 2.0 * pi * U(rng)};
    const double theta_j = 2.0 * pi * U(rng);
    const Vec2 dir = unit(2.0 * pi * U(rng));
    const double target = deep > 0.0 && U(rng) < deep
                              ? -(0.3 + 0.4 * U(rng)) * aj
                              : (0.2 * U(rng) - 0.1) * std::min(si.b, width_j);
    double lo = 0.0, hi = si.a + aj;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (contact(si, pi_, sj, Pose{pi_.centre + mid * dir, theta_j}).signed_distance < target ? lo
                                                                                            : hi) =
          mid;
    }
    set.si.push_back(si);
    set.sj.push_back(sj);
    set.pi.push_back(pi_);
    set.pj.push_back(Pose{pi_.centre + 0.5 * (lo + hi) * dir, theta_j});
  }
  return set;
}

/// Warm starts as a host has them: most from the previous step of a slowly moving pair, a share
/// unnormalised by round-off (renormalised on the fast path), and a share of the cases the fast
/// path must refuse (none, too far from unit, far off).
template <class SJ>
std::vector<WarmStart> host_like_warm_starts(const PairSetOf<SJ>& set, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<WarmStart> warm(set.si.size());
  for (std::size_t p = 0; p < warm.size(); ++p) {
    const double kind = U(rng);
    if (kind < 0.05) continue;  // no warm start
    Pose moved = set.pj[p];
    moved.centre += 1e-4 * Vec2{U(rng) - 0.5, U(rng) - 0.5};
    moved.set_theta(moved.theta + 1e-4 * (U(rng) - 0.5));
    contact(set.si[p], set.pi[p], set.sj[p], moved, &warm[p]);
    if (kind < 0.10) {
      warm[p].nx *= 1.0 + 1e-12;  // |n|^2 - 1 up to 2e-12: renormalised on the fast path
    } else if (kind < 0.12) {
      warm[p].nx *= 1.0 + 1e-6;  // |n|^2 - 1 up to 2e-6, beyond 1e-8: the general path
    } else if (kind < 0.17) {
      const Vec2 n = Vec2{-warm[p].ny, warm[p].nx};  // 90 degrees off: the general path
      warm[p].store(n);
    }
  }
  return warm;
}

template <class SJ>
std::vector<ContactJob<Ellipse, SJ>> jobs_of(const PairSetOf<SJ>& set, std::vector<WarmStart>& w,
                                             std::size_t begin, std::size_t end) {
  std::vector<ContactJob<Ellipse, SJ>> jobs;
  for (std::size_t p = begin; p < end; ++p)
    jobs.push_back({&set.si[p], &set.pi[p], &set.sj[p], set.pj[p], &w[p]});
  return jobs;
}

/// f(begin, end) over [0, n) in consecutive batches of lengths 0, step, 2 step, ... modulo cycle
/// (the empty ones included), so that the batch meets every length below cycle at many offsets.
template <class F>
void in_chunks(std::size_t n, std::size_t step, std::size_t cycle, F&& f) {
  std::size_t p = 0;
  for (std::size_t len = 0; p < n; len = (len + step) % cycle) {
    const std::size_t end = std::min(n, p + len);
    f(p, end);
    p = end;
  }
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Vec2& a, const Vec2& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y());
}
bool same_bits(const WarmStart& a, const WarmStart& b) {
  return same_bits(a.nx, b.nx) && same_bits(a.ny, b.ny) && a.valid == b.valid;
}
bool same_bits(const ContactGeometry& a, const ContactGeometry& b) {
  return same_bits(a.signed_distance, b.signed_distance) && same_bits(a.normal, b.normal) &&
         same_bits(a.contact_point, b.contact_point) && same_bits(a.point_i, b.point_i) &&
         same_bits(a.point_j, b.point_j) && same_bits(a.radius_i, b.radius_i) &&
         same_bits(a.radius_j, b.radius_j);
}

/// The fields contact_if_overlapping() fills for an overlapping pair, bit for bit.
bool same_overlap_bits(const ContactGeometry& a, const ContactGeometry& b) {
  return same_bits(a.signed_distance, b.signed_distance) && same_bits(a.normal, b.normal) &&
         same_bits(a.contact_point, b.contact_point);
}

/// Every instruction set this machine runs, restoring the best one afterwards.
std::vector<LaneIsa> runnable_isas() {
  std::vector<LaneIsa> isas;
  const LaneIsa best = detail::lane_isa();
  for (LaneIsa isa : {LaneIsa::scalar, LaneIsa::sse2, LaneIsa::avx2, LaneIsa::avx512})
    if (static_cast<int>(isa) <= static_cast<int>(best)) isas.push_back(isa);
  return isas;
}
struct IsaGuard {
  LaneIsa saved = detail::lane_isa();
  ~IsaGuard() { detail::lane_isa(saved); }
};

constexpr std::size_t kPairs = 3000;

TEST(EllipsePairBatch, ContactBatchEqualsContactPairByPairBitForBitOnEveryInstructionSet) {
  const PairSet set = near_contact_pairs(kPairs, 11);
  const std::vector<WarmStart> warm0 = host_like_warm_starts(set, 12);
  std::vector<WarmStart> warm_scalar = warm0;
  std::vector<ContactGeometry> expected(kPairs);
  for (std::size_t p = 0; p < kPairs; ++p)
    expected[p] = contact(set.si[p], set.pi[p], set.sj[p], set.pj[p], &warm_scalar[p]);
  IsaGuard guard;
  for (LaneIsa isa : runnable_isas()) {
    ASSERT_EQ(detail::lane_isa(isa), isa);
    std::vector<WarmStart> warm = warm0;
    std::vector<ContactGeometry> got(kPairs);
    // uneven batch lengths, so that every remainder of a group of four occurs
    in_chunks(kPairs, 1, 11, [&](std::size_t p, std::size_t end) {
      contact_batch(jobs_of(set, warm, p, end), got.data() + p);
    });
    for (std::size_t q = 0; q < kPairs; ++q) {
      ASSERT_TRUE(same_bits(got[q], expected[q]))
          << "pair " << q << " isa " << int(isa) << ": s " << got[q].signed_distance << " vs "
          << expected[q].signed_distance;
      ASSERT_TRUE(same_bits(warm[q], warm_scalar[q])) << "pair " << q << " isa " << int(isa);
    }
  }
}

TEST(EllipsePairBatch, OverlapOnlyBatchEqualsContactIfOverlappingBitForBitOnEveryInstructionSet) {
  const PairSet set = near_contact_pairs(kPairs, 21);
  const std::vector<WarmStart> warm0 = host_like_warm_starts(set, 22);
  std::vector<WarmStart> warm_scalar = warm0;
  std::vector<ContactGeometry> expected(kPairs);
  std::vector<char> expected_flag(kPairs);
  for (std::size_t p = 0; p < kPairs; ++p)
    expected_flag[p] = contact_if_overlapping(set.si[p], set.pi[p], set.sj[p], set.pj[p],
                                              &warm_scalar[p], expected[p]);
  IsaGuard guard;
  for (LaneIsa isa : runnable_isas()) {
    ASSERT_EQ(detail::lane_isa(isa), isa);
    std::vector<WarmStart> warm = warm0;
    std::vector<ContactGeometry> got(kPairs);
    std::unique_ptr<bool[]> flag(new bool[kPairs]);
    in_chunks(kPairs, 3, 13, [&](std::size_t p, std::size_t end) {
      contact_if_overlapping_batch(jobs_of(set, warm, p, end), got.data() + p, flag.get() + p);
    });
    long overlapping = 0;
    for (std::size_t q = 0; q < kPairs; ++q) {
      ASSERT_EQ(flag[q], bool(expected_flag[q])) << "pair " << q << " isa " << int(isa);
      ASSERT_TRUE(same_bits(warm[q], warm_scalar[q])) << "pair " << q << " isa " << int(isa);
      if (!flag[q]) continue;
      ++overlapping;
      ASSERT_TRUE(same_overlap_bits(got[q], expected[q])) << "pair " << q << " isa " << int(isa);
    }
    EXPECT_GT(overlapping, long(kPairs) / 4);  // both outcomes occur
    EXPECT_LT(overlapping, 3 * long(kPairs) / 4);
  }
}

/// The certified batch of pairs (ellipse, SJ) against the scalar calls, on every instruction set.
template <class SJ>
void expect_certified_batch_is_the_scalar_calls(std::uint64_t seed, double deep = 0.0) {
  // On every instruction set: excess and the verdict of the separation certificate along the warm
  // start (separation::excess, certified_apart_unbranched) to the bit, no solve and the warm start
  // untouched where it proves the pair apart, contact_if_overlapping() where it does not.
  const PairSetOf<SJ> set = near_contact_pairs<SJ>(kPairs, seed, deep);
  const std::vector<WarmStart> warm0 = host_like_warm_starts(set, seed + 1);
  std::vector<WarmStart> warm_scalar = warm0;
  std::vector<ContactGeometry> expected(kPairs);
  std::vector<char> expected_flag(kPairs), expected_apart(kPairs);
  std::vector<double> expected_excess(kPairs);
  for (std::size_t p = 0; p < kPairs; ++p) {
    expected_excess[p] =
        separation::excess(set.si[p], set.pi[p], set.sj[p], set.pj[p], warm_scalar[p]);
    expected_apart[p] = separation::certified_apart_unbranched(set.si[p], set.pi[p], set.sj[p],
                                                               set.pj[p], warm_scalar[p]);
    if (!expected_apart[p])
      expected_flag[p] = contact_if_overlapping(set.si[p], set.pi[p], set.sj[p], set.pj[p],
                                                &warm_scalar[p], expected[p]);
  }
  IsaGuard guard;
  for (LaneIsa isa : runnable_isas()) {
    ASSERT_EQ(detail::lane_isa(isa), isa);
    std::vector<WarmStart> warm = warm0;
    std::vector<ContactGeometry> got(kPairs);
    std::unique_ptr<bool[]> flag(new bool[kPairs]), apart(new bool[kPairs]);
    std::vector<double> excess(kPairs);
    in_chunks(kPairs, 5, 17, [&](std::size_t p, std::size_t end) {
      certified_contact_if_overlapping_batch(jobs_of(set, warm, p, end), got.data() + p,
                                             flag.get() + p, excess.data() + p, apart.get() + p);
    });
    long overlapping = 0, proved = 0;
    for (std::size_t q = 0; q < kPairs; ++q) {
      ASSERT_TRUE(same_bits(excess[q], expected_excess[q])) << "pair " << q << " isa " << int(isa);
      ASSERT_EQ(apart[q], bool(expected_apart[q])) << "pair " << q << " isa " << int(isa);
      ASSERT_TRUE(same_bits(warm[q], warm_scalar[q])) << "pair " << q << " isa " << int(isa);
      ASSERT_EQ(warm[q].apart_until, warm_scalar[q].apart_until) << "pair " << q;
      if (apart[q]) {
        ++proved;
        ASSERT_FALSE(flag[q]) << "pair " << q << " isa " << int(isa);
        continue;
      }
      ASSERT_EQ(flag[q], bool(expected_flag[q])) << "pair " << q << " isa " << int(isa);
      if (!flag[q]) continue;
      ++overlapping;
      ASSERT_TRUE(same_overlap_bits(got[q], expected[q])) << "pair " << q << " isa " << int(isa);
    }
    EXPECT_GT(proved, long(kPairs) / 4) << "isa " << int(isa);  // every outcome occurs
    EXPECT_GT(overlapping, long(kPairs) / 4) << "isa " << int(isa);
    EXPECT_LT(proved + overlapping, long(kPairs)) << "isa " << int(isa);
  }
}

TEST(EllipsePairBatch, CertifiedBatchIsTheCertificateThenContactIfOverlappingBitForBit) {
  expect_certified_batch_is_the_scalar_calls<Ellipse>(41);
}

TEST(EllipsePairBatch, CertifiedDiscBatchIsTheReversedScalarCallBitForBit) {
  // Ellipses against discs (a host's disc walls): the lanes solve the pair reversed, as
  // contact_if_overlapping(ellipse, disc) does, and the certificate in the pair's own order; a
  // fifth of the pairs overlap deeply (the optimum's own certificate then decides).
  expect_certified_batch_is_the_scalar_calls<Disc>(43, 0.2);
}

TEST(EllipsePairBatch, TheLanesSettleTheHostLikePairsAndLeaveTheRefusedOnesToTheScalarCall) {
  // White box: the groups themselves. Pairs with a warm start from the previous step must be
  // settled in the lanes (else the batch would be the scalar loop, and the two tests above
  // would not test the lanes), those renormalised on the fast path included; pairs without a
  // warm start, or with one too far from unit or 90 degrees off, must not be.
  const PairSet set = near_contact_pairs(1024, 31);
  std::vector<WarmStart> warm = host_like_warm_starts(set, 32);
  const std::vector<WarmStart> warm0 = warm;
  const auto jobs = jobs_of(set, warm, 0, 1024);
  std::vector<ContactGeometry> out(1024);
  std::unique_ptr<bool[]> flag(new bool[1024]);
  std::vector<unsigned char> left(1024);
  IsaGuard guard;
  for (LaneIsa isa : runnable_isas()) {
    if (isa == LaneIsa::scalar) continue;
    detail::lane_isa(isa);
    warm = warm0;
    ASSERT_EQ(
        detail::ellipse_pair_groups<true>(jobs.data(), 1024, out.data(), flag.get(), left.data()),
        1024u);
    long settled = 0, eligible = 0, renormalised = 0, renormalised_settled = 0;
    for (std::size_t p = 0; p < 1024; ++p) {
      const bool to_scalar = left[p];
      const double off_unit = std::abs(warm0[p].nx * warm0[p].nx + warm0[p].ny * warm0[p].ny - 1.0);
      const bool refused = !warm0[p].valid || off_unit > 1e-8;
      if (refused) {
        EXPECT_TRUE(to_scalar) << "pair " << p;
        EXPECT_TRUE(same_bits(warm[p], warm0[p])) << "a lane left to the scalar call is untouched";
        continue;
      }
      const Vec2 n0 = warm0[p].normal();
      WarmStart w = warm0[p];
      const ContactGeometry g = contact(set.si[p], set.pi[p], set.sj[p], set.pj[p], &w);
      if (g.normal.dot(n0) < 0.999) {  // the far-off starts
        EXPECT_TRUE(to_scalar) << "pair " << p;
        continue;
      }
      ++eligible;
      renormalised += off_unit > 1e-15;
      if (to_scalar) continue;
      ++settled;
      renormalised_settled += off_unit > 1e-15;
      EXPECT_TRUE(same_bits(out[p], g)) << "pair " << p;
      EXPECT_TRUE(same_bits(warm[p], w)) << "pair " << p;
    }
    EXPECT_GT(settled, 9 * eligible / 10) << "isa " << int(isa);
    EXPECT_GT(renormalised, 20) << "isa " << int(isa);
    EXPECT_GT(renormalised_settled, 9 * renormalised / 10) << "isa " << int(isa);
  }
}

TEST(EllipsePairBatch, TheLanesSettleTheHostLikeDiscPairs) {
  // White box, as above, for ellipses against discs: the certified groups must settle most
  // pairs with a warm start from the previous step (else the disc test above would compare the
  // scalar call with itself), with the scalar call's overlap and warm start.
  const PairSetOf<Disc> set = near_contact_pairs<Disc>(1024, 33);
  std::vector<WarmStart> warm = host_like_warm_starts(set, 34);
  const std::vector<WarmStart> warm0 = warm;
  const auto jobs = jobs_of(set, warm, 0, 1024);
  std::vector<ContactGeometry> out(1024);
  std::unique_ptr<bool[]> flag(new bool[1024]), apart(new bool[1024]);
  std::vector<double> excess(1024);
  std::vector<unsigned char> left(1024);
  IsaGuard guard;
  for (LaneIsa isa : runnable_isas()) {
    if (isa == LaneIsa::scalar) continue;
    detail::lane_isa(isa);
    warm = warm0;
    const std::size_t covered = detail::ellipse_pair_groups<false, true>(
        jobs.data(), 1024, out.data(), flag.get(), left.data(), excess.data(), apart.get());
    ASSERT_EQ(covered, 1024u);
    long settled = 0, proved = 0, warm_started = 0;
    for (std::size_t p = 0; p < 1024; ++p) {
      if (!warm0[p].valid) {
        EXPECT_TRUE(left[p]) << "pair " << p;
        continue;
      }
      ++warm_started;
      if (apart[p]) {
        ++proved;
        continue;
      }
      if (left[p]) continue;
      ++settled;
      WarmStart w = warm0[p];
      ContactGeometry g;
      const bool overlapping =
          contact_if_overlapping(set.si[p], set.pi[p], set.sj[p], set.pj[p], &w, g);
      ASSERT_EQ(flag[p], overlapping) << "pair " << p;
      EXPECT_TRUE(same_bits(warm[p], w)) << "pair " << p;
      if (overlapping) {
        EXPECT_TRUE(same_overlap_bits(out[p], g)) << "pair " << p;
      }
    }
    // 7 % of the warm starts are refused on purpose (too far from unit, or 90 degrees off)
    EXPECT_GT(settled + proved, 8 * warm_started / 10) << "isa " << int(isa);
    EXPECT_GT(settled, warm_started / 3) << "isa " << int(isa);
  }
}

}  // namespace
