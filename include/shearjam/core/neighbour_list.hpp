// Cell list + Verlet list for bodies in a strip periodic in x (length L), open in y.
//
// Bodies 0..n_flowing-1 are flowing particles; bodies n_flowing.. are wall particles. A pair (i, j)
// is listed when the minimum-image distance of the centres is below R_i + R_j + margin + skin,
// R the bounding radii and margin an extra interaction range (lubrication). Wall-wall pairs are
// never listed. The list stays valid while no body has moved more than skin / 2 since the build
// (the distance of a pair then changes by less than the skin), and under shear while the
// displacements relative to the affine field of the strain since the build stay within the
// bound of outgrown(); the host rebuilds it between steps when needs_rebuild() says so and never
// inside a stepper stage.
//
// Locality: the flowing particles are ranked in cell order (rows of cells along x, bottom to top;
// order() maps rank -> particle, rank() particle -> rank) and the pairs are listed in that order,
// each pair once, in the user's numbering (i < j, or j a wall body), with its slot: the ranks of
// its two bodies (walls keep their index n_flowing + w) and the periodic shift of j's image. The
// host keeps its per-body arrays in rank order, so the pair loop walks memory almost linearly
// whatever order the user numbered the particles in; the user's numbering is never changed.
//
// The warm starts of pairs present in the previous list are carried over, so a rebuild does not
// throw away the common-normal angles of persisting contacts. A rebuild allocates nothing once
// the vectors have grown to their working size.
//
// Pairs use the nearest periodic image only: build() throws std::invalid_argument when a particle
// reaches its own image (L < 2 R + margin).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <shearjam/geometry/contact_geometry.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace shearjam {

struct NeighbourPair {
  std::int32_t i = 0;  // flowing particle
  std::int32_t j = 0;  // flowing particle (j > i) or wall body index (j >= n_flowing)
  WarmStart warm;
};

/// Where the host finds the two bodies of a pair in its rank-ordered arrays.
struct PairSlot {
  std::int32_t a = 0;  // rank of pair.i
  std::int32_t b = 0;  // rank of pair.j, or pair.j itself for a wall body
  double shift = 0.0;  // x of j's image nearest to i is x_j - shift (valid when shifts_cached())
};

class NeighbourList {
 public:
  /// Runs job(c) for every chunk c in [0, chunks) serially (the default of build()).
  struct SerialChunks {
    template <class Job>
    void operator()(int chunks, Job&& job) const {
      for (int c = 0; c < chunks; ++c) job(c);
    }
  };

