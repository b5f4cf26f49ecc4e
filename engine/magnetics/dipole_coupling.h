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
// each pair adds K_ij x_j to row i and K_ij x_i to row j, rows split into fixed partitions of
// about equal pair counts, one scatter buffer per partition, summed in partition order: the
// result is bit-identical for a fixed thread count. The row kernels (the geometry of build(),
// the products, the forces at the solve and between solves) are written once on a lane type
// (core/lanes.h) and compiled for the x86-64 baseline and for AVX2, picked at run time: on
// AVX2 four pairs per iteration, the partners' positions, unknowns or moments loaded whole and
// transposed into lanes, the results added to the sums in pair order; the same bits on either
// build.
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
#include "magnetics/external_field.h"
#include "neighbors/neighbor_list.h"
#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

// Rows of a half list split into contiguous ranges of about equal estimated cost (listed slots
// plus kRowCostSlots per row; 0: equal slot counts, measured no worse in docs/performance.md,
// "Two threads, fewer fork/joins"), and one Vec3 scatter buffer per range, used (zeroed and
// summed) only over [lo, hi): its rows and their partners. for_each_pair_scatter() uses it.
//
// Why this is not the contact pass's loop (forces/particle_contacts.cc: rows owned per thread,
// contributions to a later thread's particles deferred and added by it after a barrier, no
// per-thread buffers): one template for both was built and measured. The contacts kept their
// speed (620 against 624 instructions per particle-step), but the dipole products and forces
// took 5.5 % more instructions per carrier-step (7.7 % with a test per partner; the products
// +8.6 %, the forces +10 %): the owner test and the deferral cost more per pair than the zeroing
// and the summing pass over the buffers here cost per particle (docs/performance.md).
class RowPartition {
 public:
  static constexpr double kRowCostSlots = 0.0;

  // Splits the rows of `offsets` (n + 1 row starts into `neighbors`) into `parts` ranges.
  void reset(const std::vector<std::uint32_t>& offsets, const std::vector<std::uint32_t>& neighbors,
             int parts);
  // As reset(), unless the last reset() was for the same rows (the same vectors at `version`,
  // the same size) and part count.
  void reset_if_changed(const std::vector<std::uint32_t>& offsets,
                        const std::vector<std::uint32_t>& neighbors, std::int64_t version,
                        int parts);
  int parts() const { return static_cast<int>(begin_.size()) - 1; }
  std::uint32_t begin(int part) const { return begin_[part]; }
  std::uint32_t end(int part) const { return begin_[part + 1]; }
  // The particles range `part` writes: its rows and their partners, [lo, hi).
  std::uint32_t lo(int part) const { return lo_[part]; }
  std::uint32_t hi(int part) const { return hi_[part]; }
  std::vector<Vec3>& buffer(int part) { return buffers_[part]; }
  const std::vector<Vec3>& buffer(int part) const { return buffers_[part]; }

 private:
  std::vector<std::uint32_t> begin_, lo_, hi_;
  std::vector<std::vector<Vec3>> buffers_;
  const void* rows_ = nullptr;  // what reset_if_changed() last saw
  std::int64_t version_ = -1;
  std::size_t slots_ = 0;
};

// Runs row_fn(i, acc) for every row i, where acc is the buffer of i's range (indexed by
// particle) to which row_fn adds the contributions of i's pairs to both ends; then
// finish(k, s) for every particle k, s the sum over ranges, in range order, of their buffers
// at k (finish stores it, or uses it at once: the step after the sum needs no loop of its own).
// One parallel region: the ranges, a barrier, the sums split over the threads; the result
// depends on the range count, not on the threads that ran it (a range that never writes k adds
// nothing: s starts at +0 and so is never -0, and s + 0 = s).
template <class RowFn, class FinishFn>
void for_each_pair_scatter(RowPartition& part, std::size_t n, RowFn&& row_fn, FinishFn&& finish) {
  const int parts = part.parts();
#pragma omp parallel
  {
    const int team = omp_get_num_threads();
    for (int q = omp_get_thread_num(); q < parts; q += team) {
      std::vector<Vec3>& acc = part.buffer(q);
      for (std::size_t k = part.lo(q); k < part.hi(q); ++k) acc[k].setZero();
      for (std::uint32_t i = part.begin(q); i < part.end(q); ++i) row_fn(i, acc);
    }
#pragma omp barrier
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      Vec3 s = Vec3::Zero();
      for (int q = 0; q < parts; ++q) {
        if (part.lo(q) <= k && k < part.hi(q)) s += part.buffer(q)[k];
      }
      finish(k, s);
    }
  }
}

