#include "scene/block_average.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

std::vector<BlockPoint> block_curve(const std::vector<double>& series, std::size_t min_blocks) {
  std::vector<BlockPoint> curve;
  const std::size_t n = series.size();
  for (std::size_t len = 1; min_blocks >= 2 && n / len >= std::max<std::size_t>(min_blocks, 2);
       len *= 2) {
    const std::size_t blocks = n / len;
    double m1 = 0.0;
    std::vector<double> means(blocks);
    for (std::size_t b = 0; b < blocks; ++b) {
      double s = 0.0;
      for (std::size_t k = 0; k < len; ++k) s += series[b * len + k];
      means[b] = s / static_cast<double>(len);
      m1 += means[b];
    }
    m1 /= static_cast<double>(blocks);
    double ss = 0.0;  // two passes: the spread is small against the mean for some metrics
    for (double m : means) ss += (m - m1) * (m - m1);
    BlockPoint p;
    p.block_samples = len;
    p.blocks = blocks;
    p.stderr_of_mean = std::sqrt(ss / (static_cast<double>(blocks) - 1.0) / blocks);
    p.uncertainty = p.stderr_of_mean / std::sqrt(2.0 * (static_cast<double>(blocks) - 1.0));
    curve.push_back(p);
  }
  return curve;
}

BlockPlateau block_plateau(const std::vector<BlockPoint>& curve) {
  BlockPlateau out;
  if (curve.empty()) return out;
  for (std::size_t k = 0; k + 1 < curve.size() && curve[k + 1].blocks >= kPlateauMinBlocks; ++k) {
    if (curve[k + 1].stderr_of_mean <= curve[k].stderr_of_mean + curve[k + 1].uncertainty) {
      out.reached = true;
      out.index = k;
      break;
    }
  }
  if (!out.reached) out.index = curve.size() - 1;
  out.block_samples = curve[out.index].block_samples;
  out.stderr_of_mean = curve[out.index].stderr_of_mean;
  return out;
}

double combined_deviation(double a, double se_a, double b, double se_b) {
  const double d = std::abs(a - b);
  const double se = std::sqrt(se_a * se_a + se_b * se_b);
  if (d == 0.0) return 0.0;
  if (se == 0.0) return std::numeric_limits<double>::infinity();
  return d / se;
}

}  // namespace magbrush
