#include "render/cairo_canvas.h"

#include <cairo-svg.h>

#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace magbrush {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

CairoCanvas::CairoCanvas(const std::string& path, double width_px, double height_px)
    : path_(path), svg_(ends_with(path, ".svg")) {
  if (!svg_ && !ends_with(path, ".png"))
    throw Error(Code::kInvalidInput, "image file '" + path + "' must end in .png or .svg");
  surface_ =
      svg_ ? cairo_svg_surface_create(path.c_str(), width_px, height_px)
           : cairo_image_surface_create(CAIRO_FORMAT_ARGB32, static_cast<int>(std::ceil(width_px)),
                                        static_cast<int>(std::ceil(height_px)));
  if (cairo_surface_status(surface_) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surface_);
    throw Error(Code::kIo, "cannot create image '" + path + "'");
  }
  cr_ = cairo_create(surface_);
  cairo_select_font_face(cr_, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr_, 1, 1, 1);
  cairo_paint(cr_);
}

CairoCanvas::~CairoCanvas() {
  if (cr_) cairo_destroy(cr_);
  if (surface_) cairo_surface_destroy(surface_);
}

void CairoCanvas::finish() {
  cairo_destroy(cr_);
  cr_ = nullptr;
  cairo_status_t status = CAIRO_STATUS_SUCCESS;
  if (svg_) {
    cairo_surface_finish(surface_);
    status = cairo_surface_status(surface_);
  } else {
    status = cairo_surface_write_to_png(surface_, path_.c_str());
  }
  cairo_surface_destroy(surface_);
  surface_ = nullptr;
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error(Code::kIo, "cannot write image '" + path_ + "': " + cairo_status_to_string(status));
}

void set_colour(cairo_t* cr, const Rgba& c) { cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a); }

std::string format_tick(double v) {
  char buf[32];
  if (std::abs(v) < 1e-12) v = 0;
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void text_at(cairo_t* cr, double x, double y, const std::string& s, double size, double ax,
             double ay) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - ax * e.width - e.x_bearing, y - ay * e.height - e.y_bearing);
  cairo_show_text(cr, s.c_str());
}

}  // namespace magbrush
