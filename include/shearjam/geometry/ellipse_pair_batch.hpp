// Ellipse-ellipse contacts of many pairs at once (and ellipse-disc ones, for a host's disc walls:
// certified_contact_if_overlapping_batch of ContactJob<Ellipse, Disc>): the warm-started
// one-evaluation path (common_normal.hpp, CommonNormal::try_warm) of several pairs in SIMD lanes,
// the scalar call for every pair the lanes do not settle. The results are those of contact()
// (contact_batch) or contact_if_overlapping() (contact_if_overlapping_batch) for each pair, to the
// last bit, on every instruction set: the lanes repeat the scalar operations in the scalar order
// (detail/ellipse_pair_lanes.ipp), and a lane that would leave the fast path (no warm start, a
// step the a-posteriori bound does not prove, an uncertified optimum, ...) is given to the scalar
// call untouched. The instruction set is core/lane_isa.hpp's choice: AVX-512F (8 pairs per
// group), AVX2 (4 pairs), the x86-64 baseline SSE2 (4 pairs, each operation in two halves), else
// the scalar loop. The lanes are compiled once per instruction set from one source (the .ipp
// included under `#pragma GCC target`).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <policies/shape/disc.hpp>
#include <policies/shape/ellipse.hpp>
#include <shearjam/core/lane_isa.hpp>
#include <shearjam/geometry/common_normal.hpp>
#include <shearjam/geometry/contact.hpp>
#include <shearjam/geometry/contact_geometry.hpp>
#include <shearjam/geometry/ellipse_pairs.hpp>
#include <shearjam/geometry/separation_certificate.hpp>
#include <span>
#include <type_traits>

