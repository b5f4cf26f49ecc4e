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
namespace {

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

TEST_F(ValidateCommand, SchemaFlagPrintsTheGeneratedSchema) {
  const Outcome o = run("--schema");
  EXPECT_EQ(o.status, 0);
  EXPECT_EQ(nlohmann::json::parse(o.out), job_spec_schema());
}

}  // namespace
}  // namespace magbrush
