#include "scene/block_average.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace magbrush {
namespace {

TEST(BlockAverage, ConstantSeriesHasExactMeanAndNoError) {
  const BlockAverage a = block_average(std::vector<double>(1000, 2.5));
  EXPECT_DOUBLE_EQ(a.mean, 2.5);
  EXPECT_DOUBLE_EQ(a.stderr_of_mean, 0.0);
  EXPECT_EQ(a.block_samples, 100u);
}

// Independent samples of variance 1: the standard error of the mean of N is 1/sqrt(N). The
// 10-block estimate is itself uncertain by ~1/sqrt(2 * 9) = 24 %; the tolerance is 3 of those.
TEST(BlockAverage, IndependentSamplesGiveSigmaOverRootN) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x(40000);
  for (auto& v : x) v = normal(rng);
  const BlockAverage a = block_average(x);
  const double expected = 1.0 / std::sqrt(40000.0);
  EXPECT_NEAR(a.stderr_of_mean, expected, 0.7 * expected);
  EXPECT_NEAR(a.mean, 0.0, 4.0 * expected);
}

// AR(1) x_k = rho x_{k-1} + e_k with unit stationary variance: for N >> 1/(1 - rho) the
// variance of the mean is (1/N) (1 + rho) / (1 - rho) (19x the independent value at rho = 0.9).
// Blocks of 4000 samples are 400 correlation times long, so the block estimate must find it.
TEST(BlockAverage, CorrelatedSeriesErrorIncludesTheCorrelation) {
  std::mt19937_64 rng(9);
  const double rho = 0.9;
  std::normal_distribution<double> normal(0.0, std::sqrt(1.0 - rho * rho));
  std::vector<double> x(40000);
  double v = 0.0;
  for (auto& s : x) s = v = rho * v + normal(rng);
  const BlockAverage a = block_average(x);
  const double expected = std::sqrt((1.0 + rho) / (1.0 - rho) / 40000.0);
  EXPECT_NEAR(a.stderr_of_mean, expected, 0.7 * expected);
  EXPECT_GT(a.stderr_of_mean, 2.0 / std::sqrt(40000.0));  // far above the naive estimate
}

TEST(BlockAverage, FewerSamplesThanBlocksGiveMeanOnly) {
  const BlockAverage a = block_average({1.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(a.mean, 2.0);
  EXPECT_EQ(a.stderr_of_mean, 0.0);
}

}  // namespace
}  // namespace magbrush
