#include "server/http/result_pictures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "core/error.h"
#include "core/units.h"
#include "render/field_picture.h"
#include "render/heat_map.h"

namespace magbrush {
namespace {

struct Region {
  double x0, x1, y0, y1;
};

Region carrier_bounds(const SnapshotView& s) {
  Region r{1e300, -1e300, 1e300, -1e300};
  for (std::size_t i = 0; i < s.position_m.size(); ++i) {
    const double m = 3.0 * s.radius_m[i];
    r.x0 = std::min(r.x0, s.position_m[i].x() - m);
    r.x1 = std::max(r.x1, s.position_m[i].x() + m);
    r.y0 = std::min(r.y0, s.position_m[i].y() - m);
    r.y1 = std::max(r.y1, s.position_m[i].y() + m);
  }
  return r;
}

std::vector<double> axis(double lo, double hi, double h) {
  std::vector<double> a;
  for (double v = lo; v <= hi + 1e-12 * h; v += h) a.push_back(v);
  return a;
}

// Carriers rasterised: each cell covered by a carrier takes value(i), NaN elsewhere.
ScalarGrid rasterise(const SnapshotView& s, const Region& r, int cells,
                     const std::vector<double>& value) {
  const double h = std::max(r.x1 - r.x0, r.y1 - r.y0) / cells;
  ScalarGrid g;
  g.x = axis(r.x0, r.x1, h);
  g.y = axis(r.y0, r.y1, h);
  const auto nx = static_cast<std::ptrdiff_t>(g.x.size());
  const auto ny = static_cast<std::ptrdiff_t>(g.y.size());
  g.values.assign(g.x.size() * g.y.size(), std::nan(""));
  std::vector<std::size_t> order(s.position_m.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return s.position_m[a].z() < s.position_m[b].z();
  });
  for (std::size_t i : order) {
    const Vec3& c = s.position_m[i];
    const double rad = s.radius_m[i];
    const auto i0 =
        std::max<std::ptrdiff_t>(0, std::ptrdiff_t(std::floor((c.x() - rad - r.x0) / h)));
    const auto i1 =
        std::min<std::ptrdiff_t>(nx - 1, std::ptrdiff_t(std::ceil((c.x() + rad - r.x0) / h)));
    const auto j0 =
        std::max<std::ptrdiff_t>(0, std::ptrdiff_t(std::floor((c.y() - rad - r.y0) / h)));
    const auto j1 =
        std::min<std::ptrdiff_t>(ny - 1, std::ptrdiff_t(std::ceil((c.y() + rad - r.y0) / h)));
    for (std::ptrdiff_t j = j0; j <= j1; ++j) {
      for (std::ptrdiff_t k = i0; k <= i1; ++k) {
        const double dx = g.x[k] - c.x(), dy = g.y[j] - c.y();
        if (dx * dx + dy * dy <= rad * rad) g.values[j * nx + k] = value[i];
      }
    }
  }
  return g;
}

void add_rolls(HeatMapPanel& p, const JobSpec& spec) {
  const RollGeometry g = spec.geometry.roll_geometry();
  p.circles.push_back({{0.0, 0.0}, g.magnet_roll_radius_m});
  const Vec3 d = g.development_roll_centre_m();
  p.circles.push_back({{d.x(), d.y()}, g.development_roll_radius_m});
}

// A colour scale that is not dominated by the logarithmic |B| peaks at magnet corners: up to
// the 99th percentile of |B| in air, rounded up to 10 mT.
double colour_max_T(const std::vector<FieldPictureCase>& cases) {
  std::vector<double> v;
  for (const FieldPictureCase& c : cases)
    for (std::size_t k = 0; k < c.field->B_abs_T.size(); ++k)
      if (!c.field->inside_magnet[k]) v.push_back(c.field->B_abs_T[k]);
  if (v.empty()) return 0.1;
  const std::size_t q = static_cast<std::size_t>(0.99 * (v.size() - 1));
  std::nth_element(v.begin(), v.begin() + q, v.end());
  return std::ceil(v[q] / 0.01) * 0.01;
}

}  // namespace

