#include "forces/walls.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/phase_timer.h"
#include "forces/linear_contact.h"
#include "forces/particle_contacts.h"
#include "forces/voigt_contact.h"
#include "particles/displacement.h"

namespace magbrush {
namespace {

// Geometry of particle (x, r) against a wall: unit normal from the wall to the particle,
// surface gap (negative in overlap), effective radius, the wall's surface velocity at the
// contact point and the lever of the contact point about the wall axis.
struct WallGeometry {
  Vec3 n;
  double gap;
  double r_eff;
  Vec3 wall_velocity;
  Vec3 lever;             // contact point relative to the wall axis (cylinders) or origin
  Vec3 motion_direction;  // unit direction of the wall's surface motion (zero if at rest)
};

// A wall with everything that does not depend on the particle computed once per compute().
struct PreparedWall {
  bool cylinder;
  // plane
  Vec3 normal;
  double offset;  // normal . point
  Vec3 velocity;
  Vec3 motion_direction;
  // cylinder
  double cx, cy, radius, speed, motion_sign;
};

PreparedWall prepare(const Wall& w) {
  PreparedWall p{};
  if (const auto* pl = std::get_if<PlaneWall>(&w.shape)) {
    p.cylinder = false;
    p.normal = pl->normal;
    p.offset = pl->normal.dot(pl->point_m);
    p.velocity = pl->velocity_m_per_s;
    const double speed = pl->velocity_m_per_s.norm();
    p.motion_direction = speed > 0.0 ? Vec3(pl->velocity_m_per_s / speed) : Vec3::Zero();
  } else {
    const auto& c = std::get<CylinderWall>(w.shape);
    p.cylinder = true;
    p.cx = c.center_x_m;
    p.cy = c.center_y_m;
    p.radius = c.radius_m;
    p.speed = c.surface_speed_m_per_s;
    p.motion_sign = c.surface_speed_m_per_s >= 0.0 ? 1.0 : -1.0;
  }
  return p;
}

// Surface gap only: the cheap test that skips walls out of reach.
inline double gap_of(const PreparedWall& w, const Vec3& x, double r) {
  if (!w.cylinder) return w.normal.dot(x) - w.offset - r;
  const double dx = x.x() - w.cx, dy = x.y() - w.cy;
  return std::sqrt(dx * dx + dy * dy) - w.radius - r;
}

WallGeometry geometry(const PreparedWall& w, const Vec3& x, double r) {
  if (!w.cylinder) {
    const double s = w.normal.dot(x) - w.offset;
    return {w.normal, s - r, r, w.velocity, x - s * w.normal, w.motion_direction};
  }
  const double dx = x.x() - w.cx, dy = x.y() - w.cy;
  const double dist = std::sqrt(dx * dx + dy * dy);
  const Vec3 n(dx / dist, dy / dist, 0.0);
  const Vec3 e_theta(-n.y(), n.x(), 0.0);  // counter-clockwise tangent
  const double r_across = r * w.radius / (r + w.radius);
  return {n,
          dist - w.radius - r,
          std::sqrt(r_across * r),
          w.speed * e_theta,
          w.radius * n,
          w.motion_sign * e_theta};
}

// Whether two walls have the same surface (their velocities may differ).
bool same_surface(const Wall& a, const Wall& b) {
  const auto* pa = std::get_if<PlaneWall>(&a.shape);
  const auto* pb = std::get_if<PlaneWall>(&b.shape);
  if (pa && pb) return pa->point_m == pb->point_m && pa->normal == pb->normal;
  const auto* ca = std::get_if<CylinderWall>(&a.shape);
  const auto* cb = std::get_if<CylinderWall>(&b.shape);
  return ca && cb && ca->center_x_m == cb->center_x_m && ca->center_y_m == cb->center_y_m &&
         ca->radius_m == cb->radius_m;
}

}  // namespace

template <class Law>
WallContacts<Law>::WallContacts(const Law& law, const VanDerWaalsParams& vdw,
                                std::vector<Wall> walls)
    : law_(law), vdw_(vdw), walls_(std::move(walls)) {
  for (const Wall& w : walls_) {
    if (const auto* c = std::get_if<CylinderWall>(&w.shape)) {
      require_positive("wall '" + w.name + "' radius_m", c->radius_m);
    }
    if (const auto* pl = std::get_if<PlaneWall>(&w.shape)) {
      if (std::abs(pl->normal.norm() - 1.0) > 1e-9) {
        throw Error(Code::kInvalidInput, "wall '" + w.name + "' normal must be a unit vector");
      }
    }
  }
  springs_.resize(walls_.size());
  loads_.resize(walls_.size());
}

template <class Law>
void WallContacts<Law>::check_initial_overlaps(const ParticleStore& p) const {
  for (const Wall& w : walls_) {
    const PreparedWall pw = prepare(w);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double gap = gap_of(pw, p.position[i], p.radius[i]);
      if (-gap > p.radius[i]) {
        throw Error(Code::kInvalidInput,
                    "particle overlaps wall '" + w.name + "' by " + std::to_string(-gap) +
                        " m, more than its radius " + std::to_string(p.radius[i]) +
                        " m (allowed: overlap <= radius)",
                    Where{.particle = static_cast<std::int64_t>(i), .model = name()});
      }
    }
  }
}

