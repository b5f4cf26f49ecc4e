#include "magnetics/field_map.h"

#include <cmath>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {
namespace {
constexpr double kExactWithinSpacings = 4.0;

FieldSample from_f_and_fprime(double fr, double fi, double gr, double gi) {
  // f = B_x - i B_y; f' = p + i q: dBx/dx = p, dBx/dy = dBy/dx = -q, dBy/dy = -p.
  FieldSample s;
  s.B_T = Vec3(fr, -fi, 0.0);
  s.grad_B_T_per_m(0, 0) = gr;
  s.grad_B_T_per_m(0, 1) = -gi;
  s.grad_B_T_per_m(1, 0) = -gi;
  s.grad_B_T_per_m(1, 1) = -gr;
  return s;
}
}  // namespace

FieldMap::FieldMap(std::shared_ptr<const MagnetAssembly> source, const FieldMapGrid& grid,
                   FieldInterpolation interpolation, int taylor_order)
    : source_(std::move(source)), grid_(grid), interpolation_(interpolation), order_(taylor_order) {
  if (!source_) throw Error(Code::kInternal, "FieldMap needs a source field");
  require_positive("field map spacing_m", grid.spacing_m);
  if (!(grid.x_max_m > grid.x_min_m) || !(grid.y_max_m > grid.y_min_m))
    throw Error(Code::kInvalidInput,
                "field map box is empty: need x_max_m > x_min_m and y_max_m > y_min_m");
  require_range("field map taylor_order", taylor_order, 1, 6);
  const double h = grid.spacing_m;
  nx_ = static_cast<long>(std::floor((grid.x_max_m - grid.x_min_m) / h)) + 1;
  ny_ = static_cast<long>(std::floor((grid.y_max_m - grid.y_min_m) / h)) + 1;
  require_range("field map node count", static_cast<double>(nx_) * static_cast<double>(ny_), 1.0,
                5e7);
  inv_h_ = 1.0 / h;
  const std::size_t n = node_count();
  exact_only_.assign(n, 0);
  if (interpolation_ == FieldInterpolation::kTaylor)
    taylor_.assign(n * (order_ + 1), 0.0);
  else
    bilinear_.assign(n * 4, 0.0);

  // Nodes are independent (each writes only its own slots): rows in parallel, same result for
  // any thread count.
  const std::vector<MagnetBlock>& blocks = source_->blocks();
#pragma omp parallel for schedule(static)
  for (long j = 0; j < ny_; ++j) {
    std::complex<double> d[8];
    for (long i = 0; i < nx_; ++i) {
      const std::size_t node = static_cast<std::size_t>(j) * nx_ + i;
      const double x = grid.x_min_m + i * h, y = grid.y_min_m + j * h;
      bool near = false;
      for (const MagnetBlock& b : blocks)
        if (b.distance_m(Vec2(x, y)) < kExactWithinSpacings * h) near = true;
      if (near) {
        exact_only_[node] = 1;
        continue;
      }
      const int order = interpolation_ == FieldInterpolation::kTaylor ? order_ : 1;
      source_->complex_derivatives(x, y, order, d);
      if (interpolation_ == FieldInterpolation::kTaylor) {
        double inv_fact = 1.0;
        for (int k = 0; k <= order_; ++k) {
          if (k > 0) inv_fact /= k;
          taylor_[node * (order_ + 1) + k] = d[k] * inv_fact;
        }
      } else {
        double* b = &bilinear_[node * 4];
        b[0] = d[0].real();   // B_x
        b[1] = -d[0].imag();  // B_y
        b[2] = d[1].real();   // dB_x/dx
        b[3] = -d[1].imag();  // dB_x/dy
      }
    }
  }
}

std::size_t FieldMap::memory_bytes() const {
  return taylor_.size() * sizeof(std::complex<double>) + bilinear_.size() * sizeof(double) +
         exact_only_.size();
}

FieldSample FieldMap::sample(const Vec3& x_m) const {
  return interpolation_ == FieldInterpolation::kTaylor ? sample_taylor(x_m) : sample_bilinear(x_m);
}

void FieldMap::sample_many(const std::vector<Vec3>& x_m, std::vector<FieldSample>& out) const {
  out.resize(x_m.size());
  if (interpolation_ == FieldInterpolation::kTaylor) {
    for (std::size_t k = 0; k < x_m.size(); ++k) out[k] = sample_taylor(x_m[k]);
  } else {
    for (std::size_t k = 0; k < x_m.size(); ++k) out[k] = sample_bilinear(x_m[k]);
  }
}