void render_result_picture(const ResultReader& reader, const ResultPictureOptions& o,
                           const std::string& path) {
  const JobSpec spec = parse_job_spec(reader.job_spec());
  const SnapshotView s = reader.snapshot(o.snapshot);
  Region r = carrier_bounds(s);
  if (o.region_m) {
    const auto& m = *o.region_m;
    if (!(m[0] < m[1]) || !(m[2] < m[3]))
      throw Error(Code::kInvalidInput, "the region needs x_min < x_max and y_min < y_max");
    r = {m[0], m[1], m[2], m[3]};
  }
  char when[96];
  std::snprintf(when, sizeof when, "snapshot %lld, t = %.3f ms", static_cast<long long>(s.index),
                1e3 * s.time_s);
  HeatMapPanel panel;
  FigureStyle style;
  // Keep tall regions (a whole sector) within about 1600 pixels of height.
  const double aspect = (r.y1 - r.y0) / std::max(r.x1 - r.x0, 1e-12);
  style.panel_width_px = std::max(200, std::min(o.width_px, static_cast<int>(1600.0 / aspect)));
  if (o.view == "velocity") {
    if (s.velocity_m_per_s.empty()) {
      throw Error(Code::kInvalidInput,
                  "the result holds no velocities "
                  "(outputs.snapshot_fields.velocity was false)");
    }
    const double v_s = spec.motion.magnet_sleeve_speed_m_per_s;
    std::vector<double> ratio(s.position_m.size());
    for (std::size_t i = 0; i < ratio.size(); ++i) {
      // Speed in the cross-section over the sleeve speed (the paper's colour scale).
      ratio[i] = std::hypot(s.velocity_m_per_s[i].x(), s.velocity_m_per_s[i].y()) / v_s;
    }
    // About 1.5 cells per pixel along the longer side.
    const int cells = static_cast<int>(1.5 * style.panel_width_px * std::max(1.0, aspect));
    panel.grid = rasterise(s, r, cells, ratio);
    style.colour_map = ColourMap::kRainbow;
    style.value_min = 0.5;
    style.value_max = 1.5;
    style.colour_bar_label = "|v| / v_s";
    style.background = {1, 1, 1, 1};
    panel.title = std::string("brush velocity, ") + when;
  } else if (o.view == "potential") {
    const auto p = reader.potential_near(s.time_s);
    if (!p) throw Error(Code::kInvalidInput, "the result holds no potential snapshots");
    const auto nx = static_cast<std::size_t>(p->grid.nx), ny = static_cast<std::size_t>(p->grid.ny);
    for (std::size_t i = 0; i < nx; ++i) panel.grid.x.push_back(p->grid.x_min_m + i * p->grid.dx_m);
    for (std::size_t j = 0; j < ny; ++j) panel.grid.y.push_back(p->grid.y_min_m + j * p->grid.dy_m);
    panel.grid.values = p->potential_V;
    double lo = 1e300, hi = -1e300;
    for (double v : p->potential_V) {
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    for (double level = 100.0 * std::ceil(lo / 100.0); level <= hi; level += 100.0) {
      panel.contour_levels.push_back(level);
    }
    panel.contour_colour = {0, 0, 0, 0.8};
    for (std::size_t i = 0; i < s.position_m.size(); ++i) {
      PolygonOverlay c;
      for (int k = 0; k < 12; ++k) {
        const double a = 2.0 * kPi * k / 12.0;
        c.vertices_m.push_back({s.position_m[i].x() + s.radius_m[i] * std::cos(a),
                                s.position_m[i].y() + s.radius_m[i] * std::sin(a)});
      }
      c.stroke = {1, 1, 1, 0.7};
      c.line_width_px = 0.5;
      panel.polygons.push_back(c);
    }
    style.colour_bar_label = "potential (V)";
    char t[64];
    std::snprintf(t, sizeof t, " (potential at t = %.3f ms)", 1e3 * p->time_s);
    panel.title = std::string("equipotential lines every 100 V, ") + when + t;
  } else {
    throw Error(Code::kInvalidInput,
                "the view must be \"velocity\" or \"potential\", got \"" + o.view + "\"");
  }
  add_rolls(panel, spec);
  render_heat_maps({panel}, style, path);
}

void render_field_picture(const JobSpec& job, const std::vector<FieldPictureCase>& cases,
                          const std::string& path) {
  const RollGeometry geometry = job.geometry.roll_geometry();
  std::vector<HeatMapPanel> panels;
  for (const FieldPictureCase& c : cases)
    panels.push_back(field_panel(*c.field, *c.magnets, geometry, c.title));
  for (HeatMapPanel& p : panels)
    for (double level = 0.02; level < 0.5; level += 0.02) p.contour_levels.push_back(level);
  FigureStyle style;
  style.value_min = 0.0;
  style.value_max = colour_max_T(cases);
  style.value_scale = 1e3;
  style.colour_bar_label = "|B| (mT)";
  char title[200];
  const CounterMagnetConfig& cm = job.magnets.counter_magnet;
  std::snprintf(title, sizeof title,
                "Magnetic flux density around the nip (counter magnet: theta_c = %g deg, "
                "Hc ratio %g); iso-lines every 20 mT",
                cm.angle_deg, cm.coercivity_ratio);
  style.title = title;
  render_heat_maps(panels, style, path);
}

}  // namespace magbrush
