// DipoleCoupling: the linear system for self-consistent induced moments at fixed positions,
// in symmetric form, applied matrix-free from per-pair tensors.
//
// eq. (12) with the mutual fields of eqs (10)-(11) reads, with beta = (mu_r - 1)/(mu_r + 2)
// and T_ij the dipole tensor of dipole_pair.h,
//     m_i = m0_i + beta r_i^3 sum_j T_ij m_j,      m0_i = (4 pi / mu_0) beta r_i^3 B_ext(x_i),
// i.e. (I - beta D T) m = m0 with D = diag(r_i^3). D T is not symmetric for unequal radii, so we
// solve for the scaled moments y_i = m_i / s_i, s_i = r_i^{3/2}:
//     S y = b,   S = I - K,   K_ij = beta s_i s_j T_ij,   b_i = m0_i / s_i,
// where K is symmetric (T_ij = T_ji and each 3x3 block is symmetric), so conjugate gradients
// apply whenever S is positive definite (true for non-overlapping spheres in every
// arrangement we tested; the solver falls back to BiCGSTAB otherwise). The residual measured
// everywhere is |b - S y| / |b| (the D^{-1/2}-weighted moment residual), in which the
// fixed-point iteration y <- y + omega (b - S y) is monotone exactly when it converges.
//
// Pairs enter when |x_i - x_j| < cutoff_scale (r_i + r_j) (minimum image on periodic axes),
// taken from a NeighborList whose listing radius covers that cutoff.
//
// Storage: per pair within the cutoff j, the unit vector n = r_ij / r and 1 / r, in separate
// arrays, packed at the front of row i's slots of the list (listed pairs beyond the cutoff, in
// the skin, are left out by a cutoff test without branches, so a larger skin costs little);
// K_ij x = c (3 n (n . x) - x), c = beta s_i s_j / r^3. The same geometry gives the pair forces
// at the positions of the solve without another square root. apply() runs the half list once:
// each pair adds K_ij x_j to row i and K_ij x_i to row j, on the parallel pair loop of
// neighbors/pair_loop.h (rows owned per thread: bit-identical for a fixed thread count). build()
// works on blocks of a row's slots: distances and the cutoff test in one loop, then the square
// roots and divisions of the block's coupled pairs in another that vectorises (two pairs per SSE2
// instruction).
//
// Thread safety: apply() is const but uses internal scratch buffers: one call at a time.
#pragma once

#include <omp.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec.h"
#include "neighbors/neighbor_list.h"
#include "neighbors/pair_loop.h"
#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

// One contribution v to particle j, deferred by the pair loop to j's thread.
struct Vec3Contribution {
  std::uint32_t j;
  Vec3 v;
};

// What a row adds to: out[k] directly when the running thread owns k (k < stop), else deferred
// to k's thread.
class Vec3Scatter {
 public:
  Vec3Scatter(Vec3* out, std::size_t stop, std::vector<Vec3Contribution>& deferred)
      : out_(out), stop_(stop), deferred_(deferred) {}
  // Adds v to the row's own particle i (always owned).
  void add_own(std::uint32_t i, const Vec3& v) { out_[i] += v; }
  // For the pairs q in [k0, k1) of a row, partners col[q] ascending (as in NeighborList), adds
  // pair(q) to particle col[q] in pair order. The partners owned by later threads are a suffix
  // of the row, so the loop over the others has no test.
  template <class PairFn>
  [[gnu::always_inline]] void add_pairs(const std::uint32_t* col, std::uint32_t k0,
                                        std::uint32_t k1, PairFn&& pair) {
    std::uint32_t owned = k1;
    while (owned > k0 && col[owned - 1] >= stop_) --owned;
    Vec3* out = out_;
    for (std::uint32_t q = k0; q < owned; ++q) out[col[q]] += pair(q);
    for (std::uint32_t q = owned; q < k1; ++q) deferred_.push_back({col[q], pair(q)});
  }

 private:
  Vec3* out_;
  std::size_t stop_;
  std::vector<Vec3Contribution>& deferred_;
};

