#include "jobs/job_spec.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"

namespace magbrush {
namespace job_spec_test {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kSource = MAGBRUSH_SOURCE_DIR;

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json read_json(const fs::path& p) { return json::parse(read_text(p)); }

std::vector<fs::path> json_files(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".json") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The pointer of the error parse_job_spec throws, or "<accepted>".
std::string error_pointer(const json& spec, std::string* message = nullptr) {
  try {
    parse_job_spec(spec);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput) << e.what();
    if (message != nullptr) *message = e.message();
    return e.where().pointer;
  }
  return "<accepted>";
}

TEST(JobSpec, EmptySpecGivesThePapersSetup) {
  const JobSpec s = parse_job_spec(json::object());
  EXPECT_EQ(s.geometry.magnet_roll_diameter_m, 0.020);
  EXPECT_EQ(s.geometry.development_roll_diameter_m, 0.016);
  EXPECT_EQ(s.geometry.gap_m, 3e-4);
  EXPECT_EQ(s.geometry.axial_length_m, 5e-4);
  EXPECT_EQ(s.motion.magnet_sleeve_speed_m_per_s, 0.24);
  EXPECT_EQ(s.motion.development_roll_speed_m_per_s, 0.15);
  EXPECT_TRUE(s.motion.counter_rotating);
  EXPECT_EQ(s.carriers.count, 10000);
  EXPECT_EQ(s.carriers.diameter_m, 5e-5);
  EXPECT_EQ(s.carriers.friction_coefficient, 0.58);
  EXPECT_EQ(s.dipoles.relative_permeability, 1e4);
  EXPECT_EQ(s.carriers.hamaker_J, 7.9e-20);
  EXPECT_EQ(s.carriers.relative_permittivity, 15.0);
  EXPECT_EQ(s.electric.offset_V, 300.0);
  EXPECT_EQ(s.electric.amplitude_V, 1000.0);  // 2000 V peak to peak
  EXPECT_EQ(s.run.dt_s, 1e-8);
  EXPECT_EQ(s.run.total_steps(), 5000000);  // the paper's 5e6 steps
  EXPECT_EQ(s.magnets.magnet_roll.poles.size(), 7u);
  EXPECT_EQ(s.magnets.counter_magnet.coercivity_ratio, 0.45);
  const RollGeometry g = s.geometry.roll_geometry();
  EXPECT_EQ(g.magnet_roll_radius_m, 0.010);
  EXPECT_EQ(g.development_roll_radius_m, 0.008);
}

TEST(JobSpec, CanonicalFormIsIdempotentAndRoundTrips) {
  for (const auto& p : json_files(kSource / "tests/jobs/spec_corpus/valid")) {
    SCOPED_TRACE(p.string());
    const json c = canonical_job_spec(read_json(p));
    EXPECT_EQ(canonical_job_spec(c), c);
    EXPECT_EQ(to_json(parse_job_spec(c)), c);
  }
}

TEST(JobSpec, RealFieldsAreStoredAsDoublesSoEqualSpecsGiveEqualText) {
  const json a = canonical_job_spec(json::parse(R"({"geometry": {"sector_start_deg": -30},
      "electric": {"offset_V": 300}, "outputs": {"snapshot_interval_s": 0.001}})"));
  const json b = canonical_job_spec(json::parse(R"({"geometry": {"sector_start_deg": -30.0},
      "electric": {"offset_V": 3e2}, "outputs": {"snapshot_interval_s": 1e-3}})"));
  EXPECT_TRUE(a["geometry"]["sector_start_deg"].is_number_float());
  EXPECT_TRUE(a["electric"]["offset_V"].is_number_float());
  EXPECT_EQ(a.dump(), b.dump());
  EXPECT_EQ(a.dump(), canonical_job_spec(json::object()).dump());  // all were the defaults
}

TEST(JobSpec, IntegerFieldsAcceptIntegralNumbersAndStayIntegers) {
  const json c = canonical_job_spec(json::parse(R"({"carriers": {"count": 1e3}})"));
  EXPECT_TRUE(c["carriers"]["count"].is_number_integer());
  EXPECT_EQ(c["carriers"]["count"], 1000);
  EXPECT_EQ(error_pointer(json::parse(R"({"carriers": {"count": 1000.5}})")), "/carriers/count");
  EXPECT_EQ(error_pointer(json::parse(R"({"run": {"seed": 9007199254740992}})")), "/run/seed");
}

TEST(JobSpec, ErrorNamesPointerValueAndRange) {
  std::string msg;
  EXPECT_EQ(error_pointer(json::parse(R"({"geometry": {"gap_m": -0.001}})"), &msg),
            "/geometry/gap_m");
  EXPECT_NE(msg.find("-0.001"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(0, 0.01]"), std::string::npos) << msg;
  EXPECT_EQ(error_pointer(json::parse(R"({"run": {"threads": 0}})"), &msg), "/run/threads");
  EXPECT_NE(msg.find("[1, 1024]"), std::string::npos) << msg;
  EXPECT_EQ(error_pointer(json::parse(R"({"dipoles": {"method": "full"}})"), &msg),
            "/dipoles/method");
  EXPECT_NE(msg.find("\"external\", \"mutual\""), std::string::npos) << msg;
}

TEST(JobSpec, UnknownKeyMessageListsTheAllowedKeys) {
  std::string msg;
  EXPECT_EQ(error_pointer(json::parse(R"({"motion": {"sleeve_speed": 1}})"), &msg),
            "/motion/sleeve_speed");
  EXPECT_NE(msg.find("magnet_sleeve_speed_m_per_s"), std::string::npos) << msg;
}

TEST(JobSpec, GapSmallerThanCarrierNamesBothValues) {
  std::string msg;
  EXPECT_EQ(error_pointer(json::parse(R"({"geometry": {"gap_m": 4e-5}})"), &msg),
            "/geometry/gap_m");
  EXPECT_NE(msg.find("4e-05"), std::string::npos) << msg;
  EXPECT_NE(msg.find("5e-05"), std::string::npos) << msg;
}

TEST(JobSpec, LognormalLargestDiameterIsTheTruncationPoint) {
  // d_max = d50 * sigma_g^k = 30 um * 1.5^2 = 67.5 um.
  const JobSpec s = parse_job_spec(json::parse(R"({"carriers": {"diameter_m": 3e-5,
      "diameter_geometric_std": 1.5, "diameter_truncation_sigmas": 2}})"));
  EXPECT_NEAR(s.carriers.max_diameter_m(), 6.75e-5, 1e-18);
  EXPECT_EQ(parse_job_spec(json::object()).carriers.max_diameter_m(), 5e-5);
}

TEST(JobSpec, EnumsParseToTheirValues) {
  const JobSpec s = parse_job_spec(
      json::parse(R"({"dipoles": {"method": "external", "solver": "fixed_point"}})"));
  EXPECT_EQ(s.dipoles.method, DipoleMethod::kExternal);
  EXPECT_EQ(s.dipoles.solver, DipoleSolver::kFixedPoint);
}

TEST(JobSpecCorpus, ValidSpecsAreAccepted) {
  const auto files = json_files(kSource / "tests/jobs/spec_corpus/valid");
  EXPECT_GE(files.size(), 10u);
  for (const auto& p : files) {
    SCOPED_TRACE(p.string());
    EXPECT_EQ(error_pointer(read_json(p)), "<accepted>");
  }
}

TEST(JobSpecCorpus, InvalidSpecsAreRefusedAtTheirPointer) {
  const auto files = json_files(kSource / "tests/jobs/spec_corpus/invalid");
  EXPECT_GE(files.size(), 40u);
  for (const auto& p : files) {
    SCOPED_TRACE(p.string());
    const json w = read_json(p);
    ASSERT_TRUE(w.contains("pointer") && w.contains("spec") && w.contains("schema_rejects"));
    std::string msg;
    EXPECT_EQ(error_pointer(w["spec"], &msg), w["pointer"].get<std::string>());
    EXPECT_FALSE(msg.empty());
  }
}

// ---- agreement of the schema, the C++ defaults and the docs ----------------------------------

TEST(JobSpecSchema, RepositorySchemaFileIsTheGeneratedSchema) {
  // Regenerate with: magbrush validate --schema > schemas/job.schema.json
  EXPECT_EQ(read_json(kSource / "schemas/job.schema.json"), job_spec_schema());
}

TEST(JobSpecSchema, DocsHoldTheGeneratedFieldReference) {
  // Regenerate the block with: magbrush validate --reference
  const std::string doc = read_text(kSource / "docs/spec.md");
  const std::string begin = "<!-- BEGIN FIELDS -->\n", end = "<!-- END FIELDS -->";
  const auto b = doc.find(begin), e = doc.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), job_spec_reference_markdown());
}

