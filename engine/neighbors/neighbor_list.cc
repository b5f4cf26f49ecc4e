#include "neighbors/neighbor_list.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "particles/displacement.h"

namespace magbrush {

NeighborList::NeighborList(NeighborSettings settings) : settings_(settings) {
  require_positive("neighbor radius_scale", settings_.radius_scale);
  require_range("neighbor extra_m", settings_.extra_m, 0.0, 1.0);
  require_range("neighbor skin_m", settings_.skin_m, 0.0, 1.0);
}

bool NeighborList::needs_rebuild(const ParticleStore& p, const Box& box) const {
  return needs_rebuild(p, box, rebuild_distance_m());
}

bool NeighborList::needs_rebuild(const ParticleStore& p, const Box& box, double limit_m) const {
  if (stale_ || builds_ == 0 || position_at_build_.size() != p.size()) return true;
  return moved_beyond(p.position, position_at_build_, box, limit_m);
}

bool NeighborList::update(const ParticleStore& p, const Box& box) {
  if (!needs_rebuild(p, box)) return false;
  build(p, box);
  return true;
}

void NeighborList::build(const ParticleStore& p, const Box& box) {
  const std::size_t n = p.size();
  double r_max = 0.0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  const double reach = pair_cutoff(r_max, r_max) + settings_.skin_m;

  // Grid: over the box on periodic axes, over the particles' bounding box otherwise.
  Vec3 lo, hi;
  for (int k = 0; k < 3; ++k) {
    if (box.periodic[k]) {
      lo[k] = box.lo[k];
      hi[k] = box.hi[k];
      if (box.hi[k] - box.lo[k] < 2.0 * reach) {
        throw Error(Code::kInvalidInput,
                    "periodic box length " + std::to_string(box.hi[k] - box.lo[k]) +
                        " m along axis " + std::to_string(k) +
                        " is below twice the neighbour reach " + std::to_string(reach) + " m",
                    Where{.model = "neighbor_list"});
      }
    } else {
      lo[k] = std::numeric_limits<double>::infinity();
      hi[k] = -std::numeric_limits<double>::infinity();
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (box.periodic[k]) continue;
      lo[k] = std::min(lo[k], p.position[i][k]);
      hi[k] = std::max(hi[k], p.position[i][k]);
    }
  }
  std::array<int, 3> ncell;
  Vec3 inv_cell;
  for (int k = 0; k < 3; ++k) {
    if (n == 0) {
      lo[k] = 0.0;
      hi[k] = 1.0;
    }
    const double len = std::max(hi[k] - lo[k], 0.0);
    // Cap the count so the grid never outgrows the particle count by much.
    const double cap = std::max(1.0, std::cbrt(8.0 * static_cast<double>(n) + 1.0) * 4.0);
    ncell[k] = static_cast<int>(std::clamp(std::floor(len / reach), 1.0, cap));
    inv_cell[k] = len > 0.0 ? ncell[k] / len : 0.0;
  }
  const std::size_t cells = static_cast<std::size_t>(ncell[0]) * ncell[1] * ncell[2];

  auto cell_coord = [&](const Vec3& x, int k) {
    int c = static_cast<int>((x[k] - lo[k]) * inv_cell[k]);
    return std::clamp(c, 0, ncell[k] - 1);
  };

  // Counting sort of the particles into cells (stable: keeps index order inside a cell).
  particle_cell_.resize(n);
  cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = p.position[i];
    const std::uint32_t c = static_cast<std::uint32_t>(
        (cell_coord(x, 2) * ncell[1] + cell_coord(x, 1)) * ncell[0] + cell_coord(x, 0));
    particle_cell_[i] = c;
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(n);
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) cell_particles_[fill[particle_cell_[i]]++] = i;
  }
  // Positions and radii in cell order, so that the candidates of a cell are read in sequence.
  cell_x_.resize(n);
  cell_y_.resize(n);
  cell_z_.resize(n);
  cell_r_.resize(n);
