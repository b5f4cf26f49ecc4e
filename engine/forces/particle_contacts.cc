#include "forces/particle_contacts.h"

#include <algorithm>
#include <cmath>

#include <omp.h>

#include "forces/linear_contact.h"
#include "forces/voigt_contact.h"

namespace magbrush {

double damped_critical_time_step(double omega0_per_s, double zeta) {
  return 2.0 / omega0_per_s * (std::sqrt(1.0 + zeta * zeta) - zeta);
}

template <class Law>
ParticleContacts<Law>::ParticleContacts(const Law& law, const VanDerWaalsParams& vdw,
                                        double skin_m)
    : law_(law),
      vdw_(vdw),
      list_(NeighborSettings{.radius_scale = 1.0, .extra_m = vdw_.reach_m(), .skin_m = skin_m}) {}

template <class Law>
void ParticleContacts<Law>::Scratch::reserve(std::size_t pairs, std::size_t rows) {
  if (slot.size() < pairs + 1) {
    for (auto* v : {&slot, &partner}) v->resize(pairs + 1);
    for (auto* v : {&dx, &dy, &dz, &dist2, &ri, &rj, &inv_m_sum, &dvx, &dvy, &dvz, &wsx, &wsy,
                    &wsz, &sx, &sy, &sz, &fx, &fy, &fz, &tx, &ty, &tz, &overlap}) {
      v->resize(pairs + 1);
    }
  }
  if (row_end.size() < rows) row_end.resize(rows);
}

// Pass 2 of the pair loop: the contact law and the attraction over m candidates, one SIMD
// lane per candidate (no gathers and no conditional arithmetic, so it vectorises on the
// baseline x86-64 SSE2 as well as with AVX). With the attraction, a candidate not touching
// (overlap <= 0: within the attraction's reach only) gets the attraction alone and a reset
// spring; without it, such a candidate (a rounding-level touch) is skipped by the scatter.
template <bool kVdw, class Law, class Scratch>
[[gnu::always_inline]] inline void evaluate_candidates(const Law& law_in,
                                                       const VanDerWaals& vdw_in, double dt,
                                                       std::uint32_t m, Scratch& b) {
  const Law law = law_in;  // local copies: the stores below cannot alias them, so the
  const VanDerWaals vdw = vdw_in;  // law's constants (1 / k_t, ...) stay out of the loop
  const double mu = law.friction();
  const double* __restrict dx = b.dx.data();
  const double* __restrict dy = b.dy.data();
  const double* __restrict dz = b.dz.data();
  const double* __restrict dist2 = b.dist2.data();
  const double* __restrict ri = b.ri.data();
  const double* __restrict rj = b.rj.data();
  const double* __restrict ims = b.inv_m_sum.data();
  const double* __restrict dvx = b.dvx.data();
  const double* __restrict dvy = b.dvy.data();
  const double* __restrict dvz = b.dvz.data();
  const double* __restrict wsx = b.wsx.data();
  const double* __restrict wsy = b.wsy.data();
  const double* __restrict wsz = b.wsz.data();
  double* __restrict sx = b.sx.data();
  double* __restrict sy = b.sy.data();
  double* __restrict sz = b.sz.data();
  double* __restrict fx = b.fx.data();
  double* __restrict fy = b.fy.data();
  double* __restrict fz = b.fz.data();
  double* __restrict tx = b.tx.data();
  double* __restrict ty = b.ty.data();
  double* __restrict tz = b.tz.data();
  double* __restrict ov = b.overlap.data();
#pragma omp simd
  for (std::uint32_t k = 0; k < m; ++k) {
    const double dist = std::sqrt(dist2[k]);
    // One division for both 1/dist and m* = 1 / (1/m_i + 1/m_j).
    const double q = 1.0 / (dist * ims[k]);
    const double inv_dist = q * ims[k];
    const double m_eff = q * dist;
    const double nx = dx[k] * inv_dist, ny = dy[k] * inv_dist, nz = dz[k] * inv_dist;
    const double rsum = ri[k] + rj[k];
    const double overlap = rsum - dist;
    const double r_eff = ri[k] * rj[k] / rsum;  // dead (and dropped) for laws without it
    // Relative velocity of the contact points: i's at x_i - r_i n, j's at x_j + r_j n:
    // v_rel = v_i - v_j - (r_i w_i + r_j w_j) x n.
    const double vx = dvx[k] - (wsy[k] * nz - wsz[k] * ny);
    const double vy = dvy[k] - (wsz[k] * nx - wsx[k] * nz);
    const double vz = dvz[k] - (wsx[k] * ny - wsy[k] * nx);
    const bool touching = overlap > 0.0;
    const double safe_overlap = touching ? overlap : 0.0;
    double s_x = sx[k], s_y = sy[k], s_z = sz[k];
    double f_n, ftx, fty, ftz;
    voigt_force_xyz(nx, ny, nz, safe_overlap, vx, vy, vz,
                    law.coefficients(safe_overlap, r_eff, m_eff), mu, dt, s_x, s_y, s_z, f_n,
                    ftx, fty, ftz);
    if constexpr (kVdw) {
      f_n = touching ? f_n : 0.0;
      ftx = touching ? ftx : 0.0;
      fty = touching ? fty : 0.0;
      ftz = touching ? ftz : 0.0;
      s_x = touching ? s_x : 0.0;
      s_y = touching ? s_y : 0.0;
      s_z = touching ? s_z : 0.0;
      // d_i d_j / (d_i + d_j) = 2 R*
      f_n -= vdw.attraction_select(-overlap, 2.0 * r_eff);
    }  // else the scatter skips the (rare, rounding-level) candidates that do not touch
    sx[k] = s_x;
    sy[k] = s_y;
    sz[k] = s_z;
    const double fn = f_n;
    fx[k] = fn * nx + ftx;
    fy[k] = fn * ny + fty;
    fz[k] = fn * nz + ftz;
    // n x F_t; the torques are -r_i (n x F_t) on i and -r_j (n x F_t) on j.
    tx[k] = ny * ftz - nz * fty;
    ty[k] = nz * ftx - nx * ftz;
    tz[k] = nx * fty - ny * ftx;
    ov[k] = overlap;
  }
}

// The same pass compiled for the baseline and, on x86-64 builds without AVX2, once more for
// AVX2 (four lanes instead of two), chosen at run time by the CPU. AVX2 without FMA gives
// the same correctly rounded operations as SSE2, so the results do not depend on the CPU.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__AVX2__)
#define MAGBRUSH_CONTACT_AVX2 1
template <bool kVdw, class Law, class Scratch>
__attribute__((target("avx2"), noinline)) void evaluate_candidates_avx2(
    const Law& law, const VanDerWaals& vdw, double dt, std::uint32_t m, Scratch& b) {
  evaluate_candidates<kVdw>(law, vdw, dt, m, b);
}
#endif

template <bool kVdw, class Law, class Scratch>
void evaluate_candidates_dispatch(const Law& law, const VanDerWaals& vdw, double dt,
                                  std::uint32_t m, Scratch& b) {
#if defined(MAGBRUSH_CONTACT_AVX2)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) {
    evaluate_candidates_avx2<kVdw>(law, vdw, dt, m, b);
    return;
  }
#endif
  evaluate_candidates<kVdw>(law, vdw, dt, m, b);
}

