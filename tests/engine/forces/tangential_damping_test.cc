// The tangential dashpot of eq. (4) against the time step (issue 11): one of the paper's
// carriers pressed on a plane wall by a constant normal force, the wall moving tangentially,
// integrated by the engine (Simulation, WallContacts<VoigtContact>, velocity Verlet) with the
// explicit and the implicit tangential dashpot (/run/tangential_damping).
//
// The closed form. With the normal force constant the overlap delta, and with it K_t and
// eta_t (eqs 6, 8), are constant. The contact point of a solid sphere on a fixed wall moves
// under a tangential force F with effective mass m_t = (2/7) m (translation 1/m plus rotation
// r^2 / I = 5 / (2 m)), so while it sticks its slip xi relative to the wall obeys
//   m_t xi'' = F = -(K_t xi + eta_t xi'),
// a damped oscillator with omega_t = sqrt(K_t / m_t) and damping ratio
// zeta_t = eta_t / (2 sqrt(K_t m_t)) = sqrt(7/2) = 1.87 for the paper's damping ratio of 1
// (eta_t = 2 sqrt(m K_t), eqs 7-8 with m* = m): overdamped, roots
// l_1,2 = omega_t (-zeta_t +- sqrt(zeta_t^2 - 1)). The wall starts smoothly under the carrier
// at rest, V(t) = V (1 - e^(-t/tau)) with tau = 1e-7 s (a load on the contact's own time
// scale, as a collision in the brush), so with the slip velocity xi' = (contact point) - V(t)
//   m_t xi'' + eta_t xi' + K_t xi = -m_t V'(t) = -(m_t V / tau) e^(-t/tau),
//   xi = B e^(-t/tau) + A_1 e^(l_1 t) + A_2 e^(l_2 t),  xi(0) = xi'(0) = 0,
//   B = -(m_t V / tau) / (m_t / tau^2 - eta_t / tau + K_t),
// and the force on the carrier is F = -(K_t xi + eta_t xi'). The carrier ends rolling at 2V/7.
// Sliding (V large): |F| = mu F_n until the slip has stopped.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/forces/open_box.h"
#include "forces/gravity.h"
#include "forces/voigt_contact.h"
#include "forces/walls.h"
#include "sim/simulation.h"

