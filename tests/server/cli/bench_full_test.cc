// `magbrush bench full` end to end on a tiny patched scene: the real executable, a real cache
// directory. Checks what the JSON line holds and that the settled state is cached; never a time.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jobs/temp_dir.h"

namespace magbrush {
namespace bench_full_test {

namespace fs = std::filesystem;

using testing::TempDir;

// Runs `magbrush bench full ARGS`; returns its exit status and its stdout in *out.
int bench_full(const std::string& args, const fs::path& dir, std::string* out) {
  const std::string cmd = std::string(MAGBRUSH_BINARY) + " bench full " + args + " >" +
                          (dir / "out").string() + " 2>" + (dir / "err").string();
  const int status = std::system(cmd.c_str());
  std::ifstream in(dir / "out");
  std::stringstream s;
  s << in.rdbuf();
  *out = s.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// 150 carriers in a +-12 deg sector: a settle of 20 steps and 3 timed steps take seconds.
nlohmann::json tiny_patch() {
  return {{"geometry",
           {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
          {"carriers", {{"count", 150}}},
          {"supply", {{"layer_thickness_m", 1.5e-4}}},
          {"dipoles", {{"cutoff_diameters", 2.0}}},
          {"electric", {{"region_half_height_m", 0.002}, {"grid_spacing_m", 4e-5}}},
          {"outputs", {{"field_map", {{"spacing_m", 4e-4}}}}}};
}

TEST(BenchFull, PrintsOneJsonLineWithTheProjectionAndCachesTheSettledState) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "build the magbrush executable first";
  TempDir t;
  std::ofstream(t.path() / "tiny.json") << tiny_patch().dump();
  const std::string args = "--steps 3 --warmup 1 --settle-s 2e-6 --spec " +
                           (t.path() / "tiny.json").string() + " --cache-dir " +
                           (t.path() / "cache").string();
  std::string out;
  ASSERT_EQ(bench_full(args, t.path(), &out), 0) << out;
  const nlohmann::json first = nlohmann::json::parse(out);
  for (const char* key :
       {"ns_per_particle_step", "time_step_s", "particles", "threads", "projected_wall_s",
        "max_metric_error_percent", "output_s_per_simulated_s", "commit", "machine"}) {
    EXPECT_TRUE(first.contains(key)) << key;
  }
  EXPECT_EQ(first["particles"], 150);
  EXPECT_EQ(first["threads"], 1);
  EXPECT_EQ(first["time_step_s"], 1e-8);  // the reference: the paper's step
  EXPECT_GT(first["ns_per_particle_step"].get<double>(), 0.0);
  // The projection covers the paper's 5e6 steps, so it exceeds the timed steps' own time.
  EXPECT_EQ(first["projected_steps"], 5000000);
  EXPECT_GT(first["projected_wall_s"].get<double>(),
            5e6 * first["ms_per_step"].get<double>() * 1e-3);
  // A patched scene is not the one of the error table: no figure rather than a made-up one.
  EXPECT_TRUE(first["max_metric_error_percent"].is_null());
  EXPECT_FALSE(first["settle_from_cache"].get<bool>());
  EXPECT_TRUE(fs::exists(first["settled_state"].get<std::string>()));
  EXPECT_FALSE(first.contains("ms_per_step_by_phase"));  // --phases is off by default
  // The executable runs under a wait policy of its choice when the environment sets none.
  if (!std::getenv("MAGBRUSH_KEEP_OMP_WAIT")) {
    EXPECT_TRUE(!first["OMP_WAIT_POLICY"].is_null() || !first["GOMP_SPINCOUNT"].is_null());
  }

  // The second run reads the settled state from the cache, whatever the fidelity.
  ASSERT_EQ(bench_full(args + " --fidelity auto --phases", t.path(), &out), 0) << out;
  const nlohmann::json second = nlohmann::json::parse(out);
  EXPECT_TRUE(second["settle_from_cache"].get<bool>());
  EXPECT_EQ(second["settled_state"], first["settled_state"]);
  EXPECT_EQ(second["fidelity"], "auto");
  EXPECT_NE(second["fidelity_source"], "reference");
  // The phases and the rest ("other") add up to the step's time.
  const nlohmann::json& phases = second["ms_per_step_by_phase"];
  double sum = 0.0;
  for (const auto& [name, ms] : phases.items()) sum += ms.get<double>();
  EXPECT_NEAR(sum, second["ms_per_step"].get<double>(), 1e-9 * sum);  // rounding of the sum
  EXPECT_GT(phases["dipole_forces"].get<double>(), 0.0);
  EXPECT_GT(phases["contact_pass"].get<double>(), 0.0);
  EXPECT_GT(phases["integrate"].get<double>(), 0.0);
}

TEST(BenchFull, BadFidelityIsRefused) {
  TempDir t;
  std::string out;
  EXPECT_NE(bench_full("--fidelity fast --cache-dir " + t.path().string(), t.path(), &out), 0);
}

}  // namespace bench_full_test
}  // namespace magbrush
