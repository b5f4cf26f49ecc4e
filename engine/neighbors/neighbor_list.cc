#include "neighbors/neighbor_list.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

#include "core/error.h"
#include "core/lanes.h"
#include "particles/displacement.h"

#if defined(MAGBRUSH_AVX2_KERNELS)
#include <immintrin.h>
// A 32-byte vector passed by value outside AVX2 code changes the ABI; image4() is always inlined
// into the AVX2 scan, so no such call exists.
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace magbrush {
namespace {

// One particle's candidate test against the cells of its stencil: the cell arrays (cell order,
// padded by kScanPad entries) and the probe particle i.
constexpr std::size_t kScanPad = 4;
struct CellScan {
  const std::uint32_t* particles;
  const double *x, *y, *z, *r, *a;
  const std::uint8_t* wide;
  std::uint32_t i;  // the probe: only j > i pass
  double xi, yi, zi, ri, ai;
  double scale, extra;
  double period[3], half[3];  // half: infinite on open axes
};

// Writes to `out` the candidates j > i of the ranges [q0[s], q1[s]) of the cell arrays that are
// within the listing cutoff of the probe and not wide, in the order visited; returns their count.
// The minimum image without branches (the arithmetic of Box::minimum_image): subtract the period
// when d > half of it, add it when d < -half.
std::uint32_t scan_cells(const CellScan& s, const std::uint32_t* q0, const std::uint32_t* q1,
                         int ranges, std::uint32_t* out) {
  std::uint32_t k = 0;
  for (int c = 0; c < ranges; ++c) {
    for (std::uint32_t q = q0[c]; q < q1[c]; ++q) {
      double d[3] = {s.xi - s.x[q], s.yi - s.y[q], s.zi - s.z[q]};
      for (int a = 0; a < 3; ++a) {
        d[a] -= d[a] > s.half[a] ? s.period[a] : 0.0;
        d[a] += d[a] < -s.half[a] ? s.period[a] : 0.0;
      }
      const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      // a_i + a_j is the skin exactly for two default allowances (skin/2 each).
      const double cut = s.scale * (s.ri + s.r[q]) + s.extra + (s.ai + s.a[q]);
      const std::uint32_t j = s.particles[q];
      out[k] = j;
      k += (j > s.i) & (dd < cut * cut) & (s.wide[q] == 0);
    }
  }
  return k;
}

#if defined(MAGBRUSH_AVX2_KERNELS)
// Byte shuffles that move the 32-bit lanes set in a 4-bit mask to the front, in order.
struct CompressTable {
  alignas(16) std::uint8_t shuffle[16][16];
};
constexpr CompressTable make_compress_table() {
  CompressTable t{};
  for (int m = 0; m < 16; ++m) {
    int used = 0;
    for (int lane = 0; lane < 4; ++lane) {
      if (!((m >> lane) & 1)) continue;
      for (int b = 0; b < 4; ++b)
        t.shuffle[m][4 * used + b] = static_cast<std::uint8_t>(4 * lane + b);
      ++used;
    }
    for (int b = 4 * used; b < 16; ++b) t.shuffle[m][b] = 0x80;  // zero
  }
  return t;
}
constexpr CompressTable kCompress = make_compress_table();

// The minimum image of scan_cells() on four lanes.
__attribute__((target("avx2"), always_inline)) inline __m256d image4(__m256d d, __m256d up,
                                                                     __m256d down, __m256d period) {
  d = _mm256_sub_pd(d, _mm256_and_pd(_mm256_cmp_pd(d, up, _CMP_GT_OQ), period));
  return _mm256_add_pd(d, _mm256_and_pd(_mm256_cmp_pd(d, down, _CMP_LT_OQ), period));
}

// scan_cells() four candidates at a time: the same operations in the same order per lane (AVX2
// without fused multiply-adds rounds as SSE2 does), so the same candidates pass; the passing
// indices are compress-stored by a shuffle from kCompress. Reads up to 3 entries past a range
// (the arrays' padding) and writes up to 4 past the count returned.
__attribute__((target("avx2"))) std::uint32_t scan_cells_avx2(const CellScan& s,
                                                              const std::uint32_t* q0,
                                                              const std::uint32_t* q1, int ranges,
                                                              std::uint32_t* out) {
  const __m256d xi = _mm256_set1_pd(s.xi), yi = _mm256_set1_pd(s.yi), zi = _mm256_set1_pd(s.zi);
  const __m256d ri = _mm256_set1_pd(s.ri), ai = _mm256_set1_pd(s.ai);
  const __m256d scale = _mm256_set1_pd(s.scale), extra = _mm256_set1_pd(s.extra);
  __m256d period[3], up[3], down[3];
  for (int a = 0; a < 3; ++a) {
    period[a] = _mm256_set1_pd(s.period[a]);
    up[a] = _mm256_set1_pd(s.half[a]);
    down[a] = _mm256_set1_pd(-s.half[a]);
  }
  const __m256i lane = _mm256_set_epi64x(3, 2, 1, 0);
  const __m128i self = _mm_set1_epi32(static_cast<std::int32_t>(s.i));  // indices < 2^31
  const __m256i zero = _mm256_setzero_si256();
  std::uint32_t k = 0;
  for (int c = 0; c < ranges; ++c) {
    const std::uint32_t end = q1[c];
    for (std::uint32_t q = q0[c]; q < end; q += 4) {
      const __m256d dx =
          image4(_mm256_sub_pd(xi, _mm256_loadu_pd(s.x + q)), up[0], down[0], period[0]);
      const __m256d dy =
          image4(_mm256_sub_pd(yi, _mm256_loadu_pd(s.y + q)), up[1], down[1], period[1]);
      const __m256d dz =
          image4(_mm256_sub_pd(zi, _mm256_loadu_pd(s.z + q)), up[2], down[2], period[2]);
      const __m256d dd = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                                       _mm256_mul_pd(dz, dz));
      const __m256d cut = _mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(scale, _mm256_add_pd(ri, _mm256_loadu_pd(s.r + q))), extra),
          _mm256_add_pd(ai, _mm256_loadu_pd(s.a + q)));
      std::int32_t wide4;
      std::memcpy(&wide4, s.wide + q, sizeof wide4);
      const __m256i wide = _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(wide4));
      const __m128i j = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s.particles + q));
      const __m256i live = _mm256_and_si256(
          _mm256_and_si256(_mm256_cmpeq_epi64(wide, zero),
                           _mm256_cvtepi32_epi64(_mm_cmpgt_epi32(j, self))),
          _mm256_cmpgt_epi64(_mm256_set1_epi64x(static_cast<std::int64_t>(end - q)), lane));
      const __m256d keep = _mm256_and_pd(_mm256_cmp_pd(dd, _mm256_mul_pd(cut, cut), _CMP_LT_OQ),
                                         _mm256_castsi256_pd(live));
      const int m = _mm256_movemask_pd(keep);
      const __m128i order = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompress.shuffle[m]));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + k), _mm_shuffle_epi8(j, order));
      k += static_cast<std::uint32_t>(__builtin_popcount(m));
    }
  }
  return k;
}
#endif

