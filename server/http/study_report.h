// The method study's arithmetic and outputs (`magbrush study`, server/cli/study.cc; the
// service's studies, study_outputs.h).
//
// Noise. For each metric with a time series (the summary's block-averaged statistics), each
// run's standard error is the plateau of its standard error against block length
// (scene/block_average.h); the reference's seeds, started from the same settled state with
// perturbed velocities, diverge chaotically and their spread checks it: the ratio of the
// seeds' standard deviation to the root mean square of their plateau errors should be ~1
// (with n seeds it is itself uncertain by ~1/sqrt(2 (n - 1))). A metric without a series (the
// brush speed ratios and the field fluctuation are aggregated over the window) takes the
// seeds' standard deviation as each run's standard error. A mean over k seeds has standard
// error max(sqrt(sum se_i^2) / k, std(seed means) / sqrt(k)): the larger of the two estimates,
// so that a difference is never called significant on the smaller one.
//
// Comparison. Deviation of a run's mean v from the reference's mean r: 100 (v - r) / |r|
// percent and |v - r| / sqrt(se_v^2 + se_r^2) combined standard errors; below the study's
// within_noise (default 2, about a 95 % two-sided level) it is "within noise". The resolution
// of a comparison, within_noise x sqrt(se_v^2 + se_r^2) / |r| in percent, is the smallest
// difference it could tell from noise.
//
// The brush speed ratios get series of their own: per row, the mean speed ratio over the
// bins of the nip window (and upstream of it), averaged over the window; the field
// fluctuation (a spread over the window's surface samples) has none and takes the seeds'
// spread.
//
// Cost. Wall seconds of the time-stepping loop per simulated millisecond (1 / (steps per
// second x dt); observation rows, snapshots and the electric solves included, the run's setup
// excluded: building the scene and its field table is paid once per run whatever its length),
// particle-steps per second of the loop, threads. A failed run's cost is its whole wall time
// per simulated time reached.
//
// Chart error: the largest |deviation| in percent over the study's metrics. Pareto front: the
// runs (ok variants and the reference, whose error is 0 by definition) that no cheaper run
// beats in error. Recommendation: the cheapest ok variant whose every metric is within noise
// or within tolerance_percent of the reference.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/study_spec.h"
#include "scene/block_average.h"
#include "scene/run_observers.h"

namespace magbrush {

struct StudyRunResult {
  std::int64_t seed = 0;
  bool ok = false;
  nlohmann::json summary;
  // The series of the run's result (statistics/, read_statistics_series); the brush speed
  // ratios' per-row series are speed_ratio_nip and speed_ratio_upstream.
  NipStatistics statistics;
  std::string error_code, error_check, error_message;
  std::int64_t error_step = -1;
  double wall_s = 0.0;
  int threads = 1;
  double dt_s = 0.0;
  double simulated_s = 0.0;  // the run's own simulated time (reached, when failed)
  std::string result_path;
};

struct MetricValue {
  double mean = 0.0, stderr_of_mean = 0.0;
  double deviation_percent = 0.0, deviation_se = 0.0, resolution_percent = 0.0;
  bool within_noise = false;
  bool present = false;  // the metric exists for this run (electric metrics need /electric)
};

struct StudyEntry {
  const StudyRun* run = nullptr;
  std::vector<StudyRunResult> seeds;
  bool ok = true;
  const StudyRunResult* failure = nullptr;  // the first failed seed
  std::map<std::string, MetricValue> metrics;
  double wall_s = 0.0;
  double wall_s_per_simulated_ms = 0.0;
  double particle_steps_per_s = 0.0;
  int threads = 1;
  double max_deviation_percent = 0.0;   // over the study's metrics
  double max_resolution_percent = 0.0;  // the worst resolution over them
  bool on_front = false;
};

// The noise measurement of one metric over the reference's seeds.
struct MetricNoise {
  std::string metric;
  bool series = false;  // has a time series (block analysis); else seed spread only
  std::vector<double> seed_means;
  std::vector<std::vector<BlockPoint>> curves;  // per seed
  std::vector<BlockPlateau> plateaus;           // per seed
  double seed_std = 0.0;                        // standard deviation of the seed means
  double rms_plateau_se = 0.0;
  double run_stderr = 0.0;  // the standard error taken for one run without a series
};

struct StudyResults {
  const StudySpec* study = nullptr;
  StudyEntry reference;
  std::vector<StudyEntry> convergence;
  std::vector<StudyEntry> variants;
  std::vector<MetricNoise> noise;
  double observables_interval_s = 0.0;
  double noise_line_percent = 0.0;  // the median resolution of a one-seed comparison
  const StudyEntry* recommended = nullptr;
  std::string recommendation;
  double wall_s = 0.0;
};

// Fills the noise, every entry's metrics, deviations and costs, the front and the
// recommendation.
void analyse(StudyResults& results);

// study.csv: one row for the reference, each convergence check and each variant.
// Deterministic for the same study spec and threads except the columns wall_s,
// wall_s_per_simulated_ms and particle_steps_per_s.
std::string study_csv_text(const StudyResults& results);
// noise.csv: the standard error against block length of each series metric and seed.
std::string noise_csv_text(const StudyResults& results);
// study.svg (or .png, by the extension): error against cost, log axes, the front, failed runs
// on the top edge.
void write_study_chart(const StudyResults& results, const std::string& path);
// report.md: noise, convergence, the table, the front, the recommendation.
std::string study_report_text(const StudyResults& results);

}  // namespace magbrush
