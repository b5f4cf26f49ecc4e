#include "render/heat_map.h"

#include <cairo.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace magbrush {
namespace heat_map_test {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("magbrush_heat_map_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

// values = y on x, y in [0, 1] mm: colour should rise from bottom to top.
HeatMapPanel ramp_panel() {
  HeatMapPanel p;
  for (int k = 0; k <= 20; ++k) {
    p.grid.x.push_back(k * 5e-5);
    p.grid.y.push_back(k * 5e-5);
  }
  for (double y : p.grid.y)
    for (std::size_t i = 0; i < p.grid.x.size(); ++i) p.grid.values.push_back(y / 1e-3);
  p.title = "ramp";
  return p;
}

Rgb pixel(cairo_surface_t* s, int x, int y) {
  const unsigned char* d = cairo_image_surface_get_data(s);
  const auto v =
      *reinterpret_cast<const std::uint32_t*>(d + y * cairo_image_surface_get_stride(s) + 4 * x);
  return {((v >> 16) & 0xff) / 255.0, ((v >> 8) & 0xff) / 255.0, (v & 0xff) / 255.0};
}

TEST(HeatMap, PngHasLayoutSizeAndColoursFollowValuesUpwards) {
  const std::string path = temp_path("ramp.png");
  FigureStyle st;
  st.value_min = 0;
  st.value_max = 1;
  st.panel_width_px = 400;
  render_heat_maps({ramp_panel()}, st, path);
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  ASSERT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS);
  // Layout (heat_map.cc): width = 64 + 400 + 16 + 14 + 18 + 70, height = 34 + 400 + 48
  // (square data extent, no figure title).
  EXPECT_EQ(cairo_image_surface_get_width(s), 582);
  EXPECT_EQ(cairo_image_surface_get_height(s), 482);
  // Plot area x in [64, 464], y in [34, 434] for data y in [1 mm, 0]. The image holds one
  // pixel per node, centred on it, and cairo's filter interpolates bilinearly between them, so
  // at row y_px the colour is that of value (434 - y_px) / 400. At 25 % and 75 % the rows fall
  // on nodes (5/20, 15/20), where the colour is exact: tolerance 5/255 per channel for 8-bit
  // rounding and resampling.
  for (double frac : {0.25, 0.75}) {
    const int y = static_cast<int>(std::lround(434 - frac * 400));
    const Rgb got = pixel(s, 264, y), want = colour_at(ColourMap::kViridis, frac);
    EXPECT_NEAR(got.r, want.r, 5.0 / 255) << frac;
    EXPECT_NEAR(got.g, want.g, 5.0 / 255) << frac;
    EXPECT_NEAR(got.b, want.b, 5.0 / 255) << frac;
  }
  // top is yellow-green (high), bottom is purple (low)
  EXPECT_GT(pixel(s, 264, 40).g, pixel(s, 264, 428).g + 0.5);
  cairo_surface_destroy(s);
  std::filesystem::remove(path);
}

TEST(HeatMap, SvgWithOverlaysTwoPanelsAndNaNIsWritten) {
  const std::string path = temp_path("two.svg");
  HeatMapPanel a = ramp_panel(), b = ramp_panel();
  b.grid.values[5] = std::nan("");
  b.contour_levels = {0.5};
  b.circles.push_back({{5e-4, 5e-4}, 3e-4});
  b.polygons.push_back(
      {{{1e-4, 1e-4}, {2e-4, 1e-4}, {2e-4, 2e-4}}, {0, 0, 0, 1}, Rgba{1, 0, 0, 0.5}, 1.0, "N"});
  b.arrows.push_back({{5e-4, 5e-4}, {1e-4, 0}});
  b.labels.push_back({{5e-4, 8e-4}, "label"});
  FigureStyle st;
  st.title = "two panels";
  st.colour_bar_label = "value";
  render_heat_maps({a, b}, st, path);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("<svg"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(HeatMap, BadInputIsRejected) {
  FigureStyle st;
  EXPECT_THROW(render_heat_maps({}, st, temp_path("x.png")), Error);
  EXPECT_THROW(render_heat_maps({ramp_panel()}, st, temp_path("x.jpg")), Error);
  HeatMapPanel p = ramp_panel();
  p.grid.values.pop_back();
  EXPECT_THROW(render_heat_maps({p}, st, temp_path("x.png")), Error);
  try {
    render_heat_maps({ramp_panel()}, st, "/nonexistent-dir/x.png");
    ADD_FAILURE() << "no error for an unwritable path";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kIo);
  }
}

TEST(HeatMap, NiceTicksAreRoundAndInside) {
  EXPECT_EQ(nice_ticks(0, 10), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(nice_ticks(7.0, 13.6), (std::vector<double>{8, 10, 12}));
  const auto t = nice_ticks(-4, 4);
  EXPECT_NE(std::find(t.begin(), t.end(), 0.0), t.end());
  EXPECT_TRUE(nice_ticks(1, 1).empty());
}

}  // namespace heat_map_test
}  // namespace magbrush
