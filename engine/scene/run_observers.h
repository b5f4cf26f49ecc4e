// The run's observers, called by run_job's loop (scene/run_job.cc): the observation rows of the
// result's time series, the statistics kept for the summary, and the snapshots.
#pragma once

#include <cstdint>
#include <vector>

#include "io/result_writer.h"
#include "scene/nip_scene.h"

namespace magbrush {

class ElectricCoupling;

// The statistics the summary averages: one sample per observation row from the warm-up on,
// in the summary's units (names as the summary's keys). The samples of the forces per contact
// are the rows' per_contact_uN values (scene/run_summary.h), taken only when the development
// roll has contacts.
struct NipStatistics {
  std::vector<double> carriers_in_nip;
  std::vector<double> shear_per_contact_uN;
  std::vector<double> development_roll_contacts;
  std::vector<double> development_roll_torque_N_m;
  std::vector<double> development_roll_drag_per_contact_uN;
  // Per angle bin: sum over samples of the bin's mean speed / v_s, and the samples in which
  // the bin held carriers.
  std::vector<double> speed_ratio_sum;
  std::vector<double> speed_ratio_count;
  // Per sample (when the observer knows the nip window, set_nip_window): the mean speed / v_s
  // over the bins of the nip window that held carriers, and over those upstream of it; a
  // sample with no such bin adds nothing. What the summary's brush_speed_ratio_* aggregate,
  // as series for block analyses (`magbrush study`).
  std::vector<double> speed_ratio_nip;
  std::vector<double> speed_ratio_upstream;

  bool operator==(const NipStatistics&) const = default;
};

// Gathers NipStatistics from the warm-up step on.
class StatisticsObserver {
 public:
  StatisticsObserver(std::int64_t warmup_steps, std::size_t angle_bins);
  // The bins' centres (NipScene::bin_centres_deg) and the nip window's half angle, for the
  // per-sample speed ratios (NipStatistics::speed_ratio_nip, _upstream); without it they stay
  // empty.
  void set_nip_window(std::vector<double> bin_centres_deg, double half_angle_deg);

  // Whether a row at `step` counts (step >= the warm-up's steps).
  bool collecting(std::int64_t step) const { return step >= warmup_steps_; }
  // Adds one sample: the row's observation and the scene's speed profile (NaN: empty bin).
  void add(const NipObservation& o, const std::vector<double>& speed_profile);

  const NipStatistics& statistics() const { return statistics_; }
  // Replaces the statistics (a resumed run). REQUIRES the same number of angle bins.
  void restore(NipStatistics statistics);

 private:
  std::int64_t warmup_steps_;
  NipStatistics statistics_;
  std::vector<double> bin_centres_deg_;
  double half_angle_deg_ = 0.0;
};

// The statistics' series as datasets statistics/<name> of the result ([n] doubles, units in
// the names as in the summary; docs/results.md), for analyses after the run.
void write_statistics_series(ResultWriter& writer, const NipStatistics& statistics);
// Reads them back (kIo when the result has none: written before they existed).
NipStatistics read_statistics_series(const H5File& result);

// Appends one row of the observables (observables/... of the result): carriers_in_nip,
// shear_per_contact (uN), development_roll_contacts, development_roll_torque (N m).
void write_observation_row(ResultWriter& writer, std::int64_t step, double time_s,
                           const NipObservation& o);

// Appends one snapshot: the carriers (with the induced moments), the brush speed-ratio and
// height profiles and, when `electric` is given, the potential.
void write_snapshot(ResultWriter& writer, NipScene& scene, const ElectricCoupling* electric);

}  // namespace magbrush
