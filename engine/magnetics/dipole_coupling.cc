#include "magnetics/dipole_coupling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "magnetics/dipole_pair.h"

namespace magbrush {

void RowPartition::reset(const std::vector<std::uint32_t>& offsets, int parts) {
  const std::size_t n = offsets.empty() ? 0 : offsets.size() - 1;
  parts = std::max(1, parts);
  const double total = n == 0 ? 0.0 : static_cast<double>(offsets[n]);
  begin_.assign(parts + 1, 0);
  for (int q = 1; q < parts; ++q) {
    const auto target = static_cast<std::uint32_t>(total * q / parts);
    const auto it = std::lower_bound(offsets.begin(), offsets.begin() + n, target);
    begin_[q] = static_cast<std::uint32_t>(it - offsets.begin());
  }
  begin_[parts] = static_cast<std::uint32_t>(n);
  for (int q = 1; q <= parts; ++q) begin_[q] = std::max(begin_[q], begin_[q - 1]);
  buffers_.resize(parts);
  for (auto& b : buffers_) b.resize(n);
}

namespace {

// Pairs per block of the pair loops: their per-pair results sit in buffers on the stack.
constexpr std::uint32_t kBlock = 64;

// What the geometry of a row's pairs is computed from.
struct PairInput {
  const std::uint32_t* listed;  // the list's neighbours
  const Vec3* pos;
  const double* rad;
  double period[3], half[3];  // minimum image: the period, and half of it (inf on open axes)
  double cutoff_scale;

