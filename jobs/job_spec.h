// JobSpec: a job spec (JSON) as checked, typed sections with every default filled in.
//
// The spec is the contract between users, the service and the engine; its reference is
// docs/spec.md and its JSON Schema schemas/job.schema.json. Both are generated from the field
// tables in job_spec.cc (`magbrush validate --schema` / `--reference`), and the tests check
// that the files in the repository equal what the tables give.
//
// Layout: nine top-level sections, each an object; every key is optional and has the
// default below (the paper's setup, Mio et al. 2008), except the name, angle and polarity of a
// pole given in /magnets/magnet_roll/poles. Unknown keys, wrong types and
// out-of-range values are refused, and so are inconsistent combinations (a gap narrower than
// a carrier, a sector that does not hold the nip window, output intervals shorter than the time
// step, ...): parse_job_spec throws Error(kInvalidInput) whose Where::pointer is the JSON
// pointer of the offending field and whose message gives the value and the allowed range.
//
// canonical_job_spec returns to_json(parse_job_spec(spec)): every key present, every
// real-valued field a JSON double, so equal specs give equal text. What is built from a spec
// (the scene, its magnets, field map and electric options) is engine/scene/scene_builder.h.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "electric/permittivity.h"
#include "forces/contact_kinematics.h"
#include "jobs/canonical_spec.h"
#include "magnetics/induced_dipole.h"
#include "magnetics/magnet_config.h"
#include "magnetics/roll_geometry.h"

namespace magbrush {

// /geometry: the two rolls and the simulated sector (coordinates: magnetics/roll_geometry.h).
struct GeometrySpec {
  double magnet_roll_diameter_m = 0.020;       // magnet-roll sleeve, outer diameter
  double development_roll_diameter_m = 0.016;  // development roll, outer diameter
  double gap_m = 3.0e-4;                       // closest sleeve-to-roll distance, at the nip
  double axial_length_m = 5.0e-4;              // periodic length along the roll axes (z)
  double sector_start_deg = -30.0;             // upstream edge of the simulated sector
  double sector_end_deg = 30.0;                // downstream edge
  RollGeometry roll_geometry() const;
};

// /motion: sleeve surface speeds. The paper's rpm figures disagree with its m/s figures for
// the magnet roll (266.7 rpm at 20 mm would be 0.28 m/s); its m/s figures are authoritative.
struct MotionSpec {
  double magnet_sleeve_speed_m_per_s = 0.24;
  double development_roll_speed_m_per_s = 0.15;
  // true: the rolls turn in opposite senses, so both surfaces move the same way (+y) through
  // the nip (the paper's setup). false: the development-roll surface moves against the sleeve.
  bool counter_rotating = true;
};

// /carriers: the ferrite carrier beads (contact eqs 3-8, magnetic eqs 9-12, vdW eq. 13).
struct CarrierSpec {
  std::int64_t count = 10000;  // carriers in the simulation (kept constant)
  double diameter_m = 5.0e-5;  // diameter; the median (d50) when distributed
  // Log-normal size distribution: geometric standard deviation sigma_g of the diameter
  // (1 = all carriers of diameter_m), truncated at d50 * sigma_g^(+-truncation_sigmas).
  double diameter_geometric_std = 1.0;
  double diameter_truncation_sigmas = 2.0;
  double density_kg_m3 = 5000.0;
  double young_modulus_Pa = 1.0e8;     // E, eqs (5)-(6)
  double poisson_ratio = 0.3;          // nu, eqs (5)-(6)
  double friction_coefficient = 0.58;  // mu_f, eq. (4)
  double damping_ratio = 1.0;          // eta_n = damping_ratio * 2 sqrt(m K_n), eq. (7)
  // (mu_r of eq. (12) is /dipoles/relative_permeability, with the dipole options.)
  double hamaker_J = 7.9e-20;               // A, eq. (13)
  double vdw_min_separation_m = 4.0e-10;    // h at contact (Born repulsion), eq. (13)
  double vdw_cutoff_separation_m = 1.0e-6;  // surface separation beyond which vdW is dropped
  double relative_permittivity = 15.0;      // eps_r of a carrier, for the potential (eq. 16)

