#include "magnetics/far_field.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "core/error.h"
#include "magnetics/dipole_pair.h"
#include "magnetics/dipole_sum.h"

namespace magbrush {

namespace {

// Square columns of the cross-section: cell index per carrier and the carriers of each cell.
struct Columns {
  double size_m = 0.0;
  double x0 = 0.0, y0 = 0.0;
  int nx = 1, ny = 1;
  std::vector<int> cx, cy;                 // per carrier
  std::vector<std::uint32_t> start, list;  // carriers of cell c: list[start[c] .. start[c+1])
  std::vector<int> occupied;               // cells that hold carriers
  std::vector<Vec3> moment;                // summed moment per cell
  std::vector<Vec3> centre;                // mean position per cell (x, y)

  Columns(const std::vector<Vec3>& x, const std::vector<Vec3>& m, double size)
      : size_m(size), cx(x.size()), cy(x.size()) {
    double x1 = -std::numeric_limits<double>::infinity(), y1 = x1;
    x0 = y0 = std::numeric_limits<double>::infinity();
    for (const Vec3& p : x) {
      x0 = std::min(x0, p.x());
      y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x());
      y1 = std::max(y1, p.y());
    }
    nx = static_cast<int>(std::floor((x1 - x0) / size)) + 1;
    ny = static_cast<int>(std::floor((y1 - y0) / size)) + 1;
    const std::size_t cells = static_cast<std::size_t>(nx) * ny;
    std::vector<std::uint32_t> count(cells + 1, 0);
    for (std::size_t i = 0; i < x.size(); ++i) {
      cx[i] = std::min(nx - 1, static_cast<int>((x[i].x() - x0) / size));
      cy[i] = std::min(ny - 1, static_cast<int>((x[i].y() - y0) / size));
      ++count[index(cx[i], cy[i]) + 1];
    }
    start.assign(cells + 1, 0);
    for (std::size_t c = 0; c < cells; ++c) start[c + 1] = start[c] + count[c + 1];
    list.resize(x.size());
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    moment.assign(cells, Vec3::Zero());
    centre.assign(cells, Vec3::Zero());
    for (std::size_t i = 0; i < x.size(); ++i) {  // ascending: each cell's list is sorted
      const std::size_t c = index(cx[i], cy[i]);
      list[fill[c]++] = static_cast<std::uint32_t>(i);
      moment[c] += m[i];
      centre[c] += Vec3(x[i].x(), x[i].y(), 0.0);
    }
    for (std::size_t c = 0; c < cells; ++c) {
      const std::uint32_t k = start[c + 1] - start[c];
      if (k == 0) continue;
      centre[c] /= static_cast<double>(k);
      occupied.push_back(static_cast<int>(c));
    }
  }
  std::size_t index(int ix, int iy) const { return static_cast<std::size_t>(iy) * nx + ix; }
};

// The images of a pair summed directly in the gradient table: +-1 and +-2; those beyond as the
// derivative of dipole_sum.h's tail, by central differences of step kTailStep L (their error,
// ~ kTailStep^2, and rounding's, ~ 1e-16 / kTailStep, both far below the table's ~1e-3).
constexpr int kGradientImages = 2;
constexpr double kTailStep = 1e-4;

}  // namespace

