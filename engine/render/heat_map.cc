#include "render/heat_map.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>

#include "core/error.h"

namespace magbrush {
namespace {

constexpr double kLeft = 64, kRight = 16, kTop = 34, kBottom = 48;  // panel margins, px
constexpr double kBarGap = 14, kBarWidth = 18, kBarLabels = 70;     // colour bar, px

struct Frame {            // data (m) -> device (px) for one panel
  double x0, x1, y0, y1;  // data extent
  double left, top, width, height;
  double px(double x) const { return left + (x - x0) / (x1 - x0) * width; }
  double py(double y) const { return top + (y1 - y) / (y1 - y0) * height; }
  double scale() const { return width / (x1 - x0); }  // px per m
};

void draw_heat(cairo_t* cr, const HeatMapPanel& p, const Frame& f, const FigureStyle& st,
               double vmin, double vmax) {
  const ScalarGrid& g = p.grid;
  const int nx = static_cast<int>(g.x.size()), ny = static_cast<int>(g.y.size());
  cairo_surface_t* img = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, nx, ny);
  const int stride = cairo_image_surface_get_stride(img);
  unsigned char* data = cairo_image_surface_get_data(img);
  cairo_surface_flush(img);
  for (int j = 0; j < ny; ++j) {
    auto* row =
        reinterpret_cast<std::uint32_t*>(data + static_cast<std::size_t>(ny - 1 - j) * stride);
    for (int i = 0; i < nx; ++i) {
      const double v = g.at(i, j);
      if (std::isnan(v)) {
        row[i] = 0;  // transparent: background shows
        continue;
      }
      const Rgb c = colour_at(st.colour_map, (v - vmin) / (vmax - vmin));
      auto byte = [](double u) {
        return static_cast<std::uint32_t>(std::lround(std::clamp(u, 0.0, 1.0) * 255));
      };
      row[i] = 0xff000000u | (byte(c.r) << 16) | (byte(c.g) << 8) | byte(c.b);
    }
  }
  cairo_surface_mark_dirty(img);
  // Pixel (i, row) covers the cell centred on (x_i, y_j): map [x_0 - dx/2, x_n + dx/2].
  const double dx = nx > 1 ? (g.x.back() - g.x.front()) / (nx - 1) : 1.0;
  const double dy = ny > 1 ? (g.y.back() - g.y.front()) / (ny - 1) : 1.0;
  cairo_save(cr);
  cairo_rectangle(cr, f.left, f.top, f.width, f.height);
  cairo_clip(cr);
  cairo_translate(cr, f.px(g.x.front() - 0.5 * dx), f.py(g.y.back() + 0.5 * dy));
  cairo_scale(cr, dx * f.scale(), dy * f.height / (f.y1 - f.y0));
  cairo_set_source_surface(cr, img, 0, 0);
  cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_GOOD);
  cairo_paint(cr);
  cairo_restore(cr);
  cairo_surface_destroy(img);
}

