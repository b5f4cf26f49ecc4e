#include "render/colour_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace magbrush {
namespace colour_map_test {

TEST(ColourMap, ViridisEndsAtItsAnchorColours) {
  // viridis(0) = #440154, viridis(1) = #fde725 (exact anchors).
  const Rgb lo = colour_at(ColourMap::kViridis, 0.0), hi = colour_at(ColourMap::kViridis, 1.0);
  EXPECT_DOUBLE_EQ(lo.r, 0x44 / 255.0);
  EXPECT_DOUBLE_EQ(lo.b, 0x54 / 255.0);
  EXPECT_DOUBLE_EQ(hi.g, 0xe7 / 255.0);
  // out-of-range values clamp to the ends
  EXPECT_DOUBLE_EQ(colour_at(ColourMap::kViridis, 7.0).g, hi.g);
  EXPECT_DOUBLE_EQ(colour_at(ColourMap::kViridis, -1.0).r, lo.r);
}

TEST(ColourMap, GreyIsLinearAndNaNIsMidGrey) {
  EXPECT_DOUBLE_EQ(colour_at(ColourMap::kGrey, 0.25).g, 0.25);
  const Rgb n = colour_at(ColourMap::kRainbow, std::nan(""));
  EXPECT_DOUBLE_EQ(n.r, 0.5);
  EXPECT_DOUBLE_EQ(n.b, 0.5);
}

TEST(ColourMap, RainbowGoesFromBlueToRed) {
  const Rgb lo = colour_at(ColourMap::kRainbow, 0.0), hi = colour_at(ColourMap::kRainbow, 1.0);
  EXPECT_GT(lo.b, lo.r);
  EXPECT_GT(hi.r, hi.b);
}

TEST(ColourMap, NamesMapAndUnknownNameIsRejected) {
  EXPECT_EQ(colour_map_from_name("viridis"), ColourMap::kViridis);
  EXPECT_EQ(colour_map_from_name("rainbow"), ColourMap::kRainbow);
  EXPECT_THROW(colour_map_from_name("jet"), Error);
}

}  // namespace colour_map_test
}  // namespace magbrush
