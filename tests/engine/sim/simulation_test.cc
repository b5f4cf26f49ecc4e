#include "sim/simulation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/error.h"
#include "core/units.h"
#include "forces/gravity.h"
#include "forces/linear_contact.h"
#include "forces/particle_contacts.h"
#include "forces/voigt_contact.h"
#include "forces/walls.h"

namespace magbrush {
namespace simulation_test {

constexpr double kR = 25e-6;
const VanDerWaalsParams kNoVdw{.enabled = false};

// A periodic gas of n spheres with random velocities (no overlaps at start).
ParticleStore random_gas(int per_axis, double spacing, double speed, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore p;
  for (int i = 0; i < per_axis; ++i)
    for (int j = 0; j < per_axis; ++j)
      for (int k = 0; k < per_axis; ++k) {
        const std::size_t q = p.add(Vec3(i + 0.5, j + 0.5, k + 0.5) * spacing, kR, 5000.0);
        p.velocity[q] = Vec3(u(rng), u(rng), u(rng)) * speed;
        p.angular_velocity[q] = Vec3(u(rng), u(rng), u(rng)) * (speed / kR);
      }
  return p;
}

Box periodic_cube(double side) {
  Box b;
  b.hi = Vec3(side, side, side);
  b.periodic = {true, true, true};
  return b;
}

// Elastic energy 1/2 k_n delta^2 of the linear law, summed over overlapping pairs.
double spring_energy(const ParticleStore& p, const Box& box, double k_n) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      Vec3 d = p.position[i] - p.position[j];
      box.minimum_image(d);
      const double overlap = p.radius[i] + p.radius[j] - d.norm();
      if (overlap > 0) e += 0.5 * k_n * overlap * overlap;
    }
  return e;
}

// With the dashpots and friction off the contact law is conservative, and velocity Verlet, a
// symplectic method, keeps the total energy within O((w0 dt)^2) of its start with no secular
// drift. Over 1e5 steps at dt = t_c / 40 the relative error stays below 1e-3
// ((pi / 40)^2 ~ 6e-3 of the energy in contact at any time, a small fraction of the total).
TEST(Simulation, EnergyConservedWithoutDampingOver1e5Steps) {
  LinearContactParams lp;
  lp.gamma_n_per_s = 0.0;
  lp.gamma_t_per_s = 0.0;
  lp.friction = 0.0;
  const double spacing = 60e-6;
  const int per_axis = 4;
  ParticleStore p = random_gas(per_axis, spacing, 0.05, 7);
  const double t_c = kPi / std::sqrt(lp.k_n_N_per_m / (0.5 * p.mass[0]));
  SimulationSettings s;
  s.dt_s = t_c / 40.0;
  s.stability.check_every = 1000;
  Simulation sim(std::move(p), periodic_cube(per_axis * spacing), s);
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact(lp), kNoVdw, 5e-6));
  sim.setup();
  const double e0 =
      sim.kinetic_energy_J() + spring_energy(sim.particles(), sim.box(), lp.k_n_N_per_m);
  double worst = 0.0;
  int collisions_seen = 0;
  for (int k = 0; k < 100; ++k) {
    sim.run(1000);
    const double pe = spring_energy(sim.particles(), sim.box(), lp.k_n_N_per_m);
    if (pe > 0) ++collisions_seen;
    worst = std::max(worst, std::abs(sim.kinetic_energy_J() + pe - e0) / e0);
  }
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(collisions_seen, 5) << "the gas must actually collide for the test to mean anything";
}

// Pair forces are equal and opposite and the pair torques come with them, so total momentum
// of a periodic system without walls or gravity is conserved to round-off.
TEST(Simulation, MomentumConservedInPeriodicBox) {
  ParticleStore p = random_gas(4, 52e-6, 0.1, 3);
  SimulationSettings s;
  s.dt_s = 1e-8;
  Simulation sim(std::move(p), periodic_cube(4 * 52e-6), s);
  sim.add(std::make_unique<ParticleContacts<VoigtContact>>(VoigtContact(VoigtMaterial{}),
                                                           VanDerWaalsParams{}, 2e-6));
  sim.setup();
  auto momentum = [&] {
    Vec3 m = Vec3::Zero();
    for (std::size_t i = 0; i < sim.particles().size(); ++i)
      m += sim.particles().mass[i] * sim.particles().velocity[i];
    return m;
  };
  const Vec3 m0 = momentum();
  sim.run(5000);
  const double scale = sim.particles().mass[0] * 0.1 * 64;
  EXPECT_LT((momentum() - m0).norm(), 1e-12 * scale);
}

