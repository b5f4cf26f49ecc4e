#include "magnetics/dipole_sum.h"

#include <omp.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/number_text.h"
#include "core/units.h"
#include "magnetics/dipole_pair.h"

namespace magbrush {

namespace {

constexpr double kZeta3 = 1.2020569031595942;  // Apery's constant, sum 1/n^3

// A symmetric 3x3 tensor as its 6 distinct entries: xx, yy, zz, xy, xz, yz.
using Sym6 = std::array<double, 6>;

struct PairEntry {
  std::uint32_t j;
  Sym6 k;  // K_ij = beta s_i s_j T_per(x_i - x_j)
};

void add_scaled(Sym6& s, const Mat3& t, double c) {
  s[0] += c * t(0, 0);
  s[1] += c * t(1, 1);
  s[2] += c * t(2, 2);
  s[3] += c * t(0, 1);
  s[4] += c * t(0, 2);
  s[5] += c * t(1, 2);
}

Vec3 times(const Sym6& s, const Vec3& v) {
  return Vec3(s[0] * v.x() + s[3] * v.y() + s[4] * v.z(),
              s[3] * v.x() + s[1] * v.y() + s[5] * v.z(),
              s[4] * v.x() + s[5] * v.y() + s[2] * v.z());
}

// The z component of x_i - x_j taken to the minimum image.
Vec3 separation(const Vec3& xi, const Vec3& xj, double period) {
  Vec3 d = xi - xj;
  if (period > 0.0) d.z() -= period * std::nearbyint(d.z() / period);
  return d;
}

// The integral over s >= Z of T(rho_x, rho_y, s) ds, Z >= 0, in a form without cancellation
// (r = |(rho, Z)|, u = Z / r, 1 - u = rho^2 / (r (r + Z))):
//   int ds / r^3    = 1 / (r (r + Z))
//   int ds / r^5    = (2 + u) / (3 r^2 (r + Z)^2)
//   int s ds / r^5  = 1 / (3 r^3)
//   int s^2 ds / r^5 = (1 + u + u^2) / (3 r (r + Z))
// and T_ab = 3 x_a x_b / r^5 - delta_ab / r^3 (eq. (11)'s tensor). `sign` = -1 gives the
// integral over s <= -Z (the z-odd entries flip).
Mat3 half_line_integral(double rx, double ry, double Z, double sign) {
  const double r = std::sqrt(rx * rx + ry * ry + Z * Z);
  const double rz = r + Z;
  const double u = Z / r;
  const double j3 = 1.0 / (r * rz);
  const double j5 = (2.0 + u) / (3.0 * r * r * rz * rz);
  const double j5z = 1.0 / (3.0 * r * r * r);
  const double j5zz = (1.0 + u + u * u) / (3.0 * r * rz);
  Mat3 t;
  t(0, 0) = 3.0 * rx * rx * j5 - j3;
  t(1, 1) = 3.0 * ry * ry * j5 - j3;
  t(2, 2) = 3.0 * j5zz - j3;
  t(0, 1) = t(1, 0) = 3.0 * rx * ry * j5;
  t(0, 2) = t(2, 0) = sign * 3.0 * rx * j5z;
  t(1, 2) = t(2, 1) = sign * 3.0 * ry * j5z;
  return t;
}

// dT/dz of the dipole tensor T(x) = 3 x x^T / r^5 - I / r^3:
//   3 (e_z x^T + x e_z^T) / r^5 - 15 z x x^T / r^7 + 3 z I / r^5.
Mat3 dipole_tensor_dz(const Vec3& x) {
  const double r2 = x.squaredNorm();
  const double inv_r5 = 1.0 / (r2 * r2 * std::sqrt(r2));
  const Vec3 ez = Vec3::UnitZ();
  return 3.0 * inv_r5 * (ez * x.transpose() + x * ez.transpose()) -
         15.0 * x.z() * inv_r5 / r2 * (x * x.transpose()) + 3.0 * x.z() * inv_r5 * Mat3::Identity();
}

// Whether a pair at minimum-image separation d couples: every pair at an infinite cutoff, else
// when an image is within the cutoff, and the minimum image is the nearest.
bool couples(const Vec3& d, double cutoff_m) {
  return std::isinf(cutoff_m) || d.squaredNorm() < cutoff_m * cutoff_m;
}

// For a pair that couples, the sum over the images of d within the cutoff (every image: explicit
// |n| <= images, the tail beyond) of T.
void pair_kernel(const Vec3& d, double cutoff_m, const DipoleSumOptions& o, Mat3& t) {
  t.setZero();
  const double L = o.axial_period_m;
  const bool all = std::isinf(cutoff_m);
  if (L <= 0.0) {
    t = dipole_tensor_per_m3(d);
    return;
  }
  int lo = -o.images, hi = o.images;
  if (!all) {
    lo = static_cast<int>(std::floor((-cutoff_m - d.z()) / L));
    hi = static_cast<int>(std::ceil((cutoff_m - d.z()) / L));
  }
  for (int n = lo; n <= hi; ++n) {
    const Vec3 dn(d.x(), d.y(), d.z() + n * L);
    if (!all && dn.squaredNorm() >= cutoff_m * cutoff_m) continue;
    t += dipole_tensor_per_m3(dn);
  }
  if (all) t += image_tail_tensor_per_m3(d, L, o.images);
}

// K_ii / (beta s_i^2): the carrier's own images within the cutoff.
Mat3 self_kernel(double cutoff_m, const DipoleSumOptions& o) {
  const double L = o.axial_period_m;
  Mat3 t = Mat3::Zero();
  if (L <= 0.0) return t;
  if (std::isinf(cutoff_m)) return own_images_tensor_per_m3(L);
  double sum = 0.0;  // sum over 0 < |n L| < cutoff of 1 / |n L|^3
  for (int n = 1; n * L < cutoff_m; ++n) sum += 2.0 / std::pow(n * L, 3);
  t.diagonal() = sum * Vec3(-1.0, -1.0, 2.0);
  return t;
}

// The coupled pairs (j > i) of a configuration with their summed tensors times
// factor s_i s_j, and each carrier's own images times factor s_i^2; product() applies the
// whole symmetric operator: out_i = sum_j factor s_i s_j T_per_ij v_j + factor s_i^2 T_self v_i.
// Rows are built independently; the product sums per thread over static row partitions and
// adds the threads' sums in thread order (deterministic for a fixed thread count).
class PairRows {
 public:
  PairRows(const std::vector<Vec3>& x, const std::vector<double>& radius, const DipoleSumOptions& o,
           const std::vector<double>& s, double factor)
      : rows_(x.size()), self_(x.size()) {
    const std::size_t n = x.size();
#pragma omp parallel for schedule(dynamic, 16)
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<PairEntry>& row = rows_[i];
      for (std::size_t j = i + 1; j < n; ++j) {
        const Vec3 d = separation(x[i], x[j], o.axial_period_m);
        const double cut = o.cutoff_diameters * (radius[i] + radius[j]);
        if (!couples(d, cut)) continue;
        Mat3 t;
        pair_kernel(d, cut, o, t);
        PairEntry e{static_cast<std::uint32_t>(j), {}};
        e.k.fill(0.0);
        add_scaled(e.k, t, factor * s[i] * s[j]);
        row.push_back(e);
      }
      self_[i].fill(0.0);
      add_scaled(self_[i], self_kernel(o.cutoff_diameters * 2.0 * radius[i], o),
                 factor * s[i] * s[i]);
    }
    threads_ = omp_get_max_threads();
    scratch_.assign(threads_, std::vector<Vec3>(n));
  }

