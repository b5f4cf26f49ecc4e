#include "render/field_picture.h"

#include <algorithm>
#include <limits>

namespace magbrush {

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
  p.circles.push_back(
      {{cm.x(), cm.y()}, geometry.magnet_roll_radius_m, {1, 1, 1, 0.95}, 1.5, false});
  p.circles.push_back(
      {{cd.x(), cd.y()}, geometry.development_roll_radius_m, {1, 1, 1, 0.95}, 1.5, true});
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
                          {len * ux, len * uy},
                          {1, 1, 1, 0.75},
                          0.8});
    }
  }
  return p;
}

}  // namespace magbrush
