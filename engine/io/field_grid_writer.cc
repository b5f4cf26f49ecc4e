#include "io/field_grid_writer.h"

#include <cstdint>
#include <vector>

#include "core/error.h"

namespace magbrush {

void write_sampled_field(H5Group& g, const SampledField& f, const MagnetAssembly& magnets,
                         bool counter_magnet_included, const std::string& magnets_json) {
  const std::vector<hsize_t> shape = {f.ny(), f.nx()};
  const DatasetOptions opt{.chunk = {}, .deflate_level = 4};
  g.write("x_m", f.x_m, {f.nx()}).set_units("m");
  g.write("y_m", f.y_m, {f.ny()}).set_units("m");
  g.write("B_x_T", f.B_x_T, shape, opt).set_units("T");
  g.write("B_y_T", f.B_y_T, shape, opt).set_units("T");
  g.write("B_abs_T", f.B_abs_T, shape, opt).set_units("T");
  g.write("inside_magnet", f.inside_magnet, shape, opt);
  std::vector<double> vertices;
  std::string names;
  for (const MagnetBlock& b : magnets.blocks()) {
    if (b.vertices_m().size() != 4)
      throw Error(Code::kInternal, "write_sampled_field: magnet blocks must have 4 vertices");
    for (const Vec2& v : b.vertices_m()) {
      vertices.push_back(v.x());
      vertices.push_back(v.y());
    }
    names += (names.empty() ? "" : ",") + b.name();
  }
  g.write("magnet_vertices_m", vertices, {magnets.blocks().size(), 4, 2}).set_units("m");
  g.set_attribute("magnet_names", names);
  g.set_attribute("counter_magnet_included", static_cast<std::int64_t>(counter_magnet_included));
  g.set_attribute("model",
                  "2D magnetic surface-charge model, uniformly magnetised blocks "
                  "(engine/magnetics/magnet_block.h)");
  g.set_attribute("magnets", magnets_json);
}

}  // namespace magbrush
