// Lanes<D4>: four doubles in one AVX2 register, for the kernels of core/lanes.h compiled for
// AVX2 (functions with __attribute__((target("avx2")))), and the loads they share. Include it
// only from the .cc files that hold such kernels, after
//   #pragma GCC diagnostic ignored "-Wpsabi"
// (a 32-byte vector passed by value outside AVX2 code changes the ABI; these helpers are
// always inlined into AVX2 functions, so no such call exists).
#pragma once

#include "core/lanes.h"

#if defined(MAGBRUSH_AVX2_KERNELS)
#include <immintrin.h>

namespace magbrush {

// Four doubles as a generic GCC vector: the operators and selects below need no target
// option, so code on it can be inlined into a function compiled for AVX2.
using D4 = double __attribute__((vector_size(32)));
using I4 = std::int64_t __attribute__((vector_size(32)));

template <>
struct Lanes<D4> {
  [[gnu::always_inline]] static D4 splat(double x) { return D4{x, x, x, x}; }
  // Correctly rounded per lane, as std::sqrt (vsqrtpd once inlined).
  [[gnu::always_inline]] static D4 sqrt(D4 x) {
    return D4{__builtin_sqrt(x[0]), __builtin_sqrt(x[1]), __builtin_sqrt(x[2]),
              __builtin_sqrt(x[3])};
  }
  [[gnu::always_inline]] static D4 abs(D4 x) {
    constexpr std::int64_t kNoSign = 0x7fffffffffffffff;
    return reinterpret_cast<D4>(reinterpret_cast<I4>(x) & I4{kNoSign, kNoSign, kNoSign, kNoSign});
  }
  [[gnu::always_inline]] static D4 select(I4 m, D4 a, D4 b) { return m ? a : b; }
  [[gnu::always_inline]] static D4 min(D4 a, D4 b) { return select(b < a, b, a); }  // std::min
  [[gnu::always_inline]] static D4 max(D4 a, D4 b) { return select(a < b, b, a); }  // std::max
};

// Columns c0..c3 of the 4 x 4 matrix whose rows are r0..r3.
__attribute__((target("avx2"), always_inline)) inline void transpose4(__m256d r0, __m256d r1,
                                                                      __m256d r2, __m256d r3,
                                                                      __m256d& c0, __m256d& c1,
                                                                      __m256d& c2, __m256d& c3) {
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
  c0 = _mm256_permute2f128_pd(t0, t2, 0x20);
  c1 = _mm256_permute2f128_pd(t1, t3, 0x20);
  c2 = _mm256_permute2f128_pd(t0, t2, 0x31);
  c3 = _mm256_permute2f128_pd(t1, t3, 0x31);
}

// x, y, z of four 3-vectors stored as 3 doubles each at base + 3 a, ... (masked loads: the
// fourth double may lie past the array).
__attribute__((target("avx2"), always_inline)) inline void load_vec3x4(
    const double* base, std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d,
    __m256d& x, __m256d& y, __m256d& z) {
  const __m256i mask = _mm256_set_epi64x(0, -1, -1, -1);
  __m256d unused;
  transpose4(_mm256_maskload_pd(base + 3 * std::size_t{a}, mask),
             _mm256_maskload_pd(base + 3 * std::size_t{b}, mask),
             _mm256_maskload_pd(base + 3 * std::size_t{c}, mask),
             _mm256_maskload_pd(base + 3 * std::size_t{d}, mask), x, y, z, unused);
}

}  // namespace magbrush
#endif
