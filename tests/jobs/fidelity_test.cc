// Issue 11, automatic fidelity (jobs/fidelity.h): the /fidelity section's defaults and refusals
// at their pointers, the rule's choices for the small and the paper's scene (against the
// formulas evaluated by hand), given method fields, the canonical fixed point and the cache
// keys of manual specs.
#include "jobs/fidelity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "jobs/canonical_spec.h"
#include "jobs/example_specs.h"
#include "jobs/job_spec.h"
#include "jobs/spec_error.h"
#include "jobs/spec_hash.h"

namespace magbrush {
namespace fidelity_test {

using nlohmann::json;

json example(const std::string& name) { return testing::load_example(name); }

Error error_of(const json& spec) { return testing::spec_error_of(spec); }

json with_fidelity(json spec, const json& fidelity) {
  spec["fidelity"] = fidelity;
  return spec;
}

const FidelityChoice& choice(const FidelityRecord& r, const std::string& key) {
  for (const FidelityChoice& c : r.choices) {
    if (c.key == key) return c;
  }
  throw Error(Code::kInternal, "no choice " + key);
}

TEST(FidelitySection, DefaultsToManualWithTheStandardErrorMetrics) {
  const JobSpec s = parse_job_spec(json::object());
  EXPECT_EQ(s.fidelity.mode, FidelityMode::kManual);
  EXPECT_EQ(s.fidelity.tolerance_percent, 5.0);
  EXPECT_EQ(s.fidelity.metrics,
            (std::vector<std::string>{"carriers_in_nip", "development_roll_contacts",
                                      "shear_per_contact_uN"}));
  EXPECT_TRUE(s.fidelity.given.empty());
  // A manual spec is not resolved: the method fields keep their defaults.
  EXPECT_EQ(s.run.dt_s, 1e-8);
  EXPECT_EQ(s.dipoles.update_interval_steps, 1);
  EXPECT_TRUE(s.electric.enabled);
}

TEST(FidelitySection, RefusesBadValuesAtTheirPointers) {
  const json base = example("small.json");
  struct Case {
    json fidelity;
    std::string pointer, text;
  };
  const Case cases[] = {
      {{{"mode", "auto"}, {"tolerance_percent", 0}}, "/fidelity/tolerance_percent", "(0, 100]"},
      {{{"mode", "auto"}, {"tolerance_percent", 101}}, "/fidelity/tolerance_percent", "(0, 100]"},
      {{{"mode", "fast"}}, "/fidelity/mode", "\"manual\", \"auto\""},
      {{{"mode", "auto"}, {"metrics", {"shear_per_contact_uN", "nip_count"}}},
       "/fidelity/metrics/1",
       "\"nip_count\" is not one of"},
      {{{"mode", "auto"}, {"metrics", json::array()}}, "/fidelity/metrics", "at least 1"},
      {{{"mode", "auto"}, {"metrics", {"carriers_in_nip", "carriers_in_nip"}}},
       "/fidelity/metrics/1",
       "twice"},
      {{{"mode", "auto"}, {"given", {"/run/seed"}}}, "/fidelity/given/0", "not one of"},
      {{{"given", {"/run/dt_s"}}}, "/fidelity/given", "manual"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.fidelity.dump());
    const Error e = error_of(with_fidelity(base, c.fidelity));
    EXPECT_EQ(e.where().pointer, c.pointer) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.text), std::string::npos) << e.what();
  }
}

TEST(FidelitySection, AutoOutsideTheCoveredRangeIsRefusedWithTheRange) {
  json big = with_fidelity(example("table1-with.json"), {{"mode", "auto"}});
  big["carriers"]["diameter_m"] = 2e-4;
  big["geometry"]["gap_m"] = 1e-3;
  big["supply"]["layer_thickness_m"] = 5e-4;
  big["geometry"]["axial_length_m"] = 1.5e-3;  // the default cutoff's range twice
  Error e = error_of(big);
  EXPECT_EQ(e.where().pointer, "/carriers/diameter_m") << e.what();
  EXPECT_NE(std::string(e.what()).find("[2e-05, 0.0001] m, got 0.0002"), std::string::npos)
      << e.what();
  // The same scene in manual mode is accepted (the covered range is the rule's, not the
  // engine's).
  big["fidelity"]["mode"] = "manual";
  EXPECT_NO_THROW(parse_job_spec(big));

  json soft = with_fidelity(example("table1-with.json"), {{"mode", "auto"}});
  soft["carriers"]["young_modulus_Pa"] = 1e6;
  e = error_of(soft);
  EXPECT_EQ(e.where().pointer, "/carriers/young_modulus_Pa") << e.what();
  EXPECT_NE(std::string(e.what()).find("[1e+07, 1e+09] Pa"), std::string::npos) << e.what();

  // An electric metric with the Poisson solve switched off by the spec itself.
  json off = with_fidelity(example("table1-with.json"),
                           {{"mode", "auto"}, {"metrics", {"field_mean_enhancement"}}});
  off["electric"]["enabled"] = false;
  e = error_of(off);
  EXPECT_EQ(e.where().pointer, "/fidelity/metrics/0") << e.what();
}

