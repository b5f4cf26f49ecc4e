#include "render/scatter_chart.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/error.h"
#include "core/number_text.h"

namespace magbrush {
namespace {

constexpr double kLeft = 70, kRight = 24, kTop = 40, kBottom = 56;  // margins, px
constexpr double kEdgeBand = 18;  // px above the plot area where edge points sit

struct LogFrame {
  double lx0, lx1, ly0, ly1;  // log10 of the data extent
  double left, top, width, height;
  double px(double x) const { return left + (std::log10(x) - lx0) / (lx1 - lx0) * width; }
  double py(double y) const { return top + (ly1 - std::log10(y)) / (ly1 - ly0) * height; }
};

void marker_at(cairo_t* cr, const ChartPoint& p, double x, double y) {
  set_colour(cr, p.colour);
  cairo_set_line_width(cr, 1.5);
  const double r = 4.5;
  switch (p.marker) {
    case Marker::kCircle:
      cairo_new_sub_path(cr);
      cairo_arc(cr, x, y, r, 0, 2 * std::numbers::pi);
      cairo_stroke(cr);
      break;
    case Marker::kDisc:
      cairo_new_sub_path(cr);
      cairo_arc(cr, x, y, r, 0, 2 * std::numbers::pi);
      cairo_fill(cr);
      break;
    case Marker::kDiamond:
      cairo_move_to(cr, x, y - 1.4 * r);
      cairo_line_to(cr, x + 1.4 * r, y);
      cairo_line_to(cr, x, y + 1.4 * r);
      cairo_line_to(cr, x - 1.4 * r, y);
      cairo_close_path(cr);
      cairo_fill(cr);
      break;
    case Marker::kCross:
      cairo_move_to(cr, x - r, y - r);
      cairo_line_to(cr, x + r, y + r);
      cairo_move_to(cr, x - r, y + r);
      cairo_line_to(cr, x + r, y - r);
      cairo_stroke(cr);
      break;
  }
}

// Decade ticks of a log axis from 10^lo to 10^hi, with 2 and 5 between when few decades.
std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> t;
  const bool fine = hi - lo <= 2.0;
  for (double e = std::floor(lo); e <= std::ceil(hi); e += 1.0) {
    for (double m : fine ? std::vector<double>{1, 2, 5} : std::vector<double>{1}) {
      const double v = m * std::pow(10.0, e);
      const double lv = std::log10(v);
      if (lv >= lo - 1e-9 && lv <= hi + 1e-9) t.push_back(v);
    }
  }
  return t;
}

}  // namespace

