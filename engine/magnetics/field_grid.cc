#include "magnetics/field_grid.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace magbrush {

SampledField sample_field_on_grid(const MagnetAssembly& field, const FieldMapGrid& box) {
  require_positive("field grid spacing_m", box.spacing_m);
  if (!(box.x_max_m > box.x_min_m) || !(box.y_max_m > box.y_min_m))
    throw Error(Code::kInvalidInput, "field grid box is empty: need x_max_m > x_min_m, y_max_m > y_min_m");
  const double h = box.spacing_m;
  const auto count = [h](double lo, double hi) {
    return static_cast<std::size_t>(std::floor((hi - lo) / h + 1e-9)) + 1;
  };
  const std::size_t nx = count(box.x_min_m, box.x_max_m), ny = count(box.y_min_m, box.y_max_m);
  require_range("field grid points", static_cast<double>(nx) * static_cast<double>(ny), 4, 2e7);
  SampledField s;
  for (std::size_t i = 0; i < nx; ++i) s.x_m.push_back(box.x_min_m + i * h);
  for (std::size_t j = 0; j < ny; ++j) s.y_m.push_back(box.y_min_m + j * h);
  s.B_x_T.resize(nx * ny);
  s.B_y_T.resize(nx * ny);
  s.B_abs_T.resize(nx * ny);
  s.inside_magnet.resize(nx * ny);
  for (std::size_t j = 0; j < ny; ++j) {
    for (std::size_t i = 0; i < nx; ++i) {
      const Vec3 x(s.x_m[i], s.y_m[j], 0);
      const std::size_t k = j * nx + i;
      s.inside_magnet[k] = field.inside_magnet(x) ? 1 : 0;
      const Vec3 b = field.sample(x).B_T;
      s.B_x_T[k] = b.x();
      s.B_y_T[k] = b.y();
      s.B_abs_T[k] = b.norm();
    }
  }
  return s;
}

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

HeatMapPanel field_panel(const SampledField& f, const MagnetAssembly& magnets,
                         const RollGeometry& geometry, const std::string& title) {
  HeatMapPanel p;
  p.title = title;
  p.grid.x = f.x_m;
  p.grid.y = f.y_m;
  p.grid.values = f.B_abs_T;
  for (std::size_t k = 0; k < p.grid.values.size(); ++k)
    if (f.inside_magnet[k]) p.grid.values[k] = std::numeric_limits<double>::quiet_NaN();
  const Vec3 cm = geometry.magnet_roll_centre_m(), cd = geometry.development_roll_centre_m();
  p.circles.push_back({{cm.x(), cm.y()}, geometry.magnet_roll_radius_m, {1, 1, 1, 0.95}, 1.5, false});
  p.circles.push_back({{cd.x(), cd.y()}, geometry.development_roll_radius_m, {1, 1, 1, 0.95}, 1.5, true});
  for (const MagnetBlock& b : magnets.blocks()) {
    PolygonOverlay poly;
    for (const Vec2& v : b.vertices_m()) poly.vertices_m.push_back({v.x(), v.y()});
    // N on the outer face: magnetisation pointing away from the block's roll centre.
    const Vec2 c = b.centroid_m();
    const Vec2 roll = (c - Vec2(cm.x(), cm.y())).norm() < geometry.magnet_roll_radius_m
                          ? Vec2(cm.x(), cm.y())
                          : Vec2(cd.x(), cd.y());
    const bool north_out = b.mu0_magnetisation_T().dot(c - roll) > 0;
    poly.fill = north_out ? Rgba{0.85, 0.2, 0.2, 0.85} : Rgba{0.2, 0.35, 0.85, 0.85};
    poly.stroke = {0, 0, 0, 1};
    poly.label = b.name() == "counter" ? "S0" : b.name();
    p.polygons.push_back(poly);
  }
  // Field direction on about 18 columns of arrows, fixed length.
  const double h = f.x_m.size() > 1 ? f.x_m[1] - f.x_m[0] : 1.0;
  const std::size_t every = std::max<std::size_t>(1, f.nx() / 18);
  const double len = 0.6 * every * h;
  for (std::size_t j = every / 2; j < f.ny(); j += every) {
    for (std::size_t i = every / 2; i < f.nx(); i += every) {
      const std::size_t k = j * f.nx() + i;
      if (f.inside_magnet[k] || !(f.B_abs_T[k] > 0)) continue;
      const double ux = f.B_x_T[k] / f.B_abs_T[k], uy = f.B_y_T[k] / f.B_abs_T[k];
      p.arrows.push_back({{f.x_m[i] - 0.5 * len * ux, f.y_m[j] - 0.5 * len * uy},
                          {len * ux, len * uy}, {1, 1, 1, 0.75}, 0.8});
    }
  }
  return p;
}

}  // namespace magbrush
