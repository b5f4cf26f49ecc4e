// The rule of automatic fidelity (jobs/fidelity.h); its data and margins: docs/accuracy.md,
// "Automatic fidelity".
#include "jobs/fidelity.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "core/error.h"
#include "core/number_text.h"
#include "forces/particle_contacts.h"
#include "forces/voigt_contact.h"
#include "forces/walls.h"
#include "particles/particle_store.h"

namespace magbrush {
namespace {

constexpr double kZeta3 = 1.2020569031595942;  // Apery's constant: the chain sum of 1/k^3

// The error models, one row of coefficients per metric: a metric's deviation from the
// reference, in percent, at the rule's choices is
//   time step:        dt_pct      x (dt / dt_c)^2               dt_c: the contact critical step
//                     (dt_implicit_pct with the implicit        of the explicit scheme (the
//                     tangential dashpot)                        tangential dashpot's time);
//                                                                a quadratic fit of the
//                                                                measured deviations
//   update interval:  update_pct  x v n dt / d                  carriers' travel between
//                                                                solves, in diameters
//   held forces:      hold_pct    x v J dt / d                  travel between force updates
//                                                                (J = n: forces updated at
//                                                                each solve); < 0: not allowed
//   cutoff:           cutoff_pct  x beta (c^-p - c_ref^-p) / (2^-p - c_ref^-p)
//                                                                c in diameters, beta eq. (12)
//   grid spacing:     grid_pct    x ((h / d)^2 - (h_ref / d)^2)   second-order differences
//   Poisson interval: poisson_pct x f dt_solve                  bias periods between solves
//   far field:        far_field_pct x v n_ff dt / d             carriers' travel between the
//                                                                far field's updates
// so that cutoff_pct is the deviation at a cutoff of 2 diameters, the others the deviation
// per unit of their variable. The coefficients are least-squares fits through the origin of
// the deviations measured on the small scene (docs/accuracy.md, "Automatic fidelity": the
// runs, their seeds and standard errors), noise counted as error. Where a metric cannot
// calibrate a choice (the nip count of the small scene is saturated; drag and torque per
// contact scatter more than their means) it takes the row of a metric it follows (named in
// the comment). This table is the only place they live; raise kFidelityRuleVersion with them.
struct MetricCoefficients {
  const char* name;
  bool electric;
  double dt_pct;           // explicit tangential dashpot
  double dt_implicit_pct;  // implicit tangential dashpot (/run/tangential_damping)
  double update_pct;
  double hold_pct;
  double cutoff_pct;
  double grid_pct;
  double poisson_pct;
  double far_field_pct;  // % per diameter of travel between far-field updates
};

constexpr MetricCoefficients kFidelityCoefficients[] = {
    // name, electric, dt explicit and implicit (% per (dt/dt_c)^2), update (% per diameter),
    // held forces (% per diameter; -1: not allowed), cutoff (% at 2 d), grid (% per (h/d)^2),
    // Poisson (% per bias period), far field (% per diameter). Shear and contacts: the
    // four-seed calibration study (study-calib.json) for the explicit time step and the update
    // interval, the three-seed study of the tangential dashpot (study-dt.json) for the
    // implicit time step (the brush speeds and the electric rows keep the explicit
    // coefficients there: not resolved), the held-force study (study-hold.json) for the held
    // forces. The other rows' time-step coefficients are their earlier linear ones at the
    // point they were measured (dt 5e-8 s = 0.276 dt_c) divided by 0.276; the brush-speed
    // update rows are the earlier fits times the validation factors (x1.95 x2.27 in the nip,
    // x2.8 x3.5 upstream). Far field (version 3): whole small-scene runs with each carrier's
    // own far field (far_field_mode "carriers") re-made every 250, 1,000 and 4,000 steps at dt
    // 5e-8 s (0.06, 0.24, 0.96 diameters of travel), three seeds each, the window 3-5 ms, the
    // deviations from every 250 steps fitted through the origin (docs/accuracy.md, "The far
    // field in the automatic fidelity"); the shear's cutoff row is measured with the far field
    // on (a map of it; cutoff 2 against 2.5: -10.4 %), the other cutoff rows without it. The nip
    // count takes the contacts' rows (saturated on the small
    // scene); drag, torque and the electric metrics take the largest far-field row (not
    // measured).
    {"brush_speed_ratio_nip", false, 194.0, 194.0, 1192.0, 1160.0, 72.6, 0.0, 0.0, 12.2},
    {"brush_speed_ratio_upstream", false, 152.0, 152.0, 3272.0, 1300.0, 63.7, 0.0, 0.0, 2.1},
    {"carriers_in_nip", false, 7.6, 6.9, 443.0, 220.0, 65.9, 0.0, 0.0,
     3.7},  // as development_roll_contacts
    {"development_roll_contacts", false, 7.6, 6.9, 443.0, 220.0, 65.9, 0.0, 0.0, 3.7},
    // Drag and torque: net tangential forces, small signed means whose standard errors exceed
    // 10-40 % of them; time step as shear, update interval as the contacts' earlier
    // (conservative) row, held forces not allowed (every J > 1 moved them by 45-77 %).
    {"development_roll_drag_per_contact_uN", false, 22.9, 8.4, 2645.0, -1.0, 65.9, 0.0, 0.0, 12.2},
    {"development_roll_torque_N_m", false, 22.9, 8.4, 2645.0, -1.0, 65.9, 0.0, 0.0, 12.2},
    // Electric: held forces not measured with the potential on: not allowed.
    {"field_fluctuation_relative_std", true, 15.6, 15.6, 1554.0, -1.0, 21.3, 317.0, 0.47, 12.2},
    {"field_mean_enhancement", true, 1.81, 1.81, 193.0, -1.0, 3.3, 101.0, 0.47,
     12.2},  // Poisson: as above
    {"shear_per_contact_uN", false, 22.9, 8.4, 423.0, 60.0, 10.4, 0.0, 0.0, 4.2},
};

// The reference's settings the models are relative to, and the cutoff model's exponent.
constexpr double kReferenceCutoffDiameters = 2.5;  // the reference runs' cutoff
constexpr double kCutoffExponent = 6.0;
constexpr double kReferenceGridDiameters = 0.2;  // h_ref / d: 1e-5 m for 50 um carriers

// Far from the nip (/dipoles/far_update_factor): the factor the rule uses and the largest
// deviation measured with it over every metric (0.35 % on a small scene with a quarter of its
// carriers far, 0.24 % on the paper's scene with half of them far; docs/accuracy.md), taken
// as its error for every metric. The margin condition (no carrier crosses the 5 deg margin
// between two classifications: v K n dt against the margin's arc, below 1e-4 of it in the
// covered range) holds everywhere in the covered range, so it is not checked.
constexpr int kFarUpdateFactor = 4;
constexpr double kFarErrorPercent = 0.35;

// The tolerance's shares: mechanical metrics only / with an electric metric.
struct Shares {
  double dt, update, cutoff, far, grid, poisson;
};
constexpr Shares kMechanicalShares = {0.45, 0.25, 0.2, 0.1, 0.0, 0.0};
constexpr Shares kElectricShares = {0.35, 0.2, 0.15, 0.1, 0.1, 0.1};

// Limits of the choices: where the methods are known to fail, or the edge of what was
// measured (the rule does not extrapolate past it).
constexpr double kMaxDtFraction = 0.5;       // the bounded tangential instability starts at
                                             // 0.83 of the estimate (docs/accuracy.md)
constexpr double kMinCutoffDiameters = 2.0;  // the narrowest cutoff measured
constexpr double kMaxGridDiameters = 0.4;    // the coarsest grid measured, h / d
constexpr double kMaxPoissonPeriods = 0.15;  // the longest solve interval measured, f dt_solve
constexpr std::int64_t kMaxUpdateInterval = 100;
constexpr double kMaxFarFieldTravelDiameters = 0.96;   // the far field's longest measured interval
constexpr std::int64_t kMaxFarFieldInterval = 100000;  // surfaces at rest

// The covered range: the scenes the coefficients are taken to hold for (calibrated on the
// paper's carriers, 50 um, E 0.1 GPa, mu_r 1e4, at the paper's speeds).
void check_covered(const std::string& pointer, double value, double lo, double hi,
                   const std::string& unit) {
  if (value >= lo && value <= hi) return;
  throw Error(Code::kInvalidInput,
              "automatic fidelity covers " + pointer.substr(pointer.rfind('/') + 1) + " in [" +
                  number_text(lo, 6) + ", " + number_text(hi, 6) + "]" +
                  (unit.empty() ? "" : " " + unit) + ", got " + number_text(value, 10) +
                  " (its rule is calibrated for the paper's carriers, docs/accuracy.md); use "
                  "/fidelity/mode \"manual\" and set the method fields",
              Where{.pointer = pointer});
}

void check_scene_covered(const JobSpec& s) {
  const CarrierSpec& c = s.carriers;
  check_covered("/carriers/diameter_m", c.diameter_m, 20e-6, 100e-6, "m");
  check_covered("/carriers/diameter_geometric_std", c.diameter_geometric_std, 1.0, 1.3, "");
  check_covered("/carriers/density_kg_m3", c.density_kg_m3, 2000, 8000, "kg/m^3");
  check_covered("/carriers/young_modulus_Pa", c.young_modulus_Pa, 1e7, 1e9, "Pa");
  check_covered("/carriers/damping_ratio", c.damping_ratio, 0.5, 1.5, "");
  check_covered("/carriers/friction_coefficient", c.friction_coefficient, 0.2, 1.0, "");
  check_covered("/dipoles/relative_permeability", s.dipoles.relative_permeability, 1.0, 1e6, "");
  check_covered("/supply/solid_fraction", s.supply.solid_fraction, 0.3, 0.6, "");
  check_covered("/motion/magnet_sleeve_speed_m_per_s", s.motion.magnet_sleeve_speed_m_per_s, 0.05,
                1.0, "m/s");
  check_covered("/motion/development_roll_speed_m_per_s", s.motion.development_roll_speed_m_per_s,
                0.0, 1.0, "m/s");
  check_covered("/electric/frequency_Hz", s.electric.frequency_Hz, 0.0, 2e4, "Hz");
}

const MetricCoefficients& coefficients(const std::string& metric) {
  for (const auto& m : kFidelityCoefficients) {
    if (metric == m.name) return m;
  }
  throw Error(Code::kInternal, "automatic fidelity: no coefficients for metric " + metric);
}

// The largest coefficient over the asked metrics, and the metric it belongs to.
struct Largest {
  double value = 0.0;
  std::string metric;
};
template <class Value>
requires std::is_invocable_r_v<double, Value, const MetricCoefficients&> Largest
largest(const std::vector<std::string>& metrics, Value value) {
  Largest out;
  for (const std::string& m : metrics) {
    const double v = value(coefficients(m));
    if (v > out.value) out = {v, m};
  }
  return out;
}
Largest largest(const std::vector<std::string>& metrics, double MetricCoefficients::*member) {
  return largest(metrics, [member](const MetricCoefficients& c) { return c.*member; });
}

std::string num(double v, int digits = 3) { return number_text(v, digits); }

bool listed(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

const std::vector<std::string>& fidelity_metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& m : kFidelityCoefficients) out.emplace_back(m.name);
    std::sort(out.begin(), out.end());
    return out;
  }();
  return names;
}

