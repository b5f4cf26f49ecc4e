// Sampling the magnets' field on a grid (the output files: io/field_grid_writer_test.cc,
// render/field_picture_test.cc).
#include "magnetics/field_grid.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace magbrush {
namespace field_grid_test {

FieldMapGrid nip_box() { return {0.0070, 0.0136, -0.0040, 0.0040, 1e-4}; }

TEST(FieldGrid, SamplesClosedFormOnInclusiveGrid) {
  const RollGeometry g;
  const MagnetAssembly m = make_magnet_assembly(default_magnet_config(), g, true);
  const SampledField f = sample_field_on_grid(m, nip_box());
  // (13.6 - 7.0) / 0.1 + 1 = 67 columns, (4 + 4) / 0.1 + 1 = 81 rows: both ends included.
  ASSERT_EQ(f.nx(), 67u);
  ASSERT_EQ(f.ny(), 81u);
  EXPECT_NEAR(f.x_m.back(), 0.0136, 1e-12);
  const std::size_t i = 31, j = 40;  // (10.1 mm, 0): in the gap at the nip
  const Vec3 b = m.sample(Vec3(f.x_m[i], f.y_m[j], 0)).B_T;
  EXPECT_EQ(f.B_x_T[j * f.nx() + i], b.x());
  EXPECT_EQ(f.B_abs_T[j * f.nx() + i], b.norm());
  EXPECT_EQ(f.inside_magnet[j * f.nx() + i], 0);
  EXPECT_EQ(f.inside_magnet[j * f.nx() + 10], 1);  // x = 8.0 mm, y = 0: inside N2
  EXPECT_THROW(sample_field_on_grid(m, {0, 0, 0, 1, 1e-4}), Error);
}

}  // namespace field_grid_test
}  // namespace magbrush
