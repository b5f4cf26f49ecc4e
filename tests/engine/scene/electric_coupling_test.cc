// The electric coupling: solves when due, samples the surface field from the warm-up on.
#include "scene/electric_coupling.h"

#include <gtest/gtest.h>

#include "scene/nip_scene.h"

namespace magbrush {
namespace electric_coupling_test {

TEST(ElectricCoupling, SolvesWhenDueAndSamplesFromTheWarmUp) {
  const JobSpec spec = parse_job_spec(nlohmann::json::parse(R"({
      "geometry": {"axial_length_m": 3e-4, "sector_start_deg": -12, "sector_end_deg": 12},
      "carriers": {"count": 300}, "supply": {"layer_thickness_m": 1.5e-4},
      "dipoles": {"relative_permeability": 1.0, "cutoff_diameters": 2.5},
      "electric": {"grid_spacing_m": 4e-5, "region_half_height_m": 2e-3, "solve_every": 5},
      "run": {"duration_s": 1e-5, "warmup_s": 0, "dt_s": 5e-8},
      "outputs": {"field_map": {"enabled": false}}})"));
  NipScene scene(spec);
  ElectricCoupling e(spec, 10);  // statistics from step 10
  EXPECT_FALSE(e.fluctuation());
  EXPECT_TRUE(e.due(5));
  EXPECT_FALSE(e.due(6));
  for (int k = 0; k < 15; ++k) {
    scene.step();
    if (e.due(scene.simulation().step_index())) e.solve(scene.simulation());
  }
  // Solves at steps 5, 10, 15; samples at 10 and 15, at the bias of their times.
  ASSERT_EQ(e.surface_series().size(), 2u);
  const double t = scene.simulation().time_s();
  EXPECT_EQ(e.surface_series().back().time_s, t);
  EXPECT_EQ(e.surface_series().back().electrode_potential_V, e.potential().options().bias.at(t));
  ASSERT_TRUE(e.fluctuation());
  // The carriers on the sleeve raise the field at the development roll on average.
  EXPECT_GT(e.fluctuation()->mean_enhancement, 1.0);
  EXPECT_GT(e.seconds(), 0.0);
}

}  // namespace electric_coupling_test
}  // namespace magbrush
