// The lane functions on 4-double vectors (D4 below, and the law templates of the headers
// instantiated on it) are only ever inlined into the AVX2 pass, so the ABI of passing 32-byte
// vectors without AVX, which GCC warns about, never applies.
#pragma GCC diagnostic ignored "-Wpsabi"

#include "forces/particle_contacts.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/error.h"
#include "core/lanes_avx2.h"
#include "core/phase_timer.h"
#include "forces/linear_contact.h"
#include "forces/voigt_contact.h"
#include "particles/displacement.h"

namespace magbrush {

double damped_critical_time_step(double omega0_per_s, double zeta) {
  return 2.0 / omega0_per_s * (std::sqrt(1.0 + zeta * zeta) - zeta);
}

template <class Law>
ParticleContacts<Law>::ParticleContacts(const Law& law, const VanDerWaalsParams& vdw, double skin_m,
                                        double near_skin_m)
    : law_(law),
      vdw_(vdw),
      list_(NeighborSettings{.radius_scale = 1.0, .extra_m = vdw_.reach_m(), .skin_m = skin_m}),
      near_skin_m_(near_skin_m) {
  require_range("near_skin_m", near_skin_m, 0.0, std::numeric_limits<double>::infinity());
}

// What the pair pass reads: particle arrays, the list, and the periodic lengths.
struct PairInputs {
  const PaddedSphere* sph;
  const double* vel;  // 3 per particle
  const double* omg;  // 3 per particle
  const double* inv_m;
  const std::uint32_t* row;  // per slot
  const std::uint32_t* nbr;  // per slot
  double* sx;                // springs, per slot (in and out)
  double* sy;
  double* sz;
  // Per axis: the periodic lengths (periodic_lengths()).
  double len[3];
  double half[3];
};

// The geometry and kinematics of one pair, on lane type T (double, or four pairs at once).
template <class T>
struct PairGeometry {
  T nx, ny, nz;  // unit normal, from j to i
  T overlap;     // r_i + r_j - |x_i - x_j| (< 0 apart)
  T r_eff, m_eff;
  T vx, vy, vz;  // relative velocity of the contact points
};

// Minimum image of (dx, dy, dz), as Box::minimum_image (|d| < 1.5 L), as selects: len and half
// are the box length and half of it on periodic axes, 0 and +inf on the others (see
// periodic_lengths()), so that the same selects leave those components alone.
template <class T>
[[gnu::always_inline]] inline void minimum_image_lanes(T& dx, T& dy, T& dz, const T (&len)[3],
                                                       const T (&half)[3]) {
  using L = Lanes<T>;
  const T zero = L::splat(0.0);
  dx = dx - L::select(dx > half[0], len[0], zero);
  dx = dx + L::select(dx < -half[0], len[0], zero);
  dy = dy - L::select(dy > half[1], len[1], zero);
  dy = dy + L::select(dy < -half[1], len[1], zero);
  dz = dz - L::select(dz > half[2], len[2], zero);
  dz = dz + L::select(dz < -half[2], len[2], zero);
}

inline void periodic_lengths(const Box& box, double (&len)[3], double (&half)[3]) {
  for (int a = 0; a < 3; ++a) {
    len[a] = box.periodic[a] ? box.hi[a] - box.lo[a] : 0.0;
    half[a] = box.periodic[a] ? 0.5 * len[a] : std::numeric_limits<double>::infinity();
  }
}

// PairGeometry's fields, the values per pair in PairResults::geometry between the two loops.
constexpr int kGeometryFields = 9;
static_assert(sizeof(PairGeometry<double>) == kGeometryFields * sizeof(double));

void PairResults::reserve(std::size_t pairs) {
  if (fx.size() < pairs) {
    for (auto* v : {&fx, &fy, &fz, &tx, &ty, &tz, &overlap}) v->resize(pairs);
    geometry.resize(kGeometryFields * pairs);
  }
}

template <class T>
[[gnu::always_inline]] inline PairGeometry<T> lane_geometry(
    const T (&len)[3], const T (&half)[3], T xi, T yi, T zi, T ri, T xj, T yj, T zj, T rj, T inv_mi,
    T inv_mj, T vix, T viy, T viz, T vjx, T vjy, T vjz, T wix, T wiy, T wiz, T wjx, T wjy, T wjz) {
  using L = Lanes<T>;
  T dx = xi - xj, dy = yi - yj, dz = zi - zj;
  minimum_image_lanes(dx, dy, dz, len, half);
  const T dist = L::sqrt(dx * dx + dy * dy + dz * dz);
  // One division for both 1/dist and m* = 1 / (1/m_i + 1/m_j).
  const T ims = inv_mi + inv_mj;
  const T q = L::splat(1.0) / (dist * ims);
  const T inv_dist = q * ims;
  PairGeometry<T> g;
  g.m_eff = q * dist;
  g.nx = dx * inv_dist, g.ny = dy * inv_dist, g.nz = dz * inv_dist;
  const T rsum = ri + rj;
  g.overlap = rsum - dist;
  g.r_eff = ri * rj / rsum;  // dead (and dropped) for laws without it
  // Relative velocity of the contact points: i's at x_i - r_i n, j's at x_j + r_j n:
  // v_rel = v_i - v_j - (r_i w_i + r_j w_j) x n.
  const T wsx = ri * wix + rj * wjx;
  const T wsy = ri * wiy + rj * wjy;
  const T wsz = ri * wiz + rj * wjz;
  g.vx = (vix - vjx) - (wsy * g.nz - wsz * g.ny);
  g.vy = (viy - vjy) - (wsz * g.nx - wsx * g.nz);
  g.vz = (viz - vjz) - (wsx * g.ny - wsy * g.nx);
  return g;
}

// The law on a pair's geometry: the force on i, n x F_t (the torques are -r_i and -r_j times
// it), the overlap and the new spring. A pair not touching (overlap <= 0) gets a reset spring
// and zero force, plus the attraction when van der Waals is on (zero beyond its cutoff gap).
// Returns the touching mask.
template <bool kVdw, class T, class Law>
[[gnu::always_inline]] inline auto lane_law(const Law& law, const VanDerWaals& vdw, double mu,
                                            double dt, const PairGeometry<T>& g, T& s_x, T& s_y,
                                            T& s_z, T& fx, T& fy, T& fz, T& tx, T& ty, T& tz) {
  using L = Lanes<T>;
  const T zero = L::splat(0.0);
  const auto touching = g.overlap > zero;
  const T safe_overlap = L::select(touching, g.overlap, zero);
  T f_n, ftx, fty, ftz;
  voigt_force_xyz(g.nx, g.ny, g.nz, safe_overlap, g.vx, g.vy, g.vz,
                  law.coefficients(safe_overlap, g.r_eff, g.m_eff), mu, dt, s_x, s_y, s_z, f_n, ftx,
                  fty, ftz);
  f_n = L::select(touching, f_n, zero);
  ftx = L::select(touching, ftx, zero);
  fty = L::select(touching, fty, zero);
  ftz = L::select(touching, ftz, zero);
  s_x = L::select(touching, s_x, zero);
  s_y = L::select(touching, s_y, zero);
  s_z = L::select(touching, s_z, zero);
  if constexpr (kVdw) {
    f_n = f_n -
          vdw.attraction_select(-g.overlap, L::splat(2.0) * g.r_eff);  // 2R* = d_i d_j/(d_i+d_j)
  }
  fx = f_n * g.nx + ftx;
  fy = f_n * g.ny + fty;
  fz = f_n * g.nz + ftz;
  tx = g.ny * ftz - g.nz * fty;
  ty = g.nz * ftx - g.nx * ftz;
  tz = g.nx * fty - g.ny * ftx;
  return touching;
}

// Pass 1 of the pair loop: the contact law and the attraction over the slots [s0, s1), one
// SIMD lane per listed pair, results from out_offset on. No branches and no conditional
// arithmetic, so it vectorises on the baseline x86-64 SSE2 (the compiler gathers the
// inputs). Returns the pairs touching.
template <bool kVdw, class Law>
[[gnu::always_inline]] inline std::uint32_t pair_pass(const Law& law_in, const VanDerWaals& vdw_in,
                                                      double dt, const PairInputs& in,
                                                      std::uint32_t s0, std::uint32_t s1,
                                                      PairResults& out,
                                                      std::uint32_t out_offset = 0) {
  const Law law = law_in;          // local copies: the stores below cannot alias them, so the
  const VanDerWaals vdw = vdw_in;  // law's constants (1 / k_t, ...) stay out of the loop
  const double mu = law.friction();
  const PaddedSphere* __restrict sph = in.sph;
  const double* __restrict vel = in.vel;
  const double* __restrict omg = in.omg;
  const double* __restrict inv_m = in.inv_m;
  const std::uint32_t* __restrict row = in.row + s0;
  const std::uint32_t* __restrict nbr = in.nbr + s0;
  double* __restrict sx = in.sx + s0;
  double* __restrict sy = in.sy + s0;
  double* __restrict sz = in.sz + s0;
  const double len[3] = {in.len[0], in.len[1], in.len[2]};
  const double half[3] = {in.half[0], in.half[1], in.half[2]};
  double* __restrict fx = out.fx.data() + out_offset;
  double* __restrict fy = out.fy.data() + out_offset;
  double* __restrict fz = out.fz.data() + out_offset;
  double* __restrict tx = out.tx.data() + out_offset;
  double* __restrict ty = out.ty.data() + out_offset;
  double* __restrict tz = out.tz.data() + out_offset;
  double* __restrict ov = out.overlap.data() + out_offset;
  const std::uint32_t m = s1 - s0;
  std::uint32_t touching_pairs = 0;
  // Two loops, geometry then law, through buffers (as the AVX2 pass, for the same reason).
  double* __restrict g_nx = out.geometry.data();
  double* __restrict g_ny = g_nx + m;
  double* __restrict g_nz = g_ny + m;
  double* __restrict g_ov = g_nz + m;
  double* __restrict g_re = g_ov + m;
  double* __restrict g_me = g_re + m;
  double* __restrict g_vx = g_me + m;
  double* __restrict g_vy = g_vx + m;
  double* __restrict g_vz = g_vy + m;
#pragma omp simd
  for (std::uint32_t k = 0; k < m; ++k) {
    const std::uint32_t i = row[k], j = nbr[k];
    const PairGeometry<double> g =
        lane_geometry(len, half, sph[i].x, sph[i].y, sph[i].z, sph[i].r, sph[j].x, sph[j].y,
                      sph[j].z, sph[j].r, inv_m[i], inv_m[j], vel[3 * i], vel[3 * i + 1],
                      vel[3 * i + 2], vel[3 * j], vel[3 * j + 1], vel[3 * j + 2], omg[3 * i],
                      omg[3 * i + 1], omg[3 * i + 2], omg[3 * j], omg[3 * j + 1], omg[3 * j + 2]);
    g_nx[k] = g.nx, g_ny[k] = g.ny, g_nz[k] = g.nz, g_ov[k] = g.overlap;
    g_re[k] = g.r_eff, g_me[k] = g.m_eff, g_vx[k] = g.vx, g_vy[k] = g.vy, g_vz[k] = g.vz;
  }
#pragma omp simd reduction(+ : touching_pairs)
  for (std::uint32_t k = 0; k < m; ++k) {
    const PairGeometry<double> g{g_nx[k], g_ny[k], g_nz[k], g_ov[k], g_re[k],
                                 g_me[k], g_vx[k], g_vy[k], g_vz[k]};
    double s_x = sx[k], s_y = sy[k], s_z = sz[k];
    const bool touching = lane_law<kVdw>(law, vdw, mu, dt, g, s_x, s_y, s_z, fx[k], fy[k], fz[k],
                                         tx[k], ty[k], tz[k]);
    ov[k] = g.overlap;
    sx[k] = s_x;
    sy[k] = s_y;
    sz[k] = s_z;
    touching_pairs += touching ? 1u : 0u;
  }
  return touching_pairs;
}

// The same pass written for AVX2 (four pairs per iteration), on x86-64 builds for the
// baseline, chosen at run time by the CPU: the particle records are loaded whole and
// transposed into lanes instead of gathered value by value. Every lane runs lane_geometry()
// and lane_law(), the code of the baseline pass, and AVX2 without fused multiply-adds rounds each
// operation as SSE2 does, so the results do not depend on the CPU.
#if defined(MAGBRUSH_AVX2_KERNELS)
// The inputs of the four pairs at k0 in lanes.
struct PairGroup {
  D4 xi, yi, zi, ri, xj, yj, zj, rj, inv_mi, inv_mj;
  D4 vix, viy, viz, vjx, vjy, vjz, wix, wiy, wiz, wjx, wjy, wjz;
};

__attribute__((target("avx2"), always_inline)) inline PairGroup load_group(
    const PaddedSphere* sph, const double* vel, const double* omg, const double* inv_m,
    const std::uint32_t* row, const std::uint32_t* nbr, std::uint32_t k0) {
  using V = __m256d;
  PairGroup g;
  const std::uint32_t i0 = row[k0], i1 = row[k0 + 1], i2 = row[k0 + 2], i3 = row[k0 + 3];
  const std::uint32_t j0 = nbr[k0], j1 = nbr[k0 + 1], j2 = nbr[k0 + 2], j3 = nbr[k0 + 3];
  V c0, c1, c2, c3;
  transpose4(_mm256_load_pd(&sph[i0].x), _mm256_load_pd(&sph[i1].x), _mm256_load_pd(&sph[i2].x),
             _mm256_load_pd(&sph[i3].x), c0, c1, c2, c3);
  g.xi = D4(c0), g.yi = D4(c1), g.zi = D4(c2), g.ri = D4(c3);
  transpose4(_mm256_load_pd(&sph[j0].x), _mm256_load_pd(&sph[j1].x), _mm256_load_pd(&sph[j2].x),
             _mm256_load_pd(&sph[j3].x), c0, c1, c2, c3);
  g.xj = D4(c0), g.yj = D4(c1), g.zj = D4(c2), g.rj = D4(c3);
  load_vec3x4(vel, i0, i1, i2, i3, c0, c1, c2);
  g.vix = D4(c0), g.viy = D4(c1), g.viz = D4(c2);
  load_vec3x4(vel, j0, j1, j2, j3, c0, c1, c2);
  g.vjx = D4(c0), g.vjy = D4(c1), g.vjz = D4(c2);
  load_vec3x4(omg, i0, i1, i2, i3, c0, c1, c2);
  g.wix = D4(c0), g.wiy = D4(c1), g.wiz = D4(c2);
  load_vec3x4(omg, j0, j1, j2, j3, c0, c1, c2);
  g.wjx = D4(c0), g.wjy = D4(c1), g.wjz = D4(c2);
  g.inv_mi = D4(_mm256_set_pd(inv_m[i3], inv_m[i2], inv_m[i1], inv_m[i0]));
  g.inv_mj = D4(_mm256_set_pd(inv_m[j3], inv_m[j2], inv_m[j1], inv_m[j0]));
  return g;
}

template <bool kVdw, class Law>
__attribute__((target("avx2"), noinline)) std::uint32_t pair_pass_avx2(
    const Law& law_in, const VanDerWaals& vdw_in, double dt, const PairInputs& in, std::uint32_t s0,
    std::uint32_t s1, PairResults& out) {
  using V = __m256d;
  const Law law = law_in;
  const VanDerWaals vdw = vdw_in;
  const double mu = law.friction();
  const std::uint32_t* row = in.row + s0;
  const std::uint32_t* nbr = in.nbr + s0;
  double* sx = in.sx + s0;
  double* sy = in.sy + s0;
  double* sz = in.sz + s0;
  const std::uint32_t m = s1 - s0;
  std::uint32_t touching_pairs = 0;
  using L = Lanes<D4>;
  const D4 len[3] = {L::splat(in.len[0]), L::splat(in.len[1]), L::splat(in.len[2])};
  const D4 half[3] = {L::splat(in.half[0]), L::splat(in.half[1]), L::splat(in.half[2])};
  // Two loops over the block, geometry then law, through buffers in L1: each iteration's chain
  // of dependent operations (square root, division; law, square root, division) is half as
  // long, so more iterations overlap in the out-of-order window than in one fused loop.
  const std::uint32_t m4 = m / 4 * 4;
  double* __restrict geo = out.geometry.data();  // per group of 4: the fields x 4 lanes
  for (std::uint32_t k = 0; k < m4; k += 4) {
    const PairGroup p = load_group(in.sph, in.vel, in.omg, in.inv_m, row, nbr, k);
    const PairGeometry<D4> g = lane_geometry(
        len, half, p.xi, p.yi, p.zi, p.ri, p.xj, p.yj, p.zj, p.rj, p.inv_mi, p.inv_mj, p.vix, p.viy,
        p.viz, p.vjx, p.vjy, p.vjz, p.wix, p.wiy, p.wiz, p.wjx, p.wjy, p.wjz);
    double* at = geo + kGeometryFields * k;
    const D4 fields[kGeometryFields] = {g.nx,    g.ny, g.nz, g.overlap, g.r_eff,
                                        g.m_eff, g.vx, g.vy, g.vz};
    for (int f = 0; f < kGeometryFields; ++f) _mm256_storeu_pd(at + 4 * f, V(fields[f]));
  }
  for (std::uint32_t q = 0; q < m4; q += 4) {
    const double* at = geo + kGeometryFields * q;
    D4 f[kGeometryFields];
    for (int c = 0; c < kGeometryFields; ++c) f[c] = D4(_mm256_loadu_pd(at + 4 * c));
    const PairGeometry<D4> g{f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]};
    D4 s_x = D4(_mm256_loadu_pd(sx + q)), s_y = D4(_mm256_loadu_pd(sy + q)),
       s_z = D4(_mm256_loadu_pd(sz + q));
    D4 fx, fy, fz, tx, ty, tz;
    const I4 touching =
        lane_law<kVdw, D4>(law, vdw, mu, dt, g, s_x, s_y, s_z, fx, fy, fz, tx, ty, tz);
    _mm256_storeu_pd(sx + q, V(s_x));
    _mm256_storeu_pd(sy + q, V(s_y));
    _mm256_storeu_pd(sz + q, V(s_z));
    _mm256_storeu_pd(out.fx.data() + q, V(fx));
    _mm256_storeu_pd(out.fy.data() + q, V(fy));
    _mm256_storeu_pd(out.fz.data() + q, V(fz));
    _mm256_storeu_pd(out.tx.data() + q, V(tx));
    _mm256_storeu_pd(out.ty.data() + q, V(ty));
    _mm256_storeu_pd(out.tz.data() + q, V(tz));
    _mm256_storeu_pd(out.overlap.data() + q, V(g.overlap));
    touching_pairs += static_cast<std::uint32_t>(
        __builtin_popcount(_mm256_movemask_pd(_mm256_castsi256_pd(__m256i(touching)))));
  }
  // The last pairs of the block: the baseline pass (the same operations per pair).
  return touching_pairs + pair_pass<kVdw>(law, vdw, dt, in, s0 + m4, s1, out, m4);
}
#endif