AxialImageTable::AxialImageTable(double period_m, double rho_max_m, int nodes_per_period,
                                 bool with_gradient)
    : h_(period_m / nodes_per_period), stride_(with_gradient ? 8 : 4) {
  require_range("axial image table period_m", period_m, 1e-9, 1.0);
  require_range("axial image table rho_max_m", rho_max_m, 0.0, 1e3 * period_m);
  require_range("axial image table nodes_per_period", nodes_per_period, 4, 4096);
  nr_ = static_cast<int>(std::ceil(rho_max_m / h_)) + 2;  // up to rho_max + h, and one beyond
  nz_ = nodes_per_period / 2 + 2;                         // |z| in [0, L/2], and one beyond
  node_.assign(static_cast<std::size_t>(nr_) * nz_ * stride_, 0.0);
  auto set = [&](int ir, int iz, std::size_t offset, const std::array<double, 4>& v) {
    std::copy(v.begin(), v.end(),
              node_.begin() + static_cast<std::ptrdiff_t>(index(ir, iz) + offset));
  };
  auto on_axis = [&](int iz, std::size_t k) {  // see below
    return (4.0 * node_[index(1, iz) + k] - node_[index(2, iz) + k]) / 3.0;
  };
  const Vec3 ez(0, 0, period_m);
  // T_images at (rho, 0, z): T(0, 0) = a rho^2 - b, T(1, 1) = -b, T(2, 2) = c - b, T(0, 2) = e rho.
  auto images = [&](double rho, double z) {
    const Vec3 d(rho, 0.0, z);
    return Mat3(dipole_tensor_per_m3(d + ez) + dipole_tensor_per_m3(d - ez) +
                image_tail_tensor_per_m3(d, period_m, 1));
  };
  // On the axis the coefficients that multiply powers of r are limits (rho^2 a and rho e vanish
  // there; for the gradient, rho^3 A, rho B and rho^2 D): extrapolated quadratically in rho from
  // the next two nodes (they are even in rho; error O(h^2), like the interpolation's).
  for (int iz = 0; iz < nz_; ++iz) {
    const double z = iz * h_;
    for (int ir = 1; ir < nr_; ++ir) {
      const double rho = ir * h_;
      const Mat3 t = images(rho, z);
      const double b = -t(1, 1);
      set(ir, iz, 0, {(t(0, 0) + b) / (rho * rho), b, t(2, 2) + b, t(0, 2) / rho});
    }
    const Mat3 t0 = images(0.0, z);
    set(0, iz, 0, {on_axis(iz, 0), -t0(1, 1), t0(2, 2) - t0(1, 1), on_axis(iz, 3)});
  }
  if (!with_gradient) return;
  // S at (rho, 0, z): S_xxx = A rho^3 + 3 B rho, S_yyx = B rho, S_xxz = D rho^2 + E, S_yyz = E;
  // S_abx and S_abz are the gradients of the field of unit moments along x and z.
  auto gradients = [&](double rho, double z, Mat3& sx, Mat3& sz) {
    const Vec3 d(rho, 0.0, z);
    sx.setZero();
    sz.setZero();
    for (int k = 1; k <= kGradientImages; ++k) {
      for (const double sign : {1.0, -1.0}) {
        sx += dipole_field_gradient_T_per_m(Vec3::UnitX(), d + sign * k * ez);
        sz += dipole_field_gradient_T_per_m(Vec3::UnitZ(), d + sign * k * ez);
      }
    }
    sx /= kMu0Over4Pi;
    sz /= kMu0Over4Pi;
    // The tail's: S_abx = d_x T_ab and S_abz = d_z T_ab (S is symmetric in all its indices).
    const double step = kTailStep * period_m;
    auto tail = [&](const Vec3& p) {
      return image_tail_tensor_per_m3(p, period_m, kGradientImages);
    };
    sx += (tail(d + Vec3(step, 0, 0)) - tail(d - Vec3(step, 0, 0))) / (2.0 * step);
    sz += (tail(d + Vec3(0, 0, step)) - tail(d - Vec3(0, 0, step))) / (2.0 * step);
  };
  for (int iz = 0; iz < nz_; ++iz) {
    const double z = iz * h_;
    Mat3 sx, sz;
    for (int ir = 1; ir < nr_; ++ir) {
      const double rho = ir * h_;
      gradients(rho, z, sx, sz);
      const double B = sx(1, 1) / rho, E = sz(1, 1);
      set(ir, iz, 4,
          {(sx(0, 0) - 3.0 * B * rho) / (rho * rho * rho), B, (sz(0, 0) - E) / (rho * rho), E});
    }
    gradients(0.0, z, sx, sz);
    set(0, iz, 4, {on_axis(iz, 4), on_axis(iz, 5), on_axis(iz, 6), sz(1, 1)});
  }
}

