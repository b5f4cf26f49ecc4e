#include "scene/run_observers.h"

#include <array>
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

void StatisticsObserver::set_nip_window(std::vector<double> bin_centres_deg,
                                        double half_angle_deg) {
  bin_centres_deg_ = std::move(bin_centres_deg);
  half_angle_deg_ = half_angle_deg;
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
  if (!bin_centres_deg_.empty()) {
    double nip = 0, nip_n = 0, up = 0, up_n = 0;
    for (std::size_t b = 0; b < bin_centres_deg_.size() && b < speed.size(); ++b) {
      if (!std::isfinite(speed[b])) continue;  // an empty bin
      if (std::abs(bin_centres_deg_[b]) <= half_angle_deg_) {
        nip += speed[b];
        nip_n += 1;
      } else if (bin_centres_deg_[b] < -half_angle_deg_) {
        up += speed[b];
        up_n += 1;
      }
    }
    if (nip_n > 0) s.speed_ratio_nip.push_back(nip / nip_n);
    if (up_n > 0) s.speed_ratio_upstream.push_back(up / up_n);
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

namespace {

// The series of NipStatistics by dataset name (statistics/<name>).
template <class S>
auto statistics_fields(S& s) {
  return std::array{
      std::pair{"carriers_in_nip", &s.carriers_in_nip},
      std::pair{"shear_per_contact_uN", &s.shear_per_contact_uN},
      std::pair{"development_roll_contacts", &s.development_roll_contacts},
      std::pair{"development_roll_torque_N_m", &s.development_roll_torque_N_m},
      std::pair{"development_roll_drag_per_contact_uN", &s.development_roll_drag_per_contact_uN},
      std::pair{"speed_ratio_sum", &s.speed_ratio_sum},
      std::pair{"speed_ratio_count", &s.speed_ratio_count},
      std::pair{"speed_ratio_nip", &s.speed_ratio_nip},
      std::pair{"speed_ratio_upstream", &s.speed_ratio_upstream}};
}

}  // namespace

void write_statistics_series(ResultWriter& writer, const NipStatistics& statistics) {
  H5Group g = writer.file().require_group("statistics");
  for (const auto& [name, values] : statistics_fields(statistics)) {
    g.write(name, *values, {values->size()});
  }
}

NipStatistics read_statistics_series(const H5File& result) {
  if (!result.contains("statistics")) {
    throw Error(Code::kIo,
                "the result " + result.file_name() +
                    " has no statistics/ series (written by an older magbrush)",
                Where{.model = "result"});
  }
  const H5Group g = result.open_group("statistics");
  NipStatistics s;
  for (const auto& [name, values] : statistics_fields(s)) *values = g.read_doubles(name);
  return s;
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
