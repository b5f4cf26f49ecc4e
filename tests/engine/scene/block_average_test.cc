#include "scene/block_average.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace magbrush {
namespace block_average_test {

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

// AR(1) x_k = phi x_{k-1} + e_k: its autocorrelation is phi^|k|, so the integrated
// correlation time is tau = 1 + 2 sum_{k>=1} phi^k = (1 + phi) / (1 - phi), and for N >> tau
// Var(mean) = (sigma_x^2 / N) tau (Flyvbjerg & Petersen 1989, eq. 13; Sokal 1997, "Monte Carlo
// methods in statistical mechanics", eq. 2.20). So the standard error at the plateau over the
// naive one (blocks of one sample) is sqrt((1 + phi) / (1 - phi)). Blocks of length L carry a
// bias of relative order tau / L in the variance (the correlation across block edges), so the
// plateau, picked where doubling L no longer raises the estimate beyond its uncertainty, sits
// ~2 % low at phi = 0.9; with 2^18 samples the plateau estimate is uncertain by ~3 %. Tolerance
// 8 %: about twice both together. Fixed seeds: the test is deterministic.
TEST(BlockCurve, Ar1PlateauOverNaiveErrorIsRootOfCorrelationTime) {
  for (const double phi : {0.5, 0.9}) {
    std::mt19937_64 rng(phi == 0.5 ? 21 : 23);
    std::normal_distribution<double> normal(0.0, std::sqrt(1.0 - phi * phi));  // sigma_x = 1
    std::vector<double> x(std::size_t{1} << 18);
    double v = normal(rng) / std::sqrt(1.0 - phi * phi);  // a stationary start
    for (auto& s : x) s = v = phi * v + normal(rng);
    const std::vector<BlockPoint> curve = block_curve(x);
    ASSERT_FALSE(curve.empty());
    EXPECT_EQ(curve.front().block_samples, 1u);
    EXPECT_GE(curve.back().blocks, 4u);
    const BlockPlateau p = block_plateau(curve);
    ASSERT_TRUE(p.reached) << "phi " << phi;
    const double ratio = p.stderr_of_mean / curve.front().stderr_of_mean;
    const double expected = std::sqrt((1.0 + phi) / (1.0 - phi));
    EXPECT_NEAR(ratio, expected, 0.08 * expected) << "phi " << phi;
    // And against the analytic standard error itself (sigma_x = 1).
    const double se = std::sqrt((1.0 + phi) / (1.0 - phi) / static_cast<double>(x.size()));
    EXPECT_NEAR(p.stderr_of_mean, se, 0.08 * se) << "phi " << phi;
    // The plateau's blocks are long against tau (here at least 4 tau).
    EXPECT_GE(static_cast<double>(p.block_samples), 4.0 * (1.0 + phi) / (1.0 - phi));
  }
}

// Independent samples: the curve is flat from blocks of one sample on, so the plateau is there
// (the first doubling raises the estimate by less than its uncertainty in all but rare cases;
// the seed is fixed).
TEST(BlockCurve, IndependentSamplesPlateauAtOnce) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x(4096);
  for (auto& v : x) v = normal(rng);
  const BlockPlateau p = block_plateau(block_curve(x));
  ASSERT_TRUE(p.reached);
  EXPECT_LE(p.block_samples, 2u);
  EXPECT_NEAR(p.stderr_of_mean, 1.0 / 64.0, 0.1 / 64.0);  // sigma / sqrt(N), 2.5 x its noise
}

// A series that keeps rising in its block curve (a linear drift: the longest blocks differ
// most) never levels off: no plateau, and the last point is given as a lower bound.
TEST(BlockCurve, DriftHasNoPlateau) {
  std::vector<double> x(1024);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = static_cast<double>(k);
  const std::vector<BlockPoint> curve = block_curve(x);
  const BlockPlateau p = block_plateau(curve);
  EXPECT_FALSE(p.reached);
  EXPECT_EQ(p.index, curve.size() - 1);
  EXPECT_EQ(curve.back().blocks, 4u);  // min_blocks
}

TEST(BlockCurve, TooShortSeriesGivesNoPoints) {
  EXPECT_TRUE(block_curve({1.0, 2.0, 3.0}).empty());
  const BlockPlateau p = block_plateau({});
  EXPECT_FALSE(p.reached);
  EXPECT_EQ(p.stderr_of_mean, 0.0);
}

// |a - b| / sqrt(se_a^2 + se_b^2): a 3-4-5 triangle gives exactly 2 for a difference of 10.
TEST(CombinedDeviation, IsTheDifferenceInCombinedStandardErrors) {
  EXPECT_DOUBLE_EQ(combined_deviation(12.0, 3.0, 2.0, 4.0), 2.0);
  EXPECT_DOUBLE_EQ(combined_deviation(2.0, 4.0, 12.0, 3.0), 2.0);  // symmetric
  EXPECT_EQ(combined_deviation(1.0, 0.0, 1.0, 0.0), 0.0);
  EXPECT_TRUE(std::isinf(combined_deviation(1.0, 0.0, 2.0, 0.0)));
}

}  // namespace block_average_test
}  // namespace magbrush
