// InducedDipoleOptions::force_interval_steps: the field sample and the eq. (9) dipole forces
// computed at force-update steps and held per carrier in between (magnetics/induced_dipole.h,
// "Held dipole forces").
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "core/error.h"
#include "core/units.h"
#include "magnetics/induced_dipole.h"

namespace magbrush {
namespace induced_dipole_hold_test {

constexpr double kR_m = 2.5e-5;     // carriers of 50 um diameter
constexpr double kRho = 5000.0;     // kg/m^3
constexpr double kCentre_m = 1e-3;  // the bed sits around (1 mm, 0, 0)

// B(x) = B0 + G (x - c), G symmetric and traceless (curl- and divergence-free), so that the
// external part of eq. (9) is not zero.
class GradientField final : public ExternalField {
 public:
  GradientField() {
    G_ << 20.0, 5.0, 0.0, 5.0, -12.0, 3.0, 0.0, 3.0, -8.0;  // T/m
  }
  FieldSample sample(const Vec3& x) const override {
    return {Vec3(0.0, 0.02, 0.1) + G_ * (x - Vec3(kCentre_m, 0.0, 0.0)), G_};
  }

 private:
  Mat3 G_;
};

InducedDipoleOptions options(int update_interval, int force_interval,
                             DipoleMethod method = DipoleMethod::kMutual) {
  InducedDipoleOptions o;
  o.method = method;
  o.cutoff_diameters = 2.5;
  o.tolerance = 1e-10;
  o.update_interval_steps = update_interval;
  o.force_interval_steps = force_interval;
  return o;
}

// 200 non-overlapping carriers at random in a cube 0.35 mm wide around the centre.
ParticleStore bed(std::uint64_t seed) {
  const double side = 3.5e-4;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5 * side, 0.5 * side);
  ParticleStore p;
  while (p.size() < 200) {
    const Vec3 x(kCentre_m + u(rng), u(rng), u(rng));
    bool free = true;
    for (const Vec3& y : p.position) free = free && (x - y).squaredNorm() >= 4.0 * kR_m * kR_m;
    if (free) p.add(x, kR_m, kRho);
  }
  return p;
}

std::vector<Vec3> step_forces(InducedDipoleModel& model, const ParticleStore& p,
                              std::int64_t step) {
  std::vector<Vec3> f(p.size(), Vec3::Zero()), t(p.size(), Vec3::Zero());
  const Box box;
  ForceContext ctx{box, 1e-8, step, step * 1e-8, f, t};
  model.compute(p, ctx);
  return f;
}

// Per step: an event hook (may move the carriers or tell the models), then the forces and
// moments of both models on the same carriers; the carriers jitter by 1 % of a radius per
// step (no list rebuild within 20 steps: the skin's half is 20 %).
using Event = std::function<void(int step, ParticleStore&, InducedDipoleModel&)>;
struct Trace {
  std::vector<std::vector<Vec3>> force, moment;
};
Trace trace(const InducedDipoleOptions& o, int steps, int near_half_angle_deg = -1,
            const Event& event = {}) {
  ParticleStore p = bed(5);
  InducedDipoleModel model(std::make_shared<GradientField>(), o);
  if (near_half_angle_deg >= 0) model.set_near_region(near_half_angle_deg);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-0.01 * kR_m, 0.01 * kR_m);
  Trace t;
  for (int s = 0; s < steps; ++s) {
    if (event) event(s, p, model);
    t.force.push_back(step_forces(model, p, s));
    t.moment.push_back(model.moments());
    for (Vec3& x : p.position) x += Vec3(u(rng), u(rng), u(rng));
  }
  return t;
}

// The schedule of "Held dipole forces": an update when J steps passed since the last one or
// K = max(update interval, J) since the last solve (which then solves).
std::vector<bool> update_steps(int update_interval, int force_interval, int steps) {
  const int solve_interval = std::max(update_interval, force_interval);
  std::vector<bool> out(steps, false);
  int last_force = 0, last_solve = 0;
  for (int s = 0; s < steps; ++s) {
    const bool solve = s == 0 || s - last_solve >= solve_interval;
    if (solve || s - last_force >= force_interval) {
      out[s] = true;
      last_force = s;
      if (solve) last_solve = s;
    }
  }
  return out;
}

