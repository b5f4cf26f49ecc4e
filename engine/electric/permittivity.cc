#include "electric/permittivity.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {

const char* mixing_rule_name(MixingRule rule) {
  switch (rule) {
    case MixingRule::kMaxwellGarnett:
      return "maxwell_garnett";
    case MixingRule::kLichtenecker:
      return "lichtenecker";
    case MixingRule::kBruggeman:
      return "bruggeman";
  }
  return "unknown";
}

MixingRule parse_mixing_rule(const std::string& name) {
  for (MixingRule r :
       {MixingRule::kMaxwellGarnett, MixingRule::kLichtenecker, MixingRule::kBruggeman}) {
    if (name == mixing_rule_name(r)) return r;
  }
  throw Error(Code::kInvalidInput,
              "mixing rule \"" + name +
                  "\" is unknown; use \"maxwell_garnett\", \"lichtenecker\" or \"bruggeman\"",
              Where{.model = "electric"});
}

double mix_permittivity(double f, double eps_p, MixingRule rule) {
  switch (rule) {
    case MixingRule::kMaxwellGarnett: {
      // Maxwell Garnett for spheres in a host of eps = 1 (Sihvola 1999, "Electromagnetic
      // mixing formulas and applications", ch. 3): (e - 1)/(e + 2) = f (eps_p - 1)/(eps_p + 2).
      const double beta = (eps_p - 1.0) / (eps_p + 2.0);
      return 1.0 + 3.0 * f * beta / (1.0 - f * beta);
    }
    case MixingRule::kLichtenecker:
      return std::pow(eps_p, f);  // log e = f log eps_p + (1 - f) log 1
    case MixingRule::kBruggeman: {
      // Multiply out f (p - e)(1 + 2e) + (1 - f)(1 - e)(p + 2e) = 0:
      //   -2 e^2 + e [ (3f - 1) p + 2 - 3f ] + p = 0, take the positive root.
      const double b = (3.0 * f - 1.0) * eps_p + 2.0 - 3.0 * f;
      return (b + std::sqrt(b * b + 8.0 * eps_p)) / 4.0;
    }
  }
  return 1.0;
}

