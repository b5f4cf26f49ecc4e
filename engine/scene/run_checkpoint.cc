#include "scene/run_checkpoint.h"

namespace magbrush {
namespace {

// The surface series as one flat array: per sample time_s, electrode_potential_V, n, then the
// n normal fields.
std::vector<double> flatten_series(const std::vector<SurfaceFieldSample>& series) {
  std::vector<double> flat;
  for (const SurfaceFieldSample& f : series) {
    flat.push_back(f.time_s);
    flat.push_back(f.electrode_potential_V);
    flat.push_back(static_cast<double>(f.normal_field_V_per_m.size()));
    flat.insert(flat.end(), f.normal_field_V_per_m.begin(), f.normal_field_V_per_m.end());
  }
  return flat;
}

std::vector<SurfaceFieldSample> unflatten_series(const std::vector<double>& flat) {
  std::vector<SurfaceFieldSample> series;
  for (std::size_t k = 0; k + 3 <= flat.size();) {
    SurfaceFieldSample f;
    f.time_s = flat[k];
    f.electrode_potential_V = flat[k + 1];
    const auto len = static_cast<std::size_t>(flat[k + 2]);
    if (k + 3 + len > flat.size()) {
      throw Error(Code::kIo, "checkpoint extra/run.surface_series is truncated",
                  Where{.model = "checkpoint"});
    }
    f.normal_field_V_per_m.assign(flat.begin() + static_cast<std::ptrdiff_t>(k + 3),
                                  flat.begin() + static_cast<std::ptrdiff_t>(k + 3 + len));
    series.push_back(std::move(f));
    k += 3 + len;
  }
  return series;
}

}  // namespace

void save_run_state(const RunState& state, Checkpoint& c) {
  const NipStatistics& s = state.statistics;
  c.extra["run.nip"] = s.carriers_in_nip;
  c.extra["run.shear"] = s.shear_per_contact_uN;
  c.extra["run.contacts"] = s.development_roll_contacts;
  c.extra["run.torque"] = s.development_roll_torque_N_m;
  c.extra["run.drag"] = s.development_roll_drag_per_contact_uN;
  c.extra["run.speed_sum"] = s.speed_ratio_sum;
  c.extra["run.speed_count"] = s.speed_ratio_count;
  c.extra["run.speed_nip"] = s.speed_ratio_nip;
  c.extra["run.speed_upstream"] = s.speed_ratio_upstream;
  if (state.electric) {
    c.extra["run.electric_warm_start"] = state.electric->warm_start;
    c.extra["run.electric_potential_V"] = {state.electric->development_potential_V};
    c.extra["run.surface_series"] = flatten_series(state.electric->surface_series);
  }
}

RunState load_run_state(const Checkpoint& c, bool electric) {
  RunState state;
  NipStatistics& s = state.statistics;
  s.carriers_in_nip = state_at(c.extra, "run.nip");
  s.shear_per_contact_uN = state_at(c.extra, "run.shear");
  s.development_roll_contacts = state_at(c.extra, "run.contacts");
  s.development_roll_torque_N_m = state_at(c.extra, "run.torque");
  s.development_roll_drag_per_contact_uN = state_at(c.extra, "run.drag");
  s.speed_ratio_sum = state_at(c.extra, "run.speed_sum");
  s.speed_ratio_count = state_at(c.extra, "run.speed_count");
  // Absent from checkpoints written before these series existed: they restart empty.
  if (c.extra.count("run.speed_nip")) s.speed_ratio_nip = c.extra.at("run.speed_nip");
  if (c.extra.count("run.speed_upstream")) {
    s.speed_ratio_upstream = c.extra.at("run.speed_upstream");
  }
  if (electric) {
    ElectricState& e = state.electric.emplace();
    e.warm_start = state_at(c.extra, "run.electric_warm_start");
    e.development_potential_V = state_at(c.extra, "run.electric_potential_V").at(0);
    e.surface_series = unflatten_series(state_at(c.extra, "run.surface_series"));
  }
  return state;
}

Checkpoint run_checkpoint(NipScene& scene, const StatisticsObserver& statistics,
                          const ElectricCoupling* electric) {
  Checkpoint c = scene.checkpoint();
  RunState state{statistics.statistics(), std::nullopt};
  if (electric) state.electric = electric->state();
  save_run_state(state, c);
  return c;
}

void resume_run(const Checkpoint& c, NipScene& scene, StatisticsObserver& statistics,
                ElectricCoupling* electric) {
  scene.restore(c);
  RunState state = load_run_state(c, electric != nullptr);
  statistics.restore(std::move(state.statistics));
  if (electric) electric->restore(*state.electric);
}

}  // namespace magbrush
