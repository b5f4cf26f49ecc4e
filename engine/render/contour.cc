#include "render/contour.h"

#include <cmath>

#include "core/error.h"

namespace magbrush {

std::vector<Segment> contour_segments(const ScalarGrid& g, double level) {
  if (g.values.size() != g.x.size() * g.y.size())
    throw Error(Code::kInternal, "contour_segments: values do not match the grid");
  std::vector<Segment> out;
  if (g.x.size() < 2 || g.y.size() < 2) return out;
  for (std::size_t j = 0; j + 1 < g.y.size(); ++j) {
    for (std::size_t i = 0; i + 1 < g.x.size(); ++i) {
      // corners counter-clockwise: 0 (i,j), 1 (i+1,j), 2 (i+1,j+1), 3 (i,j+1)
      const double v[4] = {g.at(i, j), g.at(i + 1, j), g.at(i + 1, j + 1), g.at(i, j + 1)};
      const double px[4] = {g.x[i], g.x[i + 1], g.x[i + 1], g.x[i]};
      const double py[4] = {g.y[j], g.y[j], g.y[j + 1], g.y[j + 1]};
      if (std::isnan(v[0]) || std::isnan(v[1]) || std::isnan(v[2]) || std::isnan(v[3])) continue;
      int mask = 0;
      for (int k = 0; k < 4; ++k)
        if (v[k] >= level) mask |= 1 << k;
      if (mask == 0 || mask == 15) continue;
      // crossing point on edge k (corner k to corner k+1)
      auto cross = [&](int k) -> std::array<double, 2> {
        const int m = (k + 1) % 4;
        const double t = (level - v[k]) / (v[m] - v[k]);
        return {px[k] + t * (px[m] - px[k]), py[k] + t * (py[m] - py[k])};
      };
      std::vector<int> edges;  // edges whose ends lie on different sides
      for (int k = 0; k < 4; ++k)
        if (((mask >> k) & 1) != ((mask >> ((k + 1) % 4)) & 1)) edges.push_back(k);
      if (edges.size() == 2) {
        out.push_back({cross(edges[0]), cross(edges[1])});
      } else {  // saddle: 4 crossings; pair them by the centre value
        const double centre = 0.25 * (v[0] + v[1] + v[2] + v[3]);
        const bool centre_above = centre >= level;
        const bool c0_above = (mask & 1) != 0;
        if (centre_above == c0_above) {  // corner 0's region connects through the centre
          out.push_back({cross(0), cross(1)});
          out.push_back({cross(2), cross(3)});
        } else {
          out.push_back({cross(3), cross(0)});
          out.push_back({cross(1), cross(2)});
        }
      }
    }
  }
  return out;
}

}  // namespace magbrush
