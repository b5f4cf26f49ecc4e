// The `magnets` spec section: defaults, round trip, and clear errors for bad input.
#include "magnetics/magnet_config.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace {

using nlohmann::json;

// Parses and returns the error, failing the test if there is none.
Error parse_error(const json& section) {
  try {
    parse_magnet_config(section, RollGeometry{}, "/magnets");
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no error for " << section.dump();
  return Error(Code::kInternal, "none");
}

TEST(MagnetConfig, EmptySectionGivesDocumentedDefaults) {
  const MagnetConfig c = parse_magnet_config(json::object(), RollGeometry{}, "/magnets");
  ASSERT_EQ(c.magnet_roll.poles.size(), 7u);
  EXPECT_EQ(c.magnet_roll.poles[0].name, "N2");
  EXPECT_DOUBLE_EQ(c.magnet_roll.poles[0].width_m, 4.5e-3);
  EXPECT_DOUBLE_EQ(c.magnet_roll.poles[4].angle_deg, 215.0);
  EXPECT_EQ(c.magnet_roll.poles[4].polarity, Polarity::kSouth);
  EXPECT_TRUE(c.counter_magnet.installed);
  EXPECT_DOUBLE_EQ(c.counter_remanence_T(), 0.45 * 0.30);
  EXPECT_EQ(make_magnet_blocks(c, RollGeometry{}, true).size(), 8u);
}

TEST(MagnetConfig, ToJsonRoundTrips) {
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.angle_deg = -5.0;
  c.counter_magnet.coercivity_ratio = 0.78;
  c.magnet_roll.poles[2].remanence_T = 0.35;
  const json j = to_json(c);
  const MagnetConfig back = parse_magnet_config(j, RollGeometry{}, "/magnets");
  EXPECT_EQ(to_json(back), j);
  EXPECT_EQ(j.at("counter_magnet").at("polarity"), "S");
  EXPECT_EQ(j.at("magnet_roll").at("poles").at(0).at("shape"), "wedge");
}

TEST(MagnetConfig, NotInstalledRemovesCounterMagnet) {
  const MagnetConfig c = parse_magnet_config({{"counter_magnet", {{"installed", false}}}},
                                             RollGeometry{}, "/magnets");
  EXPECT_EQ(make_magnet_blocks(c, RollGeometry{}, true).size(), 7u);
}

TEST(MagnetConfig, UnknownKeyNamesPointerAndAllowedKeys) {
  const Error e = parse_error({{"counter_magnet", {{"angle", 5}}}});
  EXPECT_EQ(e.code(), Code::kInvalidInput);
  EXPECT_EQ(e.where().pointer, "/magnets/counter_magnet/angle");
  EXPECT_NE(e.message().find("angle_deg"), std::string::npos) << e.what();
}

TEST(MagnetConfig, WrongTypesAreRejected) {
  EXPECT_EQ(parse_error({{"counter_magnet", {{"angle_deg", "5"}}}}).where().pointer,
            "/magnets/counter_magnet/angle_deg");
  EXPECT_EQ(parse_error({{"counter_magnet", {{"installed", 1}}}}).where().pointer,
            "/magnets/counter_magnet/installed");
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", json::object()}}}}).where().pointer,
            "/magnets/magnet_roll/poles");
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", {{{"name", "N2"}, {"angle_deg", 0}, {"polarity", "X"}}}}}}})
                .where()
                .pointer,
            "/magnets/magnet_roll/poles/0/polarity");
}

TEST(MagnetConfig, PoleWithoutAngleIsRejected) {
  const Error e = parse_error({{"magnet_roll", {{"poles", {{{"name", "N2"}, {"polarity", "N"}}}}}}});
  EXPECT_EQ(e.where().pointer, "/magnets/magnet_roll/poles/0/angle_deg");
}

TEST(MagnetConfig, CounterAngleBeyond90DegreesIsRejectedWithRange) {
  const Error e = parse_error({{"counter_magnet", {{"angle_deg", 95.0}}}});
  EXPECT_EQ(e.where().pointer, "/magnets/counter_magnet/angle_deg");
  EXPECT_NE(e.message().find("95"), std::string::npos);
  EXPECT_NE(e.message().find("[-90, 90]"), std::string::npos) << e.message();
  EXPECT_NO_THROW(parse_magnet_config({{"counter_magnet", {{"angle_deg", -90.0}}}}, RollGeometry{}, "/magnets"));
}

