// Grid2D: a cell-centred scalar field on a uniform square grid in the (x, y) cross-section.
//
// Cell (i, j), 0 <= i < nx, 0 <= j < ny, covers [x_min + i h, x_min + (i+1) h] x
// [y_min + j h, y_min + (j+1) h] and its value sits at the cell centre. Values are stored with i
// fastest (index = i + nx j). Grid2D is a plain value type: copyable, comparable by layout.
#pragma once

#include <cstddef>
#include <vector>

namespace magbrush {

struct GridLayout {
  int nx = 0;
  int ny = 0;
  double x_min_m = 0.0;
  double y_min_m = 0.0;
  double spacing_m = 0.0;  // h, the same in x and y

  double x_max_m() const { return x_min_m + nx * spacing_m; }
  double y_max_m() const { return y_min_m + ny * spacing_m; }
  double x_m(int i) const { return x_min_m + (i + 0.5) * spacing_m; }  // cell centre
  double y_m(int j) const { return y_min_m + (j + 0.5) * spacing_m; }
  std::size_t cell_count() const { return static_cast<std::size_t>(nx) * ny; }
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * nx + i; }
  bool operator==(const GridLayout&) const = default;

  // Throws Error(kInvalidInput) unless spacing_m > 0 (finite) and nx, ny >= 2.
  void validate() const;

  // The smallest grid of spacing h starting at (x_min, y_min) that covers the rectangle; the
  // upper edges move up to the next multiple of h. Throws on non-positive spacing or extent.
  static GridLayout covering(double x_min_m, double x_max_m, double y_min_m, double y_max_m,
                             double spacing_m);
};

class Grid2D {
 public:
  Grid2D() = default;
  explicit Grid2D(const GridLayout& layout, double value = 0.0);

  const GridLayout& layout() const { return layout_; }
  bool empty() const { return values_.empty(); }
  double& operator()(int i, int j) { return values_[layout_.index(i, j)]; }
  double operator()(int i, int j) const { return values_[layout_.index(i, j)]; }
  std::vector<double>& values() { return values_; }
  const std::vector<double>& values() const { return values_; }

  // Bilinear interpolation between cell centres; points outside the hull of the centres are
  // clamped to it (constant extension over the outer half cell).
  double interpolate(double x_m, double y_m) const;

 private:
  GridLayout layout_;
  std::vector<double> values_;
};

}  // namespace magbrush
