#include "magnetics/dipole_coupling.h"

#include <algorithm>
#include <cmath>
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

void DipoleCoupling::build(const ParticleStore& p, const Box& box, const NeighborList& list,
                           double beta, double cutoff_scale) {
  const std::size_t n = p.size();
  beta_ = beta;
  scale_.resize(n);
  for (std::size_t i = 0; i < n; ++i) scale_[i] = p.radius[i] * std::sqrt(p.radius[i]);
  offsets_ = list.offsets().data();
  pair_.resize(list.num_pairs());
  col_.resize(list.num_pairs());
  row_end_.resize(n);
  const std::uint32_t* listed = list.neighbors().data();
  std::size_t coupled = 0;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : coupled)
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& xi = p.position[i];
    const double ri = p.radius[i];
    // The pairs within the cutoff are packed at the front of the row's slots.
    std::uint32_t k = offsets_[i];
    for (std::uint32_t s = offsets_[i]; s < offsets_[i + 1]; ++s) {
      const std::uint32_t j = listed[s];
      Vec3 d = xi - p.position[j];
      box.minimum_image(d);
      const double r2 = d.squaredNorm();
      const double cut = cutoff_scale * (ri + p.radius[j]);
      if (r2 >= cut * cut) continue;  // in the skin
      const double r = std::sqrt(r2);
      const double inv_r = 1.0 / r;
      // Overlapping beads couple as if touching: point dipoles closer than r_i + r_j would
      // amplify each other and attract (1/r^4) without bound, faster than the contact repels,
      // and crush the pair (seen in the nip scene). Touching and separated pairs are unchanged.
      const double inv_r_coupling = 1.0 / std::max(r, ri + p.radius[j]);
      pair_[k] = PairGeometry{d.x() * inv_r, d.y() * inv_r, d.z() * inv_r, inv_r_coupling};
      col_[k] = j;
      ++k;
    }
    row_end_[i] = k;
    coupled += k - offsets_[i];
  }
  coupled_pairs_ = coupled;
  applications_ = 0;
  partition_.reset(list.offsets(), omp_get_max_threads());
  sum_.resize(n);
}

void DipoleCoupling::apply(const double* x, double* y) const {
  const std::size_t n = size();
  ++applications_;
  const double* s = scale_.data();
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2];
    const double bsi = beta_ * s[i];
    double a0 = 0.0, a1 = 0.0, a2 = 0.0;
    for (std::uint32_t k = offsets_[i]; k < row_end_[i]; ++k) {
      const std::uint32_t j = col_[k];
      const PairGeometry& g = pair_[k];
      // K_ij v = c (3 n (n . v) - v), c = beta s_i s_j / r^3
      const double c = bsi * s[j] * (g.inv_r * g.inv_r * g.inv_r);
      const double xj0 = x[3 * j], xj1 = x[3 * j + 1], xj2 = x[3 * j + 2];
      const double pj = 3.0 * c * (g.nx * xj0 + g.ny * xj1 + g.nz * xj2);
      a0 += pj * g.nx - c * xj0;
      a1 += pj * g.ny - c * xj1;
      a2 += pj * g.nz - c * xj2;
      const double pi = 3.0 * c * (g.nx * xi0 + g.ny * xi1 + g.nz * xi2);
      Vec3& aj = acc[j];
      aj.x() += pi * g.nx - c * xi0;
      aj.y() += pi * g.ny - c * xi1;
      aj.z() += pi * g.nz - c * xi2;
    }
    acc[i] += Vec3(a0, a1, a2);
  };
  for_each_pair_scatter(partition_, n, row, sum_.data());
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) y[3 * k + c] = x[3 * k + c] - sum_[k][c];
  }
}

void DipoleCoupling::pair_forces(const std::vector<Vec3>& m, std::vector<Vec3>& out) const {
  const std::size_t n = size();
  out.resize(n);
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    const Vec3& mi = m[i];
    Vec3 fi = Vec3::Zero();
    for (std::uint32_t k = offsets_[i]; k < row_end_[i]; ++k) {
      const PairGeometry& g = pair_[k];
      const std::uint32_t j = col_[k];
      const Vec3& mj = m[j];
      // dipole_pair.h: F_ij = (3 k / r^4)
      //   [(m_i.n) m_j + (m_j.n) m_i + (m_i.m_j - 5 (m_i.n)(m_j.n)) n]
      const Vec3 nv(g.nx, g.ny, g.nz);
      const double mi_n = mi.dot(nv);
      const double mj_n = mj.dot(nv);
      const double ir2 = g.inv_r * g.inv_r;
      const double pre = 3.0 * kMu0Over4Pi * ir2 * ir2;
      const Vec3 f = pre * (mi_n * mj + mj_n * mi + (mi.dot(mj) - 5.0 * (mi_n * mj_n)) * nv);
      fi += f;
      acc[j] -= f;
    }
    acc[i] += fi;
  };
  for_each_pair_scatter(partition_, n, row, out.data());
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
      const PairGeometry& g = pair_[s];
      const std::size_t j = col_[s];
      const double c = beta_ * scale_[i] * scale_[j] * g.inv_r * g.inv_r * g.inv_r;
      const Vec3 nv(g.nx, g.ny, g.nz);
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
