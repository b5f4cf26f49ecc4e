#include "electric/grid2d.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace magbrush {

void GridLayout::validate() const {
  require_positive("grid spacing_m", spacing_m);
  if (nx < 2 || ny < 2) {
    throw Error(Code::kInvalidInput,
                "grid has " + std::to_string(nx) + " x " + std::to_string(ny) +
                    " cells; at least 2 x 2 are required",
                Where{.model = "electric"});
  }
  if (!std::isfinite(x_min_m) || !std::isfinite(y_min_m)) {
    throw Error(Code::kInvalidInput, "grid origin is not finite", Where{.model = "electric"});
  }
}

GridLayout GridLayout::covering(double x_min_m, double x_max_m, double y_min_m, double y_max_m,
                                double spacing_m) {
  require_positive("grid spacing_m", spacing_m);
  require_positive("region width x_max_m - x_min_m", x_max_m - x_min_m);
  require_positive("region height y_max_m - y_min_m", y_max_m - y_min_m);
  GridLayout g;
  g.x_min_m = x_min_m;
  g.y_min_m = y_min_m;
  g.spacing_m = spacing_m;
  // The 1e-9 slack keeps an exact multiple (up to rounding) from gaining an extra cell.
  const double nx = std::ceil((x_max_m - x_min_m) / spacing_m - 1e-9);
  const double ny = std::ceil((y_max_m - y_min_m) / spacing_m - 1e-9);
  if (nx * ny > 1e9) {
    throw Error(Code::kInvalidInput,
                "grid of " + std::to_string(nx) + " x " + std::to_string(ny) +
                    " cells is too large; increase spacing_m",
                Where{.model = "electric"});
  }
  g.nx = static_cast<int>(nx);
  g.ny = static_cast<int>(ny);
  g.validate();
  return g;
}

Grid2D::Grid2D(const GridLayout& layout, double value)
    : layout_(layout), values_(layout.cell_count(), value) {}

double Grid2D::interpolate(double x_m, double y_m) const {
  const GridLayout& g = layout_;
  // Continuous index of the point in cell-centre coordinates.
  const double u = std::clamp((x_m - g.x_min_m) / g.spacing_m - 0.5, 0.0, g.nx - 1.0);
  const double v = std::clamp((y_m - g.y_min_m) / g.spacing_m - 0.5, 0.0, g.ny - 1.0);
  const int i = std::min(static_cast<int>(u), g.nx - 2);
  const int j = std::min(static_cast<int>(v), g.ny - 2);
  const double s = u - i;
  const double t = v - j;
  const Grid2D& f = *this;
  return (1 - s) * (1 - t) * f(i, j) + s * (1 - t) * f(i + 1, j) + (1 - s) * t * f(i, j + 1) +
         s * t * f(i + 1, j + 1);
}

}  // namespace magbrush