template <bool kGradient>
Vec3 AxialImageTable::lookup(const Vec3& d, const Vec3& m, Mat3* gradient) const {
  const double rho2 = d.x() * d.x() + d.y() * d.y();
  const double fr = std::sqrt(rho2) / h_;
  const double az = std::abs(d.z());
  const double fz = az / h_;
  const int ir = std::min(static_cast<int>(fr), nr_ - 2);
  const int iz = std::min(static_cast<int>(fz), nz_ - 2);
  const double wr = fr - ir, wz = fz - iz;
  auto interpolate = [&](std::size_t offset) {
    const double* n00 = node_.data() + index(ir, iz) + offset;
    const double* n10 = node_.data() + index(ir + 1, iz) + offset;
    const double* n01 = node_.data() + index(ir, iz + 1) + offset;
    const double* n11 = node_.data() + index(ir + 1, iz + 1) + offset;
    std::array<double, 4> v;
    for (int k = 0; k < 4; ++k) {
      v[k] = (1 - wz) * ((1 - wr) * n00[k] + wr * n10[k]) + wz * ((1 - wr) * n01[k] + wr * n11[k]);
    }
    return v;
  };
  const std::array<double, 4> v = interpolate(0);
  const double e = d.z() < 0 ? -v[3] : v[3];  // odd in z
  const double rm = d.x() * m.x() + d.y() * m.y();
  if constexpr (kGradient) {
    const std::array<double, 4> w = interpolate(4);
    const double sign = d.z() < 0 ? -1.0 : 1.0;  // D and E are odd in z
    const double A = w[0], B = w[1], D = sign * w[2], E = sign * w[3];
    const double b_plus_c = -A * rho2 - 4.0 * B, three_e_plus_f = -D * rho2 - 2.0 * E;
    const double rx = d.x(), ry = d.y(), mz = m.z();
    // G_ab = S_abc m_c with S above (r_z = 0): the in-plane block, the (a, z) column, and G_zz.
    const double arm_dmz = A * rm + D * mz;
    const double xz = b_plus_c * mz + D * rm;
    Mat3 g;
    g(0, 0) = arm_dmz * rx * rx + B * (2.0 * rx * m.x() + rm) + E * mz;
    g(1, 1) = arm_dmz * ry * ry + B * (2.0 * ry * m.y() + rm) + E * mz;
    g(0, 1) = g(1, 0) = arm_dmz * rx * ry + B * (rx * m.y() + ry * m.x());
    g(0, 2) = g(2, 0) = xz * rx + E * m.x();
    g(1, 2) = g(2, 1) = xz * ry + E * m.y();
    g(2, 2) = b_plus_c * rm + three_e_plus_f * mz;
    *gradient += kMu0Over4Pi * g;
  }
  return kMu0Over4Pi * Vec3(v[0] * d.x() * rm - v[1] * m.x() + e * d.x() * m.z(),
                            v[0] * d.y() * rm - v[1] * m.y() + e * d.y() * m.z(),
                            (v[2] - v[1]) * m.z() + e * rm);
}

Vec3 AxialImageTable::field_T(const Vec3& d, const Vec3& m) const {
  return lookup<false>(d, m, nullptr);
}

Vec3 AxialImageTable::field_T(const Vec3& d, const Vec3& m, Mat3& gradient) const {
  if (stride_ < 8) {
    throw Error(Code::kInternal, "axial image table: built without the gradient");
  }
  return lookup<true>(d, m, &gradient);
}