// Held forces (k, J) against forces every step with moments every max(k, J) steps: equal bit
// for bit at the update steps (same moments, same positions, same operations), and between
// them exactly the value of the last update.
void expect_held_between_updates(int k, int j, DipoleMethod method, int near_half_angle_deg = -1,
                                 int far_factor = 1) {
  const int steps = 20;
  InducedDipoleOptions held = options(k, j, method), every = options(std::max(k, j), 1, method);
  held.far_update_factor = every.far_update_factor = far_factor;
  const Trace a = trace(held, steps, near_half_angle_deg);
  const Trace b = trace(every, steps, near_half_angle_deg);
  const std::vector<bool> update = update_steps(k, j, steps);
  int last = 0, updates = 0;
  for (int s = 0; s < steps; ++s) {
    if (update[s]) {
      EXPECT_EQ(a.force[s], b.force[s]) << "update step " << s;
      EXPECT_EQ(a.moment[s], b.moment[s]) << "update step " << s;
      last = s;
      ++updates;
    } else {
      EXPECT_EQ(a.force[s], a.force[last]) << "held step " << s << " (update at " << last << ")";
      EXPECT_NE(b.force[s], b.force[last]) << "the carriers move: step " << s;
    }
  }
  EXPECT_LT(updates, steps);
}

TEST(InducedDipoleHold, HeldForcesAreTheEveryStepForcesOfTheLastUpdate) {
  expect_held_between_updates(4, 4, DipoleMethod::kMutual);  // updates = solves, every 4
  expect_held_between_updates(4, 3, DipoleMethod::kMutual);  // 0, 3, 4, 7, 8, 11, 12, ...
  expect_held_between_updates(1, 3, DipoleMethod::kMutual);  // moments every 3, not every step
  expect_held_between_updates(2, 5, DipoleMethod::kMutual);
}

TEST(InducedDipoleHold, ExternalMethodHoldsTheFieldSampleAndForce) {
  expect_held_between_updates(1, 3, DipoleMethod::kExternal);
}

// With the far option the far solves fall every far_update_factor x max(k, J) steps; a fifth of
// the bed is beyond 5 deg.
TEST(InducedDipoleHold, FarOptionHeldTooAtFactorTimesTheSolveInterval) {
  expect_held_between_updates(2, 2, DipoleMethod::kMutual, 5, 2);
  expect_held_between_updates(1, 3, DipoleMethod::kMutual, 5, 2);
}

TEST(InducedDipoleHold, UpdateCountsAndRange) {
  ParticleStore p = bed(5);
  InducedDipoleModel model(std::make_shared<GradientField>(), options(4, 4));
  for (int s = 0; s < 9; ++s) step_forces(model, p, s);
  EXPECT_EQ(model.force_updates(), 3);  // 0, 4, 8
  EXPECT_EQ(model.stats().solves, 3);
  for (int bad : {0, 101, -3}) {
    try {
      InducedDipoleModel m(std::make_shared<GradientField>(), options(1, bad));
      ADD_FAILURE() << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), Code::kInvalidInput);
      EXPECT_NE(std::string(e.what()).find("force_interval_steps"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("100"), std::string::npos) << e.what();
    }
  }
}

// Every reason for an early update: a carrier moved past the list's skin (rebuild), carriers
// recycled (positions_changed), a checkpoint or resume (invalidate_neighbors), new indices (a
// reorder). J = 8 and moments every 8: without the events the updates are at 0 and 8 only.
TEST(InducedDipoleHold, ListRebuildRecycleCheckpointAndReorderUpdateTheHeldForces) {
  const Event event = [](int s, ParticleStore& p, InducedDipoleModel& model) {
    if (s == 2) p.position[7] = Vec3(kCentre_m, 0.0, 3e-4);  // out of the bed: a rebuild
    if (s == 4) model.positions_changed();
    if (s == 5) model.invalidate_neighbors();
    if (s == 6) {
      std::swap(p.position[3], p.position[40]);
      std::swap(p.id[3], p.id[40]);
    }
  };
  const int steps = 12;
  const Trace a = trace(options(8, 8), steps, -1, event);
  const Trace b = trace(options(8, 1), steps, -1, event);
  const std::vector<bool> update = {true, false, true,  false, true,  true,
                                    true, false, false, false, false, false};
  int last = 0;
  for (int s = 0; s < steps; ++s) {
    if (update[s]) {
      EXPECT_EQ(a.force[s], b.force[s]) << "update step " << s;
      last = s;
    } else {
      EXPECT_EQ(a.force[s], a.force[last]) << "held step " << s;
    }
  }
  // The reorder at 6 re-solves (new indices), so the next solve and update fall at 14.
  EXPECT_EQ(a.moment[6], b.moment[6]);
}

