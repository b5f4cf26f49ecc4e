#include "magnetics/magnet_assembly.h"

#include <cmath>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {

MagnetAssembly::MagnetAssembly(std::vector<MagnetBlock> blocks) : blocks_(std::move(blocks)) {
  for (const MagnetBlock& b : blocks_) {
    for (const ChargedFace& f : b.charged_faces()) {
      p0x_.push_back(f.p0_m.real());
      p0y_.push_back(f.p0_m.imag());
      p1x_.push_back(f.p1_m.real());
      p1y_.push_back(f.p1_m.imag());
      cr_.push_back(f.coeff_T.real());
      ci_.push_back(f.coeff_T.imag());
    }
  }
}

FieldSample MagnetAssembly::sample(const Vec3& x_m) const {
  // f = sum c ln(d0/d1), f' = sum c (p0 - p1) / (d0 d1), with d0 = z - p0, d1 = z - p1
  // (magnet_block.h eqs (1), (2)); complex arithmetic written out in reals.
  const double x = x_m.x(), y = x_m.y();
  double fr = 0.0, fi = 0.0, gr = 0.0, gi = 0.0;
  const std::size_t n = cr_.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double ax = x - p0x_[k], ay = y - p0y_[k];  // d0
    const double bx = x - p1x_[k], by = y - p1y_[k];  // d1
    const double a2 = ax * ax + ay * ay, b2 = bx * bx + by * by;
    // ln(d0/d1) = ln|d0|/|d1| + i arg(d0 conj(d1))
    const double lr = 0.5 * std::log(a2 / b2);
    const double li = std::atan2(ay * bx - ax * by, ax * bx + ay * by);
    fr += cr_[k] * lr - ci_[k] * li;
    fi += cr_[k] * li + ci_[k] * lr;
    // (p0 - p1) / (d0 d1): d0 d1 = (ax bx - ay by) + i (ax by + ay bx)
    const double er = p0x_[k] - p1x_[k], ei = p0y_[k] - p1y_[k];
    const double pr = ax * bx - ay * by, pi = ax * by + ay * bx;
    const double inv = 1.0 / (pr * pr + pi * pi);
    const double qr = (er * pr + ei * pi) * inv, qi = (ei * pr - er * pi) * inv;
    gr += cr_[k] * qr - ci_[k] * qi;
    gi += cr_[k] * qi + ci_[k] * qr;
  }
  FieldSample s;
  s.B_T = Vec3(fr, -fi, 0.0);  // f = B_x - i B_y
  // f' = p + i q: dBx/dx = p, dBx/dy = dBy/dx = -q, dBy/dy = -p.
  s.grad_B_T_per_m(0, 0) = gr;
  s.grad_B_T_per_m(0, 1) = -gi;
  s.grad_B_T_per_m(1, 0) = -gi;
  s.grad_B_T_per_m(1, 1) = -gr;
  return s;
}

void MagnetAssembly::sample_many(const std::vector<Vec3>& x_m,
                                 std::vector<FieldSample>& out) const {
  out.resize(x_m.size());
  for (std::size_t i = 0; i < x_m.size(); ++i) out[i] = sample(x_m[i]);
}

void MagnetAssembly::complex_derivatives(double x_m, double y_m, int order,
                                         std::complex<double>* out) const {
  if (order < 0 || order > 8) throw Error(Code::kInternal, "complex_derivatives: order > 8");
  for (int k = 0; k <= order; ++k) out[k] = 0.0;
  const std::complex<double> z(x_m, y_m);
  for (std::size_t f = 0; f < cr_.size(); ++f) {
    const std::complex<double> c(cr_[f], ci_[f]);
    const std::complex<double> d0 = z - std::complex<double>(p0x_[f], p0y_[f]);
    const std::complex<double> d1 = z - std::complex<double>(p1x_[f], p1y_[f]);
    out[0] += c * std::log(d0 / d1);
    // f^(k) = c (-1)^(k-1) (k-1)! [d0^-k - d1^-k]
    std::complex<double> i0 = 1.0 / d0, i1 = 1.0 / d1, p0 = i0, p1 = i1;
    double fact = 1.0;
    for (int k = 1; k <= order; ++k) {
      out[k] += c * ((k % 2 == 1) ? fact : -fact) * (p0 - p1);
      p0 *= i0;
      p1 *= i1;
      fact *= k;
    }
  }
}

bool MagnetAssembly::inside_magnet(const Vec3& x_m) const {
  const Vec2 p(x_m.x(), x_m.y());
  for (const MagnetBlock& b : blocks_)
    if (b.contains(p)) return true;
  return false;
}

std::vector<MagnetBlock> make_magnet_blocks(const MagnetConfig& config,
                                            const RollGeometry& geometry, bool include_counter) {
  std::vector<MagnetBlock> blocks;
  const Vec3 cm = geometry.magnet_roll_centre_m();
  for (const PoleConfig& p : config.magnet_roll.poles) {
    blocks.push_back(MagnetBlock::on_roll(
        p.name, Vec2(cm.x(), cm.y()), p.angle_deg * kPi / 180.0, p.outer_radius_m, p.width_m,
        p.height_m, p.shape == BlockShape::kWedge, p.remanence_T, p.polarity == Polarity::kNorth));
  }
  const CounterMagnetConfig& c = config.counter_magnet;
  if (include_counter && c.installed) {
    // theta_c at the development-roll centre from the line of centres, positive downstream
    // (+y): the block axis points along (-cos theta_c, sin theta_c), i.e. angle pi - theta_c.
    const Vec3 cd = geometry.development_roll_centre_m();
    const double theta = c.angle_deg * kPi / 180.0;
    blocks.push_back(
        MagnetBlock::on_roll("counter", Vec2(cd.x(), cd.y()), kPi - theta,
                             geometry.development_roll_radius_m - c.depth_below_surface_m,
                             c.width_m, c.height_m, c.shape == BlockShape::kWedge,
                             config.counter_remanence_T(), c.polarity == Polarity::kNorth));
  }
  return blocks;
}

MagnetAssembly make_magnet_assembly(const MagnetConfig& config, const RollGeometry& geometry,
                                    bool include_counter) {
  return MagnetAssembly(make_magnet_blocks(config, geometry, include_counter));
}

}  // namespace magbrush
