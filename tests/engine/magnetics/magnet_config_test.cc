// MagnetConfig: the documented defaults, and the checks of how the magnets fit together.
#include "magnetics/magnet_config.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace magnet_config_test {

// The fault validate_magnet_config reports, failing the test if there is none.
MagnetConfigError fault_of(const MagnetConfig& c, const RollGeometry& g = RollGeometry{}) {
  try {
    validate_magnet_config(c, g);
  } catch (const MagnetConfigError& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput);
    return e;
  }
  ADD_FAILURE() << "no fault";
  return MagnetConfigError({}, "none");
}

void expect_pole_fault(const MagnetConfigError& e, std::size_t pole, const std::string& member) {
  EXPECT_EQ(e.fault().part, MagnetFault::Part::kPole) << e.what();
  EXPECT_EQ(e.fault().pole, pole) << e.what();
  EXPECT_EQ(e.fault().member, member) << e.what();
}

void expect_counter_fault(const MagnetConfigError& e, const std::string& member) {
  EXPECT_EQ(e.fault().part, MagnetFault::Part::kCounterMagnet) << e.what();
  EXPECT_EQ(e.fault().member, member) << e.what();
}

TEST(MagnetConfig, DefaultsAreTheDocumentedAssumptions) {
  const MagnetConfig c = default_magnet_config();
  ASSERT_EQ(c.magnet_roll.poles.size(), 7u);
  EXPECT_EQ(c.magnet_roll.poles[0].name, "N2");
  EXPECT_DOUBLE_EQ(c.magnet_roll.poles[0].width_m, 4.5e-3);
  EXPECT_DOUBLE_EQ(c.magnet_roll.poles[4].angle_deg, 215.0);
  EXPECT_EQ(c.magnet_roll.poles[4].polarity, Polarity::kSouth);
  EXPECT_TRUE(c.counter_magnet.installed);
  EXPECT_DOUBLE_EQ(c.counter_remanence_T(), 0.45 * 0.30);
  EXPECT_NO_THROW(validate_magnet_config(c, RollGeometry{}));
  EXPECT_EQ(make_magnet_blocks(c, RollGeometry{}, true).size(), 8u);
}

TEST(MagnetConfig, NotInstalledRemovesCounterMagnet) {
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.installed = false;
  EXPECT_EQ(make_magnet_blocks(c, RollGeometry{}, true).size(), 7u);
}

TEST(MagnetConfig, RectangularDefaultPolesOverlap) {
  // 5 mm x 4 mm rectangles whose inner faces are at r = 4.8 mm clear each other only if their
  // axes are >= 2 atan(2.5 / 4.8) = 55 deg apart; N3-S4 are 45 deg apart.
  MagnetConfig c = default_magnet_config();
  for (PoleConfig& p : c.magnet_roll.poles) p.shape = BlockShape::kRectangle;
  const MagnetConfigError e = fault_of(c);
  EXPECT_EQ(e.fault().part, MagnetFault::Part::kPole);
  EXPECT_EQ(e.fault().member, "");
  EXPECT_NE(e.message().find("overlap"), std::string::npos) << e.what();
}

TEST(MagnetConfig, PoleOutsideTheSleeveIsAFaultOfThatPole) {
  // Outer face at 9.9 mm, 5 mm wide: corners at hypot(9.9, 2.5) = 10.21 mm > 10 mm sleeve.
  MagnetConfig c = default_magnet_config();
  c.magnet_roll.poles[1].outer_radius_m = 9.9e-3;
  MagnetConfigError e = fault_of(c);
  expect_pole_fault(e, 1, "width_m");
  EXPECT_NE(e.message().find("sticks out"), std::string::npos) << e.what();
  c.magnet_roll.poles[1].outer_radius_m = 10.5e-3;  // beyond the sleeve outright
  e = fault_of(c);
  expect_pole_fault(e, 1, "outer_radius_m");
  EXPECT_NE(e.message().find("0.0105"), std::string::npos) << e.what();
  EXPECT_NE(e.message().find("[0, 0.01]"), std::string::npos) << e.what();
  // The same pole fits a larger roll.
  RollGeometry big;
  big.magnet_roll_radius_m = 0.012;
  EXPECT_NO_THROW(validate_magnet_config(c, big));
}

TEST(MagnetConfig, BlockCrossingTheRollCentreIsRefused) {
  MagnetConfig c = default_magnet_config();
  c.magnet_roll.poles[0].height_m = 9e-3;  // deeper than the outer radius 8.8 mm
  expect_pole_fault(fault_of(c), 0, "height_m");
}

TEST(MagnetConfig, CounterMagnetOutsideTheDevelopmentRoll) {
  // 3 mm wide, outer face 0.1 mm below the 8 mm surface: corners at hypot(7.9, 1.5) = 8.04 mm.
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.depth_below_surface_m = 1e-4;
  expect_counter_fault(fault_of(c), "width_m");
  c.counter_magnet.depth_below_surface_m = 5.5e-3;  // inner face beyond the centre (8 - 3 mm)
  expect_counter_fault(fault_of(c), "depth_below_surface_m");
}

TEST(MagnetConfig, DuplicateNamesAndMissingReferencePole) {
  MagnetConfig c = default_magnet_config();
  c.magnet_roll.poles[3].name = "S1";
  expect_pole_fault(fault_of(c), 3, "name");
  c = default_magnet_config();
  c.counter_magnet.reference_pole = "N7";
  expect_counter_fault(fault_of(c), "reference_pole");
  c.counter_magnet.installed = false;  // no counter magnet: no reference needed
  EXPECT_NO_THROW(validate_magnet_config(c, RollGeometry{}));
}

TEST(MagnetConfig, CounterRemanenceAboveTheLimit) {
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.coercivity_ratio = 7.0;  // 7 x 0.3 T = 2.1 T > 2 T
  const MagnetConfigError e = fault_of(c);
  expect_counter_fault(e, "coercivity_ratio");
  EXPECT_NE(e.message().find("2.1"), std::string::npos) << e.what();
}

TEST(MagnetConfig, EmptyRollIsAFaultOfThePoles) {
  MagnetConfig c = default_magnet_config();
  c.magnet_roll.poles.clear();
  EXPECT_EQ(fault_of(c).fault().part, MagnetFault::Part::kPoles);
}

}  // namespace magnet_config_test
}  // namespace magbrush