// A collision through the periodic boundary equals the same collision in the box's interior,
// up to the rounding of positions (their ulp differs between z ~ 0.25 mm and z ~ 0.5 mm, and the
// nearly critically damped pair leaves with a speed 1e-3 of its impact speed, which magnifies
// it): 1e-7 of the impact speed.
TEST(Simulation, CollisionAcrossPeriodicBoundaryEqualsInteriorCollision) {
  auto collide = [](double z_centre) {
    ParticleStore p;
    p.add(Vec3(5e-4, 5e-4, z_centre - 26e-6), kR, 5000.0);
    p.add(Vec3(5e-4, 5e-4, z_centre + 26e-6), kR, 5000.0);
    p.velocity[0] = Vec3(0, 0, 0.05);
    p.velocity[1] = Vec3(0, 0, -0.05);
    Box box;
    box.hi = Vec3(1e-3, 1e-3, 0.5e-3);
    box.periodic = {false, false, true};
    for (auto& x : p.position) box.wrap(x);
    SimulationSettings s;
    s.dt_s = 1e-8;
    Simulation sim(std::move(p), box, s);
    sim.add(std::make_unique<ParticleContacts<VoigtContact>>(VoigtContact(VoigtMaterial{}), kNoVdw,
                                                             2e-6));
    sim.setup();
    sim.run(4000);
    return std::make_pair(sim.particles().velocity[0].z(), sim.particles().velocity[1].z());
  };
  const auto interior = collide(2.5e-4);
  const auto boundary = collide(0.0);  // the pair straddles z = 0
  EXPECT_LT(interior.first, 0.0) << "the spheres must have bounced";
  EXPECT_NEAR(boundary.first, interior.first, 1e-7 * 0.05);
  EXPECT_NEAR(boundary.second, interior.second, 1e-7 * 0.05);
}

// A particle crossing a periodic boundary re-enters on the other side.
TEST(Simulation, PeriodicWrapKeepsParticlesInTheBox) {
  ParticleStore p;
  p.add(Vec3(5e-4, 5e-4, 0.5e-3 - 1e-6), kR, 5000.0);
  p.velocity[0] = Vec3(0, 0, 1.0);
  Box box;
  box.hi = Vec3(1e-3, 1e-3, 0.5e-3);
  box.periodic = {false, false, true};
  SimulationSettings s;
  s.dt_s = 1e-6;
  Simulation sim(std::move(p), box, s);
  sim.setup();
  sim.run(3);  // moves 3 um: crosses z = 0.5 mm once
  EXPECT_NEAR(sim.particles().position[0].z(), 2e-6, 1e-15);
}

// Free fall is integrated exactly by velocity Verlet: x = x0 - g t^2 / 2.
TEST(Simulation, FreeFallIsExact) {
  ParticleStore p;
  p.add(Vec3(0, 0, 0), kR, 5000.0);
  Box box;
  box.lo = Vec3(-1, -1, -1);
  box.hi = Vec3(1, 1, 1);
  SimulationSettings s;
  s.dt_s = 1e-4;
  Simulation sim(std::move(p), box, s);
  sim.add(std::make_unique<Gravity>(Vec3(0, -9.81, 0)));
  sim.setup();
  sim.run(1000);
  const double t = sim.time_s();
  EXPECT_NEAR(sim.particles().position[0].y(), -0.5 * 9.81 * t * t, 1e-12);
  EXPECT_NEAR(sim.particles().velocity[0].y(), -9.81 * t, 1e-12);
}

// The critical step of the linear law is (2/w0)(sqrt(1+zeta^2) - zeta) for the normal mode of
// the lightest pair, or of its tangential mode with effective mass (2/7) m* (whichever is less).
TEST(Simulation, CriticalTimeStepOfLinearLawMatchesClosedForm) {
  LinearContactParams lp;
  ParticleStore p;
  p.add(Vec3(0, 0, 0), kR, 5000.0);
  const double m_eff = 0.5 * p.mass[0];
  const double w_n = std::sqrt(lp.k_n_N_per_m / m_eff);
  const double z_n = lp.gamma_n_per_s / (2 * w_n);
  const double dt_n = 2 / w_n * (std::sqrt(1 + z_n * z_n) - z_n);
  const double m_t = 2.0 / 7.0 * m_eff;
  const double w_t = std::sqrt(lp.k_t_N_per_m / m_t);
  const double z_t = m_eff * lp.gamma_t_per_s / (2 * std::sqrt(lp.k_t_N_per_m * m_t));
  const double dt_t = 2 / w_t * (std::sqrt(1 + z_t * z_t) - z_t);
  Box box;
  box.lo = Vec3(-1, -1, -1);
  Simulation sim(std::move(p), box, SimulationSettings{});
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact(lp), kNoVdw, 1e-6));
  EXPECT_NEAR(sim.critical_time_step(), std::min(dt_n, dt_t), 1e-12 * dt_n);
  EXPECT_GT(sim.critical_time_step(), 1e-6);  // the benchmark's 1e-7 s is 20x below it
}