// Two touching-apart spheres on the field's axis in a uniform field B0 (no external force): the
// self-consistent moments m = m0 / (1 - 2 beta r^3 / d^3) (eq. (12) with the partner's axial
// field, eqs (10)-(11): B = (mu_0 / 4 pi) 2 m / d^3) attract with the coaxial force of eq. (9),
// |F| = 3 mu_0 m^2 / (2 pi d^4). The pair separates by 2.5 % of a radius per step; J = 4 and
// moments every 4: the force of steps 0-3 is that at d(0), of steps 4-7 that at d(4).
TEST(InducedDipoleHold, HeldForceIsTheAnalyticPairForceAtTheUpdatePositions) {
  const double B0 = 0.1;
  InducedDipoleModel model(std::make_shared<UniformField>(Vec3(0.0, 0.0, B0)), options(4, 4));
  const double beta = model.beta();
  const double m0 = 4.0 * kPi / kMu0_H_per_m * beta * kR_m * kR_m * kR_m * B0;
  auto analytic = [&](double d) {
    const double m = m0 / (1.0 - 2.0 * beta * std::pow(kR_m / d, 3));
    return 3.0 * kMu0_H_per_m * m * m / (2.0 * kPi * std::pow(d, 4));
  };
  ParticleStore p;
  const double d0 = 2.2 * kR_m, dd = 0.025 * kR_m;  // 7 dd within the skin's half
  p.add(Vec3(kCentre_m, 0.0, 0.0), kR_m, kRho);
  p.add(Vec3(kCentre_m, 0.0, d0), kR_m, kRho);
  for (int s = 0; s < 8; ++s) {
    const std::vector<Vec3> f = step_forces(model, p, s);
    const double expected = analytic(d0 + (s < 4 ? 0 : 4) * dd);
    EXPECT_NEAR(f[1].z(), -expected, 1e-8 * expected) << "step " << s;  // attraction
    EXPECT_NEAR(f[0].z(), expected, 1e-8 * expected) << "step " << s;
    EXPECT_LT(f[0].head<2>().norm(), 1e-12 * expected);
    p.position[1].z() += dd;
  }
  // The hold's error at step 3 against the unheld force: 3 steps of travel, > 4 x 3 dd / d.
  const double e = analytic(d0) / analytic(d0 + 3 * dd) - 1.0;
  EXPECT_GT(e, 4.0 * 3.0 * dd / d0);
}

// A checkpoint (save_state, then invalidate_neighbors() in the writing run) and a new model
// loaded from it continue with the same forces bit for bit.
TEST(InducedDipoleHold, SavedStateResumesBitForBit) {
  ParticleStore p = bed(9);
  const auto field = std::make_shared<GradientField>();
  InducedDipoleModel a(field, options(4, 3));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.01 * kR_m, 0.01 * kR_m);
  auto jitter = [&] {
    for (Vec3& x : p.position) x += Vec3(u(rng), u(rng), u(rng));
  };
  for (int s = 0; s < 6; ++s) {
    step_forces(a, p, s);
    jitter();
  }
  StateMap state;
  a.save_state(state);
  a.invalidate_neighbors();
  InducedDipoleModel b(field, options(4, 3));
  b.load_state(state);
  EXPECT_EQ(b.force_updates(), a.force_updates());
  for (int s = 6; s < 16; ++s) {
    EXPECT_EQ(step_forces(a, p, s), step_forces(b, p, s)) << "step " << s;
    jitter();
  }
  EXPECT_EQ(b.force_updates(), a.force_updates());
}

}  // namespace induced_dipole_hold_test
}  // namespace magbrush
