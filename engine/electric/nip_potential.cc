#include "electric/nip_potential.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/number_text.h"
#include "core/units.h"

namespace magbrush {

namespace {
std::string num(double v) { return number_text(v, 6); }
}  // namespace

Rectangle NipGeometry::resolved_region() const {
  if (region) return *region;
  const double y = half_height_m;
  const double x_min = std::sqrt(std::max(magnet_radius_m * magnet_radius_m - y * y, 0.0));
  const double x_max =
      development_centre_x_m() -
      std::sqrt(std::max(development_radius_m * development_radius_m - y * y, 0.0));
  return {x_min - x_margin_m, x_max + x_margin_m, -y, y};
}

void NipGeometry::validate() const {
  require_positive("magnet_radius_m", magnet_radius_m);
  require_positive("development_radius_m", development_radius_m);
  require_positive("gap_m", gap_m);
  require_positive("grid spacing_m", spacing_m);
  if (!region) {
    require_range("half_height_m", half_height_m, 1e-12,
                  std::min(magnet_radius_m, development_radius_m));
    require_range("x_margin_m", x_margin_m, 0.0, magnet_radius_m);
  }
  const Rectangle r = resolved_region();
  const double gap_lo = magnet_radius_m, gap_hi = magnet_radius_m + gap_m;
  if (!(r.x_min_m < gap_lo && r.x_max_m > gap_hi && r.y_min_m < 0.0 && r.y_max_m > 0.0)) {
    throw Error(Code::kInvalidInput,
                "region x in [" + num(r.x_min_m) + ", " + num(r.x_max_m) + "] m, y in [" +
                    num(r.y_min_m) + ", " + num(r.y_max_m) +
                    "] m does not contain the nip gap (x from " + num(gap_lo) + " to " +
                    num(gap_hi) + " m at y = 0)",
                Where{.model = "electric"});
  }
  if (gap_m < 4.0 * spacing_m) {
    throw Error(Code::kInvalidInput,
                "grid spacing_m = " + num(spacing_m) + " resolves the gap " + num(gap_m) +
                    " m by fewer than 4 cells; use spacing_m <= " + num(gap_m / 4.0),
                Where{.model = "electric"});
  }
}

PoissonGeometry nip_poisson_geometry(const NipGeometry& geometry, double development_potential_V) {
  geometry.validate();
  const Rectangle r = geometry.resolved_region();
  PoissonGeometry g;
  g.grid = GridLayout::covering(r.x_min_m, r.x_max_m, r.y_min_m, r.y_max_m, geometry.spacing_m);
  g.electrodes.push_back({0.0, 0.0, geometry.magnet_radius_m, 0.0, true});
  g.electrodes.push_back({geometry.development_centre_x_m(), 0.0, geometry.development_radius_m,
                          development_potential_V, true});
  return g;  // sides default to Neumann
}

NipPotential::NipPotential(NipElectricOptions options)
    : options_(std::move(options)),
      solver_(nip_poisson_geometry(options_.geometry, 1.0), options_.solver) {
  options_.bias.validate();
  require_range("carrier relative permittivity eps_r", options_.carrier_eps_r, 1.0, 1e6);
  require_range("arc_step_rad", options_.arc_step_rad, 0.0, 1.0);
  eps_r_ = Grid2D(solver_.grid(), 1.0);

  // Sample angles: from the nip outwards in both directions while the sample is valid.
  const NipGeometry& g = options_.geometry;
  const double step =
      options_.arc_step_rad > 0.0 ? options_.arc_step_rad : g.spacing_m / g.development_radius_m;
  const auto ok = [this](double theta) {
    return normal_field_sample_ok(solver_, kDevelopmentRollElectrode, kPi - theta);
  };
  if (!ok(0.0)) {
    throw Error(Code::kInvalidInput, "the development-roll surface at the nip is not sampleable",
                Where{.model = "electric"});
  }
  std::vector<double> neg, pos;
  for (int k = 1; k * step < kPi / 2 && ok(-k * step); ++k) neg.push_back(-k * step);
  for (int k = 1; k * step < kPi / 2 && ok(k * step); ++k) pos.push_back(k * step);
  arc_angles_rad_.assign(neg.rbegin(), neg.rend());
  arc_angles_rad_.push_back(0.0);
  arc_angles_rad_.insert(arc_angles_rad_.end(), pos.begin(), pos.end());
  for (double t : arc_angles_rad_) polar_angles_rad_.push_back(kPi - t);

  solver_.solve(eps_r_);
  reference_ = surface_normal_field_V_per_m();  // at 1 V
}

SolveStats NipPotential::solve(const std::vector<Vec3>& centres_m,
                               const std::vector<double>& radii_m, double slab_length_m,
                               double development_potential_V, const Grid2D& rho_C_per_m3) {
  eps_r_ = carrier_permittivity(solver_.grid(), centres_m, radii_m, slab_length_m,
                                options_.carrier_eps_r, options_.mixing_rule);
  // Only the development roll is not at 0 V, so without charge phi scales with its potential:
  // rescaling the previous solution makes a bias change free for the warm start.
  const double previous_V = solver_.geometry().electrodes[kDevelopmentRollElectrode].potential_V;
  if (std::abs(previous_V) > 1e-6 * std::abs(development_potential_V)) {
    solver_.scale_warm_start(development_potential_V / previous_V);
  }
  solver_.set_electrode_potential(kDevelopmentRollElectrode, development_potential_V);
  return solver_.solve(eps_r_, rho_C_per_m3);
}

double NipPotential::development_potential_V() const {
  return solver_.geometry().electrodes[kDevelopmentRollElectrode].potential_V;
}

void NipPotential::restore_warm_start(const std::vector<double>& unknowns,
                                      double development_potential_V) {
  solver_.set_warm_start(unknowns);
  solver_.set_electrode_potential(kDevelopmentRollElectrode, development_potential_V);
}

std::vector<double> NipPotential::surface_normal_field_V_per_m() const {
  return normal_field_on_circle(solver_, kDevelopmentRollElectrode, polar_angles_rad_);
}

SurfaceFieldSample NipPotential::surface_sample(double time_s) const {
  return {time_s, solver_.geometry().electrodes[kDevelopmentRollElectrode].potential_V,
          surface_normal_field_V_per_m()};
}

}  // namespace magbrush
