#include "jobs/spec_hash.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jobs/canonical_spec.h"

namespace magbrush {
namespace spec_hash_test {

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

TEST(SpecHash, ExampleSpecsKeepTheirCacheKeys) {
  // The keys that the results already in caches were stored under (this build's canonical form
  // and hash, computed before the hash moved to libcrypto; pinned at a fixed version string so
  // that a release does not change them): a change of the canonical form or of the hash fails
  // here before it orphans stored results.
  const std::pair<const char*, const char*> pinned[] = {
      {"small.json", "62efbfe7ddc338989310c09941fff7c6147c6854c4d1eab33101cf10905172c1"},
      {"table1-with.json", "4fff8d8c823f17c5f9d6255b2c1b53f0fc23f4abd50e1f4f11525c114ef57359"},
      {"table1-without.json", "eb7e34bd79a22a0178573d5fe0a0c059c85545543cd5b7bf7bcab2a4981d5596"},
      {"angle-p10.json", "fe492bd4eeed42437aa7afda3e1e5d3dffa61037af0ee9c01fd4cefee4309c49"},
      {"coercivity-0.30.json", "d0485ee42ceedbba8b6020ba5e3b552849e1c6857cfa2c3d5083aef51babaeb2"},
  };
  for (const auto& [name, key] : pinned) {
    std::ifstream in(std::filesystem::path(MAGBRUSH_SOURCE_DIR) / "schemas/examples" / name);
    ASSERT_TRUE(in) << name;
    EXPECT_EQ(spec_hash(canonical_job_spec(json::parse(in)), "1.0"), key) << name;
  }
}

}  // namespace spec_hash_test
}  // namespace magbrush
