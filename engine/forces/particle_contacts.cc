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
  const auto& offsets = list_.offsets();
  const auto& neighbors = list_.neighbors();
  const Box& box = ctx.box;
  const bool any_periodic = box.periodic[0] || box.periodic[1] || box.periodic[2];
  const double dt = ctx.dt_s;
  const double vdw_reach = vdw_.reach_m();
  std::int64_t contacts = 0;
  double worst_ratio = 0.0;
  std::int64_t worst_particle = -1;

#pragma omp parallel num_threads(threads) reduction(+ : contacts)
  {
    const int t = omp_get_thread_num();
    Vec3* force = ctx.force.data();
    Vec3* torque = ctx.torque.data();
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
      const Vec3 xi = p.position[i];
      const double ri = p.radius[i];
      const double mi = p.mass[i];
      Vec3 fi = Vec3::Zero();
      Vec3 ti = Vec3::Zero();
      for (std::uint32_t s = offsets[i]; s < offsets[i + 1]; ++s) {
        const std::uint32_t j = neighbors[s];
        Vec3 d = xi - p.position[j];
        if (any_periodic) box.minimum_image(d);
        const double rj = p.radius[j];
        const double rsum = ri + rj;
        const double reach = rsum + vdw_reach;
        const double dist2 = d.squaredNorm();
        Vec3& spring = springs_[s];
        if (dist2 >= reach * reach) {
          spring.setZero();
          continue;
        }
        const double dist = std::sqrt(dist2);
        const Vec3 nrm = d / dist;
        const double overlap = rsum - dist;
        const double d_harmonic = 2.0 * ri * rj / rsum;  // d_i d_j / (d_i + d_j)
        const double f_vdw = vdw_.attraction(-overlap, d_harmonic);
        if (overlap <= 0.0) {
          spring.setZero();
          const Vec3 f = -f_vdw * nrm;
          fi += f;
          force[j] -= f;
          continue;
        }
        ++contacts;
        const double ratio = overlap / std::min(ri, rj);
        if (ratio > my_ratio) {
          my_ratio = ratio;
          my_particle = static_cast<std::int64_t>(i);
        }
        // Relative velocity of the contact points: i's at x_i - r_i n, j's at x_j + r_j n.
        const Vec3 v_rel = (p.velocity[i] - p.velocity[j]) -
                           (ri * p.angular_velocity[i] + rj * p.angular_velocity[j]).cross(nrm);
        const double v_n = v_rel.dot(nrm);
        const double mj = p.mass[j];
        ContactKinematics c{nrm, overlap, v_n, v_rel - v_n * nrm, ri * rj / rsum,
                            mi * mj / (mi + mj)};
        const ContactForce cf = law_.evaluate(c, dt, spring);
        const Vec3 f = (cf.f_n - f_vdw) * nrm + cf.f_t;
        fi += f;
        force[j] -= f;
        // Torques of the tangential force about each centre: (-r_i n) x F_t on i and
        // (r_j n) x (-F_t) on j.
        const Vec3 n_x_ft = nrm.cross(cf.f_t);
        ti -= ri * n_x_ft;
        torque[j] -= rj * n_x_ft;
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