// The engine's contact estimate for the paper's carriers (docs/accuracy.md: 1.81e-7 s, the
// tangential pair mode).
TEST(FidelityRule, CriticalStepIsTheEnginesContactEstimate) {
  EXPECT_NEAR(contact_critical_time_step_s(CarrierSpec{}), 1.8110885e-7, 1e-13);
}

// The small scene with every method field left to the rule (given: [] although the example
// sets dt_s and cutoff_diameters), T = 5 %, the default metrics (nip count, contacts, shear:
// mechanical only, all allowing held forces). By hand:
//   the implicit tangential dashpot; dt_c = 1.8110885e-7 s (the explicit estimate, the unit);
//   share 0.45; the largest implicit dt coefficient 8.4 % (shear): dt/dt_c = sqrt(0.45 x 5 /
//   8.4) = 0.5175, capped at 0.5: 9.05544e-8 s -> ceil(1e-5 / 9.05544e-8) = 111 steps per
//   row: dt = 1e-5 / 111 = 9.009009e-8 s;
//   cutoff: beta = 9999 / 10002 = 0.99970; c^-6 = 2.5^-6 + 0.2 x 5 x (2^-6 - 2.5^-6) /
//   (65.9 beta) = 0.004096 + 0.011529 / 65.88023 = 0.00427100 -> c = 2.4826 -> 2.5;
//   update with held forces: the largest update + hold coefficient 443 + 220 = 663 %
//   (contacts): 0.25 x 5 / 663 = 1.885370e-3 diameters per interval; per step
//   0.24 x 9.009009e-8 / 5e-5 = 4.324324e-4 -> n = floor(4.36) = 4, forces held J = 4;
//   far carriers: 0.35 % <= 0.1 x 5 = 0.5 % -> far_update_factor 4;
//   mutual kept: A = 1 / (1 - beta zeta(3) / 2) = 2.5072, A^2 - 1 = 528 % > 1 %;
//   no electric metric: no Poisson solve.
TEST(FidelityRule, SmallSceneChoicesFollowTheFormulas) {
  const JobSpec s = parse_job_spec(
      with_fidelity(example("small.json"), {{"mode", "auto"}, {"given", json::array()}}));
  EXPECT_EQ(s.run.tangential_damping, TangentialDamping::kImplicit);
  EXPECT_NEAR(s.run.dt_s, 1e-5 / 111, 1e-20);
  EXPECT_DOUBLE_EQ(s.dipoles.cutoff_diameters, 2.5);
  EXPECT_EQ(s.dipoles.update_interval_steps, 4);
  EXPECT_EQ(s.dipoles.force_interval_steps, 4);
  EXPECT_EQ(s.dipoles.far_update_factor, 4);
  EXPECT_EQ(s.dipoles.method, DipoleMethod::kMutual);
  EXPECT_FALSE(s.electric.enabled);
  FidelityRecord r;
  resolve_fidelity(s, &r);
  EXPECT_EQ(r.tolerance_percent, 5.0);
  EXPECT_FALSE(choice(r, "dt_s").given);
  EXPECT_NE(choice(r, "dt_s").reason.find("implicit"), std::string::npos)
      << choice(r, "dt_s").reason;
  // The record's estimate is the one the run makes with the implicit dashpot.
  EXPECT_EQ(r.critical_time_step_s,
            contact_critical_time_step_s(s.carriers, TangentialDamping::kImplicit));
  EXPECT_GT(r.critical_time_step_s, 1.8110885e-7);
  // Predicted before the far field: 8.4 x (9.009009e-8 / 1.8110885e-7)^2 + 0 (the reference
  //   cutoff) + 663 x 4 x 4.324324e-4 + 0.35 = 2.0785 + 1.1468 + 0.35 = 3.575 %. The far field
  //   (each carrier's own) takes the rest of T: n = floor((5 - 3.575) / 4.2 / 4.324324e-4) =
  //   floor(784.4) = 784 steps, adding 4.2 x 784 x 4.324324e-4 = 1.4239 %.
  EXPECT_EQ(s.dipoles.far_field_interval_steps, 784);
  EXPECT_EQ(s.dipoles.far_field_mode, InducedDipoleOptions::FarFieldMode::kCarriers);
  EXPECT_NE(choice(r, "far_field_interval_steps").reason.find("left by the other choices"),
            std::string::npos);
  EXPECT_NEAR(r.predicted_error_percent, 3.575 + 1.4239, 0.001);
  EXPECT_LE(r.predicted_error_percent, 5.0);
}