void render_scatter_chart(const ScatterChart& c, const std::string& path) {
  if (c.points.empty()) throw Error(Code::kInvalidInput, "render_scatter_chart: no points");
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto take_y = [&](double y) {
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  };
  for (const ChartPoint& p : c.points) {
    const bool edge = p.on_top_edge || p.on_bottom_edge;
    if (!(p.x > 0) || !std::isfinite(p.x) || (!edge && (!(p.y > 0) || !std::isfinite(p.y))))
      throw Error(Code::kInvalidInput, "render_scatter_chart: point '" + p.label +
                                           "' has a coordinate that is not positive and finite");
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    if (!edge) take_y(p.y);
  }
  if (c.y_reference && *c.y_reference > 0) take_y(*c.y_reference);
  if (!std::isfinite(y0)) y0 = 1, y1 = 10;
  // Whole decades around the data, at least one.
  auto decades = [](double lo, double hi, double& a, double& b) {
    a = std::floor(std::log10(lo) - 0.05);
    b = std::ceil(std::log10(hi) + 0.05);
    if (b - a < 1) b = a + 1;
  };
  LogFrame f{};
  decades(x0, x1, f.lx0, f.lx1);
  decades(y0, y1, f.ly0, f.ly1);
  const bool edge = std::any_of(c.points.begin(), c.points.end(),
                                [](const ChartPoint& p) { return p.on_top_edge; });
  const bool bottom = std::any_of(c.points.begin(), c.points.end(),
                                  [](const ChartPoint& p) { return p.on_bottom_edge; });
  f.left = kLeft;
  f.top = kTop + (edge ? kEdgeBand : 0);
  f.width = c.width_px - kLeft - kRight;
  f.height = c.height_px - f.top - kBottom - (bottom ? kEdgeBand : 0);
  const double bottom_y = f.top + f.height + 0.5 * kEdgeBand;
  const double below = bottom ? kEdgeBand : 0.0;  // the x axis' labels move down by the band

  CairoCanvas canvas(path, c.width_px, c.height_px);
  cairo_t* cr = canvas.cr();
  // Grid and ticks.
  cairo_set_line_width(cr, 0.5);
  for (double t : log_ticks(f.lx0, f.lx1)) {
    const double x = f.px(t);
    cairo_set_source_rgba(cr, 0, 0, 0, 0.15);
    cairo_move_to(cr, x, f.top);
    cairo_line_to(cr, x, f.top + f.height);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text_at(cr, x, f.top + f.height + below + 8, format_tick(t), 11, 0.5, 0.0);
  }
  for (double t : log_ticks(f.ly0, f.ly1)) {
    const double y = f.py(t);
    cairo_set_source_rgba(cr, 0, 0, 0, 0.15);
    cairo_move_to(cr, f.left, y);
    cairo_line_to(cr, f.left + f.width, y);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text_at(cr, f.left - 8, y, format_tick(t), 11, 1.0, 0.5);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, f.left, f.top, f.width, f.height);
  cairo_stroke(cr);
  text_at(cr, f.left + 0.5 * f.width, f.top + f.height + below + 28, c.x_label, 12, 0.5, 0.0);
  cairo_save(cr);
  cairo_translate(cr, 18, f.top + 0.5 * f.height);
  cairo_rotate(cr, -std::numbers::pi / 2);
  text_at(cr, 0, 0, c.y_label, 12, 0.5, 0.5);
  cairo_restore(cr);
  if (!c.title.empty()) text_at(cr, 0.5 * c.width_px, 10, c.title, 14, 0.5, 0.0);

  cairo_save(cr);
  cairo_rectangle(cr, f.left, f.top, f.width, f.height);
  cairo_clip(cr);
  if (c.y_reference && *c.y_reference > 0) {
    const double dash[] = {5.0, 4.0};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_set_source_rgba(cr, 0.3, 0.3, 0.3, 0.9);
    cairo_move_to(cr, f.left, f.py(*c.y_reference));
    cairo_line_to(cr, f.left + f.width, f.py(*c.y_reference));
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    text_at(cr, f.left + f.width - 4, f.py(*c.y_reference) - 3, c.y_reference_label, 10, 1.0, 1.0);
  }
  cairo_restore(cr);
  if (c.line.size() >= 2) {
    cairo_set_source_rgba(cr, 0.85, 0.45, 0.0, 0.9);
    cairo_set_line_width(cr, 1.8);
    for (std::size_t k = 0; k < c.line.size(); ++k) {
      const double x = f.px(c.line[k].first);
      const double y = c.line[k].second > 0 ? f.py(c.line[k].second) : bottom_y;
      if (k == 0) {
        cairo_move_to(cr, x, y);
      } else {
        cairo_line_to(cr, x, y);
      }
    }
    cairo_stroke(cr);
  }
  for (const ChartPoint& p : c.points) {
    const double x = f.px(p.x);
    const double y = p.on_top_edge      ? kTop + 0.5 * kEdgeBand
                     : p.on_bottom_edge ? bottom_y
                                        : f.py(p.y);
    marker_at(cr, p, x, y);
    cairo_set_source_rgba(cr, 0.2, 0.2, 0.2, 1);
    text_at(cr, x + 6, y - 4, p.label, 8, 0.0, 1.0);
  }
  // Legend, bottom left inside the plot.
  double ly = f.top + f.height - 10;
  cairo_set_source_rgb(cr, 0, 0, 0);
  if (!c.edge_label.empty() && edge) {
    text_at(cr, f.left + 10, ly, "x  " + c.edge_label, 10, 0.0, 1.0);
    ly -= 14;
  }
  if (!c.line_label.empty() && c.line.size() >= 2) {
    cairo_set_source_rgba(cr, 0.85, 0.45, 0.0, 1);
    text_at(cr, f.left + 10, ly, "--  " + c.line_label, 10, 0.0, 1.0);
  }
  canvas.finish();
}

}  // namespace magbrush
