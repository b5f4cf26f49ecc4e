#include "jobs/sweep.h"

#include <gtest/gtest.h>

namespace magbrush {
namespace sweep_test {

using nlohmann::json;

// Expansion tests use a stand-in validator that returns the spec unchanged, or throws for one
// field the way canonical_job_spec does, so they test the sweep logic alone; the sweep tests
// with the real job-spec parser are in sweep_examples_test.cc.
json identity(const json& spec) { return spec; }

std::string pointer_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.where().pointer;
  }
  return "(no error)";
}

TEST(SweepSpec, GridIsCartesianProductLastAxisFastest) {
  const json spec = json::parse(R"({
    "base": {"a": {"x": 0}},
    "axes": [{"pointer": "/a/x", "values": [1, 2]},
             {"pointer": "/b", "values": ["p", "q", "r"]}]})");
  const SweepSpec sweep = parse_sweep_spec(spec);
  EXPECT_EQ(sweep_size(sweep), 6u);
  const auto jobs = expand_sweep(sweep, identity);
  ASSERT_EQ(jobs.size(), 6u);
  EXPECT_EQ(jobs[0].spec, json::parse(R"({"a": {"x": 1}, "b": "p"})"));
  EXPECT_EQ(jobs[1].spec, json::parse(R"({"a": {"x": 1}, "b": "q"})"));
  EXPECT_EQ(jobs[5].spec, json::parse(R"({"a": {"x": 2}, "b": "r"})"));
  EXPECT_EQ(jobs[4].params, json::parse(R"({"/a/x": 2, "/b": "q"})"));
}

TEST(SweepSpec, ZipPairsValuesAndRejectsUnequalLengths) {
  json spec = json::parse(R"({"base": {}, "mode": "zip",
    "axes": [{"pointer": "/x", "values": [1, 2, 3]}, {"pointer": "/y", "values": [10, 20, 30]}]})");
  const auto jobs = expand_sweep(parse_sweep_spec(spec), identity);
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[2].spec, json::parse(R"({"x": 3, "y": 30})"));
  spec["axes"][1]["values"] = {10, 20};
  EXPECT_EQ(pointer_of([&] { parse_sweep_spec(spec); }), "/axes/1");
}

TEST(SweepSpec, FloatRangeIncludesStopDespiteRoundingError) {
  // 0.15 + 9 * 0.07 = 0.7800000000000001 in doubles: within 1e-9 of a step of stop, so 10
  // values, the last exactly 0.78; the others rounded to 15 digits (0.15 + 2 * 0.07 = 0.29).
  const json spec = json::parse(R"({"base": {},
    "axes": [{"pointer": "/r", "range": {"start": 0.15, "stop": 0.78, "step": 0.07}}]})");
  const SweepSpec sweep = parse_sweep_spec(spec);
  ASSERT_EQ(sweep.axes[0].values.size(), 10u);
  EXPECT_EQ(sweep.axes[0].values[2].get<double>(), 0.29);
  EXPECT_EQ(sweep.axes[0].values[9].get<double>(), 0.78);
}

TEST(SweepSpec, RangeStopsBeforeStopWhenStepDoesNotDivide) {
  const json spec = json::parse(R"({"base": {},
    "axes": [{"pointer": "/r", "range": {"start": 0.0, "stop": 1.0, "step": 0.3}}]})");
  const SweepSpec sweep = parse_sweep_spec(spec);
  const auto& v = sweep.axes[0].values;
  ASSERT_EQ(v.size(), 4u);  // 0, 0.3, 0.6, 0.9
  EXPECT_EQ(v[3].get<double>(), 0.9);
}

TEST(SweepSpec, IntegerRangeGivesIntegersAndNegativeStepCountsDown) {
  const json spec = json::parse(R"({"base": {},
    "axes": [{"pointer": "/angle_deg", "range": {"start": 10, "stop": -10, "step": -5}}]})");
  const SweepSpec sweep = parse_sweep_spec(spec);
  const auto& v = sweep.axes[0].values;
  EXPECT_EQ(json(v), json::parse("[10, 5, 0, -5, -10]"));
  EXPECT_TRUE(v[0].is_number_integer());
}

TEST(SweepSpec, RangeWithWrongSignOrZeroStepIsRefused) {
  json spec = json::parse(R"({"base": {},
    "axes": [{"pointer": "/r", "range": {"start": 0, "stop": 1, "step": -0.5}}]})");
  EXPECT_EQ(pointer_of([&] { parse_sweep_spec(spec); }), "/axes/0/range/step");
  spec["axes"][0]["range"]["step"] = 0;
  EXPECT_EQ(pointer_of([&] { parse_sweep_spec(spec); }), "/axes/0/range/step");
}

