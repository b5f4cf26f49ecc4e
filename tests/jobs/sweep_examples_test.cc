// The sweep examples in schemas/examples/ expanded with the real job-spec parser
// (canonical_job_spec), and the pointer rewriting of its errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jobs/job_spec.h"
#include "jobs/spec_hash.h"
#include "jobs/sweep.h"

namespace magbrush {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

json load(const std::string& name) {
  std::ifstream in(fs::path(MAGBRUSH_SOURCE_DIR) / "schemas/examples" / name);
  return json::parse(in);
}

TEST(SweepExamples, EverySweepExampleExpandsIntoValidJobs) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(MAGBRUSH_SOURCE_DIR) / "schemas/examples")) {
    const std::string name = e.path().filename().string();
    if (name.size() < 11 || name.substr(name.size() - 11) != "-sweep.json") continue;
    const auto jobs = expand_sweep(parse_sweep_spec(load(name)), canonical_job_spec);
    EXPECT_GE(jobs.size(), 2u) << name;
    ++n;
  }
  EXPECT_GE(n, 3u);
}

TEST(SweepExamples, SweepBasesAreTheExampleJobSpecsTheyVary) {
  // Kept identical so that an edit of the job examples reaches the sweeps (demo, paper series).
  EXPECT_EQ(load("small-sweep.json")["base"], load("small.json"));
  EXPECT_EQ(load("angle-sweep.json")["base"], load("table1-with.json"));
  EXPECT_EQ(load("coercivity-sweep.json")["base"], load("table1-with.json"));
}

TEST(SweepExamples, AngleSweepMatchesThePerPointExampleSpecs) {
  // The range -10..10 by 5 gives the same canonical specs (and hashes) as angle-*.json.
  const auto jobs = expand_sweep(parse_sweep_spec(load("angle-sweep.json")), canonical_job_spec);
  const char* names[] = {"angle-m10.json", "angle-m05.json", "angle-0.json", "angle-p05.json",
                         "angle-p10.json"};
  ASSERT_EQ(jobs.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(spec_hash(jobs[i].spec), spec_hash(canonical_job_spec(load(names[i])))) << names[i];
  }
}

TEST(SweepExamples, CoercivitySweepMatchesThePerPointExampleSpecs) {
  const auto jobs =
      expand_sweep(parse_sweep_spec(load("coercivity-sweep.json")), canonical_job_spec);
  const char* names[] = {"coercivity-0.15.json", "coercivity-0.30.json", "coercivity-0.45.json",
                         "coercivity-0.62.json", "coercivity-0.78.json"};
  ASSERT_EQ(jobs.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(spec_hash(jobs[i].spec), spec_hash(canonical_job_spec(load(names[i])))) << names[i];
  }
}

TEST(SweepExamples, OutOfRangeAxisValueIsReportedAtTheAxisValue) {
  json sweep = load("small-sweep.json");
  sweep["axes"][1]["values"][2] = 1e6;  // an angle no magnet roll has
  try {
    expand_sweep(parse_sweep_spec(sweep), canonical_job_spec);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().pointer, "/axes/1/values/2") << e.what();
  }
}

TEST(SweepExamples, UnknownBaseFieldIsReportedUnderBase) {
  json sweep = load("small-sweep.json");
  sweep["base"]["run"]["colour"] = "red";
  try {
    expand_sweep(parse_sweep_spec(sweep), canonical_job_spec);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().pointer, "/base/run/colour") << e.what();
  }
}

TEST(SweepExamples, NumbersWrittenDifferentlyGiveTheSameJobHash) {
  json a = load("small.json"), b = load("small.json");
  a["run"]["duration_s"] = 0.003;
  b["run"]["duration_s"] = json::parse("3e-3");
  EXPECT_EQ(spec_hash(canonical_job_spec(a)), spec_hash(canonical_job_spec(b)));
  b["run"]["duration_s"] = 0.004;
  EXPECT_NE(spec_hash(canonical_job_spec(a)), spec_hash(canonical_job_spec(b)));
}

}  // namespace
}  // namespace magbrush
