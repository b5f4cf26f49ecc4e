// The sweep corpus (tests/jobs/sweep_corpus/) through the C++ parser. The same files go
// through schemas/sweep.schema.json with ajv in tests/jobs/schema_check.mjs (scripts/test), so
// the parser and the schema agree: valid/ both accept; invalid/ both refuse (here at the JSON
// pointer listed in expected_pointers.json); parser_only/ holds rules a JSON Schema cannot
// state, which the schema accepts and the parser refuses.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jobs/sweep.h"

namespace magbrush {
namespace sweep_corpus_test {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(MAGBRUSH_SOURCE_DIR) / "tests/jobs/sweep_corpus";

json load(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

std::vector<fs::path> files(const std::string& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(kCorpus / dir)) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(SweepCorpus, ValidSpecsParse) {
  const auto valid = files("valid");
  ASSERT_GE(valid.size(), 4u);
  for (const auto& p : valid) {
    EXPECT_NO_THROW(parse_sweep_spec(load(p))) << p;
  }
}

TEST(SweepCorpus, InvalidSpecsAreRefusedAtTheExpectedPointer) {
  const json expected = load(kCorpus / "expected_pointers.json");
  std::size_t checked = 0;
  for (const std::string dir : {"invalid", "parser_only"}) {
    for (const auto& p : files(dir)) {
      const std::string key = dir + "/" + p.filename().string();
      ASSERT_TRUE(expected.contains(key)) << key << " has no expected pointer";
      try {
        parse_sweep_spec(load(p));
        ADD_FAILURE() << key << " was accepted";
      } catch (const Error& e) {
        EXPECT_EQ(e.where().pointer, expected[key].get<std::string>()) << key << ": " << e.what();
        EXPECT_EQ(e.code(), Code::kInvalidInput);
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, expected.size());
}

}  // namespace sweep_corpus_test
}  // namespace magbrush
