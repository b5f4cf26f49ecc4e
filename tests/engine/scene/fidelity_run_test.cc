// Issue 11, automatic fidelity in a real run: the rule's choices and reasons reach the summary
// row and parameters/fidelity of the HDF5 result (run_job, real files), and the rule's
// critical step is the one the built scene estimates.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "io/hdf5_file.h"
#include "io/result_reader.h"
#include "jobs/fidelity.h"
#include "jobs/job_spec.h"
#include "jobs/temp_dir.h"
#include "scene/job_runner.h"
#include "scene/nip_scene.h"

namespace magbrush {
namespace fidelity_run_test {

using nlohmann::json;

// The small example's scene cut to 400 carriers and 0.2 ms, auto at T = 50 % for shear and the
// field fluctuation (so that the Poisson choices are made too). By hand (shares 0.35, 0.2,
// 0.15, far 0.1, 0.1, 0.1; the implicit dashpot): dt: sqrt(0.35 x 50 / 15.6) = 1.06, capped
// at 0.5 dt_c (the explicit estimate, 1.8110885e-7 s) = 9.0554e-8
// s -> ceil(1e-5 / 9.0554e-8) = 111 steps per row, dt = 1e-5 / 111; cutoff: c^-6 = 2.5^-6 +
// 0.15 x 50 x (2^-6 - 2.5^-6) / (21.3 beta) = 0.0081557 -> c = 2.229 -> 2.25; update (the
// field fluctuation allows no held forces): 0.2 x 50 / 1554 = 6.435e-3 diameters, per step
// 0.24 x 9.009e-8 / 5e-5 = 4.324e-4 -> n = 14, J = 1; far: 0.35 % <= 5 % -> 4; Poisson every
// 0.15 / 3000 Hz = 5e-5 s = 555 steps.
json tiny_auto_scene() {
  return {{"geometry",
           {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
          {"carriers", {{"count", 400}}},
          {"supply", {{"layer_thickness_m", 1.5e-4}}},
          {"electric", {{"region_half_height_m", 0.002}}},
          {"run", {{"duration_s", 2e-4}, {"warmup_s", 5e-5}}},
          {"outputs",
           {{"snapshot_interval_s", 1e-4},
            {"observables_interval_s", 1e-5},
            {"checkpoint_interval_s", 1e-4},
            {"field_map", {{"enabled", false}}}}},
          {"fidelity",
           {{"mode", "auto"},
            {"tolerance_percent", 50},
            {"metrics", {"shear_per_contact_uN", "field_fluctuation_relative_std"}}}}};
}

TEST(FidelityRun, ChoicesAppearInTheSummaryAndTheResult) {
  testing::TempDir dir;
  const std::string out = dir.file("auto.h5");
  const json canonical = canonical_job_spec(tiny_auto_scene());
  EXPECT_NEAR(canonical["run"]["dt_s"].get<double>(), 1e-5 / 111, 1e-20);
  const json summary = run_job(canonical, out, {});

  EXPECT_EQ(summary["fidelity_rule_version"], kFidelityRuleVersion);
  EXPECT_EQ(summary["fidelity_tolerance_percent"], 50.0);
  EXPECT_NEAR(summary["fidelity_dt_s"].get<double>(), 1e-5 / 111, 1e-20);
  EXPECT_EQ(summary["fidelity_given_dt_s"], 0);
  EXPECT_DOUBLE_EQ(summary["fidelity_cutoff_diameters"].get<double>(), 2.25);
  EXPECT_EQ(summary["fidelity_update_interval_steps"], 14.0);
  EXPECT_EQ(summary["fidelity_force_interval_steps"], 1.0);
  EXPECT_EQ(summary["fidelity_far_update_factor"], 4.0);
  EXPECT_EQ(summary["fidelity_mutual_dipoles"], 1.0);
  EXPECT_EQ(summary["fidelity_electric"], 1.0);
  EXPECT_EQ(summary["fidelity_poisson_interval_steps"], 555.0);
  // The far field: the rest of T, at most 0.96 diameters of travel (floor(0.96 / 4.324324e-4)).
  EXPECT_EQ(summary["fidelity_far_field_interval_steps"], 2220.0);
  EXPECT_EQ(summary["fidelity_far_field_carriers"], 1.0);
  // The run used what it recorded: its steps and its own critical-step estimate.
  EXPECT_EQ(summary["steps"], 2220);
  EXPECT_NEAR(summary["fidelity_critical_time_step_s"].get<double>(),
              summary["critical_time_step_s"].get<double>(), 1e-6 * 1.8e-7);
  EXPECT_TRUE(summary.contains("field_fluctuation_relative_std"));
  for (const auto& [key, value] : summary.items()) {
    if (key.rfind("fidelity_", 0) == 0) {
      EXPECT_TRUE(value.is_number()) << key;
    }
  }

  const ResultReader r(out);
  EXPECT_EQ(r.status(), "complete");
  EXPECT_EQ(r.summary()["fidelity_cutoff_diameters"], summary["fidelity_cutoff_diameters"]);
  const H5Group g = r.file().open_group("parameters").open_group("fidelity");
  EXPECT_EQ(g.attribute_string("mode"), "auto");
  EXPECT_EQ(g.attribute_double("tolerance_percent"), 50.0);
  EXPECT_EQ(g.attribute_strings("metrics"),
            (std::vector<std::string>{"field_fluctuation_relative_std", "shear_per_contact_uN"}));
  EXPECT_NEAR(g.attribute_double("dt_s"), 1e-5 / 111, 1e-20);
  EXPECT_EQ(g.attribute_string("dt_s_source"), "rule");
  EXPECT_NE(g.attribute_string("dt_s_reason").find("contact critical step"), std::string::npos);
  EXPECT_EQ(g.attribute_double("update_interval_steps"), 14.0);
  EXPECT_NE(g.attribute_string("electric_reason").find("electric metric"), std::string::npos);
  const json record = json::parse(g.attribute_string("record_json"));
  EXPECT_EQ(record["choices"].size(), 12u);
  EXPECT_EQ(record["rule_version"], kFidelityRuleVersion);
}

// A manual run records nothing of the rule.
TEST(FidelityRun, ManualRunsRecordNoChoices) {
  testing::TempDir dir;
  json spec = tiny_auto_scene();
  spec.erase("fidelity");
  spec["run"]["dt_s"] = 1e-7;
  spec["run"]["duration_s"] = 5e-5;
  spec["run"]["warmup_s"] = 0.0;
  spec["electric"]["enabled"] = false;
  spec["dipoles"]["cutoff_diameters"] = 2.5;
  const json summary = run_job(canonical_job_spec(spec), dir.file("m.h5"), {});
  EXPECT_FALSE(summary.contains("fidelity_dt_s"));
  const ResultReader r(dir.file("m.h5"));
  EXPECT_FALSE(r.file().open_group("parameters").contains("fidelity"));
}

// The rule's record of the critical step is the estimate the built scene makes with the
// dashpot the rule chose (the magnetic estimate of the paper's carriers is far longer than the
// contacts'), and its unit, the explicit estimate, is the scene's estimate with that dashpot.
TEST(FidelityRun, RuleCriticalStepIsTheScenesEstimate) {
  const JobSpec spec = parse_job_spec(tiny_auto_scene());
  ASSERT_EQ(spec.run.tangential_damping, TangentialDamping::kImplicit);
  NipScene scene(spec);
  EXPECT_NEAR(contact_critical_time_step_s(spec.carriers, TangentialDamping::kImplicit),
              scene.simulation().critical_time_step(),
              1e-9 * scene.simulation().critical_time_step());
  JobSpec explicit_spec = spec;
  explicit_spec.run.tangential_damping = TangentialDamping::kExplicit;
  NipScene explicit_scene(explicit_spec);
  EXPECT_NEAR(contact_critical_time_step_s(spec.carriers),
              explicit_scene.simulation().critical_time_step(),
              1e-9 * explicit_scene.simulation().critical_time_step());
}

}  // namespace fidelity_run_test
}  // namespace magbrush
