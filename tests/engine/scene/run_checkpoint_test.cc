// The run's checkpoint: its state round-trips through a Checkpoint, a missing part is named,
// and a run restored from one continues with the same statistics and electric state.
#include "scene/run_checkpoint.h"

#include <gtest/gtest.h>

namespace magbrush {
namespace run_checkpoint_test {

RunState some_state() {
  RunState s;
  s.statistics.carriers_in_nip = {10, 11, 12};
  s.statistics.shear_per_contact_uN = {1.5, 2.5};
  s.statistics.development_roll_contacts = {3, 0, 2};
  s.statistics.development_roll_torque_N_m = {1e-7, 0, 2e-7};
  s.statistics.development_roll_drag_per_contact_uN = {-0.5, 0.25};
  s.statistics.speed_ratio_sum = {0.9, 1.8};
  s.statistics.speed_ratio_count = {1, 2};
  ElectricState e;
  e.warm_start = {0.1, 0.2, 0.3};
  e.development_potential_V = 1300.0;
  e.surface_series = {{1e-4, 1300.0, {1e6, 2e6}}, {2e-4, -700.0, {3e6}}};
  s.electric = e;
  return s;
}

TEST(RunCheckpoint, RunStateRoundTrips) {
  const RunState s = some_state();
  Checkpoint c;
  save_run_state(s, c);
  const RunState back = load_run_state(c, true);
  EXPECT_EQ(back.statistics, s.statistics);
  ASSERT_TRUE(back.electric);
  EXPECT_EQ(*back.electric, *s.electric);
  EXPECT_FALSE(load_run_state(c, false).electric);
}

TEST(RunCheckpoint, MissingStateIsNamed) {
  RunState s = some_state();
  s.electric.reset();
  Checkpoint c;
  save_run_state(s, c);
  try {
    (void)load_run_state(c, true);  // the run has the electric coupling, the checkpoint not
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kIo);
    EXPECT_NE(std::string(e.what()).find("run.electric_warm_start"), std::string::npos);
  }
}

JobSpec electric_spec() {
  return parse_job_spec(nlohmann::json::parse(R"({
      "geometry": {"axial_length_m": 3e-4, "sector_start_deg": -12, "sector_end_deg": 12},
      "carriers": {"count": 300}, "supply": {"layer_thickness_m": 1.5e-4},
      "dipoles": {"relative_permeability": 1.0, "cutoff_diameters": 2.5},
      "electric": {"grid_spacing_m": 4e-5, "region_half_height_m": 2e-3, "solve_every": 10},
      "run": {"duration_s": 1e-5, "warmup_s": 0, "dt_s": 5e-8},
      "outputs": {"angle_bins": 12, "field_map": {"enabled": false}}})"));
}

// A run checkpointed after a few steps, restored into a fresh scene, continues from the same
// state: the statistics and the electric state equal, the scene at the checkpoint's step.
TEST(RunCheckpoint, ResumedRunHasTheCheckpointedState) {
  const JobSpec spec = electric_spec();
  NipScene a(spec);
  ElectricCoupling ea(spec, 0);
  StatisticsObserver sa(0, 12);
  for (int k = 0; k < 20; ++k) {
    a.step();
    if (ea.due(a.simulation().step_index())) ea.solve(a.simulation());
    sa.add(a.observe(), a.speed_profile());
  }
  const Checkpoint c = run_checkpoint(a, sa, &ea);
  NipScene b(spec);
  ElectricCoupling eb(spec, 0);
  StatisticsObserver sb(0, 12);
  resume_run(c, b, sb, &eb);
  EXPECT_EQ(b.simulation().step_index(), 20);
  EXPECT_EQ(sb.statistics(), sa.statistics());
  EXPECT_EQ(eb.state(), ea.state());
  EXPECT_EQ(eb.surface_series().size(), 2u);
}

}  // namespace run_checkpoint_test
}  // namespace magbrush