// Leaves of the schema: pointer -> property schema ("/poles/-" for array items).
void schema_leaves(const json& s, const std::string& ptr, std::map<std::string, json>& out) {
  if (s.value("type", "") == "object") {
    for (const auto& [k, v] : s["properties"].items()) schema_leaves(v, ptr + "/" + k, out);
  } else if (s.value("type", "") == "array") {
    schema_leaves(s["items"], ptr + "/0", out);
  } else {
    out[ptr] = s;
  }
}

void value_leaves(const json& v, const std::string& ptr, std::map<std::string, json>& out) {
  if (v.is_object()) {
    for (const auto& [k, x] : v.items()) value_leaves(x, ptr + "/" + k, out);
  } else if (v.is_array()) {
    if (!v.empty()) value_leaves(v[0], ptr + "/0", out);
  } else {
    out[ptr] = v;
  }
}

TEST(JobSpecSchema, EverySchemaPropertyIsACanonicalKeyWithTheSameDefault) {
  std::map<std::string, json> schema, defaults;
  schema_leaves(job_spec_schema(), "", schema);
  value_leaves(canonical_job_spec(json::object()), "", defaults);
  ASSERT_GT(defaults.size(), 80u);
  for (const auto& [ptr, v] : defaults) {
    SCOPED_TRACE(ptr);
    ASSERT_TRUE(schema.count(ptr)) << "canonical key missing from the schema";
    const json& s = schema[ptr];
    // A pole given in a spec takes PoleConfig's defaults; the default poles differ (N2 is
    // narrower), so array items are compared by type only.
    const bool array_item = ptr.find("/poles/0/") != std::string::npos;
    if (s.contains("default") && !array_item) {
      EXPECT_EQ(s["default"], v);
    }
    if (v.is_number_float()) {
      EXPECT_EQ(s["type"], "number");
    }
    if (v.is_number_integer()) {
      EXPECT_EQ(s["type"], "integer");
    }
    if (v.is_boolean()) {
      EXPECT_EQ(s["type"], "boolean");
    }
    if (v.is_string()) {
      EXPECT_EQ(s["type"], "string");
    }
  }
  const json canonical = canonical_job_spec(json::object());
  for (const auto& [ptr, s] : schema) {
    // Items of an array whose default is empty (/fidelity/given) have no default to compare.
    const json::json_pointer p(ptr);
    if (p.back() == "0" && canonical.contains(p.parent_pointer()) &&
        canonical.at(p.parent_pointer()) == json::array()) {
      continue;
    }
    EXPECT_TRUE(defaults.count(ptr)) << ptr << " is in the schema but not in the C++ defaults";
  }
}