namespace {
bool use_avx2() { return use_avx2_kernels(); }
}  // namespace

void set_pair_kernel(PairKernel kernel) {
  g_baseline_kernels_only = kernel == PairKernel::kBaseline;
}

const char* pair_kernel_name() { return use_avx2() ? "avx2" : "baseline"; }

template <bool kVdw, class Law>
std::uint32_t pair_pass_dispatch(bool avx2, const Law& law, const VanDerWaals& vdw, double dt,
                                 const PairInputs& in, std::uint32_t s0, std::uint32_t s1,
                                 PairResults& out) {
#if defined(MAGBRUSH_AVX2_KERNELS)
  if (avx2) return pair_pass_avx2<kVdw>(law, vdw, dt, in, s0, s1, out);
#endif
  (void)avx2;
  return pair_pass<kVdw>(law, vdw, dt, in, s0, s1, out);
}

template <class Law>
std::vector<Vec3> ParticleContacts<Law>::springs() const {
  std::vector<Vec3> s(spring_x_.size());
  for (std::size_t k = 0; k < s.size(); ++k) s[k] = Vec3(spring_x_[k], spring_y_[k], spring_z_[k]);
  if (near_valid_) {  // the near list holds the current springs of its pairs
    for (std::size_t e = 0; e < near_slot_.size(); ++e) {
      s[near_slot_[e]] = Vec3(near_sx_[e], near_sy_[e], near_sz_[e]);
    }
  }
  return s;
}

