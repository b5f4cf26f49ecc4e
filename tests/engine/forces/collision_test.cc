// Two-body contact tests against closed-form solutions.
#include <gtest/gtest.h>

#include <cmath>

#include "core/units.h"
#include "engine/forces/open_box.h"
#include "forces/gravity.h"
#include "forces/linear_contact.h"
#include "forces/particle_contacts.h"
#include "forces/voigt_contact.h"
#include "forces/walls.h"
#include "sim/simulation.h"

namespace magbrush {
namespace collision_test {

constexpr double kR = 25e-6;     // m
constexpr double kRho = 5000.0;  // kg/m^3
const VanDerWaalsParams kNoVdw{.enabled = false};

using testing::open_box;

// Head-on collision of two equal spheres under the linear spring-dashpot: the overlap obeys
//   delta'' + 2 zeta w0 delta' + w0^2 delta = 0,  delta(0) = 0, delta'(0) = v0 (approach speed),
// with w0 = sqrt(k_n / m*), zeta = gamma_n / (2 w0) (the dashpot force is m* gamma_n delta').
// Underdamped: delta(t) = (v0 / wd) exp(-zeta w0 t) sin(wd t), wd = w0 sqrt(1 - zeta^2); contact
// lasts t_c = pi / wd and the rebound speed is e v0 with e = exp(-zeta pi / sqrt(1 - zeta^2)).
TEST(Collision, LinearHeadOnMatchesDampedOscillator) {
  LinearContactParams lp;  // benchmark values: k_n = 100 N/m, gamma_n = 3.3687e5 1/s
  lp.friction = 0.0;
  ParticleStore p;
  p.add(Vec3(-kR, 0, 0), kR, kRho);
  p.add(Vec3(kR, 0, 0), kR, kRho);  // touching
  const double v_half = 0.05;       // each moves at 0.05 m/s: approach speed v0 = 0.1 m/s
  p.velocity[0] = Vec3(v_half, 0, 0);
  p.velocity[1] = Vec3(-v_half, 0, 0);
  const double m_eff = 0.5 * p.mass[0];
  const double w0 = std::sqrt(lp.k_n_N_per_m / m_eff);
  const double zeta = lp.gamma_n_per_s / (2.0 * w0);
  const double wd = w0 * std::sqrt(1.0 - zeta * zeta);
  const double t_c = kPi / wd;
  const double v0 = 2.0 * v_half;

  SimulationSettings s;
  s.dt_s = t_c / 2000.0;
  Simulation sim(std::move(p), open_box(), s);
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact(lp), kNoVdw, 1e-6));
  sim.setup();
  double max_err = 0.0, peak = v0 / w0;
  double t_sep = -1.0;
  while (sim.time_s() < 2.0 * t_c) {
    sim.step();
    const auto& q = sim.particles();
    const double overlap = 2.0 * kR - (q.position[1] - q.position[0]).norm();
    const double t = sim.time_s();
    if (t_sep < 0.0) {
      const double expected = v0 / wd * std::exp(-zeta * w0 * t) * std::sin(wd * t);
      max_err = std::max(max_err, std::abs(std::max(overlap, 0.0) - std::max(expected, 0.0)));
      if (overlap < 0.0) t_sep = t;
    }
  }
  // Velocity Verlet with the dashpot on half-step velocities: O(dt) local damping error, so at
  // dt = t_c / 2000 the overlap history is within 0.2 % of its peak and t_c within 0.2 %.
  EXPECT_LT(max_err, 2e-3 * peak);
  EXPECT_NEAR(t_sep, t_c, 2e-3 * t_c);
  const double e = std::exp(-zeta * kPi / std::sqrt(1.0 - zeta * zeta));  // ~0.50
  const double rebound = sim.particles().velocity[1].x() - sim.particles().velocity[0].x();
  EXPECT_NEAR(rebound, e * v0, 3e-3 * v0);
}

// Critically damped (zeta = 1): delta(t) = v0 t exp(-w0 t); the pair never rebounds, the overlap
// peaks at t = 1/w0 with v0 / (e w0) and returns to zero only asymptotically ("overdamped
// return").
TEST(Collision, CriticallyDampedReturnsWithoutRebound) {
  LinearContactParams lp;
  lp.friction = 0.0;
  ParticleStore p;
  p.add(Vec3(-kR, 0, 0), kR, kRho);
  p.add(Vec3(kR, 0, 0), kR, kRho);
  p.velocity[0] = Vec3(0.05, 0, 0);
  p.velocity[1] = Vec3(-0.05, 0, 0);
  const double m_eff = 0.5 * p.mass[0];
  const double w0 = std::sqrt(lp.k_n_N_per_m / m_eff);
  lp.gamma_n_per_s = 2.0 * w0;
  const double v0 = 0.1;
  SimulationSettings s;
  s.dt_s = 1.0 / w0 / 2000.0;
  Simulation sim(std::move(p), open_box(), s);
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact(lp), kNoVdw, 1e-6));
  sim.setup();
  double max_err = 0.0;
  for (int k = 0; k < 20000; ++k) {  // ten time constants
    sim.step();
    const auto& q = sim.particles();
    const double overlap = 2.0 * kR - (q.position[1] - q.position[0]).norm();
    const double t = sim.time_s();
    max_err = std::max(max_err, std::abs(overlap - v0 * t * std::exp(-w0 * t)));
    ASSERT_GT(overlap, -1e-15) << "a critically damped pair must not separate, t = " << t;
  }
  EXPECT_LT(max_err, 2e-3 * v0 / (std::exp(1.0) * w0));
}

