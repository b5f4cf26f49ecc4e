// A run asked to shut down (RunExtras::shutdown: the worker's SIGTERM) stops at a step boundary,
// keeps its partial file, and the next run of the same result path resumes it to the result of
// an undisturbed run, bit for bit. In process, real HDF5 files.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>

#include "core/error.h"
#include "io/result_reader.h"
#include "jobs/temp_dir.h"
#include "scene/job_runner.h"

namespace magbrush {
namespace shutdown_test {

namespace fs = std::filesystem;
using nlohmann::json;

// 400 carriers on +-12 deg, 6,000 steps, a checkpoint every 1,000.
json spec() {
  return canonical_job_spec(json{
      {"geometry",
       {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
      {"carriers", {{"count", 400}}},
      {"supply", {{"layer_thickness_m", 1.5e-4}}},
      {"dipoles", {{"cutoff_diameters", 2.5}}},
      {"run",
       {{"duration_s", 3e-4}, {"warmup_s", 1e-4}, {"dt_s", 5e-8}, {"progress_interval_s", 1e-3}}},
      {"outputs",
       {{"snapshot_interval_s", 1e-4},
        {"observables_interval_s", 1e-5},
        {"checkpoint_interval_s", 5e-5},
        {"field_map", {{"enabled", false}}}}}});
}

int partial_files(const fs::path& dir, const std::string& stem) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    n += e.path().filename().string().rfind(stem + ".tmp-", 0) == 0 ? 1 : 0;
  }
  return n;
}

// Runs `out` with a shutdown requested once the run is past `at_fraction`; returns the step of
// the Error(kCancelled) it ends with.
std::int64_t run_until_shutdown(const std::string& out, double at_fraction, double grace_s) {
  std::atomic<bool> shutdown{at_fraction <= 0.0};
  RunExtras extras;
  extras.shutdown = &shutdown;
  extras.shutdown_grace_s = grace_s;
  try {
    run_job_with_extras(
        spec(), out,
        [&](const JobProgress& p) {
          if (p.fraction >= at_fraction) shutdown = true;
          return true;
        },
        extras);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kCancelled) << e.what();
    return e.where().step;
  }
  ADD_FAILURE() << "the run ended without stopping";
  return -1;
}

json results_of(json summary) {
  for (const char* k : {"wall_time_s", "steps_per_s", "resumed_from_step"}) summary.erase(k);
  return summary;
}

TEST(RunShutdown, StopsAtOnceWithoutGraceAndResumesToTheUndisturbedResult) {
  testing::TempDir dir;
  const json undisturbed = run_job(spec(), dir.file("a.h5"), {});
  const std::string out = dir.file("b.h5");
  const std::int64_t stopped_at = run_until_shutdown(out, 0.45, 0.0);
  EXPECT_GE(stopped_at, 2700);  // 45 % of 6,000 steps
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(partial_files(dir.path(), "b.h5"), 1);
  const json resumed = run_job(spec(), out, {});
  // From the last scheduled checkpoint before the stop (every 1,000 steps), not the stop's step.
  const auto from = resumed["resumed_from_step"].get<std::int64_t>();
  EXPECT_EQ(from % 1000, 0) << from;
  EXPECT_GE(from, 2000);
  EXPECT_LE(from, stopped_at);
  EXPECT_EQ(results_of(resumed), results_of(undisturbed));
  ResultReader a(dir.file("a.h5")), b(out);
  EXPECT_EQ(a.file().read_doubles("observables/carriers_in_nip/value"),
            b.file().read_doubles("observables/carriers_in_nip/value"));
  EXPECT_EQ(partial_files(dir.path(), "b.h5"), 0);
}

TEST(RunShutdown, WithGraceRunsOnToTheNextCheckpointAndResumesFromIt) {
  testing::TempDir dir;
  const json undisturbed = run_job(spec(), dir.file("a.h5"), {});
  const std::string out = dir.file("b.h5");
  const std::int64_t stopped_at = run_until_shutdown(out, 0.45, 600.0);
  EXPECT_EQ(stopped_at % 1000, 0) << "stopped at step " << stopped_at << ", not a checkpoint";
  const json resumed = run_job(spec(), out, {});
  EXPECT_EQ(resumed["resumed_from_step"].get<std::int64_t>(), stopped_at);
  EXPECT_EQ(results_of(resumed), results_of(undisturbed));
}

TEST(RunShutdown, BeforeTheFirstCheckpointKeepsNothing) {
  testing::TempDir dir;
  const std::string out = dir.file("b.h5");
  EXPECT_EQ(run_until_shutdown(out, 0.0, 600.0), 0);  // asked before the first step
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(partial_files(dir.path(), "b.h5"), 0);
}

}  // namespace shutdown_test
}  // namespace magbrush
