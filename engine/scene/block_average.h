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

}  // namespace magbrush
