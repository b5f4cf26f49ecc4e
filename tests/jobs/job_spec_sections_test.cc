// The /magnets and /dipoles sections of a job spec: defaults, canonical form, and errors at
// the offending field (the engine's magnet checks mapped to their pointers); /run's
// stability_check and the cache keys of specs that leave new fields at their defaults.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "core/error.h"
#include "jobs/canonical_spec.h"
#include "jobs/job_spec.h"
#include "jobs/spec_error.h"
#include "jobs/spec_hash.h"
#include "magnetics/magnet_assembly.h"

namespace magbrush {
namespace job_spec_sections_test {

using nlohmann::json;

Error error_of(const json& spec) { return testing::spec_error_of(spec); }

std::string pointer_of(const json& spec) { return error_of(spec).where().pointer; }

json magnets(const json& section) { return {{"magnets", section}}; }
json dipoles(const json& section) { return {{"dipoles", section}}; }

// The default poles in canonical form, to edit.
json default_poles() { return to_json(default_magnet_config())["magnet_roll"]["poles"]; }
json with_poles(const json& poles) { return magnets({{"magnet_roll", {{"poles", poles}}}}); }

TEST(MagnetsSection, EmptySectionGivesTheDocumentedDefaults) {
  const JobSpec s = parse_job_spec(json::object());
  EXPECT_EQ(to_json(s.magnets), to_json(default_magnet_config()));
  EXPECT_EQ(make_magnet_blocks(s.magnets, s.geometry.roll_geometry(), true).size(), 8u);
  // The section alone is the section of the whole spec (the field maps store it).
  EXPECT_EQ(to_json(s.magnets), to_json(s)["magnets"]);
}

TEST(MagnetsSection, CanonicalFormRoundTrips) {
  MagnetConfig c = default_magnet_config();
  c.counter_magnet.angle_deg = -5.0;
  c.counter_magnet.coercivity_ratio = 0.78;
  c.magnet_roll.poles[2].remanence_T = 0.35;
  const json j = to_json(c);
  EXPECT_EQ(to_json(parse_job_spec(magnets(j)).magnets), j);
  EXPECT_EQ(j.at("counter_magnet").at("polarity"), "S");
  EXPECT_EQ(j.at("magnet_roll").at("poles").at(0).at("shape"), "wedge");
  EXPECT_TRUE(j.at("counter_magnet").at("angle_deg").is_number_float());
}

TEST(MagnetsSection, GivenPolesReplaceTheDefaultsAndTakePoleDefaults) {
  json spec =
      with_poles({{{"name", "A"}, {"angle_deg", 0}, {"polarity", "S"}, {"shape", "rectangle"}},
                  {{"name", "B"}, {"angle_deg", 180}, {"polarity", "N"}}});
  spec["magnets"]["counter_magnet"]["reference_pole"] = "A";
  const JobSpec s = parse_job_spec(spec);
  ASSERT_EQ(s.magnets.magnet_roll.poles.size(), 2u);
  const PoleConfig& a = s.magnets.magnet_roll.poles[0];
  EXPECT_EQ(a.polarity, Polarity::kSouth);
  EXPECT_EQ(a.shape, BlockShape::kRectangle);
  EXPECT_EQ(a.width_m, PoleConfig{}.width_m);
  EXPECT_EQ(s.magnets.magnet_roll.poles[1].angle_deg, 180.0);
  // The counter magnet's reference N2 is gone.
  EXPECT_EQ(pointer_of(with_poles({{{"name", "A"}, {"angle_deg", 0}, {"polarity", "S"}}})),
            "/magnets/counter_magnet/reference_pole");
}

TEST(MagnetsSection, UnknownKeyNamesPointerAndAllowedKeys) {
  const Error e = error_of(magnets({{"counter_magnet", {{"angle", 5}}}}));
  EXPECT_EQ(e.where().pointer, "/magnets/counter_magnet/angle");
  EXPECT_NE(e.message().find("angle_deg"), std::string::npos) << e.what();
}

TEST(MagnetsSection, WrongTypesAreRefused) {
  EXPECT_EQ(pointer_of(magnets({{"counter_magnet", {{"angle_deg", "5"}}}})),
            "/magnets/counter_magnet/angle_deg");
  EXPECT_EQ(pointer_of(magnets({{"counter_magnet", {{"installed", 1}}}})),
            "/magnets/counter_magnet/installed");
  EXPECT_EQ(pointer_of(with_poles(json::object())), "/magnets/magnet_roll/poles");
  EXPECT_EQ(pointer_of(with_poles(json::array())), "/magnets/magnet_roll/poles");
  EXPECT_EQ(pointer_of(with_poles({{{"name", "N2"}, {"angle_deg", 0}, {"polarity", "X"}}})),
            "/magnets/magnet_roll/poles/0/polarity");
  EXPECT_EQ(pointer_of(with_poles({{{"name", ""}, {"angle_deg", 0}, {"polarity", "N"}}})),
            "/magnets/magnet_roll/poles/0/name");
  EXPECT_EQ(pointer_of(with_poles({5})), "/magnets/magnet_roll/poles/0");
}

TEST(MagnetsSection, PoleNeedsNameAngleAndPolarity) {
  const Error e = error_of(with_poles({{{"name", "N2"}, {"polarity", "N"}}}));
  EXPECT_EQ(e.where().pointer, "/magnets/magnet_roll/poles/0/angle_deg");
  EXPECT_NE(e.message().find("required"), std::string::npos) << e.what();
}

TEST(MagnetsSection, CounterAngleBeyond90DegreesIsRefusedWithRange) {
  const Error e = error_of(magnets({{"counter_magnet", {{"angle_deg", 95.0}}}}));
  EXPECT_EQ(e.where().pointer, "/magnets/counter_magnet/angle_deg");
  EXPECT_NE(e.message().find("95"), std::string::npos);
  EXPECT_NE(e.message().find("[-90, 90]"), std::string::npos) << e.message();
  EXPECT_NO_THROW(parse_job_spec(magnets({{"counter_magnet", {{"angle_deg", -90.0}}}})));
}

TEST(MagnetsSection, EngineFaultsAreReportedAtTheBlamedField) {
  json poles = default_poles();
  for (auto& p : poles) p["shape"] = "rectangle";
  Error e = error_of(with_poles(poles));
  EXPECT_NE(e.message().find("overlap"), std::string::npos) << e.what();
  EXPECT_EQ(e.where().pointer.rfind("/magnets/magnet_roll/poles/", 0), 0u) << e.what();

  poles = default_poles();
  poles[1]["outer_radius_m"] = 9.9e-3;
  EXPECT_EQ(pointer_of(with_poles(poles)), "/magnets/magnet_roll/poles/1/width_m");
  poles[1]["outer_radius_m"] = 10.5e-3;
  EXPECT_EQ(pointer_of(with_poles(poles)), "/magnets/magnet_roll/poles/1/outer_radius_m");
  poles = default_poles();
  poles[3]["name"] = "S1";
  EXPECT_EQ(pointer_of(with_poles(poles)), "/magnets/magnet_roll/poles/3/name");
  poles = default_poles();
  poles[0]["height_m"] = 9e-3;
  EXPECT_EQ(pointer_of(with_poles(poles)), "/magnets/magnet_roll/poles/0/height_m");

  EXPECT_EQ(pointer_of(magnets({{"counter_magnet", {{"depth_below_surface_m", 1e-4}}}})),
            "/magnets/counter_magnet/width_m");
  EXPECT_EQ(pointer_of(magnets({{"counter_magnet", {{"depth_below_surface_m", -1e-4}}}})),
            "/magnets/counter_magnet/depth_below_surface_m");
  EXPECT_EQ(pointer_of(magnets({{"counter_magnet", {{"reference_pole", "N7"}}}})),
            "/magnets/counter_magnet/reference_pole");
  EXPECT_EQ(pointer_of(magnets({{"counter_magnet", {{"coercivity_ratio", 7.0}}}})),
            "/magnets/counter_magnet/coercivity_ratio");
  // The default magnets are checked against the geometry given.
  EXPECT_EQ(pointer_of({{"geometry", {{"magnet_roll_diameter_m", 0.012}}}}).rfind("/magnets/", 0),
            0u);
}

TEST(DipolesSection, EmptySectionGivesPaperDefaults) {
  const InducedDipoleOptions o = parse_job_spec(json::object()).dipoles;
  EXPECT_EQ(o, InducedDipoleOptions{});
  EXPECT_EQ(o.relative_permeability, 1e4);  // Mio et al. 2008, after eq. (12)
  EXPECT_EQ(o.method, DipoleMethod::kMutual);
}

TEST(DipolesSection, EveryKeyIsReadAndWrittenBack) {
  const json j = {{"method", "mutual"},
                  {"relative_permeability", 500.0},
                  {"cutoff_diameters", 4.5},
                  {"skin_diameters", 0.35},
                  {"solver", "fixed_point"},
                  {"tolerance", 1e-8},
                  {"max_iterations", 77},
                  {"damping", 0.7},
                  {"on_divergence", "error"},
                  {"update_interval_steps", 10},
                  {"predictor", "linear"},
                  {"inner_tolerance_ratio", 0.5},
                  {"far_update_factor", 3},
                  {"far_margin_deg", 2.5},
                  {"force_interval_steps", 6},
                  {"far_field_interval_steps", 500},
                  {"far_field_cell_diameters", 3.0},
                  {"far_field_relaxation", 0.25},
                  {"far_field_mode", "carriers"}};
  const JobSpec s = parse_job_spec(dipoles(j));
  EXPECT_EQ(s.dipoles.far_field_mode, InducedDipoleOptions::FarFieldMode::kCarriers);
  EXPECT_EQ(s.dipoles.force_interval_steps, 6);
  EXPECT_EQ(s.dipoles.far_field_interval_steps, 500);
  EXPECT_EQ(s.dipoles.far_field_cell_diameters, 3.0);
  EXPECT_EQ(s.dipoles.far_field_relaxation, 0.25);
  EXPECT_EQ(s.dipoles.far_update_factor, 3);
  EXPECT_EQ(s.dipoles.far_margin_deg, 2.5);
  EXPECT_EQ(s.dipoles.solver, DipoleSolver::kFixedPoint);
  EXPECT_EQ(s.dipoles.on_divergence, DivergencePolicy::kError);
  EXPECT_EQ(s.dipoles.update_interval_steps, 10);
  EXPECT_EQ(s.dipoles.max_iterations, 77);
  EXPECT_EQ(s.dipoles.predictor, InducedDipoleOptions::Predictor::kLinear);
  EXPECT_EQ(to_json(s)["dipoles"], j);
  EXPECT_TRUE(to_json(s)["dipoles"]["max_iterations"].is_number_integer());
}

TEST(DipolesSection, BadValuesNamePointerValueAndRange) {
  const auto expect = [](const json& section, const std::string& ptr, const std::string& text) {
    const Error e = error_of(dipoles(section));
    EXPECT_EQ(e.where().pointer, ptr) << e.what();
    EXPECT_NE(e.message().find(text), std::string::npos) << e.what();
  };
  expect({{"relative_permeability", 0.9}}, "/dipoles/relative_permeability",
         "relative_permeability = 0.9 is outside the allowed range [1, ");
  expect({{"cutoff_diameters", 0.5}}, "/dipoles/cutoff_diameters", "0.5");
  expect({{"tolerance", 0.0}}, "/dipoles/tolerance", "(0, 0.5]");
  expect({{"tolerance", -1.0}}, "/dipoles/tolerance", "(0, 0.5]");
  expect({{"update_interval_steps", 0}}, "/dipoles/update_interval_steps", "[1, 1000000000]");
  expect({{"far_update_factor", 0}}, "/dipoles/far_update_factor",
         "far_update_factor = 0 is outside the allowed range [1, 1000000]");
  expect({{"far_margin_deg", -0.5}}, "/dipoles/far_margin_deg", "[0, 180]");
  expect({{"force_interval_steps", 0}}, "/dipoles/force_interval_steps",
         "force_interval_steps = 0 is outside the allowed range [1, 100]");
  expect({{"force_interval_steps", 101}}, "/dipoles/force_interval_steps", "[1, 100]");
  expect({{"force_interval_steps", 2.5}}, "/dipoles/force_interval_steps",
         "force_interval_steps must be an integer");
  expect({{"max_iterations", 2.5}}, "/dipoles/max_iterations", "max_iterations must be an integer");
  expect({{"far_field_interval_steps", -1}}, "/dipoles/far_field_interval_steps",
         "far_field_interval_steps = -1 is outside the allowed range [0, 1000000000]");
  expect({{"far_field_cell_diameters", 0.2}}, "/dipoles/far_field_cell_diameters", "[0.5, 100]");
  expect({{"far_field_relaxation", 0.0}}, "/dipoles/far_field_relaxation", "(0, 1]");
  expect({{"solver", "gauss"}}, "/dipoles/solver", "\"krylov\", \"fixed_point\"");
  expect({{"cutoff", 3}}, "/dipoles/cutoff", "unknown key \"cutoff\"");
  expect({{"damping", "1"}}, "/dipoles/damping", "damping must be a number");
  expect(json::array(), "/dipoles", "expected an object");
}

// The cache keys of existing results: the spec hashes (version "0") of a few example and corpus
// specs, as the parser gave them before /magnets and /dipoles were described by field tables.
TEST(JobSpecHash, CanonicalFormsOfExamplesKeepTheirHashes) {
  const std::pair<const char*, const char*> pinned[] = {
      {"schemas/examples/table1-with.json",
       "0b70828098ff6cfa5e0620c366b833f4c7d3bf050b7eb8ef30f33c898ce09baf"},
      {"schemas/examples/table1-without.json",
       "fca9ea611a85790a4ad8e1aa705686943f1e1d89514c8234e6a8a9516598a67d"},
      {"schemas/examples/angle-m05.json",
       "79fb22b42724582783ccce24e1862fb3958f0585676d4f7f8f2d01fa4797c5c0"},
      {"schemas/examples/small.json",
       "39222ced2549b299f67f758add4d0a6ab1d9ac4d6e4167464de326eca0be5b25"},
      {"tests/jobs/spec_corpus/valid/custom-poles.json",
       "c7821b5bd79e1b727f1ee1d19fb2f79ddf32840a5873a0bfc33d5993e2756a9b"},
      {"tests/jobs/spec_corpus/valid/external-dipoles-fixed-solver.json",
       "ac73b6b5b92a0f4d6826e5ead02478fc0151d8536d32e8abc5363b17e317a9c5"},
  };
  for (const auto& [file, hash] : pinned) {
    SCOPED_TRACE(file);
    std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/" + file);
    EXPECT_EQ(spec_hash(canonical_job_spec(json::parse(in)), "0"), hash);
  }
}

// /run/stability_check: "refuse" (the default) or "monitor"; anything else is refused at its
// pointer with the allowed values.
TEST(RunSection, StabilityCheckDefaultsToRefuseAndReadsMonitor) {
  EXPECT_EQ(parse_job_spec(json::object()).run.stability_check, StabilityCheck::kRefuse);
  EXPECT_EQ(to_json(parse_job_spec(json::object()))["run"]["stability_check"], "refuse");
  const json monitor = {{"run", {{"stability_check", "monitor"}}}};
  EXPECT_EQ(parse_job_spec(monitor).run.stability_check, StabilityCheck::kMonitor);
  EXPECT_EQ(canonical_job_spec(monitor)["run"]["stability_check"], "monitor");
  const Error e = error_of({{"run", {{"stability_check", "warn"}}}});
  EXPECT_EQ(e.where().pointer, "/run/stability_check");
  EXPECT_NE(e.message().find("\"refuse\", \"monitor\""), std::string::npos) << e.what();
  EXPECT_NE(e.message().find("\"warn\""), std::string::npos) << e.what();
}

// /run/tangential_damping: "explicit" (the default, today's results) or "implicit"; anything
// else is refused at its pointer with the allowed values; "implicit" is a job of its own.
TEST(RunSection, Issue11TangentialDampingDefaultsToExplicitAndReadsImplicit) {
  EXPECT_EQ(parse_job_spec(json::object()).run.tangential_damping, TangentialDamping::kExplicit);
  EXPECT_EQ(to_json(parse_job_spec(json::object()))["run"]["tangential_damping"], "explicit");
  const json implicit = {{"run", {{"tangential_damping", "implicit"}}}};
  EXPECT_EQ(parse_job_spec(implicit).run.tangential_damping, TangentialDamping::kImplicit);
  EXPECT_EQ(canonical_job_spec(implicit)["run"]["tangential_damping"], "implicit");
  EXPECT_NE(spec_hash(canonical_job_spec(implicit), "0"),
            spec_hash(canonical_job_spec(json::object()), "0"));
  EXPECT_EQ(spec_hash(canonical_job_spec({{"run", {{"tangential_damping", "explicit"}}}}), "0"),
            spec_hash(canonical_job_spec(json::object()), "0"));
  for (const json& bad : {json("exact"), json(1), json(true)}) {
    const Error e = error_of({{"run", {{"tangential_damping", bad}}}});
    EXPECT_EQ(e.where().pointer, "/run/tangential_damping");
    EXPECT_NE(e.message().find("\"explicit\", \"implicit\""), std::string::npos) << e.what();
  }
}

// The canonical form gains the new field with its default, but the hash (the cache key) leaves
// it out while it holds the default: a canonical spec written before the field existed (the
// field removed) and the same spec now hash alike; "monitor" is another job, with its own key.
TEST(JobSpecHash, NewDefaultedFieldKeepsTheCacheKeys) {
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/small.json");
  const json spec = json::parse(in);
  const json now = canonical_job_spec(spec);
  ASSERT_TRUE(now["run"].contains("stability_check"));
  json before = now;
  before["run"].erase("stability_check");
  before.erase("fidelity");  // added later still (issue 11), left out at its default too
  before["run"].erase("initial_state");  // and the study's state (issue 11 part 1)
  before["outputs"].erase("final_checkpoint");
  before["dipoles"].erase("far_update_factor");  // and the far carriers' (issue 11 part 4)
  before["dipoles"].erase("far_margin_deg");
  before["dipoles"].erase("force_interval_steps");  // and the held dipole forces' (issue 11)
  before["run"].erase("tangential_damping");        // and the tangential dashpot's (issue 11)
  for (const char* key :                            // and the far field's (issue 11)
       {"far_field_interval_steps", "far_field_cell_diameters", "far_field_relaxation",
        "far_field_mode"}) {
    before["dipoles"].erase(key);
  }
  EXPECT_EQ(spec_hash(now, "0"), spec_hash(before, "0"));
  EXPECT_EQ(spec_hash_form(now), before);
  json held = spec;  // held dipole forces are another job
  held["dipoles"]["force_interval_steps"] = 4;
  EXPECT_NE(spec_hash(canonical_job_spec(held), "0"), spec_hash(now, "0"));

  json refuse = spec, monitor = spec;
  refuse["run"]["stability_check"] = "refuse";
  monitor["run"]["stability_check"] = "monitor";
  EXPECT_EQ(spec_hash(canonical_job_spec(refuse), "0"), spec_hash(now, "0"));
  EXPECT_NE(spec_hash(canonical_job_spec(monitor), "0"), spec_hash(now, "0"));
  EXPECT_EQ(spec_hash_form(canonical_job_spec(monitor))["run"]["stability_check"], "monitor");
  // Any JSON is accepted: a spec without the section is left as it is.
  EXPECT_EQ(spec_hash_form(json::object()), json::object());
  EXPECT_EQ(spec_hash_form(json{{"dipoles", {{"far_field_mode", "carriers"}}}}),
            (json{{"dipoles", json::object()}}));
}

// far_field_mode's default changed from "map" to "carriers" after results were cached: those
// results' keys hold no far_field_mode, so the hash leaves out "map", not the default. A spec
// that names "map" finds them; one that leaves the mode to its default (each carrier's own) is
// another job, the same as one that names "carriers" (as the runs since then did); with the far
// field off the mode is left out, so no other spec's key changes.
TEST(JobSpecSections, FarFieldModesDefaultChangeKeepsTheCacheKeys) {
  const json on = {{"dipoles", {{"far_field_interval_steps", 1000}}}};
  json map = on, carriers = on, off = json::object();
  map["dipoles"]["far_field_mode"] = "map";
  carriers["dipoles"]["far_field_mode"] = "carriers";
  off["dipoles"]["far_field_mode"] = "map";
  const auto hash = [](const json& j) { return spec_hash(canonical_job_spec(j), "0"); };
  EXPECT_EQ(parse_job_spec(on).dipoles.far_field_mode,
            InducedDipoleOptions::FarFieldMode::kCarriers);
  EXPECT_FALSE(spec_hash_form(canonical_job_spec(map))["dipoles"].contains("far_field_mode"));
  EXPECT_EQ(spec_hash_form(canonical_job_spec(on))["dipoles"]["far_field_mode"], "carriers");
  EXPECT_EQ(hash(on), hash(carriers));
  EXPECT_NE(hash(on), hash(map));
  EXPECT_EQ(hash(off), hash(json::object()));
  EXPECT_FALSE(
      spec_hash_form(canonical_job_spec(json::object()))["dipoles"].contains("far_field_mode"));
  EXPECT_EQ(spec_hash_form(json{{"run", 1}}), (json{{"run", 1}}));
}

}  // namespace job_spec_sections_test
}  // namespace magbrush
