#include "diagnostics/stability_monitor.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace magbrush {
namespace {

std::string advice(double dt_s, double critical_dt_s) {
  std::ostringstream s;
  s.precision(4);
  s << "; time step " << dt_s << " s, estimated critical time step " << critical_dt_s
    << " s; try dt_s = " << suggested_time_step(dt_s, critical_dt_s) << " s";
  return s.str();
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

}  // namespace

double suggested_time_step(double dt_s, double critical_dt_s) {
  if (!std::isfinite(critical_dt_s)) return 0.5 * dt_s;
  return dt_s < 0.5 * critical_dt_s ? 0.5 * dt_s : 0.5 * critical_dt_s;
}

StabilityMonitor::StabilityMonitor(const StabilitySettings& s) : s_(s) {
  require_range("stability check_every", static_cast<double>(s.check_every), 1, 1e12);
  require_positive("stability max_overlap_ratio", s.max_overlap_ratio);
  require_range("stability energy_jump_factor", s.energy_jump_factor, 1.0, 1e300);
  require_range("stability energy_floor_speed_m_per_s", s.energy_floor_speed_m_per_s, 0.0, 1e10);
  require_range("stability domain_margin_m", s.domain_margin_m, 0.0, 1e10);
  require_range("stability max_interval_s", s.max_interval_s, 0.0, 1e10);
}

std::int64_t StabilityMonitor::interval_steps(double dt_s) const {
  if (!(s_.max_interval_s > 0.0)) return s_.check_every;
  const double cap = std::max(1.0, std::floor(s_.max_interval_s / dt_s * (1.0 + 1e-9)));
  return cap < static_cast<double>(s_.check_every) ? static_cast<std::int64_t>(cap)
                                                   : s_.check_every;
}

void StabilityMonitor::check(const ParticleStore& p, const Box& box,
                             const std::vector<const ForceModel*>& models, std::int64_t step,
                             double dt_s, double critical_dt_s) {
  if (step % interval_steps(dt_s) != 0) return;
  check_now(p, box, models, step, dt_s, critical_dt_s);
}

void StabilityMonitor::check_now(const ParticleStore& p, const Box& box,
                                 const std::vector<const ForceModel*>& models, std::int64_t step,
                                 double dt_s, double critical_dt_s) {
  const std::size_t n = p.size();
  auto fail = [&](Code code, const std::string& what, std::size_t i, const std::string& model) {
    throw Error(code, what + advice(dt_s, critical_dt_s),
                Where{.step = step, .particle = static_cast<std::int64_t>(i), .model = model});
  };
  double ke = 0.0, mass = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto finite = [](const Vec3& v) {
      return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
    };
    if (!finite(p.position[i])) fail(Code::kNonFinite, "position is not finite", i, "integrator");
    if (!finite(p.velocity[i])) fail(Code::kNonFinite, "velocity is not finite", i, "integrator");
    if (!finite(p.angular_velocity[i]))
      fail(Code::kNonFinite, "angular velocity is not finite", i, "integrator");
    if (!finite(p.force[i])) fail(Code::kNonFinite, "force is not finite", i, "forces");
    for (int k = 0; k < 3; ++k) {
      if (box.periodic[k]) continue;
      const double x = p.position[i][k];
      if (x < box.lo[k] - s_.domain_margin_m || x > box.hi[k] + s_.domain_margin_m) {
        fail(Code::kLeftDomain,
             "particle left the domain: coordinate " + std::to_string(k) + " = " + num(x) +
                 " m outside [" + num(box.lo[k]) + ", " + num(box.hi[k]) + "] m",
             i, "domain");
      }
    }
    ke += 0.5 * p.mass[i] * p.velocity[i].squaredNorm() +
          0.5 * p.inertia[i] * p.angular_velocity[i].squaredNorm();
    mass += p.mass[i];
  }
  for (const ForceModel* m : models) {
    const StabilityReport r = m->stability();
    if (r.max_overlap_ratio > s_.max_overlap_ratio) {
      const auto i = static_cast<std::size_t>(std::max<std::int64_t>(r.particle, 0));
      std::string where;
      if (i < n) {
        const Vec3& x = p.position[i];
        where = "; the particle is at (" + num(x.x()) + ", " + num(x.y()) + ", " + num(x.z()) +
                ") m, moving at " + num(p.velocity[i].norm()) + " m/s under a force of " +
                num(p.force[i].norm()) + " N";
      }
      // A pair pressed by a force F overlaps by about F / k_n whatever the step, and an impact
      // at speed v by about v sqrt(m* / k_n): a step past the critical one overshoots, but an
      // overlap a smaller step does not reduce is the contact law's own.
      fail(Code::kExcessiveOverlap,
           "overlap / radius = " + num(r.max_overlap_ratio) + " exceeds the limit " +
               num(s_.max_overlap_ratio) + where +
               " (an overlap that a smaller step does not reduce means forces too large for "
               "the carriers' stiffness: /carriers/young_modulus_Pa, or the magnets' strength)",
           i, m->name());
    }
  }
  const double floor = 0.5 * mass * s_.energy_floor_speed_m_per_s * s_.energy_floor_speed_m_per_s;
  if (last_ke_ >= 0.0 && ke > s_.energy_jump_factor * std::max(last_ke_, floor)) {
    std::size_t fastest = 0;
    for (std::size_t i = 1; i < n; ++i) {
      if (p.velocity[i].squaredNorm() > p.velocity[fastest].squaredNorm()) fastest = i;
    }
    fail(Code::kEnergyJump,
         "kinetic energy jumped from " + num(last_ke_) + " J to " + num(ke) +
             " J since the last check (allowed factor " + num(s_.energy_jump_factor) +
             "); fastest particle at " + num(p.velocity[fastest].norm()) + " m/s",
         fastest, "integrator");
  }
  last_ke_ = ke;
}

}  // namespace magbrush
