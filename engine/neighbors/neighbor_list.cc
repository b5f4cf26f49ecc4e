#include "neighbors/neighbor_list.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>

#include "core/error.h"
#include "particles/displacement.h"

namespace magbrush {

NeighborList::NeighborList(NeighborSettings settings) : settings_(settings) {
  require_positive("neighbor radius_scale", settings_.radius_scale);
  require_range("neighbor extra_m", settings_.extra_m, 0.0, 1.0);
  require_range("neighbor skin_m", settings_.skin_m, 0.0, 1.0);
}

bool NeighborList::valid(const ParticleStore& p, const Box& box, double reserve_m) const {
  if (stale_ || builds_ == 0 || position_at_build_.size() != p.size()) return false;
  if (p.size() < 2) return true;
  const double* a = allowance_.data();
  const double r = 0.5 * reserve_m;
  // Every excess at most -reserve/2: any two sum to at most -reserve (no square roots).
  if (within_allowances(p.position, position_at_build_, box,
                        [a, r](std::size_t k) { return std::max(a[k] - r, 0.0); }) &&
      (r == 0.0 || *std::min_element(allowance_.begin(), allowance_.end()) >= r)) {
    return true;
  }
  return largest_excesses(p.position, position_at_build_, box, [a](std::size_t k) {
           return a[k];
         }).sum() <= -reserve_m;
}

ListChange NeighborList::refresh(const ParticleStore& p, const Box& box, double reserve_m) {
  if (valid(p, box, reserve_m)) return ListChange::kNone;
  const std::size_t n = p.size();
  if (stale_ || builds_ == 0 || position_at_build_.size() != n) {
    build(p, box);
    return ListChange::kRebuilt;
  }
  // The jumped particles (moved farther than the listing reach) and the two largest excesses of
  // the others, with -skin/2 (a patched particle's excess) once for each of the first two jumped.
  const double reach2 = reach_m_ * reach_m_;
  const double a0 = 0.5 * settings_.skin_m;
  std::vector<std::uint8_t> jumped_flag(n, 0);
  TopTwo top;
  const Vec3* x = p.position.data();
  const Vec3* ref = position_at_build_.data();
  const double* a = allowance_.data();
#pragma omp parallel for schedule(static) reduction(top_two : top) if (n >= 4096)
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 d = x[k] - ref[k];
    box.minimum_image(d);
    const double d2 = d.squaredNorm();
    if (d2 > reach2) {
      jumped_flag[k] = 1;
    } else {
      top.add(std::sqrt(d2) - a[k]);
    }
  }
  std::vector<std::uint32_t> jumped;
  for (std::size_t k = 0; k < n && jumped.size() <= kMaxPatched; ++k) {
    if (jumped_flag[k]) jumped.push_back(static_cast<std::uint32_t>(k));
  }
  for (std::size_t k = 0; k < std::min<std::size_t>(2, jumped.size()); ++k) top.add(-a0);
  if (jumped.empty() || jumped.size() > kMaxPatched || !(top.sum() <= -reserve_m)) {
    build(p, box);
    return ListChange::kRebuilt;
  }
  patch(p, box, jumped);
  return ListChange::kPatched;
}

void NeighborList::assign_allowances(const ParticleStore& p) {
  const std::size_t n = p.size();
  const double a0 = 0.5 * settings_.skin_m;
  allowance_.assign(n, a0);
  wide_.clear();
  max_allowance_m_ = a0;
  const auto k_max = static_cast<std::size_t>(
      std::max(0.0, std::floor(settings_.wide_fraction * static_cast<double>(n))));
  if (!(settings_.max_allowance_factor >= kMinWideFactor) || k_max == 0 || n <= k_max ||
      a0 <= 0.0 || p.velocity.size() != n) {
    return;
  }
  std::vector<double> speed(n);
  for (std::size_t k = 0; k < n; ++k) speed[k] = p.velocity[k].norm();
  std::vector<double> sorted = speed;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k_max),
                   sorted.end(), std::greater<>());
  const double v_ref = sorted[k_max];  // the (k_max + 1)-th fastest: at most k_max are faster
  for (std::size_t k = 0; k < n; ++k) {
    if (!(speed[k] > v_ref)) continue;
    const double factor = v_ref > 0.0 ? std::min(speed[k] / v_ref, settings_.max_allowance_factor)
                                      : settings_.max_allowance_factor;
    if (!(factor >= kMinWideFactor)) continue;
    allowance_[k] = a0 * factor;
    max_allowance_m_ = std::max(max_allowance_m_, allowance_[k]);
    wide_.push_back(static_cast<std::uint32_t>(k));
  }
}

