// Charts of the dashboard as inline SVG, drawn by the server: points with error bars, one
// series per value of a second axis, an optional fitted line, and line series (time series)
// with a marked window. The tick positions are render/heat_map.h's nice_ticks(), as on the
// field and brush pictures.
//
// Every point is a <circle class="pt" data-job="ID">, so a page's points can be counted per
// chart (the browser test does). Text from specs goes through html::escape().
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace magbrush::http {

struct ChartPoint {
  double x = 0.0, y = 0.0;
  double y_err = 0.0;  // half-length of the error bar (a standard error); 0: none
  std::int64_t job_id = 0;
};

struct ChartSeries {
  std::string label;  // legend text; empty for a chart of one series
  std::vector<ChartPoint> points;
  bool line = false;  // joined by a line without markers (time series)
};

// Least squares y = slope x + intercept with the coefficient of determination R^2.
struct LinearFit {
  double slope = 0.0, intercept = 0.0, r2 = 0.0;
  std::size_t n = 0;
};
// nullopt for fewer than two points or all x equal.
std::optional<LinearFit> fit_line(const std::vector<ChartPoint>& points);

struct Chart {
  std::string title, x_label, y_label;
  std::vector<ChartSeries> series;
  std::optional<LinearFit> fit;                         // drawn across the x range
  std::optional<std::pair<double, double>> window_x;    // shaded x interval (statistics)
  std::vector<std::pair<double, std::string>> x_names;  // named x ticks instead of numbers
  int width_px = 560, height_px = 340;
};

// The chart as an <svg> element (role="img", with a <title>). A chart without points draws
// its frame and says "no data".
std::string chart_svg(const Chart& chart);
// The chart as a standalone SVG file (`magbrush chart`): an XML declaration, a white
// background, and the dashboard's chart styles (the svg.chart rules of server/web/dashboard.css,
// its colour variables resolved) in a <style> element, so it looks as on the sweep page.
std::string chart_svg_document(const Chart& chart);

}  // namespace magbrush::http