// The explicit dashpot given: its own, larger coefficient (shear 22.9 %): dt/dt_c =
// sqrt(0.45 x 5 / 22.9) = 0.313454, 5.67693e-8 s -> 177 steps per row, dt = 1e-5 / 177; per
// step 0.24 x 5.649718e-8 / 5e-5 = 2.711864e-4 diameters -> n = floor(6.95) = 6.
TEST(FidelityRule, AGivenExplicitDashpotTakesItsOwnCoefficients) {
  json spec = with_fidelity(example("small.json"), {{"mode", "auto"}});
  spec["run"]["tangential_damping"] = "explicit";
  spec["run"].erase("dt_s");
  spec["dipoles"].erase("cutoff_diameters");
  const JobSpec s = parse_job_spec(spec);
  EXPECT_EQ(s.run.tangential_damping, TangentialDamping::kExplicit);
  EXPECT_NEAR(s.run.dt_s, 1e-5 / 177, 1e-20);
  EXPECT_EQ(s.dipoles.update_interval_steps, 6);
  EXPECT_EQ(s.dipoles.force_interval_steps, 6);
}

// The far field (rule version 3) takes what the other choices leave of T. A given time step
// near the stability limit leaves nothing: the map is then re-made at every moment solve (the
// shortest interval the rule takes) and the bound exceeds T. Without mutual dipoles there is
// no far field. At T = 50 % the interval stops at the longest travel measured, 0.96
// diameters: floor(0.96 / 4.324324e-4) = 2220 steps.
TEST(FidelityRule, TheFarFieldTakesWhatTheOtherChoicesLeave) {
  json spec = with_fidelity(example("small.json"), {{"mode", "auto"}});
  spec["run"]["dt_s"] = 1.5e-7;
  spec["dipoles"].erase("cutoff_diameters");
  JobSpec s = parse_job_spec(spec);
  FidelityRecord r;
  resolve_fidelity(s, &r);
  EXPECT_GT(r.predicted_error_percent, 5.0);
  EXPECT_EQ(s.dipoles.far_field_interval_steps, s.dipoles.update_interval_steps);

  spec["dipoles"]["method"] = "external";
  s = parse_job_spec(spec);
  resolve_fidelity(s, &r);
  EXPECT_EQ(s.dipoles.far_field_interval_steps, 0);
  EXPECT_EQ(s.dipoles.far_field_mode, InducedDipoleOptions::FarFieldMode::kMap);
  EXPECT_NE(choice(r, "far_field_interval_steps").reason.find("no mutual dipoles"),
            std::string::npos);

  s = parse_job_spec(
      with_fidelity(example("small.json"),
                    {{"mode", "auto"}, {"given", json::array()}, {"tolerance_percent", 50}}));
  EXPECT_EQ(s.dipoles.far_field_interval_steps, 2220);
}

// Drag or torque asked for: no held forces (J > 1 moved them by 45-77 %), and the update
// interval from their own, conservative row: 0.25 x 5 / 2645 = 4.725898e-4 diameters, per
// step 4.324324e-4 -> n = floor(1.09) = 1.
TEST(FidelityRule, DragOrTorqueKeepTheForcesAtEveryStep) {
  const JobSpec s = parse_job_spec(
      with_fidelity(example("small.json"),
                    {{"mode", "auto"},
                     {"given", json::array()},
                     {"metrics", {"shear_per_contact_uN", "development_roll_torque_N_m"}}}));
  EXPECT_NEAR(s.run.dt_s, 1e-5 / 111, 1e-20);
  EXPECT_EQ(s.dipoles.update_interval_steps, 1);
  EXPECT_EQ(s.dipoles.force_interval_steps, 1);
  FidelityRecord r;
  resolve_fidelity(s, &r);
  EXPECT_NE(choice(r, "force_interval_steps").reason.find("development_roll_torque_N_m"),
            std::string::npos)
      << choice(r, "force_interval_steps").reason;
}