TEST(SweepSpec, MaxSizeRefusedWithSweepTooLarge) {
  // 101 x 100 = 10,100 jobs > 10,000.
  const json spec = json::parse(R"({"base": {},
    "axes": [{"pointer": "/a", "range": {"start": 0, "stop": 100, "step": 1}},
             {"pointer": "/b", "range": {"start": 1, "stop": 100, "step": 1}}]})");
  try {
    parse_sweep_spec(spec);
    FAIL() << "no error";
  } catch (const SweepTooLarge& e) {
    EXPECT_EQ(e.where().pointer, "/axes");
    EXPECT_NE(e.message().find("10100 jobs"), std::string::npos) << e.message();
    EXPECT_NE(e.message().find("10000"), std::string::npos) << e.message();
  }
  EXPECT_NO_THROW(parse_sweep_spec(spec, 10100));
  // A single huge range is refused before it is expanded.
  const json huge = json::parse(R"({"base": {},
    "axes": [{"pointer": "/a", "range": {"start": 0, "stop": 1e300, "step": 1}}]})");
  EXPECT_THROW(parse_sweep_spec(huge), SweepTooLarge);
}

TEST(SweepSpec, StructuralErrorsNameThePointer) {
  const auto at = [](const char* text) {
    return pointer_of([&] { parse_sweep_spec(json::parse(text)); });
  };
  EXPECT_EQ(at(R"({"axes": [{"pointer": "/a", "values": [1]}]})"), "");
  EXPECT_EQ(at(R"({"base": 3, "axes": [{"pointer": "/a", "values": [1]}]})"), "/base");
  EXPECT_EQ(at(R"({"base": {}, "axes": [{"pointer": "/a", "values": [1]}], "colour": 1})"),
            "/colour");
  EXPECT_EQ(at(R"({"base": {}, "mode": "diagonal", "axes": [{"pointer": "/a", "values": [1]}]})"),
            "/mode");
  EXPECT_EQ(at(R"({"base": {}, "axes": []})"), "/axes");
  EXPECT_EQ(at(R"({"base": {}, "axes": [{"pointer": "a", "values": [1]}]})"), "/axes/0/pointer");
  EXPECT_EQ(at(R"({"base": {}, "axes": [{"pointer": "/a", "values": []}]})"), "/axes/0/values");
  EXPECT_EQ(at(R"({"base": {}, "axes": [{"pointer": "/a"}]})"), "/axes/0");
  EXPECT_EQ(at(R"({"base": {}, "axes": [{"pointer": "/a", "values": [1], "range": {}}]})"),
            "/axes/0");
  EXPECT_EQ(
      at(R"({"base": {}, "axes": [{"pointer": "/a", "values": [1]}, {"pointer": "/a/b", "values": [1]}]})"),
      "/axes/1/pointer");
  EXPECT_EQ(at(R"({"base": {}, "axes": [{"pointer": "/a", "range": {"start": 0, "stop": 1}}]})"),
            "/axes/0/range");
}

// Throws like canonical_job_spec for /m/angle_deg outside [-90, 90] and for an unknown key.
json picky(const json& spec) {
  if (spec.contains("m") && spec["m"].contains("angle_deg")) {
    const double a = spec["m"]["angle_deg"].get<double>();
    if (a < -90 || a > 90) {
      throw Error(Code::kInvalidInput, "angle out of range", Where{-1, -1, "", "/m/angle_deg"});
    }
  }
  if (spec.contains("bogus"))
    throw Error(Code::kInvalidInput, "unknown", Where{-1, -1, "", "/bogus"});
  return spec;
}

TEST(SweepSpec, ValidatorErrorsPointIntoTheSweep) {
  json spec = json::parse(R"({"base": {"m": {"angle_deg": 0}},
    "axes": [{"pointer": "/m/angle_deg", "values": [0, 45, 95]}]})");
  try {
    expand_sweep(parse_sweep_spec(spec), picky);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().pointer, "/axes/0/values/2");
    EXPECT_NE(e.message().find("/m/angle_deg = 95"), std::string::npos) << e.message();
  }
  spec["axes"][0] =
      json::parse(R"({"pointer": "/m/angle_deg", "range": {"start": 0, "stop": 100, "step": 50}})");
  EXPECT_EQ(pointer_of([&] { expand_sweep(parse_sweep_spec(spec), picky); }), "/axes/0/range");
  spec["base"]["bogus"] = 1;
  EXPECT_EQ(pointer_of([&] { expand_sweep(parse_sweep_spec(spec), picky); }), "/base/bogus");
  // A pointer through a number cannot be set.
  spec = json::parse(R"({"base": {"m": 3}, "axes": [{"pointer": "/m/angle_deg", "values": [0]}]})");
  EXPECT_EQ(pointer_of([&] { expand_sweep(parse_sweep_spec(spec), identity); }), "/axes/0/pointer");
}

}  // namespace sweep_test
}  // namespace magbrush
