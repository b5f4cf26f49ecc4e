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
void ParticleContacts<Law>::compute(const ParticleStore& p, ForceContext& ctx) {
  if (list_.update(p, ctx.box)) {
    // Carry each pair's spring over to its new slot; new pairs start unloaded.
    std::vector<Vec3> moved(list_.num_pairs(), Vec3::Zero());
    const auto& prev = list_.previous_slot();
    for (std::size_t s = 0; s < moved.size(); ++s) {
      if (prev[s] != NeighborList::kNoSlot && prev[s] < springs_.size()) moved[s] = springs_[prev[s]];
    }
    springs_ = std::move(moved);
  }
  const std::size_t n = p.size();
  const int threads = omp_get_max_threads();
  if (threads > 1 && static_cast<int>(thread_force_.size()) != threads) {
    thread_force_.assign(threads, {});
    thread_torque_.assign(threads, {});
  }
  const double vdw_reach = vdw_.reach_m();
  const bool vdw_on = vdw_reach > 0.0;
#if defined(__NO_MATH_ERRNO__)
  // The blocked kernel pays only when its pass 2 vectorises, which GCC does only without errno
  // for sqrt (-fno-math-errno, set by scripts/build); otherwise the one-pass loop is faster.
  if (!vdw_on) {
    compute_blocked(p, ctx, threads);
    return;
  }
#endif
  const auto& offsets = list_.offsets();
  const auto& neighbors = list_.neighbors();
  const Box& box = ctx.box;
  const double dt = ctx.dt_s;
  std::int64_t contacts = 0;
  double worst_ratio = 0.0;
  std::int64_t worst_particle = -1;

  // Array pointers as locals: the compiler cannot keep vector members in registers across
  // the force stores (they might alias), and this is the innermost loop.
  const Vec3* __restrict pos = p.position.data();
  const Vec3* __restrict vel = p.velocity.data();
  const Vec3* __restrict omg = p.angular_velocity.data();
  const double* __restrict rad = p.radius.data();
  const double* __restrict inv_m = p.inv_mass.data();
  Vec3* __restrict spr = springs_.data();
  const std::uint32_t* __restrict off = offsets.data();
  const std::uint32_t* __restrict nbr = neighbors.data();
  const std::uint8_t* __restrict img = list_.needs_image().data();

#pragma omp parallel num_threads(threads) reduction(+ : contacts)
  {
    const int t = omp_get_thread_num();
    Vec3* __restrict force = ctx.force.data();
    Vec3* __restrict torque = ctx.torque.data();
    if (threads > 1) {
      auto& tf = thread_force_[t];
      auto& tt = thread_torque_[t];
      tf.assign(n, Vec3::Zero());
      tt.assign(n, Vec3::Zero());
      force = tf.data();
      torque = tt.data();
    }
    double my_ratio = 0.0;
    std::int64_t my_particle = -1;
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 xi = pos[i];
      const Vec3 vi = vel[i];
      const Vec3 wi = omg[i];
      const double ri = rad[i];
      const double inv_mi = inv_m[i];
      Vec3 fi = Vec3::Zero();
      Vec3 ti = Vec3::Zero();
      const std::uint32_t s_end = off[i + 1];
      for (std::uint32_t s = off[i]; s < s_end; ++s) {
        const std::uint32_t j = nbr[s];
        Vec3 d = xi - pos[j];
        if (img[s]) box.minimum_image(d);  // few pairs: those near a periodic face
        const double rj = rad[j];
        const double rsum = ri + rj;
        const double reach = rsum + vdw_reach;
        const double dist2 = d.squaredNorm();
        Vec3& spring = spr[s];
        if (dist2 >= reach * reach) {
          spring.setZero();
          continue;
        }
        const double dist = std::sqrt(dist2);
        const Vec3 nrm = d * (1.0 / dist);
        const double overlap = rsum - dist;
        const double r_eff = ri * rj / rsum;  // dead (and dropped) for laws that do not use it
        const double f_vdw = vdw_on ? vdw_.attraction(-overlap, 2.0 * r_eff) : 0.0;  // d_i d_j / (d_i + d_j)
        if (overlap <= 0.0) {
          spring.setZero();
          const Vec3 f = -f_vdw * nrm;
          fi += f;
          force[j] -= f;
          continue;
        }
        ++contacts;
        if (overlap > my_ratio * std::min(ri, rj)) {  // rarely true: divide only then
          my_ratio = overlap / std::min(ri, rj);
          my_particle = static_cast<std::int64_t>(i);
        }
        // Relative velocity of the contact points: i's at x_i - r_i n, j's at x_j + r_j n:
        // v_rel = v_i - v_j - (r_i w_i + r_j w_j) x n.
        const Vec3& vj = vel[j];
        const Vec3& wj = omg[j];
        const double wsx = ri * wi.x() + rj * wj.x();
        const double wsy = ri * wi.y() + rj * wj.y();
        const double wsz = ri * wi.z() + rj * wj.z();
        const Vec3 v_rel(vi.x() - vj.x() - (wsy * nrm.z() - wsz * nrm.y()),
                         vi.y() - vj.y() - (wsz * nrm.x() - wsx * nrm.z()),
                         vi.z() - vj.z() - (wsx * nrm.y() - wsy * nrm.x()));
        const ContactForce cf =
            voigt_force(nrm, overlap, v_rel,
                        law_.coefficients(overlap, r_eff, 1.0 / (inv_mi + inv_m[j])),
                        law_.friction(), dt, spring);
        const double fn = cf.f_n - f_vdw;
        const double fx = fn * nrm.x() + cf.f_t.x();
        const double fy = fn * nrm.y() + cf.f_t.y();
        const double fz = fn * nrm.z() + cf.f_t.z();
        fi.x() += fx;
        fi.y() += fy;
        fi.z() += fz;
        Vec3& fj = force[j];
        fj.x() -= fx;
        fj.y() -= fy;
        fj.z() -= fz;
        // Torques of the tangential force about each centre: (-r_i n) x F_t on i and
        // (r_j n) x (-F_t) on j.
        const double tx = nrm.y() * cf.f_t.z() - nrm.z() * cf.f_t.y();
        const double ty = nrm.z() * cf.f_t.x() - nrm.x() * cf.f_t.z();
        const double tz = nrm.x() * cf.f_t.y() - nrm.y() * cf.f_t.x();
        ti.x() -= ri * tx;
        ti.y() -= ri * ty;
        ti.z() -= ri * tz;
        Vec3& tj = torque[j];
        tj.x() -= rj * tx;
        tj.y() -= rj * ty;
        tj.z() -= rj * tz;
      }
      force[i] += fi;
      torque[i] += ti;
    }
#pragma omp critical(magbrush_contact_worst)
    {
      // Ties resolved by particle index so the report does not depend on thread timing.
      if (my_ratio > worst_ratio ||
          (my_ratio == worst_ratio && my_particle >= 0 &&
           (worst_particle < 0 || my_particle < worst_particle))) {
        worst_ratio = my_ratio;
        worst_particle = my_particle;
      }
    }
    if (threads > 1) {
#pragma omp barrier
#pragma omp for schedule(static)
      for (std::size_t i = 0; i < n; ++i) {
        Vec3 fsum = Vec3::Zero(), tsum = Vec3::Zero();
        for (int k = 0; k < threads; ++k) {
          fsum += thread_force_[k][i];
          tsum += thread_torque_[k][i];
        }
        ctx.force[i] += fsum;
        ctx.torque[i] += tsum;
      }
    }
  }
  stats_.contacts = contacts;
  stats_.listed_pairs = static_cast<std::int64_t>(list_.num_pairs());
  stats_.list_builds = list_.builds();
  stability_ = {worst_ratio, worst_particle};
}