  const std::vector<PairEntry>& row(std::size_t i) const { return rows_[i]; }
  std::size_t size() const {
    std::size_t count = 0;
    for (const auto& row : rows_) count += row.size();
    return count;
  }

  void product(const std::vector<Vec3>& v, std::vector<Vec3>& out) const {
    const std::size_t n = rows_.size();
#pragma omp parallel num_threads(threads_)
    {
      std::vector<Vec3>& acc = scratch_[omp_get_thread_num()];
      std::fill(acc.begin(), acc.end(), Vec3::Zero());
#pragma omp for schedule(static, 32)
      for (std::size_t i = 0; i < n; ++i) {
        Vec3 ki = times(self_[i], v[i]);
        for (const PairEntry& e : rows_[i]) {
          ki += times(e.k, v[e.j]);
          acc[e.j] += times(e.k, v[i]);
        }
        acc[i] += ki;
      }
    }
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      Vec3 sum = Vec3::Zero();
      for (int t = 0; t < threads_; ++t) sum += scratch_[t][i];
      out[i] = sum;
    }
  }

 private:
  std::vector<std::vector<PairEntry>> rows_;
  std::vector<Sym6> self_;
  int threads_ = 1;
  mutable std::vector<std::vector<Vec3>> scratch_;
};

// The coupled pairs (j > i) alone (couples()), for the forces at given moments.
class CoupledPairs {
 public:
  CoupledPairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
               const DipoleSumOptions& o)
      : rows_(x.size()) {
    const std::size_t n = x.size();
#pragma omp parallel for schedule(dynamic, 16)
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        if (couples(separation(x[i], x[j], o.axial_period_m),
                    o.cutoff_diameters * (radius[i] + radius[j]))) {
          rows_[i].push_back(static_cast<std::uint32_t>(j));
        }
      }
    }
  }
  const std::vector<std::uint32_t>& row(std::size_t i) const { return rows_[i]; }

 private:
  std::vector<std::vector<std::uint32_t>> rows_;
};