// A sphere resting on a plane under gravity, with the paper's law: at rest eq. (3) leaves
// K_n delta = F, i.e. (2/3) E/(1 - nu^2) sqrt(R* delta) delta = F with R* = r for a plane, so
//   delta = (3 F (1 - nu^2) / (2 E sqrt(r)))^(2/3),
// with F = m g, plus the van der Waals pull A r / (6 h0^2) of eq. (13) (h0 = 0.4 nm) when on.
void expect_resting_overlap(bool with_vdw) {
  VoigtMaterial mat;
  ParticleStore p;
  p.add(Vec3(0, kR, 0), kR, kRho);
  const double g = 9.81;
  const double weight = p.mass[0] * g;
  VanDerWaalsParams vdw;
  vdw.enabled = with_vdw;
  const double pull = with_vdw ? vdw.hamaker_J * kR / (6.0 * vdw.min_gap_m * vdw.min_gap_m) : 0.0;
  const double nu = mat.poisson_ratio;
  const double expected = std::pow(
      3.0 * (weight + pull) * (1.0 - nu * nu) / (2.0 * mat.young_modulus_Pa * std::sqrt(kR)),
      2.0 / 3.0);
  SimulationSettings s;
  s.dt_s = 2e-9;
  Simulation sim(std::move(p), open_box(), s);
  sim.add(std::make_unique<WallContacts<VoigtContact>>(VoigtContact(mat), vdw,
                                                       std::vector<Wall>{{"floor", PlaneWall{}}}));
  sim.add(std::make_unique<Gravity>(Vec3(0, -g, 0)));
  sim.setup();
  sim.run(100000);  // 0.2 ms, many contact periods of critical damping
  const double overlap = kR - sim.particles().position[0].y();
  // Critically damped: the residual motion has decayed to round-off; 1e-6 relative.
  EXPECT_NEAR(overlap, expected, 1e-6 * expected);
}

TEST(Collision, SphereRestsOnWallWithHertzOverlap) { expect_resting_overlap(false); }
TEST(Collision, SphereRestsOnWallWithHertzOverlapIncludingVanDerWaals) {
  expect_resting_overlap(true);
}

// A sphere dropped at rest on a plane moving at U along x. In the wall's frame it slides
// backwards at U; Coulomb friction mu m g acts until rolling: slip speed U - v - r w = U - 3.5
// mu g t (v' = mu g, r w' = (5/2) mu g for a solid sphere), so rolling starts at
// t* = U / (3.5 mu g), after which v = 2U/7 and, relative to the wall, v - U = -r w: the
// rolling condition v_rel = omega r.
TEST(Collision, SlidingOnMovingWallFrictionThenRolling) {
  VoigtMaterial mat;  // mu = 0.58
  const double U = 0.01, g = 9.81;
  ParticleStore p;
  p.add(Vec3(0, kR - 1.5e-9, 0), kR, kRho);  // near its resting overlap
  SimulationSettings s;
  s.dt_s = 5e-9;
  Simulation sim(std::move(p), open_box(), s);
  auto& walls = sim.add(std::make_unique<WallContacts<VoigtContact>>(
      VoigtContact(mat), kNoVdw,
      std::vector<Wall>{{"belt", PlaneWall{.velocity_m_per_s = Vec3(U, 0, 0)}}}));
  sim.add(std::make_unique<Gravity>(Vec3(0, -g, 0)));
  sim.setup();
  const double t_star = U / (3.5 * mat.friction * g);
  double max_ratio_err = 0.0;
  while (sim.time_s() < 0.8 * t_star) {
    sim.step();
    if (sim.time_s() > 0.1 * t_star) {  // after the normal contact has settled
      const WallLoad& l = walls.loads()[0];
      const double ratio = l.shear_sum_N / l.normal_sum_N;
      max_ratio_err = std::max(max_ratio_err, std::abs(ratio - mat.friction));
    }
  }
  EXPECT_LT(max_ratio_err, 1e-3 * mat.friction);  // sliding: |F_t| = mu F_n
  EXPECT_NEAR(sim.particles().velocity[0].x(), mat.friction * g * sim.time_s(),
              1e-2 * U);  // v = mu g t while sliding
  while (sim.time_s() < 1.5 * t_star) sim.step();
  const auto& q = sim.particles();
  EXPECT_NEAR(q.velocity[0].x(), 2.0 * U / 7.0, 5e-3 * U);
  // Rolling: the contact point at -r y moves with the wall: v + omega x (-r y) = v + r omega_z
  // = U, i.e. relative to the wall the sphere rolls with |v - U| = |omega| r.
  const double v_contact = q.velocity[0].x() + q.angular_velocity[0].z() * kR;
  EXPECT_NEAR(v_contact, U, 5e-3 * U);
}