// Pass 2 of the blocked kernel: the contact law over m gathered contacts, one SIMD lane per
// contact. Compiled without errno for sqrt (errno is never read; with it, GCC cannot vectorise
// a loop calling sqrt) and kept out of line so that this holds (OpenMP-outlined bodies do not
// inherit a function's optimisation attributes).
template <class Law, class Batch>
inline void evaluate_batch(
    const Law& law, double mu, double dt, std::uint32_t m, Batch& b) {
  double* __restrict dx = b.dx.data();
  double* __restrict dy = b.dy.data();
  double* __restrict dz = b.dz.data();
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
    const double inv_dist = 1.0 / dist;
    const double nx = dx[k] * inv_dist, ny = dy[k] * inv_dist, nz = dz[k] * inv_dist;
    const double rsum = ri[k] + rj[k];
    const double overlap = rsum - dist;
    const double r_eff = ri[k] * rj[k] / rsum;  // dead (and dropped) for laws without it
    // Relative velocity of the contact points: i's at x_i - r_i n, j's at x_j + r_j n:
    // v_rel = v_i - v_j - (r_i w_i + r_j w_j) x n.
    const double vx = dvx[k] - (wsy[k] * nz - wsz[k] * ny);
    const double vy = dvy[k] - (wsz[k] * nx - wsx[k] * nz);
    const double vz = dvz[k] - (wsx[k] * ny - wsy[k] * nx);
    // A rounding-level "overlap" <= 0 is no contact: evaluated harmlessly, flagged by ov.
    const double safe_overlap = overlap > 0.0 ? overlap : 0.0;
    double f_n, ftx, fty, ftz;
    voigt_force_xyz(nx, ny, nz, overlap, vx, vy, vz,
                    law.coefficients(safe_overlap, r_eff, 1.0 / ims[k]), mu, dt, sx[k],
                    sy[k], sz[k], f_n, ftx, fty, ftz);
    fx[k] = f_n * nx + ftx;
    fy[k] = f_n * ny + fty;
    fz[k] = f_n * nz + ftz;
    // n x F_t; the torques are -r_i (n x F_t) on i and -r_j (n x F_t) on j.
    tx[k] = ny * ftz - nz * fty;
    ty[k] = nz * ftx - nx * ftz;
    tz[k] = nx * fty - ny * ftx;
    ov[k] = overlap;
  }

}