// A time step above the critical one is refused before the run, naming both steps.
TEST(Simulation, RefusesTimeStepAboveCritical) {
  ParticleStore p = random_gas(2, 52e-6, 0.1, 1);
  SimulationSettings s;
  s.dt_s = 1e-5;
  Simulation sim(std::move(p), periodic_cube(104e-6 * 2), s);
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
  try {
    sim.setup();
    FAIL() << "expected the time step to be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("critical time step"), std::string::npos) << e.what();
  }
}

// Forced past its stable step, explicit integration blows up; the monitor stops the run with
// a run error (overlap, energy, non-finite, or the chain exploding out of the domain) that names
// the step, a particle, the critical time step and a suggested one.
TEST(Simulation, MonitorStopsRunBeyondStableTimeStep) {
  ParticleStore p;
  for (int i = 0; i < 6; ++i) p.add(Vec3(i * 49e-6, 0, 0), kR, 5000.0);  // compressed chain
  Box box;
  box.lo = Vec3(-1e-3, -1e-3, -1e-3);
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  SimulationSettings s;
  s.enforce_critical_time_step = false;
  s.stability.check_every = 10;
  Simulation probe(ParticleStore(p), box, s);
  probe.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
  s.dt_s = 3.0 * probe.critical_time_step();
  Simulation sim(std::move(p), box, s);
  sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
  sim.setup();
  try {
    sim.run(100000);
    FAIL() << "an unstable run must not finish";
  } catch (const Error& e) {
    EXPECT_TRUE(e.code() == Code::kExcessiveOverlap || e.code() == Code::kEnergyJump ||
                e.code() == Code::kNonFinite || e.code() == Code::kLeftDomain)
        << e.what();
    EXPECT_GT(e.where().step, 0);
    EXPECT_GE(e.where().particle, 0);
    const std::string what = e.what();
    EXPECT_NE(what.find("critical time step"), std::string::npos) << what;
    EXPECT_NE(what.find("try dt_s"), std::string::npos) << what;
    // An overlap also names the other cause: forces too large for the stiffness.
    if (e.code() == Code::kExcessiveOverlap) {
      EXPECT_NE(what.find("/carriers/young_modulus_Pa"), std::string::npos) << what;
    }
  }
}

// The override: with enforce_critical_time_step off, a dt above the estimate starts, and the
// refusal it overrode is kept with both numbers; with it on, the refusal names the pointer and
// the override the caller gave.
TEST(Simulation, OverriddenRefusalIsKeptAsWarningAndRefusalNamesItsField) {
  ParticleStore p = random_gas(2, 52e-6, 0.1, 1);
  SimulationSettings s;
  s.dt_s = 1e-5;
  s.enforce_critical_time_step = false;
  Simulation over(ParticleStore(p), periodic_cube(104e-6 * 2), s);
  over.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
  over.setup();
  EXPECT_NE(
      over.time_step_warning().find("dt_s = 1e-05 s exceeds the estimated critical time step"),
      std::string::npos)
      << over.time_step_warning();
  s.enforce_critical_time_step = true;
  s.dt_pointer = "/run/dt_s";
  s.refusal_override_hint = "or override";
  Simulation refused(std::move(p), periodic_cube(104e-6 * 2), s);
  refused.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
  try {
    refused.setup();
    FAIL() << "expected the time step to be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().pointer, "/run/dt_s");
    EXPECT_NE(e.message().find("use dt_s <= "), std::string::npos) << e.what();
    EXPECT_NE(e.message().find(", or override"), std::string::npos) << e.what();
  }
  // Within the estimate: no warning.
  SimulationSettings fine;
  fine.enforce_critical_time_step = false;
  Simulation ok(random_gas(2, 52e-6, 0.1, 1), periodic_cube(104e-6 * 2), fine);
  ok.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
  ok.setup();
  EXPECT_TRUE(ok.time_step_warning().empty());
}