  // Largest diameter present: diameter_m * sigma_g^truncation_sigmas.
  double max_diameter_m() const;
};

// /supply: the developer layer entering at the upstream sector edge.
struct SupplySpec {
  double layer_thickness_m = 2.5e-4;  // layer thickness on the sleeve (set by a doctor blade)
  double solid_fraction = 0.5;        // volume fraction of carriers in the entering layer
  bool recycle = true;                // carriers leaving downstream re-enter upstream
};

// /electric: the potential between the sleeves, eqs (14)-(16).
struct ElectricSpec {
  bool enabled = true;
  double offset_V = 300.0;      // development-roll bias V(t) = offset + amplitude sin(2 pi f t)
  double amplitude_V = 1000.0;  // half the peak-to-peak voltage (2000 V p-p)
  double frequency_Hz = 3000.0;
  double charge_density_C_m3 = 0.0;  // rho in eq. (16)
  double grid_spacing_m = 1.0e-5;
  double region_half_height_m = 3.0e-3;  // solve region: |y| <= this (+-17 deg at the sleeve)
  double region_margin_m = 1.0e-4;       // region widened by this beyond the sleeves in x
  MixingRule mixing_rule = MixingRule::kMaxwellGarnett;  // eps of cells partly filled
  std::int64_t solve_every = 1000;                       // steps between solves
  double tolerance = 1.0e-8;                             // relative residual of the linear solve
  std::int64_t max_iterations = 20000;
};

// /run/stability_check: what a time step above the engine's critical-step estimate
// (sim/simulation.h) does.
enum class StabilityCheck {
  kRefuse,   // refused before the run, naming /run/dt_s and both steps (the default)
  kMonitor,  // explicit, recorded override: the run starts with a warning in its result, and
             // the run-time stability monitor stops it when it goes unstable
};

// /run/initial_state: start from the final checkpoint of another job (a settled scene, for the
// runs of a method study) instead of the initial fill. The job that produces it is named by its
// spec hash and must have /outputs/final_checkpoint; the queue holds a job with an initial state
// until that job succeeded (docs/service.md, "Jobs that start from another job's state").
struct InitialStateSpec {
  std::string settle_spec_hash;        // "" (the default): the initial fill; else 64 hex digits
  double perturbation_relative = 0.0;  // of the velocities at the start (NipScene::start_from)

  bool operator==(const InitialStateSpec&) const = default;
};

// /run: time stepping and execution.
struct RunSpec {
  double duration_s = 0.05;  // simulated time, warm-up included (paper: 5e6 x 1e-8 s)
  double warmup_s = 0.01;    // statistics start after this time
  double dt_s = 1.0e-8;
  StabilityCheck stability_check = StabilityCheck::kRefuse;
  // How the tangential contact dashpot is integrated (forces/contact_kinematics.h): explicit
  // (the default, today's results bit for bit) or implicit (accurate to larger steps).
  TangentialDamping tangential_damping = TangentialDamping::kExplicit;
  std::int64_t seed = 1;
  std::int64_t threads = 1;
  std::int64_t monitor_every = 1000;  // steps between stability checks
  double max_overlap_ratio = 0.1;     // stop when a contact overlap exceeds this x radius
  double progress_interval_s = 2.0;   // wall-clock seconds between progress reports
  InitialStateSpec initial_state;