namespace magbrush {
namespace tangential_damping_test {

constexpr double kR = 25e-6;     // m, the paper's 50 um carrier
constexpr double kRho = 5000.0;  // kg/m^3
const VanDerWaalsParams kNoVdw{.enabled = false};

using testing::open_box;

struct Transient {
  std::vector<double> t_s, f_N;  // the tangential force on the carrier along the wall's motion
  std::vector<double> normal_N;  // the normal contact force
  double f_n_N = 0.0;            // normal force at the start
  double k_t = 0.0, c_t = 0.0, m_t = 0.0;
  double final_velocity = 0.0;  // carrier's, along the wall's motion
  bool finite = true;
};

constexpr double kRamp_s = 1e-7;  // tau of the wall's start

// The carrier rests on the wall at an overlap of 5 % of its radius (the overlap of the engine's
// critical-step estimate) under a body acceleration, then the wall starts towards `v_wall`
// (V(t) above; each step moves it at its speed at the step's midpoint, the time of the
// half-step velocity the slip is integrated with) and the run goes on for `duration_s`.
Transient run_transient(TangentialDamping mode, double dt_s, double v_wall, double duration_s) {
  VoigtMaterial mat;  // paper: E = 0.1 GPa, nu = 0.3, mu = 0.58, damping ratio 1
  mat.tangential_damping = mode;
  const VoigtContact law(mat);
  const double overlap = 0.05 * kR;
  ParticleStore p;
  p.add(Vec3(0, kR - overlap, 0), kR, kRho);
  const double m = p.mass[0];
  // Eq. (3) at rest: F_n = K_n delta, K_n = (2/3) E / (1 - nu^2) sqrt(R* delta), R* = r.
  const double nu = mat.poisson_ratio;
  const double f_n =
      2.0 / 3.0 * mat.young_modulus_Pa / (1.0 - nu * nu) * std::sqrt(kR * overlap) * overlap;
  SimulationSettings s;
  s.dt_s = dt_s;
  s.enforce_critical_time_step = false;  // the point is to go past the estimate
  Simulation sim(std::move(p), open_box(), s);
  auto& walls = sim.add(std::make_unique<WallContacts<VoigtContact>>(
      law, kNoVdw, std::vector<Wall>{{"roll", PlaneWall{}}}));
  sim.add(std::make_unique<Gravity>(Vec3(0, -f_n / m, 0)));
  sim.setup();
  Transient out;
  out.f_n_N = f_n;
  out.k_t = law.tangential_stiffness(kR, overlap);
  out.c_t = law.tangential_damping(kR, m, overlap);
  out.m_t = 2.0 / 7.0 * m;
  const double t0 = sim.time_s();
  const auto steps = static_cast<std::int64_t>(std::llround(duration_s / dt_s));
  for (std::int64_t n = 0; n < steps; ++n) {
    const double t_mid = (static_cast<double>(n) + 0.5) * dt_s;
    std::get<PlaneWall>(walls.mutable_walls()[0].shape).velocity_m_per_s =
        Vec3(v_wall * (1.0 - std::exp(-t_mid / kRamp_s)), 0, 0);
    sim.step();
    const double f = -walls.loads()[0].shear_along_motion_sum_N;  // the wall gets -F_t
    out.t_s.push_back(sim.time_s() - t0);
    out.f_N.push_back(f);
    out.normal_N.push_back(walls.loads()[0].normal_sum_N);
    if (!std::isfinite(f)) {
      out.finite = false;
      break;
    }
  }
  out.final_velocity = sim.particles().velocity[0].x();
  return out;
}

double exact_force(const Transient& tr, double v_wall, double t) {
  const double w = std::sqrt(tr.k_t / tr.m_t);
  const double zeta = tr.c_t / (2.0 * std::sqrt(tr.k_t * tr.m_t));
  const double root = std::sqrt(zeta * zeta - 1.0);
  const double l1 = w * (-zeta + root), l2 = w * (-zeta - root), lr = -1.0 / kRamp_s;
  const double b = -(tr.m_t * v_wall / kRamp_s) / (tr.m_t * lr * lr + tr.c_t * lr + tr.k_t);
  // xi(0) = b + a1 + a2 = 0, xi'(0) = b lr + a1 l1 + a2 l2 = 0.
  const double a1 = b * (l2 - lr) / (l1 - l2);
  const double a2 = -b - a1;
  const double xi = b * std::exp(lr * t) + a1 * std::exp(l1 * t) + a2 * std::exp(l2 * t);
  const double dxi =
      b * lr * std::exp(lr * t) + a1 * l1 * std::exp(l1 * t) + a2 * l2 * std::exp(l2 * t);
  return -(tr.k_t * xi + tr.c_t * dxi);
}

// Relative L2 error of the sampled force history against the closed form, and the time
// average of the force over the run against the closed form's (its impulse per time).
struct HistoryError {
  double l2 = 0.0;
  double mean = 0.0;
};
HistoryError history_error(const Transient& tr, double v_wall) {
  double e2 = 0.0, f2 = 0.0, sum = 0.0, sum_exact = 0.0;
  for (std::size_t n = 0; n < tr.t_s.size(); ++n) {
    const double fe = exact_force(tr, v_wall, tr.t_s[n]);
    e2 += (tr.f_N[n] - fe) * (tr.f_N[n] - fe);
    f2 += fe * fe;
    sum += std::abs(tr.f_N[n]);
    sum_exact += std::abs(fe);
  }
  return {std::sqrt(e2 / f2), sum / sum_exact - 1.0};
}

constexpr double kStickSpeed = 1e-4;  // m/s: F(0+) = eta_t V = 0.03 mu F_n, it sticks
constexpr double kStickRun = 1e-5;    // s: 6.8 of the slow time constant 1 / |l_1| = 1.48 us

// The mechanism of issue 11 in numbers. The explicit dashpot's per-step factor on the contact's
// slip velocity is 1 - eta_t dt / m_t (eta_t / m_t = 2 zeta_t omega_t = 8.7e6 1/s here): 0.91
// at 1e-8 s, 0.13 at 1e-7 s, -0.31 at 1.5e-7 s (the slip velocity reverses every step), and
// its modified equation m_t (1 - zeta_t omega_t dt) xi'' + eta_t xi' + K_t xi = 0 has the
// contact's inertia cut by 4 % at 1e-8 s and 44 % at 1e-7 s: first order in dt. The implicit
// dashpot is centred for the contact alone, but the wall's acceleration here is a load the
// contact's own prediction u_n+1 = u_n + dt F_t / m_t does not hold, so under it the implicit
// scheme is first order too (its error is g = eta_t dt / (2 m_t) times that load).
// Measured relative L2 errors of the force history (explicit, implicit): 1e-9 s 0.004; 1e-8 s
// 0.039, 0.044; 5e-8 s 0.16, 0.19; 1e-7 s 0.25, 0.28; 1.5e-7 s 0.45, 0.31. The tolerances
// below are these with a margin of about 20 %: both converge to the closed form at first
// order, neither is accurate to better than ~25 % in a loaded transient of 1e-7 s at 1e-7 s,
// and only past the contact's explicit time scale m_t / eta_t = 1.15e-7 s is the implicit
// scheme the better one.
TEST(TangentialDamping, Issue11LoadedStickTransientConvergesToTheClosedFormUnderEitherScheme) {
  struct Expect {
    double dt, explicit_max, implicit_max;
  };
  for (const Expect& x : {Expect{1e-8, 0.047, 0.053}, Expect{5e-8, 0.20, 0.23},
                          Expect{1e-7, 0.30, 0.34}, Expect{1.5e-7, 0.55, 0.37}}) {
    const double dt = x.dt;
    const Transient ex = run_transient(TangentialDamping::kExplicit, dt, kStickSpeed, kStickRun);
    const Transient im = run_transient(TangentialDamping::kImplicit, dt, kStickSpeed, kStickRun);
    const HistoryError e = history_error(ex, kStickSpeed), i = history_error(im, kStickSpeed);
    std::printf(
        "dt %.3g s: L2 error explicit %.4f implicit %.4f; mean |F| explicit %+.4f "
        "implicit %+.4f\n",
        dt, e.l2, i.l2, e.mean, i.mean);
    EXPECT_LT(e.l2, x.explicit_max) << "dt " << dt;
    EXPECT_LT(i.l2, x.implicit_max) << "dt " << dt;
    if (dt > 1.2e-7) {
      EXPECT_LT(i.l2, e.l2) << "dt " << dt;
    }
    // Momentum: the carrier ends rolling at 2V/7 under either scheme.
    EXPECT_NEAR(ex.final_velocity, 2.0 / 7.0 * kStickSpeed, 1e-3 * kStickSpeed);
    EXPECT_NEAR(im.final_velocity, 2.0 / 7.0 * kStickSpeed, 1e-3 * kStickSpeed);
  }
  // First order: a tenth of the step, about a tenth of the error (0.0040 at 1e-9 s).
  const Transient fine = run_transient(TangentialDamping::kExplicit, 1e-9, kStickSpeed, kStickRun);
  EXPECT_LT(history_error(fine, kStickSpeed).l2, 0.006);
}

// Past the explicit limit of this contact, 2 / omega_t (sqrt(1 + zeta_t^2) - zeta_t) = 2.15e-7 s,
// the explicit tangential mode grows until the Coulomb cap bounds it: the force keeps
// reversing at mu F_n long after the closed form has decayed (the "bounded tangential
// instability" of docs/accuracy.md). The implicit dashpot's limit for one contact is the
// undamped 2 / omega_t = 8.6e-7 s: at 3e-7 and 6e-7 s the transient decays as it should.
TEST(TangentialDamping, Issue11ImplicitStaysStableWhereExplicitRingsAtTheCoulombCap) {
  for (double dt : {3e-7, 6e-7}) {
    const double run = 40 * dt + kStickRun;
    const Transient ex = run_transient(TangentialDamping::kExplicit, dt, kStickSpeed, run);
    const Transient im = run_transient(TangentialDamping::kImplicit, dt, kStickSpeed, run);
    double late_ex = 0.0, late_im = 0.0;  // largest |F| over the last half
    for (std::size_t n = ex.f_N.size() / 2; n < ex.f_N.size(); ++n) {
      late_ex = std::max(late_ex, std::abs(ex.f_N[n]));
    }
    for (std::size_t n = im.f_N.size() / 2; n < im.f_N.size(); ++n) {
      late_im = std::max(late_im, std::abs(im.f_N[n]));
    }
    const double cap = 0.58 * ex.f_n_N;
    std::printf("dt %.3g s: late max |F_t| / (mu F_n) explicit %.3g implicit %.3g\n", dt,
                late_ex / cap, late_im / cap);
    EXPECT_GT(late_ex, 0.5 * cap) << "dt " << dt;  // rings at the cap
    // The closed form is below 1e-10 of its start at the last half; 1e-6 of the cap.
    EXPECT_LT(late_im, 1e-6 * cap) << "dt " << dt;
    EXPECT_NEAR(im.final_velocity, 2.0 / 7.0 * kStickSpeed, 1e-3 * kStickSpeed);
  }
}

// Sliding: the wall starting towards 2 m/s (tau = 0.1 us) drags the carrier at
// |F_t| = mu F_n (Coulomb, eq. 4) for the first ~0.25 us, then it sticks and ends rolling at
// 2V/7. Under the implicit dashpot the spring is reset to what the capped force implies
// (contact_kinematics.h), so the force stays at the cap while it slides; it never exceeds it.
TEST(TangentialDamping, Issue11SlidingForceIsTheCoulombLimitUnderEitherScheme) {
  const double v = 2.0;
  for (auto mode : {TangentialDamping::kExplicit, TangentialDamping::kImplicit}) {
    for (double dt : {1e-8, 1e-7}) {
      const Transient tr = run_transient(mode, dt, v, kStickRun);
      int sliding = 0;
      for (std::size_t n = 0; n < tr.t_s.size(); ++n) {
        const double ratio = std::abs(tr.f_N[n]) / (0.58 * tr.normal_N[n]);
        EXPECT_LE(ratio, 1.0 + 1e-12) << "dt " << dt << " t " << tr.t_s[n];
        if (tr.t_s[n] > 0.09e-6 && tr.t_s[n] < 0.21e-6) {
          EXPECT_NEAR(ratio, 1.0, 1e-12) << "dt " << dt << " t " << tr.t_s[n];  // at the cap
          ++sliding;
        }
      }
      EXPECT_GE(sliding, 1);
      EXPECT_NEAR(tr.final_velocity, 2.0 / 7.0 * v, 1e-3 * v) << "dt " << dt;
    }
  }
}

// The critical-step estimate follows the scheme: the explicit one is the damped tangential
// limit, the implicit one the normal mode's (2 / omega_n (sqrt(1 + zeta_n^2) - zeta_n) with the
// tangent stiffness 1.5 K_n), the undamped tangential limit 2 / omega_t being longer.
TEST(TangentialDamping, CriticalStepOfTheImplicitDashpotIsTheNormalModes) {
  ParticleStore p;
  p.add(Vec3(0, kR, 0), kR, kRho);
  const double m = p.mass[0], overlap = 0.05 * kR;
  VoigtMaterial mat;
  const double dt_ex = WallContacts<VoigtContact>(VoigtContact(mat), kNoVdw, {{"w", PlaneWall{}}})
                           .critical_time_step(p);
  mat.tangential_damping = TangentialDamping::kImplicit;
  const VoigtContact law(mat);
  const double dt_im =
      WallContacts<VoigtContact>(law, kNoVdw, {{"w", PlaneWall{}}}).critical_time_step(p);
  const double kn = law.normal_tangent_stiffness(kR, overlap);
  const double zn = law.normal_damping(kR, m, overlap) / (2.0 * std::sqrt(kn * m));
  const double normal = 2.0 / std::sqrt(kn / m) * (std::sqrt(1.0 + zn * zn) - zn);
  const double kt = law.tangential_stiffness(kR, overlap), mt = 2.0 / 7.0 * m;
  const double zt = law.tangential_damping(kR, m, overlap) / (2.0 * std::sqrt(kt * mt));
  const double tangential = 2.0 / std::sqrt(kt / mt) * (std::sqrt(1.0 + zt * zt) - zt);
  EXPECT_NEAR(dt_ex, tangential, 1e-12 * tangential);
  EXPECT_NEAR(dt_im, normal, 1e-12 * normal);
  EXPECT_GT(2.0 / std::sqrt(kt / mt), normal);
}

}  // namespace tangential_damping_test
}  // namespace magbrush
