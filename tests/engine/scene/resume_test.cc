// Resuming an interrupted run: `magbrush run` killed with SIGKILL after a checkpoint, then run
// again on the same spec and output, continues from the checkpoint and writes the same result
// as an uninterrupted run, bit for bit (the real executable, real HDF5 files, a real kill).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "io/result_reader.h"
#include "jobs/temp_dir.h"

namespace magbrush {
namespace resume_test {

namespace fs = std::filesystem;

// 400 carriers on +-12 deg with the electric solve, 6,000 steps, a checkpoint every 1,000.
// `dipoles` patches the dipole section.
nlohmann::json spec(int threads, const nlohmann::json& dipoles = nlohmann::json::object()) {
  nlohmann::json s = {
      {"geometry",
       {{"axial_length_m", 3e-4}, {"sector_start_deg", -12.0}, {"sector_end_deg", 12.0}}},
      {"carriers", {{"count", 400}}},
      {"supply", {{"layer_thickness_m", 1.5e-4}}},
      {"dipoles", {{"cutoff_diameters", 2.5}}},
      {"electric", {{"region_half_height_m", 1e-3}, {"solve_every", 200}}},
      {"run",
       {{"duration_s", 3e-4},
        {"warmup_s", 1e-4},
        {"dt_s", 5e-8},
        {"progress_interval_s", 0.02},
        {"threads", threads}}},
      {"outputs",
       {{"snapshot_interval_s", 1e-4},
        {"observables_interval_s", 1e-5},
        {"checkpoint_interval_s", 5e-5},
        {"field_map", {{"enabled", false}}}}}};
  s["dipoles"].merge_patch(dipoles);
  return s;
}

int run_to_end(const std::string& spec_path, const std::string& out, const std::string& log) {
  const std::string cmd = std::string(MAGBRUSH_BINARY) + " run " + spec_path + " -o " + out +
                          " > " + log + ".json 2> " + log;
  return WEXITSTATUS(std::system(cmd.c_str()));
}

// Simulated time reached according to the last progress line of `log`, 0 before the first.
double reached_s(const std::string& log) {
  std::ifstream in(log);
  std::string line;
  double t = 0.0;
  const std::regex time_re(R"(t = ([0-9.eE+-]+) s)");
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_search(line, m, time_re)) t = std::stod(m[1]);
  }
  return t;
}

void expect_resume_gives_the_same_result(int threads,
                                         const nlohmann::json& dipoles = nlohmann::json::object()) {
  // Other tests share the cores: idle OpenMP threads that spin would starve each other.
  ::setenv("OMP_WAIT_POLICY", "passive", 1);
  testing::TempDir dir;
  const std::string spec_path = dir.file("spec.json");
  std::ofstream(spec_path) << spec(threads, dipoles).dump(1);

  ASSERT_EQ(run_to_end(spec_path, dir.file("a.h5"), dir.file("a.log")), 0);

  // Interrupted: SIGKILL once the run is past 1.6e-4 s (three checkpoints written).
  const std::string out_b = dir.file("b.h5");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string log = dir.file("b1.log");
    std::freopen(log.c_str(), "w", stderr);
    std::freopen("/dev/null", "w", stdout);
    execl(MAGBRUSH_BINARY, MAGBRUSH_BINARY, "run", spec_path.c_str(), "-o", out_b.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (reached_s(dir.file("b1.log")) < 1.6e-4 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it could be killed";
  EXPECT_FALSE(fs::exists(out_b)) << "a killed run must not leave a result that looks valid";
  int partials = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    if (e.path().filename().string().rfind("b.h5.tmp-", 0) == 0) ++partials;
  }
  ASSERT_EQ(partials, 1);

  ASSERT_EQ(run_to_end(spec_path, out_b, dir.file("b2.log")), 0);
  ResultReader a(dir.file("a.h5")), b(out_b);
  const nlohmann::json sa = a.summary(), sb = b.summary();
  EXPECT_EQ(sa["resumed_from_step"], 0);
  EXPECT_GE(sb["resumed_from_step"].get<std::int64_t>(), 3000);  // the third checkpoint or later
  for (const auto& [name, value] : sa.items()) {
    if (name == "wall_time_s" || name == "steps_per_s" || name == "resumed_from_step") continue;
    EXPECT_EQ(value, sb[name]) << name;
  }
  ASSERT_EQ(a.snapshot_count(), b.snapshot_count());
  for (std::int64_t k = 0; k < a.snapshot_count(); ++k) {
    const SnapshotView x = a.snapshot(k), y = b.snapshot(k);
    EXPECT_EQ(x.step, y.step);
    EXPECT_TRUE(x.position_m == y.position_m) << "snapshot " << k;
    EXPECT_TRUE(x.velocity_m_per_s == y.velocity_m_per_s) << "snapshot " << k;
  }
  for (const std::string series : {"carriers_in_nip", "shear_per_contact",
                                   "development_roll_contacts", "development_roll_torque"}) {
    const std::string path = "observables/" + series + "/value";
    ASSERT_TRUE(a.file().contains(path)) << path;
    EXPECT_EQ(a.file().read_doubles(path), b.file().read_doubles(path)) << series;
    EXPECT_EQ(a.file().read_doubles("observables/" + series + "/step"),
              b.file().read_doubles("observables/" + series + "/step"))
        << series;
  }
}

TEST(ResumeSlow, KilledRunResumesFromItsCheckpointToTheSameResult) {
  expect_resume_gives_the_same_result(1);
}

// Two threads: the dipole solver's row partitions follow the neighbour list, which is why
// both runs rebuild every list at the step after a checkpoint.
TEST(ResumeSlow, KilledTwoThreadRunResumesToTheSameResult) {
  expect_resume_gives_the_same_result(2);
}

// The far carriers' held state (moments, far-far forces, their classification) is rebuilt at
// the step after each checkpoint in both runs: beyond +-10.5 deg (a margin of 0.5 deg), moments
// every 2 steps near the nip and every 8 far from it.
TEST(ResumeSlow, KilledRunWithFarDipolesResumesToTheSameResult) {
  expect_resume_gives_the_same_result(
      2, {{"update_interval_steps", 2}, {"far_update_factor", 4}, {"far_margin_deg", 0.5}});
}

// Held dipole forces (issue 11): forces held 3 steps and updated at every moment solve (every
// 4 steps): updates at steps 0, 3, 4, 7, 8, ...; both runs also update them at the step after
// each checkpoint.
TEST(ResumeSlow, KilledRunWithHeldDipoleForcesResumesToTheSameResult) {
  expect_resume_gives_the_same_result(2,
                                      {{"update_interval_steps", 4}, {"force_interval_steps", 3}});
}

}  // namespace resume_test
}  // namespace magbrush
