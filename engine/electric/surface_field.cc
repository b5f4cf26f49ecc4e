#include "electric/surface_field.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace magbrush {

namespace {

struct NormalLine {
  double px, py;  // surface point
  double nx, ny;  // unit normal into the free region
  double d;       // first sample distance
};

NormalLine normal_line(const PoissonSolver& solver, std::size_t electrode, double a) {
  const auto& electrodes = solver.geometry().electrodes;
  if (electrode >= electrodes.size()) {
    throw Error(Code::kInvalidInput,
                "electrode index " + std::to_string(electrode) + " is out of range [0, " +
                    std::to_string(electrodes.size()) + ")",
                Where{.model = "electric"});
  }
  const CircleElectrode& e = electrodes[electrode];
  const double sigma = e.conductor_inside ? 1.0 : -1.0;
  return {e.centre_x_m + e.radius_m * std::cos(a), e.centre_y_m + e.radius_m * std::sin(a),
          sigma * std::cos(a), sigma * std::sin(a), 2.0 * solver.grid().spacing_m};
}

// Whether the four bilinear-interpolation cells of (x, y) are free cells of the grid.
bool stencil_free(const PoissonSolver& solver, double x, double y) {
  const GridLayout& g = solver.grid();
  const double u = (x - g.x_min_m) / g.spacing_m - 0.5;
  const double v = (y - g.y_min_m) / g.spacing_m - 0.5;
  if (!(u >= 0.0 && v >= 0.0)) return false;
  const int i = static_cast<int>(u), j = static_cast<int>(v);
  if (i + 1 >= g.nx || j + 1 >= g.ny) return false;
  for (int dj = 0; dj < 2; ++dj) {
    for (int di = 0; di < 2; ++di) {
      if (solver.conductor_of(i + di, j + dj) >= 0) return false;
    }
  }
  return true;
}

bool line_ok(const PoissonSolver& solver, const NormalLine& l) {
  return stencil_free(solver, l.px + l.d * l.nx, l.py + l.d * l.ny) &&
         stencil_free(solver, l.px + 2 * l.d * l.nx, l.py + 2 * l.d * l.ny);
}

}  // namespace

bool normal_field_sample_ok(const PoissonSolver& solver, std::size_t electrode, double a) {
  return line_ok(solver, normal_line(solver, electrode, a));
}

std::vector<double> normal_field_on_circle(const PoissonSolver& solver, std::size_t electrode,
                                           const std::vector<double>& polar_angles_rad) {
  const double v = solver.geometry().electrodes.at(electrode).potential_V;
  const Grid2D& phi = solver.potential();
  std::vector<double> out;
  out.reserve(polar_angles_rad.size());
  for (double a : polar_angles_rad) {
    const NormalLine l = normal_line(solver, electrode, a);
    if (!line_ok(solver, l)) {
      throw Error(Code::kInvalidInput,
                  "surface field sample at polar angle " + std::to_string(a) +
                      " rad of electrode " + std::to_string(electrode) +
                      " needs free grid cells up to " + std::to_string(2.5 * l.d) +
                      " m from the surface",
                  Where{.model = "electric"});
    }
    const double p1 = phi.interpolate(l.px + l.d * l.nx, l.py + l.d * l.ny);
    const double p2 = phi.interpolate(l.px + 2 * l.d * l.nx, l.py + 2 * l.d * l.ny);
    // Quadratic through (0, V), (d, p1), (2d, p2): phi'(0) = (-3 V + 4 p1 - p2) / (2 d).
    out.push_back(-(4.0 * p1 - p2 - 3.0 * v) / (2.0 * l.d));
  }
  return out;
}

FieldFluctuation field_fluctuation(const std::vector<SurfaceFieldSample>& series,
                                   const std::vector<double>& reference) {
  const std::size_t m = reference.size();
  if (m == 0) {
    throw Error(Code::kInvalidInput, "the reference surface field is empty",
                Where{.model = "electric"});
  }
  for (double r : reference) {
    if (!(std::abs(r) > 0.0) || !std::isfinite(r)) {
      throw Error(Code::kInvalidInput,
                  "the reference surface field has a zero or non-finite entry (" +
                      std::to_string(r) + " V/m per V)",
                  Where{.model = "electric"});
    }
  }
  double v_max = 0.0;
  for (const SurfaceFieldSample& s : series) {
    if (s.normal_field_V_per_m.size() != m) {
      throw Error(Code::kInvalidInput,
                  "surface field sample at t = " + std::to_string(s.time_s) + " s has " +
                      std::to_string(s.normal_field_V_per_m.size()) + " points, the reference " +
                      std::to_string(m),
                  Where{.model = "electric"});
    }
    v_max = std::max(v_max, std::abs(s.electrode_potential_V));
  }
  FieldFluctuation f;
  const auto usable = [v_max](const SurfaceFieldSample& s) {
    return std::abs(s.electrode_potential_V) > 1e-6 * v_max;
  };
  const auto ratio = [&reference](const SurfaceFieldSample& s, std::size_t j) {
    return s.normal_field_V_per_m[j] / (s.electrode_potential_V * reference[j]);
  };
  // Two passes (means, then squared deviations), so that a spread far below the mean is not
  // lost to cancellation.
  std::vector<double> mean(m, 0.0);
  for (const SurfaceFieldSample& s : series) {
    if (!usable(s)) {
      ++f.samples_skipped;
      continue;
    }
    ++f.samples_used;
    for (std::size_t j = 0; j < m; ++j) mean[j] += ratio(s, j);
  }
  if (f.samples_used == 0) {
    throw Error(Code::kInvalidInput, "no surface field sample has a non-zero potential",
                Where{.model = "electric"});
  }
  const double n = static_cast<double>(f.samples_used);
  double grand = 0.0;
  for (double& v : mean) {
    v /= n;
    grand += v;
  }
  grand /= m;
  std::vector<double> var_time(m, 0.0);
  double var_all = 0.0;
  for (const SurfaceFieldSample& s : series) {
    if (!usable(s)) continue;
    for (std::size_t j = 0; j < m; ++j) {
      const double g = ratio(s, j);
      var_time[j] += (g - mean[j]) * (g - mean[j]);
      var_all += (g - grand) * (g - grand);
    }
  }
  // Population standard deviations.
  f.mean_enhancement = grand;
  f.relative_std = std::sqrt(var_all / (n * m));
  double var_surface = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    f.time_std += std::sqrt(var_time[j] / n) / m;
    var_surface += (mean[j] - grand) * (mean[j] - grand);
  }
  f.surface_std = std::sqrt(var_surface / m);
  return f;
}

}  // namespace magbrush
