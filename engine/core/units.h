// Physical constants in SI units. The engine works in SI throughout; no reduced units.
#pragma once

#include <numbers>

namespace magbrush {

inline constexpr double kPi = std::numbers::pi;
// Vacuum permeability mu_0 in H/m (4 pi 1e-7; the paper rounds it to 1.26e-6).
inline constexpr double kMu0_H_per_m = 4.0e-7 * kPi;
// Vacuum permittivity epsilon_0 in F/m.
inline constexpr double kEps0_F_per_m = 8.8541878128e-12;

}  // namespace magbrush
