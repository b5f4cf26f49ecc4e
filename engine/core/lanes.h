// Lanes<T>: the arithmetic a kernel written once on a lane type T needs, for T = double (one
// pair at a time, the baseline build) and, on x86-64 GCC builds for the baseline, T = D4 (four
// doubles, the AVX2 kernels chosen at run time). Every lane does exactly the operations, in
// exactly the order, of the scalar code, and AVX2 without fused multiply-adds rounds each one
// as SSE2 does, so a kernel's results do not depend on the CPU it ran on.
//
// The 4-lane type: core/lanes_avx2.h. Users: the contact pair pass (forces/particle_contacts.cc)
// and the dipole forces between solves (magnetics/dipole_coupling.cc).
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>

namespace magbrush {

// Process-wide: run the baseline kernels even where the CPU has AVX2 (tests and benchmarks;
// both builds give the same bits). set_pair_kernel() of forces/particle_contacts.h sets it.
inline std::atomic<bool> g_baseline_kernels_only{false};

template <class T>
struct Lanes;

template <>
struct Lanes<double> {
  static double splat(double x) { return x; }
  static double sqrt(double x) { return std::sqrt(x); }
  static double abs(double x) { return std::abs(x); }
  static double min(double a, double b) { return std::min(a, b); }  // b < a ? b : a
  static double max(double a, double b) { return std::max(a, b); }  // a < b ? b : a
  static double select(bool m, double a, double b) { return m ? a : b; }
};

}  // namespace magbrush

// The AVX2 kernels exist on x86-64 GCC builds whose baseline lacks AVX2 (they are then picked
// at run time by use_avx2_kernels()); on a build for AVX2 itself the baseline kernels are
// already AVX2. Their lane type and loads: core/lanes_avx2.h.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__AVX2__)
#define MAGBRUSH_AVX2_KERNELS 1
#endif

namespace magbrush {

// Whether the AVX2 kernels run: built, the CPU has AVX2, and not switched off.
inline bool use_avx2_kernels() {
#if defined(MAGBRUSH_AVX2_KERNELS)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2 && !g_baseline_kernels_only.load(std::memory_order_relaxed);
#else
  return false;
#endif
}

}  // namespace magbrush