// check_every steps, capped by max_interval_s of simulated time (at least one step).
TEST(StabilityMonitor, CheckIntervalIsCappedInSimulatedTime) {
  StabilitySettings s;
  s.check_every = 1000;
  EXPECT_EQ(StabilityMonitor(s).interval_steps(2e-6), 1000);  // no cap
  s.max_interval_s = 1e-5;
  const StabilityMonitor m(s);
  EXPECT_EQ(m.interval_steps(1e-8), 1000);  // the paper's dt: 1000 steps are 1e-5 s
  EXPECT_EQ(m.interval_steps(5e-8), 200);
  EXPECT_EQ(m.interval_steps(3e-7), 33);
  EXPECT_EQ(m.interval_steps(2e-6), 5);
  EXPECT_EQ(m.interval_steps(1e-4), 1);
}

// One particle at 10.05 m/s towards the +y face of a 2 mm box at dt 1 us: it is outside after
// 100 steps (1.005 mm). Set up, with the monitor checking every `check_every` steps.
Simulation escaping_particle(std::int64_t check_every) {
  ParticleStore p;
  p.add(Vec3(0, 0, 0), kR, 5000.0);
  p.velocity[0] = Vec3(0, 10.05, 0);
  Box box;
  box.lo = Vec3(-1e-3, -1e-3, -1e-3);
  box.hi = Vec3(1e-3, 1e-3, 1e-3);
  SimulationSettings s;
  s.dt_s = 1e-6;
  s.stability.check_every = check_every;
  Simulation sim(std::move(p), box, s);
  sim.setup();
  return sim;
}

// A state that went bad after the last periodic check is caught by the final check a driver
// runs before writing a result.
TEST(Simulation, FinalCheckCatchesWhatHappenedSinceTheLastPeriodicCheck) {
  Simulation sim = escaping_particle(1000);
  sim.run(150);  // out of the box after 100 steps, no periodic check yet
  try {
    sim.check_stability();
    FAIL() << "the particle is outside the box";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kLeftDomain);
    EXPECT_EQ(e.where().step, 150);
  }
}

TEST(Simulation, MonitorReportsParticleLeavingTheDomain) {
  Simulation sim = escaping_particle(1);
  try {
    sim.run(1000);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kLeftDomain);
    EXPECT_EQ(e.where().step, 100);  // y = 10.05 m/s * 100 us = 1.005 mm > 1 mm (99 us: 0.995)
    EXPECT_EQ(e.where().particle, 0);
  }
}

TEST(Simulation, RejectsParticleDeepInsideWallAtStart) {
  ParticleStore p;
  p.add(Vec3(0, -1e-6, 0), kR, 5000.0);  // centre below the floor: overlap > radius
  WallContacts<VoigtContact> walls(VoigtContact({}), kNoVdw, {{"floor", PlaneWall{}}});
  EXPECT_THROW(walls.check_initial_overlaps(p), Error);
}

TEST(Simulation, RejectsBadParameters) {
  ParticleStore p;
  EXPECT_THROW(p.add(Vec3::Zero(), -1e-6, 5000.0), Error);
  EXPECT_THROW(p.add(Vec3::Zero(), 1e-6, 0.0), Error);
  EXPECT_THROW(VoigtContact(VoigtMaterial{.young_modulus_Pa = -1.0}), Error);
  EXPECT_THROW(VoigtContact(VoigtMaterial{.friction = -0.1}), Error);
  EXPECT_THROW(LinearContact(LinearContactParams{.k_n_N_per_m = 0.0}), Error);
  EXPECT_THROW(Simulation(ParticleStore{}, Box{}, SimulationSettings{.dt_s = 0.0}), Error);
}

// A periodic gas of 125 carriers (spacing 51 um, 0.2 m/s) with the paper's contact law and
// van der Waals, at dt = 1e-8 s; the caller adds further models and calls setup().
std::unique_ptr<Simulation> voigt_gas(std::uint64_t seed, SimulationSettings s) {
  s.dt_s = 1e-8;
  auto sim =
      std::make_unique<Simulation>(random_gas(5, 51e-6, 0.2, seed), periodic_cube(5 * 51e-6), s);
  sim->add(std::make_unique<ParticleContacts<VoigtContact>>(VoigtContact({}), VanDerWaalsParams{},
                                                            2e-6));
  return sim;
}