bool is_fidelity_metric(const std::string& name) { return listed(fidelity_metric_names(), name); }

bool is_electric_metric(const std::string& name) {
  return is_fidelity_metric(name) && coefficients(name).electric;
}

const std::vector<std::string>& fidelity_method_fields() {
  static const std::vector<std::string> fields = [] {
    std::vector<std::string> out = {"/run/dt_s",
                                    "/run/tangential_damping",
                                    "/dipoles/method",
                                    "/dipoles/cutoff_diameters",
                                    "/dipoles/update_interval_steps",
                                    "/dipoles/force_interval_steps",
                                    "/dipoles/far_update_factor",
                                    "/dipoles/far_field_interval_steps",
                                    "/dipoles/far_field_mode",
                                    "/electric/enabled",
                                    "/electric/solve_every",
                                    "/electric/grid_spacing_m"};
    std::sort(out.begin(), out.end());
    return out;
  }();
  return fields;
}

double contact_critical_time_step_s(const CarrierSpec& c, TangentialDamping scheme) {
  // The engine's own estimate (forces/particle_contacts.h, forces/walls.h) for the smallest
  // carrier present: one carrier is enough, the estimate takes the smallest radius and mass.
  VoigtMaterial material;
  material.tangential_damping = scheme;
  material.young_modulus_Pa = c.young_modulus_Pa;
  material.poisson_ratio = c.poisson_ratio;
  material.friction = c.friction_coefficient;
  material.damping_ratio = c.damping_ratio;
  const VoigtContact law(material);
  VanDerWaalsParams vdw;
  vdw.enabled = false;
  ParticleStore p;
  const double d_min =
      c.diameter_m / std::pow(c.diameter_geometric_std, c.diameter_truncation_sigmas);
  p.add(Vec3::Zero(), 0.5 * d_min, c.density_kg_m3);
  const ParticleContacts<VoigtContact> pairs(law, vdw, 0.0);
  const WallContacts<VoigtContact> walls(law, vdw,
                                         {Wall{"sleeve", CylinderWall{0.0, 0.0, 1.0, 0.0}}});
  return std::min(pairs.critical_time_step(p), walls.critical_time_step(p));
}