// The paper's scene (table1-with.json: 10,000 carriers, +-30 deg, 0.5 mm), T = 10 %, shear
// and the field fluctuation (electric: shares 0.35, 0.2, 0.15, 0.1 far, 0.1, 0.1). By hand:
//   dt: the field fluctuation's implicit coefficient 15.6 %: sqrt(0.35 x 10 / 15.6) =
//   0.473665 dt_c = 8.57850e-8 s -> ceil(116.57) = 117 steps per row: dt = 1e-5 / 117 =
//   8.547009e-8 s;
//   cutoff: c^-6 = 0.004096 + 0.15 x 10 x 0.011529 / (21.3 beta) = 0.00490815 -> c = 2.4258
//   -> 2.45 (fits: 2 x (2.45 + 0.2) x 50 um = 0.265 mm <= 0.5 mm);
//   update: the field fluctuation allows no held forces, so 0.2 x 10 / 1554 = 1.287001e-3
//   diameters; per step 0.24 x 8.547009e-8 / 5e-5 = 4.102564e-4 -> n = floor(3.137) = 3, J = 1;
//   far: 0.35 % <= 1 % -> 4;
//   grid: h / d = sqrt(0.2^2 + 0.1 x 10 / 317) = 0.207737 -> 1.038686e-5 m -> 1.03e-5 m;
//   Poisson: 0.1 x 10 / 0.47 = 2.13 periods, capped at 0.15: 0.15 / 3000 Hz = 5e-5 s =
//   5 x 117 = 585 steps.
TEST(FidelityRule, PaperSceneChoicesFollowTheFormulas) {
  const JobSpec s = parse_job_spec(
      with_fidelity(example("table1-with.json"),
                    {{"mode", "auto"},
                     {"tolerance_percent", 10},
                     {"metrics", {"shear_per_contact_uN", "field_fluctuation_relative_std"}}}));
  EXPECT_TRUE(s.fidelity.given.empty());
  EXPECT_NEAR(s.run.dt_s, 1e-5 / 117, 1e-20);
  EXPECT_DOUBLE_EQ(s.dipoles.cutoff_diameters, 2.45);
  EXPECT_EQ(s.dipoles.update_interval_steps, 3);
  EXPECT_EQ(s.dipoles.force_interval_steps, 1);
  EXPECT_EQ(s.dipoles.far_update_factor, 4);
  EXPECT_EQ(s.dipoles.method, DipoleMethod::kMutual);
  EXPECT_TRUE(s.electric.enabled);
  EXPECT_DOUBLE_EQ(s.electric.grid_spacing_m, 1.03e-5);
  EXPECT_EQ(s.electric.solve_every, 585);
  EXPECT_EQ(s.carriers.count, 10000);  // the scene itself is not touched
}

// Carriers half as large and twice as stiff: the time step follows the critical step (the
// same fraction), the update interval the travel in diameters. By hand: dt_c / sqrt 8 =
// 6.40312e-8 s (explicit), 0.5 of it is 3.20156e-8 s -> 313 steps per row, dt = 3.194888e-8
// s; travel per step 0.24 x 3.194888e-8 / 2.5e-5 = 3.067093e-4 diameters -> n =
// floor(1.885370e-3 / 3.067093e-4 = 6.15) = 6, against 4 for the paper's carriers.
TEST(FidelityRule, ChoicesScaleWithTheCarriers) {
  json paper = with_fidelity(example("table1-with.json"), {{"mode", "auto"}});
  json small = paper;
  small["carriers"]["diameter_m"] = 2.5e-5;
  small["carriers"]["young_modulus_Pa"] = 2e8;
  FidelityRecord rp, rs;
  const JobSpec p = resolve_fidelity(parse_job_spec(paper), &rp);
  const JobSpec s = resolve_fidelity(parse_job_spec(small), &rs);
  // dt_c ~ r sqrt(rho / E): half the size and twice E give 1 / (2 sqrt 2) of it.
  EXPECT_NEAR(rs.critical_time_step_s / rp.critical_time_step_s, 1.0 / std::sqrt(8.0), 1e-9);
  EXPECT_LT(s.run.dt_s, 0.4 * p.run.dt_s);
  EXPECT_NEAR(s.run.dt_s / rs.critical_time_step_s, p.run.dt_s / rp.critical_time_step_s, 0.01);
  // travel per step / d: dt / d grows by (1/sqrt 8) / (1/2) = 0.707, so n grows by ~1.41.
  EXPECT_NEAR(
      static_cast<double>(s.dipoles.update_interval_steps) / p.dipoles.update_interval_steps,
      std::sqrt(2.0), 0.1);
}

