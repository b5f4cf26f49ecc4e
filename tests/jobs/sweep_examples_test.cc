// The sweep examples in schemas/examples/ expanded with the real job-spec parser
// (canonical_job_spec), and the pointer rewriting of its errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jobs/job_spec.h"
#include "jobs/spec_hash.h"
#include "jobs/sweep.h"

namespace magbrush {
namespace sweep_examples_test {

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

// The paper's studies (schemas/examples/paper/, scripts/validate) through the real parser: each
// sweep expands into valid jobs, and the stand-in scene merged over its base still does; the
// studies at automatic fidelity ask for it.
json merged(json base, const json& over) {
  for (auto it = over.begin(); it != over.end(); ++it) {
    if (it->is_object() && base.contains(it.key()) && base[it.key()].is_object())
      base[it.key()] = merged(base[it.key()], *it);
    else
      base[it.key()] = *it;
  }
  return base;
}

TEST(SweepExamples, EveryPaperStudyExpandsIntoValidJobsAlsoOnTheStandInScene) {
  const json small = load("paper/scene-small.json");
  EXPECT_NO_THROW(canonical_job_spec(small));
  std::size_t n = 0;
  for (const auto& e :
       fs::directory_iterator(fs::path(MAGBRUSH_SOURCE_DIR) / "schemas/examples/paper")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("scene-", 0) == 0) continue;
    if (name.rfind("study-", 0) == 0) continue;  // method studies: study_spec_test.cc
    SCOPED_TRACE(name);
    json sweep = load("paper/" + name);
    ASSERT_TRUE(sweep.contains("description")) << "every study says what it is";
    const auto jobs = expand_sweep(parse_sweep_spec(sweep), canonical_job_spec);
    EXPECT_GE(jobs.size(), 2u);
    const bool reference = name == "table1-reference.json";
    for (const auto& job : jobs)
      EXPECT_EQ(job.spec["fidelity"]["mode"], reference ? "manual" : "auto");
    sweep["base"] = merged(sweep["base"], small);
    EXPECT_EQ(expand_sweep(parse_sweep_spec(sweep), canonical_job_spec).size(), jobs.size());
    ++n;
  }
  EXPECT_GE(n, 8u);
}

TEST(SweepExamples, PaperTable1IsTheTable1ExamplesAtAutomaticFidelity) {
  // table1.json varies table1-with.json's counter magnet: the same jobs as table1-without.json
  // and table1-with.json but for the fidelity.
  const json t1 = load("paper/table1.json");
  json with = load("table1-with.json"), without = load("table1-without.json");
  with["fidelity"] = without["fidelity"] = t1["base"]["fidelity"];
  const auto jobs = expand_sweep(parse_sweep_spec(t1), canonical_job_spec);
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(spec_hash(jobs[0].spec), spec_hash(canonical_job_spec(without)));
  EXPECT_EQ(spec_hash(jobs[1].spec), spec_hash(canonical_job_spec(with)));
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

}  // namespace sweep_examples_test
}  // namespace magbrush
