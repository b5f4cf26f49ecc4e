// Heat maps: scalar grids drawn with a colour map, axes in mm, a shared colour bar, iso-lines
// and overlays (circles, polygons, arrows, labels), written as PNG or SVG through cairo.
//
//   HeatMapPanel p;
//   p.grid = {x_m, y_m, values};            // values[j * nx + i] at (x_m[i], y_m[j])
//   p.title = "without counter magnet";
//   p.circles.push_back({{0, 0}, 0.010});   // a roll outline, metres
//   FigureStyle s;  s.colour_bar_label = "|B| (mT)";  s.value_scale = 1e3;
//   render_heat_maps({p}, s, "field.png");  // format from the extension: .png or .svg
//
// Coordinates of the grid and of every overlay are in metres; the axes are labelled in mm.
// Panels sit side by side, each with equal x and y scales, and share one colour scale (so
// panels compare). NaN values are drawn in the background colour.
#pragma once

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "render/cairo_canvas.h"
#include "render/colour_map.h"
#include "render/contour.h"

namespace magbrush {

struct CircleOverlay {
  std::array<double, 2> centre_m;
  double radius_m = 0;
  Rgba stroke{0, 0, 0, 1};
  double line_width_px = 1.5;
  bool dashed = false;
};

struct PolygonOverlay {
  std::vector<std::array<double, 2>> vertices_m;  // closed automatically
  Rgba stroke{0, 0, 0, 1};
  std::optional<Rgba> fill;
  double line_width_px = 1.0;
  std::string label;  // drawn at the centroid when non-empty
};

struct ArrowOverlay {
  std::array<double, 2> from_m;
  std::array<double, 2> vector_m;  // arrow from from_m to from_m + vector_m
  Rgba stroke{1, 1, 1, 0.9};
  double line_width_px = 1.0;
};

struct LabelOverlay {
  std::array<double, 2> at_m;
  std::string text;
  Rgba colour{0, 0, 0, 1};
  double size_px = 11;
};

struct HeatMapPanel {
  ScalarGrid grid;  // coordinates in m
  std::string title;
  std::vector<double> contour_levels;  // in grid units (before value_scale)
  Rgba contour_colour{1, 1, 1, 0.6};
  std::vector<CircleOverlay> circles;
  std::vector<PolygonOverlay> polygons;
  std::vector<ArrowOverlay> arrows;
  std::vector<LabelOverlay> labels;
};

struct FigureStyle {
  ColourMap colour_map = ColourMap::kViridis;
  // Colour scale limits in grid units; NaN: the min / max over all panels.
  double value_min = std::numeric_limits<double>::quiet_NaN();
  double value_max = std::numeric_limits<double>::quiet_NaN();
  double value_scale = 1.0;      // colour-bar tick labels show value * value_scale
  std::string colour_bar_label;  // e.g. "|B| (mT)"
  std::string title;             // figure title above the panels (optional)
  int panel_width_px = 520;      // plot area width of each panel; height from the aspect
  Rgba background{0.85, 0.85, 0.85, 1};
};

// Writes the figure to `path` (.png or .svg, by extension). Throws Error(kInvalidInput) for
// an empty panel list, a grid whose values do not match its axes or an unknown extension,
// Error(kIo) if the file cannot be written.
void render_heat_maps(const std::vector<HeatMapPanel>& panels, const FigureStyle& style,
                      const std::string& path);

// Tick positions for an axis from lo to hi: multiples of 1, 2 or 5 x 10^k, about `target` of
// them, all inside [lo, hi].
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

}  // namespace magbrush
