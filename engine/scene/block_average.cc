#include "scene/block_average.h"

#include <cmath>

namespace magbrush {

BlockAverage block_average(const std::vector<double>& series, std::size_t n_blocks) {
  BlockAverage out;
  out.samples = series.size();
  if (series.empty()) return out;
  double sum = 0.0;
  for (double v : series) sum += v;
  out.mean = sum / static_cast<double>(series.size());
  if (n_blocks < 2 || series.size() < n_blocks) return out;
  out.block_samples = series.size() / n_blocks;
  double m1 = 0.0, m2 = 0.0;
  for (std::size_t b = 0; b < n_blocks; ++b) {
    double s = 0.0;
    for (std::size_t k = 0; k < out.block_samples; ++k) s += series[b * out.block_samples + k];
    const double mean_b = s / static_cast<double>(out.block_samples);
    m1 += mean_b;
    m2 += mean_b * mean_b;
  }
  m1 /= static_cast<double>(n_blocks);
  const double var = (m2 / static_cast<double>(n_blocks) - m1 * m1) * n_blocks / (n_blocks - 1.0);
  out.stderr_of_mean = std::sqrt(std::max(var, 0.0) / static_cast<double>(n_blocks));
  return out;
}

}  // namespace magbrush