namespace {

// Q(X, Y) = integral over [0, X] x [0, Y] of sqrt(r^2 - x^2 - y^2)_+ for X, Y >= 0, i.e. a
// quarter of the chord-length integral. With the corner inside the disc (X^2 + Y^2 <= r^2)
// and Z = sqrt(r^2 - X^2 - Y^2), the antiderivative (checked by differentiation:
// d^2 Q / dX dY = Z, and Q(0, Y) = Q(X, 0) = 0) is
//   Q = [2 X Y Z + X (3r^2 - X^2) atan(Y/Z) + Y (3r^2 - Y^2) atan(X/Z)
//        - 2 r^3 atan(X Y / (r Z))] / 6.
// With the corner outside the disc, split at Xc = sqrt(r^2 - Y^2): beyond Xc the whole quarter
// chord lies in [0, Y] and contributes int pi (r^2 - x^2)/4 dx.
double quarter_inside(double X, double Y, double r) {
  const double Z = std::sqrt(std::max(r * r - X * X - Y * Y, 0.0));
  return (2.0 * X * Y * Z + X * (3.0 * r * r - X * X) * std::atan2(Y, Z) +
          Y * (3.0 * r * r - Y * Y) * std::atan2(X, Z) -
          2.0 * r * r * r * std::atan2(X * Y, r * Z)) /
         6.0;
}

double quarter_volume(double X, double Y, double r) {
  X = std::min(X, r);
  Y = std::min(Y, r);
  if (X * X + Y * Y <= r * r) return quarter_inside(X, Y, r);
  if (Y > X) std::swap(X, Y);  // Q is symmetric; split along the longer side
  const double xc = std::sqrt(r * r - Y * Y);
  const auto full = [r](double x) { return 0.25 * kPi * (r * r * x - x * x * x / 3.0); };
  return quarter_inside(xc, Y, r) + full(X) - full(xc);
}

// W(X, Y) = integral over [0, X] x [0, Y] (signed: odd in X and in Y) of the chord length.
double corner_volume(double X, double Y, double r) {
  const double s = (X < 0 ? -1.0 : 1.0) * (Y < 0 ? -1.0 : 1.0);
  return 2.0 * s * quarter_volume(std::abs(X), std::abs(Y), r);
}

// Area analogue: integral over [0, X] x [0, Y] of the disc indicator, X, Y >= 0.
double quarter_area(double X, double Y, double r) {
  X = std::min(X, r);
  Y = std::min(Y, r);
  if (X * X + Y * Y <= r * r) return X * Y;
  if (Y > X) std::swap(X, Y);
  const double xc = std::sqrt(r * r - Y * Y);
  // int sqrt(r^2 - x^2) dx = (x sqrt(r^2 - x^2) + r^2 asin(x / r)) / 2
  const auto seg = [r](double x) {
    return 0.5 * (x * std::sqrt(std::max(r * r - x * x, 0.0)) +
                  r * r * std::asin(std::clamp(x / r, -1.0, 1.0)));
  };
  return xc * Y + seg(X) - seg(xc);
}

double corner_area(double X, double Y, double r) {
  const double s = (X < 0 ? -1.0 : 1.0) * (Y < 0 ? -1.0 : 1.0);
  return s * quarter_area(std::abs(X), std::abs(Y), r);
}

// Inclusion-exclusion over the four corners of the rectangle, relative to the centre. The
// constant and one-variable parts of the cumulative integral cancel in this difference, so
// the odd corner function is enough.
template <typename Corner>
double rectangle_integral(Corner corner, double cx, double cy, double r, double x0, double x1,
                          double y0, double y1) {
  const double a0 = x0 - cx, a1 = x1 - cx, b0 = y0 - cy, b1 = y1 - cy;
  const double v = corner(a1, b1, r) - corner(a0, b1, r) - corner(a1, b0, r) + corner(a0, b0, r);
  return std::max(v, 0.0);
}

// Index range of cells overlapped by [lo, hi] along one axis, clipped to [0, n).
std::pair<int, int> cell_range(double lo, double hi, double origin, double h, int n) {
  const int a = std::max(0, static_cast<int>(std::floor((lo - origin) / h)));
  const int b = std::min(n - 1, static_cast<int>(std::floor((hi - origin) / h)));
  return {a, b};
}

}  // namespace

double sphere_column_volume_m3(double cx, double cy, double r, double x0, double x1, double y0,
                               double y1) {
  return rectangle_integral(corner_volume, cx, cy, r, x0, x1, y0, y1);
}

double disc_rectangle_area_m2(double cx, double cy, double r, double x0, double x1, double y0,
                              double y1) {
  return rectangle_integral(corner_area, cx, cy, r, x0, x1, y0, y1);
}

