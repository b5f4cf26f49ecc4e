// Automatic fidelity: the rule that picks a run's method settings from the scene's physics.
//
// A spec with /fidelity/mode "auto" asks for the cheapest time step, dipole cutoff, moment
// update interval and Poisson settings whose error stays within /fidelity/tolerance_percent
// (T) of the reference (the paper's dt of 1e-8 s, moments re-solved every step at a wide
// cutoff, a Poisson solve at every observables row) for the summary metrics of
// /fidelity/metrics. The rule (docs/accuracy.md, "Automatic fidelity", gives the data it was
// calibrated on and its margins):
//   - each method choice k has an error model e_k,m(x) per metric m, with one coefficient per
//     metric and choice in kFidelityCoefficients (fidelity.cc): the only calibrated numbers;
//   - the tolerance is split into shares (time step, cutoff, update interval with the held
//     dipole forces, the far carriers' moments, electric), and
//     each choice is the cheapest x with max over the asked metrics of e_k,m(x) <= share_k T;
//   - the time step is a fraction of the engine's own critical-step estimate of the carrier
//     contacts (sim/simulation.h, forces/particle_contacts.h and forces/walls.h: carrier size,
//     stiffness, damping); the update interval follows from how far carriers move relative to
//     each other per interval (sleeve speeds x steps x dt, in diameters), and the dipole forces
//     are held between the solves unless an asked metric forbids it (drag, torque, electric);
//     the far carriers' moments are re-solved every 4th solve when its measured error fits
//     its share; the cutoff from the
//     dipole coupling beta = (mu_r - 1) / (mu_r + 2) (eq. 12); the Poisson interval from the
//     bias frequency and the grid spacing from the carrier diameter;
//   - with mutual dipoles, each carrier's own far field and gradient (the pairs beyond the
//     cutoff and the axial images, far_field.h), re-made at the longest interval whose error
//     fits what the other choices leave of T (rule version 3);
//   - no Poisson solve when no electric metric is asked for (the potential is one-way: it does
//     not act on the carriers, so the other metrics are bit-identical without it);
//   - mutual dipoles are dropped (method "external") only when the mutual amplification of the
//     moments, 1 / (1 - beta zeta(3) / 2), moves the dipole forces by less than the cutoff's
//     share of T: in the covered range of mu_r that means mu_r close to 1; shear per contact
//     moves by -61 % without them at the paper's mu_r.
// A method field the spec sets itself is "given": the rule keeps it and picks the rest around
// it (a given dt_s sets the update interval's steps, for example). A scene outside the
// calibrated range (carrier size, stiffness, mu_r, ...) is refused with the pointer of the
// field and the covered range.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/job_spec.h"

namespace magbrush {

// The version of the rule and its coefficients: recorded in each result. (The spec hash of an
// auto spec follows the rule's choices themselves: they are resolved into its canonical form.)
inline constexpr int kFidelityRuleVersion = 3;

// The summary metrics /fidelity/metrics may name: the base names of the summary's
// <name>_mean keys (carriers_in_nip, shear_per_contact_uN, ..., brush_speed_ratio_nip) and the
// electric field_fluctuation_relative_std and field_mean_enhancement.
const std::vector<std::string>& fidelity_metric_names();
bool is_fidelity_metric(const std::string& name);
// Whether the metric comes from the Poisson solve (the electric metrics).
bool is_electric_metric(const std::string& name);

// The method fields the rule sets, as JSON pointers: /run/dt_s, /dipoles/method,
// /dipoles/cutoff_diameters, /dipoles/update_interval_steps, /electric/enabled,
// /electric/solve_every, /electric/grid_spacing_m.
const std::vector<std::string>& fidelity_method_fields();

// One method setting of a resolved spec.
struct FidelityChoice {
  std::string pointer;  // the spec field, e.g. "/run/dt_s"
  std::string key;      // its name in the summary row: fidelity_<key>, e.g. "dt_s"
  double value = 0.0;   // booleans and methods as 1 / 0 (electric on, mutual dipoles)
  bool given = false;   // set by the spec itself: the rule kept it
  std::string reason;   // why (the formula and its numbers, or "given by the spec")
};

// What the rule chose and why: recorded in the result (parameters/fidelity, docs/results.md),
// the summary row and `magbrush validate`.
struct FidelityRecord {
  double tolerance_percent = 0.0;
  std::vector<std::string> metrics;
  double critical_time_step_s = 0.0;  // the contact estimate the time step is a fraction of
  // The rule's bound on the largest deviation of an asked metric from the reference (%): the
  // sum of the error models at the choices (given choices included, when modelled).
  double predicted_error_percent = 0.0;
  std::vector<FidelityChoice> choices;

  // The summary row's keys: fidelity_rule_version, fidelity_tolerance_percent,
  // fidelity_predicted_error_percent, fidelity_critical_time_step_s, fidelity_<key> per
  // choice and fidelity_given_<key> (1 given, 0 the rule's); numbers only.
  nlohmann::json summary_fields() const;
  // The record as JSON (parameters/fidelity/record_json of a result).
  nlohmann::json to_json() const;
  // Human-readable lines, one per choice with its reason (`magbrush validate`).
  std::string text() const;
};

// The spec in its auto-fidelity form: `spec` with the method fields that spec.fidelity.given
// does not list set by the rule, for spec.fidelity.tolerance_percent and metrics.
// spec.fidelity.mode is left as it is and a manual spec is resolved too, as if it were auto
// (what `magbrush bench full --fidelity auto` needs: its given list is empty, so every method
// field is the rule's). To run the result as an auto job that records its choices, set
// fidelity.mode = kAuto (and fidelity.given as wanted) before to_json(): canonicalising it
// then resolves to the same settings. Fills *record when given. Throws Error(kInvalidInput) naming
// the field and the covered range when the scene lies outside what the rule was calibrated for, or
// when a choice does not fit the scene (a cutoff longer than the periodic length allows).
JobSpec resolve_fidelity(const JobSpec& spec, FidelityRecord* record);

// The critical time step of the carrier contacts (pair and wall, normal and tangential) that
// the engine will estimate for the scene, from the carriers' size, density and material, with
// the tangential dashpot integrated by `scheme` (/run/tangential_damping).
double contact_critical_time_step_s(const CarrierSpec& carriers,
                                    TangentialDamping scheme = TangentialDamping::kExplicit);

}  // namespace magbrush