void draw_overlays(cairo_t* cr, const HeatMapPanel& p, const Frame& f) {
  cairo_save(cr);
  cairo_rectangle(cr, f.left, f.top, f.width, f.height);
  cairo_clip(cr);
  // iso-lines
  set_colour(cr, p.contour_colour);
  cairo_set_line_width(cr, 0.8);
  for (double level : p.contour_levels) {
    for (const Segment& s : contour_segments(p.grid, level)) {
      cairo_move_to(cr, f.px(s.a[0]), f.py(s.a[1]));
      cairo_line_to(cr, f.px(s.b[0]), f.py(s.b[1]));
    }
    cairo_stroke(cr);
  }
  for (const PolygonOverlay& poly : p.polygons) {
    if (poly.vertices_m.empty()) continue;
    cairo_new_path(cr);
    for (const auto& v : poly.vertices_m) cairo_line_to(cr, f.px(v[0]), f.py(v[1]));
    cairo_close_path(cr);
    if (poly.fill) {
      set_colour(cr, *poly.fill);
      cairo_fill_preserve(cr);
    }
    set_colour(cr, poly.stroke);
    cairo_set_line_width(cr, poly.line_width_px);
    cairo_stroke(cr);
    if (!poly.label.empty()) {
      double cx = 0, cy = 0;
      for (const auto& v : poly.vertices_m) {
        cx += v[0];
        cy += v[1];
      }
      cx /= poly.vertices_m.size();
      cy /= poly.vertices_m.size();
      set_colour(cr, poly.stroke);
      text_at(cr, f.px(cx), f.py(cy), poly.label, 11, 0.5, 0.5);
    }
  }
  for (const CircleOverlay& c : p.circles) {
    cairo_new_path(cr);
    cairo_arc(cr, f.px(c.centre_m[0]), f.py(c.centre_m[1]), c.radius_m * f.scale(), 0,
              2 * std::numbers::pi);
    set_colour(cr, c.stroke);
    cairo_set_line_width(cr, c.line_width_px);
    if (c.dashed) {
      const double dash[] = {6.0, 4.0};
      cairo_set_dash(cr, dash, 2, 0);
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  for (const ArrowOverlay& a : p.arrows) {
    const double x0 = f.px(a.from_m[0]), y0 = f.py(a.from_m[1]);
    const double x1 = f.px(a.from_m[0] + a.vector_m[0]), y1 = f.py(a.from_m[1] + a.vector_m[1]);
    const double len = std::hypot(x1 - x0, y1 - y0);
    if (len < 1e-9) continue;
    const double ux = (x1 - x0) / len, uy = (y1 - y0) / len, head = std::min(5.0, 0.4 * len);
    set_colour(cr, a.stroke);
    cairo_set_line_width(cr, a.line_width_px);
    cairo_move_to(cr, x0, y0);
    cairo_line_to(cr, x1, y1);
    cairo_stroke(cr);
    cairo_move_to(cr, x1, y1);
    cairo_line_to(cr, x1 - head * (ux + 0.5 * uy), y1 - head * (uy - 0.5 * ux));
    cairo_line_to(cr, x1 - head * (ux - 0.5 * uy), y1 - head * (uy + 0.5 * ux));
    cairo_close_path(cr);
    cairo_fill(cr);
  }
  for (const LabelOverlay& l : p.labels) {
    set_colour(cr, l.colour);
    text_at(cr, f.px(l.at_m[0]), f.py(l.at_m[1]), l.text, l.size_px, 0.5, 0.5);
  }
  cairo_restore(cr);
}

void draw_axes(cairo_t* cr, const HeatMapPanel& p, const Frame& f) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, f.left, f.top, f.width, f.height);
  cairo_stroke(cr);
  for (double t : nice_ticks(f.x0 * 1e3, f.x1 * 1e3)) {
    const double x = f.px(t * 1e-3);
    cairo_move_to(cr, x, f.top + f.height);
    cairo_line_to(cr, x, f.top + f.height + 5);
    cairo_stroke(cr);
    text_at(cr, x, f.top + f.height + 8, format_tick(t), 11, 0.5, 0.0);
  }
  for (double t : nice_ticks(f.y0 * 1e3, f.y1 * 1e3)) {
    const double y = f.py(t * 1e-3);
    cairo_move_to(cr, f.left - 5, y);
    cairo_line_to(cr, f.left, y);
    cairo_stroke(cr);
    text_at(cr, f.left - 8, y, format_tick(t), 11, 1.0, 0.5);
  }
  text_at(cr, f.left + 0.5 * f.width, f.top + f.height + 26, "x (mm)", 12, 0.5, 0.0);
  cairo_save(cr);
  cairo_translate(cr, f.left - 44, f.top + 0.5 * f.height);
  cairo_rotate(cr, -std::numbers::pi / 2);
  text_at(cr, 0, 0, "y (mm)", 12, 0.5, 0.5);
  cairo_restore(cr);
  if (!p.title.empty()) text_at(cr, f.left + 0.5 * f.width, f.top - 8, p.title, 13, 0.5, 1.0);
}