// A spec that sets `ptr` to `value` (pole fields go into a one-pole roll).
json spec_with(const std::string& ptr, const json& value) {
  json spec = json::object();
  if (ptr.rfind("/magnets/magnet_roll/poles/0/", 0) == 0) {
    spec["magnets"]["magnet_roll"]["poles"] =
        json::array({{{"name", "N2"}, {"angle_deg", 0.0}, {"polarity", "N"}}});
  }
  spec[json::json_pointer(ptr)] = value;
  return spec;
}

TEST(JobSpecSchema, ParserRefusesEveryValueTheSchemaRefuses) {
  // For every leaf: a value of the wrong type, and values just past each schema bound or
  // outside its enum, must be refused by the parser with that leaf's pointer.
  std::map<std::string, json> schema;
  schema_leaves(job_spec_schema(), "", schema);
  int checked = 0;
  for (const auto& [ptr, s] : schema) {
    SCOPED_TRACE(ptr);
    const std::string type = s["type"];
    std::vector<json> bad;
    bad.push_back(type == "string" ? json(1.0) : json("text"));
    if (type != "boolean") bad.push_back(json(nullptr));
    if (type == "number") {
      const double inf = std::numeric_limits<double>::infinity();
      if (s.contains("minimum")) bad.push_back(std::nextafter(s["minimum"].get<double>(), -inf));
      if (s.contains("maximum")) bad.push_back(std::nextafter(s["maximum"].get<double>(), inf));
      if (s.contains("exclusiveMinimum")) bad.push_back(s["exclusiveMinimum"].get<double>());
      if (s.contains("exclusiveMaximum")) bad.push_back(s["exclusiveMaximum"].get<double>());
    }
    if (type == "integer") {
      bad.push_back(0.5);
      if (s.contains("minimum")) bad.push_back(s["minimum"].get<std::int64_t>() - 1);
      if (s.contains("maximum")) bad.push_back(s["maximum"].get<std::int64_t>() + 1);
    }
    if (s.contains("enum")) bad.push_back("not-a-choice");
    for (const json& v : bad) {
      SCOPED_TRACE(v.dump());
      EXPECT_EQ(error_pointer(spec_with(ptr, v)), ptr);
      ++checked;
    }
  }
  EXPECT_GT(checked, 250);
}

