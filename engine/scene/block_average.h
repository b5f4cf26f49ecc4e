// Block averaging: the mean of a correlated time series and its statistical standard error.
//
// The series is cut into n_blocks equal consecutive blocks; the block means are close to
// independent when a block is much longer than the series' correlation time, and then
//   stderr = std(block means) / sqrt(n_blocks)   (Flyvbjerg & Petersen 1989).
// We use 10 blocks: enough for the spread of the block means to be estimated (the stderr is
// itself uncertain by ~1/sqrt(2 (n_blocks - 1)) ~ 24 %), while each block still spans a tenth
// of the statistics window, i.e. for the paper's run 4 ms, the time the sleeve takes to carry a
// carrier through a quarter of the +-10 deg nip window. Leftover samples at the end (fewer than
// n_blocks) are dropped from the blocks but kept in the mean.
#pragma once

#include <cstddef>
#include <vector>

namespace magbrush {

struct BlockAverage {
  double mean = 0.0;
  double stderr_of_mean = 0.0;  // 0 when there are fewer samples than blocks
  std::size_t samples = 0;
  std::size_t block_samples = 0;  // samples per block
};

BlockAverage block_average(const std::vector<double>& series, std::size_t n_blocks = 10);

// The standard error against block length (Flyvbjerg & Petersen 1989): for block lengths of
// 1, 2, 4, ... samples, while at least `min_blocks` blocks fit, the standard error of the mean
// from the spread of the block means (the leftover samples at the end dropped), and its own
// statistical uncertainty stderr / sqrt(2 (blocks - 1)) (of a standard deviation from
// `blocks` roughly normal values). For a correlated series the curve rises with the block
// length and levels off once a block is much longer than the correlation time: the plateau.
struct BlockPoint {
  std::size_t block_samples = 0;
  std::size_t blocks = 0;
  double stderr_of_mean = 0.0;
  double uncertainty = 0.0;
};
std::vector<BlockPoint> block_curve(const std::vector<double>& series, std::size_t min_blocks = 4);

// The plateau of a block curve: the first point whose successor is no higher than it by more
// than the successor's uncertainty (doubling the block length no longer raises the standard
// error beyond its noise), where that successor has at least kPlateauMinBlocks blocks (with
// fewer, its uncertainty, 1/sqrt(2 (blocks - 1)) = 41 % at 4 blocks, lets any curve pass,
// even a drift's). `reached` is false when no point qualifies: the curve still rises where it
// can be judged (the window is too short for the correlation time, or the series drifts), and
// the standard error given, that of the last point, is then a lower bound.
inline constexpr std::size_t kPlateauMinBlocks = 8;  // uncertainty <= 27 %
struct BlockPlateau {
  bool reached = false;
  std::size_t index = 0;  // into the curve
  std::size_t block_samples = 0;
  double stderr_of_mean = 0.0;
};
BlockPlateau block_plateau(const std::vector<BlockPoint>& curve);

// The difference of two means in units of their combined standard error,
// |a - b| / sqrt(se_a^2 + se_b^2) (independent estimates); +infinity when both errors are 0
// and the means differ, 0 when they are equal.
double combined_deviation(double a, double se_a, double b, double se_b);

}  // namespace magbrush