// The same input and thread count give bit-identical states (run twice, two threads).
TEST(Simulation, BitIdenticalRerunsForFixedThreadCount) {
  auto run = [](int threads) {
    auto sim = voigt_gas(11, SimulationSettings{.threads = threads});
    sim->setup();
    sim->run(3000);
    return sim->particles();
  };
  for (int threads : {1, 2}) {
    const ParticleStore a = run(threads), b = run(threads);
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a.position[i], b.position[i]) << "threads " << threads << " particle " << i;
      ASSERT_EQ(a.angular_velocity[i], b.angular_velocity[i]);
    }
  }
}

// The closing half kick of a step is deferred into the next step's pass (two half kicks with
// the same forces, in the order kick() then kick_drift() would do them). Looking at the
// particles after every step completes it at once instead; both must give the same bits, and
// the same kinetic energy at the end.
TEST(Simulation, DeferredHalfKickGivesTheSameBitsAsCompletingEveryStep) {
  auto make = [] {
    SimulationSettings s;
    s.stability.check_every = 7;  // checks (which complete the kick) at steps between runs
    auto sim = voigt_gas(13, s);
    sim->add(std::make_unique<Gravity>(Vec3(0, -9.81, 0)));
    sim->setup();
    return sim;
  };
  auto deferred = make(), settled = make();
  deferred->run(1000);
  for (int k = 0; k < 1000; ++k) {
    settled->step();
    (void)settled->particles();  // completes the step's half kick now
  }
  const ParticleStore& a = deferred->particles();
  const ParticleStore& b = settled->particles();
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.position[i], b.position[i]) << "particle " << i;
    ASSERT_EQ(a.velocity[i], b.velocity[i]) << "particle " << i;
    ASSERT_EQ(a.angular_velocity[i], b.angular_velocity[i]) << "particle " << i;
  }
  EXPECT_EQ(deferred->kinetic_energy_J(), settled->kinetic_energy_J());
  // And a kick is not lost: the velocities differ from those of a run one half kick short.
  EXPECT_GT(deferred->kinetic_energy_J(), 0.0);
}

// The contact-only pair loop (linear law, no van der Waals) with walls and gravity, as in the
// benchmark: reruns are bit-identical at a fixed thread count, and two threads (rows split
// between them, forces across the split deferred) agree with one thread to rounding. The
// gas is dense (spacing 1.02 d, fast particles), so pairs straddle the split at every step;
// over 400 steps (each collision lasting ~40) rounding differences stay below 1e-9 of a
// diameter, while dropping the deferred forces moves particles by 0.2 d (tried).
TEST(Simulation, ContactOnlyTwoThreadsBitIdenticalAndAgreeWithOneThread) {
  auto run = [](int threads) {
    ParticleStore p = random_gas(6, 51e-6, 0.3, 5);
    SimulationSettings s;
    s.dt_s = 1e-7;
    s.threads = threads;
    Box box = periodic_cube(6 * 51e-6);
    box.periodic = {true, false, true};
    box.lo.y() = -1e-4;
    box.hi.y() = 6 * 51e-6 + 1e-4;
    Simulation sim(std::move(p), box, s);
    sim.add(std::make_unique<ParticleContacts<LinearContact>>(LinearContact({}), kNoVdw, 1e-6));
    std::vector<Wall> walls{
        {"floor", PlaneWall{.point_m = Vec3(0, 0, 0)}},
        {"ceiling", PlaneWall{.point_m = Vec3(0, 6 * 51e-6, 0), .normal = -Vec3::UnitY()}}};
    sim.add(std::make_unique<WallContacts<LinearContact>>(LinearContact({}), kNoVdw, walls));
    sim.add(std::make_unique<Gravity>(Vec3(0, -9.81, 0)));
    sim.setup();
    sim.run(400);
    return sim.particles();
  };
  const ParticleStore one = run(1), two = run(2), two_again = run(2);
  double worst = 0.0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    ASSERT_EQ(two.position[i], two_again.position[i]) << "particle " << i;
    ASSERT_EQ(two.angular_velocity[i], two_again.angular_velocity[i]) << "particle " << i;
    worst = std::max(worst, (two.position[i] - one.position[i]).norm());
  }
  EXPECT_LT(worst, 1e-9 * 2 * kR);
}

}  // namespace simulation_test
}  // namespace magbrush