TEST(JobSpecSchema, SchemaUsesOnlyDraft2020Keywords) {
  // ajv in strict mode refuses unknown keywords; keep to the standard vocabulary.
  const std::set<std::string> allowed = {"$schema",
                                         "$id",
                                         "title",
                                         "description",
                                         "type",
                                         "properties",
                                         "additionalProperties",
                                         "required",
                                         "items",
                                         "minItems",
                                         "uniqueItems",
                                         "minimum",
                                         "maximum",
                                         "exclusiveMinimum",
                                         "exclusiveMaximum",
                                         "enum",
                                         "default",
                                         "minLength",
                                         "pattern"};
  std::function<void(const json&, const std::string&)> walk = [&](const json& s,
                                                                  const std::string& ptr) {
    for (const auto& [k, v] : s.items()) {
      EXPECT_TRUE(allowed.count(k)) << k << " at " << ptr;
      if (k == "properties") {
        for (const auto& [name, sub] : v.items()) walk(sub, ptr + "/" + name);
      } else if (k == "items") {
        walk(v, ptr + "/items");
      }
    }
  };
  walk(job_spec_schema(), "");
}

TEST(JobSpecExamples, EveryExampleIsValid) {
  const auto files = json_files(kSource / "schemas/examples");
  int n = 0;
  for (const auto& p : files) {
    if (p.filename().string().find("-sweep.json") != std::string::npos) continue;
    if (p.filename().string().rfind("study-", 0) == 0) continue;  // study_spec_test.cc
    SCOPED_TRACE(p.string());
    EXPECT_EQ(error_pointer(read_json(p)), "<accepted>");
    ++n;
  }
  EXPECT_GE(n, 13);  // two Table I specs, 5 angles, 5 ratios, small
}

TEST(JobSpecExamples, PaperSeriesVaryOnlyTheirParameter) {
  const fs::path dir = kSource / "schemas/examples";
  const json with = canonical_job_spec(read_json(dir / "table1-with.json"));
  const json without = canonical_job_spec(read_json(dir / "table1-without.json"));
  EXPECT_TRUE(with["magnets"]["counter_magnet"]["installed"].get<bool>());
  EXPECT_FALSE(without["magnets"]["counter_magnet"]["installed"].get<bool>());
  EXPECT_EQ(with["magnets"]["counter_magnet"]["coercivity_ratio"], 0.45);
  EXPECT_EQ(with["magnets"]["counter_magnet"]["angle_deg"], 0.0);
  const std::pair<const char*, double> angles[] = {
      {"angle-m10", -10}, {"angle-m05", -5}, {"angle-0", 0}, {"angle-p05", 5}, {"angle-p10", 10}};
  for (const auto& [name, deg] : angles) {
    SCOPED_TRACE(name);
    json c = canonical_job_spec(read_json(dir / (std::string(name) + ".json")));
    EXPECT_EQ(c["magnets"]["counter_magnet"]["angle_deg"], deg);
    c["magnets"]["counter_magnet"]["angle_deg"] = 0.0;
    EXPECT_EQ(c, with);
  }
  const std::pair<const char*, double> ratios[] = {{"coercivity-0.15", 0.15},
                                                   {"coercivity-0.30", 0.30},
                                                   {"coercivity-0.45", 0.45},
                                                   {"coercivity-0.62", 0.62},
                                                   {"coercivity-0.78", 0.78}};
  for (const auto& [name, ratio] : ratios) {
    SCOPED_TRACE(name);
    json c = canonical_job_spec(read_json(dir / (std::string(name) + ".json")));
    EXPECT_EQ(c["magnets"]["counter_magnet"]["coercivity_ratio"], ratio);
    c["magnets"]["counter_magnet"]["coercivity_ratio"] = 0.45;
    EXPECT_EQ(c, with);
  }
  const JobSpec small = parse_job_spec(read_json(dir / "small.json"));
  EXPECT_LE(small.carriers.count, 1500);
  EXPECT_LE(small.run.duration_s, 0.01);
}

}  // namespace job_spec_test
}  // namespace magbrush
