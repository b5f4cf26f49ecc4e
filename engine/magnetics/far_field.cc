#include "magnetics/far_field.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <complex>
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
AxialImageTable::At AxialImageTable::at(const Vec3& d) const {
  At c;
  c.rho2 = d.x() * d.x() + d.y() * d.y();
  const double fr = std::sqrt(c.rho2) / h_;
  const double fz = std::abs(d.z()) / h_;
  const int ir = std::min(static_cast<int>(fr), nr_ - 2);
  const int iz = std::min(static_cast<int>(fz), nz_ - 2);
  const double wr = fr - ir, wz = fz - iz;
  auto interpolate = [&](std::size_t offset, std::array<double, 4>& v) {
    const double* n00 = node_.data() + index(ir, iz) + offset;
    const double* n10 = node_.data() + index(ir + 1, iz) + offset;
    const double* n01 = node_.data() + index(ir, iz + 1) + offset;
    const double* n11 = node_.data() + index(ir + 1, iz + 1) + offset;
    for (int k = 0; k < 4; ++k) {
      v[k] = (1 - wz) * ((1 - wr) * n00[k] + wr * n10[k]) + wz * ((1 - wr) * n01[k] + wr * n11[k]);
    }
  };
  const double sign = d.z() < 0 ? -1.0 : 1.0;  // e, D and E are odd in z
  interpolate(0, c.field);
  c.field[3] *= sign;
  if constexpr (kGradient) {
    interpolate(4, c.gradient);
    c.gradient[2] *= sign;
    c.gradient[3] *= sign;
  }
  return c;
}

Vec3 AxialImageTable::field_of(const At& c, const Vec3& d, const Vec3& m) {
  const auto& [a, b, cz, e] = c.field;
  const double rm = d.x() * m.x() + d.y() * m.y();
  return kMu0Over4Pi * Vec3(a * d.x() * rm - b * m.x() + e * d.x() * m.z(),
                            a * d.y() * rm - b * m.y() + e * d.y() * m.z(),
                            (cz - b) * m.z() + e * rm);
}

Mat3 AxialImageTable::gradient_of(const At& c, const Vec3& d, const Vec3& m) {
  const auto& [A, B, D, E] = c.gradient;
  const double b_plus_c = -A * c.rho2 - 4.0 * B, three_e_plus_f = -D * c.rho2 - 2.0 * E;
  const double rx = d.x(), ry = d.y(), mz = m.z();
  const double rm = rx * m.x() + ry * m.y();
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
  return kMu0Over4Pi * g;
}

Vec3 AxialImageTable::field_T(const Vec3& d, const Vec3& m) const {
  return field_of(at<false>(d), d, m);
}

void AxialImageTable::require_gradient() const {
  if (stride_ < 8) throw Error(Code::kInternal, "axial image table: built without the gradient");
}

Vec3 AxialImageTable::field_T(const Vec3& d, const Vec3& m, Mat3& gradient) const {
  require_gradient();
  const At c = at<true>(d);
  gradient += gradient_of(c, d, m);
  return field_of(c, d, m);
}