std::vector<Vec3> far_dipole_field_T(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                     const std::vector<Vec3>& m, const FarFieldOptions& o,
                                     std::vector<Mat3>* gradient) {
  const std::size_t n = x.size();
  if (radius.size() != n || m.size() != n) {
    throw Error(Code::kInvalidInput, "far field: positions, radii and moments differ in length (" +
                                         std::to_string(n) + ", " + std::to_string(radius.size()) +
                                         ", " + std::to_string(m.size()) + ")");
  }
  require_range("far field cutoff_diameters", o.cutoff_diameters, 1.0, 1.0e6);
  require_range("far field axial_period_m", o.axial_period_m, 1e-9, 1.0);
  require_range("far field cell_diameters", o.cell_diameters, 0.1, 1.0e4);
  require_range("far field stencil_cells", o.stencil_cells, 0, 1000);
  if (o.stencil_cells * o.cell_diameters < o.cutoff_diameters) {
    // A near pair outside the stencil would be counted again in its column's line dipole.
    throw Error(Code::kInvalidInput, "far field: the stencil (" + std::to_string(o.stencil_cells) +
                                         " cells of " + std::to_string(o.cell_diameters) +
                                         " diameters) must reach the cutoff (" +
                                         std::to_string(o.cutoff_diameters) + " diameters)");
  }
  std::vector<Vec3> out(n, Vec3::Zero());
  if (gradient) gradient->assign(n, Mat3::Zero());
  if (n == 0) return out;
  const double L = o.axial_period_m;
  double r_max = 0.0;
  for (double r : radius) r_max = std::max(r_max, r);
  const Columns col(x, m, o.cell_diameters * 2.0 * r_max);
  const int s = o.stencil_cells;
  const Mat3 own = own_images_tensor_per_m3(L);
  // The stencil's columns reach (s + 1) cells from a carrier in x and in y.
  const AxialImageTable images(L, std::sqrt(2.0) * (s + 1) * col.size_m, 64, gradient != nullptr);

#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 b = kMu0Over4Pi * (own * m[i]);  // the carrier's own images (they move with it)
    Mat3 g = Mat3::Zero();
    // Columns within the stencil, pair by pair.
    for (int iy = std::max(0, col.cy[i] - s); iy <= std::min(col.ny - 1, col.cy[i] + s); ++iy) {
      for (int ix = std::max(0, col.cx[i] - s); ix <= std::min(col.nx - 1, col.cx[i] + s); ++ix) {
        const std::size_t c = col.index(ix, iy);
        for (std::uint32_t k = col.start[c]; k < col.start[c + 1]; ++k) {
          const std::uint32_t j = col.list[k];
          if (j == i) continue;
          Vec3 d = x[i] - x[j];
          d.z() -= L * std::nearbyint(d.z() / L);
          const double cut = o.cutoff_diameters * (radius[i] + radius[j]);
          const bool beyond = d.squaredNorm() >= cut * cut;
          if (gradient) {
            b += images.field_T(d, m[j], g);
            if (beyond) g += dipole_field_gradient_T_per_m(m[j], d);
          } else {
            b += images.field_T(d, m[j]);
          }
          if (beyond) b += kMu0Over4Pi * (dipole_tensor_per_m3(d) * m[j]);
        }
      }
    }
    // Every other column as a line dipole across the cross-section.
    for (int c : col.occupied) {
      const int ix = c % col.nx, iy = c / col.nx;
      if (std::abs(ix - col.cx[i]) <= s && std::abs(iy - col.cy[i]) <= s) continue;
      const double rx = x[i].x() - col.centre[c].x(), ry = x[i].y() - col.centre[c].y();
      const double rho2 = rx * rx + ry * ry;
      const double nx = rx / std::sqrt(rho2), ny = ry / std::sqrt(rho2);
      const Vec3& M = col.moment[c];
      const double mn = M.x() * nx + M.y() * ny;
      const double f = kMu0Over4Pi * 2.0 / (L * rho2);
      b += f * Vec3(2.0 * mn * nx - M.x(), 2.0 * mn * ny - M.y(), 0.0);
      if (gradient) {
        // d/drho of K (2 rho s / rho^4 - M / rho^2), s = rho . M, K = (mu_0 / 4 pi) 2 / L:
        // K [2 s I + 2 (rho M^T + M rho^T) - 8 s rho rho^T / rho^2] / rho^4 in the plane.
        const double K = kMu0Over4Pi * 2.0 / L, s_m = rx * M.x() + ry * M.y();
        const double inv4 = 1.0 / (rho2 * rho2);
        const double q = 8.0 * s_m / rho2;
        g(0, 0) += K * inv4 * (2.0 * s_m + 4.0 * rx * M.x() - q * rx * rx);
        g(1, 1) += K * inv4 * (2.0 * s_m + 4.0 * ry * M.y() - q * ry * ry);
        const double xy = K * inv4 * (2.0 * (rx * M.y() + M.x() * ry) - q * rx * ry);
        g(0, 1) += xy;
        g(1, 0) += xy;
      }
    }
    out[i] = b;
    if (gradient) (*gradient)[i] = g;
  }
  return out;
}

void FarFieldMap::update(const std::vector<Vec3>& x, const std::vector<Vec3>& far,
                         double relaxation) {
  if (x.empty()) return;
  int ix0 = std::numeric_limits<int>::max(), iy0 = ix0, ix1 = std::numeric_limits<int>::min(),
      iy1 = ix1;
  for (const Vec3& p : x) {
    const int ix = static_cast<int>(std::floor(p.x() / cell_));
    const int iy = static_cast<int>(std::floor(p.y() / cell_));
    ix0 = std::min(ix0, ix);
    iy0 = std::min(iy0, iy);
    ix1 = std::max(ix1, ix);
    iy1 = std::max(iy1, iy);
  }
  const int nx = ix1 - ix0 + 1, ny = iy1 - iy0 + 1;
  std::vector<Vec3> sum(static_cast<std::size_t>(nx) * ny, Vec3::Zero());
  std::vector<int> count(sum.size(), 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const int ix = static_cast<int>(std::floor(x[i].x() / cell_)) - ix0;
    const int iy = static_cast<int>(std::floor(x[i].y() / cell_)) - iy0;
    const std::size_t c = static_cast<std::size_t>(iy) * nx + ix;
    sum[c] += far[i];
    ++count[c];
  }
  std::vector<Vec3> value(sum.size(), Vec3::Zero());
  std::vector<std::uint8_t> held(sum.size(), 0);
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx + ix;
      if (count[c] == 0) continue;
      const Vec3 fresh = sum[c] / count[c];
      const int ox = ix + ix0 - ix0_, oy = iy + iy0 - iy0_;  // the same cell in the old map
      const bool old = ox >= 0 && oy >= 0 && ox < nx_ && oy < ny_ &&
                       held_[static_cast<std::size_t>(oy) * nx_ + ox];
      value[c] = old ? Vec3(value_[static_cast<std::size_t>(oy) * nx_ + ox] +
                            relaxation * (fresh - value_[static_cast<std::size_t>(oy) * nx_ + ox]))
                     : fresh;
      held[c] = 1;
    }
  }
  ix0_ = ix0;
  iy0_ = iy0;
  nx_ = nx;
  ny_ = ny;
  value_ = std::move(value);
  held_ = std::move(held);
  set_gradients();
}

