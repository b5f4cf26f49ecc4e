// Sampled field output (magbrush field, result files): grid, HDF5 layout, picture panel.
#include "magnetics/field_grid.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "core/error.h"

namespace magbrush {
namespace {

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

TEST(FieldGrid, HdfLayoutRoundTrips) {
  const RollGeometry g;
  const MagnetConfig c = default_magnet_config();
  const MagnetAssembly m = make_magnet_assembly(c, g, true);
  const SampledField f = sample_field_on_grid(m, nip_box());
  const std::string magnets_text = R"({"counter_magnet":{"angle_deg":0.0}})";
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("magbrush_field_grid_" + std::to_string(::getpid()) + ".h5"))
                               .string();
  {
    H5File file = H5File::create(path);
    H5Group grp = file.require_group("fields/magnetic");
    write_sampled_field(grp, f, m, true, magnets_text);
  }
  H5File file = H5File::open_read_only(path);
  H5Group grp = file.open_group("fields/magnetic");
  EXPECT_EQ(grp.open_dataset("B_y_T").shape(), (std::vector<hsize_t>{f.ny(), f.nx()}));
  EXPECT_EQ(grp.read_doubles("B_y_T"), f.B_y_T);
  EXPECT_EQ(grp.read_int64s("inside_magnet"), f.inside_magnet);
  EXPECT_EQ(grp.open_dataset("B_abs_T").attribute_string("units"), "T");
  EXPECT_EQ(grp.open_dataset("magnet_vertices_m").shape(), (std::vector<hsize_t>{8, 4, 2}));
  EXPECT_EQ(grp.attribute_string("magnet_names"), "N2,S1,N1,S2,S3,N3,S4,counter");
  EXPECT_EQ(grp.attribute_int64("counter_magnet_included"), 1);
  EXPECT_EQ(grp.attribute_string("magnets"), magnets_text);  // as given (jobs/: the spec's)
  std::filesystem::remove(path);
}

TEST(FieldGrid, PanelBlanksMagnetsAndColoursPolarity) {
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

}  // namespace
}  // namespace magbrush
