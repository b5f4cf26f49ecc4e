#include "particles/spatial_sort.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"

namespace magbrush {
namespace {
template <class T>
void permute(std::vector<T>& v, const std::vector<std::uint32_t>& order) {
  std::vector<T> out(v.size());
  for (std::size_t k = 0; k < order.size(); ++k) out[k] = v[order[k]];
  v = std::move(out);
}
}  // namespace

void apply_permutation(ParticleStore& p, const std::vector<std::uint32_t>& order) {
  if (order.size() != p.size()) throw Error(Code::kInternal, "permutation size mismatch");
  permute(p.position, order);
  permute(p.velocity, order);
  permute(p.angular_velocity, order);
  permute(p.force, order);
  permute(p.torque, order);
  permute(p.magnetic_moment, order);
  permute(p.radius, order);
  permute(p.mass, order);
  permute(p.inertia, order);
  permute(p.inv_mass, order);
  permute(p.inv_inertia, order);
  permute(p.id, order);
}

std::vector<std::uint32_t> sort_spatially(ParticleStore& p, const Box& box, double cell_m) {
  require_positive("spatial sort cell_m", cell_m);
  const std::size_t n = p.size();
  std::vector<std::int64_t> key(n);
  const Vec3 len = box.length();
  const auto count = [&](int k) {
    return std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(len[k] / cell_m)));
  };
  const std::int64_t nx = count(0), nz = count(2);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 c = (p.position[i] - box.lo) / cell_m;
    const auto at = [](double v) { return static_cast<std::int64_t>(std::floor(v)); };
    key[i] = (at(c.y()) * nz + std::clamp<std::int64_t>(at(c.z()), 0, nz - 1)) * nx +
             std::clamp<std::int64_t>(at(c.x()), 0, nx - 1);
  }
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  apply_permutation(p, order);
  return order;
}

}  // namespace magbrush