FieldSample FieldMap::sample_taylor(const Vec3& x_m) const {
  const double u = (x_m.x() - grid_.x_min_m) * inv_h_;
  const double v = (x_m.y() - grid_.y_min_m) * inv_h_;
  const double ui = std::nearbyint(u), vi = std::nearbyint(v);
  if (!(ui >= 0.0 && ui < static_cast<double>(nx_) && vi >= 0.0 && vi < static_cast<double>(ny_)))
    return source_->sample(x_m);  // also catches NaN positions
  const std::size_t node = static_cast<std::size_t>(vi) * nx_ + static_cast<std::size_t>(ui);
  if (exact_only_[node]) return source_->sample(x_m);
  const double h = grid_.spacing_m;
  const double wr = (u - ui) * h, wi = (v - vi) * h;  // w = z - z_node
  const std::complex<double>* c = &taylor_[node * (order_ + 1)];
  // Horner for f = sum c_k w^k and f' = sum k c_k w^(k-1), in real arithmetic.
  double fr = c[order_].real(), fi = c[order_].imag();
  double gr = order_ * c[order_].real(), gi = order_ * c[order_].imag();
  for (int k = order_ - 1; k >= 0; --k) {
    const double tr = fr * wr - fi * wi, ti = fr * wi + fi * wr;
    fr = tr + c[k].real();
    fi = ti + c[k].imag();
    if (k >= 1) {
      const double sr = gr * wr - gi * wi, si = gr * wi + gi * wr;
      gr = sr + k * c[k].real();
      gi = si + k * c[k].imag();
    }
  }
  return from_f_and_fprime(fr, fi, gr, gi);
}

FieldSample FieldMap::sample_bilinear(const Vec3& x_m) const {
  const double u = (x_m.x() - grid_.x_min_m) * inv_h_;
  const double v = (x_m.y() - grid_.y_min_m) * inv_h_;
  const double uf = std::floor(u), vf = std::floor(v);
  if (!(uf >= 0.0 && uf < static_cast<double>(nx_ - 1) && vf >= 0.0 &&
        vf < static_cast<double>(ny_ - 1)))
    return source_->sample(x_m);
  const std::size_t i = static_cast<std::size_t>(uf), j = static_cast<std::size_t>(vf);
  const std::size_t n00 = j * nx_ + i, n10 = n00 + 1, n01 = n00 + nx_, n11 = n01 + 1;
  if (exact_only_[n00] | exact_only_[n10] | exact_only_[n01] | exact_only_[n11])
    return source_->sample(x_m);
  const double a = u - uf, b = v - vf;
  const double w00 = (1 - a) * (1 - b), w10 = a * (1 - b), w01 = (1 - a) * b, w11 = a * b;
  double q[4];
  for (int k = 0; k < 4; ++k)
    q[k] = w00 * bilinear_[n00 * 4 + k] + w10 * bilinear_[n10 * 4 + k] +
           w01 * bilinear_[n01 * 4 + k] + w11 * bilinear_[n11 * 4 + k];
  FieldSample s;
  s.B_T = Vec3(q[0], q[1], 0.0);
  s.grad_B_T_per_m(0, 0) = q[2];
  s.grad_B_T_per_m(0, 1) = q[3];
  s.grad_B_T_per_m(1, 0) = q[3];
  s.grad_B_T_per_m(1, 1) = -q[2];
  return s;
}

FieldMapGrid annulus_grid(const RollGeometry& geometry, double thickness_m, double angle_min_deg,
                          double angle_max_deg, double spacing_m) {
  require_positive("annulus thickness_m", thickness_m);
  require_positive("annulus spacing_m", spacing_m);
  if (!(angle_max_deg > angle_min_deg))
    throw Error(Code::kInvalidInput, "annulus_grid: angle_max_deg must exceed angle_min_deg");
  const double r0 = geometry.magnet_roll_radius_m, r1 = r0 + thickness_m;
  FieldMapGrid g;
  g.spacing_m = spacing_m;
  g.x_min_m = g.y_min_m = 1e300;
  g.x_max_m = g.y_max_m = -1e300;
  auto add = [&](double x, double y) {
    g.x_min_m = std::min(g.x_min_m, x);
    g.x_max_m = std::max(g.x_max_m, x);
    g.y_min_m = std::min(g.y_min_m, y);
    g.y_max_m = std::max(g.y_max_m, y);
  };
  const int steps = 720;
  for (int k = 0; k <= steps; ++k) {
    const double t = (angle_min_deg + (angle_max_deg - angle_min_deg) * k / steps) * kPi / 180.0;
    add(r0 * std::cos(t), r0 * std::sin(t));
    add(r1 * std::cos(t), r1 * std::sin(t));
  }
  g.x_min_m -= spacing_m;
  g.y_min_m -= spacing_m;
  g.x_max_m += spacing_m;
  g.y_max_m += spacing_m;
  return g;
}

std::shared_ptr<const FieldMap> make_sector_field(const MagnetConfig& config,
                                                  const RollGeometry& geometry,
                                                  double sector_start_deg, double sector_end_deg,
                                                  double thickness_m, bool include_counter) {
  constexpr double kSpacing_m = 5e-5;
  constexpr int kOrder = 4;
  auto exact =
      std::make_shared<MagnetAssembly>(make_magnet_assembly(config, geometry, include_counter));
  return std::make_shared<FieldMap>(
      exact,
      annulus_grid(geometry, thickness_m, sector_start_deg - 2, sector_end_deg + 2, kSpacing_m),
      FieldInterpolation::kTaylor, kOrder);
}

}  // namespace magbrush