JobSpec resolve_fidelity(const JobSpec& spec, FidelityRecord* record) {
  check_scene_covered(spec);
  const FidelitySpec& fid = spec.fidelity;
  const std::vector<std::string>& given = fid.given;
  const double T = fid.tolerance_percent;
  bool electric_asked = false;
  for (std::size_t i = 0; i < fid.metrics.size(); ++i) {
    if (!is_electric_metric(fid.metrics[i])) continue;
    electric_asked = true;
    if (listed(given, "/electric/enabled") && !spec.electric.enabled) {
      throw Error(Code::kInvalidInput,
                  "metrics[" + std::to_string(i) + "] = \"" + fid.metrics[i] +
                      "\" is electric, but the spec switches the Poisson solve off "
                      "(/electric/enabled false)",
                  Where{.pointer = "/fidelity/metrics/" + std::to_string(i)});
    }
  }
  const Shares share = electric_asked ? kElectricShares : kMechanicalShares;
  JobSpec out = spec;
  FidelityRecord rec;
  rec.tolerance_percent = T;
  rec.metrics = fid.metrics;
  const double d = spec.carriers.diameter_m;
  // The unit of the time step: the explicit scheme's estimate, the tangential dashpot's time
  // (the implicit scheme's own estimate is the normal mode's, which it does not reach).
  const double dt_c = contact_critical_time_step_s(spec.carriers, TangentialDamping::kExplicit);
  double predicted = 0.0;
  // Records a choice: the rule's value, or the spec's own when the field is given (then the
  // rule's value is not applied: returns false).
  auto choose = [&](const std::string& pointer, const std::string& key, double rule_value,
                    double spec_value, const std::string& reason) {
    const bool is_given = listed(given, pointer);
    rec.choices.push_back({pointer, key, is_given ? spec_value : rule_value, is_given,
                           is_given ? "given by the spec" : reason});
    return !is_given;
  };

  // The tangential dashpot: implicit (at the same step, its error is the smaller one in every
  // calibrated row; at 1e-7 s shear +1.3 % against -7.6 % explicit).
  {
    const std::string reason =
        "implicit: the dashpot stays accurate to 0.55 dt_c (explicit: its slip factor "
        "1 - eta dt / m changes sign there)";
    if (choose("/run/tangential_damping", "tangential_damping_implicit", 1.0,
               spec.run.tangential_damping == TangentialDamping::kImplicit ? 1.0 : 0.0, reason)) {
      out.run.tangential_damping = TangentialDamping::kImplicit;
    }
  }
  const bool implicit = out.run.tangential_damping == TangentialDamping::kImplicit;
  rec.critical_time_step_s =
      contact_critical_time_step_s(spec.carriers, out.run.tangential_damping);
  // Time step, a fraction of the explicit contact critical step: dt_pct (dt / dt_c)^2 <= share T.
  {
    const Largest a = largest(
        fid.metrics, implicit ? &MetricCoefficients::dt_implicit_pct : &MetricCoefficients::dt_pct);
    const double fraction =
        std::min(a.value > 0 ? std::sqrt(share.dt * T / a.value) : kMaxDtFraction, kMaxDtFraction);
    // A whole number of steps per observables row, at least one: a row shorter than the
    // rule's step makes the step the row (check_consistency then refuses a run of too many).
    const double row_s = spec.outputs.observables_interval_s;
    const double dt = row_s / std::max(1.0, std::ceil(row_s / (fraction * dt_c) - 1e-9));
    if (!(dt > 0)) {  // a tolerance so small that the step fraction underflows to zero
      throw Error(Code::kInvalidInput,
                  "tolerance_percent = " + num(T) + " gives no time step: the rule's step, " +
                      num(fraction) + " of the critical step, is zero",
                  Where{.pointer = "/fidelity/tolerance_percent"});
    }
    const std::string reason =
        "dt = sqrt(" + num(share.dt) + " T / " + num(a.value) + " %) x dt_c = " + num(fraction) +
        " x " + num(dt_c, 4) + " s (explicit contact critical step; " +
        (implicit ? "implicit" : "explicit") + " dashpot's coefficient of " + a.metric +
        "; at most " + num(kMaxDtFraction) +
        " dt_c), rounded down to a whole number of steps per observables row";
    if (choose("/run/dt_s", "dt_s", dt, spec.run.dt_s, reason)) out.run.dt_s = dt;
    const double x = out.run.dt_s / dt_c;
    predicted += a.value * x * x;
  }
  // Mutual dipoles: dropped only when the chain amplification of the moments moves the dipole
  // forces (~ m^2) by less than the cutoff's share of T.
  const double mu_r = spec.dipoles.relative_permeability;
  const double beta = (mu_r - 1.0) / (mu_r + 2.0);
  {
    const double amplification = 1.0 / (1.0 - beta * kZeta3 / 2.0);
    const double mutual_pct = 100.0 * (amplification * amplification - 1.0);
    const bool mutual = mutual_pct > share.cutoff * T;
    const std::string reason =
        "mutual dipoles move the dipole forces by up to (A^2 - 1) = " + num(mutual_pct) +
        " % (A = 1 / (1 - beta zeta(3) / 2), beta = " + num(beta) + ")" +
        (mutual ? ", above " : ", within ") + num(share.cutoff * T) + " % (cutoff share of T)";
    if (choose("/dipoles/method", "mutual_dipoles", mutual ? 1.0 : 0.0,
               spec.dipoles.method == DipoleMethod::kMutual ? 1.0 : 0.0, reason)) {
      out.dipoles.method = mutual ? DipoleMethod::kMutual : DipoleMethod::kExternal;
    }
    if (out.dipoles.method == DipoleMethod::kExternal && !mutual) predicted += mutual_pct;
  }
  // Cutoff: cutoff_pct beta (c^-p - c_ref^-p) / (2^-p - c_ref^-p) <= share T, within
  // [kMinCutoffDiameters, c_ref].
  {
    const Largest k = largest(fid.metrics, &MetricCoefficients::cutoff_pct);
    const double p = kCutoffExponent, c_ref = kReferenceCutoffDiameters;
    const double unit = std::pow(2.0, -p) - std::pow(c_ref, -p);
    auto error_at = [&](double c) {
      return k.value * beta * (std::pow(c, -p) - std::pow(c_ref, -p)) / unit;
    };
    double c = c_ref;
    if (k.value * beta > 0) {
      c = std::pow(std::pow(c_ref, -p) + share.cutoff * T * unit / (k.value * beta), -1.0 / p);
    }
    c = std::clamp(std::ceil(c * 20.0 - 1e-9) / 20.0, kMinCutoffDiameters, c_ref);  // up, 0.05
    const std::string reason =
        "c from " + num(k.value) + " % x beta " + num(beta) + " x (c^-" + num(p) + " - " +
        num(c_ref) + "^-" + num(p) + ") / (2^-" + num(p) + " - " + num(c_ref) + "^-" + num(p) +
        ") <= " + num(share.cutoff) + " T (coefficient of " + k.metric + "), in [" +
        num(kMinCutoffDiameters) + ", " + num(c_ref) + "] diameters, rounded up to 0.05" +
        "; the shear's row is measured with the far field on, the others without it; the pairs "
        "beyond the cutoff come from the far field (/dipoles/far_field_interval_steps): without "
        "it no cutoff is converged, the moments in the nip of the paper's scene at 2.5 "
        "diameters being 30 % (without the counter magnet) and 66 % (with it) above those of "
        "every pair and axial image (magbrush bench cutoff; docs/accuracy.md, the dipole "
        "cutoff)";
    if (choose("/dipoles/cutoff_diameters", "cutoff_diameters", c, spec.dipoles.cutoff_diameters,
               reason)) {
      out.dipoles.cutoff_diameters = c;
      const double d_max = spec.carriers.max_diameter_m();
      const double need = 2.0 * (c + spec.dipoles.skin_diameters) * d_max;
      if (out.dipoles.method == DipoleMethod::kMutual && spec.geometry.axial_length_m < need) {
        throw Error(
            Code::kInvalidInput,
            "automatic fidelity at tolerance " + num(T) + " % needs a dipole cutoff of " + num(c) +
                " diameters, and axial_length_m = " + num(spec.geometry.axial_length_m, 10) +
                " m is below twice its range (" + num(need, 10) +
                " m); lengthen the sector, raise /fidelity/tolerance_percent or give "
                "/dipoles/cutoff_diameters",
            Where{.pointer = "/geometry/axial_length_m"});
      }
    }
    if (out.dipoles.method == DipoleMethod::kMutual) {
      predicted += std::max(0.0, error_at(out.dipoles.cutoff_diameters));
    }
  }
  // Update interval and held forces: (update_pct + hold_pct) v n dt / d <= share T with the
  // forces updated at each solve (J = n) when every asked metric allows held forces, else
  // update_pct v n dt / d <= share T with the forces at every step (J = 1); v the faster
  // surface.
  {
    bool hold = out.dipoles.method == DipoleMethod::kMutual;
    std::string blocker;
    for (const std::string& m : fid.metrics) {
      if (coefficients(m).hold_pct < 0) {
        hold = false;
        if (blocker.empty()) blocker = m;
      }
    }
    const Largest b = largest(fid.metrics, [hold](const MetricCoefficients& c) {
      return c.update_pct + (hold ? c.hold_pct : 0.0);
    });
    const double v = std::max(std::abs(spec.motion.magnet_sleeve_speed_m_per_s),
                              std::abs(spec.motion.development_roll_speed_m_per_s));
    const double travel_per_step = v * out.run.dt_s / d;                    // diameters
    const double allowed = b.value > 0 ? share.update * T / b.value : 1e9;  // diameters
    // Surfaces at rest (v = 0): no travel, the longest interval.
    const double steps = travel_per_step > 0 ? std::floor(allowed / travel_per_step)
                                             : static_cast<double>(kMaxUpdateInterval);
    const auto n =
        static_cast<std::int64_t>(std::clamp(steps, 1.0, static_cast<double>(kMaxUpdateInterval)));
    const std::string what = hold ? "moment solves and force updates" : "solves";
    const std::string reason = "n = " + num(share.update) + " T / " + num(b.value) +
                               " % / (v dt / d) with v = " + num(v) + " m/s: carriers travel " +
                               num(travel_per_step * static_cast<double>(n)) +
                               " diameters between " + what + " (coefficient of " + b.metric +
                               (hold ? ", moments and held forces" : "") + ")";
    if (choose("/dipoles/update_interval_steps", "update_interval_steps", static_cast<double>(n),
               spec.dipoles.update_interval_steps, reason)) {
      out.dipoles.update_interval_steps = static_cast<int>(n);
    }
    const int J = hold ? out.dipoles.update_interval_steps : 1;
    const std::string hold_reason =
        hold ? "the forces held between the moment solves (every asked metric allows it)"
             : (blocker.empty()
                    ? "no mutual dipoles: nothing to hold"
                    : "forces at every step: held forces are not allowed for " + blocker);
    if (choose("/dipoles/force_interval_steps", "force_interval_steps", static_cast<double>(J),
               spec.dipoles.force_interval_steps, hold_reason)) {
      out.dipoles.force_interval_steps = J;
    }
    predicted += b.value * travel_per_step * out.dipoles.update_interval_steps;
  }
  // Far from the nip: the far carriers' moments every kFarUpdateFactor solves when its
  // measured error fits the far share of T.
  {
    const bool far =
        out.dipoles.method == DipoleMethod::kMutual && kFarErrorPercent <= share.far * T;
    const std::string reason =
        far ? "far carriers re-solved every " + std::to_string(kFarUpdateFactor) +
                  " solves: measured error " + num(kFarErrorPercent) +
                  " % <= " + num(share.far * T) + " % (far share of T)"
            : (out.dipoles.method == DipoleMethod::kMutual
                   ? "every carrier at every solve: the measured error " + num(kFarErrorPercent) +
                         " % exceeds " + num(share.far * T) + " % (far share of T)"
                   : "no mutual dipoles");
    if (choose("/dipoles/far_update_factor", "far_update_factor", far ? kFarUpdateFactor : 1,
               spec.dipoles.far_update_factor, reason)) {
      out.dipoles.far_update_factor = far ? kFarUpdateFactor : 1;
    }
    if (out.dipoles.far_update_factor > 1) predicted += kFarErrorPercent;
  }
  // Poisson: off without an electric metric; else grid and interval within their shares.
  {
    const std::string reason = electric_asked
                                   ? "an electric metric is asked for"
                                   : "no electric metric is asked for: no Poisson solve (the "
                                     "potential does not act on the carriers)";
    if (choose("/electric/enabled", "electric", electric_asked ? 1.0 : 0.0,
               spec.electric.enabled ? 1.0 : 0.0, reason)) {
      out.electric.enabled = electric_asked;
    }
  }
  if (out.electric.enabled) {
    // Grid: grid_pct ((h/d)^2 - (h_ref/d)^2) <= share T, h in [h_ref, kMaxGridDiameters d].
    const Largest g = largest(fid.metrics, &MetricCoefficients::grid_pct);
    const double h_ref = kReferenceGridDiameters;
    double h_over_d = g.value > 0 ? std::sqrt(h_ref * h_ref + share.grid * T / g.value) : h_ref;
    h_over_d = std::clamp(h_over_d, h_ref, kMaxGridDiameters);
    const double h = std::min(std::floor(h_over_d * d * 1e7) / 1e7, 0.25 * spec.geometry.gap_m);
    const std::string grid_reason =
        "h = d sqrt(" + num(h_ref) + "^2 + " + num(share.grid) + " T / " + num(g.value) +
        " %) = " + num(h_over_d) + " d (coefficient of " + g.metric + "), in [" + num(h_ref) +
        " d, " + num(kMaxGridDiameters) + " d], at most gap / 4, rounded down to 0.1 um";
    if (choose("/electric/grid_spacing_m", "grid_spacing_m", h, spec.electric.grid_spacing_m,
               grid_reason)) {
      out.electric.grid_spacing_m = h;
    }
    // Interval: poisson_pct f dt_solve <= share T, at most kMaxPoissonPeriods periods.
    const Largest pc = largest(fid.metrics, &MetricCoefficients::poisson_pct);
    const double f = spec.electric.frequency_Hz;
    const double row_s = spec.outputs.observables_interval_s;
    double periods = pc.value > 0 ? share.poisson * T / pc.value : kMaxPoissonPeriods;
    periods = std::min(periods, kMaxPoissonPeriods);
    const double interval_s = f > 0 ? periods / f : row_s;  // a constant bias: once a row
    const auto every = static_cast<std::int64_t>(
        std::clamp(std::floor(interval_s / out.run.dt_s + 1e-9), 1.0, 1e9));
    const std::string poisson_reason =
        "every = " + num(share.poisson) + " T / (" + num(pc.value) + " % x f " + num(f) +
        " Hz dt) steps, at most " + num(kMaxPoissonPeriods) + " bias periods (coefficient of " +
        pc.metric + "): " + num(static_cast<double>(every) * out.run.dt_s * f) +
        " periods between solves";
    if (choose("/electric/solve_every", "poisson_interval_steps", static_cast<double>(every),
               static_cast<double>(spec.electric.solve_every), poisson_reason)) {
      out.electric.solve_every = every;
    }
    const double hd = out.electric.grid_spacing_m / d;
    predicted += std::max(0.0, g.value * (hd * hd - h_ref * h_ref)) +
                 pc.value * f * static_cast<double>(out.electric.solve_every) * out.run.dt_s;
  }
  // The far field (/dipoles/far_field_interval_steps, far_field_mode): with mutual dipoles the
  // pairs beyond the cutoff and the axial images are added, each carrier holding its own far
  // field and gradient re-made every n_ff steps (without them the nip's moments are 26-66 %
  // too high on the paper's scene and the small scene's shear per contact nearly doubles). Its
  // error, far_field_pct v n_ff dt / d, takes what the other choices leave of T: n_ff is the
  // longest interval that fits it, at least the moment update interval and at most
  // kMaxFarFieldTravelDiameters of travel (the longest measured).
  {
    const bool mutual = out.dipoles.method == DipoleMethod::kMutual;
    const Largest f = largest(fid.metrics, &MetricCoefficients::far_field_pct);
    const double v = std::max(std::abs(spec.motion.magnet_sleeve_speed_m_per_s),
                              std::abs(spec.motion.development_roll_speed_m_per_s));
    const double travel_per_step = v * out.run.dt_s / d;  // diameters
    const double left = std::max(0.0, T - predicted);
    std::int64_t n = 0;
    std::string reason = "no mutual dipoles: no far field";
    if (mutual) {
      const double allowed = f.value > 0 ? std::min(left / f.value, kMaxFarFieldTravelDiameters)
                                         : kMaxFarFieldTravelDiameters;  // diameters
      const double steps = travel_per_step > 0 ? std::floor(allowed / travel_per_step)
                                               : static_cast<double>(kMaxFarFieldInterval);
      n = static_cast<std::int64_t>(
          std::clamp(steps, static_cast<double>(std::max(1, out.dipoles.update_interval_steps)),
                     static_cast<double>(kMaxFarFieldInterval)));
      reason = "n = (T - " + num(predicted) + " % left by the other choices) / " + num(f.value) +
               " % / (v dt / d) with v = " + num(v) +
               " m/s: the far field (the pairs beyond the cutoff and the axial images) is "
               "re-made every " +
               num(travel_per_step * static_cast<double>(n)) +
               " diameters of travel "
               "(coefficient of " +
               f.metric + "; at least the update interval, at most " +
               num(kMaxFarFieldTravelDiameters) +
               " diameters); without it the moments in the "
               "nip are 26-66 % too high on the paper's scene (docs/accuracy.md, the dipole "
               "cutoff)";
    }
    if (choose("/dipoles/far_field_interval_steps", "far_field_interval_steps",
               static_cast<double>(n), static_cast<double>(spec.dipoles.far_field_interval_steps),
               reason)) {
      out.dipoles.far_field_interval_steps = static_cast<int>(n);
    }
    if (mutual && out.dipoles.far_field_interval_steps > 0) {
      predicted += f.value * travel_per_step * out.dipoles.far_field_interval_steps;
    }
    // Each carrier's own far field and gradient: a map's gradient misses 40-80 % of the far
    // force against every pair, each carrier's own 1-2 %, and the map's cell size moved the
    // contacts by up to 15 % where each carrier's own moved them by 3 %.
    using Mode = InducedDipoleOptions::FarFieldMode;
    const std::string mode_reason =
        mutual ? "each carrier's own far field and gradient (the far force): a map's gradient "
                 "misses 40-80 % of the far force against every pair, each carrier's own 1-2 % "
                 "(docs/accuracy.md)"
               : "no mutual dipoles: no far field";
    if (choose("/dipoles/far_field_mode", "far_field_carriers", mutual ? 1.0 : 0.0,
               spec.dipoles.far_field_mode == Mode::kCarriers ? 1.0 : 0.0, mode_reason)) {
      out.dipoles.far_field_mode = mutual ? Mode::kCarriers : Mode::kMap;
    }
  }
  rec.predicted_error_percent = predicted;
  if (record) *record = rec;
  return out;
}