  PairInput(const ParticleStore& p, const Box& box, const NeighborList& list, double scale)
      : listed(list.neighbors().data()),
        pos(p.position.data()),
        rad(p.radius.data()),
        cutoff_scale(scale) {
    for (int a = 0; a < 3; ++a) {
      period[a] = box.periodic[a] ? box.hi[a] - box.lo[a] : 0.0;
      half[a] = box.periodic[a] ? 0.5 * period[a] : std::numeric_limits<double>::infinity();
    }
  }
};

// Per coupled pair: j, n = r_ij / r and 1 / r, as separate arrays; read through PairView.
struct PairView {
  const std::uint32_t* col;
  const double *nx, *ny, *nz, *inv_r;
};
struct PairGeometry {
  std::uint32_t* col;
  double *nx, *ny, *nz, *inv_r;
  operator PairView() const { return {col, nx, ny, nz, inv_r}; }
};

// The geometry of row i's pairs within the cutoff among the listed slots [b0, b1) (at most
// kBlock), written at the front of `out`; returns their count. Distances and the cutoff test
// without branches in one loop (minimum image as Box::minimum_image: subtract the period when
// d > half of it, add it when d < -half), then the square roots and divisions of the coupled
// pairs in a loop that vectorises. kClampOverlap: overlapping pairs get 1 / (r_i + r_j).
template <bool kClampOverlap>
inline std::uint32_t block_geometry(const PairInput& in, std::uint32_t i, std::uint32_t b0,
                                    std::uint32_t b1, const PairGeometry& out) {
  const double xi[3] = {in.pos[i].x(), in.pos[i].y(), in.pos[i].z()};
  const double ri = in.rad[i];
  double dx[kBlock], dy[kBlock], dz[kBlock], r2[kBlock], touch[kBlock];
  std::uint32_t m = 0;
  bool overlap = false;
  for (std::uint32_t slot = b0; slot < b1; ++slot) {
    const std::uint32_t j = in.listed[slot];
    double d[3];
    for (int a = 0; a < 3; ++a) {
      double da = xi[a] - in.pos[j][a];
      da -= da > in.half[a] ? in.period[a] : 0.0;
      da += da < -in.half[a] ? in.period[a] : 0.0;
      d[a] = da;
    }
    const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    const double t = ri + in.rad[j];
    const double cut = in.cutoff_scale * t;
    dx[m] = d[0];
    dy[m] = d[1];
    dz[m] = d[2];
    r2[m] = dd;
    touch[m] = t;
    out.col[m] = j;
    overlap |= dd < t * t;
    m += dd < cut * cut ? 1 : 0;  // else in the skin: overwritten by the next slot
  }
  for (std::uint32_t q = 0; q < m; ++q) {
    const double inv_r = 1.0 / std::sqrt(r2[q]);
    out.nx[q] = dx[q] * inv_r;
    out.ny[q] = dy[q] * inv_r;
    out.nz[q] = dz[q] * inv_r;
    out.inv_r[q] = inv_r;
  }
  // Overlapping beads couple as if touching: point dipoles closer than r_i + r_j would amplify
  // each other and attract (1/r^4) without bound, faster than the contact repels, and crush
  // the pair (seen in the nip scene). Touching and separated pairs are unchanged.
  if (kClampOverlap && overlap) {
    for (std::uint32_t q = 0; q < m; ++q) {
      if (r2[q] < touch[q] * touch[q]) out.inv_r[q] = 1.0 / touch[q];
    }
  }
  return m;
}

// The mutual part of eq. (9) for pairs q in [0, count) of row i (geometry g, moments m):
// F_ij added to f (row i's running sum, in pair order) and subtracted from acc[j].
// dipole_pair.h: F_ij = (3 k / r^4) [(m_i.n) m_j + (m_j.n) m_i + (m_i.m_j - 5 (m_i.n)(m_j.n)) n]
// (the same operations in the same order as dipole_pair_force_N, so the same bits).
inline void add_pair_forces(const Vec3& mi, const PairView& g, std::uint32_t count, const Vec3* m,
                            double f[3], Vec3* acc) {
  const double mi0 = mi.x(), mi1 = mi.y(), mi2 = mi.z();
  double f0 = f[0], f1 = f[1], f2 = f[2];
  for (std::uint32_t q = 0; q < count; ++q) {
    const std::uint32_t j = g.col[q];
    const double nx = g.nx[q], ny = g.ny[q], nz = g.nz[q], ir = g.inv_r[q];
    const double mj0 = m[j].x(), mj1 = m[j].y(), mj2 = m[j].z();
    const double mi_n = mi0 * nx + mi1 * ny + mi2 * nz;
    const double mj_n = mj0 * nx + mj1 * ny + mj2 * nz;
    const double mi_mj = mi0 * mj0 + mi1 * mj1 + mi2 * mj2;
    const double ir2 = ir * ir;
    const double pre = 3.0 * kMu0Over4Pi * ir2 * ir2;
    const double along = mi_mj - 5.0 * (mi_n * mj_n);
    const double g0 = pre * (mi_n * mj0 + mj_n * mi0 + along * nx);
    const double g1 = pre * (mi_n * mj1 + mj_n * mi1 + along * ny);
    const double g2 = pre * (mi_n * mj2 + mj_n * mi2 + along * nz);
    f0 += g0;
    f1 += g1;
    f2 += g2;
    Vec3& aj = acc[j];
    aj.x() -= g0;
    aj.y() -= g1;
    aj.z() -= g2;
  }
  f[0] = f0;
  f[1] = f1;
  f[2] = f2;
}

}  // namespace

void DipoleCoupling::build(const ParticleStore& p, const Box& box, const NeighborList& list,
                           double beta, double cutoff_scale) {
  beta_ = beta;
  build_impl<false>(p, box, list, cutoff_scale, nullptr, nullptr);
}

void DipoleCoupling::build_and_apply(const ParticleStore& p, const Box& box,
                                     const NeighborList& list, double beta, double cutoff_scale,
                                     const double* x, double* y) {
  beta_ = beta;
  build_impl<true>(p, box, list, cutoff_scale, x, y);
  applications_ = 1;
}

template <bool kApply>
void DipoleCoupling::build_impl(const ParticleStore& p, const Box& box, const NeighborList& list,
                                double cutoff_scale, const double* x, double* y) {
  const std::size_t n = p.size();
  scale_.resize(n);
  for (std::size_t i = 0; i < n; ++i) scale_[i] = p.radius[i] * std::sqrt(p.radius[i]);
  offsets_ = list.offsets().data();
  const std::size_t slots = list.num_pairs();
  for (auto* v : {&nx_, &ny_, &nz_, &inv_r_}) v->resize(slots);
  col_.resize(slots);
  row_end_.resize(n);
  partition_.reset(list.offsets(), omp_get_max_threads());
  sum_.resize(n);
  const PairInput in(p, box, list, cutoff_scale);
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    // The pairs within the cutoff are packed at the front of the row's slots, a block of
    // listed slots at a time.
    std::uint32_t k = offsets_[i];
    for (std::uint32_t b0 = offsets_[i]; b0 < offsets_[i + 1]; b0 += kBlock) {
      const std::uint32_t b1 = std::min(b0 + kBlock, offsets_[i + 1]);
      const PairGeometry out{col_.data() + k, nx_.data() + k, ny_.data() + k, nz_.data() + k,
                             inv_r_.data() + k};
      k += block_geometry<true>(in, i, b0, b1, out);
    }
    row_end_[i] = k;
    if constexpr (kApply) row_product(i, offsets_[i], k, x, acc);
  };
  for_each_pair_scatter(partition_, n, row, sum_.data());  // sums zeros without kApply
  if constexpr (kApply) finish_product(x, y);
  std::size_t coupled = 0;
  for (std::size_t i = 0; i < n; ++i) coupled += row_end_[i] - offsets_[i];
  coupled_pairs_ = coupled;
  applications_ = 0;
}

