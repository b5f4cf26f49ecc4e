#include "server/cli/bench/full_scene.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <thread>

#include "core/error.h"
#include "io/hdf5_file.h"
#include "jobs/canonical_spec.h"
#include "jobs/fidelity.h"
#include "jobs/job_spec.h"
#include "jobs/spec_hash.h"
#include "scene/nip_scene.h"

namespace magbrush {
namespace {

// The largest deviation of the summary metrics from the reference (percent) for the paper's
// scene at given method settings. The one place `bench full` takes max_metric_error_percent
// from: rows come from the full-scene study (docs/accuracy.md) as it measures them; NaN =
// not measured yet (printed as null). The reference is 0 by definition.
struct KnownError {
  double dt_s;
  double cutoff_diameters;
  std::int64_t update_interval_steps;
  std::int64_t force_interval_steps;
  std::int64_t far_update_factor;
  bool implicit_dashpot;
  double error_percent;
};
constexpr KnownError kKnownErrors[] = {
    {1.0e-8, 3.0, 1, 1, 1, false, 0.0},  // the reference itself
    // The rule's choice at T = 5 % (version 2), and the same at the reference's cutoff: the
    // study of Table I with the counter magnet (the bench's scene), paired against the paper's
    // settings from one settled state, the largest of the nip count, the shear per contact and
    // the contacts (docs/accuracy.md, "The dipole cutoff on the paper's scene": a whole run at
    // 4.5 diameters has a 14 % lower shear, a difference of the cutoff no row here counts).
    {1.0e-5 / 111.0, 2.5, 4, 4, 4, true, 1.19},
    {1.0e-5 / 111.0, 3.0, 4, 4, 4, true, 1.52},
};

bool is_null_or_empty(const nlohmann::json& j) {
  return j.is_null() || (j.is_object() && j.empty());
}

}  // namespace

nlohmann::json full_scene_patch() {
  return {{"magnets",
           {{"counter_magnet",
             {{"installed", true}, {"angle_deg", 0.0}, {"coercivity_ratio", 0.45}}}}}};
}

nlohmann::json auto_fidelity_section() {
  return {{"fidelity", {{"mode", "auto"}, {"tolerance_percent", 5.0}}}};
}

FullSceneSpecs full_scene_specs(const FullSceneRequest& request) {
  if (request.fidelity != "reference" && request.fidelity != "auto") {
    throw Error(Code::kInvalidInput,
                "--fidelity must be auto or reference (got \"" + request.fidelity + "\")");
  }
  FullSceneSpecs out;
  nlohmann::json scene = full_scene_patch();
  out.paper_scene = is_null_or_empty(request.user_patch);
  if (!out.paper_scene) scene.merge_patch(request.user_patch);

  // The settle: the same scene at a coarse step, moments every kSettleUpdateInterval steps
  // within kSettleCutoffDiameters, no electric coupling or field map, on every core (its state
  // depends on the thread count, so a fixed count makes one cache entry serve benchmarks at any
  // --threads).
  nlohmann::json settle = canonical_job_spec(scene);
  settle["run"]["dt_s"] = std::max(kSettleDt_s, settle["run"]["dt_s"].get<double>());
  settle["dipoles"]["update_interval_steps"] = std::max<std::int64_t>(
      kSettleUpdateInterval, settle["dipoles"]["update_interval_steps"].get<std::int64_t>());
  settle["dipoles"]["cutoff_diameters"] =
      std::min(kSettleCutoffDiameters, settle["dipoles"]["cutoff_diameters"].get<double>());
  settle["electric"]["enabled"] = false;
  settle["outputs"]["field_map"]["enabled"] = false;
  settle["run"]["threads"] = std::max(1u, std::thread::hardware_concurrency());
  out.settle = canonical_job_spec(settle);

  nlohmann::json timed = scene;
  timed["run"]["threads"] = request.threads;
  out.fidelity_source = "reference";
  if (request.fidelity == "auto") {
    // The rule picks every method field the patch leaves unset; an error is its answer.
    timed.merge_patch(auto_fidelity_section());
    out.fidelity_source = "spec /fidelity";
  }
  if (request.far_update_factor > 1) {
    timed["dipoles"]["far_update_factor"] = request.far_update_factor;
  }
  if (request.force_interval_steps > 1) {
    timed["dipoles"]["force_interval_steps"] = request.force_interval_steps;
  }
  if (request.far_field_interval_steps > 0) {
    timed["dipoles"]["far_field_interval_steps"] = request.far_field_interval_steps;
  }
  out.timed = canonical_job_spec(timed);
  return out;
}

std::string default_full_cache_dir() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) {
    return std::string(xdg) + "/magbrush";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return std::string(home) + "/.cache/magbrush";
  }
  return "build/bench-cache";
}