void AxialImageTable::add_pair(const Vec3& d, const Vec3& m_i, const Vec3& m_j, Vec3& b_i,
                               Vec3& b_j, Mat3* g_i, Mat3* g_j) const {
  // T_images is even in d and S odd: j sees i's images through T(d) and S(-d) = -S(d).
  if (g_i) {
    require_gradient();
    const At c = at<true>(d);
    b_i += field_of(c, d, m_j);
    b_j += field_of(c, d, m_i);
    *g_i += gradient_of(c, d, m_j);
    *g_j -= gradient_of(c, d, m_i);
  } else {
    const At c = at<false>(d);
    b_i += field_of(c, d, m_j);
    b_j += field_of(c, d, m_i);
  }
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

  // The stencil's pairs, each once (columns c <= c2 in index order, j > i within a column), into
  // each thread's sums; a static schedule over the columns and the sums added in thread order
  // keep the result the same for a given number of threads.
  const int threads = omp_get_max_threads();
  std::vector<std::vector<Vec3>> pair_b(threads, std::vector<Vec3>(n, Vec3::Zero()));
  std::vector<std::vector<Mat3>> pair_g(gradient ? threads : 0, std::vector<Mat3>(n, Mat3::Zero()));
#pragma omp parallel
  {
    const int t = omp_get_thread_num();
    std::vector<Vec3>& pb = pair_b[t];
    Mat3* pg = gradient ? pair_g[t].data() : nullptr;
#pragma omp for schedule(static, 1)
    for (std::size_t q = 0; q < col.occupied.size(); ++q) {
      const std::size_t c = static_cast<std::size_t>(col.occupied[q]);
      const int cx = static_cast<int>(c) % col.nx, cy = static_cast<int>(c) / col.nx;
      for (int iy = cy; iy <= std::min(col.ny - 1, cy + s); ++iy) {
        for (int ix = std::max(0, cx - s); ix <= std::min(col.nx - 1, cx + s); ++ix) {
          const std::size_t c2 = col.index(ix, iy);
          if (c2 < c) continue;
          for (std::uint32_t k = col.start[c]; k < col.start[c + 1]; ++k) {
            const std::uint32_t i = col.list[k];
            for (std::uint32_t l = c2 == c ? k + 1 : col.start[c2]; l < col.start[c2 + 1]; ++l) {
              const std::uint32_t j = col.list[l];
              Vec3 d = x[i] - x[j];
              d.z() -= L * std::nearbyint(d.z() / L);
              images.add_pair(d, m[i], m[j], pb[i], pb[j], pg ? pg + i : nullptr,
                              pg ? pg + j : nullptr);
              const double cut = o.cutoff_diameters * (radius[i] + radius[j]);
              if (d.squaredNorm() < cut * cut) continue;
              // Beyond the cutoff: the minimum image itself, eq. (11)'s field (even in d) and
              // dipole_field_gradient_T_per_m's gradient (odd), with one square root for both.
              const double inv2 = 1.0 / d.squaredNorm();
              const double inv3 = inv2 * std::sqrt(inv2);
              const double mi_d = m[i].dot(d), mj_d = m[j].dot(d);
              pb[i] += (kMu0Over4Pi * inv3) * (3.0 * mj_d * inv2 * d - m[j]);
              pb[j] += (kMu0Over4Pi * inv3) * (3.0 * mi_d * inv2 * d - m[i]);
              if (pg) {
                const double k5 = 3.0 * kMu0Over4Pi * inv3 * inv2;
                const Mat3 dd = (5.0 * inv2) * (d * d.transpose());
                pg[i] += k5 * (mj_d * (Mat3::Identity() - dd) + d * m[j].transpose() +
                               m[j] * d.transpose());
                pg[j] -= k5 * (mi_d * (Mat3::Identity() - dd) + d * m[i].transpose() +
                               m[i] * d.transpose());
              }
            }
          }
        }
      }
    }
  }

  // Every column beyond a carrier's stencil acts on it as a line dipole across the cross-section.
  // In complex form (w = x + i y from the line to the carrier, M~ = M_x + i M_y) a line dipole's
  // field is analytic: F(w) = B_x - i B_y = K M~ / w^2, K = (mu_0 / 4 pi) 2 / L (at w real it is
  // K (M_x, -M_y) / rho^2, (2 n n - I) M / rho^2 with n = e_x). Every carrier of a column has the
  // same stencil, so the lines beyond it are summed once per column, as the local expansion
  // F(w_0 + delta) = sum_k c_k delta^k about the column's centre, c_k = sum K M~ (k + 1) (-delta)^k
  // / w_0^(k + 2); delta is within 0.71 cells and |w_0| at least 2.5, so kLocalTerms = N terms
  // leave ~ (N + 1) 0.28^N / (1 - 0.28)^2 of the nearest line's field (N = 16: 6e-8), and N times
  // that of its gradient, far below the lines' own error (a few %, above). The in-plane gradient
  // follows from F' = a + i b (Cauchy-Riemann): dB_x/dx = a = -dB_y/dy, dB_x/dy = dB_y/dx = -b.
  using Complex = std::complex<double>;
  constexpr int kLocalTerms = 16;
  const double K = kMu0Over4Pi * 2.0 / L;
  std::vector<std::array<Complex, kLocalTerms>> local(col.occupied.size());
  auto cell_centre = [&](int ix, int iy) {
    return Complex(col.x0 + (ix + 0.5) * col.size_m, col.y0 + (iy + 0.5) * col.size_m);
  };
#pragma omp parallel for schedule(dynamic, 4)
  for (std::size_t q = 0; q < col.occupied.size(); ++q) {
    const int c = col.occupied[q], ix = c % col.nx, iy = c / col.nx;
    const Complex centre = cell_centre(ix, iy);
    std::array<Complex, kLocalTerms>& coef = local[q];
    coef.fill(Complex(0.0, 0.0));
    for (int c2 : col.occupied) {
      const int jx = c2 % col.nx, jy = c2 / col.nx;
      if (std::abs(jx - ix) <= s && std::abs(jy - iy) <= s) continue;
      const Complex inv = 1.0 / (centre - Complex(col.centre[c2].x(), col.centre[c2].y()));
      Complex term = K * Complex(col.moment[c2].x(), col.moment[c2].y()) * inv * inv;
      for (int k = 0; k < kLocalTerms; ++k) {
        coef[k] += static_cast<double>(k + 1) * term;
        term *= -inv;
      }
    }
  }
  std::vector<int> slot(static_cast<std::size_t>(col.nx) * col.ny, -1);
  for (std::size_t q = 0; q < col.occupied.size(); ++q) slot[col.occupied[q]] = static_cast<int>(q);

#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 b = kMu0Over4Pi * (own * m[i]);  // the carrier's own images (they move with it)
    Mat3 g = Mat3::Zero();
    for (int t = 0; t < threads; ++t) {
      b += pair_b[t][i];
      if (gradient) g += pair_g[t][i];
    }
    const std::array<Complex, kLocalTerms>& coef =
        local[static_cast<std::size_t>(slot[col.index(col.cx[i], col.cy[i])])];
    const Complex delta = Complex(x[i].x(), x[i].y()) - cell_centre(col.cx[i], col.cy[i]);
    Complex f = coef[kLocalTerms - 1], df(0.0, 0.0);  // Horner: F and F' at delta
    for (int k = kLocalTerms - 2; k >= 0; --k) {
      df = df * delta + f;
      f = f * delta + coef[k];
    }
    b.x() += f.real();
    b.y() -= f.imag();
    if (gradient) {
      g(0, 0) += df.real();
      g(1, 1) -= df.real();
      g(0, 1) -= df.imag();
      g(1, 0) -= df.imag();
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