Grid2D carrier_volume_fraction(const GridLayout& g, const std::vector<Vec3>& centres_m,
                               const std::vector<double>& radii_m, double slab_length_m) {
  g.validate();
  require_positive("slab_length_m", slab_length_m);
  if (centres_m.size() != radii_m.size()) {
    throw Error(Code::kInvalidInput,
                "carrier centres (" + std::to_string(centres_m.size()) + ") and radii (" +
                    std::to_string(radii_m.size()) + ") differ in count",
                Where{.model = "electric"});
  }
  for (std::size_t k = 0; k < radii_m.size(); ++k) {
    require_positive("carrier radius_m", radii_m[k]);
    if (2.0 * radii_m[k] > slab_length_m) {
      throw Error(Code::kInvalidInput,
                  "carrier diameter " + std::to_string(2.0 * radii_m[k]) +
                      " m exceeds the slab length " + std::to_string(slab_length_m) + " m",
                  Where{.particle = static_cast<std::int64_t>(k), .model = "electric"});
    }
    if (!centres_m[k].allFinite()) {
      throw Error(Code::kNonFinite, "carrier centre",
                  Where{.particle = static_cast<std::int64_t>(k), .model = "electric"});
    }
  }
  const double h = g.spacing_m;
  const double column_m3 = h * h * slab_length_m;
  const int n = static_cast<int>(radii_m.size());
  // Each sphere's contributions go to its own list first (in parallel), then are added in
  // sphere order, so the result does not depend on the thread count.
  struct Piece {
    std::size_t cell;
    double fraction;
  };
  std::vector<std::vector<Piece>> pieces(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (int k = 0; k < n; ++k) {
    const double cx = centres_m[k].x(), cy = centres_m[k].y(), r = radii_m[k];
    const auto [i0, i1] = cell_range(cx - r, cx + r, g.x_min_m, h, g.nx);
    const auto [j0, j1] = cell_range(cy - r, cy + r, g.y_min_m, h, g.ny);
    if (i0 > i1 || j0 > j1) continue;  // wholly outside the grid
    // The corner function at every grid node of the sphere's cells, once: each cell is the
    // inclusion-exclusion of its four corners (as in sphere_column_volume_m3).
    const int ni = i1 - i0 + 2, nj = j1 - j0 + 2;
    std::vector<double> w(static_cast<std::size_t>(ni) * nj);
    for (int b = 0; b < nj; ++b) {
      const double y = g.y_min_m + (j0 + b) * h - cy;
      for (int a = 0; a < ni; ++a) {
        w[static_cast<std::size_t>(b) * ni + a] =
            corner_volume(g.x_min_m + (i0 + a) * h - cx, y, r);
      }
    }
    pieces[k].reserve(static_cast<std::size_t>(ni - 1) * (nj - 1));
    for (int b = 0; b + 1 < nj; ++b) {
      for (int a = 0; a + 1 < ni; ++a) {
        const std::size_t c = static_cast<std::size_t>(b) * ni + a;
        const double v = w[c + ni + 1] - w[c + ni] - w[c + 1] + w[c];
        if (v > 0.0) pieces[k].push_back({g.index(i0 + a, j0 + b), v / column_m3});
      }
    }
  }
  Grid2D f(g, 0.0);
  for (const auto& list : pieces) {
    for (const Piece& p : list) f.values()[p.cell] += p.fraction;
  }
  for (double& v : f.values()) v = std::min(v, 1.0);
  return f;
}

Grid2D carrier_permittivity(const GridLayout& g, const std::vector<Vec3>& centres_m,
                            const std::vector<double>& radii_m, double slab_length_m,
                            double eps_r_carrier, MixingRule rule) {
  require_range("carrier relative permittivity eps_r", eps_r_carrier, 1.0, 1e6);
  Grid2D eps = carrier_volume_fraction(g, centres_m, radii_m, slab_length_m);
  for (double& v : eps.values()) v = mix_permittivity(v, eps_r_carrier, rule);
  return eps;
}

Grid2D disc_permittivity(const GridLayout& g, double cx, double cy, double r, double eps_r_disc,
                         MixingRule rule) {
  g.validate();
  require_positive("disc radius_m", r);
  require_range("disc relative permittivity eps_r", eps_r_disc, 1.0, 1e6);
  const double h = g.spacing_m;
  Grid2D eps(g, 1.0);
  const auto [i0, i1] = cell_range(cx - r, cx + r, g.x_min_m, h, g.nx);
  const auto [j0, j1] = cell_range(cy - r, cy + r, g.y_min_m, h, g.ny);
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const double x0 = g.x_min_m + i * h, y0 = g.y_min_m + j * h;
      const double f =
          std::min(disc_rectangle_area_m2(cx, cy, r, x0, x0 + h, y0, y0 + h) / (h * h), 1.0);
      eps(i, j) = mix_permittivity(f, eps_r_disc, rule);
    }
  }
  return eps;
}

}  // namespace magbrush