// A method field the spec sets is given: kept, recorded as given, and the rule picks the rest
// around it (the update interval from the given dt).
TEST(FidelityRule, GivenFieldsWinAndTheRestFollowThem) {
  json spec = with_fidelity(example("table1-with.json"), {{"mode", "auto"}});
  spec["run"]["dt_s"] = 1e-8;
  spec["electric"]["enabled"] = true;
  const JobSpec s = parse_job_spec(spec);
  EXPECT_EQ(s.fidelity.given, (std::vector<std::string>{"/electric/enabled", "/run/dt_s"}));
  EXPECT_EQ(s.run.dt_s, 1e-8);
  EXPECT_TRUE(s.electric.enabled);
  // 1.885370e-3 / (0.24 x 1e-8 / 5e-5 = 4.8e-5) = 39.28 -> 39.
  EXPECT_EQ(s.dipoles.update_interval_steps, 39);
  FidelityRecord r;
  resolve_fidelity(s, &r);
  EXPECT_TRUE(choice(r, "dt_s").given);
  EXPECT_EQ(choice(r, "dt_s").reason, "given by the spec");
  EXPECT_EQ(choice(r, "dt_s").value, 1e-8);
  EXPECT_FALSE(choice(r, "update_interval_steps").given);
  const json row = r.summary_fields();
  EXPECT_EQ(row["fidelity_dt_s"], 1e-8);
  EXPECT_EQ(row["fidelity_given_dt_s"], 1);
  EXPECT_EQ(row["fidelity_update_interval_steps"], 39.0);
  EXPECT_EQ(row["fidelity_tolerance_percent"], 5.0);
  EXPECT_EQ(row["fidelity_rule_version"], kFidelityRuleVersion);
}

// Every method field the spec sets is detected as given; with all of them given the rule
// changes nothing (and still records its reasons for nothing but "given").
TEST(FidelityRule, EveryMethodFieldCanBeGiven) {
  const json spec = {
      {"run", {{"dt_s", 3e-8}, {"tangential_damping", "explicit"}}},
      {"dipoles",
       {{"method", "mutual"},
        {"cutoff_diameters", 2.2},
        {"update_interval_steps", 3},
        {"force_interval_steps", 2},
        {"far_update_factor", 2},
        {"far_field_interval_steps", 300},
        {"far_field_mode", "map"}}},
      {"electric", {{"enabled", true}, {"solve_every", 700}, {"grid_spacing_m", 8e-6}}},
      {"fidelity", {{"mode", "auto"}}}};
  const JobSpec s = parse_job_spec(spec);
  EXPECT_EQ(s.fidelity.given, fidelity_method_fields());
  json resolved = to_json(s), manual = to_json(parse_job_spec(with_fidelity(spec, json::object())));
  resolved.erase("fidelity");
  manual.erase("fidelity");
  EXPECT_EQ(resolved, manual);
  EXPECT_EQ(s.run.dt_s, 3e-8);
  EXPECT_EQ(s.dipoles.cutoff_diameters, 2.2);
  EXPECT_EQ(s.dipoles.update_interval_steps, 3);
  EXPECT_EQ(s.electric.solve_every, 700);
  EXPECT_EQ(s.electric.grid_spacing_m, 8e-6);
  FidelityRecord r;
  resolve_fidelity(s, &r);
  EXPECT_EQ(s.dipoles.far_field_interval_steps, 300);
  EXPECT_EQ(s.dipoles.far_field_mode, InducedDipoleOptions::FarFieldMode::kMap);
  ASSERT_EQ(r.choices.size(), 12u);
  for (const FidelityChoice& c : r.choices) EXPECT_TRUE(c.given) << c.pointer;
}

