#include "jobs/spec_hash.h"

#include <gtest/gtest.h>

namespace magbrush {
namespace {

using nlohmann::json;

TEST(SpecHash, EqualNumbersWrittenDifferentlyGiveOneDump) {
  // 0.1, 1e-1 and 0.10 parse to the same double, which prints in its shortest form.
  const json a = json::parse(R"({"b": 0.1, "a": {"y": 2.5e-5, "x": -0.0}})");
  const json b = json::parse(R"({"a": {"x": 0.0, "y": 0.000025}, "b": 1e-1})");
  EXPECT_EQ(canonical_dump(a), canonical_dump(b));
  EXPECT_EQ(canonical_dump(a), R"({"a":{"x":0.0,"y":2.5e-05},"b":0.1})");
  EXPECT_EQ(spec_hash(a, "1.0"), spec_hash(b, "1.0"));
}

TEST(SpecHash, DifferentValueOrVersionChangesHash) {
  const json a = json::parse(R"({"run": {"seed": 1}})");
  const json b = json::parse(R"({"run": {"seed": 2}})");
  EXPECT_NE(spec_hash(a, "1.0"), spec_hash(b, "1.0"));
  EXPECT_NE(spec_hash(a, "1.0"), spec_hash(a, "1.1"));
  EXPECT_EQ(spec_hash(a, "1.0").size(), 64u);
}

TEST(SpecHash, KeyIsSha256OfDumpNewlineAndVersion) {
  // The documented key: sha256(canonical_dump + "\nmagbrush " + version); here of {} and "0"
  // (printf '{}\nmagbrush 0' | sha256sum).
  EXPECT_EQ(spec_hash(json::object(), "0"),
            "0ce14dd446fc8d0cc210777f0a89299e44412bbeaf6251dff836cbdaea2fd20d");
}

}  // namespace
}  // namespace magbrush