std::size_t pair_index(const PairEntry& e) { return e.j; }
std::size_t pair_index(std::uint32_t j) { return j; }

// Eq. (12)'s scale of the moments: beta = (mu_r - 1) / (mu_r + 2) and s_i = r_i^1.5 (so that
// K_ij = beta s_i s_j T_ij is symmetric).
double moment_beta(const DipoleSumOptions& o) {
  return (o.relative_permeability - 1.0) / (o.relative_permeability + 2.0);
}
std::vector<double> moment_scales(const std::vector<double>& radius) {
  std::vector<double> s(radius.size());
  for (std::size_t i = 0; i < radius.size(); ++i) s[i] = std::pow(radius[i], 1.5);
  return s;
}

void check_inputs(std::size_t n, std::size_t radii, std::size_t other, const char* what,
                  const DipoleSumOptions& o) {
  if (radii != n || other != n) {
    throw Error(Code::kInvalidInput, std::string("dipole sum: positions, radii and ") + what +
                                         " differ in length (" + std::to_string(n) + ", " +
                                         std::to_string(radii) + ", " + std::to_string(other) +
                                         ")");
  }
  require_range("dipole sum relative_permeability", o.relative_permeability, 1.0, 1.0e12);
  require_range("dipole sum cutoff_diameters", o.cutoff_diameters, 1.0,
                std::numeric_limits<double>::infinity());
  require_range("dipole sum axial_period_m", o.axial_period_m, 0.0, 1.0);
  require_range("dipole sum images", o.images, 0, 1.0e4);
  require_range("dipole sum force_images", o.force_images, 0, 1.0e4);
  require_range("dipole sum tolerance", o.tolerance, 1e-15, 0.5);
  require_range("dipole sum max_iterations", o.max_iterations, 1, 1.0e7);
}

}  // namespace

class DipoleFieldSum::Pairs : public PairRows {
 public:
  using PairRows::PairRows;
};

DipoleFieldSum::DipoleFieldSum(const std::vector<Vec3>& x, const std::vector<double>& radius,
                               const DipoleSumOptions& o)
    : n_(x.size()) {
  check_inputs(x.size(), radius.size(), x.size(), "positions", o);
  pairs_ =
      std::make_unique<const Pairs>(x, radius, o, std::vector<double>(x.size(), 1.0), kMu0Over4Pi);
}