// canonical_job_spec stays a fixed point for auto specs: the canonical form holds the choices
// and the given list, and parsing it again gives the same form.
TEST(FidelityCanonical, AutoSpecsAreAFixedPoint) {
  for (const json& fidelity :
       {json{{"mode", "auto"}}, json{{"mode", "auto"}, {"tolerance_percent", 20}},
        json{{"mode", "auto"}, {"metrics", {"field_fluctuation_relative_std"}}}}) {
    SCOPED_TRACE(fidelity.dump());
    json spec = with_fidelity(example("small.json"), fidelity);
    spec["dipoles"].erase("cutoff_diameters");
    const json once = canonical_job_spec(spec);
    EXPECT_EQ(canonical_job_spec(once), once);
    EXPECT_EQ(once["fidelity"]["given"], json({"/run/dt_s"}));  // the example sets it
    EXPECT_EQ(once["run"]["dt_s"], 5e-8);
    // The rule's choices, not the defaults: the Poisson solve follows the metrics.
    EXPECT_EQ(once["electric"]["enabled"], fidelity.contains("metrics"));
  }
}

// An observables row shorter than the rule's step: the step is the row (one step a row), never
// the -inf of a zero division that the canonical form then wrote as null (found by fuzzing:
// tests/fuzz/regressions/job_spec/auto-fidelity-tiny-row.json). 3 ms at 1e-16 s steps is
// 3e13 steps, over the 1e12 limit: refused at /run/dt_s, and a fixed point below it.
TEST(FidelityCanonical, ARowShorterThanTheRulesStepSetsTheStep) {
  json spec = with_fidelity(example("small.json"), {{"mode", "auto"}, {"given", json::array()}});
  spec["outputs"]["observables_interval_s"] = 1e-16;
  const Error e = error_of(spec);
  EXPECT_EQ(e.where().pointer, "/run/dt_s") << e.what();
  EXPECT_NE(std::string(e.what()).find("limit of 1e12"), std::string::npos) << e.what();

  spec["outputs"]["observables_interval_s"] = 1e-9;  // 3e6 steps of 1e-9 s
  const json once = canonical_job_spec(spec);
  EXPECT_EQ(once["run"]["dt_s"], 1e-9);
  EXPECT_EQ(canonical_job_spec(once), once);
}

// The smallest positive tolerance (a denormal) makes the rule's step zero: refused at the
// tolerance, not a zero step and a 0/0 update interval (found by a fuzz corpus:
// tests/fuzz/regressions/job_spec/auto-fidelity-denormal-tolerance.json).
TEST(FidelitySection, AToleranceThatGivesNoStepIsRefusedAtTheTolerance) {
  const json spec =
      with_fidelity(example("small.json"),
                    {{"mode", "auto"}, {"tolerance_percent", 5e-324}, {"given", json::array()}});
  const Error e = error_of(spec);
  EXPECT_EQ(e.where().pointer, "/fidelity/tolerance_percent") << e.what();
  EXPECT_NE(std::string(e.what()).find("gives no time step"), std::string::npos) << e.what();
}

// Manual specs keep their cache keys (the /fidelity section at its default is left out of
// the hash, like /run/stability_check); auto specs hash their choices, so the key changes
// when the rule's choices do.
TEST(FidelityCanonical, ManualSpecsKeepTheirHashesAndAutoHashesFollowTheChoices) {
  const json small = example("small.json");
  const json now = canonical_job_spec(small);
  ASSERT_TRUE(now.contains("fidelity"));
  json before = now;
  before.erase("fidelity");
  EXPECT_EQ(spec_hash_form(now), spec_hash_form(before));
  EXPECT_EQ(spec_hash(now, "1.0"), spec_hash(before, "1.0"));
  // The pinned key of the example (tests/jobs/spec_hash_test.cc).
  EXPECT_EQ(spec_hash(now, "1.0"),
            "62efbfe7ddc338989310c09941fff7c6147c6854c4d1eab33101cf10905172c1");
  EXPECT_EQ(spec_hash(canonical_job_spec(with_fidelity(small, {{"mode", "manual"}})), "1.0"),
            spec_hash(now, "1.0"));

  const json auto5 =
      canonical_job_spec(with_fidelity(small, {{"mode", "auto"}, {"given", json::array()}}));
  const json auto1 = canonical_job_spec(
      with_fidelity(small, {{"mode", "auto"}, {"given", json::array()}, {"tolerance_percent", 1}}));
  EXPECT_NE(spec_hash(auto5, "1.0"), spec_hash(now, "1.0"));
  EXPECT_NE(spec_hash(auto5, "1.0"), spec_hash(auto1, "1.0"));
  EXPECT_NE(auto5["run"]["dt_s"], auto1["run"]["dt_s"]);
}

}  // namespace fidelity_test
}  // namespace magbrush
