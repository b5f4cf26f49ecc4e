// The HDF5 layout of a sampled field (io/field_grid_writer.h), written and read back.
#include "io/field_grid_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

namespace magbrush {
namespace field_grid_writer_test {

FieldMapGrid nip_box() { return {0.0070, 0.0136, -0.0040, 0.0040, 1e-4}; }

TEST(FieldGridWriter, HdfLayoutRoundTrips) {
  const RollGeometry g;
  const MagnetAssembly m = make_magnet_assembly(default_magnet_config(), g, true);
  const SampledField f = sample_field_on_grid(m, nip_box());
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("magbrush_field_grid_" + std::to_string(::getpid()) + ".h5"))
                               .string();
  {
    H5File file = H5File::create(path);
    H5Group grp = file.require_group("fields/magnetic");
    write_sampled_field(grp, f, m, true, R"({"magnet_roll": {}})");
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
  EXPECT_EQ(grp.attribute_string("magnets"), R"({"magnet_roll": {}})");
  std::filesystem::remove(path);
}

}  // namespace field_grid_writer_test
}  // namespace magbrush