TEST(MagnetConfig, NegativeCoercivityRatioIsRejected) {
  const Error e = parse_error({{"counter_magnet", {{"coercivity_ratio", -0.1}}}});
  EXPECT_EQ(e.where().pointer, "/magnets/counter_magnet/coercivity_ratio");
  EXPECT_NE(e.message().find("-0.1"), std::string::npos);
}

TEST(MagnetConfig, RectangularDefaultPolesOverlapAndAreRejected) {
  // 5 mm x 4 mm rectangles whose inner faces are at r = 4.8 mm clear each other only if their
  // axes are >= 2 atan(2.5 / 4.8) = 55 deg apart; N3-S4 are 45 deg apart.
  json poles = to_json(default_magnet_config())["magnet_roll"]["poles"];
  for (auto& p : poles) p["shape"] = "rectangle";
  const Error e = parse_error({{"magnet_roll", {{"poles", poles}}}});
  EXPECT_NE(e.message().find("overlap"), std::string::npos) << e.what();
  EXPECT_NE(e.where().pointer.find("/magnets/magnet_roll/poles/"), std::string::npos);
}

TEST(MagnetConfig, PoleStickingOutOfSleeveIsRejected) {
  // Outer face at 9.9 mm, 5 mm wide: corners at hypot(9.9, 2.5) = 10.21 mm > 10 mm sleeve.
  json poles = to_json(default_magnet_config())["magnet_roll"]["poles"];
  poles[1]["outer_radius_m"] = 9.9e-3;
  const Error e = parse_error({{"magnet_roll", {{"poles", poles}}}});
  EXPECT_EQ(e.where().pointer, "/magnets/magnet_roll/poles/1/width_m");
  EXPECT_NE(e.message().find("sticks out"), std::string::npos) << e.what();
  poles[1]["outer_radius_m"] = 10.5e-3;  // beyond the sleeve outright
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", poles}}}}).where().pointer,
            "/magnets/magnet_roll/poles/1/outer_radius_m");
}

TEST(MagnetConfig, CounterMagnetStickingOutOfDevelopmentRollIsRejected) {
  // 3 mm wide, outer face 0.1 mm below the 8 mm surface: corners at hypot(7.9, 1.5) = 8.04 mm.
  const Error e = parse_error({{"counter_magnet", {{"depth_below_surface_m", 1e-4}}}});
  EXPECT_EQ(e.where().pointer, "/magnets/counter_magnet/width_m");
  EXPECT_EQ(parse_error({{"counter_magnet", {{"depth_below_surface_m", -1e-4}}}}).where().pointer,
            "/magnets/counter_magnet/depth_below_surface_m");
}

TEST(MagnetConfig, DuplicateNamesAndMissingReferencePoleAreRejected) {
  json poles = to_json(default_magnet_config())["magnet_roll"]["poles"];
  poles[3]["name"] = "S1";
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", poles}}}}).where().pointer,
            "/magnets/magnet_roll/poles/3/name");
  EXPECT_EQ(parse_error({{"counter_magnet", {{"reference_pole", "N7"}}}}).where().pointer,
            "/magnets/counter_magnet/reference_pole");
}

TEST(MagnetConfig, OutOfRangeBlockSizesAreRejected) {
  json poles = to_json(default_magnet_config())["magnet_roll"]["poles"];
  poles[0]["height_m"] = 9e-3;  // deeper than the outer radius: crosses the roll centre
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", poles}}}}).where().pointer,
            "/magnets/magnet_roll/poles/0/height_m");
  poles[0]["height_m"] = 4e-3;
  poles[0]["width_m"] = 0.0;
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", poles}}}}).where().pointer,
            "/magnets/magnet_roll/poles/0/width_m");
  poles[0]["width_m"] = 4.5e-3;
  poles[0]["remanence_T"] = -0.3;
  EXPECT_EQ(parse_error({{"magnet_roll", {{"poles", poles}}}}).where().pointer,
            "/magnets/magnet_roll/poles/0/remanence_T");
}

}  // namespace
}  // namespace magbrush