template <class Law>
void ParticleContacts<Law>::set_springs(const std::vector<Vec3>& springs) {
  if (springs.size() != list_.num_pairs()) {
    throw Error(Code::kInternal, "set_springs: " + std::to_string(springs.size()) +
                                     " springs for " + std::to_string(list_.num_pairs()) +
                                     " listed pairs");
  }
  spring_x_.resize(springs.size());
  spring_y_.resize(springs.size());
  spring_z_.resize(springs.size());
  for (std::size_t k = 0; k < springs.size(); ++k) {
    spring_x_[k] = springs[k].x();
    spring_y_[k] = springs[k].y();
    spring_z_[k] = springs[k].z();
  }
  near_valid_ = false;  // filtered again, with these springs, at the next compute()
}

// Brings the neighbour list up to date if the near list could miss pairs, then filters the
// near list from it. Runs when the near list (or, without one, the neighbour list) is no longer
// valid (see the header comment), or on a stale list.
template <class Law>
void ParticleContacts<Law>::filter_near_list(const ParticleStore& p, const Box& box) {
  const std::size_t n = p.size();
  const double skin = list_.settings().skin_m;
  const bool near_on = near_skin_m_ < skin;
  // The springs back into the list's slots (each slot at most once: in parallel).
  if (near_valid_) {
#pragma omp parallel for schedule(static)
    for (std::size_t e = 0; e < near_slot_.size(); ++e) {
      spring_x_[near_slot_[e]] = near_sx_[e];
      spring_y_[near_slot_[e]] = near_sy_[e];
      spring_z_[near_slot_[e]] = near_sz_[e];
    }
  }
  // Valid while the near list's pairs move up to near_skin further (its own test, compute()).
  if (list_.refresh(p, box, near_on ? near_skin_m_ : 0.0) != ListChange::kNone) {
    // Carry each pair's spring over to its new slot; new pairs start unloaded.
    const std::size_t pairs = list_.num_pairs();
    std::vector<double> mx(pairs, 0.0), my(pairs, 0.0), mz(pairs, 0.0);
    const auto& prev = list_.previous_slot();
#pragma omp parallel for schedule(static)
    for (std::size_t s = 0; s < pairs; ++s) {
      if (prev[s] != NeighborList::kNoSlot && prev[s] < spring_x_.size()) {
        mx[s] = spring_x_[prev[s]];
        my[s] = spring_y_[prev[s]];
        mz[s] = spring_z_[prev[s]];
      }
    }
    spring_x_ = std::move(mx);
    spring_y_ = std::move(my);
    spring_z_ = std::move(mz);
  } else if (spring_x_.size() != list_.num_pairs()) {  // a list built by its owner
    spring_x_.assign(list_.num_pairs(), 0.0);
    spring_y_.assign(list_.num_pairs(), 0.0);
    spring_z_.assign(list_.num_pairs(), 0.0);
  }
  // The filter: pairs within reach + near_skin (all pairs without a near list).
  const auto& off = list_.offsets();
  const auto& nbr = list_.neighbors();
  const double reach_extra = vdw_.reach_m() + (near_on ? near_skin_m_ : 0.0);
  near_offsets_.assign(n + 1, 0);
  near_keep_.resize(nbr.size());
  // Three passes, the first and last in parallel over rows: which slots stay (the springs of
  // the others zeroed) and how many per row; the rows' starts; the kept pairs copied out in
  // slot order. The same near list as one serial pass, for any thread count.
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t kept = 0;
    for (std::uint32_t s = off[i]; s < off[i + 1]; ++s) {
      const std::uint32_t j = nbr[s];
      bool keep = true;
      if (near_on) {
        Vec3 d = p.position[i] - p.position[j];
        box.minimum_image(d);
        const double reach = p.radius[i] + p.radius[j] + reach_extra;
        keep = d.squaredNorm() < reach * reach;
      }
      near_keep_[s] = keep ? 1 : 0;
      kept += keep ? 1 : 0;
      // Apart by more than near_skin: not touching now, so no spring.
      if (!keep) spring_x_[s] = spring_y_[s] = spring_z_[s] = 0.0;
    }
    near_offsets_[i + 1] = kept;
  }
  for (std::size_t i = 0; i < n; ++i) near_offsets_[i + 1] += near_offsets_[i];
  const std::size_t near_pairs = near_offsets_[n];
  near_row_.resize(near_pairs);
  near_partner_.resize(near_pairs);
  near_slot_.resize(near_pairs);
  near_sx_.resize(near_pairs);
  near_sy_.resize(near_pairs);
  near_sz_.resize(near_pairs);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t e = near_offsets_[i];
    for (std::uint32_t s = off[i]; s < off[i + 1]; ++s) {
      if (!near_keep_[s]) continue;
      near_row_[e] = static_cast<std::uint32_t>(i);
      near_partner_[e] = nbr[s];
      near_slot_[e] = s;
      near_sx_[e] = spring_x_[s];
      near_sy_[e] = spring_y_[s];
      near_sz_[e] = spring_z_[s];
      ++e;
    }
  }
  // Displacements are then measured from here; without a near list, from the list's build.
  near_reference_ = near_on ? p.position : list_.positions_at_build();
  near_valid_ = true;
  ++near_builds_;
}

