#include "magnetics/field_grid.h"

#include <cmath>

#include "core/error.h"

namespace magbrush {

SampledField sample_field_on_grid(const MagnetAssembly& field, const FieldMapGrid& box) {
  require_positive("field grid spacing_m", box.spacing_m);
  if (!(box.x_max_m > box.x_min_m) || !(box.y_max_m > box.y_min_m))
    throw Error(Code::kInvalidInput,
                "field grid box is empty: need x_max_m > x_min_m, y_max_m > y_min_m");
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

}  // namespace magbrush