  std::int64_t total_steps() const;  // round(duration_s / dt_s)
};

// /outputs/snapshot_fields: optional per-carrier arrays stored at each snapshot (position and
// radius are always stored).
struct SnapshotFieldsSpec {
  bool velocity = true;
  bool angular_velocity = true;
  bool magnetic_moment = true;
  bool radius = true;
  bool force = false;
};

// /outputs/field_map: the magnetic field map around the nip (fields/magnetic in the result,
// and `magbrush field`). A rectangle in the cross-section (x, y), sampled every spacing_m.
struct FieldMapSpec {
  bool enabled = true;
  double x_min_m = 0.0070;
  double x_max_m = 0.0136;
  double y_min_m = -0.0040;
  double y_max_m = 0.0040;
  double spacing_m = 5.0e-5;
};

// /outputs: what the result file holds.
struct OutputSpec {
  double snapshot_interval_s = 1.0e-3;     // particle snapshots
  double observables_interval_s = 1.0e-5;  // time-series rows
  double checkpoint_interval_s = 5.0e-3;   // checkpoints (for resuming)
  double nip_half_angle_deg = 10.0;        // nip window: +-this about the line of centres
  std::int64_t angle_bins = 60;            // bins over the sector for profiles
  bool potential_snapshots = true;         // potential at each snapshot (when electric on)
  std::int64_t deflate_level = 4;          // gzip level of particle datasets, 0 = none
  bool xdmf = true;                        // write RESULT.xdmf next to RESULT.h5
  bool final_checkpoint = false;           // a checkpoint of the last state (a settled state)
  SnapshotFieldsSpec snapshot_fields;
  FieldMapSpec field_map;
};

// /fidelity/mode: who picks the method settings (time step, dipole cutoff and update interval,
// Poisson settings; jobs/fidelity.h lists them).
enum class FidelityMode {
  kManual,  // the spec's method fields as written (the default; today's behaviour)
  kAuto,    // the rule of jobs/fidelity.h picks the method fields the spec does not set itself
};

// /fidelity: automatic fidelity (docs/accuracy.md, "Automatic fidelity").
struct FidelitySpec {
  FidelityMode mode = FidelityMode::kManual;
  double tolerance_percent = 5.0;  // T: the asked metrics stay within T % of the reference
  // Summary metrics the result is for (names: jobs/fidelity.h, fidelity_metric_names); the
  // default: the nip count, the contacts and the shear per contact on the development roll
  // (the paper's Table I metrics and the contacts behind them; the drag and torque, net
  // tangential forces with standard errors of 10-40 % of their means, must be asked for).
  // Sorted (the canonical form sorts them).
  std::vector<std::string> metrics = {"carriers_in_nip", "development_roll_contacts",
                                      "shear_per_contact_uN"};
  // Auto mode: the method fields (JSON pointers, jobs/fidelity.h) the spec sets itself, which
  // the rule leaves as given; sorted. When /fidelity/given is absent the parser fills it with
  // the method fields present in the spec, so the canonical form (which holds every key) keeps
  // the distinction. Empty in manual mode.
  std::vector<std::string> given;
};

struct JobSpec {
  GeometrySpec geometry;
  MotionSpec motion;
  MagnetConfig magnets = default_magnet_config();
  CarrierSpec carriers;
  SupplySpec supply;
  InducedDipoleOptions dipoles;
  ElectricSpec electric;
  RunSpec run;
  OutputSpec outputs;
  FidelitySpec fidelity;
};

// Parses and checks a whole job spec (see the top of this file). An auto-fidelity spec
// (/fidelity/mode "auto") is resolved: the method fields it does not give are the rule's
// choices (jobs/fidelity.h, resolve_fidelity), so the canonical form of an auto spec holds the
// settings the run will use, and its hash changes whenever the rule's choices do.
JobSpec parse_job_spec(const nlohmann::json& spec);

// The canonical JSON of a spec: every key present; parse_job_spec(to_json(s)) == s.
nlohmann::json to_json(const JobSpec& spec);

// The canonical JSON of the /magnets section alone: to_json(s)["magnets"] == to_json(s.magnets)
// (stored with field maps, so that a map names the magnets it was sampled from).
nlohmann::json to_json(const MagnetConfig& magnets);

// The form of a canonical spec that its hash (the cache key, jobs/spec_hash.h) is taken of:
// `canonical_spec` without the fields added after results were first cached that hold their
// default (marked in the field tables; today /run/stability_check, /run/tangential_damping and
// the /fidelity section). A
// spec that leaves such a field at its default keeps the hash it had before the field existed; one
// that sets it gets a hash of its own. Keys absent from `canonical_spec` are left absent (any JSON
// is accepted).
nlohmann::json spec_hash_form(const nlohmann::json& canonical_spec);

// The JSON Schema (2020-12) of a job spec, generated from the field tables.
nlohmann::json job_spec_schema();

// The field reference in Markdown (one table per section), generated from the field tables;
// docs/spec.md holds it between the markers "<!-- BEGIN FIELDS -->" and "<!-- END FIELDS -->".
std::string job_spec_reference_markdown();

}  // namespace magbrush
