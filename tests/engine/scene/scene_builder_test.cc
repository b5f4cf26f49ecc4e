// What is built from a spec: the electric options, the field-map grid and field, the skin.
#include "scene/scene_builder.h"

#include <gtest/gtest.h>

namespace magbrush {
namespace scene_builder_test {

TEST(SceneBuilder, ElectricAndFieldMapOptionsComeFromTheSpec) {
  const JobSpec s = parse_job_spec(nlohmann::json::parse(R"({"geometry": {"gap_m": 4e-4},
      "carriers": {"relative_permittivity": 12},
      "electric": {"grid_spacing_m": 5e-6, "region_half_height_m": 2e-3, "frequency_Hz": 5000,
                   "mixing_rule": "lichtenecker", "max_iterations": 777},
      "outputs": {"field_map": {"x_min_m": 0.009, "spacing_m": 2e-5}}})"));
  const NipElectricOptions e = nip_electric_options(s);
  EXPECT_EQ(e.geometry.magnet_radius_m, 0.010);
  EXPECT_EQ(e.geometry.development_radius_m, 0.008);
  EXPECT_EQ(e.geometry.gap_m, 4e-4);
  EXPECT_EQ(e.geometry.spacing_m, 5e-6);
  EXPECT_EQ(e.geometry.half_height_m, 2e-3);
  EXPECT_EQ(e.bias.offset_V, 300.0);
  EXPECT_EQ(e.bias.frequency_Hz, 5000.0);
  EXPECT_EQ(e.carrier_eps_r, 12.0);
  EXPECT_EQ(e.mixing_rule, MixingRule::kLichtenecker);
  EXPECT_EQ(e.solver.max_iterations, 777);
  const FieldMapGrid g = field_map_grid(s);
  EXPECT_EQ(g.x_min_m, 0.009);
  EXPECT_EQ(g.x_max_m, 0.0136);
  EXPECT_EQ(g.spacing_m, 2e-5);
}

// The field map of the outputs is the closed form of the spec's magnets on the spec's grid,
// with or without the counter magnet.
TEST(SceneBuilder, FieldMapSamplesTheSpecsMagnetsOnTheSpecsGrid) {
  const JobSpec s = parse_job_spec(nlohmann::json::parse(
      R"({"magnets": {"counter_magnet": {"installed": true}},
          "outputs": {"field_map": {"spacing_m": 2e-4}}})"));
  const SpecFieldMap with = spec_field_map(s);
  const SpecFieldMap without = spec_field_map(s, false);
  EXPECT_EQ(with.magnets.blocks().size(), without.magnets.blocks().size() + 1);
  const MagnetAssembly m = make_magnet_assembly(s.magnets, s.geometry.roll_geometry(), true);
  const SampledField f = sample_field_on_grid(m, field_map_grid(s));
  EXPECT_EQ(with.field.x_m, f.x_m);
  EXPECT_EQ(with.field.y_m, f.y_m);
  EXPECT_EQ(with.field.B_x_T, f.B_x_T);
  EXPECT_EQ(with.field.B_y_T, f.B_y_T);
  EXPECT_NE(without.field.B_x_T, f.B_x_T);
}

TEST(SceneBuilder, ContactSkinIsFourPercentOfTheLargestDiameter) {
  const JobSpec s = parse_job_spec(nlohmann::json::parse(
      R"({"carriers": {"diameter_m": 4e-5, "diameter_geometric_std": 1.2,
                       "diameter_truncation_sigmas": 2}})"));
  EXPECT_DOUBLE_EQ(contact_skin_m(s.carriers), 0.04 * 4e-5 * 1.2 * 1.2);
}

}  // namespace scene_builder_test
}  // namespace magbrush
