#include "magnetics/dipole_coupling.h"

#include <algorithm>
#include <cmath>
#include <numeric>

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
  scale_.resize(n);
  for (std::size_t i = 0; i < n; ++i) scale_[i] = p.radius[i] * std::sqrt(p.radius[i]);
  offsets_ = list.offsets().data();
  neighbors_ = list.neighbors().data();
  tensor_.resize(list.num_pairs());
  coupled_.resize(list.num_pairs());
  std::size_t coupled = 0;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : coupled)
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& xi = p.position[i];
    const double ri = p.radius[i];
    for (std::uint32_t s = offsets_[i]; s < offsets_[i + 1]; ++s) {
      const std::uint32_t j = neighbors_[s];
      Vec3 d = xi - p.position[j];
      box.minimum_image(d);
      const double r2 = d.squaredNorm();
      const double cut = cutoff_scale * (ri + p.radius[j]);
      PairTensor& t = tensor_[s];
      if (r2 >= cut * cut) {
        t = PairTensor{0, 0, 0, 0, 0, 0};
        coupled_[s] = 0;
        continue;
      }
      // K_ij = beta s_i s_j (3 n n^T - I) / r^3 = c (3 d d^T / r^2 - I), c = beta s_i s_j / r^3
      const double inv_r2 = 1.0 / r2;
      const double c = beta * scale_[i] * scale_[j] * inv_r2 * std::sqrt(inv_r2);
      const double c3 = 3.0 * c * inv_r2;
      t.xx = c3 * d.x() * d.x() - c;
      t.yy = c3 * d.y() * d.y() - c;
      t.zz = c3 * d.z() * d.z() - c;
      t.xy = c3 * d.x() * d.y();
      t.xz = c3 * d.x() * d.z();
      t.yz = c3 * d.y() * d.z();
      coupled_[s] = 1;
      ++coupled;
    }
  }
  coupled_pairs_ = coupled;
  applications_ = 0;
  partition_.reset(list.offsets(), omp_get_max_threads());
  sum_.resize(n);
}

void DipoleCoupling::apply(const double* x, double* y) const {
  const std::size_t n = size();
  ++applications_;
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    const Eigen::Map<const Vec3> xi(x + 3 * static_cast<std::size_t>(i));
    Vec3 ai = Vec3::Zero();
    for (std::uint32_t s = offsets_[i]; s < offsets_[i + 1]; ++s) {
      const std::uint32_t j = neighbors_[s];
      const PairTensor& t = tensor_[s];
      const Eigen::Map<const Vec3> xj(x + 3 * static_cast<std::size_t>(j));
      ai.x() += t.xx * xj.x() + t.xy * xj.y() + t.xz * xj.z();
      ai.y() += t.xy * xj.x() + t.yy * xj.y() + t.yz * xj.z();
      ai.z() += t.xz * xj.x() + t.yz * xj.y() + t.zz * xj.z();
      Vec3& aj = acc[j];
      aj.x() += t.xx * xi.x() + t.xy * xi.y() + t.xz * xi.z();
      aj.y() += t.xy * xi.x() + t.yy * xi.y() + t.yz * xi.z();
      aj.z() += t.xz * xi.x() + t.yz * xi.y() + t.zz * xi.z();
    }
    acc[i] += ai;
  };
  for_each_pair_scatter(partition_, n, row, sum_.data());
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) y[3 * k + c] = x[3 * k + c] - sum_[k][c];
  }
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
    for (std::uint32_t s = offsets_[i]; s < offsets_[i + 1]; ++s) {
      if (!coupled_[s]) continue;  // beyond the cutoff
      const std::uint32_t a = find(static_cast<std::uint32_t>(i));
      const std::uint32_t b = find(neighbors_[s]);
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
    for (std::uint32_t s = offsets_[i]; s < offsets_[i + 1]; ++s) {
      if (!coupled_[s]) continue;
      const PairTensor& t = tensor_[s];
      const std::size_t j = neighbors_[s];
      const double block[3][3] = {{t.xx, t.xy, t.xz}, {t.xy, t.yy, t.yz}, {t.xz, t.yz, t.zz}};
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          entries.emplace_back(3 * i + a, 3 * j + b, -block[a][b]);
          entries.emplace_back(3 * j + a, 3 * i + b, -block[a][b]);
        }
      }
    }
  }
  Eigen::SparseMatrix<double, Eigen::RowMajor> s(3 * n, 3 * n);
  s.setFromTriplets(entries.begin(), entries.end());
  return s;
}

}  // namespace magbrush
