// Cell list + Verlet list for bodies in a strip periodic in x (length L), open in y.
//
// Bodies 0..n_flowing-1 are flowing particles; bodies n_flowing.. are wall particles. A pair (i, j)
// is listed when the minimum-image distance of the centres is below R_i + R_j + margin + skin,
// R the bounding radii and margin an extra interaction range (lubrication). Wall-wall pairs are
// never listed. The list stays valid while no body has moved more than skin / 2 since the build
// (the distance of a pair then changes by less than the skin), so the host rebuilds it between
// steps when max_displacement > skin / 2 and never inside a stepper stage.
//
// Pairs are sorted by (i, j); the warm starts of pairs present in the previous list are carried
// over, so a rebuild does not throw away the common-normal angles of persisting contacts.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <shearjam/geometry/contact_geometry.hpp>
#include <vector>

namespace shearjam {

struct NeighbourPair {
  std::int32_t i = 0;  // flowing particle
  std::int32_t j = 0;  // flowing particle (j > i) or wall body index (j >= n_flowing)
  WarmStart warm;
};

class NeighbourList {
 public:
  /// x, y: centres of all bodies (flowing first, then walls); radius: bounding radii.
  void build(const std::vector<double>& x, const std::vector<double>& y,
             const std::vector<double>& radius, std::int32_t n_flowing, double box_length,
             double skin, double margin) {
    const auto n = static_cast<std::int32_t>(x.size());
    skin_ = skin;
    double r_max = 0.0, y_min = infinity, y_max = -infinity;
    for (std::int32_t k = 0; k < n; ++k) {
      r_max = std::max(r_max, radius[k]);
      y_min = std::min(y_min, y[k]);
      y_max = std::max(y_max, y[k]);
    }
    if (n == 0) y_min = y_max = 0.0;
    const double cell = 2.0 * r_max + margin + skin;
    const int nx = std::max(1, static_cast<int>(std::floor(box_length / cell)));
    const int ny = std::max(1, static_cast<int>(std::floor((y_max - y_min) / cell)) + 1);
    const double cx = box_length / nx;
    // Counting sort of bodies into cells.
    cell_start_.assign(static_cast<std::size_t>(nx) * ny + 1, 0);
    cell_of_.resize(n);
    for (std::int32_t k = 0; k < n; ++k) {
      double xw = x[k] - box_length * std::floor(x[k] / box_length);
      int ix = std::min(nx - 1, static_cast<int>(xw / cx));
      int iy = std::min(ny - 1, static_cast<int>((y[k] - y_min) / cell));
      cell_of_[k] = iy * nx + ix;
      ++cell_start_[cell_of_[k] + 1];
    }
    for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
    members_.resize(n);
    fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::int32_t k = 0; k < n; ++k) members_[fill_[cell_of_[k]]++] = k;

    old_.swap(pairs_);
    pairs_.clear();
    std::vector<std::int32_t>& partners = partners_;
    for (std::int32_t i = 0; i < n_flowing; ++i) {
      partners.clear();
      const int ix = cell_of_[i] % nx, iy = cell_of_[i] / nx;
      for (int dy = -1; dy <= 1; ++dy) {
        const int jy = iy + dy;
        if (jy < 0 || jy >= ny) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int jx = ((ix + dx) % nx + nx) % nx;
          const int c = jy * nx + jx;
          for (std::int32_t m = cell_start_[c]; m < cell_start_[c + 1]; ++m) {
            const std::int32_t j = members_[m];
            if (j <= i) continue;
            double ddx = x[j] - x[i];
            ddx -= box_length * std::nearbyint(ddx / box_length);
            const double ddy = y[j] - y[i];
            const double reach = radius[i] + radius[j] + margin + skin;
            if (ddx * ddx + ddy * ddy < reach * reach) partners.push_back(j);
          }
        }
      }
      std::sort(partners.begin(), partners.end());
      partners.erase(std::unique(partners.begin(), partners.end()), partners.end());
      for (std::int32_t j : partners) pairs_.push_back({i, j, {}});
    }
    // Carry warm starts over from the previous list (both sorted by (i, j)).
    std::size_t o = 0;
    for (auto& p : pairs_) {
      while (o < old_.size() && (old_[o].i < p.i || (old_[o].i == p.i && old_[o].j < p.j))) ++o;
      if (o < old_.size() && old_[o].i == p.i && old_[o].j == p.j) p.warm = old_[o].warm;
    }
    // Split point between flowing-flowing and flowing-wall pairs is not needed: the host checks
    // j >= n_flowing. Remember reference positions for the displacement criterion.
    ref_x_ = x;
    ref_y_ = y;
    ++builds_;
  }

  /// Largest displacement of any body since the last build.
  double max_displacement(const std::vector<double>& x, const std::vector<double>& y) const {
    double d2 = 0.0;
    for (std::size_t k = 0; k < x.size(); ++k) {
      const double dx = x[k] - ref_x_[k], dy = y[k] - ref_y_[k];
      d2 = std::max(d2, dx * dx + dy * dy);
    }
    return std::sqrt(d2);
  }
  bool needs_rebuild(const std::vector<double>& x, const std::vector<double>& y) const {
    return ref_x_.size() != x.size() || 2.0 * max_displacement(x, y) > skin_;
  }

  /// Everything a checkpoint needs to continue with the same list (bit-identical restarts).
  struct Snapshot {
    std::vector<NeighbourPair> pairs;
    std::vector<double> ref_x, ref_y;
    double skin = 0.0;
    long builds = 0;
  };
  Snapshot snapshot() const { return {pairs_, ref_x_, ref_y_, skin_, builds_}; }
  void restore(Snapshot s) {
    pairs_ = std::move(s.pairs);
    ref_x_ = std::move(s.ref_x);
    ref_y_ = std::move(s.ref_y);
    skin_ = s.skin;
    builds_ = s.builds;
  }

  std::vector<NeighbourPair>& pairs() { return pairs_; }
  const std::vector<NeighbourPair>& pairs() const { return pairs_; }
  long builds() const { return builds_; }
  double skin() const { return skin_; }

 private:
  std::vector<NeighbourPair> pairs_, old_;
  std::vector<std::int32_t> cell_start_, fill_, cell_of_, members_, partners_;
  std::vector<double> ref_x_, ref_y_;
  double skin_ = 0.0;
  long builds_ = 0;
};

}  // namespace shearjam