namespace shearjam {

/// One pair of a batch: body i (its pose by reference, as a host keeps one per body) and the
/// image of body j (by value: a host shifts it across the periodic boundary), with the pair's
/// warm start, read and written as by contact().
template <class SI, class SJ>
struct ContactJob {
  const SI* si;
  const Pose* pose_i;
  const SJ* sj;
  Pose pose_j;
  WarmStart* warm;
};

namespace detail {

// The lanes, once per instruction set (the namespaces lanes_* of core/lane_isa.hpp).
#define SHEARJAM_LANES_KERNEL <shearjam/geometry/detail/ellipse_pair_lanes.ipp>
#include <shearjam/core/detail/each_lane_isa.ipp>

/// Pairs per group of the selected instruction set's lanes (1: no lanes).
inline std::size_t lane_width() {
  switch (lane_isa()) {
#if defined(SHEARJAM_LANES_TARGETS)
    case LaneIsa::avx2:
      return lanes_avx2::lanes::W;
    case LaneIsa::avx512:
      return lanes_avx512::lanes::W;
#endif
#if defined(SHEARJAM_LANES)
    case LaneIsa::sse2:
      return lanes_sse2::lanes::W;
#endif
    default:
      return 1;
  }
}

/// The whole groups of the selected instruction set's lanes among jobs[0, count): returns how many
/// jobs it covered (count rounded down to its width), left[p] = 1 for those left to the scalar
/// call. Certified: the certificate first, into excess[p] and apart[p] (ellipse_pair_group).
template <bool Full, bool Certified = false, class Job>
std::size_t ellipse_pair_groups(const Job* jobs, std::size_t count, ContactGeometry* out,
                                bool* overlapping, unsigned char* left, double* excess = nullptr,
                                bool* apart = nullptr) {
  switch (lane_isa()) {
#if defined(SHEARJAM_LANES_TARGETS)
    case LaneIsa::avx2: {
      constexpr std::size_t W = lanes_avx2::lanes::W;
      lanes_avx2::ellipse_pair_groups<Full, Certified>(jobs, count, out, overlapping, left, excess,
                                                       apart);
      return count - count % W;
    }
    case LaneIsa::avx512: {
      constexpr std::size_t W = lanes_avx512::lanes::W;
      lanes_avx512::ellipse_pair_groups<Full, Certified>(jobs, count, out, overlapping, left,
                                                         excess, apart);
      return count - count % W;
    }
#endif
#if defined(SHEARJAM_LANES)
    case LaneIsa::sse2: {
      constexpr std::size_t W = lanes_sse2::lanes::W;
      lanes_sse2::ellipse_pair_groups<Full, Certified>(jobs, count, out, overlapping, left, excess,
                                                       apart);
      return count - count % W;
    }
#endif
    default:
      return 0;
  }
}

/// The batch: whole groups through the lanes, the last (partial) group padded with copies of its
/// last pair that write to scratch, then the scalar call for every pair left over. Certified
/// (not Full): each pair's separation certificate first (into excess and apart), and only the
/// pairs it does not prove apart solved.
template <bool Full, bool Certified = false, class Job>
void ellipse_pair_batch(std::span<const Job> jobs, ContactGeometry* out, bool* overlapping,
                        double* excess = nullptr, bool* apart = nullptr) {
  constexpr std::size_t chunk = 256, max_width = 16;
  unsigned char left[chunk];
  const std::size_t n = jobs.size();
  // the scalar call of a pair whose certificate, if any, is known not to prove it apart
  auto scalar = [&](std::size_t p) {
    const Job& q = jobs[p];
    if constexpr (Full) {
      out[p] = contact(*q.si, *q.pose_i, *q.sj, q.pose_j, q.warm);
    } else {
      overlapping[p] = contact_if_overlapping(*q.si, *q.pose_i, *q.sj, q.pose_j, q.warm, out[p]);
    }
  };
  // the scalar call of a pair the lanes did not see: its certificate first where Certified
  auto scalar_alone = [&](std::size_t p) {
    if constexpr (Certified) {
      const Job& q = jobs[p];
      excess[p] = separation::excess(*q.si, *q.pose_i, *q.sj, q.pose_j, *q.warm);
      apart[p] = q.warm->valid & (excess[p] > 0.0);  // certified_apart_unbranched
      if (apart[p]) {
        overlapping[p] = false;
        return;
      }
    }
    scalar(p);
  };
  std::size_t p0 = 0;
  while (p0 < n) {
    const std::size_t m = std::min(chunk, n - p0);
    const std::size_t done = ellipse_pair_groups<Full, Certified>(
        jobs.data() + p0, m, out + p0, overlapping ? overlapping + p0 : nullptr, left,
        Certified ? excess + p0 : nullptr, Certified ? apart + p0 : nullptr);
    // the lanes leave few pairs: eight flags at a time, a pair at a time only where one is set
    std::size_t at = 0;
    for (; at + 8 <= done; at += 8) {
      std::uint64_t any;
      std::memcpy(&any, left + at, sizeof any);
      if (any == 0) continue;
      for (std::size_t l = at; l < at + 8; ++l)
        if (left[l]) scalar(p0 + l);
    }
    for (; at < done; ++at)
      if (left[at]) scalar(p0 + at);
    if (done == m) {  // always for a whole chunk (a multiple of every width)
      p0 += m;
      continue;
    }
    // the tail: pad to a whole group with copies of the last pair writing to scratch
    const std::size_t tail = m - done, width = lane_width();
    const std::size_t lanes = std::min(max_width, (tail + width - 1) / width * width);
    Job pad[max_width];
    WarmStart warm[max_width];
    ContactGeometry g[max_width];
    bool flag[max_width] = {}, pad_apart[max_width] = {};
    double pad_excess[max_width] = {};
    for (std::size_t k = 0; k < lanes; ++k) {
      pad[k] = jobs[p0 + done + std::min(k, tail - 1)];
      warm[k] = *pad[k].warm;
      pad[k].warm = &warm[k];
    }
    const std::size_t padded =
        ellipse_pair_groups<Full, Certified>(pad, lanes, g, flag, left, pad_excess, pad_apart);
    for (std::size_t k = 0; k < tail; ++k) {
      const std::size_t p = p0 + done + k;
      if (k >= padded) {
        scalar_alone(p);
        continue;
      }
      if constexpr (Certified) {
        excess[p] = pad_excess[k];
        apart[p] = pad_apart[k];
      }
      if (left[k]) {
        scalar(p);
        continue;
      }
      *jobs[p].warm = warm[k];
      if constexpr (Full) {
        out[p] = g[k];
      } else {
        overlapping[p] = flag[k];
        if (flag[k]) out[p] = g[k];
      }
    }
    p0 += m;
  }
}

}  // namespace detail

/// contact() of every job, out[k] for jobs[k]; the warm starts are read and written as by
/// contact(). Throws ContactGeometryError as contact() does.
inline void contact_batch(std::span<const ContactJob<Ellipse, Ellipse>> jobs,
                          ContactGeometry* out) {
  detail::ellipse_pair_batch<true>(jobs, out, nullptr);
}

/// contact_if_overlapping() of every job: overlapping[k] its result; where it is true, out[k]
/// holds signed_distance, normal and contact_point as contact_if_overlapping gives them (what a
/// force host reads; the surface points and radii are filled only by the scalar call, for the
/// pairs the lanes leave to it). The warm starts as by contact_if_overlapping().
inline void contact_if_overlapping_batch(std::span<const ContactJob<Ellipse, Ellipse>> jobs,
                                         ContactGeometry* out, bool* overlapping) {
  detail::ellipse_pair_batch<false>(jobs, out, overlapping);
}

/// contact_if_overlapping_batch() behind the separation certificate along each pair's warm-start
/// normal (separation_certificate.hpp), as a host that only needs overlaps tests it first:
/// excess[k] = separation::excess() and apart[k] = warm valid and excess[k] > 0, to the bit; a
/// pair proved apart is not solved (overlapping[k] = false, its warm start untouched), the others
/// as by contact_if_overlapping_batch(). The certificate runs in the lanes with the solve, whose
/// gathered data it shares.
inline void certified_contact_if_overlapping_batch(
    std::span<const ContactJob<Ellipse, Ellipse>> jobs, ContactGeometry* out, bool* overlapping,
    double* excess, bool* apart) {
  detail::ellipse_pair_batch<false, true>(jobs, out, overlapping, excess, apart);
}
/// The same for ellipses against discs (a host's disc walls), to the bit of the scalar
/// separation::excess(ellipse, disc) and contact_if_overlapping(ellipse, disc), which solves the
/// pair reversed (contact.hpp): the lanes solve it reversed too (ellipse_pair_lanes.ipp).
inline void certified_contact_if_overlapping_batch(std::span<const ContactJob<Ellipse, Disc>> jobs,
                                                   ContactGeometry* out, bool* overlapping,
                                                   double* excess, bool* apart) {
  detail::ellipse_pair_batch<false, true>(jobs, out, overlapping, excess, apart);
}

}  // namespace shearjam