template <class F>
double FarFieldMap::for_corners(double x, double y, F&& add) const {
  // Cell-centre coordinates: the centre of cell i is at (i + 1/2) h.
  const double fx = x / cell_ - 0.5 - ix0_, fy = y / cell_ - 0.5 - iy0_;
  const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  const double ux = fx - ix, uy = fy - iy;
  double w_sum = 0.0;
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      const int cx = ix + a, cy = iy + b;
      if (cx < 0 || cy < 0 || cx >= nx_ || cy >= ny_) continue;
      const std::size_t c = static_cast<std::size_t>(cy) * nx_ + cx;
      if (!held_[c]) continue;
      const double w = (a ? ux : 1.0 - ux) * (b ? uy : 1.0 - uy);
      add(c, w);
      w_sum += w;
    }
  }
  return w_sum;
}

Vec3 FarFieldMap::value_at(double x, double y) const {
  Vec3 acc = Vec3::Zero();
  const double w_sum = for_corners(x, y, [&](std::size_t c, double w) { acc += w * value_[c]; });
  return w_sum > 0.0 ? Vec3(acc / w_sum) : Vec3::Zero();
}

void FarFieldMap::set_gradients() {
  gx_.assign(value_.size(), Vec3::Zero());
  gy_.assign(value_.size(), Vec3::Zero());
  const double h = 0.5 * cell_;
  for (int iy = 0; iy < ny_; ++iy) {
    for (int ix = 0; ix < nx_; ++ix) {
      const std::size_t c = static_cast<std::size_t>(iy) * nx_ + ix;
      if (!held_[c]) continue;
      const double x = (ix0_ + ix + 0.5) * cell_, y = (iy0_ + iy + 0.5) * cell_;
      gx_[c] = (value_at(x + h, y) - value_at(x - h, y)) / (2 * h);
      gy_[c] = (value_at(x, y + h) - value_at(x, y - h)) / (2 * h);
    }
  }
}

FieldSample FarFieldMap::read(const Vec3& p) const {
  FieldSample s;
  if (empty()) return s;
  // value_at()'s weights, applied to the cells' values and gradients at once.
  Vec3 b = Vec3::Zero(), gx = Vec3::Zero(), gy = Vec3::Zero();
  const double w_sum = for_corners(p.x(), p.y(), [&](std::size_t c, double w) {
    b += w * value_[c];
    gx += w * gx_[c];
    gy += w * gy_[c];
  });
  if (w_sum <= 0.0) return s;
  s.B_T = b / w_sum;
  s.grad_B_T_per_m.col(0) = gx / w_sum;
  s.grad_B_T_per_m.col(1) = gy / w_sum;
  return s;
}

std::vector<double> FarFieldMap::save() const {
  std::vector<double> out{cell_, static_cast<double>(ix0_), static_cast<double>(iy0_),
                          static_cast<double>(nx_), static_cast<double>(ny_)};
  for (std::size_t c = 0; c < value_.size(); ++c) {
    out.insert(out.end(),
               {value_[c].x(), value_[c].y(), value_[c].z(), static_cast<double>(held_[c])});
  }
  return out;
}

void FarFieldMap::load(const std::vector<double>& s) {
  if (s.size() < 5) throw Error(Code::kIo, "checkpoint far-field map: too short");
  const std::size_t cells = static_cast<std::size_t>(s[3]) * static_cast<std::size_t>(s[4]);
  if (s.size() != 5 + 4 * cells) throw Error(Code::kIo, "checkpoint far-field map: wrong size");
  cell_ = s[0];
  ix0_ = static_cast<int>(s[1]);
  iy0_ = static_cast<int>(s[2]);
  nx_ = static_cast<int>(s[3]);
  ny_ = static_cast<int>(s[4]);
  value_.resize(cells);
  held_.resize(cells);
  for (std::size_t c = 0; c < cells; ++c) {
    value_[c] = Vec3(s[5 + 4 * c], s[6 + 4 * c], s[7 + 4 * c]);
    held_[c] = s[8 + 4 * c] != 0.0;
  }
  set_gradients();
}

}  // namespace magbrush
