// Study specs: a method study of one scene (`magbrush study`, server/cli/study.cc): a base job
// spec, the reference's method settings and variants that each change method choices from it.
//
//   {"base": "small.json",                 // a job spec file (relative to the study spec) or
//                                           // an inline job spec object
//    "settle_s": 0.001, "reequilibrate_s": 1e-4, "window_s": 0.001,
//    "seeds": [1, 2, 3], "variant_seeds": 1,
//    "reference": {"dt_s": 1e-8, "dipole_method": "mutual", "cutoff_diameters": 3},
//    "convergence": [{"name": "dt 5e-9", "method": {"dt_s": 5e-9}}],
//    "sweeps": {"dt_s": [2e-8, 5e-8], "cutoff_diameters": [1.5, 2]},
//    "variants": [{"name": "...", "method": {...}}],
//    "combinations": [{"name": "fast", "method": {"dt_s": 5e-8, "update_interval_steps": 10}}]}
//
// Method settings (a "method" object; every key optional, the base spec's value otherwise):
//   dt_s                      /run/dt_s
//   tangential_damping        /run/tangential_damping ("explicit", "implicit")
//   dipole_method             "none" (/dipoles/relative_permeability = 1: no magnetism),
//                             "external" or "mutual" (/dipoles/method)
//   cutoff_diameters          /dipoles/cutoff_diameters
//   update_interval_steps     /dipoles/update_interval_steps
//   far_update_factor         /dipoles/far_update_factor
//   far_margin_deg            /dipoles/far_margin_deg
//   force_interval_steps      /dipoles/force_interval_steps
//   solver                    /dipoles/solver ("krylov", "fixed_point")
//   tolerance                 /dipoles/tolerance
//   poisson_grid_spacing_m    /electric/grid_spacing_m
//   poisson_interval_s        /electric/solve_every = max(1, round(interval / dt_s)) steps
//   supply_layer_thickness_m  /supply/layer_thickness_m       (changes the scene)
//   sector_half_width_deg     /geometry/sector_start_deg = -w, sector_end_deg = +w (scene)
// A run whose scene differs from the reference's (supply layer, sector) cannot start from the
// reference's settled state: the study settles each scene once (scene_key()).
//
// Each variant is the reference with its method's keys changed. "sweeps" give one variant per
// value of one key (a value equal to the reference's is the reference itself and is skipped);
// "variants" are named variants of any number of changes; "combinations" are variants of at
// least two changes (the promising combinations). "convergence" are the reference's own
// checks (by default: half the reference's time step, and for mutual dipoles a cutoff one
// diameter wider).
//
// Refused, with the JSON pointer of the offending value (Error kInvalidInput): unknown keys
// (study or method), wrong types and ranges, no variant at all, a variant that changes
// nothing, two variants with the same name or the same method, a combination of fewer than
// two changes, changes that contradict the dipole method (a cutoff, interval, solver or
// tolerance for "none", or for "external" where they do nothing), fewer than two seeds or
// repeated seeds, and any variant whose job spec the job model refuses (the job spec's own
// message, pointed at the variant's key).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace magbrush {

struct StudyRun {
  std::string name;
  std::string kind;        // "reference", "convergence", "variant", "combination"
  nlohmann::json changes;  // the method keys changed from the reference (object)
  nlohmann::json method;   // the reference's method with the changes applied
  std::string pointer;     // of the run's definition in the study spec ("" for the reference)
};

struct StudySpec {
  nlohmann::json base;            // the base job spec (as given, not canonical)
  std::string base_source;        // the file it came from, or "inline"
  double settle_s = 1e-3;         // settling from the initial fill, at the base spec's dt_s
  double reequilibrate_s = 1e-4;  // after a method change, before the statistics window
  double window_s = 1e-3;         // statistics window of every run
  std::vector<std::int64_t> seeds{1, 2, 3};  // of the reference (the noise measurement)
  std::int64_t variant_seeds = 1;            // the first this many seeds run each variant
  double perturbation_relative = 1e-6;       // of the velocities at the start (NipScene)
  double within_noise = 2.0;         // |d| / combined standard error below this: within noise
  double tolerance_percent = 2.0;    // for the recommendation: deviation allowed beyond noise
  std::vector<std::string> metrics;  // the summary metrics compared (default: all of them)
  StudyRun reference;
  std::vector<StudyRun> convergence;
  std::vector<StudyRun> variants;  // sweeps, then variants, then combinations
};

// The summary metrics a study compares, in table order.
const std::vector<std::string>& study_metric_names();

// Parses and checks a study spec; `base_dir` resolves a base given as a relative file name.
// Throws Error(kInvalidInput) with the JSON pointer (see the top of this file), Error(kIo)
// when the base file cannot be read.
StudySpec parse_study_spec(const nlohmann::json& spec, const std::string& base_dir);

// The job spec of one run of the study (not canonical): the base with the run's method,
// duration settle + reequilibrate + window, warm-up settle + reequilibrate, the seed, the
// threads (0: the base's), /run/stability_check "monitor" (variants may go past the
// estimate: the run-time monitor stops them), no field map and one snapshot per window, and
// /run/initial_state: the final checkpoint of its scene's settle job (study_settle_spec with
// the same method and threads, named by its spec hash), perturbed by perturbation_relative.
nlohmann::json study_job_spec(const StudySpec& study, const nlohmann::json& method,
                              std::int64_t seed, int threads);

// The job spec that settles a scene: the base with `method` at the base's own time step,
// for settle_s, with /outputs/final_checkpoint (the state the runs start from).
nlohmann::json study_settle_spec(const StudySpec& study, const nlohmann::json& method, int threads);

// Every job of a study, in the order the local study runs them and the service's sweep holds
// them: one settle job per scene (scene_key), then the reference's seeds, each convergence
// check and each variant with the first variant_seeds seeds.
struct StudyJob {
  const StudyRun* run = nullptr;  // nullptr for a settle job
  std::string scene;              // scene_key of the run (or of the settle)
  std::int64_t seed = 0;          // 0 for a settle job
  nlohmann::json spec;            // canonical
  std::string spec_hash;
};
std::vector<StudyJob> study_jobs(const StudySpec& study, int threads);

// A study submitted to the service (`magbrush study --submit`): its jobs as one sweep
// (jobs/sweep.h) in "zip" mode: the first job's canonical spec as the base, one axis per field
// in which the jobs differ, and "study": {"spec": the study spec with its base inlined,
// "threads": T (0: the base's), "base_source": where the base came from}, from which the
// service and `magbrush study --collect` rebuild the study and know each job's role.
nlohmann::json study_sweep_spec(const StudySpec& study, const nlohmann::json& study_spec,
                                int threads);

// The study of a sweep's "study" field, with its jobs (in the sweep's order). Throws
// Error(kInvalidInput) pointing below /study when it is not one.
struct SweepStudy {
  StudySpec study;
  int threads = 0;
  std::vector<StudyJob> jobs;  // point into `study`: a SweepStudy is not copied or moved
};
std::shared_ptr<const SweepStudy> sweep_study(const nlohmann::json& study_field);

// Runs with equal keys start from the same settled state: the method's scene keys
// (supply_layer_thickness_m, sector_half_width_deg) that differ from the reference's, as text
// ("" for the reference's scene).
std::string scene_key(const StudySpec& study, const nlohmann::json& method);

// The method changes as short text, e.g. "dt_s=5e-08 cutoff_diameters=2".
std::string method_text(const nlohmann::json& changes);

}  // namespace magbrush