// Head-on collision of two equal spheres under the paper's law, eqs (3)-(8), with the dashpot
// scaled by damping_ratio zeta.
// zeta = 0: Hertz, F = K delta^(3/2) with K = (4/3) E* sqrt(R*) (voigt_contact.h). Energy gives
// the peak overlap delta_m = (5 m* v0^2 / (4 K))^(2/5) and the contact lasts
// t_c = 2 (delta_m / v0) int_0^1 dx / sqrt(1 - x^(5/2)) = 2.9432 delta_m / v0 (Johnson 1985,
// sec. 11.4); the pair separates at v0.
// zeta > 0: eta_n = 2 zeta sqrt(m* K_n) ~ delta^(1/4); scaling delta by delta_m and t by
// delta_m / v0 removes v0 from the equation of motion, so the restitution coefficient is the
// same at every impact speed (Tsuji et al. 1992) and below 1.
struct HertzCollision {
  double rebound_ratio;  // separation speed / approach speed
  double contact_time_s;
  double peak_overlap_m;
};

HertzCollision hertz_collision(double zeta, double v0, double dt_s) {
  VoigtMaterial m;
  m.friction = 0.0;
  m.damping_ratio = zeta;
  ParticleStore p;
  p.add(Vec3(-kR, 0, 0), kR, kRho);
  p.add(Vec3(kR, 0, 0), kR, kRho);
  p.velocity[0] = Vec3(0.5 * v0, 0, 0);
  p.velocity[1] = Vec3(-0.5 * v0, 0, 0);
  SimulationSettings s;
  s.dt_s = dt_s;
  Simulation sim(std::move(p), open_box(), s);
  sim.add(std::make_unique<ParticleContacts<VoigtContact>>(VoigtContact(m), kNoVdw, 1e-6));
  sim.setup();
  HertzCollision c{0.0, -1.0, 0.0};
  for (int k = 0; k < 1000000 && c.contact_time_s < 0.0; ++k) {
    sim.step();
    const auto& q = sim.particles();
    const double overlap = 2.0 * kR - (q.position[1] - q.position[0]).norm();
    c.peak_overlap_m = std::max(c.peak_overlap_m, overlap);
    if (overlap < 0.0) c.contact_time_s = sim.time_s();
  }
  const auto& q = sim.particles();
  c.rebound_ratio = (q.velocity[1].x() - q.velocity[0].x()) / v0;
  return c;
}

TEST(Collision, HertzElasticMatchesContactTimeAndPeakOverlap) {
  const double v0 = 0.1;
  const double nu = 0.3, e_mod = 1e8;
  const double e_star = e_mod / (2.0 * (1.0 - nu * nu));
  const double r_star = 0.5 * kR;
  const double m_star = 0.5 * kRho * 4.0 / 3.0 * kPi * kR * kR * kR;
  const double k = 4.0 / 3.0 * e_star * std::sqrt(r_star);
  const double delta_m = std::pow(5.0 * m_star * v0 * v0 / (4.0 * k), 0.4);
  const double t_c = 2.9432 * delta_m / v0;
  const HertzCollision c = hertz_collision(0.0, v0, t_c / 4000.0);
  // Velocity Verlet at t_c / 4000: errors of order (dt / t_c)^2, far below these tolerances.
  EXPECT_NEAR(c.peak_overlap_m, delta_m, 1e-3 * delta_m);
  EXPECT_NEAR(c.contact_time_s, t_c, 2e-3 * t_c);
  EXPECT_NEAR(c.rebound_ratio, 1.0, 1e-3);
}

TEST(Collision, HertzDampingRatioGivesSpeedIndependentRestitution) {
  const double dt = 5e-10;  // t_c is ~3.2 us at 0.4 m/s (the fastest here): > 6,000 steps
  const HertzCollision slow = hertz_collision(0.3, 0.05, dt);
  const HertzCollision fast = hertz_collision(0.3, 0.4, dt);
  EXPECT_LT(slow.rebound_ratio, 0.9);
  EXPECT_GT(slow.rebound_ratio, 0.3);
  EXPECT_NEAR(fast.rebound_ratio, slow.rebound_ratio, 5e-3);
  // More damping, less rebound.
  EXPECT_LT(hertz_collision(0.6, 0.05, dt).rebound_ratio, slow.rebound_ratio - 0.05);
}

}  // namespace collision_test
}  // namespace magbrush