#pragma omp parallel for schedule(static) if (n >= 4096)
  for (std::size_t q = 0; q < n; ++q) {
    const std::uint32_t j = cell_particles_[q];
    cell_x_[q] = p.position[j].x();
    cell_y_[q] = p.position[j].y();
    cell_z_[q] = p.position[j].z();
    cell_r_[q] = p.radius[j];
  }

  // The distinct neighbouring cells of a cell (27 at most; fewer on small periodic grids,
  // where several offsets wrap onto the same cell, and at non-periodic grid edges). Their order
  // does not matter (each row is sorted), so they are sorted and made unique only where offsets
  // can wrap onto the same cell: a periodic axis of fewer than 3 cells.
  bool wraps_onto_itself = false;
  for (int k = 0; k < 3; ++k) wraps_onto_itself |= box.periodic[k] && ncell[k] < 3;
  auto stencil = [&](std::uint32_t c, std::array<std::uint32_t, 27>& out) {
    const int cx = c % ncell[0];
    const int cy = (c / ncell[0]) % ncell[1];
    const int cz = c / (ncell[0] * ncell[1]);
    int count = 0;
    for (int dz = -1; dz <= 1; ++dz) {
      int z = cz + dz;
      if (z < 0 || z >= ncell[2]) {
        if (!box.periodic[2]) continue;
        z = (z + ncell[2]) % ncell[2];
      }
      for (int dy = -1; dy <= 1; ++dy) {
        int y = cy + dy;
        if (y < 0 || y >= ncell[1]) {
          if (!box.periodic[1]) continue;
          y = (y + ncell[1]) % ncell[1];
        }
        for (int dx = -1; dx <= 1; ++dx) {
          int x = cx + dx;
          if (x < 0 || x >= ncell[0]) {
            if (!box.periodic[0]) continue;
            x = (x + ncell[0]) % ncell[0];
          }
          out[count++] = static_cast<std::uint32_t>((z * ncell[1] + y) * ncell[0] + x);
        }
      }
    }
    if (!wraps_onto_itself) return count;
    std::sort(out.begin(), out.begin() + count);
    return static_cast<int>(std::unique(out.begin(), out.begin() + count) - out.begin());
  };

  // Minimum image without branches (the arithmetic of Box::minimum_image): subtract the
  // period when d > half of it, add it when d < -half; an infinite half period on open axes.
  double period[3], half[3];
  for (int k = 0; k < 3; ++k) {
    period[k] = box.periodic[k] ? box.hi[k] - box.lo[k] : 0.0;
    half[k] = box.periodic[k] ? 0.5 * period[k] : std::numeric_limits<double>::infinity();
  }
  const double skin = settings_.skin_m;
  const double scale = settings_.radius_scale;
  const double extra = settings_.extra_m;
  // Appends to `row` the j > i within the listing cutoff of i, in ascending order: the
  // candidates of each stencil cell tested without branches (a candidate is written and kept
  // when it passes), then sorted.
  auto visit = [&](std::size_t i, std::vector<std::uint32_t>& row) {
    std::array<std::uint32_t, 27> near;
    const int count = stencil(particle_cell_[i], near);
    const double xi = p.position[i].x(), yi = p.position[i].y(), zi = p.position[i].z();
    const double ri = p.radius[i];
    const std::size_t start = row.size();
    std::size_t candidates = 0;
    for (int s = 0; s < count; ++s) candidates += cell_start_[near[s] + 1] - cell_start_[near[s]];
    row.resize(start + candidates);
    std::uint32_t* out = row.data();
    std::size_t k = start;
    for (int s = 0; s < count; ++s) {
      const std::uint32_t q0 = cell_start_[near[s]], q1 = cell_start_[near[s] + 1];
      for (std::uint32_t q = q0; q < q1; ++q) {
        const std::uint32_t j = cell_particles_[q];
        double d[3] = {xi - cell_x_[q], yi - cell_y_[q], zi - cell_z_[q]};
        for (int a = 0; a < 3; ++a) {
          d[a] -= d[a] > half[a] ? period[a] : 0.0;
          d[a] += d[a] < -half[a] ? period[a] : 0.0;
        }
        const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        const double cut = scale * (ri + cell_r_[q]) + extra + skin;
        out[k] = j;
        k += (j > i) & (dd < cut * cut);
      }
    }
    row.resize(k);
    std::sort(row.begin() + static_cast<std::ptrdiff_t>(start), row.end());
  };

  // One pass over fixed chunks of rows, each into its own buffer, then concatenated: the
  // output does not depend on the thread count.
  constexpr std::size_t kChunkRows = 256;
  const std::size_t chunks = (n + kChunkRows - 1) / kChunkRows;
  if (chunk_pairs_.size() < chunks) chunk_pairs_.resize(chunks);
  std::vector<std::uint32_t> new_offsets(n + 1, 0);
#pragma omp parallel for schedule(dynamic, 1)
  for (std::size_t c = 0; c < chunks; ++c) {
    std::vector<std::uint32_t>& buf = chunk_pairs_[c];
    buf.clear();
    for (std::size_t i = c * kChunkRows; i < std::min(n, (c + 1) * kChunkRows); ++i) {
      const std::size_t before = buf.size();
      visit(i, buf);
      new_offsets[i + 1] = static_cast<std::uint32_t>(buf.size() - before);
    }
  }
  for (std::size_t i = 0; i < n; ++i) new_offsets[i + 1] += new_offsets[i];
  std::vector<std::uint32_t> new_neighbors(new_offsets[n]);
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    std::copy(chunk_pairs_[c].begin(), chunk_pairs_[c].end(),
              new_neighbors.begin() + new_offsets[c * kChunkRows]);
  }

  // Pairs that may need the minimum image until the next rebuild (see needs_image()).
  std::vector<std::uint8_t> near_face(n, 0);
  const double margin = settings_.skin_m + 1e-12 * box.length().norm();
#pragma omp parallel for schedule(static) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!box.periodic[k]) continue;
      const double x = p.position[i][k];
      if (x - box.lo[k] < margin || box.hi[k] - x < margin) near_face[i] = 1;
    }
  }
  needs_image_.assign(new_neighbors.size(), 0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t s = new_offsets[i]; s < new_offsets[i + 1]; ++s) {
      const std::uint32_t j = new_neighbors[s];
      std::uint8_t flag = near_face[i] | near_face[j];
      const Vec3 raw = p.position[i] - p.position[j];
      for (int k = 0; k < 3; ++k) {
        if (box.periodic[k] && std::abs(raw[k]) > 0.5 * (box.hi[k] - box.lo[k])) flag = 1;
      }
      needs_image_[s] = flag;
    }
  }

  // Map each new slot to the same pair's slot in the previous list (both rows are sorted).
  previous_slot_.assign(new_neighbors.size(), kNoSlot);
  if (offsets_.size() == n + 1) {
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t a = offsets_[i];
      const std::uint32_t a_end = offsets_[i + 1];
      for (std::uint32_t b = new_offsets[i]; b < new_offsets[i + 1]; ++b) {
        while (a < a_end && neighbors_[a] < new_neighbors[b]) ++a;
        if (a < a_end && neighbors_[a] == new_neighbors[b]) previous_slot_[b] = a;
      }
    }
  }
  offsets_ = std::move(new_offsets);
  neighbors_ = std::move(new_neighbors);
  position_at_build_ = p.position;
  ++builds_;
  stale_ = false;
}

}  // namespace magbrush
