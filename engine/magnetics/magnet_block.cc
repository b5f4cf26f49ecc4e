#include "magnetics/magnet_block.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/units.h"

namespace magbrush {
namespace {
double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }
}  // namespace

MagnetBlock::MagnetBlock(std::string name, std::vector<Vec2> vertices_m,
                         const Vec2& magnetisation_dir, double remanence_T)
    : name_(std::move(name)), vertices_(std::move(vertices_m)), remanence_T_(remanence_T) {
  if (vertices_.size() < 3)
    throw Error(Code::kInternal, "magnet block '" + name_ + "' needs at least 3 vertices");
  const double n = magnetisation_dir.norm();
  if (!(n > 0.0) || !std::isfinite(n))
    throw Error(Code::kInternal, "magnet block '" + name_ + "' has no magnetisation direction");
  dir_ = magnetisation_dir / n;
}

MagnetBlock MagnetBlock::on_roll(std::string name, const Vec2& roll_centre_m, double angle_rad,
                                 double outer_radius_m, double width_m, double height_m, bool wedge,
                                 double remanence_T, bool outward) {
  const Vec2 u(std::cos(angle_rad), std::sin(angle_rad));  // axis, away from the roll centre
  const Vec2 v(-u.y(), u.x());                             // tangential, counter-clockwise
  const double r_in = outer_radius_m - height_m;
  const double half_out = 0.5 * width_m;
  const double half_in = wedge ? half_out * r_in / outer_radius_m : half_out;
  // Counter-clockwise: inner-right, outer-right, outer-left, inner-left (seen from outside).
  std::vector<Vec2> p = {
      roll_centre_m + r_in * u - half_in * v, roll_centre_m + outer_radius_m * u - half_out * v,
      roll_centre_m + outer_radius_m * u + half_out * v, roll_centre_m + r_in * u + half_in * v};
  return MagnetBlock(std::move(name), std::move(p), outward ? u : Vec2(-u), remanence_T);
}

double MagnetBlock::area_m2() const {
  double a = 0.0;
  for (std::size_t i = 0; i < vertices_.size(); ++i)
    a += cross2(vertices_[i], vertices_[(i + 1) % vertices_.size()]);
  return 0.5 * a;
}

Vec2 MagnetBlock::centroid_m() const {
  Vec2 c = Vec2::Zero();
  double a = 0.0;
  for (std::size_t i = 0; i < vertices_.size(); ++i) {
    const Vec2& p = vertices_[i];
    const Vec2& q = vertices_[(i + 1) % vertices_.size()];
    const double w = cross2(p, q);
    a += w;
    c += w * (p + q);
  }
  return c / (3.0 * a);
}

Vec2 MagnetBlock::line_moment_A_m() const {
  return (remanence_T_ / kMu0_H_per_m) * area_m2() * dir_;  // M = B_r / mu_0 along dir_
}

bool MagnetBlock::contains(const Vec2& p_m) const {
  for (std::size_t i = 0; i < vertices_.size(); ++i) {
    const Vec2& a = vertices_[i];
    const Vec2& b = vertices_[(i + 1) % vertices_.size()];
    if (cross2(b - a, p_m - a) < 0.0) return false;
  }
  return true;
}

double MagnetBlock::distance_m(const Vec2& p_m) const {
  if (contains(p_m)) return 0.0;
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < vertices_.size(); ++i) {
    const Vec2& a = vertices_[i];
    const Vec2 e = vertices_[(i + 1) % vertices_.size()] - a;
    const double s = std::clamp((p_m - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    d = std::min(d, (p_m - a - s * e).norm());
  }
  return d;
}

std::vector<ChargedFace> MagnetBlock::charged_faces() const {
  std::vector<ChargedFace> faces;
  constexpr double kTwoPi = 2.0 * kPi;
  for (std::size_t i = 0; i < vertices_.size(); ++i) {
    const Vec2& a = vertices_[i];
    const Vec2& b = vertices_[(i + 1) % vertices_.size()];
    const Vec2 t = (b - a).normalized();
    const Vec2 n(t.y(), -t.x());  // outward for a counter-clockwise polygon
    const double mu0_sigma_T = remanence_T_ * dir_.dot(n);
    if (std::abs(dir_.dot(n)) < 1e-12) continue;  // a side face parallel to M carries no charge
    const std::complex<double> conj_tau(t.x(), -t.y());
    faces.push_back({{a.x(), a.y()}, {b.x(), b.y()}, (mu0_sigma_T / kTwoPi) * conj_tau});
  }
  return faces;
}

bool blocks_overlap(const MagnetBlock& a, const MagnetBlock& b) {
  constexpr double kTouch_m = 1e-12;
  auto separated_along_edges_of = [&](const MagnetBlock& p, const MagnetBlock& q) {
    const auto& pv = p.vertices_m();
    for (std::size_t i = 0; i < pv.size(); ++i) {
      const Vec2 e = pv[(i + 1) % pv.size()] - pv[i];
      const Vec2 axis = Vec2(e.y(), -e.x()).normalized();
      double pmin = std::numeric_limits<double>::infinity(), pmax = -pmin;
      double qmin = pmin, qmax = -pmin;
      for (const Vec2& v : pv) {
        pmin = std::min(pmin, axis.dot(v));
        pmax = std::max(pmax, axis.dot(v));
      }
      for (const Vec2& v : q.vertices_m()) {
        qmin = std::min(qmin, axis.dot(v));
        qmax = std::max(qmax, axis.dot(v));
      }
      if (pmax <= qmin + kTouch_m || qmax <= pmin + kTouch_m) return true;
    }
    return false;
  };
  return !(separated_along_edges_of(a, b) || separated_along_edges_of(b, a));
}

}  // namespace magbrush
