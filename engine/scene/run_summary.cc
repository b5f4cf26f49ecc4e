#include "scene/run_summary.h"

#include <cmath>
#include <string>

#include "scene/block_average.h"

namespace magbrush {
namespace {

void add_average(nlohmann::json& summary, const std::string& name,
                 const std::vector<double>& series) {
  const BlockAverage a = block_average(series);
  summary[name + "_mean"] = a.mean;
  summary[name + "_stderr"] = a.stderr_of_mean;
}

}  // namespace

nlohmann::json run_summary(const NipStatistics& s, const RunFigures& f) {
  nlohmann::json summary;
  add_average(summary, "carriers_in_nip", s.carriers_in_nip);
  add_average(summary, "shear_per_contact_uN", s.shear_per_contact_uN);
  add_average(summary, "development_roll_contacts", s.development_roll_contacts);
  add_average(summary, "development_roll_torque_N_m", s.development_roll_torque_N_m);
  add_average(summary, "development_roll_drag_per_contact_uN",
              s.development_roll_drag_per_contact_uN);
  // Brush speed / v_s: in the nip window and just before it (the paper's Fig. 5 contrast).
  double nip_sum = 0, nip_n = 0, pre_sum = 0, pre_n = 0;
  for (std::size_t b = 0; b < f.bin_centres_deg.size(); ++b) {
    if (s.speed_ratio_count[b] == 0) continue;
    const double v = s.speed_ratio_sum[b] / s.speed_ratio_count[b];
    if (std::abs(f.bin_centres_deg[b]) <= f.nip_half_angle_deg) {
      nip_sum += v;
      nip_n += 1;
    } else if (f.bin_centres_deg[b] < -f.nip_half_angle_deg) {
      pre_sum += v;
      pre_n += 1;
    }
  }
  summary["brush_speed_ratio_nip_mean"] = nip_n > 0 ? nip_sum / nip_n : 0.0;
  summary["brush_speed_ratio_upstream_mean"] = pre_n > 0 ? pre_sum / pre_n : 0.0;
  // Their standard errors: the block averages of the same ratios sample by sample (the
  // per-sample window means; equal to the means above when every bin held carriers in every
  // sample, as in the nip and before it).
  if (!s.speed_ratio_nip.empty()) {
    summary["brush_speed_ratio_nip_stderr"] = block_average(s.speed_ratio_nip).stderr_of_mean;
  }
  if (!s.speed_ratio_upstream.empty()) {
    summary["brush_speed_ratio_upstream_stderr"] =
        block_average(s.speed_ratio_upstream).stderr_of_mean;
  }
  if (f.field) {
    summary["field_fluctuation_relative_std"] = f.field->relative_std;
    summary["field_mean_enhancement"] = f.field->mean_enhancement;
  }
  summary["statistics_samples"] = static_cast<std::int64_t>(s.carriers_in_nip.size());
  summary["block_length_s"] = static_cast<double>(block_average(s.carriers_in_nip).block_samples) *
                              f.observables_every_steps * f.dt_s;
  summary["carriers"] = f.carriers;
  summary["recycled_carriers"] = f.recycled_carriers;
  summary["recycled_above_layer"] = f.recycled_above_layer;
  summary["supply_max_waiting"] = f.supply_max_waiting;
  summary["steps"] = f.steps;
  summary["resumed_from_step"] = f.resumed_from_step;
  summary["simulated_time_s"] = f.simulated_time_s;
  summary["critical_time_step_s"] = f.critical_time_step_s;
  if (!f.stability_warning.empty()) summary["stability_warning"] = f.stability_warning;
  summary["wall_time_s"] = f.wall_time_s;
  summary["steps_per_s"] = f.steps_per_s;
  if (f.dipole_iterations_per_solve) {
    summary["dipole_iterations_per_solve"] = *f.dipole_iterations_per_solve;
  }
  return summary;
}

}  // namespace magbrush