void NeighborList::build(const ParticleStore& p, const Box& box) {
  const std::size_t n = p.size();
  double r_max = 0.0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  assign_allowances(p);
  // The cells are sized for the default allowances; the wide particles search farther below.
  const double reach = pair_cutoff(r_max, r_max) + settings_.skin_m;
  reach_m_ = reach;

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
  cell_a_.resize(n);
  cell_wide_.assign(n, 0);
#pragma omp parallel for schedule(static) if (n >= 4096)
  for (std::size_t q = 0; q < n; ++q) {
    const std::uint32_t j = cell_particles_[q];
    cell_x_[q] = p.position[j].x();
    cell_y_[q] = p.position[j].y();
    cell_z_[q] = p.position[j].z();
    cell_r_[q] = p.radius[j];
    cell_a_[q] = allowance_[j];
  }
  std::vector<std::uint8_t> is_wide(n, 0);
  for (std::uint32_t k : wide_) is_wide[k] = 1;
  for (std::size_t q = 0; q < n && !wide_.empty(); ++q) cell_wide_[q] = is_wide[cell_particles_[q]];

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
  const double scale = settings_.radius_scale;
  const double extra = settings_.extra_m;
  // Appends to `row` the j > i within the listing cutoff of i, in ascending order: the
  // candidates of each stencil cell tested without branches (a candidate is written and kept
  // when it passes), then sorted. The wide particles' pairs are left to their own search.
  auto visit = [&](std::size_t i, std::vector<std::uint32_t>& row) {
    if (is_wide[i]) return;
    std::array<std::uint32_t, 27> near;
    const int count = stencil(particle_cell_[i], near);
    const double xi = p.position[i].x(), yi = p.position[i].y(), zi = p.position[i].z();
    const double ri = p.radius[i];
    const double ai = allowance_[i];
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
        // a_i + a_j is the skin exactly for two default allowances (skin/2 each).
        const double cut = scale * (ri + cell_r_[q]) + extra + (ai + cell_a_[q]);
        out[k] = j;
        k += (j > i) & (dd < cut * cut) & (cell_wide_[q] == 0);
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

  // The wide particles: every cell within their reach (cutoff + a_f + a_max), each pair once
  // (a pair of two wide particles from the lower one's search), as (row, partner) with row <
  // partner, sorted; merged into the rows below.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> wide_pairs;
#pragma omp parallel if (wide_.size() >= 16)
  {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> mine;
#pragma omp for schedule(dynamic, 4) nowait
    for (std::size_t w = 0; w < wide_.size(); ++w) {
      const std::uint32_t f = wide_[w];
      const Vec3& xf = p.position[f];
      const double rf = p.radius[f], af = allowance_[f];
      const double reach_f = pair_cutoff(rf, r_max) + af + max_allowance_m_;
      std::array<int, 3> c0, span;
      for (int k = 0; k < 3; ++k) {
        const int reach_cells = static_cast<int>(std::ceil(reach_f * inv_cell[k])) + 1;
        c0[k] = cell_coord(xf, k) - reach_cells;
        span[k] = 2 * reach_cells + 1;
        if (box.periodic[k] && span[k] >= ncell[k]) {  // every cell of the axis, once
          c0[k] = 0;
          span[k] = ncell[k];
        }
      }
      for (int dz = 0; dz < span[2]; ++dz) {
        int z = c0[2] + dz;
        if (box.periodic[2]) z = ((z % ncell[2]) + ncell[2]) % ncell[2];
        if (z < 0 || z >= ncell[2]) continue;
        for (int dy = 0; dy < span[1]; ++dy) {
          int y = c0[1] + dy;
          if (box.periodic[1]) y = ((y % ncell[1]) + ncell[1]) % ncell[1];
          if (y < 0 || y >= ncell[1]) continue;
          for (int dx = 0; dx < span[0]; ++dx) {
            int xc = c0[0] + dx;
            if (box.periodic[0]) xc = ((xc % ncell[0]) + ncell[0]) % ncell[0];
            if (xc < 0 || xc >= ncell[0]) continue;
            const std::size_t c = (static_cast<std::size_t>(z) * ncell[1] + y) * ncell[0] + xc;
            for (std::uint32_t q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
              const std::uint32_t j = cell_particles_[q];
              if (j == f || (cell_wide_[q] && j < f)) continue;
              Vec3 d = xf - Vec3(cell_x_[q], cell_y_[q], cell_z_[q]);
              box.minimum_image(d);
              const double cut = scale * (rf + cell_r_[q]) + extra + (af + cell_a_[q]);
              if (d.squaredNorm() < cut * cut) mine.emplace_back(std::min(f, j), std::max(f, j));
            }
          }
        }
      }
    }
#pragma omp critical(neighbor_wide_pairs)
    wide_pairs.insert(wide_pairs.end(), mine.begin(), mine.end());
  }
  // Sorted: the same list whatever order the threads appended in.
  std::sort(wide_pairs.begin(), wide_pairs.end());
  std::vector<std::uint32_t> base_count(n);
  for (std::size_t i = 0; i < n; ++i) base_count[i] = new_offsets[i + 1];
  for (const auto& [i, j] : wide_pairs) ++new_offsets[i + 1];
  for (std::size_t i = 0; i < n; ++i) new_offsets[i + 1] += new_offsets[i];
  std::vector<std::uint32_t> new_neighbors(new_offsets[n]);
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    if (wide_pairs.empty()) {
      std::copy(chunk_pairs_[c].begin(), chunk_pairs_[c].end(),
                new_neighbors.begin() + new_offsets[c * kChunkRows]);
      continue;
    }
    // Row by row, each row's wide pairs merged in (both parts are sorted).
    const std::uint32_t* src = chunk_pairs_[c].data();
    auto w = std::lower_bound(wide_pairs.begin(), wide_pairs.end(),
                              std::make_pair(static_cast<std::uint32_t>(c * kChunkRows), 0u));
    for (std::size_t i = c * kChunkRows; i < std::min(n, (c + 1) * kChunkRows); ++i) {
      std::uint32_t* dst = new_neighbors.data() + new_offsets[i];
      std::copy(src, src + base_count[i], dst);
      src += base_count[i];
      std::uint32_t* mid = dst + base_count[i];
      std::uint32_t* end = mid;
      for (; w != wide_pairs.end() && w->first == i; ++w) *end++ = w->second;
      if (end != mid) std::inplace_merge(dst, mid, end);
    }
  }

  // Pairs that may need the minimum image until the next rebuild (see needs_image()): a
  // particle k moves at most a_k + a_max while the list is valid (its excess is at most minus
  // the second largest, itself at least -a_max).
  near_face_.assign(n, 0);
  std::vector<std::uint8_t>& near_face = near_face_;
  const double tolerance = 1e-12 * box.length().norm();
#pragma omp parallel for schedule(static) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    const double margin = allowance_[i] + max_allowance_m_ + tolerance;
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

void NeighborList::patch(const ParticleStore& p, const Box& box,
                         const std::vector<std::uint32_t>& jumped) {
  const std::size_t n = p.size();
  const double a0 = 0.5 * settings_.skin_m;
  const double tolerance = 1e-12 * box.length().norm();
  std::vector<std::uint8_t> is_jumped(n, 0);
  for (std::uint32_t m : jumped) {
    is_jumped[m] = 1;
    position_at_build_[m] = p.position[m];
    allowance_[m] = a0;
    near_face_[m] = 0;
    for (int k = 0; k < 3; ++k) {
      if (!box.periodic[k]) continue;
      const double x = p.position[m][k];
      const double margin = a0 + max_allowance_m_ + tolerance;
      if (x - box.lo[k] < margin || box.hi[k] - x < margin) near_face_[m] = 1;
    }
  }
  // Each jumped particle's pairs at its new position against every reference position (a pair
  // of two jumped particles from the lower one's search), as (row, partner), sorted.
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> found(jumped.size());
  const Vec3* ref = position_at_build_.data();
  const double* a = allowance_.data();
#pragma omp parallel for schedule(dynamic, 1) if (jumped.size() > 1)
  for (std::size_t t = 0; t < jumped.size(); ++t) {
    const std::uint32_t m = jumped[t];
    const Vec3 xm = ref[m];
    const double rm = p.radius[m];
    for (std::uint32_t j = 0; j < n; ++j) {
      if (j == m || (is_jumped[j] && j < m)) continue;
      Vec3 d = xm - ref[j];
      box.minimum_image(d);
      const double cut = pair_cutoff(rm, p.radius[j]) + (a[m] + a[j]);
      if (d.squaredNorm() < cut * cut) found[t].emplace_back(std::min(m, j), std::max(m, j));
    }
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> added;
  for (const auto& f : found) added.insert(added.end(), f.begin(), f.end());
  std::sort(added.begin(), added.end());

  // The new rows: the old ones without the jumped particles' pairs, the found pairs merged in.
  std::vector<std::uint32_t> new_offsets(n + 1, 0);
#pragma omp parallel for schedule(static) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t kept = 0;
    if (!is_jumped[i]) {
      for (std::uint32_t s = offsets_[i]; s < offsets_[i + 1]; ++s)
        kept += !is_jumped[neighbors_[s]];
    }
    new_offsets[i + 1] = kept;
  }
  std::vector<std::uint32_t> added_start(n + 1, 0);
  for (const auto& [i, j] : added) ++added_start[i + 1];
  for (std::size_t i = 0; i < n; ++i) {
    new_offsets[i + 1] += new_offsets[i] + added_start[i + 1];
    added_start[i + 1] += added_start[i];
  }
  std::vector<std::uint32_t> new_neighbors(new_offsets[n]);
  std::vector<std::uint32_t> new_previous(new_offsets[n], kNoSlot);
  std::vector<std::uint8_t> new_image(new_offsets[n], 0);
#pragma omp parallel for schedule(static) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t out = new_offsets[i];
    std::uint32_t s = is_jumped[i] ? offsets_[i + 1] : offsets_[i];
    const std::uint32_t s_end = offsets_[i + 1];
    std::uint32_t e = added_start[i];
    const std::uint32_t e_end = added_start[i + 1];
    while (s < s_end || e < e_end) {
      if (s < s_end && is_jumped[neighbors_[s]]) {
        ++s;
        continue;
      }
      if (e == e_end || (s < s_end && neighbors_[s] < added[e].second)) {
        new_neighbors[out] = neighbors_[s];
        new_previous[out] = s;
        new_image[out] = needs_image_[s];
        ++s;
      } else {
        const std::uint32_t j = added[e].second;
        std::uint8_t flag = near_face_[i] | near_face_[j];
        const Vec3 raw = ref[i] - ref[j];
        for (int k = 0; k < 3; ++k) {
          if (box.periodic[k] && std::abs(raw[k]) > 0.5 * (box.hi[k] - box.lo[k])) flag = 1;
        }
        new_neighbors[out] = j;
        new_image[out] = flag;
        ++e;
      }
      ++out;
    }
  }
  offsets_ = std::move(new_offsets);
  neighbors_ = std::move(new_neighbors);
  previous_slot_ = std::move(new_previous);
  needs_image_ = std::move(new_image);
  ++patches_;
}

}  // namespace magbrush
