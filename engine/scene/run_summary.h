// The run's summary (scene/job_runner.h): the flat JSON object of metric -> number that the
// service's result tables show, and the one place where the scene's SI observables are
// formatted for output (forces per contact in uN).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "electric/surface_field.h"
#include "scene/run_observers.h"

namespace magbrush {

// A sum of forces over contacts as a mean force per contact in uN (0 without contacts): the
// output unit of the shear and drag observables.
inline double per_contact_uN(double sum_N, double contacts) {
  return contacts > 0 ? 1e6 * sum_N / contacts : 0.0;
}

// The run's figures beside its statistics.
struct RunFigures {
  std::int64_t observables_every_steps = 1;  // steps between observation rows
  double dt_s = 0.0;
  double nip_half_angle_deg = 0.0;
  std::vector<double> bin_centres_deg;    // of the speed-profile bins
  std::optional<FieldFluctuation> field;  // electric runs with surface samples
  std::int64_t carriers = 0;
  std::int64_t recycled_carriers = 0;
  std::int64_t recycled_above_layer = 0;
  std::int64_t supply_max_waiting = 0;
  std::int64_t steps = 0;
  std::int64_t resumed_from_step = 0;  // 0: not resumed
  double simulated_time_s = 0.0;
  double critical_time_step_s = 0.0;
  double wall_time_s = 0.0;
  double steps_per_s = 0.0;
  std::optional<double> dipole_iterations_per_solve;  // runs with induced dipoles
  // The refusal of the time step that /run/stability_check "monitor" overrode ("" if none).
  std::string stability_warning;
};

// The summary: block-averaged means and standard errors (scene/block_average.h) of the
// statistics as <name>_mean, <name>_stderr; the mean brush speed ratio in the nip window
// (|theta| <= nip half angle) and upstream of it; the field fluctuation; the figures
// (stability_warning only when there is one).
nlohmann::json run_summary(const NipStatistics& statistics, const RunFigures& figures);

}  // namespace magbrush
