#include "core/blocked_sum.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace magbrush {
namespace blocked_sum_test {

// Values of very different magnitudes and signs: a sum in another order differs in the last bits.
std::vector<double> spread_values(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-30, 30);
  std::vector<double> v(n);
  for (double& x : v) x = std::ldexp(mantissa(rng), exponent(rng));
  return v;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

double dot_on(int threads, BlockedSum& sums, const std::vector<double>& x,
              const std::vector<double>& y) {
  const int before = omp_get_max_threads();
  omp_set_num_threads(threads);
  const double s = sums.reduce(x.size(), [&](std::size_t lo, std::size_t hi) {
    return block_dot(x.data(), y.data(), lo, hi);
  });
  omp_set_num_threads(before);
  return s;
}

// The documented order, written out serially: four running sums per block, the tail, the block
// sums in block order.
double dot_in_documented_order(const std::vector<double>& x, const std::vector<double>& y) {
  double total = 0.0;
  for (std::size_t lo = 0; lo < x.size(); lo += kSumBlock) {
    const std::size_t hi = std::min(x.size(), lo + kSumBlock);
    double s[4] = {0.0, 0.0, 0.0, 0.0};
    std::size_t i = lo;
    for (; i + 4 <= hi; i += 4) {
      for (int k = 0; k < 4; ++k) s[k] += x[i + k] * y[i + k];
    }
    double b = (s[0] + s[1]) + (s[2] + s[3]);
    for (; i < hi; ++i) b += x[i] * y[i];
    total += b;
  }
  return total;
}

// The bits of a dot product are those of the documented order on 1, 2, 3 and 7 threads, for
// sizes with and without a partial last block and tail.
TEST(BlockedSum, TheSameBitsOnEveryThreadCount) {
  BlockedSum sums;
  for (std::size_t n :
       {std::size_t{0}, std::size_t{3}, kSumBlock, 5 * kSumBlock + 7, std::size_t{30001}}) {
    const std::vector<double> x = spread_values(n, 1), y = spread_values(n, 2);
    const double expected = dot_in_documented_order(x, y);
    for (int threads : {1, 2, 3, 7}) {
      const double s = dot_on(threads, sums, x, y);
      EXPECT_TRUE(same_bits(s, expected))
          << "n = " << n << ", " << threads << " threads: " << s << " against " << expected;
    }
  }
}

// The order matters for these values (so the test above can fail): a plain left-to-right sum
// differs from the blocked one.
TEST(BlockedSum, TheOrderIsVisibleInTheBits) {
  const std::vector<double> x = spread_values(30001, 3), y = spread_values(30001, 4);
  double plain = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) plain += x[i] * y[i];
  EXPECT_FALSE(same_bits(plain, dot_in_documented_order(x, y)));
  EXPECT_NEAR(plain, dot_in_documented_order(x, y), 1e-9 * std::abs(plain) + 1e-300);
}

// reduce2 gives the two sums of two reduce() calls, and a block function may update its own
// entries on the way (here r = b - q, then |r|^2), on any thread count.
TEST(BlockedSum, FusedUpdateAndTwoSums) {
  const std::size_t n = 3 * kSumBlock + 11;
  const std::vector<double> b = spread_values(n, 5), q = spread_values(n, 6);
  std::vector<double> r_expected(n);
  for (std::size_t i = 0; i < n; ++i) r_expected[i] = b[i] - q[i];
  const double rr_expected = dot_in_documented_order(r_expected, r_expected);
  const double bb_expected = dot_in_documented_order(b, b);
  const int before = omp_get_max_threads();
  for (int threads : {1, 2, 5}) {
    omp_set_num_threads(threads);
    BlockedSum sums;
    std::vector<double> r(n, 0.0);
    double bb = 0.0, rr = 0.0;
    sums.reduce2(
        n,
        [&](std::size_t lo, std::size_t hi, double& sb, double& sr) {
          for (std::size_t i = lo; i < hi; ++i) r[i] = b[i] - q[i];
          sb = block_dot(b.data(), b.data(), lo, hi);
          sr = block_dot(r.data(), r.data(), lo, hi);
        },
        bb, rr);
    EXPECT_EQ(r, r_expected);
    EXPECT_TRUE(same_bits(bb, bb_expected)) << threads << " threads";
    EXPECT_TRUE(same_bits(rr, rr_expected)) << threads << " threads";
  }
  omp_set_num_threads(before);
}

// in_region(): inside one parallel region, a sequence of sums whose inputs each depend on the
// sum before (as in a CG iteration) gives every thread the bits of reduce() at every call.
TEST(BlockedSum, SumsInsideARegionAgreeOnEveryThread) {
  const std::size_t n = 4 * kSumBlock + 5;
  std::vector<double> x = spread_values(n, 7);
  const std::vector<double> y = spread_values(n, 8);
  constexpr int kCalls = 9;
  // The expected sequence, each call scaling x by the last sum's sign before the next.
  std::vector<double> expected;
  {
    std::vector<double> xs = x;
    BlockedSum serial;
    for (int c = 0; c < kCalls; ++c) {
      const double s = serial.reduce(n, [&](std::size_t lo, std::size_t hi) {
        return block_dot(xs.data(), y.data(), lo, hi);
      });
      expected.push_back(s);
      for (double& v : xs) v *= s > 0.0 ? 0.5 : -2.0;
    }
  }
  const int before = omp_get_max_threads();
  for (int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    std::vector<double> xs = x;
    BlockedSum sums;
    sums.prepare(n);
    std::vector<std::vector<double>> seen(threads);
#pragma omp parallel
    {
      const int t = omp_get_thread_num();
      unsigned turn = 0;
      for (int c = 0; c < kCalls; ++c) {
        const double s = sums.in_region(turn, [&](std::size_t lo, std::size_t hi) {
          return block_dot(xs.data(), y.data(), lo, hi);
        });
        seen[t].push_back(s);
#pragma omp for schedule(static)
        for (std::size_t i = 0; i < n; ++i) xs[i] *= s > 0.0 ? 0.5 : -2.0;
      }
    }
    for (int t = 0; t < threads; ++t) {
      ASSERT_EQ(seen[t].size(), expected.size());
      for (int c = 0; c < kCalls; ++c) {
        EXPECT_TRUE(same_bits(seen[t][c], expected[c]))
            << threads << " threads, thread " << t << ", call " << c;
      }
    }
  }
  omp_set_num_threads(before);
}

}  // namespace blocked_sum_test
}  // namespace magbrush
