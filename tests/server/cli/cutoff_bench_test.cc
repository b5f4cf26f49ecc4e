// `magbrush bench cutoff` end to end: a real run of the small scene, then the real executable
// compares the dipole cutoff against every pair on the run's last state. Checks what the JSON
// line holds and how the errors order, never a time.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <string>
#include <vector>

#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/process.h"

namespace magbrush {
namespace cutoff_bench_test {

using nlohmann::json;
using testing::file_text;
using testing::TempDir;

// Runs the executable with `args`; returns the exit status and stdout (stderr to err_file).
std::pair<int, std::string> run(std::vector<std::string> args, const std::string& err_file) {
  args.insert(args.begin(), MAGBRUSH_BINARY);
  return testing::run_to_end(args, {}, err_file, 600.0);
}

TEST(CutoffBench, ComparesCutoffsWithEveryPairOnTheRunsLastState) {
  TempDir dir;
  json spec = testing::load_example("small.json");
  spec["run"]["warmup_s"] = 1e-4;
  spec["run"]["duration_s"] = 2e-4;
  const std::string spec_path = dir.file("tiny.json");
  std::ofstream(spec_path) << spec.dump();
  const std::string result = dir.file("r.h5");
  const std::string err = dir.file("stderr.txt");
  ASSERT_EQ(run({"run", spec_path, "-o", result, "--threads", "1"}, err).first, 0)
      << file_text(err);

  const auto [status, out] = run({"bench", "cutoff", result, "--cutoffs", "2,100"}, err);
  ASSERT_EQ(status, 0) << file_text(err);
  const json line = json::parse(out);
  EXPECT_EQ(line["bench"], "cutoff");
  EXPECT_EQ(line["particles"], spec["carriers"]["count"]);
  EXPECT_GT(line["carriers_in_nip"].get<int>(), 0);
  EXPECT_EQ(line["axial_period_m"], spec["geometry"]["axial_length_m"]);
  EXPECT_LT(line["reference"]["residual"].get<double>(), 1e-6);
  ASSERT_EQ(line["cutoffs"].size(), 2u);
  const json& narrow = line["cutoffs"][0];
  const json& wide = line["cutoffs"][1];
  EXPECT_EQ(narrow["cutoff_diameters"], 2.0);
  // 100 diameters (5 mm) holds the whole +-12 deg sector (4.2 mm of arc) and the images within
  // 17 periods: what is left out is the images beyond, a few 1e-3 at most (docs/accuracy.md).
  EXPECT_LT(wide["moment_error_nip"].get<double>(), 0.01);
  EXPECT_GT(narrow["moment_error_nip"].get<double>(),
            10.0 * wide["moment_error_nip"].get<double>());
  EXPECT_GT(narrow["force_error_nip"].get<double>(), wide["force_error_nip"].get<double>());
  for (const char* key :
       {"mean_moment_nip_percent", "tip_load_percent", "sleeve_pull_percent",
        "left_out_field_along_applied_nip_percent", "coupled_pairs_per_carrier"}) {
    EXPECT_TRUE(narrow.contains(key)) << key;
  }
  // The brush on the sleeve is a sheet magnetised across itself: the carriers beyond the cutoff
  // oppose the applied field in the nip, and a cutoff that leaves them out overestimates the
  // nip's moments.
  EXPECT_LT(narrow["left_out_field_along_applied_nip_percent"].get<double>(), 0.0);
  EXPECT_GT(narrow["mean_moment_nip_percent"].get<double>(), 0.0);

  // The far field as a map over the cross-section (cells of 2 diameters, averaged along z),
  // self-consistent after a few updates: the nip's moments much nearer every pair's than with
  // the cutoff alone (docs/accuracy.md: 0.047 against 0.46 on the small scene after 1 ms).
  const auto [map_status, map_out] =
      run({"bench", "cutoff", result, "--cutoffs", "2.5", "--far-map", "2"}, err);
  ASSERT_EQ(map_status, 0) << file_text(err);
  const json map = json::parse(map_out)["far_map"];
  // 2 with the reference's far field, the cutoff alone, 8 updates from the exact far field and
  // 8 from the fast one (far_field.h).
  ASSERT_EQ(map["rows"].size(), 19u);
  const double cutoff_only = map["rows"][2]["moment_error_nip"].get<double>();
  EXPECT_EQ(map["rows"][2]["what"], "cutoff only");
  EXPECT_LT(map["rows"][10]["moment_error_nip"].get<double>(), cutoff_only / 3.0);
  EXPECT_LT(map["rows"][18]["moment_error_nip"].get<double>(), cutoff_only / 3.0);
  EXPECT_LT(map["rows"][0]["moment_error_nip"].get<double>(), 1e-5);  // exact far field
  EXPECT_LT(map["fast_far_field_error_nip"].get<double>(), 0.01);

  // A file that is not a result: a clear error, no JSON line.
  const std::string not_result = dir.file("not-a-result.h5");
  std::ofstream(not_result) << "not hdf5";
  const auto [bad_status, bad_out] = run({"bench", "cutoff", not_result}, err);
  EXPECT_NE(bad_status, 0);
  EXPECT_TRUE(bad_out.empty()) << bad_out;
}

}  // namespace cutoff_bench_test
}  // namespace magbrush
