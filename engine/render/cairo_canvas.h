// The cairo plumbing the pictures share (render/heat_map.cc, render/scatter_chart.cc): a
// surface for an image file (PNG or SVG by its extension), text placement and tick labels.
#pragma once

#include <cairo.h>

#include <string>

namespace magbrush {

struct Rgba {
  double r = 0, g = 0, b = 0, a = 1;
};

// A drawing surface of width x height px for `path`. Throws Error(kInvalidInput) when the
// extension is neither .png nor .svg, Error(kIo) when the surface cannot be created. finish()
// writes the file (Error(kIo) on failure); destroyed without it, nothing is written.
class CairoCanvas {
 public:
  CairoCanvas(const std::string& path, double width_px, double height_px);
  ~CairoCanvas();
  CairoCanvas(const CairoCanvas&) = delete;
  CairoCanvas& operator=(const CairoCanvas&) = delete;

  cairo_t* cr() const { return cr_; }
  void finish();

 private:
  std::string path_;
  bool svg_ = false;
  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
};

void set_colour(cairo_t* cr, const Rgba& c);
// Draws `s` at (x, y) in px, anchored at the fraction (ax, ay) of its extent (0.5, 0.5: centred).
void text_at(cairo_t* cr, double x, double y, const std::string& s, double size, double ax,
             double ay);
// A tick value as short text (%g, with -0 and rounding noise shown as 0).
std::string format_tick(double v);

}  // namespace magbrush
