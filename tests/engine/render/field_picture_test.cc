// The |B| panel of a sampled field (render/field_picture.h): magnets blanked, polarity colours.
#include "render/field_picture.h"

#include <gtest/gtest.h>

#include <cmath>

namespace magbrush {
namespace field_picture_test {

FieldMapGrid nip_box() { return {0.0070, 0.0136, -0.0040, 0.0040, 1e-4}; }

TEST(FieldPicture, PanelBlanksMagnetsAndColoursPolarity) {
  const RollGeometry g;
  const MagnetAssembly m = make_magnet_assembly(default_magnet_config(), g, true);
  const SampledField f = sample_field_on_grid(m, nip_box());
  const HeatMapPanel p = field_panel(f, m, g, "with counter magnet");
  EXPECT_TRUE(std::isnan(p.grid.values[40 * f.nx() + 10]));  // inside N2
  ASSERT_EQ(p.polygons.size(), 8u);
  EXPECT_GT(p.polygons[0].fill->r, p.polygons[0].fill->b);  // N2: red
  EXPECT_GT(p.polygons[7].fill->b, p.polygons[7].fill->r);  // S0: blue
  EXPECT_EQ(p.polygons[7].label, "S0");
  EXPECT_EQ(p.circles.size(), 2u);
  EXPECT_FALSE(p.arrows.empty());
}

}  // namespace field_picture_test
}  // namespace magbrush