SettledState settled_state(const nlohmann::json& settle_spec, double settle_s,
                           const std::string& cache_dir) {
  nlohmann::json key = settle_spec;
  key["bench_full_settle_s"] = settle_s;
  SettledState out;
  out.path = cache_dir + "/full-settle-" + spec_hash(key).substr(0, 16) + ".h5";
  if (std::filesystem::exists(out.path)) {
    H5File f = H5File::open_read_only(out.path);
    out.checkpoint = read_checkpoint(f);
    out.from_cache = true;
  } else {
    std::filesystem::create_directories(cache_dir);
    const double t0 = omp_get_wtime();
    NipScene scene(parse_job_spec(settle_spec));
    const std::int64_t steps = std::max<std::int64_t>(
        1, std::llround(settle_s / settle_spec["run"]["dt_s"].get<double>()));
    double last_report = t0;
    for (std::int64_t s = 0; s < steps; ++s) {
      scene.step();
      if (omp_get_wtime() - last_report > 10.0) {
        last_report = omp_get_wtime();
        std::fprintf(stderr, "settling the full scene: step %lld of %lld (%.0f s)\n",
                     static_cast<long long>(s + 1), static_cast<long long>(steps),
                     last_report - t0);
      }
    }
    scene.simulation().check_stability();
    out.checkpoint = scene.checkpoint();
    AtomicFile file(out.path);
    write_checkpoint(file.file(), out.checkpoint);
    file.commit();
    out.settle_wall_s = omp_get_wtime() - t0;
  }
  // A run from the settled state starts at step 0 (the solve schedule restarts with it).
  out.checkpoint.step = 1;
  out.checkpoint.time_s = 0.0;
  return out;
}

MetricError max_metric_error_percent(const FullSceneSpecs& specs) {
  if (!specs.paper_scene) return {};
  const nlohmann::json& t = specs.timed;
  if (t["dipoles"]["method"] != "mutual") return {};
  const double dt = t["run"]["dt_s"].get<double>();
  const double cutoff = t["dipoles"]["cutoff_diameters"].get<double>();
  const auto interval = t["dipoles"]["update_interval_steps"].get<std::int64_t>();
  const auto held = t["dipoles"]["force_interval_steps"].get<std::int64_t>();
  const auto far = t["dipoles"]["far_update_factor"].get<std::int64_t>();
  const bool implicit = t["run"]["tangential_damping"] == "implicit";
  // The table's studies ran without the far field (against the paper's settings, which leave
  // it out); the rule's bound is against a reference with it.
  const bool far_field = t["dipoles"]["far_field_interval_steps"].get<std::int64_t>() > 0;
  for (const KnownError& k : kKnownErrors) {
    if (!far_field && k.dt_s == dt && k.cutoff_diameters == cutoff &&
        k.update_interval_steps == interval && k.force_interval_steps == held &&
        k.far_update_factor == far && k.implicit_dashpot == implicit &&
        std::isfinite(k.error_percent)) {
      return {k.error_percent, "full-scene study table (against the paper's settings)"};
    }
  }
  if (specs.fidelity_source == "spec /fidelity") {
    // The rule's own bound for its choices (jobs/fidelity.h), calibrated on the small scene:
    // no full-scene study has measured these settings yet.
    FidelityRecord record;
    resolve_fidelity(parse_job_spec(t), &record);
    return {record.predicted_error_percent, "fidelity rule bound (small-scene calibration)"};
  }
  return {};
}

}  // namespace magbrush