template <class Law>
bool WallContacts<Law>::near_surfaces_valid(const ParticleStore& p) const {
  const std::size_t n = p.size();
  if (near_position_.size() != n || walls_at_build_.size() != walls_.size()) return false;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    if (!same_surface(walls_[w], walls_at_build_[w])) return false;
  }
  return true;
}

template <class Law>
bool WallContacts<Law>::near_lists_valid(const ParticleStore& p) const {
  // Raw displacements, in a box without periodic axes (never shorter than the minimum image,
  // so this only errs towards a rebuild, e.g. after a periodic wrap). A wall does not move and a
  // gap changes by at most the particle's displacement, so a particle left out (gap >= reach +
  // near_skin) stays out of reach until it moved near_skin: the whole skin, not half of it.
  return near_surfaces_valid(p) && !moved_beyond(p.position, near_position_, Box{}, near_skin_m_);
}

template <class Law>
void WallContacts<Law>::build_near_lists(const ParticleStore& p) {
  const std::size_t n = p.size();
  double r_max = 0.0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  near_skin_m_ = 0.5 * r_max;
  const double reach = vdw_.reach_m() + near_skin_m_;
  near_.assign(walls_.size(), {});
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const PreparedWall pw = prepare(walls_[w]);
    Vec3* spr = springs_[w].data();
    for (std::size_t i = 0; i < n; ++i) {
      if (gap_of(pw, p.position[i], p.radius[i]) < reach) {
        near_[w].push_back(static_cast<std::uint32_t>(i));
      } else {
        spr[i].setZero();  // out of reach until the next build
      }
    }
  }
  near_position_ = p.position;
  walls_at_build_ = walls_;
}