  /// x, y: centres of all bodies (flowing first, then walls); radius: bounding radii.
  /// The partner search runs in `chunks` contiguous ranges of ranks, run_chunks(chunks, job)
  /// calling job(c) for each c (in parallel or not); the chunks' pairs are joined in rank order,
  /// so the list is the same, bit for bit, for any number of chunks and any runner.
  template <class RunChunks = SerialChunks>
  void build(const std::vector<double>& x, const std::vector<double>& y,
             const std::vector<double>& radius, std::int32_t n_flowing, double box_length,
             double skin, double margin, int chunks = 1, RunChunks&& run_chunks = {}) {
    const auto n = static_cast<std::int32_t>(x.size());
    skin_ = skin;
    double r_max = 0.0, y_min = infinity, y_max = -infinity;
    for (std::int32_t k = 0; k < n; ++k) {
      r_max = std::max(r_max, radius[k]);
      y_min = std::min(y_min, y[k]);
      y_max = std::max(y_max, y[k]);
    }
    if (n == 0) y_min = y_max = 0.0;
    check_self_images(radius, n_flowing, box_length, margin);
    const double cell = 2.0 * r_max + margin + skin;
    const int nx = std::max(1, static_cast<int>(std::floor(box_length / cell)));
    const int ny = std::max(1, static_cast<int>(std::floor((y_max - y_min) / cell)) + 1);
    const double cx = box_length / nx;
    // The cached image shift stays the nearest image while the bodies move less than the skin.
    shifts_cached_ = box_length >= 2.0 * cell + 4.0 * skin;
    // Counting sort of bodies into cells.
    cell_start_.assign(static_cast<std::size_t>(nx) * ny + 1, 0);
    cell_of_.resize(n);
    for (std::int32_t k = 0; k < n; ++k) {
      double xw = x[k] - box_length * std::floor(x[k] / box_length);
      int ix = std::min(nx - 1, std::max(0, static_cast<int>(xw / cx)));
      int iy = std::min(ny - 1, std::max(0, static_cast<int>((y[k] - y_min) / cell)));
      cell_of_[k] = iy * nx + ix;
      ++cell_start_[cell_of_[k] + 1];
    }
    for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
    members_.resize(n);
    fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::int32_t k = 0; k < n; ++k) members_[fill_[cell_of_[k]]++] = k;
    // Members of a cell are in body order, so its wall bodies (k >= n_flowing) come last.
    wall_start_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::int32_t k = 0; k < n_flowing; ++k) ++wall_start_[cell_of_[k]];
    // Ranks: flowing particles in cell order.
    order_.resize(n_flowing);
    rank_.resize(n_flowing);
    body_rank_.resize(n);
    std::int32_t r = 0;
    for (std::int32_t m = 0; m < n; ++m)
      if (members_[m] < n_flowing) {
        order_[r] = members_[m];
        rank_[members_[m]] = r++;
      }
    std::copy(rank_.begin(), rank_.end(), body_rank_.begin());
    for (std::int32_t k = n_flowing; k < n; ++k) body_rank_[k] = k;  // walls keep their index

    // Index of the previous list by particle, for the warm-start carry-over.
    old_.swap(pairs_);
    old_start_.assign(static_cast<std::size_t>(n_flowing) + 1, 0);
    for (const auto& p : old_)
      if (p.i < n_flowing) ++old_start_[p.i + 1];
    for (std::size_t k = 1; k < old_start_.size(); ++k) old_start_[k] += old_start_[k - 1];
    old_index_.resize(old_.size());
    fill_.assign(old_start_.begin(), old_start_.end() - 1);
    for (std::int32_t k = 0; k < static_cast<std::int32_t>(old_.size()); ++k)
      if (old_[k].i < n_flowing) old_index_[fill_[old_[k].i]++] = k;

    // Partner search, chunk by chunk over ranges of ranks (read-only on everything shared).
    chunks = std::clamp(chunks, 1, std::max<std::int32_t>(1, n_flowing));
    if (static_cast<int>(chunks_.size()) < chunks) chunks_.resize(static_cast<std::size_t>(chunks));
    std::int32_t most = 0;
    for (std::size_t c = 0; c + 1 < cell_start_.size(); ++c)
      most = std::max(most, cell_start_[c + 1] - cell_start_[c]);
    const Grid grid{
        nx, ny, n_flowing, box_length, margin, skin, 9 * static_cast<std::size_t>(most)};
    // Chunk 0 writes into the list itself, the others into their own buffers, appended after.
    run_chunks(chunks, [&](int c) {
      const auto a0 = static_cast<std::int32_t>(static_cast<long long>(n_flowing) * c / chunks);
      const auto a1 =
          static_cast<std::int32_t>(static_cast<long long>(n_flowing) * (c + 1) / chunks);
      Chunk& ch = chunks_[static_cast<std::size_t>(c)];
      search(grid, x, y, radius, a0, a1, c == 0 ? pairs_ : ch.pairs, c == 0 ? slots_ : ch.slots,
             ch.partners);
    });
    for (int c = 1; c < chunks; ++c) {
      const Chunk& ch = chunks_[static_cast<std::size_t>(c)];
      pairs_.insert(pairs_.end(), ch.pairs.begin(), ch.pairs.end());
      slots_.insert(slots_.end(), ch.slots.begin(), ch.slots.end());
    }
    // Remember reference positions for the displacement criterion.
    ref_x_ = x;
    ref_y_ = y;
    ref_theta_.clear();
    ++builds_;
    ++generation_;
  }

  /// Pairs use the nearest periodic image only; a particle longer than the box would touch its
  /// own image, which is never listed: rejected. (A pair can also overlap through two images when
  /// L < 2 (R_i + R_j + margin); that is not rejected here, see docs/model.md.)
  static void check_self_images(const std::vector<double>& radius, std::int32_t n_flowing,
                                double box_length, double margin) {
    for (std::int32_t k = 0; k < n_flowing; ++k) {
      if (box_length >= 2.0 * radius[k] + margin) continue;
      std::ostringstream s;
      s.precision(6);
      s << "periodic box too short: particle " << k
        << " reaches its own periodic image (L = " << box_length
        << " < 2 R + interaction margin = " << 2.0 * radius[k] + margin << ")";
      throw std::invalid_argument(s.str());
    }
  }

  /// Largest displacement of any body since the last build, less the affine shear field
  /// (dgamma y, 0) (dgamma = 0: the plain displacement).
  double max_displacement(const std::vector<double>& x, const std::vector<double>& y,
                          double dgamma = 0.0) const {
    double d2 = 0.0;
    for (std::size_t k = 0; k < x.size(); ++k) {
      const double dx = x[k] - ref_x_[k] - dgamma * ref_y_[k], dy = y[k] - ref_y_[k];
      d2 = std::max(d2, dx * dx + dy * dy);
    }
    return std::sqrt(d2);
  }
  /// reach_max: the largest pair reach r_i + r_j + margin of any two bodies.
  bool needs_rebuild(const std::vector<double>& x, const std::vector<double>& y,
                     double dgamma = 0.0, double reach_max = 0.0) const {
    return ref_x_.size() != x.size() ||
           outgrown(max_displacement(x, y, dgamma), dgamma, reach_max, skin_);
  }

  /// Whether a list built with this skin may now miss a pair (or hold a stale periodic shift),
  /// after every body moved by the affine shear field (dgamma y, 0) plus at most u. A pair not
  /// listed had |r_ij| >= R_ij + skin at the build; now |r_ij| >= R_ij + skin - |dgamma| |dy_ij|
  /// - 2u, and a pair that can touch has |dy_ij| < R_ij + 2u (y has no affine part), a listed
  /// one |dy_ij| < R_ij + skin. With 2u <= skin both stay within reach while
  ///   2u + |dgamma| (reach_max + skin) <= skin,
  /// so under shear the list lasts a strain of about skin / (reach_max + skin) whatever the
  /// height of the box (the plain test, 2 max |displacement| <= skin, lasts skin / H).
  static bool outgrown(double u, double dgamma, double reach_max, double skin) {
    return !(2.0 * u + std::abs(dgamma) * (reach_max + skin) <= skin);
  }

  /// Everything a checkpoint needs to continue with the same list (bit-identical restarts).
  struct Snapshot {
    std::vector<NeighbourPair> pairs;
    std::vector<double> ref_x, ref_y;
    std::vector<double> ref_theta;  // set_reference_angles (empty when the host set none)
    double skin = 0.0;
    long builds = 0;
  };
  /// The warm starts' cached certificates (WarmStart::apart_until) are a host's cache, not
  /// state: the snapshot holds none, so that it does not depend on when the cache restarted.
  Snapshot snapshot() const {
    Snapshot s{pairs_, ref_x_, ref_y_, ref_theta_, skin_, builds_};
    for (NeighbourPair& p : s.pairs) p.warm.apart_until = WarmStart::nothing_cached;
    return s;
  }
  /// The pairs come back in their listed order (the force sums do not change); until the next
  /// build the ranks are the identity and image shifts are taken at each evaluation.
  void restore(Snapshot s) {
    pairs_ = std::move(s.pairs);
    ref_x_ = std::move(s.ref_x);
    ref_y_ = std::move(s.ref_y);
    ref_theta_ = std::move(s.ref_theta);
    skin_ = s.skin;
    builds_ = s.builds;
    order_.clear();
    rank_.clear();
    slots_.clear();
    for (const auto& p : pairs_) slots_.push_back({p.i, p.j, 0.0});
    shifts_cached_ = false;
    ++generation_;
  }

  /// Keeps only the pairs k with keep(pairs()[k], slots()[k]), in their order (a host that
  /// knows its shapes drops the pairs whose bodies are farther apart than their bounding circles
  /// say; it then owns the criterion of validity, see ContactForceField::support_filtered).
  template <class Keep>
  void retain(Keep&& keep) {
    std::size_t n = 0;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      if (!keep(pairs_[k], slots_[k])) continue;
      pairs_[n] = pairs_[k];
      slots_[n] = slots_[k];
      ++n;
    }
    pairs_.resize(n);
    slots_.resize(n);
    ++generation_;
  }

  std::vector<NeighbourPair>& pairs() { return pairs_; }
  const std::vector<NeighbourPair>& pairs() const { return pairs_; }
  /// Ranked positions of the pairs' bodies, parallel to pairs().
  const std::vector<PairSlot>& slots() const { return slots_; }
  /// rank -> flowing particle; empty after a restore (identity).
  const std::vector<std::int32_t>& order() const { return order_; }
  /// flowing particle -> rank; empty after a restore (identity).
  const std::vector<std::int32_t>& rank() const { return rank_; }
  bool shifts_cached() const { return shifts_cached_; }
  /// Centres of all bodies at the last build.
  const std::vector<double>& reference_x() const { return ref_x_; }
  const std::vector<double>& reference_y() const { return ref_y_; }
  /// Orientations of the flowing particles at the last build, for a host whose validity
  /// criterion counts turns (set after build(); kept in the snapshot; empty otherwise).
  const std::vector<double>& reference_angles() const { return ref_theta_; }
  template <class Angle>
  void set_reference_angles(std::int32_t n_flowing, Angle&& theta) {
    ref_theta_.resize(static_cast<std::size_t>(n_flowing));
    for (std::int32_t i = 0; i < n_flowing; ++i) ref_theta_[i] = theta(i);
  }
  long builds() const { return builds_; }
  /// Changes whenever the pairs or their slots change (build or restore).
  long generation() const { return generation_; }
  double skin() const { return skin_; }

  /// Bytes held by the chunks' buffers (capacities).
  std::size_t chunk_bytes() const {
    std::size_t b = 0;
    for (const Chunk& c : chunks_)
      b += c.pairs.capacity() * sizeof(NeighbourPair) + c.slots.capacity() * sizeof(PairSlot) +
           c.partners.capacity() * sizeof(std::int32_t);
    return b;
  }
  /// Bytes held by this list (capacities), for memory reports.
  std::size_t memory_bytes() const {
    auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
    return bytes(pairs_) + bytes(old_) + bytes(slots_) + bytes(cell_start_) + bytes(fill_) +
           bytes(cell_of_) + bytes(members_) + bytes(wall_start_) + bytes(body_rank_) +
           bytes(order_) + bytes(rank_) + bytes(old_start_) + bytes(old_index_) + bytes(ref_x_) +
           bytes(ref_y_) + bytes(ref_theta_) + chunk_bytes();
  }

 private:
  /// The cell grid of a build: nx by ny cells, bodies 0..n_flowing-1 flowing.
  struct Grid {
    int nx, ny;
    std::int32_t n_flowing;
    double box_length, margin, skin;
    std::size_t max_candidates;  // 9 times the most bodies in one cell
  };
  /// One chunk's output (ranks [a0, a1); chunk 0 writes into pairs_ and slots_) and its scratch.
  struct Chunk {
    std::vector<NeighbourPair> pairs;
    std::vector<PairSlot> slots;
    std::vector<std::int32_t> partners;
  };

  /// Pairs of the flowing particles of ranks [a0, a1), each from its lower rank, in rank order
  /// and, per particle, in the order of its partners' ranks; warm starts from the previous list.
  void search(const Grid& grid, const std::vector<double>& x, const std::vector<double>& y,
              const std::vector<double>& radius, std::int32_t a0, std::int32_t a1,
              std::vector<NeighbourPair>& out_pairs, std::vector<PairSlot>& out_slots,
              std::vector<std::int32_t>& partners) const {
    const std::int32_t n_flowing = grid.n_flowing;
    const int nx = grid.nx, ny = grid.ny;
    const double box_length = grid.box_length;
    out_pairs.clear();
    out_slots.clear();
    partners.resize(grid.max_candidates);  // every candidate is written before it is counted
    for (std::int32_t a = a0; a < a1; ++a) {
      const std::int32_t i = order_[a];
      const int ix = cell_of_[i] % nx, iy = cell_of_[i] / nx;
      // Ranks follow the cells, so a flowing partner of higher rank sits in this cell or a
      // later one: of an earlier neighbour cell only the wall bodies are candidates. Candidates
      // are written unconditionally and kept by advancing the count (no branch on the rank or
      // the distance, which a branch predictor cannot learn).
      const int ci = cell_of_[i];
      std::size_t count = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        const int jy = iy + dy;
        if (jy < 0 || jy >= ny) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int jx = ix + dx < 0 ? ix + dx + nx : (ix + dx >= nx ? ix + dx - nx : ix + dx);
          const int c = jy * nx + jx;
          const std::int32_t m0 = c < ci ? wall_start_[c] : cell_start_[c];
          for (std::int32_t m = m0; m < cell_start_[c + 1]; ++m) {
            const std::int32_t k = members_[m];
            const std::int32_t b = body_rank_[k];
            double ddx = x[k] - x[i];
            ddx -= box_length * nearest_integer(ddx / box_length);
            const double ddy = y[k] - y[i];
            const double reach = radius[i] + radius[k] + grid.margin + grid.skin;
            // each pair once, from its lower rank (k == i has b == a)
            const bool keep = (b > a) & (ddx * ddx + ddy * ddy < reach * reach);
            partners[count] = b;
            count += keep;
          }
        }
      }
      std::int32_t* const first = partners.data();
      std::sort(first, first + count);
      std::int32_t* const last = std::unique(first, first + count);
      for (const std::int32_t* pb = first; pb != last; ++pb) {
        const std::int32_t b = *pb;
        const std::int32_t k = b < n_flowing ? order_[b] : b;
        // User numbering: i < j for two flowing particles, the wall body second.
        const bool swap = k < n_flowing && k < i;
        NeighbourPair p{swap ? k : i, swap ? i : k, {}};
        const double sdx = x[p.j] - x[p.i];
        out_slots.push_back(
            {swap ? b : a, swap ? a : b, box_length * nearest_integer(sdx / box_length)});
        for (std::int32_t o = old_start_[p.i]; o < old_start_[p.i + 1]; ++o)
          if (old_[old_index_[o]].j == p.j) {
            p.warm = old_[old_index_[o]].warm;
            break;
          }
        out_pairs.push_back(p);
      }
    }
  }

  std::vector<Chunk> chunks_;
  std::vector<NeighbourPair> pairs_, old_;
  std::vector<PairSlot> slots_;
  std::vector<std::int32_t> cell_start_, fill_, cell_of_, members_, wall_start_, order_, body_rank_,
      rank_, old_start_, old_index_;
  std::vector<double> ref_x_, ref_y_, ref_theta_;
  double skin_ = 0.0;
  bool shifts_cached_ = false;
  long builds_ = 0;
  long generation_ = 0;
};

}  // namespace shearjam
