// Issue 11, "where methods fail", seeded on the small nip scene (400 carriers, +-12 deg, no
// electric solve, a few hundred steps): a time step well beyond the critical-step estimate is
// refused before the run by default (naming /run/dt_s and both steps), and under
// /run/stability_check "monitor" it runs until the stability monitor stops it, leaving only
// RESULT.failed.h5; a diverging fixed-point dipole iteration falls back to Krylov, or stops
// with its error when asked to. Real runs through run_job(), real HDF5 files.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "core/error.h"
#include "io/result_reader.h"
#include "io/result_writer.h"
#include "jobs/job_spec.h"
#include "jobs/temp_dir.h"
#include "scene/job_runner.h"
#include "scene/nip_scene.h"

namespace magbrush {
namespace stability_check_test {

namespace fs = std::filesystem;
using nlohmann::json;

// The small example's scene, cut to 400 carriers and `duration_s`, no electric solve.
json small_scene(double dt_s, const std::string& stability_check, double duration_s = 2e-4) {
  return {{"geometry",
           {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
          {"carriers", {{"count", 400}}},
          {"supply", {{"layer_thickness_m", 1.5e-4}}},
          {"dipoles", {{"cutoff_diameters", 2.5}}},
          {"electric", {{"enabled", false}}},
          {"run",
           {{"duration_s", duration_s},
            {"warmup_s", 0.0},
            {"dt_s", dt_s},
            {"stability_check", stability_check}}},
          {"outputs",
           {{"snapshot_interval_s", 1e-4},
            {"observables_interval_s", 1e-5},
            {"checkpoint_interval_s", 1e-4},
            {"field_map", {{"enabled", false}}}}}};
}

// 2e-6 s: 11 times the estimate (1.81e-7 s); on the 1,200-carrier small scene it blows up
// within the first 5 steps (overlap / radius 0.24) and, checked only every 1000 steps, used to
// finish 1.5 ms with a valid-looking result (docs/accuracy.md).
constexpr double kFarBeyond_s = 2e-6;

// The estimate of the scene, as the engine computes it (no refusal under "monitor").
double critical_step_of(const json& spec) {
  NipScene scene(parse_job_spec(spec));
  return scene.simulation().critical_time_step();
}

TEST(Issue11StabilityCheck, MonitorStopsRunFarBeyondTheLimitAndWritesOnlyTheFailedFile) {
  testing::TempDir dir;
  const std::string out = dir.file("r.h5");
  const json spec = canonical_job_spec(small_scene(kFarBeyond_s, "monitor"));
  try {
    run_job(spec, out, {});
    FAIL() << "a run at " << kFarBeyond_s << " s must not finish";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_TRUE(e.code() == Code::kExcessiveOverlap || e.code() == Code::kEnergyJump ||
                e.code() == Code::kNonFinite || e.code() == Code::kLeftDomain)
        << what;
    EXPECT_GT(e.where().step, 0) << what;
    EXPECT_GE(e.where().particle, 0) << what;
    EXPECT_NE(what.find("estimated critical time step"), std::string::npos) << what;
    EXPECT_NE(what.find("try dt_s"), std::string::npos) << what;
    // Within the first 100 steps: the monitor checks every 1e-5 s / 2e-6 s = 5 steps.
    EXPECT_LE(e.where().step, 100) << what;
  }
  EXPECT_FALSE(fs::exists(out));
  ASSERT_TRUE(fs::exists(ResultWriter::failed_path(out)));
  const ResultReader failed(ResultWriter::failed_path(out));
  EXPECT_EQ(failed.status(), "failed");
  EXPECT_EQ(failed.job_spec()["run"]["stability_check"], "monitor");
  EXPECT_TRUE(failed.summary().empty());
}

TEST(Issue11StabilityCheck, RefuseNamesDtPointerAndBothStepsBeforeTheRun) {
  testing::TempDir dir;
  const std::string out = dir.file("r.h5");
  const double critical_s = critical_step_of(small_scene(kFarBeyond_s, "monitor"));
  ASSERT_GT(critical_s, 1e-7);
  ASSERT_LT(critical_s, 0.5 * kFarBeyond_s);
  try {
    run_job(canonical_job_spec(small_scene(kFarBeyond_s, "refuse")), out, {});
    FAIL() << "dt " << kFarBeyond_s << " s above the estimate " << critical_s
           << " s must be refused";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.code(), Code::kInvalidInput) << what;
    EXPECT_EQ(e.where().pointer, "/run/dt_s") << what;
    EXPECT_EQ(e.where().step, -1) << what;  // before the run
    EXPECT_NE(what.find("dt_s = 2e-06 s"), std::string::npos) << what;
    // The estimate, as printed (4 significant digits).
    const std::regex estimate(R"(critical time step ([0-9.eE+-]+) s)");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(what, m, estimate)) << what;
    EXPECT_NEAR(std::stod(m[1]), critical_s, 1e-3 * critical_s) << what;
    EXPECT_NE(what.find("/run/stability_check"), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(ResultWriter::failed_path(out)));
}

// Just above the estimate and short, the monitor lets the run finish; the result says that it
// ran past the estimate, with the estimate (and the same dt under "refuse" is refused).
TEST(Issue11StabilityCheck, MonitorRecordsTheOverriddenRefusalInTheResult) {
  testing::TempDir dir;
  const std::string out = dir.file("r.h5");
  const json summary = run_job(canonical_job_spec(small_scene(2e-7, "monitor", 2e-5)), out, {});
  ASSERT_TRUE(summary.contains("stability_warning")) << summary.dump();
  const std::string w = summary["stability_warning"];
  EXPECT_NE(w.find("dt_s = 2e-07 s exceeds the estimated critical time step"), std::string::npos)
      << w;
  EXPECT_LT(summary["critical_time_step_s"].get<double>(), 2e-7);
  const ResultReader r(out);
  EXPECT_EQ(r.status(), "complete");
  EXPECT_EQ(r.summary()["stability_warning"], w);
  const json engine = json::parse(r.file().read_string("engine/settings_json"));
  EXPECT_EQ(engine["stability_check"], "monitor");
  EXPECT_EQ(engine["stability_warning"], w);
  // Within the estimate there is no warning.
  const json ok =
      run_job(canonical_job_spec(small_scene(5e-8, "monitor", 5e-6)), dir.file("ok.h5"), {});
  EXPECT_FALSE(ok.contains("stability_warning")) << ok.dump();
}

// Plain fixed-point iteration (damping 1) of the moments at mu_r = 1e4: on the small example's
// scene (1,200 carriers, electric off) it converges on the initial fill and diverges once the
// brush has packed, at step 981 (measured; docs/accuracy.md). What the engine then does is
// /dipoles/on_divergence.
json fixed_point_scene(const std::string& on_divergence) {
  json j = small_scene(5e-8, "refuse", 1e-4);  // 2,000 steps
  j["carriers"]["count"] = 1200;
  j["dipoles"] = {{"cutoff_diameters", 2.5},
                  {"relative_permeability", 1e4},
                  {"solver", "fixed_point"},
                  {"damping", 1.0},
                  {"on_divergence", on_divergence}};
  return j;
}

TEST(Issue11FixedPoint, DivergingIterationFallsBackToKrylovByDefault) {
  NipScene scene(parse_job_spec(fixed_point_scene("krylov")));
  ASSERT_NE(scene.dipoles(), nullptr);
  const DipoleSolveStats& st = scene.dipoles()->stats();
  EXPECT_EQ(st.divergences, 0);
  EXPECT_EQ(st.last_solver, "fixed_point");
  std::int64_t steps = 0;
  for (; steps < 2000 && st.divergences == 0; ++steps) scene.step();
  std::printf("fixed point on the small scene: diverged after %lld steps, then %s\n",
              static_cast<long long>(steps), st.last_solver.c_str());
  ASSERT_EQ(st.divergences, 1) << "the fixed point no longer diverges within 2,000 steps";
  EXPECT_EQ(st.last_solver, "cg");  // the Krylov fallback solved that step
  EXPECT_LE(st.last_residual, 1e-3);
  for (int k = 0; k < 20; ++k) scene.step();
  EXPECT_EQ(st.divergences, 1);  // Krylov from then on: no second detection
  EXPECT_EQ(st.last_solver, "cg");
}

TEST(Issue11FixedPoint, DivergingIterationStopsTheRunWhenAskedTo) {
  testing::TempDir dir;
  const std::string out = dir.file("r.h5");
  try {
    run_job(canonical_job_spec(fixed_point_scene("error")), out, {});
    FAIL() << "the diverging fixed-point iteration must stop the run";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.code(), Code::kDiverged) << what;
    EXPECT_NE(what.find("fixed-point iteration diverged"), std::string::npos) << what;
    EXPECT_NE(what.find("relative residual"), std::string::npos) << what;
    EXPECT_GT(e.where().step, 0) << what;
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::exists(ResultWriter::failed_path(out)));
}

}  // namespace stability_check_test
}  // namespace magbrush