template <class Law>
void WallContacts<Law>::compute(const ParticleStore& p, ForceContext& ctx) {
  PhaseScope timed(Phase::kWalls);
  const std::size_t n = p.size();
  const std::size_t nw = walls_.size();
  for (auto& s : springs_) s.resize(n, Vec3::Zero());
  // Threads only pay for lists of a thousand particles or more (a floor layer of the contact
  // benchmark: 500 particles, 10 us per step, less than starting the threads).
  auto threads_for_lists = [&] {
    std::size_t near_count = 0;
    for (const auto& l : near_) near_count += l.size();
    return near_count >= 1024 ? omp_get_max_threads() : 1;
  };
  int threads = 1;
  auto prepare_scratch = [&] {
    threads = threads_for_lists();
    partial_.assign(static_cast<std::size_t>(threads) * nw, WallLoad{});
    worst_.assign(threads, StabilityReport{});
  };
  const double dt = ctx.dt_s;
  const double vdw_reach = vdw_.reach_m();
  std::vector<PreparedWall> prepared;
  for (const Wall& w : walls_) prepared.push_back(prepare(w));

  // Thread t's share of every wall's near particles (inside a parallel region of `threads`).
  auto pass = [&](int t) {
    WallLoad* my = partial_.data() + static_cast<std::size_t>(t) * nw;
    StabilityReport& my_worst = worst_[t];
    const Vec3* __restrict pos = p.position.data();
    const double* __restrict rad = p.radius.data();
    Vec3* __restrict force = ctx.force.data();
    Vec3* __restrict torque = ctx.torque.data();
    for (std::size_t w = 0; w < nw; ++w) {
      const PreparedWall pw = prepared[w];
      Vec3* __restrict spr = springs_[w].data();
      const std::uint32_t* __restrict near = near_[w].data();
      const std::size_t count = near_[w].size();
      WallLoad load;
#pragma omp for schedule(static) nowait
      for (std::size_t q = 0; q < count; ++q) {
        const std::size_t i = near[q];
        const double r = rad[i];
        Vec3& spring = spr[i];
        if (gap_of(pw, pos[i], r) >= vdw_reach) {  // out of reach
          spring.setZero();
          continue;
        }
        const WallGeometry g = geometry(pw, pos[i], r);
        const double f_vdw = vdw_.attraction(g.gap, 2.0 * r);
        Vec3 f = -f_vdw * g.n;
        if (g.gap < 0.0) {
          const double overlap = -g.gap;
          const Vec3 v_rel = p.velocity[i] - r * p.angular_velocity[i].cross(g.n) - g.wall_velocity;
          const ContactForce cf =
              voigt_force(g.n, overlap, v_rel, law_.coefficients(overlap, g.r_eff, p.mass[i]),
                          law_.friction(), dt, spring);
          f += cf.f_n * g.n + cf.f_t;
          torque[i] -= r * g.n.cross(cf.f_t);
          const double ratio = overlap / r;
          if (ratio > my_worst.max_overlap_ratio) {
            my_worst = {ratio, static_cast<std::int64_t>(i)};
          }
          ++load.contacts;
          load.shear_sum_N += cf.f_t.norm();
          load.normal_sum_N += cf.f_n;
          // The particle pushes the wall with -f_t.
          load.shear_along_motion_sum_N -= cf.f_t.dot(g.motion_direction);
        } else {
          spring.setZero();
        }
        force[i] += f;
        load.force_N -= f;
        load.torque_z_N_m -= g.lever.x() * f.y() - g.lever.y() * f.x();
      }
      my[w] = load;
    }
  };

  // The near lists' displacement check (moved_beyond(): raw displacements, a rebuild when one
  // exceeds near_skin) and the pass in one parallel region when the lists are in use on
  // several threads and no rebuild falls due; otherwise the check, the rebuild and the pass
  // one after the other.
  bool passed = false;
  if (near_surfaces_valid(p) && n >= 4096 && threads_for_lists() > 1) {
    prepare_scratch();
    const double limit = near_skin_m_;
    const double limit2 = limit * limit;
    const Vec3* __restrict x = p.position.data();
    const Vec3* __restrict ref = near_position_.data();
    bool moved = false;
#pragma omp parallel num_threads(threads)
    {
#pragma omp for schedule(static) reduction(|| : moved)
      for (std::size_t i = 0; i < n; ++i) {
        if ((x[i] - ref[i]).squaredNorm() > limit2) moved = true;
      }
      if (!moved) pass(omp_get_thread_num());
    }
    passed = !moved;
    if (moved) build_near_lists(p);
  } else if (!near_lists_valid(p)) {
    build_near_lists(p);
  }
  if (!passed) {
    prepare_scratch();
#pragma omp parallel num_threads(threads) if (threads > 1)
    pass(omp_get_thread_num());
  }
  // Sum per-thread partials in thread order: deterministic for a given thread count.
  for (std::size_t w = 0; w < nw; ++w) {
    WallLoad total;
    for (int t = 0; t < threads; ++t) {
      const WallLoad& q = partial_[static_cast<std::size_t>(t) * nw + w];
      total.force_N += q.force_N;
      total.torque_z_N_m += q.torque_z_N_m;
      total.contacts += q.contacts;
      total.shear_sum_N += q.shear_sum_N;
      total.normal_sum_N += q.normal_sum_N;
      total.shear_along_motion_sum_N += q.shear_along_motion_sum_N;
    }
    loads_[w] = total;
  }
  stability_ = {};
  for (const auto& s : worst_) {
    if (s.max_overlap_ratio > stability_.max_overlap_ratio) stability_ = s;
  }
}

template <class Law>
double WallContacts<Law>::critical_time_step(const ParticleStore& p) const {
  // A wall is a partner of infinite mass: m* = m, R* = r (plane). Same estimate as for pairs.
  double dt = std::numeric_limits<double>::infinity();
  if (p.size() == 0 || walls_.empty()) return dt;
  const double r = *std::min_element(p.radius.begin(), p.radius.end());
  const double m = *std::min_element(p.mass.begin(), p.mass.end());
  const double overlap = 0.05 * r;
  const double kn = law_.normal_tangent_stiffness(r, overlap);
  const double cn = law_.normal_damping(r, m, overlap);
  dt = std::min(dt, damped_critical_time_step(std::sqrt(kn / m), cn / (2.0 * std::sqrt(kn * m))));
  const double kt = law_.tangential_stiffness(r, overlap);
  const double ct = law_.tangential_stability_damping(r, m, overlap);
  const double m_t = 2.0 / 7.0 * m;  // contact point of a sphere against a fixed wall
  dt = std::min(dt,
                damped_critical_time_step(std::sqrt(kt / m_t), ct / (2.0 * std::sqrt(kt * m_t))));
  return dt;
}

template class WallContacts<VoigtContact>;
template class WallContacts<LinearContact>;

}  // namespace magbrush
