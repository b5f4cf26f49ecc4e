// The run's observers: statistics from the warm-up on, the rows and snapshots in a real file.
#include "scene/run_observers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "io/result_reader.h"
#include "jobs/temp_dir.h"
#include "scene/run_summary.h"

namespace magbrush {
namespace run_observers_test {

TEST(StatisticsObserver, CollectsFromTheWarmUpAndForcesOnlyWithContacts) {
  StatisticsObserver obs(100, 3);
  EXPECT_FALSE(obs.collecting(99));
  EXPECT_TRUE(obs.collecting(100));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  NipObservation touching{.carriers_in_nip = 40,
                          .dev_contacts = 4,
                          .dev_shear_sum_N = 8e-6,
                          .dev_shear_along_motion_sum_N = -2e-6,
                          .dev_torque_N_m = 1e-7};
  obs.add(touching, {1.0, nan, 0.5});
  obs.add(NipObservation{.carriers_in_nip = 38}, {0.5, 0.25, nan});  // no contacts
  const NipStatistics& s = obs.statistics();
  EXPECT_EQ(s.carriers_in_nip, (std::vector<double>{40, 38}));
  EXPECT_EQ(s.development_roll_contacts, (std::vector<double>{4, 0}));
  EXPECT_EQ(s.shear_per_contact_uN, (std::vector<double>{per_contact_uN(8e-6, 4)}));
  EXPECT_EQ(s.development_roll_drag_per_contact_uN,
            (std::vector<double>{per_contact_uN(-2e-6, 4)}));
  EXPECT_EQ(s.speed_ratio_sum, (std::vector<double>{1.5, 0.25, 0.5}));
  EXPECT_EQ(s.speed_ratio_count, (std::vector<double>{2, 1, 1}));
  NipStatistics other;
  other.speed_ratio_sum.resize(4);
  other.speed_ratio_count.resize(4);
  EXPECT_THROW(obs.restore(other), Error);  // another bin count
}

JobSpec small_spec() {
  return parse_job_spec(nlohmann::json::parse(R"({
      "geometry": {"axial_length_m": 3e-4, "sector_start_deg": -12, "sector_end_deg": 12},
      "carriers": {"count": 300}, "supply": {"layer_thickness_m": 1.5e-4},
      "dipoles": {"relative_permeability": 1.0, "cutoff_diameters": 2.5}, "electric": {"enabled": false},
      "run": {"duration_s": 1e-5, "warmup_s": 0, "dt_s": 5e-8},
      "outputs": {"angle_bins": 12, "field_map": {"enabled": false}}})"));
}

TEST(RunObservers, WriteRowsAndSnapshotsIntoTheResult) {
  const testing::TempDir dir;
  const std::string path = dir.file("r.h5");
  NipScene scene(small_spec());
  NipObservation o{.carriers_in_nip = 12, .dev_contacts = 2, .dev_shear_sum_N = 3e-6};
  {
    ResultHeader header;
    header.box = scene.simulation().box();
    header.write_xdmf = false;
    ResultWriter writer(path, header);
    write_observation_row(writer, 20, 1e-6, o);
    write_snapshot(writer, scene, nullptr);
    writer.finish(nlohmann::json::object());
  }
  const ResultReader r(path);
  EXPECT_EQ(r.snapshot_count(), 1);
  EXPECT_EQ(r.snapshot(0).position_m.size(), 300u);
  const H5File& f = r.file();
  EXPECT_EQ(f.open_group("observables/shear_per_contact").read_doubles("value"),
            (std::vector<double>{per_contact_uN(3e-6, 2)}));
  EXPECT_EQ(f.open_group("observables/carriers_in_nip").read_doubles("value"),
            (std::vector<double>{12}));
  EXPECT_EQ(f.open_group("observables/brush_height").read_doubles("value").size(), 12u);
}

}  // namespace run_observers_test
}  // namespace magbrush
