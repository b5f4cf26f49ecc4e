// The `dipoles` section of a job spec: how induced moments are computed (induced_dipole.h).
//
//   "dipoles": {
//     "method": "mutual",              // "external" (magnets' field only) | "mutual"
//     "relative_permeability": 1e4,    // mu_r of the carriers, >= 1 (paper: 1e4)
//     "cutoff_diameters": 3.0,         // mutual pairs within cutoff (r_i + r_j), >= 1
//     "skin_diameters": 0.1,           // neighbour-list skin, [0, 10]
//     "solver": "krylov",              // "krylov" (conjugate gradients) | "fixed_point"
//     "tolerance": 1e-4,               // relative residual every solve ends below, (0, 0.5]
//     "inner_tolerance_ratio": 1.0,    // iterating solves go to tolerance x this, (0, 1]
//     "max_iterations": 500,           // per solve, >= 1
//     "damping": 1.0,                  // fixed-point relaxation factor, (0, 1]
//     "on_divergence": "krylov",       // fixed point diverged: "krylov" | "under_relax" | "error"
//     "update_interval_steps": 1,      // re-solve the moments every k steps, >= 1
//     "predictor": "previous"          // initial guess: "previous" solution | "linear"
//                                      // extrapolation from the last two
//   }
// Every key is optional (defaults as shown, those of InducedDipoleOptions); unknown keys, wrong
// types and out-of-range values throw Error(kInvalidInput) naming the JSON pointer.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "magnetics/induced_dipole.h"

namespace magbrush {

// `pointer` is the section's JSON pointer, e.g. "/dipoles".
InducedDipoleOptions parse_dipoles(const nlohmann::json& section, const std::string& pointer);

// Canonical JSON of the options (every key present): parse_dipoles(to_json(o)) == o.
nlohmann::json to_json(const InducedDipoleOptions& options);

}  // namespace magbrush