// Row ranges of the threads: contiguous, block-aligned, with about equal numbers of listed pairs.
template <class Law>
void ParticleContacts<Law>::partition(int threads) {
  constexpr std::size_t kBlockRows = 64;
  const auto& off = list_.offsets();
  const std::size_t n = off.empty() ? 0 : off.size() - 1;
  row_begin_.assign(static_cast<std::size_t>(threads) + 1, n);
  row_begin_[0] = 0;
  const double total = n > 0 ? static_cast<double>(off[n]) + static_cast<double>(n) : 0.0;
  std::size_t t = 1;
  for (std::size_t i = 0; i < n && t < static_cast<std::size_t>(threads); i += kBlockRows) {
    // Cost of rows [0, i): their pairs plus one per row.
    const double done = static_cast<double>(off[i]) + static_cast<double>(i);
    while (t < static_cast<std::size_t>(threads) && done >= total * t / threads) row_begin_[t++] = i;
  }
  partition_build_ = list_.builds();
  partition_threads_ = threads;
}

template <class Law>
void ParticleContacts<Law>::compute(const ParticleStore& p, ForceContext& ctx) {
  const std::size_t n = p.size();
  const int threads = omp_get_max_threads();
  const Box& box = ctx.box;

  // The padded position+radius records and, in the same pass, the largest raw displacement
  // since the list's build (raw >= minimum image, so below the limit no rebuild is needed).
  spheres_.resize(n);
  {
    Sphere* __restrict sph = spheres_.data();
    const Vec3* __restrict pos = p.position.data();
    const double* __restrict rad = p.radius.data();
    const auto& ref = list_.positions_at_build();
    const bool have_ref = ref.size() == n && list_.builds() > 0;
    const Vec3* __restrict x0 = have_ref ? ref.data() : pos;
    double max_d2 = have_ref ? 0.0 : std::numeric_limits<double>::infinity();
#pragma omp parallel for schedule(static) reduction(max : max_d2) if (threads > 1)
    for (std::size_t i = 0; i < n; ++i) {
      const double x = pos[i].x(), y = pos[i].y(), z = pos[i].z();
      sph[i] = Sphere{x, y, z, rad[i]};
      const double dx = x - x0[i].x(), dy = y - x0[i].y(), dz = z - x0[i].z();
      max_d2 = std::max(max_d2, dx * dx + dy * dy + dz * dz);
    }
    const double limit = list_.rebuild_distance_m();
    if ((max_d2 > limit * limit || list_.stale()) && list_.update(p, box)) {
      // Carry each pair's spring over to its new slot; new pairs start unloaded.
      std::vector<Vec3> moved(list_.num_pairs(), Vec3::Zero());
      const auto& prev = list_.previous_slot();
      for (std::size_t s = 0; s < moved.size(); ++s) {
        if (prev[s] != NeighborList::kNoSlot && prev[s] < springs_.size()) moved[s] = springs_[prev[s]];
      }
      springs_ = std::move(moved);
    }
  }
  if (partition_build_ != list_.builds() || partition_threads_ != threads) partition(threads);
  if (static_cast<int>(scratch_.size()) != threads) scratch_.assign(threads, {});

  constexpr std::size_t kBlockRows = 64;
  const double dt = ctx.dt_s;
  const Law law = law_;
  const VanDerWaals vdw = vdw_;
  const double vdw_reach = vdw.reach_m();
  const bool vdw_on = vdw_reach > 0.0;
  std::int64_t contacts = 0;

  const Sphere* __restrict sph = spheres_.data();
  const Vec3* __restrict vel = p.velocity.data();
  const Vec3* __restrict omg = p.angular_velocity.data();
  const double* __restrict inv_m = p.inv_mass.data();
  Vec3* __restrict spr = springs_.data();
  Vec3* __restrict force = ctx.force.data();
  Vec3* __restrict torque = ctx.torque.data();
  const std::uint32_t* __restrict off = list_.offsets().data();
  const std::uint32_t* __restrict nbr = list_.neighbors().data();
  const std::uint8_t* __restrict img = list_.needs_image().data();
  worst_.assign(threads, StabilityReport{});
  StabilityReport* __restrict worst = worst_.data();

#pragma omp parallel num_threads(threads) reduction(+ : contacts) if (threads > 1)
  {
    const int t = omp_get_thread_num();
    Scratch& b = scratch_[t];
    b.deferred.clear();
    const std::size_t row_stop = row_begin_[t + 1];
    double my_ratio = 0.0;
    std::int64_t my_particle = -1;
    for (std::size_t i0 = row_begin_[t]; i0 < row_stop; i0 += kBlockRows) {
      const std::size_t i1 = std::min(row_stop, i0 + kBlockRows);
      b.reserve(off[i1] - off[i0], kBlockRows);
      std::uint32_t* __restrict c_slot = b.slot.data();
      std::uint32_t* __restrict c_partner = b.partner.data();
      std::uint32_t* __restrict c_row_end = b.row_end.data();
      double* __restrict c_dx = b.dx.data();
      double* __restrict c_dy = b.dy.data();
      double* __restrict c_dz = b.dz.data();
      double* __restrict c_d2 = b.dist2.data();
      double* __restrict c_ri = b.ri.data();
      double* __restrict c_rj = b.rj.data();
      double* __restrict c_ims = b.inv_m_sum.data();
      double* __restrict c_dvx = b.dvx.data();
      double* __restrict c_dvy = b.dvy.data();
      double* __restrict c_dvz = b.dvz.data();
      double* __restrict c_wsx = b.wsx.data();
      double* __restrict c_wsy = b.wsy.data();
      double* __restrict c_wsz = b.wsz.data();
      double* __restrict c_sx = b.sx.data();
      double* __restrict c_sy = b.sy.data();
      double* __restrict c_sz = b.sz.data();
      const double* __restrict c_fx = b.fx.data();
      const double* __restrict c_fy = b.fy.data();
      const double* __restrict c_fz = b.fz.data();
      const double* __restrict c_tx = b.tx.data();
      const double* __restrict c_ty = b.ty.data();
      const double* __restrict c_tz = b.tz.data();
      const double* __restrict c_ov = b.overlap.data();

      // Pass 1: reach test of every listed pair; the inputs of the law gathered for the
      // candidates (structure of arrays), the others' springs reset.
      std::uint32_t m = 0;
      for (std::size_t i = i0; i < i1; ++i) {
        const Sphere a = sph[i];
        const double reach_i = a.r + vdw_reach;
        const double inv_mi = inv_m[i];
        const Vec3 vi = vel[i];
        const Vec3 wi = omg[i];
        const std::uint32_t s_end = off[i + 1];
        for (std::uint32_t s = off[i]; s < s_end; ++s) {
          const std::uint32_t j = nbr[s];
          const Sphere& o = sph[j];
          double dx = a.x - o.x, dy = a.y - o.y, dz = a.z - o.z;
          if (img[s]) {  // few pairs: those near a periodic face
            Vec3 d(dx, dy, dz);
            box.minimum_image(d);
            dx = d.x();
            dy = d.y();
            dz = d.z();
          }
          const double reach = reach_i + o.r;
          const double dist2 = dx * dx + dy * dy + dz * dz;
          if (!(dist2 < reach * reach)) {
            spr[s].setZero();
            continue;
          }
          const Vec3& vj = vel[j];
          const Vec3& wj = omg[j];
          c_slot[m] = s;
          c_partner[m] = j;
          c_dx[m] = dx;
          c_dy[m] = dy;
          c_dz[m] = dz;
          c_d2[m] = dist2;
          c_ri[m] = a.r;
          c_rj[m] = o.r;
          c_ims[m] = inv_mi + inv_m[j];
          c_dvx[m] = vi.x() - vj.x();
          c_dvy[m] = vi.y() - vj.y();
          c_dvz[m] = vi.z() - vj.z();
          c_wsx[m] = a.r * wi.x() + o.r * wj.x();
          c_wsy[m] = a.r * wi.y() + o.r * wj.y();
          c_wsz[m] = a.r * wi.z() + o.r * wj.z();
          c_sx[m] = spr[s].x();
          c_sy[m] = spr[s].y();
          c_sz[m] = spr[s].z();
          ++m;
        }
        c_row_end[i - i0] = m;
      }

      // Pass 2: the law, lane-parallel.
      if (vdw_on) {
        evaluate_candidates_dispatch<true>(law, vdw, dt, m, b);
      } else {
        evaluate_candidates_dispatch<false>(law, vdw, dt, m, b);
      }

      // Pass 3: springs and forces scattered in pair order.
      contacts += m;
      std::uint32_t k = 0;
      for (std::size_t i = i0; i < i1; ++i) {
        const double r_i = sph[i].r;
        double fix = 0.0, fiy = 0.0, fiz = 0.0, tix = 0.0, tiy = 0.0, tiz = 0.0;
        const std::uint32_t k_end = c_row_end[i - i0];
        for (; k < k_end; ++k) {
          const std::uint32_t s = c_slot[k];
          const std::uint32_t j = c_partner[k];
          const double r_j = c_rj[k];
          const double overlap = c_ov[k];
          if (!(overlap > 0.0)) {
            --contacts;  // counted above with all candidates
            if (!vdw_on) {  // not touching after all: no force
              spr[s].setZero();
              continue;
            }
          }
          spr[s] = Vec3(c_sx[k], c_sy[k], c_sz[k]);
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
  }
  // Contributions across range boundaries, in thread order (deterministic for a thread count).
  for (int t = 0; t < threads; ++t) {
    for (const Deferred& d : scratch_[t].deferred) {
      force[d.j] += Vec3(d.fx, d.fy, d.fz);
      torque[d.j] += Vec3(d.tx, d.ty, d.tz);
    }
  }
  // The worst overlap; ties resolved by the lower thread (and so the lower particle index).
  StabilityReport w;
  for (const StabilityReport& r : worst_) {
    if (r.max_overlap_ratio > w.max_overlap_ratio) w = r;
  }
  stats_.contacts = contacts;
  stats_.listed_pairs = static_cast<std::int64_t>(list_.num_pairs());
  stats_.list_builds = list_.builds();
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
  const double ct = law_.tangential_damping(r_eff, m_eff, overlap);
  const double m_t = 2.0 / 7.0 * m_eff;
  const double w_t = std::sqrt(kt / m_t);
  dt = std::min(dt, damped_critical_time_step(w_t, ct / (2.0 * std::sqrt(kt * m_t))));
  (void)r_max_it;
  return dt;
}

template class ParticleContacts<VoigtContact>;
template class ParticleContacts<LinearContact>;

}  // namespace magbrush