// Row ranges of the threads: contiguous, block-aligned, with about equal numbers of listed pairs.
template <class Law>
void ParticleContacts<Law>::partition(int threads) {
  constexpr std::size_t kBlockRows = 64;
  const auto& off = near_offsets_;
  const std::size_t n = off.empty() ? 0 : off.size() - 1;
  row_begin_.assign(static_cast<std::size_t>(threads) + 1, n);
  row_begin_[0] = 0;
  const double total = n > 0 ? static_cast<double>(off[n]) + static_cast<double>(n) : 0.0;
  std::size_t t = 1;
  for (std::size_t i = 0; i < n && t < static_cast<std::size_t>(threads); i += kBlockRows) {
    // Cost of rows [0, i): their pairs plus one per row.
    const double done = static_cast<double>(off[i]) + static_cast<double>(i);
    while (t < static_cast<std::size_t>(threads) && done >= total * t / threads)
      row_begin_[t++] = i;
  }
  partition_build_ = near_builds_;
  partition_threads_ = threads;
}

template <class Law>
void ParticleContacts<Law>::compute(const ParticleStore& p, ForceContext& ctx) {
  PhaseScope timed_pass(Phase::kContactPass);
  const std::size_t n = p.size();
  const int threads = omp_get_max_threads();
  const Box& box = ctx.box;
  PairInputs in{};  // the pair pass's inputs; the near list's arrays are set by point_at_near()
  periodic_lengths(box, in.len, in.half);

  // The padded position+radius records and, in the same pass, the largest displacement since
  // the near list's filter (minimum image, branch-free). When no filter falls due, the pair
  // pass follows in the same parallel region (one fork and join per step, not two); otherwise
  // the region ends after the records, the filter runs, and the pass gets a region of its own.
  spheres_.resize(n);
  PaddedSphere* __restrict sph_out = spheres_.data();
  const Vec3* __restrict pos = p.position.data();
  const double* __restrict rad = p.radius.data();
  const bool have_ref = near_valid_ && near_reference_.size() == n;
  const Vec3* __restrict x0 = have_ref ? near_reference_.data() : pos;
  const bool near_on = near_skin_m_ < list_.settings().skin_m;
  // Each carrier's displacement limit of the cheap test: the list's allowances, or near_skin/2.
  const double half_near = 0.5 * near_skin_m_;
  const double* __restrict allowance =
      !near_on && list_.allowances().size() == n ? list_.allowances().data() : nullptr;
  // Whether the pass may run right after the records: the near list, the threads' row ranges
  // and their scratch are those of this list.
  const bool ready = have_ref && !list_.stale() && partition_build_ == near_builds_ &&
                     partition_threads_ == threads && static_cast<int>(scratch_.size()) == threads;

  constexpr std::size_t kBlockRows = 64;
  const double dt = ctx.dt_s;
  const Law law = law_;
  const VanDerWaals vdw = vdw_;
  const bool vdw_on = vdw.reach_m() > 0.0;
  const bool avx2 = use_avx2();
  std::int64_t contacts = 0;

  in.sph = spheres_.data();
  in.vel = p.velocity.data()->data();
  in.omg = p.angular_velocity.data()->data();
  in.inv_m = p.inv_mass.data();
  const PaddedSphere* __restrict sph = spheres_.data();
  Vec3* __restrict force = ctx.force.data();
  Vec3* __restrict torque = ctx.torque.data();
  worst_.assign(threads, StabilityReport{});
  StabilityReport* __restrict worst = worst_.data();
  const std::uint32_t* off = nullptr;
  const std::uint32_t* nbr = nullptr;
  auto point_at_near = [&] {
    in.row = near_row_.data();
    in.nbr = near_partner_.data();
    in.sx = near_sx_.data();
    in.sy = near_sy_.data();
    in.sz = near_sz_.data();
    off = near_offsets_.data();
    nbr = near_partner_.data();
  };

  // Thread t's rows of the pair pass; returns the contacts it found. Inside a parallel region of
  // `threads` threads (its barrier is reached by all of them).
  auto pass = [&](int t) -> std::int64_t {
    std::int64_t found = 0;
    Scratch& b = scratch_[t];
    b.deferred.clear();
    const std::size_t row_stop = row_begin_[t + 1];
    double my_ratio = 0.0;
    std::int64_t my_particle = -1;
    for (std::size_t i0 = row_begin_[t]; i0 < row_stop; i0 += kBlockRows) {
      const std::size_t i1 = std::min(row_stop, i0 + kBlockRows);
      const std::uint32_t s0 = off[i0], s1 = off[i1];
      b.out.reserve(s1 - s0);

      // Pass 1: the law over every listed pair of the block, lane-parallel.
      found += vdw_on ? pair_pass_dispatch<true>(avx2, law, vdw, dt, in, s0, s1, b.out)
                      : pair_pass_dispatch<false>(avx2, law, vdw, dt, in, s0, s1, b.out);

      // Pass 2: forces and torques scattered in pair order.
      const double* __restrict c_fx = b.out.fx.data();
      const double* __restrict c_fy = b.out.fy.data();
      const double* __restrict c_fz = b.out.fz.data();
      const double* __restrict c_tx = b.out.tx.data();
      const double* __restrict c_ty = b.out.ty.data();
      const double* __restrict c_tz = b.out.tz.data();
      const double* __restrict c_ov = b.out.overlap.data();
      for (std::size_t i = i0; i < i1; ++i) {
        const double r_i = sph[i].r;
        double fix = 0.0, fiy = 0.0, fiz = 0.0, tix = 0.0, tiy = 0.0, tiz = 0.0;
        const std::uint32_t s_end = off[i + 1];
        for (std::uint32_t s = off[i]; s < s_end; ++s) {
          const std::uint32_t k = s - s0;
          const std::uint32_t j = nbr[s];
          const double r_j = sph[j].r;
          const double overlap = c_ov[k];
          if (overlap > my_ratio * std::min(r_i, r_j)) {  // rarely true: divide only then
            my_ratio = overlap / std::min(r_i, r_j);
            my_particle = static_cast<std::int64_t>(i);
          }
          const double fx = c_fx[k], fy = c_fy[k], fz = c_fz[k];
          const double cx = c_tx[k], cy = c_ty[k], cz = c_tz[k];
          fix += fx;
          fiy += fy;
          fiz += fz;
          tix -= r_i * cx;
          tiy -= r_i * cy;
          tiz -= r_i * cz;
          if (j < row_stop) {
            Vec3& fj = force[j];
            fj.x() -= fx;
            fj.y() -= fy;
            fj.z() -= fz;
            Vec3& tj = torque[j];
            tj.x() -= r_j * cx;
            tj.y() -= r_j * cy;
            tj.z() -= r_j * cz;
          } else {
            b.deferred.push_back({j, -fx, -fy, -fz, -r_j * cx, -r_j * cy, -r_j * cz});
          }
        }
        force[i].x() += fix;
        force[i].y() += fiy;
        force[i].z() += fiz;
        torque[i].x() += tix;
        torque[i].y() += tiy;
        torque[i].z() += tiz;
      }
    }
    worst[t] = {my_ratio, my_particle};
    // Contributions across range boundaries, each added by the thread owning its particle
    // (so that the particle's cache lines stay with that thread), from the earlier threads in
    // thread order (deterministic for a thread count).
    if (threads > 1) {
#pragma omp barrier
      const std::size_t row_start = row_begin_[t];
      for (int u = 0; u < t; ++u) {
        for (const Deferred& d : scratch_[u].deferred) {
          if (d.j < row_start || d.j >= row_stop) continue;
          force[d.j] += Vec3(d.fx, d.fy, d.fz);
          torque[d.j] += Vec3(d.tx, d.ty, d.tz);
        }
      }
    }
    return found;
  };

  bool moved = false;   // some carrier moved past its limit since the filter
  bool passed = false;  // whether the pass ran in the records' region
  {
    PhaseScope timed_list(Phase::kContactList);
    if (ready) point_at_near();
#pragma omp parallel num_threads(threads) reduction(+ : contacts) if (threads > 1)
    {
#pragma omp for schedule(static) reduction(|| : moved)
      for (std::size_t i = 0; i < n; ++i) {
        const double x = pos[i].x(), y = pos[i].y(), z = pos[i].z();
        sph_out[i] = PaddedSphere{x, y, z, rad[i]};
        double dx = x - x0[i].x(), dy = y - x0[i].y(), dz = z - x0[i].z();
        minimum_image_lanes(dx, dy, dz, in.len, in.half);
        const double lim = allowance ? allowance[i] : half_near;
        moved |= dx * dx + dy * dy + dz * dz > lim * lim;
      }
      // After the loop's barrier every thread sees the same `moved`, so all take the same way.
      if (ready && !moved) {
        const int t = omp_get_thread_num();
        if (t == 0) {
          PhaseScope timed_in(Phase::kContactPass);  // the stepping thread's part
          contacts += pass(t);
        } else {
          contacts += pass(t);
        }
      }
    }
    passed = ready && !moved;
    // Some carrier past its limit: the exact test (two largest displacements) decides.
    bool due = !have_ref || list_.stale() || (!near_on && allowance == nullptr);
    if (!passed && !due && moved) {
      due = near_on ? !(largest_excesses(p.position, near_reference_, box,
                                         [half_near](std::size_t) { return half_near; })
                            .sum() <= 0.0)
                    : !list_.valid(p, box);
    }
    if (!passed && due) filter_near_list(p, box);
  }
  if (!passed) {
    if (partition_build_ != near_builds_ || partition_threads_ != threads) partition(threads);
    if (static_cast<int>(scratch_.size()) != threads) scratch_.assign(threads, {});
    point_at_near();
#pragma omp parallel num_threads(threads) reduction(+ : contacts) if (threads > 1)
    contacts += pass(omp_get_thread_num());
  }
  // The worst overlap; ties resolved by the lower thread (and so the lower particle index).
  StabilityReport w;
  for (const StabilityReport& r : worst_) {
    if (r.max_overlap_ratio > w.max_overlap_ratio) w = r;
  }
  stats_.contacts = contacts;
  stats_.listed_pairs = static_cast<std::int64_t>(list_.num_pairs());
  stats_.list_builds = list_.builds();
  stats_.list_patches = list_.patches();
  stats_.near_pairs = static_cast<std::int64_t>(near_slot_.size());
  stats_.near_builds = near_builds_;
  stability_ = w;
}