DipoleFieldSum::~DipoleFieldSum() = default;

std::size_t DipoleFieldSum::coupled_pairs() const { return pairs_->size(); }

std::vector<Vec3> DipoleFieldSum::field_T(const std::vector<Vec3>& moment_A_m2) const {
  if (moment_A_m2.size() != n_) {
    throw Error(Code::kInvalidInput, "dipole sum: " + std::to_string(moment_A_m2.size()) +
                                         " moments for " + std::to_string(n_) + " carriers");
  }
  std::vector<Vec3> field;
  pairs_->product(moment_A_m2, field);  // eq. (10)'s sum of eq. (11) fields
  return field;
}

std::vector<Vec3> dipole_sum_field_T(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                     const std::vector<Vec3>& moment_A_m2,
                                     const DipoleSumOptions& o) {
  return DipoleFieldSum(x, radius, o).field_T(moment_A_m2);  // both check their inputs
}

Mat3 own_images_tensor_per_m3(double period) {
  Mat3 t = Mat3::Zero();
  t.diagonal() = (2.0 * kZeta3 / (period * period * period)) * Vec3(-1.0, -1.0, 2.0);
  return t;
}

Mat3 image_tail_tensor_per_m3(const Vec3& d, double period, int images) {
  const double edge = (images + 0.5) * period;
  // Images n > N sit at d_z + n L: on the midpoint rule with its first Euler-Maclaurin term,
  //   sum_{n > N} T(d_z + n L) = (1/L) int_{s > Z} T ds + (L / 24) dT/dz at Z + O(L^3 d3T/dz3),
  // Z = d_z + (N + 1/2) L; the images n < -N likewise below -Z' = d_z - (N + 1/2) L, where the
  // correction's sign flips.
  const double z_up = edge + d.z(), z_down = edge - d.z();
  return (half_line_integral(d.x(), d.y(), z_up, 1.0) +
          half_line_integral(d.x(), d.y(), z_down, -1.0)) /
             period +
         (period / 24.0) * (dipole_tensor_dz(Vec3(d.x(), d.y(), z_up)) -
                            dipole_tensor_dz(Vec3(d.x(), d.y(), -z_down)));
}

// Eq. (9)'s external part and the pair forces over the images (within the cutoff) at the
// moments m.
template <class Pairs>
std::vector<Vec3> pair_forces(const Pairs& pairs, const std::vector<Vec3>& x,
                              const std::vector<double>& radius, const std::vector<Vec3>& m,
                              const std::vector<FieldSample>& external, const DipoleSumOptions& o) {
  const std::size_t n = x.size();
  const int threads = omp_get_max_threads();
  std::vector<std::vector<Vec3>> force(threads, std::vector<Vec3>(n, Vec3::Zero()));
  const double L = o.axial_period_m;
#pragma omp parallel num_threads(threads)
  {
    std::vector<Vec3>& f = force[omp_get_thread_num()];
#pragma omp for schedule(static, 32)
    for (std::size_t i = 0; i < n; ++i) {
      for (const auto& e : pairs.row(i)) {
        const std::size_t j = pair_index(e);
        const Vec3 d = separation(x[i], x[j], L);
        const double cut = o.cutoff_diameters * (radius[i] + radius[j]);
        int lo = 0, hi = 0;
        if (L > 0.0) {
          lo = -o.force_images;
          hi = o.force_images;
          if (!std::isinf(cut)) {
            lo = std::max(lo, static_cast<int>(std::floor((-cut - d.z()) / L)));
            hi = std::min(hi, static_cast<int>(std::ceil((cut - d.z()) / L)));
          }
        }
        Vec3 fij = Vec3::Zero();
        for (int k = lo; k <= hi; ++k) {
          const Vec3 dk(d.x(), d.y(), d.z() + k * L);
          if (!std::isinf(cut) && dk.squaredNorm() >= cut * cut) continue;
          fij += dipole_pair_force_N(m[i], m[j], dk);
        }
        f[i] += fij;
        f[j] -= fij;
      }
    }
  }
  std::vector<Vec3> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 sum = external[i].grad_B_T_per_m * m[i];  // eq. (9), external part
    for (int t = 0; t < threads; ++t) sum += force[t][i];
    out[i] = sum;
  }
  return out;
}