void DipoleCoupling::row_product(std::uint32_t i, std::uint32_t k0, std::uint32_t k1,
                                 const double* x, std::vector<Vec3>& acc) const {
  const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2];
  const double* s = scale_.data();
  const double bsi = beta_ * s[i];
  double a0 = 0.0, a1 = 0.0, a2 = 0.0;
  for (std::uint32_t q = k0; q < k1; ++q) {
    // K_ij v = c (3 n (n . v) - v): K_ij x_j to row i, K_ij x_i to row j.
    const std::uint32_t j = col_[q];
    const double nx = nx_[q], ny = ny_[q], nz = nz_[q], ir = inv_r_[q];
    const double c = bsi * s[j] * (ir * ir * ir);  // beta s_i s_j / r^3
    const double xj0 = x[3 * j], xj1 = x[3 * j + 1], xj2 = x[3 * j + 2];
    const double pj = 3.0 * c * (nx * xj0 + ny * xj1 + nz * xj2);
    a0 += pj * nx - c * xj0;
    a1 += pj * ny - c * xj1;
    a2 += pj * nz - c * xj2;
    const double pi = 3.0 * c * (nx * xi0 + ny * xi1 + nz * xi2);
    Vec3& aj = acc[j];
    aj.x() += pi * nx - c * xi0;
    aj.y() += pi * ny - c * xi1;
    aj.z() += pi * nz - c * xi2;
  }
  acc[i] += Vec3(a0, a1, a2);
}

void DipoleCoupling::finish_product(const double* x, double* y) const {
  const std::size_t n = size();
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) y[3 * k + c] = x[3 * k + c] - sum_[k][c];
  }
}

void DipoleCoupling::apply(const double* x, double* y) const {
  const std::size_t n = size();
  ++applications_;
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    row_product(i, offsets_[i], row_end_[i], x, acc);
  };
  for_each_pair_scatter(partition_, n, row, sum_.data());
  finish_product(x, y);
}

void DipoleCoupling::pair_forces(const std::vector<Vec3>& m, std::vector<Vec3>& out) const {
  const std::size_t n = size();
  out.resize(n);
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    double f[3] = {0.0, 0.0, 0.0};
    const std::uint32_t k0 = offsets_[i];
    const PairView g{col_.data() + k0, nx_.data() + k0, ny_.data() + k0, nz_.data() + k0,
                     inv_r_.data() + k0};
    add_pair_forces(m[i], g, row_end_[i] - k0, m.data(), f, acc.data());
    acc[i] += Vec3(f[0], f[1], f[2]);
  };
  for_each_pair_scatter(partition_, n, row, out.data());
}

void DipoleCoupling::pair_forces_at(const ParticleStore& p, const Box& box,
                                    const NeighborList& list, double cutoff_scale,
                                    const std::vector<Vec3>& m, std::vector<Vec3>& out) {
  const std::size_t n = p.size();
  if (list.builds() != force_partition_builds_ || force_partition_.parts() < 1 ||
      force_partition_.end(force_partition_.parts() - 1) != n) {
    force_partition_.reset(list.offsets(), omp_get_max_threads());
    force_partition_builds_ = list.builds();
  }
  out.resize(n);
  const std::uint32_t* offsets = list.offsets().data();
  const PairInput in(p, box, list, cutoff_scale);
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    // A block's geometry in buffers on the stack, used at once and not kept.
    std::uint32_t col[kBlock];
    double nx[kBlock], ny[kBlock], nz[kBlock], ir[kBlock];
    const PairGeometry g{col, nx, ny, nz, ir};
    double f[3] = {0.0, 0.0, 0.0};
    for (std::uint32_t b0 = offsets[i]; b0 < offsets[i + 1]; b0 += kBlock) {
      const std::uint32_t b1 = std::min(b0 + kBlock, offsets[i + 1]);
      const std::uint32_t count = block_geometry<false>(in, i, b0, b1, g);
      add_pair_forces(m[i], g, count, m.data(), f, acc.data());
    }
    acc[i] += Vec3(f[0], f[1], f[2]);
  };
  for_each_pair_scatter(force_partition_, n, row, out.data());
}

std::size_t DipoleCoupling::largest_cluster() const {
  const std::size_t n = size();
  if (n == 0) return 0;
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t s = offsets_[i]; s < row_end_[i]; ++s) {
      const std::uint32_t a = find(static_cast<std::uint32_t>(i));
      const std::uint32_t b = find(col_[s]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  std::vector<std::size_t> count(n, 0);
  std::size_t best = 0;
  for (std::size_t i = 0; i < n; ++i) best = std::max(best, ++count[find(i)]);
  return best;
}

Eigen::SparseMatrix<double, Eigen::RowMajor> DipoleCoupling::assemble() const {
  const std::size_t n = size();
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(3 * n + 18 * coupled_pairs_);
  for (std::size_t k = 0; k < 3 * n; ++k) entries.emplace_back(k, k, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t s = offsets_[i]; s < row_end_[i]; ++s) {
      const std::size_t j = col_[s];
      const Vec3 nv(nx_[s], ny_[s], nz_[s]);
      const double ir = inv_r_[s];
      const double c = beta_ * scale_[i] * scale_[j] * (ir * ir * ir);
      const Mat3 k = c * (3.0 * nv * nv.transpose() - Mat3::Identity());
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          entries.emplace_back(3 * i + a, 3 * j + b, -k(a, b));
          entries.emplace_back(3 * j + a, 3 * i + b, -k(a, b));
        }
      }
    }
  }
  Eigen::SparseMatrix<double, Eigen::RowMajor> s(3 * n, 3 * n);
  s.setFromTriplets(entries.begin(), entries.end());
  return s;
}

}  // namespace magbrush