void draw_colour_bar(cairo_t* cr, double left, double top, double height, const FigureStyle& st,
                     double vmin, double vmax) {
  const int steps = 256;
  for (int k = 0; k < steps; ++k) {
    const Rgb c = colour_at(st.colour_map, (k + 0.5) / steps);
    cairo_set_source_rgb(cr, c.r, c.g, c.b);
    const double y0 = top + height * (1.0 - static_cast<double>(k + 1) / steps);
    cairo_rectangle(cr, left, y0, kBarWidth, height / steps + 0.5);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, left, top, kBarWidth, height);
  cairo_stroke(cr);
  const double s = st.value_scale;
  for (double t : nice_ticks(vmin * s, vmax * s)) {
    const double y = top + height * (1.0 - (t / s - vmin) / (vmax - vmin));
    cairo_move_to(cr, left + kBarWidth, y);
    cairo_line_to(cr, left + kBarWidth + 4, y);
    cairo_stroke(cr);
    text_at(cr, left + kBarWidth + 7, y, format_tick(t), 11, 0.0, 0.5);
  }
  if (!st.colour_bar_label.empty()) {
    cairo_save(cr);
    cairo_translate(cr, left + kBarWidth + kBarLabels - 8, top + 0.5 * height);
    cairo_rotate(cr, -std::numbers::pi / 2);
    text_at(cr, 0, 0, st.colour_bar_label, 12, 0.5, 0.5);
    cairo_restore(cr);
  }
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi) || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10 * p;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) {
      step = m * p;
      break;
    }
  }
  const double eps = 1e-9 * step;
  for (double t = std::ceil((lo - eps) / step) * step; t <= hi + eps; t += step)
    ticks.push_back(std::abs(t) < eps ? 0.0 : t);
  return ticks;
}

void render_heat_maps(const std::vector<HeatMapPanel>& panels, const FigureStyle& st,
                      const std::string& path) {
  if (panels.empty()) throw Error(Code::kInvalidInput, "render_heat_maps: no panels");
  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  for (const HeatMapPanel& p : panels) {
    const ScalarGrid& g = p.grid;
    if (g.x.size() < 2 || g.y.size() < 2 || g.values.size() != g.x.size() * g.y.size())
      throw Error(Code::kInvalidInput, "render_heat_maps: panel '" + p.title +
                                           "' needs at least 2 x 2 values matching its axes");
    for (double v : g.values) {
      if (std::isnan(v)) continue;
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
  }
  if (!std::isnan(st.value_min)) vmin = st.value_min;
  if (!std::isnan(st.value_max)) vmax = st.value_max;
  if (!std::isfinite(vmin) || !std::isfinite(vmax)) vmin = 0, vmax = 1;
  if (!(vmax > vmin)) vmax = vmin + (vmin == 0 ? 1.0 : std::abs(vmin) * 1e-6);

  // Layout: panels side by side with equal widths, heights from each panel's aspect ratio.
  const double w = st.panel_width_px;
  double plot_h = 0;
  for (const HeatMapPanel& p : panels) {
    const double ex = p.grid.x.back() - p.grid.x.front(), ey = p.grid.y.back() - p.grid.y.front();
    plot_h = std::max(plot_h, w * ey / ex);
  }
  const double title_h = st.title.empty() ? 0 : 26;
  const double panel_w = kLeft + w + kRight;
  const double width = panels.size() * panel_w + kBarGap + kBarWidth + kBarLabels;
  const double height = title_h + kTop + plot_h + kBottom;

  CairoCanvas canvas(path, width, height);
  cairo_t* cr = canvas.cr();
  if (!st.title.empty()) {
    cairo_set_source_rgb(cr, 0, 0, 0);
    text_at(cr, 0.5 * width, 8, st.title, 14, 0.5, 0.0);
  }
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const HeatMapPanel& p = panels[k];
    Frame f{p.grid.x.front(),
            p.grid.x.back(),
            p.grid.y.front(),
            p.grid.y.back(),
            k * panel_w + kLeft,
            title_h + kTop,
            w,
            0};
    f.height = w * (f.y1 - f.y0) / (f.x1 - f.x0);
    set_colour(cr, st.background);
    cairo_rectangle(cr, f.left, f.top, f.width, f.height);
    cairo_fill(cr);
    draw_heat(cr, p, f, st, vmin, vmax);
    draw_overlays(cr, p, f);
    draw_axes(cr, p, f);
  }
  draw_colour_bar(cr, panels.size() * panel_w + kBarGap, title_h + kTop, plot_h, st, vmin, vmax);
  canvas.finish();
}

}  // namespace magbrush
