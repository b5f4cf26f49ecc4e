// Scatter charts on log axes (render/scatter_chart.h): real files through cairo.
#include "render/scatter_chart.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace magbrush {
namespace scatter_chart_test {

namespace fs = std::filesystem;

ScatterChart chart() {
  ScatterChart c;
  c.title = "error against cost";
  c.x_label = "wall s per simulated ms";
  c.y_label = "largest deviation (%)";
  c.points.push_back({100.0, 0.5, "reference", Marker::kDiamond, {0.1, 0.55, 0.2, 1}, false});
  c.points.push_back({10.0, 3.0, "dt 5e-8", Marker::kDisc, {0.1, 0.3, 0.7, 1}, false});
  c.points.push_back({20.0, 8.0, "cutoff 1.5", Marker::kCircle, {0.1, 0.3, 0.7, 1}, false});
  c.points.push_back({2.0, 0.0, "dt 5e-7", Marker::kCross, {0.8, 0.1, 0.1, 1}, true});
  c.line = {{10.0, 3.0}, {100.0, 0.5}};
  c.line_label = "front";
  c.y_reference = 1.0;
  c.y_reference_label = "noise";
  c.edge_label = "failed";
  return c;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ScatterChart, WritesSvgWithOneMarkerPerPointInItsColour) {
  const fs::path out = fs::temp_directory_path() / "magbrush_scatter_chart_test.svg";
  render_scatter_chart(chart(), out.string());
  const std::string svg = slurp(out);
  fs::remove(out);
  ASSERT_NE(svg.find("<svg"), std::string::npos);
  // cairo writes one path per marker, in the marker's colour (the two blue ones, the red cross
  // on the top edge, the green diamond).
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (auto at = svg.find(what); at != std::string::npos; at = svg.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("rgb(10%,30%,70%)"), 2u);
  EXPECT_EQ(count("rgb(80%,10%,10%)"), 1u);
  EXPECT_EQ(count("rgb(10%,55%,20%)"), 1u);
}

TEST(ScatterChart, WritesPng) {
  const fs::path out = fs::temp_directory_path() / "magbrush_scatter_chart_test.png";
  render_scatter_chart(chart(), out.string());
  const std::string png = slurp(out);
  fs::remove(out);
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
}

TEST(ScatterChart, RefusesNoPointsAndNonPositiveCoordinates) {
  ScatterChart c = chart();
  const std::string path = (fs::temp_directory_path() / "magbrush_scatter_bad.svg").string();
  c.points.clear();
  EXPECT_THROW(render_scatter_chart(c, path), Error);
  c = chart();
  c.points[1].y = 0.0;  // not on the edge: log axis
  EXPECT_THROW(render_scatter_chart(c, path), Error);
  c = chart();
  EXPECT_THROW(render_scatter_chart(c, "chart.gif"), Error);
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace scatter_chart_test
}  // namespace magbrush