// Rows of pairs in the layout of a NeighborList (row i's partners at neighbors[offsets[i] ..
// offsets[i + 1]), ascending, n + 1 offsets): a list itself, or a subset of its slots kept in
// order by a caller (InducedDipoleModel's near and far pairs). RowPartition relies on the order.
// `version` changes whenever the rows do (a list's version(): its builds and patches); the vectors
// must outlive every use of the coupling built from them.
struct PairRows {
  const std::vector<std::uint32_t>* offsets;
  const std::vector<std::uint32_t>* neighbors;
  std::int64_t version;
  static PairRows of(const NeighborList& list) {
    return {&list.offsets(), &list.neighbors(), list.version()};
  }
};

// The total magnetic force of eq. (9), added by the force loops below as each particle's sum s
// of pair forces is formed (so that the external part needs no loop of its own):
//     force[k] += G_k m_k + s,   or   force[k] += G_k m_k + (s + extra[k]) when extra is set,
// G_k = field[k].grad_B_T_per_m the external field's gradient, m_k the moments the forces are
// computed for, extra a sum held from an earlier step (InducedDipoleModel's far-far pairs).
struct ForceAdd {
  Vec3* force;
  const FieldSample* field;
  const Vec3* extra = nullptr;
};

class DipoleCoupling {
 public:
  // Builds K for the current positions. `list` must be up to date for p and list a superset
  // of the pairs within cutoff_scale (r_i + r_j). beta in [0, 1).
  void build(const ParticleStore& p, const Box& box, const NeighborList& list, double beta,
             double cutoff_scale) {
    build(p, box, PairRows::of(list), beta, cutoff_scale);
  }
  // The same over the pairs of `rows` only (rows of the list, or a subset of their slots).
  void build(const ParticleStore& p, const Box& box, const PairRows& rows, double beta,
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
  // With `add`, also adds the total force to add->force (ForceAdd).
  void pair_forces(const std::vector<Vec3>& m, std::vector<Vec3>& out,
                   const ForceAdd* add = nullptr) const;
  // pair_forces_at() at the positions of the last build(), over the rows it was built from (the
  // same rows, version and thread count): the stored geometry, with the overlapping pairs at
  // their true distance, so pair_forces_at()'s forces bit for bit without recomputing the
  // geometry (the forces right after a solve).
  void pair_forces_at_build(const std::vector<Vec3>& m, std::vector<Vec3>& out,
                            const ForceAdd* add = nullptr) const;
  // The same at the current positions of p (between solves, when the moments are frozen and
  // the particles have moved since the last build): pairs of `list` (up to date for p) within
  // cutoff_scale (r_i + r_j), their geometry computed block by block and used at once, not
  // stored; the last build() is left as it was. Unlike build(), overlapping pairs are taken at
  // their true distance (the force of dipole_pair_force_N, bit for bit).
  // With `add`, also adds the total force to add->force (ForceAdd).
  void pair_forces_at(const ParticleStore& p, const Box& box, const NeighborList& list,
                      double cutoff_scale, const std::vector<Vec3>& m, std::vector<Vec3>& out,
                      const ForceAdd* add = nullptr) {
    pair_forces_at(p, box, PairRows::of(list), cutoff_scale, m, out, add);
  }
  // The same over the pairs of `rows` only.
  void pair_forces_at(const ParticleStore& p, const Box& box, const PairRows& rows,
                      double cutoff_scale, const std::vector<Vec3>& m, std::vector<Vec3>& out,
                      const ForceAdd* add = nullptr);

  // The largest set of particles connected through pairs within the cutoff.
  std::size_t largest_cluster() const;

  // S as an assembled sparse matrix (3 size() square, row-major), for comparison with the
  // matrix-free apply().
  Eigen::SparseMatrix<double, Eigen::RowMajor> assemble() const;

 private:
  // pair_forces() with 1 / r from `inv_r` (inv_r_ or inv_r_true_).
  void stored_pair_forces(const double* inv_r, const std::vector<Vec3>& m, std::vector<Vec3>& out,
                          const ForceAdd* add) const;
  template <bool kApply>
  void build_impl(const ParticleStore& p, const Box& box, const PairRows& rows, double cutoff_scale,
                  const double* x, double* y);

  const std::uint32_t* offsets_ = nullptr;  // the list's row starts, valid until it rebuilds
  std::vector<std::uint32_t> row_end_;      // row i's coupled pairs: [offsets_[i], row_end_[i])
  // Per coupled pair, as separate arrays (structure of arrays: the pair loops vectorise):
  std::vector<std::uint32_t> col_;    // j
  std::vector<double> nx_, ny_, nz_;  // n, the unit vector from j to i
  std::vector<double> inv_r_;         // 1 / max(r, r_i + r_j), 1/m
  std::vector<double> inv_r_true_;    // 1 / r, 1/m (pair_forces_at_build())
  double beta_ = 0.0;
  std::vector<double> scale_;
  std::size_t coupled_pairs_ = 0;
  mutable RowPartition partition_;
  RowPartition force_partition_;  // pair_forces_at(): of the list's rows
  mutable std::int64_t applications_ = 0;
};

}  // namespace magbrush