// out[k] = the sum of what row_fn(i, acc) adds for every row i, with acc a Vec3Scatter, over the
// threads of `loop` (neighbors/pair_loop.h: bit-identical for a fixed thread count).
template <class RowFn>
void scatter_rows(PairLoop<Vec3Contribution>& loop, Vec3* out, RowFn&& row_fn) {
  auto rows = [&](int, std::size_t begin, std::size_t end,
                  std::vector<Vec3Contribution>& deferred) {
    for (std::size_t k = begin; k < end; ++k) out[k].setZero();
    Vec3Scatter acc(out, end, deferred);
    for (std::size_t i = begin; i < end; ++i) row_fn(static_cast<std::uint32_t>(i), acc);
  };
  loop.run(rows, [&](const Vec3Contribution& c) { out[c.j] += c.v; });
}

class DipoleCoupling {
 public:
  // Builds K for the current positions. `list` must be up to date for p and list a superset
  // of the pairs within cutoff_scale (r_i + r_j). beta in [0, 1).
  void build(const ParticleStore& p, const Box& box, const NeighborList& list, double beta,
             double cutoff_scale);
  // The same, and y = S x (as apply(x, y), bit for bit) in the same sweep over the pairs, so the
  // first product of a solve costs no extra pass over the pair storage. x and y hold 3 p.size()
  // doubles and must not alias. Counts as one application.
  void build_and_apply(const ParticleStore& p, const Box& box, const NeighborList& list,
                       double beta, double cutoff_scale, const double* x, double* y);

  std::size_t size() const { return scale_.size(); }  // particles; the system has 3 size()
  // s_i = r_i^{3/2}, m^{3/2}: m_i = s_i y_i.
  const std::vector<double>& scale() const { return scale_; }
  std::size_t coupled_pairs() const { return coupled_pairs_; }

  // y = S x = x - K x; x and y hold 3 size() doubles and must not alias.
  void apply(const double* x, double* y) const;
  // Calls of apply() since the last build().
  std::int64_t applications() const { return applications_; }

  // out_i = sum_j F_ij over the pairs within the cutoff, F_ij the exact point-dipole force of
  // dipole_pair.h for the moments m (A m^2), at the positions of the last build().
  void pair_forces(const std::vector<Vec3>& m, std::vector<Vec3>& out) const;

  // The largest set of particles connected through pairs within the cutoff.
  std::size_t largest_cluster() const;

  // S as an assembled sparse matrix (3 size() square, row-major), for comparison with the
  // matrix-free apply().
  Eigen::SparseMatrix<double, Eigen::RowMajor> assemble() const;

 private:
  template <bool kApply>
  void build_impl(const ParticleStore& p, const Box& box, const NeighborList& list,
                  double cutoff_scale, const double* x, double* y);
  // Adds the part of K x from row i's coupled pairs k in [k0, k1): K_ij x_j to acc[i] and
  // K_ij x_i to acc[j].
  void row_product(std::uint32_t i, std::uint32_t k0, std::uint32_t k1, const double* x,
                   Vec3Scatter& acc) const;
  // y = x - sum_, the last step of a product.
  void finish_product(const double* x, double* y) const;

  const std::uint32_t* offsets_ = nullptr;  // the list's row starts, valid until it rebuilds
  std::vector<std::uint32_t> row_end_;      // row i's coupled pairs: [offsets_[i], row_end_[i])
  // Per coupled pair, as separate arrays (structure of arrays: the pair loops vectorise):
  std::vector<std::uint32_t> col_;    // j
  std::vector<double> nx_, ny_, nz_;  // n, the unit vector from j to i
  std::vector<double> inv_r_;         // 1 / max(r, r_i + r_j), 1/m
  double beta_ = 0.0;
  std::vector<double> scale_;
  std::size_t coupled_pairs_ = 0;
  mutable PairLoop<Vec3Contribution> loop_;
  mutable std::vector<Vec3> sum_;
  mutable std::int64_t applications_ = 0;
};

}  // namespace magbrush