template <class Law>
double ParticleContacts<Law>::critical_time_step(const ParticleStore& p) const {
  // The stiffest contact: the smallest, lightest particle pair at the reference overlap (for a
  // Hertz law the stiffness grows with overlap; the run's overlap monitor bounds the overlap).
  // Normal mode: m*; tangential mode: the contact point of two solid spheres moves under a
  // tangential force with effective mass (2/7) m* (translation 1/m* plus rotation r^2/I each).
  double dt = std::numeric_limits<double>::infinity();
  if (p.size() == 0) return dt;
  const auto [r_min_it, r_max_it] = std::minmax_element(p.radius.begin(), p.radius.end());
  const double m_min = *std::min_element(p.mass.begin(), p.mass.end());
  const double r_eff = 0.5 * *r_min_it;
  const double m_eff = 0.5 * m_min;
  const double overlap = reference_overlap_ratio_ * *r_min_it;
  const double kn = law_.normal_tangent_stiffness(r_eff, overlap);
  const double cn = law_.normal_damping(r_eff, m_eff, overlap);
  const double w_n = std::sqrt(kn / m_eff);
  dt = std::min(dt, damped_critical_time_step(w_n, cn / (2.0 * std::sqrt(kn * m_eff))));
  const double kt = law_.tangential_stiffness(r_eff, overlap);
  const double ct = law_.tangential_stability_damping(r_eff, m_eff, overlap);
  const double m_t = 2.0 / 7.0 * m_eff;
  const double w_t = std::sqrt(kt / m_t);
  dt = std::min(dt, damped_critical_time_step(w_t, ct / (2.0 * std::sqrt(kt * m_t))));
  (void)r_max_it;
  return dt;
}

template class ParticleContacts<VoigtContact>;
template class ParticleContacts<LinearContact>;

}  // namespace magbrush
