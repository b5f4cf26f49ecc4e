// The summary from given statistics and figures: keys, block averages, the speed contrast.
#include "scene/run_summary.h"

#include <gtest/gtest.h>

#include <cmath>

#include "scene/block_average.h"

namespace magbrush {
namespace run_summary_test {

TEST(RunSummary, FormatsForcesPerContactInMicronewtons) {
  EXPECT_EQ(per_contact_uN(3e-6, 4.0), 1e6 * 3e-6 / 4.0);
  EXPECT_EQ(per_contact_uN(3e-6, 0.0), 0.0);
}

TEST(RunSummary, AveragesTheStatisticsAndSplitsTheSpeedProfileAtTheNipWindow) {
  NipStatistics s;
  for (int k = 0; k < 40; ++k) {
    s.carriers_in_nip.push_back(100.0 + k % 3);
    s.shear_per_contact_uN.push_back(2.0 + 0.1 * (k % 5));
    s.development_roll_contacts.push_back(10.0);
    s.development_roll_torque_N_m.push_back(-1e-6);
    s.development_roll_drag_per_contact_uN.push_back(0.5);
  }
  // Bins at -15, -5, 5, 15 deg with a nip half angle of 10: upstream, nip, nip, downstream.
  s.speed_ratio_sum = {1.6, 1.0, 3.0, 9.0};
  s.speed_ratio_count = {2.0, 2.0, 3.0, 1.0};
  RunFigures f;
  f.observables_every_steps = 200;
  f.dt_s = 5e-8;
  f.nip_half_angle_deg = 10.0;
  f.bin_centres_deg = {-15.0, -5.0, 5.0, 15.0};
  f.carriers = 1200;
  f.steps = 60000;
  f.dipole_iterations_per_solve = 3.5;
  const nlohmann::json j = run_summary(s, f);
  const BlockAverage nip = block_average(s.carriers_in_nip);
  EXPECT_EQ(j["carriers_in_nip_mean"].get<double>(), nip.mean);
  EXPECT_EQ(j["carriers_in_nip_stderr"].get<double>(), nip.stderr_of_mean);
  EXPECT_EQ(j["shear_per_contact_uN_mean"].get<double>(),
            block_average(s.shear_per_contact_uN).mean);
  EXPECT_DOUBLE_EQ(j["development_roll_torque_N_m_mean"].get<double>(), -1e-6);
  EXPECT_DOUBLE_EQ(j["development_roll_drag_per_contact_uN_mean"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["brush_speed_ratio_nip_mean"].get<double>(), (0.5 + 1.0) / 2);
  EXPECT_DOUBLE_EQ(j["brush_speed_ratio_upstream_mean"].get<double>(), 0.8);
  // No per-sample series: no standard errors of the speed ratios.
  EXPECT_FALSE(j.contains("brush_speed_ratio_nip_stderr"));
  EXPECT_FALSE(j.contains("brush_speed_ratio_upstream_stderr"));
  EXPECT_EQ(j["statistics_samples"].get<std::int64_t>(), 40);
  EXPECT_DOUBLE_EQ(j["block_length_s"].get<double>(), nip.block_samples * 200 * 5e-8);
  EXPECT_EQ(j["carriers"].get<std::int64_t>(), 1200);
  EXPECT_EQ(j["steps"].get<std::int64_t>(), 60000);
  EXPECT_EQ(j["dipole_iterations_per_solve"].get<double>(), 3.5);
  EXPECT_FALSE(j.contains("field_fluctuation_relative_std"));  // no electric coupling
  f.field = FieldFluctuation{.relative_std = 0.25, .mean_enhancement = 1.5};
  f.dipole_iterations_per_solve.reset();
  const nlohmann::json e = run_summary(s, f);
  EXPECT_EQ(e["field_fluctuation_relative_std"].get<double>(), 0.25);
  EXPECT_EQ(e["field_mean_enhancement"].get<double>(), 1.5);
  EXPECT_FALSE(e.contains("dipole_iterations_per_solve"));
}

// The speed ratios' standard errors are the block standard errors of the per-sample series
// (scene/block_average.h); a series of one repeated value has none (0).
TEST(RunSummary, GivesTheSpeedRatiosStandardErrorsFromTheirPerSampleSeries) {
  NipStatistics s;
  for (int k = 0; k < 64; ++k) {
    s.carriers_in_nip.push_back(100.0);
    s.speed_ratio_nip.push_back(0.8 + 0.01 * (k % 7));
    s.speed_ratio_upstream.push_back(1.1);
  }
  s.speed_ratio_sum = {1.1 * 64, 0.8 * 64};
  s.speed_ratio_count = {64.0, 64.0};
  RunFigures f;
  f.observables_every_steps = 100;
  f.dt_s = 1e-8;
  f.nip_half_angle_deg = 10.0;
  f.bin_centres_deg = {-15.0, 0.0};
  const nlohmann::json j = run_summary(s, f);
  const BlockAverage nip = block_average(s.speed_ratio_nip);
  ASSERT_GT(nip.stderr_of_mean, 0.0);
  EXPECT_EQ(j["brush_speed_ratio_nip_stderr"].get<double>(), nip.stderr_of_mean);
  EXPECT_EQ(j["brush_speed_ratio_upstream_stderr"].get<double>(), 0.0);
}

}  // namespace run_summary_test
}  // namespace magbrush
