// A 32-byte vector passed by value outside AVX2 code (core/lanes_avx2.h): never, all inlined.
#pragma GCC diagnostic ignored "-Wpsabi"
#include "magnetics/dipole_coupling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/lanes_avx2.h"
#include "magnetics/dipole_pair.h"

namespace magbrush {

void RowPartition::reset(const std::vector<std::uint32_t>& offsets,
                         const std::vector<std::uint32_t>& neighbors, int parts) {
  const std::size_t n = offsets.empty() ? 0 : offsets.size() - 1;
  parts = std::max(1, parts);
  // The cost of rows [0, i): their slots plus kRowCostSlots each; range q starts at the first
  // row where it reaches q / parts of the total (rounded down: with a row cost of 0 the ranges
  // of the split by slots alone).
  auto cost = [&](std::size_t i) {
    return static_cast<double>(offsets[i]) + kRowCostSlots * static_cast<double>(i);
  };
  const double total = n == 0 ? 0.0 : cost(n);
  begin_.assign(parts + 1, 0);
  for (int q = 1; q < parts; ++q) {
    const double target = std::floor(total * q / parts);
    std::size_t a = 0, b = n;  // the first i in [0, n] with cost(i) >= target
    while (a < b) {
      const std::size_t mid = a + (b - a) / 2;
      if (cost(mid) < target) {
        a = mid + 1;
      } else {
        b = mid;
      }
    }
    begin_[q] = static_cast<std::uint32_t>(a);
  }
  begin_[parts] = static_cast<std::uint32_t>(n);
  for (int q = 1; q <= parts; ++q) begin_[q] = std::max(begin_[q], begin_[q - 1]);
  lo_.assign(parts, 0);
  hi_.assign(parts, 0);
  // Each range's band of particles: its rows and their partners. A row's partners ascend (a
  // NeighborList's rows, and the subsets of their slots kept in order), so a row's first and
  // last partner bound them all: a pass over the rows, not the slots.
  for (int q = 0; q < parts; ++q) {
    std::uint32_t lo = begin_[q], hi = begin_[q + 1];
    for (std::uint32_t i = begin_[q]; i < begin_[q + 1]; ++i) {
      if (offsets[i] == offsets[i + 1]) continue;
      lo = std::min(lo, neighbors[offsets[i]]);
      hi = std::max(hi, neighbors[offsets[i + 1] - 1] + 1);
    }
    lo_[q] = lo;
    hi_[q] = std::max(lo, hi);
  }
  buffers_.resize(parts);
  for (auto& b : buffers_) b.resize(n);
  rows_ = nullptr;
}

void RowPartition::reset_if_changed(const std::vector<std::uint32_t>& offsets,
                                    const std::vector<std::uint32_t>& neighbors,
                                    std::int64_t version, int parts) {
  const std::size_t n = offsets.empty() ? 0 : offsets.size() - 1;
  if (!begin_.empty() && rows_ == &offsets && version_ == version && slots_ == neighbors.size() &&
      this->parts() == std::max(1, parts) && end(this->parts() - 1) == n) {
    return;
  }
  reset(offsets, neighbors, parts);
  rows_ = &offsets;
  version_ = version;
  slots_ = neighbors.size();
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

  PairInput(const ParticleStore& p, const Box& box, const PairRows& rows, double scale)
      : listed(rows.neighbors->data()),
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
// inv_r_true: where set (build()), 1 / r at the true distance also for the overlapping pairs
// whose inv_r is clamped.
struct PairGeometry {
  std::uint32_t* col;
  double *nx, *ny, *nz, *inv_r;
  double* inv_r_true = nullptr;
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
    if (kClampOverlap) out.inv_r_true[q] = inv_r;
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

// The mutual part of eq. (9) for one pair in lanes (moments m_i, m_j, unit vector n from j to
// i, 1 / r), dipole_pair.h:
//   F_ij = (3 k / r^4) [(m_i.n) m_j + (m_j.n) m_i + (m_i.m_j - 5 (m_i.n)(m_j.n)) n]
// (the same operations in the same order as dipole_pair_force_N, so the same bits), written
// once on a lane type for the scalar and the AVX2 loops.
template <class T>
[[gnu::always_inline]] inline void lane_pair_force(T mi0, T mi1, T mi2, T mj0, T mj1, T mj2, T nx,
                                                   T ny, T nz, T ir, T& g0, T& g1, T& g2) {
  using L = Lanes<T>;
  const T mi_n = mi0 * nx + mi1 * ny + mi2 * nz;
  const T mj_n = mj0 * nx + mj1 * ny + mj2 * nz;
  const T mi_mj = mi0 * mj0 + mi1 * mj1 + mi2 * mj2;
  const T ir2 = ir * ir;
  const T pre = L::splat(3.0 * kMu0Over4Pi) * ir2 * ir2;
  const T along = mi_mj - L::splat(5.0) * (mi_n * mj_n);
  g0 = pre * (mi_n * mj0 + mj_n * mi0 + along * nx);
  g1 = pre * (mi_n * mj1 + mj_n * mi1 + along * ny);
  g2 = pre * (mi_n * mj2 + mj_n * mi2 + along * nz);
}

// The mutual part of eq. (9) for pairs q in [0, count) of row i (geometry g, moments m):
// F_ij added to f (row i's running sum, in pair order) and subtracted from acc[j].
inline void add_pair_forces(const Vec3& mi, const PairView& g, std::uint32_t count, const Vec3* m,
                            double f[3], Vec3* acc) {
  const double mi0 = mi.x(), mi1 = mi.y(), mi2 = mi.z();
  double f0 = f[0], f1 = f[1], f2 = f[2];
  for (std::uint32_t q = 0; q < count; ++q) {
    const std::uint32_t j = g.col[q];
    double g0, g1, g2;
    lane_pair_force<double>(mi0, mi1, mi2, m[j].x(), m[j].y(), m[j].z(), g.nx[q], g.ny[q], g.nz[q],
                            g.inv_r[q], g0, g1, g2);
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

// Row i's forces between solves (pair_forces_at()) over its listed slots [s0, s1): geometry
// and force in one pass per slot, the pairs beyond the cutoff (in the skin) left out.
void row_forces_baseline(const PairInput& in, std::uint32_t i, std::uint32_t s0, std::uint32_t s1,
                         const Vec3* m, double f[3], Vec3* acc) {
  // A block's geometry in buffers on the stack, used at once and not kept.
  std::uint32_t col[kBlock];
  double nx[kBlock], ny[kBlock], nz[kBlock], ir[kBlock];
  const PairGeometry g{col, nx, ny, nz, ir};
  for (std::uint32_t b0 = s0; b0 < s1; b0 += kBlock) {
    const std::uint32_t b1 = std::min(b0 + kBlock, s1);
    const std::uint32_t count = block_geometry<false>(in, i, b0, b1, g);
    add_pair_forces(m[i], g, count, m, f, acc);
  }
}

#if defined(MAGBRUSH_AVX2_KERNELS)
// The scatter of the first `lanes` of four pairs' results in pair order, as the scalar loops do
// it: t added to the row's sums a, u to the partners' accumulators acc[j]. (The forces pass
// u = -g: x + (-g) is x - g exactly.)
[[gnu::always_inline]] inline void add_lanes(D4 t0, D4 t1, D4 t2, D4 u0, D4 u1, D4 u2,
                                             const std::uint32_t* j, int lanes, double& a0,
                                             double& a1, double& a2, Vec3* acc) {
  for (int l = 0; l < lanes; ++l) {
    a0 += t0[l];
    a1 += t1[l];
    a2 += t2[l];
    Vec3& aj = acc[j[l]];
    aj.x() += u0[l];
    aj.y() += u1[l];
    aj.z() += u2[l];
  }
}

// The last 1-3 partners of a row (count of them at j) as four: the missing lanes repeat the
// last partner (a valid particle, so every load stays in its array); their results are
// computed and left out of the scatter (add_lanes with `count` lanes), so the row's pairs go
// through the lanes' arithmetic, the baseline's operations in its order, as the full groups.
inline void pad_partners(const std::uint32_t* j, std::uint32_t count, std::uint32_t out[4]) {
  for (std::uint32_t l = 0; l < 4; ++l) out[l] = j[std::min(l, count - 1)];
}

// The first `lanes` doubles at p, the others 0 (masked: nothing past them is read).
__attribute__((target("avx2"), always_inline)) inline D4 load_lanes(const double* p, int lanes) {
  if (lanes == 4) return D4(_mm256_loadu_pd(p));
  const __m256i m =
      _mm256_set_epi64x(lanes > 3 ? -1 : 0, lanes > 2 ? -1 : 0, lanes > 1 ? -1 : 0, -1);
  return D4(_mm256_maskload_pd(p, m));
}

// What the AVX2 geometry of row i's listed slots starts from (row_forces_avx2,
// row_geometry_avx2): x_i and r_i, the minimum image's period and half-period, the cutoff scale.
struct RowLanes {
  D4 xi, yi, zi, ri, period[3], half[3], zero, scale, one;
};

__attribute__((target("avx2"), always_inline)) inline RowLanes row_lanes(const PairInput& in,
                                                                         std::uint32_t i) {
  using L = Lanes<D4>;
  RowLanes r;
  r.xi = L::splat(in.pos[i].x());
  r.yi = L::splat(in.pos[i].y());
  r.zi = L::splat(in.pos[i].z());
  r.ri = L::splat(in.rad[i]);
  for (int a = 0; a < 3; ++a) {
    r.period[a] = L::splat(in.period[a]);
    r.half[a] = L::splat(in.half[a]);
  }
  r.zero = L::splat(0.0);
  r.scale = L::splat(in.cutoff_scale);
  r.one = L::splat(1.0);
  return r;
}

// Four partners j of row i in lanes, as block_geometry does it per slot: d = x_i - x_j by
// minimum image (subtract the period when d > half of it, add it when d < -half), dd = |d|^2,
// t = r_i + r_j.
// The geometry of four listed slots (partners j) that both quads start from: the offsets d
// (minimum image), |d|^2, the contact distance t = r_i + r_j, which lanes couple (within
// the cutoff scale x t) and 1 / |d|.
struct LaneGeometry {
  D4 d[3], dd, t, inv_r;
  I4 coupled;
};

__attribute__((target("avx2"), always_inline)) inline LaneGeometry lane_geometry(
    const PairInput& in, const RowLanes& r, const std::uint32_t* j) {
  using L = Lanes<D4>;
  LaneGeometry g;
  D4* d = g.d;
  __m256d c0, c1, c2;
  load_vec3x4(in.pos[0].data(), j[0], j[1], j[2], j[3], c0, c1, c2);
  d[0] = r.xi - D4(c0);
  d[1] = r.yi - D4(c1);
  d[2] = r.zi - D4(c2);
  for (int a = 0; a < 3; ++a) {
    d[a] -= L::select(d[a] > r.half[a], r.period[a], r.zero);
    d[a] += L::select(d[a] < -r.half[a], r.period[a], r.zero);
  }
  g.dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  g.t = r.ri + D4(_mm256_set_pd(in.rad[j[3]], in.rad[j[2]], in.rad[j[1]], in.rad[j[0]]));
  const D4 cut = r.scale * g.t;
  g.coupled = g.dd < cut * cut;
  g.inv_r = r.one / L::sqrt(g.dd);
  return g;
}

// Four listed slots (partners j) of row_forces_avx2: the geometry, lane_pair_force() for the
// moments m, the forces of the pairs in the skin set to +0 (which changes no sum: x - 0 = x,
// and the row's own sum starts at +0), then the first `lanes` added in slot order.
__attribute__((target("avx2"), always_inline)) inline void forces_quad(
    const PairInput& in, const RowLanes& r, D4 mi0, D4 mi1, D4 mi2, const double* mom,
    const std::uint32_t* j, int lanes, double& f0, double& f1, double& f2, Vec3* acc) {
  using L = Lanes<D4>;
  const LaneGeometry lg = lane_geometry(in, r, j);
  const D4* d = lg.d;
  const D4 inv_r = lg.inv_r;
  const I4 coupled = lg.coupled;
  __m256d c0, c1, c2;
  load_vec3x4(mom, j[0], j[1], j[2], j[3], c0, c1, c2);
  D4 g0, g1, g2;
  lane_pair_force<D4>(mi0, mi1, mi2, D4(c0), D4(c1), D4(c2), d[0] * inv_r, d[1] * inv_r,
                      d[2] * inv_r, inv_r, g0, g1, g2);
  g0 = L::select(coupled, g0, r.zero);
  g1 = L::select(coupled, g1, r.zero);
  g2 = L::select(coupled, g2, r.zero);
  add_lanes(g0, g1, g2, -g0, -g1, -g2, j, lanes, f0, f1, f2, acc);
}

// The same for AVX2, four listed slots per iteration (forces_quad), the row's last 1-3 slots
// as one more, padded (pad_partners).
__attribute__((target("avx2"), noinline)) void row_forces_avx2(const PairInput& in, std::uint32_t i,
                                                               std::uint32_t s0, std::uint32_t s1,
                                                               const Vec3* m, double f[3],
                                                               Vec3* acc) {
  using L = Lanes<D4>;
  const RowLanes r = row_lanes(in, i);
  const double* mom = m[0].data();
  const D4 mi0 = L::splat(m[i].x()), mi1 = L::splat(m[i].y()), mi2 = L::splat(m[i].z());
  double f0 = f[0], f1 = f[1], f2 = f[2];
  std::uint32_t s = s0;
  for (; s + 4 <= s1; s += 4)
    forces_quad(in, r, mi0, mi1, mi2, mom, in.listed + s, 4, f0, f1, f2, acc);
  if (s < s1) {
    std::uint32_t j[4];
    pad_partners(in.listed + s, s1 - s, j);
    forces_quad(in, r, mi0, mi1, mi2, mom, j, static_cast<int>(s1 - s), f0, f1, f2, acc);
  }
  f[0] = f0;
  f[1] = f1;
  f[2] = f2;
}
#endif

// K_ij applied both ways for one coupled pair in lanes (coefficient c = beta s_i s_j / r^3,
// unit vector n, the unknowns x_i and x_j): t = K_ij x_j (to row i), u = K_ij x_i (to row j),
// K_ij v = c (3 n (n . v) - v).
template <class T>
[[gnu::always_inline]] inline void lane_product(T c, T nx, T ny, T nz, T xi0, T xi1, T xi2, T xj0,
                                                T xj1, T xj2, T& t0, T& t1, T& t2, T& u0, T& u1,
                                                T& u2) {
  using L = Lanes<T>;
  const T pj = L::splat(3.0) * c * (nx * xj0 + ny * xj1 + nz * xj2);
  t0 = pj * nx - c * xj0;
  t1 = pj * ny - c * xj1;
  t2 = pj * nz - c * xj2;
  const T pi = L::splat(3.0) * c * (nx * xi0 + ny * xi1 + nz * xi2);
  u0 = pi * nx - c * xi0;
  u1 = pi * ny - c * xi1;
  u2 = pi * nz - c * xi2;
}

// What a product's row reads: the coupled pairs' geometry, the scales s and the unknowns x.
struct ProductInput {
  PairView g;
  const double* s;
  const double* x;
  double beta;
};

// Row i's part of K x over its coupled pairs [k0, k1): K_ij x_j added to a (in pair order),
// K_ij x_i to acc[j].
inline void row_product_baseline(const ProductInput& in, std::uint32_t i, std::uint32_t k0,
                                 std::uint32_t k1, double a[3], Vec3* acc) {
  const double* x = in.x;
  const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2];
  const double bsi = in.beta * in.s[i];
  double a0 = a[0], a1 = a[1], a2 = a[2];
  for (std::uint32_t q = k0; q < k1; ++q) {
    const std::uint32_t j = in.g.col[q];
    const double ir = in.g.inv_r[q];
    const double c = bsi * in.s[j] * (ir * ir * ir);  // beta s_i s_j / r^3
    double t0, t1, t2, u0, u1, u2;
    lane_product<double>(c, in.g.nx[q], in.g.ny[q], in.g.nz[q], xi0, xi1, xi2, x[3 * j],
                         x[3 * j + 1], x[3 * j + 2], t0, t1, t2, u0, u1, u2);
    a0 += t0;
    a1 += t1;
    a2 += t2;
    Vec3& aj = acc[j];
    aj.x() += u0;
    aj.y() += u1;
    aj.z() += u2;
  }
  a[0] = a0;
  a[1] = a1;
  a[2] = a2;
}

// Row i's coupled pairs among its listed slots [s0, s1) and their geometry (block_geometry<true>),
// written at the front of `out`; returns their count.
inline std::uint32_t row_geometry_baseline(const PairInput& in, std::uint32_t i, std::uint32_t s0,
                                           std::uint32_t s1, const PairGeometry& out) {
  std::uint32_t k = 0;
  for (std::uint32_t b0 = s0; b0 < s1; b0 += kBlock) {
    const std::uint32_t b1 = std::min(b0 + kBlock, s1);
    const PairGeometry at{out.col + k, out.nx + k,    out.ny + k,
                          out.nz + k,  out.inv_r + k, out.inv_r_true + k};
    k += block_geometry<true>(in, i, b0, b1, at);
  }
  return k;
}

// The stored-geometry forces at the solve (pair_forces()) for row i's coupled pairs [0, count).
inline void row_stored_forces_baseline(const PairView& g, std::uint32_t count, const Vec3* m,
                                       std::uint32_t i, double f[3], Vec3* acc) {
  add_pair_forces(m[i], g, count, m, f, acc);
}

#if defined(MAGBRUSH_AVX2_KERNELS)
// Four coupled pairs q.. of row_product_avx2 (their partners j), the first `lanes` of them
// real: the geometry loaded from the arrays (masked past them), the partners' unknowns
// transposed into lanes, lane_product() in lanes, the results added in pair order.
__attribute__((target("avx2"), always_inline)) inline void product_quad(
    const ProductInput& in, std::uint32_t q, const std::uint32_t* j, int lanes, D4 xi0, D4 xi1,
    D4 xi2, D4 bsi, double& a0, double& a1, double& a2, Vec3* acc) {
  const D4 ir = load_lanes(in.g.inv_r + q, lanes);
  const D4 sj = D4(_mm256_set_pd(in.s[j[3]], in.s[j[2]], in.s[j[1]], in.s[j[0]]));
  const D4 c = bsi * sj * (ir * ir * ir);
  __m256d c0, c1, c2;
  load_vec3x4(in.x, j[0], j[1], j[2], j[3], c0, c1, c2);
  D4 t0, t1, t2, u0, u1, u2;
  lane_product<D4>(c, load_lanes(in.g.nx + q, lanes), load_lanes(in.g.ny + q, lanes),
                   load_lanes(in.g.nz + q, lanes), xi0, xi1, xi2, D4(c0), D4(c1), D4(c2), t0, t1,
                   t2, u0, u1, u2);
  add_lanes(t0, t1, t2, u0, u1, u2, j, lanes, a0, a1, a2, acc);
}

// row_product_baseline() for AVX2: four coupled pairs per iteration (product_quad), the row's
// last 1-3 pairs as one more, padded.
__attribute__((target("avx2"), noinline)) void row_product_avx2(const ProductInput& in,
                                                                std::uint32_t i, std::uint32_t k0,
                                                                std::uint32_t k1, double a[3],
                                                                Vec3* acc) {
  using L = Lanes<D4>;
  const double* x = in.x;
  const D4 xi0 = L::splat(x[3 * i]), xi1 = L::splat(x[3 * i + 1]), xi2 = L::splat(x[3 * i + 2]);
  const D4 bsi = L::splat(in.beta * in.s[i]);
  double a0 = a[0], a1 = a[1], a2 = a[2];
  std::uint32_t q = k0;
  for (; q + 4 <= k1; q += 4) {
    product_quad(in, q, in.g.col + q, 4, xi0, xi1, xi2, bsi, a0, a1, a2, acc);
  }
  if (q < k1) {
    std::uint32_t j[4];
    pad_partners(in.g.col + q, k1 - q, j);
    product_quad(in, q, j, static_cast<int>(k1 - q), xi0, xi1, xi2, bsi, a0, a1, a2, acc);
  }
  a[0] = a0;
  a[1] = a1;
  a[2] = a2;
}

// Four listed slots (partners j) of row_geometry_avx2 in lanes (the operations of
// block_geometry<true>), the coupled ones among the first `lanes` written at out[k..] in slot
// order; returns the new k.
__attribute__((target("avx2"), always_inline)) inline std::uint32_t geometry_quad(
    const PairInput& in, const RowLanes& r, const std::uint32_t* j, int lanes, std::uint32_t k,
    const PairGeometry& out) {
  using L = Lanes<D4>;
  const LaneGeometry lg = lane_geometry(in, r, j);
  const D4* d = lg.d;
  const D4 dd = lg.dd, t = lg.t, inv_r = lg.inv_r;
  const I4 coupled = lg.coupled;
  const D4 nx = d[0] * inv_r, ny = d[1] * inv_r, nz = d[2] * inv_r;
  // Overlapping beads couple as if touching (block_geometry<true>).
  const D4 ir = L::select(dd < t * t, r.one / t, inv_r);
  for (int l = 0; l < lanes; ++l) {
    out.col[k] = j[l];
    out.nx[k] = nx[l];
    out.ny[k] = ny[l];
    out.nz[k] = nz[l];
    out.inv_r[k] = ir[l];
    out.inv_r_true[k] = inv_r[l];
    k += coupled[l] ? 1 : 0;
  }
  return k;
}

// row_geometry_baseline() for AVX2: four listed slots per iteration (geometry_quad), the row's
// last 1-3 as one more, padded.
__attribute__((target("avx2"), noinline)) std::uint32_t row_geometry_avx2(const PairInput& in,
                                                                          std::uint32_t i,
                                                                          std::uint32_t s0,
                                                                          std::uint32_t s1,
                                                                          const PairGeometry& out) {
  const RowLanes r = row_lanes(in, i);
  std::uint32_t k = 0;
  std::uint32_t s = s0;
  for (; s + 4 <= s1; s += 4) k = geometry_quad(in, r, in.listed + s, 4, k, out);
  if (s < s1) {
    std::uint32_t j[4];
    pad_partners(in.listed + s, s1 - s, j);
    k = geometry_quad(in, r, j, static_cast<int>(s1 - s), k, out);
  }
  return k;
}

// Four coupled pairs q.. of row_stored_forces_avx2 (partners j, the first `lanes` real):
// lane_pair_force() on the stored geometry (masked past them), added in pair order.
__attribute__((target("avx2"), always_inline)) inline void stored_forces_quad(
    const PairView& g, std::uint32_t q, const std::uint32_t* j, int lanes, const double* mom,
    D4 mi0, D4 mi1, D4 mi2, double& f0, double& f1, double& f2, Vec3* acc) {
  __m256d c0, c1, c2;
  load_vec3x4(mom, j[0], j[1], j[2], j[3], c0, c1, c2);
  D4 g0, g1, g2;
  lane_pair_force<D4>(mi0, mi1, mi2, D4(c0), D4(c1), D4(c2), load_lanes(g.nx + q, lanes),
                      load_lanes(g.ny + q, lanes), load_lanes(g.nz + q, lanes),
                      load_lanes(g.inv_r + q, lanes), g0, g1, g2);
  add_lanes(g0, g1, g2, -g0, -g1, -g2, j, lanes, f0, f1, f2, acc);
}

// row_stored_forces_baseline() for AVX2: lane_pair_force() on four coupled pairs at a time, the
// row's last 1-3 as one more, padded.
__attribute__((target("avx2"), noinline)) void row_stored_forces_avx2(const PairView& g,
                                                                      std::uint32_t count,
                                                                      const Vec3* m,
                                                                      std::uint32_t i, double f[3],
                                                                      Vec3* acc) {
  using L = Lanes<D4>;
  const double* mom = m[0].data();
  const D4 mi0 = L::splat(m[i].x()), mi1 = L::splat(m[i].y()), mi2 = L::splat(m[i].z());
  double f0 = f[0], f1 = f[1], f2 = f[2];
  std::uint32_t q = 0;
  for (; q + 4 <= count; q += 4) {
    stored_forces_quad(g, q, g.col + q, 4, mom, mi0, mi1, mi2, f0, f1, f2, acc);
  }
  if (q < count) {
    std::uint32_t j[4];
    pad_partners(g.col + q, count - q, j);
    stored_forces_quad(g, q, j, static_cast<int>(count - q), mom, mi0, mi1, mi2, f0, f1, f2, acc);
  }
  f[0] = f0;
  f[1] = f1;
  f[2] = f2;
}
#endif

// The kernels of this CPU (AVX2 where built and available, else the baseline).
struct Kernels {
  bool avx2 = use_avx2_kernels();
  void product(const ProductInput& in, std::uint32_t i, std::uint32_t k0, std::uint32_t k1,
               double a[3], Vec3* acc) const {
#if defined(MAGBRUSH_AVX2_KERNELS)
    if (avx2) return row_product_avx2(in, i, k0, k1, a, acc);
#endif
    row_product_baseline(in, i, k0, k1, a, acc);
  }
  std::uint32_t geometry(const PairInput& in, std::uint32_t i, std::uint32_t s0, std::uint32_t s1,
                         const PairGeometry& out) const {
#if defined(MAGBRUSH_AVX2_KERNELS)
    if (avx2) return row_geometry_avx2(in, i, s0, s1, out);
#endif
    return row_geometry_baseline(in, i, s0, s1, out);
  }
  void stored_forces(const PairView& g, std::uint32_t count, const Vec3* m, std::uint32_t i,
                     double f[3], Vec3* acc) const {
#if defined(MAGBRUSH_AVX2_KERNELS)
    if (avx2) return row_stored_forces_avx2(g, count, m, i, f, acc);
#endif
    row_stored_forces_baseline(g, count, m, i, f, acc);
  }
  void forces_at(const PairInput& in, std::uint32_t i, std::uint32_t s0, std::uint32_t s1,
                 const Vec3* m, double f[3], Vec3* acc) const {
#if defined(MAGBRUSH_AVX2_KERNELS)
    if (avx2) return row_forces_avx2(in, i, s0, s1, m, f, acc);
#endif
    row_forces_baseline(in, i, s0, s1, m, f, acc);
  }
};

}  // namespace

void DipoleCoupling::build(const ParticleStore& p, const Box& box, const PairRows& rows,
                           double beta, double cutoff_scale) {
  beta_ = beta;
  build_impl<false>(p, box, rows, cutoff_scale, nullptr, nullptr);
}

void DipoleCoupling::build_and_apply(const ParticleStore& p, const Box& box,
                                     const NeighborList& list, double beta, double cutoff_scale,
                                     const double* x, double* y) {
  beta_ = beta;
  build_impl<true>(p, box, PairRows::of(list), cutoff_scale, x, y);
  applications_ = 1;
}

template <bool kApply>
void DipoleCoupling::build_impl(const ParticleStore& p, const Box& box, const PairRows& rows,
                                double cutoff_scale, const double* x, double* y) {
  const std::size_t n = p.size();
  scale_.resize(n);
  for (std::size_t i = 0; i < n; ++i) scale_[i] = p.radius[i] * std::sqrt(p.radius[i]);
  offsets_ = rows.offsets->data();
  const std::size_t slots = rows.neighbors->size();
  for (auto* v : {&nx_, &ny_, &nz_, &inv_r_, &inv_r_true_}) v->resize(slots);
  col_.resize(slots);
  row_end_.resize(n);
  partition_.reset_if_changed(*rows.offsets, *rows.neighbors, rows.version, omp_get_max_threads());
  const PairInput in(p, box, rows, cutoff_scale);
  const Kernels kernels;
  const ProductInput product{
      PairView{col_.data(), nx_.data(), ny_.data(), nz_.data(), inv_r_.data()}, scale_.data(), x,
      beta_};
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    // The pairs within the cutoff are packed at the front of the row's slots.
    const std::uint32_t k0 = offsets_[i];
    const PairGeometry out{col_.data() + k0, nx_.data() + k0,    ny_.data() + k0,
                           nz_.data() + k0,  inv_r_.data() + k0, inv_r_true_.data() + k0};
    const std::uint32_t k = k0 + kernels.geometry(in, i, k0, offsets_[i + 1], out);
    row_end_[i] = k;
    if constexpr (kApply) {
      double a[3] = {0.0, 0.0, 0.0};
      kernels.product(product, i, k0, k, a, acc.data());
      acc[i] += Vec3(a[0], a[1], a[2]);
    }
  };
  // y = x - K x, the product's last step, as each particle's sum is formed.
  for_each_pair_scatter(partition_, n, row, [x, y](std::size_t k, const Vec3& s) {
    if constexpr (kApply) {
      for (int c = 0; c < 3; ++c) y[3 * k + c] = x[3 * k + c] - s[c];
    }
  });
  std::size_t coupled = 0;
  for (std::size_t i = 0; i < n; ++i) coupled += row_end_[i] - offsets_[i];
  coupled_pairs_ = coupled;
  applications_ = 0;
}

void DipoleCoupling::apply(const double* x, double* y) const {
  const std::size_t n = size();
  ++applications_;
  const Kernels kernels;
  const ProductInput in{PairView{col_.data(), nx_.data(), ny_.data(), nz_.data(), inv_r_.data()},
                        scale_.data(), x, beta_};
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    double a[3] = {0.0, 0.0, 0.0};
    kernels.product(in, i, offsets_[i], row_end_[i], a, acc.data());
    acc[i] += Vec3(a[0], a[1], a[2]);
  };
  for_each_pair_scatter(partition_, n, row, [x, y](std::size_t k, const Vec3& s) {
    for (int c = 0; c < 3; ++c) y[3 * k + c] = x[3 * k + c] - s[c];  // y = x - K x
  });
}

namespace {
// out[k] = s and, with add, the total force of ForceAdd (the expression as the models wrote it:
// the same bits).
inline void store_force(Vec3* out, const ForceAdd* add, const Vec3* m, std::size_t k,
                        const Vec3& s) {
  out[k] = s;
  if (add == nullptr) return;
  if (add->extra != nullptr) {
    add->force[k] += add->field[k].grad_B_T_per_m * m[k] + (s + add->extra[k]);
  } else {
    add->force[k] += add->field[k].grad_B_T_per_m * m[k] + s;
  }
}
}  // namespace

void DipoleCoupling::pair_forces(const std::vector<Vec3>& m, std::vector<Vec3>& out,
                                 const ForceAdd* add) const {
  stored_pair_forces(inv_r_.data(), m, out, add);
}

void DipoleCoupling::pair_forces_at_build(const std::vector<Vec3>& m, std::vector<Vec3>& out,
                                          const ForceAdd* add) const {
  stored_pair_forces(inv_r_true_.data(), m, out, add);
}

void DipoleCoupling::stored_pair_forces(const double* inv_r, const std::vector<Vec3>& m,
                                        std::vector<Vec3>& out, const ForceAdd* add) const {
  const std::size_t n = size();
  out.resize(n);
  const Kernels kernels;
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    double f[3] = {0.0, 0.0, 0.0};
    const std::uint32_t k0 = offsets_[i];
    const PairView g{col_.data() + k0, nx_.data() + k0, ny_.data() + k0, nz_.data() + k0,
                     inv_r + k0};
    kernels.stored_forces(g, row_end_[i] - k0, m.data(), i, f, acc.data());
    acc[i] += Vec3(f[0], f[1], f[2]);
  };
  Vec3* o = out.data();
  const Vec3* mm = m.data();
  for_each_pair_scatter(partition_, n, row, [o, add, mm](std::size_t k, const Vec3& s) {
    store_force(o, add, mm, k, s);
  });
}

void DipoleCoupling::pair_forces_at(const ParticleStore& p, const Box& box, const PairRows& rows,
                                    double cutoff_scale, const std::vector<Vec3>& m,
                                    std::vector<Vec3>& out, const ForceAdd* add) {
  const std::size_t n = p.size();
  force_partition_.reset_if_changed(*rows.offsets, *rows.neighbors, rows.version,
                                    omp_get_max_threads());
  out.resize(n);
  const std::uint32_t* offsets = rows.offsets->data();
  const PairInput in(p, box, rows, cutoff_scale);
  const Kernels kernels;
  auto row = [&](std::uint32_t i, std::vector<Vec3>& acc) {
    double f[3] = {0.0, 0.0, 0.0};
    kernels.forces_at(in, i, offsets[i], offsets[i + 1], m.data(), f, acc.data());
    acc[i] += Vec3(f[0], f[1], f[2]);
  };
  Vec3* o = out.data();
  const Vec3* mm = m.data();
  for_each_pair_scatter(force_partition_, n, row, [o, add, mm](std::size_t k, const Vec3& s) {
    store_force(o, add, mm, k, s);
  });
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
