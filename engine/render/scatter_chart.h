// Scatter charts on log-log axes (the method study's error against cost, `magbrush study`):
// one marker per point with its label, a polyline (the Pareto front), an optional horizontal
// reference line (the noise level), and points "off the chart" drawn on the top edge (failed
// runs) or the bottom edge (an error of 0: the reference) at their x. PNG or SVG by the file's
// extension, through cairo.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "render/cairo_canvas.h"

namespace magbrush {

enum class Marker { kCircle, kDisc, kDiamond, kCross };

struct ChartPoint {
  double x = 0, y = 0;  // > 0 (log axes); y is ignored for points on the edge
  std::string label;
  Marker marker = Marker::kCircle;
  Rgba colour{0.1, 0.3, 0.7, 1};
  bool on_top_edge = false;     // drawn on the top edge (outside the data: failed runs)
  bool on_bottom_edge = false;  // drawn on the bottom edge (y = 0 on a log axis)
};

struct ScatterChart {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<ChartPoint> points;
  // Polyline in data units, drawn first; a vertex with y <= 0 sits on the bottom edge.
  std::vector<std::pair<double, double>> line;
  std::string line_label;             // legend text of the polyline
  std::optional<double> y_reference;  // dashed horizontal line
  std::string y_reference_label;
  std::string edge_label;  // legend text of the points on the edge
  int width_px = 760;
  int height_px = 520;
};

// Writes the chart. The axes span the decades around the points (x of every point, y of the
// points not on the edge, the reference line). Throws Error(kInvalidInput) for no points or a
// non-positive coordinate, Error(kIo) when the file cannot be written.
void render_scatter_chart(const ScatterChart& chart, const std::string& path);

}  // namespace magbrush