nlohmann::json FidelityRecord::summary_fields() const {
  nlohmann::json j;
  j["fidelity_rule_version"] = kFidelityRuleVersion;
  j["fidelity_tolerance_percent"] = tolerance_percent;
  j["fidelity_predicted_error_percent"] = predicted_error_percent;
  j["fidelity_critical_time_step_s"] = critical_time_step_s;
  for (const FidelityChoice& c : choices) {
    j["fidelity_" + c.key] = c.value;
    j["fidelity_given_" + c.key] = c.given ? 1 : 0;
  }
  return j;
}

nlohmann::json FidelityRecord::to_json() const {
  nlohmann::json choices_json = nlohmann::json::array();
  for (const FidelityChoice& c : choices) {
    choices_json.push_back({{"pointer", c.pointer},
                            {"key", c.key},
                            {"value", c.value},
                            {"given", c.given},
                            {"reason", c.reason}});
  }
  return {{"rule_version", kFidelityRuleVersion},
          {"tolerance_percent", tolerance_percent},
          {"metrics", metrics},
          {"critical_time_step_s", critical_time_step_s},
          {"predicted_error_percent", predicted_error_percent},
          {"choices", choices_json}};
}

std::string FidelityRecord::text() const {
  std::string metrics_text;
  for (const std::string& m : metrics) metrics_text += (metrics_text.empty() ? "" : ", ") + m;
  std::string out = "fidelity: auto (rule version " + std::to_string(kFidelityRuleVersion) +
                    "), tolerance " + num(tolerance_percent) + " % for " + metrics_text + "\n";
  out += "  contact critical time step " + num(critical_time_step_s, 4) +
         " s; predicted largest error " + num(predicted_error_percent) + " %\n";
  for (const FidelityChoice& c : choices) {
    out += "  " + c.pointer + " = " + number_text(c.value, 6) + (c.given ? " (given)" : " (rule)") +
           ": " + c.reason + "\n";
  }
  return out;
}

}  // namespace magbrush
