// Sums over a vector's entries (dot products, squared norms) in parallel with a result that does
// not depend on the thread count: the index range is cut into fixed blocks of kSumBlock entries
// (fixed by the size alone), each block is summed by one thread in a fixed order (four running
// sums over the entries i = 0, 1, 2, 3 mod 4, then (s0 + s1) + (s2 + s3), then the tail), and the
// block sums are added in block order by the calling thread. So the same inputs give the same
// bits on 1, 2 or 64 threads, and on a run that resumes on another thread count.
//
//     BlockedSum sums;
//     const double pq = sums.reduce(size, [&](std::size_t lo, std::size_t hi) {
//       return block_dot(p, q, lo, hi);
//     });
//
// reduce() runs its blocks in one parallel region (schedule(static): the same blocks on the same
// thread from call to call, for the caches); the block function may also write the entries of
// its block (a fused update and reduction), never those of another block.
//
// Thread safety: one reduce() at a time per object (the block sums are scratch storage).
#pragma once

#include <cstddef>
#include <vector>

namespace magbrush {

// Entries per block: a multiple of 4 (the running sums' period), about 16 kB of doubles.
inline constexpr std::size_t kSumBlock = 2048;

// sum_i x[i] y[i] over [lo, hi) in the fixed order of the header comment.
inline double block_dot(const double* x, const double* y, std::size_t lo, std::size_t hi) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  std::size_t i = lo;
  for (; i + 4 <= hi; i += 4) {
    s0 += x[i] * y[i];
    s1 += x[i + 1] * y[i + 1];
    s2 += x[i + 2] * y[i + 2];
    s3 += x[i + 3] * y[i + 3];
  }
  double s = (s0 + s1) + (s2 + s3);
  for (; i < hi; ++i) s += x[i] * y[i];
  return s;
}

class BlockedSum {
 public:
  // sum over the blocks b of block_fn(lo_b, hi_b), added in block order; 0 for size 0.
  template <class BlockFn>
  double reduce(std::size_t size, BlockFn&& block_fn) {
    prepare(size);
    double s = 0.0;
#pragma omp parallel
    {
      unsigned turn = 0;
      const double t = in_region(turn, block_fn);
#pragma omp master
      s = t;
    }
    return s;
  }

  // Two sums in one pass: block_fn(lo, hi, a, b) sets the block's two sums a and b.
  template <class BlockFn>
  void reduce2(std::size_t size, BlockFn&& block_fn, double& sum_a, double& sum_b) {
    const std::size_t blocks = (size + kSumBlock - 1) / kSumBlock;
    partial_.resize(2 * blocks);
    double* partial = partial_.data();
#pragma omp parallel for schedule(static)
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::size_t lo = b * kSumBlock;
      const std::size_t hi = lo + kSumBlock < size ? lo + kSumBlock : size;
      block_fn(lo, hi, partial[2 * b], partial[2 * b + 1]);
    }
    sum_a = sum_b = 0.0;
    for (std::size_t b = 0; b < blocks; ++b) {
      sum_a += partial[2 * b];
      sum_b += partial[2 * b + 1];
    }
  }

  // For use inside a parallel region, where every thread of the team calls the same sequence
  // of in_region() calls: prepare(size) first, outside the region. Each call shares the blocks
  // by `omp for` (its barrier at the end), then every thread adds the block sums in block order
  // and returns the same total (so every thread takes the same branch after it). `turn` counts
  // the calls on each thread (a variable private to the thread, 0 at the region's start): the
  // calls alternate between two arrays of block sums, so a call's writes never meet a slower
  // thread still adding the previous call's sums (every thread added the sums of the call
  // before that one before it reached the previous call's barrier).
  void prepare(std::size_t size) {
    blocks_ = (size + kSumBlock - 1) / kSumBlock;
    size_ = size;
    partial_.resize(2 * blocks_);
  }
  template <class BlockFn>
  double in_region(unsigned& turn, BlockFn&& block_fn) {
    double* partial = partial_.data() + (turn++ & 1u) * blocks_;
#pragma omp for schedule(static)
    for (std::size_t b = 0; b < blocks_; ++b) {
      const std::size_t lo = b * kSumBlock;
      const std::size_t hi = lo + kSumBlock < size_ ? lo + kSumBlock : size_;
      partial[b] = block_fn(lo, hi);
    }
    double s = 0.0;
    for (std::size_t b = 0; b < blocks_; ++b) s += partial[b];
    return s;
  }

 private:
  std::vector<double> partial_;
  std::size_t blocks_ = 0, size_ = 0;
};

}  // namespace magbrush
