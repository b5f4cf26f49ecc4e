#include "scene/run_observers.h"

#include <cmath>

#include "core/error.h"
#include "scene/electric_coupling.h"
#include "scene/run_summary.h"

namespace magbrush {

StatisticsObserver::StatisticsObserver(std::int64_t warmup_steps, std::size_t angle_bins)
    : warmup_steps_(warmup_steps) {
  statistics_.speed_ratio_sum.assign(angle_bins, 0.0);
  statistics_.speed_ratio_count.assign(angle_bins, 0.0);
}

void StatisticsObserver::add(const NipObservation& o, const std::vector<double>& speed) {
  NipStatistics& s = statistics_;
  s.carriers_in_nip.push_back(o.carriers_in_nip);
  s.development_roll_contacts.push_back(o.dev_contacts);
  s.development_roll_torque_N_m.push_back(o.dev_torque_N_m);
  if (o.dev_contacts > 0) {
    s.shear_per_contact_uN.push_back(per_contact_uN(o.dev_shear_sum_N, o.dev_contacts));
    s.development_roll_drag_per_contact_uN.push_back(
        per_contact_uN(o.dev_shear_along_motion_sum_N, o.dev_contacts));
  }
  for (std::size_t b = 0; b < speed.size() && b < s.speed_ratio_sum.size(); ++b) {
    if (!std::isnan(speed[b])) {
      s.speed_ratio_sum[b] += speed[b];
      s.speed_ratio_count[b] += 1.0;
    }
  }
}

void StatisticsObserver::restore(NipStatistics statistics) {
  if (statistics.speed_ratio_sum.size() != statistics_.speed_ratio_sum.size() ||
      statistics.speed_ratio_count.size() != statistics_.speed_ratio_count.size()) {
    throw Error(Code::kIo,
                "the checkpoint's speed profile has " +
                    std::to_string(statistics.speed_ratio_sum.size()) + " bins, the run " +
                    std::to_string(statistics_.speed_ratio_sum.size()),
                Where{.model = "checkpoint"});
  }
  statistics_ = std::move(statistics);
}

void write_observation_row(ResultWriter& writer, std::int64_t step, double t,
                           const NipObservation& o) {
  writer.append_scalar("carriers_in_nip", step, t, o.carriers_in_nip, "1");
  writer.append_scalar("shear_per_contact", step, t,
                       per_contact_uN(o.dev_shear_sum_N, o.dev_contacts), "uN");
  writer.append_scalar("development_roll_contacts", step, t, o.dev_contacts, "1");
  writer.append_scalar("development_roll_torque", step, t, o.dev_torque_N_m, "N m");
}

void write_snapshot(ResultWriter& writer, NipScene& scene, const ElectricCoupling* electric) {
  const Simulation& sim = scene.simulation();
  scene.store_moments();
  writer.append_snapshot(sim.step_index(), sim.time_s(), sim.particles());
  writer.append_vector("brush_speed_ratio", sim.step_index(), sim.time_s(), scene.speed_profile(),
                       "1");
  writer.append_vector("brush_height", sim.step_index(), sim.time_s(), scene.height_profile_m(),
                       "m");
  if (electric) {
    const NipPotential& e = electric->potential();
    const GridLayout& l = e.grid();
    writer.append_potential(sim.step_index(), sim.time_s(),
                            Grid2DInfo{l.nx, l.ny, l.x_m(0), l.y_m(0), l.spacing_m, l.spacing_m},
                            e.potential().values());
  }
}

}  // namespace magbrush
