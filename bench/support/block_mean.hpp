// Mean of a time series and its standard error by block averaging (10 equal blocks, so that
// correlated neighbouring rows do not understate the error), shared by the study programs.
#pragma once

#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace shearjam::bench {

/// {mean, standard error}; `too_short` when the series has fewer than 2 rows per block.
inline std::pair<double, double> block_mean(const std::vector<double>& v,
                                            std::pair<double, double> too_short) {
  const int blocks = 10;
  if (v.size() < static_cast<std::size_t>(2 * blocks)) return too_short;
  const std::size_t per = v.size() / blocks;
  std::vector<double> m(blocks, 0.0);
  for (int b = 0; b < blocks; ++b) {
    for (std::size_t k = 0; k < per; ++k) m[b] += v[b * per + k];
    m[b] /= static_cast<double>(per);
  }
  double mean = 0.0;
  for (double x : m) mean += x;
  mean /= blocks;
  double var = 0.0;
  for (double x : m) var += (x - mean) * (x - mean);
  var /= (blocks - 1);
  return {mean, std::sqrt(var / blocks)};
}

}  // namespace shearjam::bench