template <class Law>
void ParticleContacts<Law>::ContactBatch::reserve(std::size_t pairs, std::size_t rows) {
  if (dx.size() < pairs) {
    for (auto* v : {&dx, &dy, &dz, &dist2, &ri, &rj, &inv_m_sum, &dvx, &dvy, &dvz, &wsx, &wsy,
                    &wsz, &sx, &sy, &sz, &fx, &fy, &fz, &tx, &ty, &tz, &overlap}) {
      v->resize(pairs);
    }
    slot.resize(pairs);
    partner.resize(pairs);
  }
  if (row_end.size() < rows) row_end.resize(rows);
}

// The contact-only pair loop in blocks of particles (see particle_contacts.h). The arithmetic
// is that of the one-pass loop in compute(), rearranged: the pair test and the gathers of pass
// 1, the contact law of pass 2 (lane-parallel), the scatter of pass 3 in the pair order.
template <class Law>
void ParticleContacts<Law>::compute_blocked(const ParticleStore& p, ForceContext& ctx,
                                            int threads) {
  constexpr std::size_t kBlockRows = 64;
  const std::size_t n = p.size();
  const std::size_t blocks = (n + kBlockRows - 1) / kBlockRows;
  if (static_cast<int>(batch_.size()) != threads) batch_.assign(threads, {});
  const Box& box = ctx.box;
  const double dt = ctx.dt_s;
  const Law law = law_;
  const double mu = law.friction();
  std::int64_t contacts = 0;
  double worst_ratio = 0.0;
  std::int64_t worst_particle = -1;

  const Vec3* __restrict pos = p.position.data();
  const Vec3* __restrict vel = p.velocity.data();
  const Vec3* __restrict omg = p.angular_velocity.data();
  const double* __restrict rad = p.radius.data();
  const double* __restrict inv_m = p.inv_mass.data();
  Vec3* __restrict spr = springs_.data();
  const std::uint32_t* __restrict off = list_.offsets().data();
  const std::uint32_t* __restrict nbr = list_.neighbors().data();
  const std::uint8_t* __restrict img = list_.needs_image().data();

#pragma omp parallel num_threads(threads) reduction(+ : contacts)
  {
    const int t = omp_get_thread_num();
    Vec3* __restrict force = ctx.force.data();
    Vec3* __restrict torque = ctx.torque.data();
    if (threads > 1) {
      auto& tf = thread_force_[t];
      auto& tt = thread_torque_[t];
      tf.assign(n, Vec3::Zero());
      tt.assign(n, Vec3::Zero());
      force = tf.data();
      torque = tt.data();
    }
    ContactBatch& b = batch_[t];
    double my_ratio = 0.0;
    std::int64_t my_particle = -1;
#pragma omp for schedule(static)
    for (std::size_t blk = 0; blk < blocks; ++blk) {
      const std::size_t i0 = blk * kBlockRows;
      const std::size_t i1 = std::min(n, i0 + kBlockRows);
      b.reserve(off[i1] - off[i0], kBlockRows);

      // Pass 1: overlap test of every listed pair (overlap > 0 iff dist^2 < (r_i + r_j)^2,
      // up to the rounding that pass 2 checks); springs of separated pairs reset; the inputs
      // of overlapping pairs gathered.
      std::uint32_t m = 0;
      for (std::size_t i = i0; i < i1; ++i) {
        const Vec3 xi = pos[i];
        const Vec3 vi = vel[i];
        const Vec3 wi = omg[i];
        const double r_i = rad[i];
        const double inv_mi = inv_m[i];
        const std::uint32_t s_end = off[i + 1];
        for (std::uint32_t s = off[i]; s < s_end; ++s) {
          const std::uint32_t j = nbr[s];
          Vec3 d = xi - pos[j];
          if (img[s]) box.minimum_image(d);  // few pairs: those near a periodic face
          const double r_j = rad[j];
          const double rsum = r_i + r_j;
          const double dist2 = d.squaredNorm();
          if (dist2 >= rsum * rsum) {
            spr[s].setZero();
            continue;
          }
          const Vec3& vj = vel[j];
          const Vec3& wj = omg[j];
          b.dx[m] = d.x();
          b.dy[m] = d.y();
          b.dz[m] = d.z();
          b.dist2[m] = dist2;
          b.ri[m] = r_i;
          b.rj[m] = r_j;
          b.inv_m_sum[m] = inv_mi + inv_m[j];
          b.dvx[m] = vi.x() - vj.x();
          b.dvy[m] = vi.y() - vj.y();
          b.dvz[m] = vi.z() - vj.z();
          b.wsx[m] = r_i * wi.x() + r_j * wj.x();
          b.wsy[m] = r_i * wi.y() + r_j * wj.y();
          b.wsz[m] = r_i * wi.z() + r_j * wj.z();
          b.sx[m] = spr[s].x();
          b.sy[m] = spr[s].y();
          b.sz[m] = spr[s].z();
          b.slot[m] = s;
          b.partner[m] = j;
          ++m;
        }
        b.row_end[i - i0] = m;
      }

      // Pass 2: the contact law on the gathered contacts, lane-parallel.
      evaluate_batch(law, mu, dt, m, b);

      // Pass 3: scatter in pair order (the sums of the one-pass loop).
      const double* __restrict rj = b.rj.data();
      const double* __restrict ov = b.overlap.data();
      const double* __restrict sx = b.sx.data();
      const double* __restrict sy = b.sy.data();
      const double* __restrict sz = b.sz.data();
      const double* __restrict fx = b.fx.data();
      const double* __restrict fy = b.fy.data();
      const double* __restrict fz = b.fz.data();
      const double* __restrict tx = b.tx.data();
      const double* __restrict ty = b.ty.data();
      const double* __restrict tz = b.tz.data();
      std::uint32_t k = 0;
      for (std::size_t i = i0; i < i1; ++i) {
        const double r_i = rad[i];
        Vec3 fi = Vec3::Zero();
        Vec3 ti = Vec3::Zero();
        const std::uint32_t k_end = b.row_end[i - i0];
        for (; k < k_end; ++k) {
          const std::uint32_t s = b.slot[k];
          if (!(ov[k] > 0.0)) {
            spr[s].setZero();
            continue;
          }
          ++contacts;
          const std::uint32_t j = b.partner[k];
          const double r_j = rj[k];
          if (ov[k] > my_ratio * std::min(r_i, r_j)) {  // rarely true: divide only then
            my_ratio = ov[k] / std::min(r_i, r_j);
            my_particle = static_cast<std::int64_t>(i);
          }
          spr[s] = Vec3(sx[k], sy[k], sz[k]);
          fi.x() += fx[k];
          fi.y() += fy[k];
          fi.z() += fz[k];
          Vec3& fj = force[j];
          fj.x() -= fx[k];
          fj.y() -= fy[k];
          fj.z() -= fz[k];
          ti.x() -= r_i * tx[k];
          ti.y() -= r_i * ty[k];
          ti.z() -= r_i * tz[k];
          Vec3& tj = torque[j];
          tj.x() -= r_j * tx[k];
          tj.y() -= r_j * ty[k];
          tj.z() -= r_j * tz[k];
        }
        force[i] += fi;
        torque[i] += ti;
      }
    }
#pragma omp critical(magbrush_contact_worst_blocked)
    {
      if (my_ratio > worst_ratio ||
          (my_ratio == worst_ratio && my_particle >= 0 &&
           (worst_particle < 0 || my_particle < worst_particle))) {
        worst_ratio = my_ratio;
        worst_particle = my_particle;
      }
    }
    if (threads > 1) {
#pragma omp barrier
#pragma omp for schedule(static)
      for (std::size_t i = 0; i < n; ++i) {
        Vec3 fsum = Vec3::Zero(), tsum = Vec3::Zero();
        for (int q = 0; q < threads; ++q) {
          fsum += thread_force_[q][i];
          tsum += thread_torque_[q][i];
        }
        ctx.force[i] += fsum;
        ctx.torque[i] += tsum;
      }
    }
  }
  stats_.contacts = contacts;
  stats_.listed_pairs = static_cast<std::int64_t>(list_.num_pairs());
  stats_.list_builds = list_.builds();
  stability_ = {worst_ratio, worst_particle};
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