DipoleSumResult solve_dipole_sum(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                 const std::vector<FieldSample>& external,
                                 const DipoleSumOptions& o) {
  const std::size_t n = x.size();
  check_inputs(n, radius.size(), external.size(), "field samples", o);
  const double beta = moment_beta(o);
  const double m0_factor = 4.0 * kPi / kMu0_H_per_m * beta;  // eq. (12): m0 = that r^3 B_ext
  const std::vector<double> s = moment_scales(radius);

  const PairRows pairs(x, radius, o, s, beta);
  DipoleSumResult out;
  out.coupled_pairs = pairs.size();
  // S y = y - K y.
  auto apply = [&](const std::vector<Vec3>& y, std::vector<Vec3>& sy) {
    pairs.product(y, sy);
    for (std::size_t i = 0; i < n; ++i) sy[i] = y[i] - sy[i];
  };
  auto dot = [&](const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) sum += a[i].dot(b[i]);
    return sum;
  };

  // Conjugate gradients from y = b.
  std::vector<Vec3> b(n), y(n), r(n), p(n), sp(n);
  for (std::size_t i = 0; i < n; ++i) b[i] = m0_factor * s[i] * external[i].B_T;
  const double b_norm = std::sqrt(dot(b, b));
  y = b;
  apply(y, sp);
  ++out.iterations;
  for (std::size_t i = 0; i < n; ++i) r[i] = b[i] - sp[i];
  p = r;
  double rr = dot(r, r);
  const double goal = o.tolerance * b_norm;
  while (std::sqrt(rr) > goal && b_norm > 0.0) {
    if (out.iterations >= o.max_iterations) {
      throw Error(Code::kDiverged,
                  "dipole sum: conjugate gradients did not reach the tolerance " +
                      number_text(o.tolerance) + " in " + std::to_string(o.max_iterations) +
                      " products (relative residual " + number_text(std::sqrt(rr) / b_norm) + ")");
    }
    apply(p, sp);
    ++out.iterations;
    const double alpha = rr / dot(p, sp);
    for (std::size_t i = 0; i < n; ++i) {
      y[i] += alpha * p[i];
      r[i] -= alpha * sp[i];
    }
    const double rr_new = dot(r, r);
    const double gamma = rr_new / rr;
    rr = rr_new;
    for (std::size_t i = 0; i < n; ++i) p[i] = r[i] + gamma * p[i];
  }
  // The true residual, not the recurrence's.
  apply(y, sp);
  double res2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) res2 += (b[i] - sp[i]).squaredNorm();
  out.residual = b_norm > 0.0 ? std::sqrt(res2) / b_norm : 0.0;

  out.moment_A_m2.resize(n);
  out.field_T.assign(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    out.moment_A_m2[i] = s[i] * y[i];
    // (K y)_i = y_i - (S y)_i = beta s_i sum_j T_ij m_j: eq. (10)'s dipole part over mu_0/4pi.
    if (beta > 0.0) out.field_T[i] = kMu0Over4Pi * (y[i] - sp[i]) / (beta * s[i]);
  }
  out.force_N = pair_forces(pairs, x, radius, out.moment_A_m2, external, o);
  return out;
}

std::vector<Vec3> dipole_sum_force_N(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                     const std::vector<Vec3>& moment_A_m2,
                                     const std::vector<FieldSample>& external,
                                     const DipoleSumOptions& o) {
  const std::size_t n = x.size();
  check_inputs(n, radius.size(), external.size(), "field samples", o);
  check_inputs(n, radius.size(), moment_A_m2.size(), "moments", o);
  return pair_forces(CoupledPairs(x, radius, o), x, radius, moment_A_m2, external, o);
}

}  // namespace magbrush
