#include "render/contour.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace magbrush {
namespace contour_test {

ScalarGrid grid(double lo, double hi, double h, double (*f)(double, double)) {
  ScalarGrid g;
  for (double v = lo; v <= hi + 1e-12; v += h) {
    g.x.push_back(v);
    g.y.push_back(v);
  }
  for (double y : g.y)
    for (double x : g.x) g.values.push_back(f(x, y));
  return g;
}

TEST(Contour, LinearFieldGivesExactStraightLine) {
  // Linear interpolation along cell edges is exact for a linear field: every end point lies
  // on x = 0.33 to rounding.
  const ScalarGrid g = grid(0, 1, 0.1, [](double x, double) { return x; });
  const auto segs = contour_segments(g, 0.33);
  ASSERT_EQ(segs.size(), 10u);  // one per row of cells
  for (const Segment& s : segs) {
    EXPECT_NEAR(s.a[0], 0.33, 1e-12);
    EXPECT_NEAR(s.b[0], 0.33, 1e-12);
  }
}

TEST(Contour, CircleLevelSetWithinInterpolationError) {
  // f = x^2 + y^2, level 1. Along an edge of length h, linear interpolation of the quadratic
  // errs by at most h^2 / 4 in f (f'' = 2), i.e. by h^2 / (8 r) in position (|grad f| = 2r).
  const double h = 0.05;
  const ScalarGrid g = grid(-1.5, 1.5, h, [](double x, double y) { return x * x + y * y; });
  const auto segs = contour_segments(g, 1.0);
  double length = 0;
  for (const Segment& s : segs) {
    for (const auto& p : {s.a, s.b}) EXPECT_NEAR(std::hypot(p[0], p[1]), 1.0, h * h / 8 * 1.001);
    length += std::hypot(s.b[0] - s.a[0], s.b[1] - s.a[1]);
  }
  // Chords of a circle: total length within (h^2/8) relative plus chord shortening (< 1e-3).
  EXPECT_NEAR(length, 2 * M_PI, 2e-3 * 2 * M_PI);
}

TEST(Contour, SaddleCellGivesTwoSegmentsAndNaNCellsNone) {
  ScalarGrid g{{0, 1}, {0, 1}, {1, 0, 1, 0}};  // corners (0,0)=1 (1,0)=0 (0,1)=1 (1,1)=0
  g.values = {1, 0, 0, 1};                     // diagonal saddle: (0,0) and (1,1) high
  EXPECT_EQ(contour_segments(g, 0.5).size(), 2u);
  g.values = {1, 0, std::nan(""), 1};
  EXPECT_TRUE(contour_segments(g, 0.5).empty());
  g.values = {1, 0, 0};
  EXPECT_THROW(contour_segments(g, 0.5), Error);
}

}  // namespace contour_test
}  // namespace magbrush
