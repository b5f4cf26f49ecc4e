// `magbrush validate`: the real executable on real files.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "jobs/job_spec.h"

namespace magbrush {
namespace job_spec_cli_test {

namespace fs = std::filesystem;

struct Outcome {
  int status = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// 'text' for the shell (built by append: GCC 12 warns falsely with -Wrestrict on "'" + s + "'").
std::string quoted(const std::string& text) {
  std::string q;
  q.reserve(text.size() + 2);
  q.push_back('\'');
  q.append(text);
  q.push_back('\'');
  return q;
}

class ValidateCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "the magbrush executable is built with the tests";
    dir_ = fs::temp_directory_path() / ("magbrush-validate-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  Outcome run(const std::string& args) {
    const fs::path out = dir_ / "out", err = dir_ / "err";
    const std::string cmd = std::string("'") + MAGBRUSH_BINARY + "' validate " + args + " > '" +
                            out.string() + "' 2> '" + err.string() + "'";
    const int raw = std::system(cmd.c_str());
    return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(out), slurp(err)};
  }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  fs::path dir_;
};

TEST_F(ValidateCommand, ValidSpecPrintsTheCanonicalSpec) {
  const std::string spec = R"({"carriers": {"count": 1e3}, "run": {"dt_s": 2e-8}})";
  const Outcome o = run(quoted(write("ok.json", spec)));
  EXPECT_EQ(o.status, 0) << o.err;
  EXPECT_EQ(nlohmann::json::parse(o.out), canonical_job_spec(nlohmann::json::parse(spec)));
}

TEST_F(ValidateCommand, InvalidSpecExitsWithTwoAndNamesThePointer) {
  const Outcome o = run(quoted(write("bad.json", R"({"geometry": {"gap_m": 4e-5}})")));
  EXPECT_EQ(o.status, 2);
  EXPECT_TRUE(o.out.empty());
  EXPECT_NE(o.err.find("/geometry/gap_m"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("4e-05"), std::string::npos) << o.err;
}

TEST_F(ValidateCommand, MalformedJsonExitsWithTwo) {
  const Outcome o = run(quoted(write("broken.json", R"({"run": {)")));
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.err.find("not valid JSON"), std::string::npos) << o.err;
}

// Issue 11: an auto-fidelity spec prints its canonical form (with the rule's choices) on
// standard output and the "fidelity" block, each choice with its source and reason, on
// standard error; a manual spec prints no such block.
TEST_F(ValidateCommand, AutoFidelitySpecPrintsTheChoicesAndWhy) {
  const std::string spec =
      R"({"run": {"dt_s": 1e-8}, "fidelity": {"mode": "auto", "tolerance_percent": 5}})";
  const Outcome o = run(quoted(write("auto.json", spec)));
  EXPECT_EQ(o.status, 0) << o.err;
  const nlohmann::json canonical = nlohmann::json::parse(o.out);
  EXPECT_EQ(canonical, canonical_job_spec(nlohmann::json::parse(spec)));
  EXPECT_EQ(canonical["fidelity"]["given"], nlohmann::json({"/run/dt_s"}));
  for (const char* line :
       {"fidelity: auto (rule version", "tolerance 5 %", "/run/dt_s = 1e-08 (given)",
        "/dipoles/cutoff_diameters = 2.5 (rule)", "/dipoles/update_interval_steps = 39 (rule)",
        "/dipoles/force_interval_steps = 39 (rule)", "/run/tangential_damping = 1 (rule)",
        "/electric/enabled = 0 (rule): no electric metric", "contact critical time step"}) {
    EXPECT_NE(o.err.find(line), std::string::npos) << line << "\n" << o.err;
  }
  const Outcome manual = run(quoted(write("manual.json", R"({"run": {"dt_s": 1e-8}})")));
  EXPECT_EQ(manual.status, 0);
  EXPECT_EQ(manual.err.find("fidelity"), std::string::npos) << manual.err;
}

TEST_F(ValidateCommand, SchemaFlagPrintsTheGeneratedSchema) {
  const Outcome o = run("--schema");
  EXPECT_EQ(o.status, 0);
  EXPECT_EQ(nlohmann::json::parse(o.out), job_spec_schema());
}

}  // namespace job_spec_cli_test
}  // namespace magbrush