// The cell grid of a build: over the box on periodic axes, over the particles' bounding box
// otherwise, cells at least `reach` wide along each axis. position(i) gives the i-th of n
// positions (in any order: only their bounds matter).
struct CellGrid {
  Vec3 lo;
  std::array<int, 3> ncell;
  Vec3 inv_cell;
};
template <class Position>
CellGrid make_grid(const Box& box, std::size_t n, double reach, Position position) {
  CellGrid g;
  Vec3 hi;
  for (int k = 0; k < 3; ++k) {
    g.lo[k] = box.periodic[k] ? box.lo[k] : std::numeric_limits<double>::infinity();
    hi[k] = box.periodic[k] ? box.hi[k] : -std::numeric_limits<double>::infinity();
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 x = position(i);
    for (int k = 0; k < 3; ++k) {
      if (box.periodic[k]) continue;
      g.lo[k] = std::min(g.lo[k], x[k]);
      hi[k] = std::max(hi[k], x[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (n == 0) {
      g.lo[k] = 0.0;
      hi[k] = 1.0;
    }
    const double len = std::max(hi[k] - g.lo[k], 0.0);
    // Cap the count so the grid never outgrows the particle count by much.
    const double cap = std::max(1.0, std::cbrt(8.0 * static_cast<double>(n) + 1.0) * 4.0);
    g.ncell[k] = static_cast<int>(std::clamp(std::floor(len / reach), 1.0, cap));
    g.inv_cell[k] = len > 0.0 ? g.ncell[k] / len : 0.0;
  }
  return g;
}

// Calls f(c) for every cell c of the grid that the box [x - reach, x + reach] overlaps (each
// once; wrapped on periodic axes, clipped on the others). The reach is padded against
// rounding; the positions of the grid's particles must lie in their cells.
template <class F>
void for_each_cell_within(const CellGrid& g, const Box& box, const Vec3& x, double reach, F&& f) {
  reach *= 1.0 + 1e-9;
  std::array<int, 3> c0, span;
  for (int k = 0; k < 3; ++k) {
    const double u = (x[k] - g.lo[k]) * g.inv_cell[k], w = reach * g.inv_cell[k];
    int c_lo = static_cast<int>(std::floor(u - w)), c_hi = static_cast<int>(std::floor(u + w));
    if (!box.periodic[k]) {
      c_lo = std::clamp(c_lo, 0, g.ncell[k] - 1);
      c_hi = std::clamp(c_hi, 0, g.ncell[k] - 1);
    }
    c0[k] = c_lo;
    span[k] = c_hi - c_lo + 1;
    if (box.periodic[k] && span[k] >= g.ncell[k]) {  // every cell of the axis, once
      c0[k] = 0;
      span[k] = g.ncell[k];
    }
  }
  auto wrap = [&](int c, int k) {
    return box.periodic[k] ? ((c % g.ncell[k]) + g.ncell[k]) % g.ncell[k] : c;
  };
  for (int dz = 0; dz < span[2]; ++dz) {
    const int z = wrap(c0[2] + dz, 2);
    for (int dy = 0; dy < span[1]; ++dy) {
      const int y = wrap(c0[1] + dy, 1);
      for (int dx = 0; dx < span[0]; ++dx) {
        const int xc = wrap(c0[0] + dx, 0);
        f((static_cast<std::size_t>(z) * g.ncell[1] + y) * g.ncell[0] + xc);
      }
    }
  }
}

// Sorts [first, last) ascending: insertion sort (rows are short and come in sorted runs).
void sort_row(std::uint32_t* first, std::uint32_t* last) {
  for (std::uint32_t* a = first; a < last; ++a) {
    const std::uint32_t v = *a;
    std::uint32_t* b = a;
    for (; b > first && b[-1] > v; --b) *b = b[-1];
    *b = v;
  }
}

}  // namespace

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

  for (int k = 0; k < 3; ++k) {
    if (box.periodic[k] && box.hi[k] - box.lo[k] < 2.0 * reach) {
      throw Error(Code::kInvalidInput,
                  "periodic box length " + std::to_string(box.hi[k] - box.lo[k]) +
                      " m along axis " + std::to_string(k) +
                      " is below twice the neighbour reach " + std::to_string(reach) + " m",
                  Where{.model = "neighbor_list"});
    }
  }
  const CellGrid grid =
      make_grid(box, n, reach, [&](std::size_t i) -> const Vec3& { return p.position[i]; });
  const Vec3 lo = grid.lo;
  const std::array<int, 3> ncell = grid.ncell;
  const Vec3 inv_cell = grid.inv_cell;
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
  cell_particles_.assign(n + kScanPad, 0);
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) cell_particles_[fill[particle_cell_[i]]++] = i;
  }
  // Positions and radii in cell order, so that the candidates of a cell are read in sequence
  // (padded for the four-wide scan).
  for (auto* v : {&cell_x_, &cell_y_, &cell_z_, &cell_r_, &cell_a_}) v->assign(n + kScanPad, 0.0);
  cell_wide_.assign(n + kScanPad, 0);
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

  CellScan scan{.particles = cell_particles_.data(),
                .x = cell_x_.data(),
                .y = cell_y_.data(),
                .z = cell_z_.data(),
                .r = cell_r_.data(),
                .a = cell_a_.data(),
                .wide = cell_wide_.data(),
                .i = 0,
                .xi = 0.0,
                .yi = 0.0,
                .zi = 0.0,
                .ri = 0.0,
                .ai = 0.0,
                .scale = settings_.radius_scale,
                .extra = settings_.extra_m,
                .period = {},
                .half = {}};
  for (int k = 0; k < 3; ++k) {
    scan.period[k] = box.periodic[k] ? box.hi[k] - box.lo[k] : 0.0;
    scan.half[k] = box.periodic[k] ? 0.5 * scan.period[k] : std::numeric_limits<double>::infinity();
  }
  const double scale = settings_.radius_scale;
  const double extra = settings_.extra_m;
  const bool avx2 = use_avx2_kernels();
  // The stencil of the last particle's cell (consecutive particles often share a cell).
  struct Near {
    std::uint32_t cell = std::numeric_limits<std::uint32_t>::max();
    int count = 0;
    std::array<std::uint32_t, 27> cells;
  };
  // Appends to `row` the j > i within the listing cutoff of i, in ascending order: the
  // candidates tested without branches (a candidate is written and kept when it passes), then
  // the row sorted. A cell's particles are in index order, so in a cell of more than
  // kSearchCell particles the j > i are found by a binary search and only those tested; the
  // ranges of consecutive cells (neighbours along x) that stay contiguous are scanned as one.
  // The wide particles' pairs are left to their own search.
  constexpr std::uint32_t kSearchCell = 3;
  // `row` grows and never shrinks (no zero fill at each row); `used` counts its entries.
  auto visit = [&](std::size_t i, std::vector<std::uint32_t>& row, std::size_t& used, Near& near) {
    if (is_wide[i]) return;
    if (near.cell != particle_cell_[i]) {
      near.cell = particle_cell_[i];
      near.count = stencil(near.cell, near.cells);
    }
    CellScan s = scan;
    s.xi = p.position[i].x();
    s.yi = p.position[i].y();
    s.zi = p.position[i].z();
    s.ri = p.radius[i];
    s.ai = allowance_[i];
    s.i = static_cast<std::uint32_t>(i);
    std::array<std::uint32_t, 27> q0, q1;
    std::size_t candidates = 0;
    int ranges = 0;
    const std::uint32_t* const cp = cell_particles_.data();
    for (int c = 0; c < near.count; ++c) {
      std::uint32_t b = cell_start_[near.cells[c]];
      const std::uint32_t e = cell_start_[near.cells[c] + 1];
      if (e - b > kSearchCell)
        b = static_cast<std::uint32_t>(std::upper_bound(cp + b, cp + e, s.i) - cp);
      if (b == e) continue;
      candidates += e - b;
      if (ranges > 0 && q1[ranges - 1] == b) {
        q1[ranges - 1] = e;
      } else {
        q0[ranges] = b;
        q1[ranges++] = e;
      }
    }
    if (row.size() < used + candidates + kScanPad) {
      row.resize(std::max(2 * row.size(), used + candidates + kScanPad));
    }
    std::uint32_t* out = row.data() + used;
#if defined(MAGBRUSH_AVX2_KERNELS)
    const std::uint32_t kept = avx2 ? scan_cells_avx2(s, q0.data(), q1.data(), ranges, out)
                                    : scan_cells(s, q0.data(), q1.data(), ranges, out);
#else
    const std::uint32_t kept = scan_cells(s, q0.data(), q1.data(), ranges, out);
#endif
    sort_row(out, out + kept);
    used += kept;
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
    std::size_t used = 0;
    Near near;
    for (std::size_t i = c * kChunkRows; i < std::min(n, (c + 1) * kChunkRows); ++i) {
      const std::size_t before = used;
      visit(i, buf, used, near);
      new_offsets[i + 1] = static_cast<std::uint32_t>(used - before);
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
      for_each_cell_within(grid, box, xf, reach_f, [&](std::size_t c) {
        for (std::uint32_t q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
          const std::uint32_t j = cell_particles_[q];
          if (j == f || (cell_wide_[q] && j < f)) continue;
          Vec3 d = xf - Vec3(cell_x_[q], cell_y_[q], cell_z_[q]);
          box.minimum_image(d);
          const double cut = scale * (rf + cell_r_[q]) + extra + (af + cell_a_[q]);
          if (d.squaredNorm() < cut * cut) mine.emplace_back(std::min(f, j), std::max(f, j));
        }
      });
    }
#pragma omp critical(neighbor_wide_pairs)
    wide_pairs.insert(wide_pairs.end(), mine.begin(), mine.end());
  }
  // Grouped by row (a counting sort), each row's partners sorted: the same list whatever order
  // the threads appended in.
  std::vector<std::uint32_t> wide_start(n + 1, 0);
  std::vector<std::uint32_t> wide_partner(wide_pairs.size());
  for (const auto& [i, j] : wide_pairs) ++wide_start[i + 1];
  for (std::size_t i = 0; i < n; ++i) wide_start[i + 1] += wide_start[i];
  {
    std::vector<std::uint32_t> fill(wide_start.begin(), wide_start.end() - 1);
    for (const auto& [i, j] : wide_pairs) wide_partner[fill[i]++] = j;
  }
  for (std::size_t i = 0; i < n && !wide_pairs.empty(); ++i) {
    sort_row(wide_partner.data() + wide_start[i], wide_partner.data() + wide_start[i + 1]);
  }
  std::vector<std::uint32_t> base_count(n);
  for (std::size_t i = 0; i < n; ++i) {
    base_count[i] = new_offsets[i + 1];
    new_offsets[i + 1] += wide_start[i + 1] - wide_start[i];
  }
  for (std::size_t i = 0; i < n; ++i) new_offsets[i + 1] += new_offsets[i];
  // Into the storage of the list before last (no allocation and zero fill at each build).
  std::vector<std::uint32_t> new_neighbors = std::move(spare_neighbors_);
  new_neighbors.resize(new_offsets[n]);
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    if (wide_pairs.empty()) {
      const std::uint32_t first = new_offsets[c * kChunkRows];
      const std::uint32_t last = new_offsets[std::min(n, (c + 1) * kChunkRows)];
      std::copy(chunk_pairs_[c].begin(), chunk_pairs_[c].begin() + (last - first),
                new_neighbors.begin() + first);
      continue;
    }
    // Row by row, each row's wide pairs merged in (both parts are sorted).
    const std::uint32_t* src = chunk_pairs_[c].data();
    for (std::size_t i = c * kChunkRows; i < std::min(n, (c + 1) * kChunkRows); ++i) {
      std::uint32_t* dst = new_neighbors.data() + new_offsets[i];
      const std::uint32_t* src_end = src + base_count[i];
      for (std::uint32_t w = wide_start[i]; w < wide_start[i + 1]; ++w) {
        while (src < src_end && *src < wide_partner[w]) *dst++ = *src++;
        *dst++ = wide_partner[w];
      }
      dst = std::copy(src, src_end, dst);
      src = src_end;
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
  spare_neighbors_ = std::move(neighbors_);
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
  // of two jumped particles from the lower one's search), as (row, partner), sorted. The
  // particles whose reference is still their position at the last build lie in that build's
  // cells (the grid is made again from those positions, so it is the same), so only the cells
  // within reach of x_m are searched for them; the others (patched since, the jumped ones
  // included) are tested one by one. The same test as against every particle: the same pairs.
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> found(jumped.size());
  const Vec3* ref = position_at_build_.data();
  const double* a = allowance_.data();
  const CellGrid grid = make_grid(
      box, n, reach_m_, [&](std::size_t q) { return Vec3(cell_x_[q], cell_y_[q], cell_z_[q]); });
  std::vector<std::uint8_t> moved(n, 0);
  std::vector<std::uint32_t> moved_list;
  for (std::size_t q = 0; q < n; ++q) {
    const std::uint32_t j = cell_particles_[q];
    if (ref[j] != Vec3(cell_x_[q], cell_y_[q], cell_z_[q])) {
      moved[j] = 1;
      moved_list.push_back(j);
    }
  }
  double r_max = 0.0;
  for (double r : p.radius) r_max = std::max(r_max, r);
#pragma omp parallel for schedule(dynamic, 1) if (jumped.size() > 1)
  for (std::size_t t = 0; t < jumped.size(); ++t) {
    const std::uint32_t m = jumped[t];
    const Vec3 xm = ref[m];
    const double rm = p.radius[m];
    auto test = [&](std::uint32_t j) {
      if (j == m || (is_jumped[j] && j < m)) return;
      Vec3 d = xm - ref[j];
      box.minimum_image(d);
      const double cut = pair_cutoff(rm, p.radius[j]) + (a[m] + a[j]);
      if (d.squaredNorm() < cut * cut) found[t].emplace_back(std::min(m, j), std::max(m, j));
    };
    // Every a_j <= a_max (a patch only lowers allowances).
    const double reach = pair_cutoff(rm, r_max) + a[m] + max_allowance_m_;
    for_each_cell_within(grid, box, xm, reach, [&](std::size_t c) {
      for (std::uint32_t q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
        if (!moved[cell_particles_[q]]) test(cell_particles_[q]);
      }
    });
    for (std::uint32_t j : moved_list) test(j);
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
