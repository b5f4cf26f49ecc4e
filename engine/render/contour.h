// Iso-lines of a scalar field on a regular grid (marching squares).
#pragma once

#include <array>
#include <vector>

namespace magbrush {

// A scalar field on a regular grid: values[j * x.size() + i] at (x[i], y[j]); x and y
// increasing. NaN marks "no data" (cells touching a NaN produce no contour).
struct ScalarGrid {
  std::vector<double> x, y;
  std::vector<double> values;
  double at(std::size_t i, std::size_t j) const { return values[j * x.size() + i]; }
};

struct Segment {
  std::array<double, 2> a, b;  // end points (x, y)
};

// Line segments of the level set {value = level}, linear interpolation along cell edges.
// Saddle cells are split by the cell-centre average. REQUIRES values.size() == x.size() * y.size().
std::vector<Segment> contour_segments(const ScalarGrid& grid, double level);

}  // namespace magbrush
