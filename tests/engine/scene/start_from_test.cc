// NipScene::start_from: a run that starts from another run's settled carriers under other
// method settings (the method study, server/cli/study.cc).
#include <gtest/gtest.h>

#include "core/error.h"
#include "jobs/job_spec.h"
#include "scene/nip_scene.h"

namespace magbrush {
namespace start_from_test {

// 400 carriers on +-12 deg, electric off (not needed here), mutual dipoles.
JobSpec spec(double dt_s, std::int64_t seed, std::int64_t count = 400) {
  nlohmann::json j = {
      {"geometry",
       {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
      {"carriers", {{"count", count}}},
      {"supply", {{"layer_thickness_m", 1.5e-4}}},
      {"dipoles", {{"cutoff_diameters", 2.5}}},
      {"electric", {{"enabled", false}}},
      {"run", {{"duration_s", 1e-3}, {"warmup_s", 1e-4}, {"dt_s", dt_s}, {"seed", seed}}}};
  return parse_job_spec(j);
}

// The settled state: 1,000 steps of 5e-8 s (50 us) from the fill.
Checkpoint settled() {
  NipScene scene(spec(5e-8, 1));
  for (int k = 0; k < 1000; ++k) scene.step();
  return scene.checkpoint();
}

TEST(StartFrom, TakesTheCarriersAndRestartsTheClockAtTheNewStep) {
  const Checkpoint c = settled();
  NipScene scene(spec(2e-8, 1));
  scene.start_from(c, 0.0);
  const Simulation& sim = scene.simulation();
  EXPECT_EQ(sim.particles().position, c.position_m);
  EXPECT_EQ(sim.particles().velocity, c.velocity_m_per_s);
  EXPECT_EQ(sim.particles().radius, c.radius_m);
  // 50 us at 2e-8 s is step 2,500.
  EXPECT_EQ(sim.step_index(), 2500);
  EXPECT_DOUBLE_EQ(sim.time_s(), 2500 * 2e-8);
  EXPECT_EQ(scene.recycled(), 0);
  // The forces are those of the new state, not of the fill: the carriers pressed against the
  // sleeve by the field carry forces far above their weight.
  double max_force = 0.0;
  for (const Vec3& f : sim.particles().force) max_force = std::max(max_force, f.norm());
  const double weight = sim.particles().mass[0] * 9.81;
  EXPECT_GT(max_force, 100.0 * weight);
  for (int k = 0; k < 200; ++k) scene.step();
  EXPECT_EQ(scene.simulation().step_index(), 2700);
}

// Same seed and perturbation: bit-identical. Another seed: the velocities are nudged by
// another draw and the trajectories part.
TEST(StartFrom, IsDeterministicAndSeedsDiverge) {
  const Checkpoint c = settled();
  auto run = [&](std::int64_t seed) {
    NipScene scene(spec(5e-8, seed));
    scene.start_from(c, 1e-6);
    for (int k = 0; k < 400; ++k) scene.step();
    return scene.simulation().particles().position;
  };
  const auto a = run(1), b = run(1), d = run(2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, d);
}

TEST(StartFrom, RefusesAnotherCarrierCount) {
  const Checkpoint c = settled();
  NipScene scene(spec(5e-8, 1, 300));
  try {
    scene.start_from(c, 0.0);
    FAIL() << "a state of 400 carriers was accepted by a scene of 300";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    EXPECT_EQ(e.where().pointer, "/carriers/count");
  }
}

}  // namespace start_from_test
}  // namespace magbrush
