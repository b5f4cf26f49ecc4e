// Permittivity of the nip cross-section from the carriers (dielectric spheres, eps_r = 15 in
// Mio et al. 2008) in a slab of axial length L_z that is periodic in z.
//
// The 2D solve sees one relative permittivity per grid cell. A cell's carrier volume fraction f
// is the volume of all spheres inside the cell's column (its x-y square times the slab length
// L_z) divided by the column volume h^2 L_z. Because a sphere no larger than the slab lies
// wholly inside the slab's z-range (with its periodic images), the overlap is exactly the
// volume of the sphere above the square; it is computed in closed form (below), so the only
// error is rounding (summed over cells it gives the sphere volume to 1e-12; single cells agree
// with quadrature to its 1e-6 error; see permittivity_test.cc). Spheres are summed, so
// fractions of spheres that overlap in 3D (DEM contacts overlap slightly) count twice; f is
// clamped to 1.
//
// The fraction becomes an effective permittivity by a mixing rule for spheres in air:
//   Maxwell Garnett (the default): the Hashin-Shtrikman lower bound for an isotropic
//     two-phase composite, exact to first order in f for separated spheres, eps = 1 at f = 0
//     and eps_p at f = 1. Chosen because carriers in a brush are spheres in air (air is the
//     connected phase except at point contacts), because it never exceeds what any isotropic
//     arrangement can give, and because it is smooth and monotone in f, so that a carrier
//     moving by a fraction of a cell changes the field smoothly.
//   Lichtenecker (logarithmic, eps = eps_p^f): an empirical rule often used for powders; it
//     lies between the Hashin-Shtrikman bounds.
//   Bruggeman (symmetric effective medium): treats both phases alike and percolates at
//     f = 1/3; the highest of the three for dense chains.
#pragma once

#include <string>
#include <vector>

#include "core/vec.h"
#include "electric/grid2d.h"

namespace magbrush {

// Persisted in job specs by name ("maxwell_garnett", "lichtenecker", "bruggeman").
enum class MixingRule { kMaxwellGarnett, kLichtenecker, kBruggeman };

const char* mixing_rule_name(MixingRule rule);
// Throws Error(kInvalidInput) naming the accepted names.
MixingRule parse_mixing_rule(const std::string& name);

// Effective relative permittivity of spheres of eps_r_particle at volume fraction f in air
// (eps_r = 1). REQUIRES 0 <= f <= 1, eps_r_particle >= 1.
//   Maxwell Garnett: eps = 1 + 3 f beta / (1 - f beta), beta = (eps_p - 1) / (eps_p + 2).
//   Lichtenecker:    eps = eps_p^f.
//   Bruggeman:       f (eps_p - e)/(eps_p + 2e) + (1 - f)(1 - e)/(1 + 2e) = 0, positive root.
double mix_permittivity(double fraction, double eps_r_particle, MixingRule rule);

// Volume (m^3) of the sphere (centre cx, cy, radius r) above the square [x0, x1] x [y0, y1],
// i.e. the integral of its chord length 2 sqrt(r^2 - (x-cx)^2 - (y-cy)^2) over the square.
double sphere_column_volume_m3(double cx_m, double cy_m, double radius_m, double x0_m, double x1_m,
                               double y0_m, double y1_m);

// Area (m^2) of the disc (centre cx, cy, radius r) inside the rectangle [x0, x1] x [y0, y1].
double disc_rectangle_area_m2(double cx_m, double cy_m, double radius_m, double x0_m, double x1_m,
                              double y0_m, double y1_m);

// Carrier volume fraction per cell of `layout` for spheres at centres_m (x, y used; z ignored)
// with radii_m in a slab of axial length slab_length_m. Spheres partly outside the grid
// contribute the part inside. Throws Error(kInvalidInput) on mismatched sizes, non-positive
// radius or slab length, or a sphere diameter larger than the slab. Deterministic: the sum over
// spheres runs in input order whatever the thread count.
Grid2D carrier_volume_fraction(const GridLayout& layout, const std::vector<Vec3>& centres_m,
                               const std::vector<double>& radii_m, double slab_length_m);

// eps_r per cell = mix_permittivity(f, eps_r_carrier, rule) with f from
// carrier_volume_fraction. Throws on eps_r_carrier < 1 as well.
Grid2D carrier_permittivity(const GridLayout& layout, const std::vector<Vec3>& centres_m,
                            const std::vector<double>& radii_m, double slab_length_m,
                            double eps_r_carrier, MixingRule rule = MixingRule::kMaxwellGarnett);

// eps_r per cell for a dielectric cylinder (a disc in the cross-section) in air: the cell's
// area fraction mixed by `rule`. Used for the dielectric-cylinder validation case.
Grid2D disc_permittivity(const GridLayout& layout, double cx_m, double cy_m, double radius_m,
                         double eps_r_disc, MixingRule rule = MixingRule::kMaxwellGarnett);

}  // namespace magbrush
