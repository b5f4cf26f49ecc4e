// The study spec (jobs/study_spec.h): the examples parse, bad input is refused with the JSON
// pointer of the offending value.
#include "jobs/study_spec.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"
#include "jobs/job_spec.h"
#include "jobs/json_input.h"
#include "jobs/sweep.h"

namespace magbrush {
namespace study_spec_test {

using nlohmann::json;

const std::string kExamples = std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples";

// The default convergence checks widen the cutoff by one diameter: from 1.5 to 2.5, which the
// small scene's 0.3 mm periodic length allows.
json small_study() {
  return {{"base", "small.json"},
          {"reference", {{"dt_s", 1e-8}, {"cutoff_diameters", 1.5}}},
          {"sweeps", {{"dt_s", {2e-8, 5e-8}}}}};
}

// The error's pointer, or "no error".
std::string pointer_of(const json& spec, std::string* message = nullptr) {
  try {
    (void)parse_study_spec(spec, kExamples);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kInvalidInput) << e.what();
    if (message) *message = e.message();
    return e.where().pointer;
  }
  return "no error";
}

TEST(StudySpec, TinyExampleExpandsIntoItsVariants) {
  const StudySpec s = parse_study_spec(read_json_file(kExamples + "/study-tiny.json"), kExamples);
  EXPECT_EQ(s.base_source, "inline");
  ASSERT_EQ(s.convergence.size(), 1u);
  EXPECT_EQ(s.convergence[0].changes, json({{"dt_s", 2.5e-8}}));
  // The sweeps by key (in name order, as JSON objects keep them): external, dt 1e-7, dt 1e-6,
  // interval 5; then the combination.
  ASSERT_EQ(s.variants.size(), 5u);
  EXPECT_EQ(s.variants[0].name, "dipole_method=external");
  EXPECT_EQ(s.variants[1].name, "dt_s=1e-07");
  EXPECT_EQ(s.variants[4].kind, "combination");
  EXPECT_EQ(s.variants[4].changes.size(), 2u);
  // Every variant's method is the reference's with its changes.
  EXPECT_EQ(s.variants[0].method["dipole_method"], "external");
  EXPECT_EQ(s.variants[0].method["dt_s"], s.reference.method["dt_s"]);
  EXPECT_EQ(s.variants[2].method["dt_s"].get<double>(), 1e-6);
}

TEST(StudySpec, SmallExampleParsesWithItsBaseFile) {
  const StudySpec s = parse_study_spec(read_json_file(kExamples + "/study-small.json"), kExamples);
  EXPECT_EQ(s.seeds.size(), 3u);
  EXPECT_GE(s.variants.size(), 15u);
  EXPECT_EQ(s.reference.method["dt_s"].get<double>(), 1e-8);
  // Every run shares the reference's scene (no supply or sector variant).
  for (const StudyRun& r : s.variants) EXPECT_EQ(scene_key(s, r.method), "") << r.name;
}

// A supply layer or sector variant cannot start from the reference's settled state.
TEST(StudySpec, SceneVariantsHaveSceneKeysOfTheirOwn) {
  json spec = small_study();
  spec["sweeps"]["supply_layer_thickness_m"] = {1e-4};
  spec["sweeps"]["sector_half_width_deg"] = {12, 15};  // 12: the base's, the reference itself
  const StudySpec s = parse_study_spec(spec, kExamples);
  EXPECT_EQ(scene_key(s, s.reference.method), "");
  std::vector<std::string> keys;
  for (const StudyRun& r : s.variants) keys.push_back(scene_key(s, r.method));
  EXPECT_EQ(keys, (std::vector<std::string>{"", "", "sector_half_width_deg=15",
                                            "supply_layer_thickness_m=0.0001"}));
}

TEST(StudySpec, RunJobSpecSetsWindowSeedAndMonitor) {
  const StudySpec s = parse_study_spec(small_study(), kExamples);
  const json job = canonical_job_spec(study_job_spec(s, s.variants[1].method, 7, 2));
  EXPECT_DOUBLE_EQ(job["run"]["duration_s"].get<double>(),
                   s.settle_s + s.reequilibrate_s + s.window_s);
  EXPECT_DOUBLE_EQ(job["run"]["warmup_s"].get<double>(), s.settle_s + s.reequilibrate_s);
  EXPECT_EQ(job["run"]["seed"], 7);
  EXPECT_EQ(job["run"]["threads"], 2);
  EXPECT_EQ(job["run"]["stability_check"], "monitor");
  EXPECT_EQ(job["run"]["dt_s"].get<double>(), 5e-8);
  EXPECT_EQ(job["outputs"]["field_map"]["enabled"], false);
  // The Poisson interval is kept in time: 1e-5 s is 200 steps at 5e-8 s.
  json spec = small_study();
  spec["reference"]["poisson_interval_s"] = 1e-5;
  const StudySpec p = parse_study_spec(spec, kExamples);
  EXPECT_EQ(
      canonical_job_spec(study_job_spec(p, p.variants[1].method, 1, 0))["electric"]["solve_every"],
      200);
  EXPECT_EQ(
      canonical_job_spec(study_job_spec(p, p.reference.method, 1, 0))["electric"]["solve_every"],
      1000);
}

TEST(StudySpec, DefaultConvergenceHalvesDtAndWidensTheCutoff) {
  json spec = small_study();
  spec["reference"]["cutoff_diameters"] = 1.5;  // 2.5 fits the 0.3 mm periodic length
  const StudySpec s = parse_study_spec(spec, kExamples);
  ASSERT_EQ(s.convergence.size(), 2u);
  EXPECT_EQ(s.convergence[0].changes["dt_s"].get<double>(), 5e-9);
  EXPECT_EQ(s.convergence[1].changes["cutoff_diameters"].get<double>(), 2.5);
}

TEST(StudySpec, RefusesUnknownKeysWithTheirPointer) {
  json spec = small_study();
  spec["windows_s"] = 1e-3;
  EXPECT_EQ(pointer_of(spec), "/windows_s");
  spec = small_study();
  spec["sweeps"]["dt"] = {1e-8};
  EXPECT_EQ(pointer_of(spec), "/sweeps/dt");
  spec = small_study();
  spec["variants"] = {{{"name", "x"}, {"method", {{"cutof", 2}}}}};
  EXPECT_EQ(pointer_of(spec), "/variants/0/method/cutof");
  spec = small_study();
  spec["reference"]["solver"] = "gauss";
  std::string message;
  EXPECT_EQ(pointer_of(spec, &message), "/reference/solver");
  EXPECT_NE(message.find("\"krylov\", \"fixed_point\""), std::string::npos) << message;
  spec = small_study();
  spec.erase("base");
  EXPECT_EQ(pointer_of(spec), "/base");
}

TEST(StudySpec, MissingBaseFileIsAnIoErrorAtBase) {
  json spec = small_study();
  spec["base"] = "no-such-spec.json";
  try {
    (void)parse_study_spec(spec, kExamples);
    FAIL() << "a missing base file was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kIo);
    EXPECT_EQ(e.where().pointer, "/base");
    EXPECT_NE(e.message().find("no-such-spec.json"), std::string::npos) << e.message();
  }
}

TEST(StudySpec, RefusesAnEmptyVariantList) {
  json spec = small_study();
  spec.erase("sweeps");
  std::string message;
  EXPECT_EQ(pointer_of(spec, &message), "/sweeps");
  EXPECT_NE(message.find("no variant"), std::string::npos) << message;
  spec["variants"] = json::array();
  EXPECT_EQ(pointer_of(spec), "/variants");
  // A sweep of the reference's own value only is no variant either.
  spec = small_study();
  spec["sweeps"] = {{"dt_s", {1e-8}}};
  EXPECT_EQ(pointer_of(spec), "/sweeps");
  spec["sweeps"] = {{"dt_s", json::array()}};
  EXPECT_EQ(pointer_of(spec), "/sweeps/dt_s");
}

TEST(StudySpec, RefusesContradictoryVariants) {
  std::string message;
  // Changes nothing.
  json spec = small_study();
  spec["variants"] = {{{"name", "same"}, {"method", {{"dt_s", 1e-8}}}}};
  EXPECT_EQ(pointer_of(spec, &message), "/variants/0/method");
  EXPECT_NE(message.find("changes nothing"), std::string::npos) << message;
  // The same method as a sweep's variant.
  spec = small_study();
  spec["variants"] = {{{"name", "again"}, {"method", {{"dt_s", 5e-8}}}}};
  EXPECT_EQ(pointer_of(spec, &message), "/variants/0/method");
  EXPECT_NE(message.find("same method"), std::string::npos) << message;
  // A name used twice.
  spec = small_study();
  spec["variants"] = {{{"name", "a"}, {"method", {{"dt_s", 1e-7}}}},
                      {{"name", "a"}, {"method", {{"dt_s", 2e-7}}}}};
  EXPECT_EQ(pointer_of(spec), "/variants/1/method");
  // A combination of one change.
  spec = small_study();
  spec["combinations"] = {{{"name", "c"}, {"method", {{"dt_s", 1e-7}}}}};
  EXPECT_EQ(pointer_of(spec, &message), "/combinations/0/method");
  EXPECT_NE(message.find("at least two"), std::string::npos) << message;
  // A cutoff for external dipoles does nothing.
  spec = small_study();
  spec["reference"]["dipole_method"] = "external";
  spec["sweeps"]["cutoff_diameters"] = {2.0};
  EXPECT_EQ(pointer_of(spec, &message), "/sweeps/cutoff_diameters/0");
  EXPECT_NE(message.find("does nothing"), std::string::npos) << message;
  spec = small_study();
  spec["variants"] = {
      {{"name", "n"}, {"method", {{"dipole_method", "none"}, {"update_interval_steps", 5}}}}};
  EXPECT_EQ(pointer_of(spec), "/variants/0/method/update_interval_steps");
  // The far carriers' factor only matters for mutual dipoles.
  spec = small_study();
  spec["reference"]["dipole_method"] = "external";
  spec["sweeps"]["far_update_factor"] = {4};
  EXPECT_EQ(pointer_of(spec, &message), "/sweeps/far_update_factor/0");
  EXPECT_NE(message.find("does nothing"), std::string::npos) << message;
}

TEST(StudySpec, HoldExampleSweepsTheForceIntervalIntoTheJobSpec) {
  const StudySpec s = parse_study_spec(read_json_file(kExamples + "/study-hold.json"), kExamples);
  ASSERT_EQ(s.variants.size(), 4u);  // J = 4, 8, 16 and the combination
  EXPECT_EQ(s.variants[0].method["force_interval_steps"], 4);
  EXPECT_EQ(s.variants[2].method["force_interval_steps"], 16);
  EXPECT_EQ(s.variants[3].method["update_interval_steps"], 10);
  EXPECT_EQ(s.variant_seeds, 4);
  // The settle, four reference seeds, four seeds of each variant; the reference's jobs hold no
  // forces, the variants' carry J; the reference isolates J (no Poisson solve).
  const std::vector<StudyJob> jobs = study_jobs(s, 1);
  ASSERT_EQ(jobs.size(), 1u + 4u + 4u * 4u);
  EXPECT_EQ(jobs[1].spec["dipoles"].value("force_interval_steps", 1), 1);
  EXPECT_EQ(jobs[1].spec["electric"]["enabled"], false);
  EXPECT_EQ(jobs[1].spec["run"]["dt_s"], 2.045e-8);
  EXPECT_EQ(jobs.back().spec["dipoles"]["force_interval_steps"], 10);
  EXPECT_EQ(jobs.back().spec["run"]["dt_s"], 5e-8);
  // Out of range: the study's pointer.
  json spec = read_json_file(kExamples + "/study-hold.json");
  spec["sweeps"]["force_interval_steps"] = {101};
  std::string message;
  EXPECT_EQ(pointer_of(spec, &message), "/sweeps/force_interval_steps/0");
}

TEST(StudySpec, FarExampleSweepsTheFarFactorIntoTheJobSpec) {
  const StudySpec s = parse_study_spec(read_json_file(kExamples + "/study-far.json"), kExamples);
  ASSERT_EQ(s.variants.size(), 1u);
  EXPECT_EQ(s.variants[0].method["far_update_factor"], 4);
  EXPECT_EQ(s.variant_seeds, 3);
  // The settle, three reference seeds, three seeds of the variant; the variant's jobs carry
  // the factor, the reference's do not.
  const std::vector<StudyJob> jobs = study_jobs(s, 1);
  ASSERT_EQ(jobs.size(), 1u + 3u + 3u);
  EXPECT_EQ(jobs[1].spec["dipoles"].value("far_update_factor", 1), 1);
  EXPECT_EQ(jobs.back().spec["dipoles"]["far_update_factor"], 4);
  EXPECT_EQ(jobs.back().spec["dipoles"]["update_interval_steps"], 4);
}

// The studies behind the automatic fidelity's version 2 (docs/accuracy.md): the calibration
// (four seeds for the reference and each variant, the potential off), the validation of the
// rule's choices (the same settle and reference: its settle job has the calibration's hash),
// and the far option on the paper's full scene.
TEST(StudySpec, RuleVersionTwoStudiesMakeTheirJobs) {
  const StudySpec calib =
      parse_study_spec(read_json_file(kExamples + "/study-calib.json"), kExamples);
  const StudySpec check =
      parse_study_spec(read_json_file(kExamples + "/study-auto-check.json"), kExamples);
  const StudySpec full =
      parse_study_spec(read_json_file(kExamples + "/study-far-full.json"), kExamples);
  const std::vector<StudyJob> c = study_jobs(calib, 1), v = study_jobs(check, 1),
                              f = study_jobs(full, 1);
  ASSERT_EQ(c.size(), 1u + 4u + 6u * 4u);
  ASSERT_EQ(v.size(), 1u + 4u + 2u * 4u);
  ASSERT_EQ(f.size(), 1u + 3u + 3u);
  EXPECT_EQ(c.front().spec_hash, v.front().spec_hash);  // one settled state
  EXPECT_EQ(c[1].spec_hash, v[1].spec_hash);            // one reference
  EXPECT_EQ(c[1].spec["electric"]["enabled"], false);
  EXPECT_EQ(v[5].spec["run"]["tangential_damping"], "implicit");
  EXPECT_EQ(v[5].spec["dipoles"]["force_interval_steps"], 4);
  EXPECT_EQ(v[5].spec["dipoles"]["far_update_factor"], 4);
  EXPECT_EQ(parse_job_spec(f[1].spec).carriers.count, 10000);
  EXPECT_EQ(f.back().spec["dipoles"]["far_update_factor"], 4);
}

// Table I at both fidelities (scripts/validate's table1-fidelity, docs/validation.md): the full
// scene settled 10 ms at the rule's time step, then the paper's settings (dt 1e-8 s, every
// step, cutoff 3, explicit dashpot) and the rule's choice from that state; the two cases differ
// only in the counter magnet (and the case without it checks the reference at the rule's
// cutoff), so their settle jobs differ.
TEST(StudySpec, TableOneFidelityStudiesPairThePapersSettingsWithTheRulesChoice) {
  std::vector<std::string> settle_hashes;
  for (const char* name : {"/paper/study-table1-without.json", "/paper/study-table1-with.json"}) {
    SCOPED_TRACE(name);
    const StudySpec s = parse_study_spec(read_json_file(kExamples + name), kExamples);
    const std::vector<StudyJob> jobs = study_jobs(s, 1);
    const std::size_t checks = s.convergence.size();
    // The combinations: the rule's choice, then the same at the cutoffs 3 to 4.5 (the cutoff's
    // convergence at the rule's other settings), two seeds each.
    const std::vector<double> cutoffs = {2.5, 3.0, 3.5, 4.0, 4.5};
    ASSERT_EQ(s.variants.size(), cutoffs.size());
    ASSERT_EQ(jobs.size(), 1u + 2u + 2u * checks + 2u * cutoffs.size());
    for (std::size_t k = 0; k < 2 * checks; ++k)
      EXPECT_EQ(jobs[3 + k].spec["dipoles"]["cutoff_diameters"], 2.5);
    for (std::size_t v = 0; v < cutoffs.size(); ++v) {
      for (std::size_t seed = 0; seed < 2; ++seed) {
        const json& run = jobs[3 + 2 * checks + 2 * v + seed].spec;
        EXPECT_EQ(run["dipoles"]["cutoff_diameters"], cutoffs[v]);
        EXPECT_EQ(run["run"]["tangential_damping"], "implicit");
        EXPECT_EQ(run["dipoles"]["update_interval_steps"], 4);
        // The widest fits the 0.5 mm axial period: twice the range (cutoff and skin) below it.
        const JobSpec js = parse_job_spec(run);
        EXPECT_LT(2.0 * (cutoffs[v] + js.dipoles.skin_diameters) * js.carriers.max_diameter_m(),
                  js.geometry.axial_length_m);
      }
    }
    EXPECT_EQ(jobs[0].spec["run"]["duration_s"], 0.01);
    EXPECT_EQ(parse_job_spec(jobs[0].spec).carriers.count, 10000);
    EXPECT_EQ(jobs[1].spec["run"]["dt_s"], 1e-8);
    EXPECT_EQ(jobs[1].spec["run"]["tangential_damping"], "explicit");
    EXPECT_EQ(jobs[1].spec["dipoles"]["cutoff_diameters"], 3.0);
    EXPECT_EQ(jobs[1].spec["dipoles"]["update_interval_steps"], 1);
    EXPECT_EQ(jobs.back().spec["run"]["tangential_damping"], "implicit");
    EXPECT_EQ(jobs.back().spec["dipoles"]["force_interval_steps"], 4);
    for (std::size_t k = 1; k < jobs.size(); ++k)
      EXPECT_EQ(jobs[k].spec["run"]["initial_state"]["settle_spec_hash"], jobs[0].spec_hash);
    settle_hashes.push_back(jobs[0].spec_hash);
    EXPECT_EQ(checks, name == std::string("/paper/study-table1-without.json") ? 1u : 0u);
  }
  EXPECT_NE(settle_hashes[0], settle_hashes[1]);
}
// Issue 11: the time step against the tangential dashpot's scheme. The reference keeps the
// explicit dashpot; the implicit variants carry /run/tangential_damping into their job specs,
// and every run starts from the one settled state (settled with the reference's scheme).
TEST(StudySpec, Issue11DtExampleCarriesTheTangentialDampingIntoTheJobSpec) {
  const StudySpec s = parse_study_spec(read_json_file(kExamples + "/study-dt.json"), kExamples);
  ASSERT_EQ(s.variants.size(), 10u);
  EXPECT_EQ(s.variant_seeds, 3);
  const std::vector<StudyJob> jobs = study_jobs(s, 1);
  ASSERT_EQ(jobs.size(), 1u + 3u + 10u * 3u);
  EXPECT_EQ(jobs[1].spec["run"]["tangential_damping"], "explicit");
  EXPECT_EQ(jobs.back().spec["run"]["tangential_damping"], "implicit");
  EXPECT_EQ(jobs.back().spec["run"]["dt_s"], 3e-7);
  for (const StudyJob& j : jobs) {
    if (j.run) {
      EXPECT_EQ(j.spec["run"]["initial_state"]["settle_spec_hash"], jobs[0].spec_hash);
    }
  }
  json spec = small_study();
  spec["sweeps"]["tangential_damping"] = {"implicit", "semi"};
  std::string message;
  EXPECT_EQ(pointer_of(spec, &message), "/sweeps/tangential_damping/1");
  EXPECT_NE(message.find("\"explicit\", \"implicit\""), std::string::npos) << message;
}

TEST(StudySpec, RefusesValuesOutOfRange) {
  json spec = small_study();
  spec["sweeps"]["dt_s"] = {2e-8, -1.0};
  EXPECT_EQ(pointer_of(spec), "/sweeps/dt_s/1");
  spec = small_study();
  spec["sweeps"]["update_interval_steps"] = {2.5};
  EXPECT_EQ(pointer_of(spec), "/sweeps/update_interval_steps/0");
  for (const double t : {0.0, 150.0}) {
    spec = small_study();
    spec["tolerance_percent"] = t;
    EXPECT_EQ(pointer_of(spec), "/tolerance_percent") << t;
  }
  spec = small_study();
  spec["seeds"] = json::array({1});
  EXPECT_EQ(pointer_of(spec), "/seeds");
  spec["seeds"] = {1, 2, 1};
  EXPECT_EQ(pointer_of(spec), "/seeds/2");
  spec = small_study();
  spec["variant_seeds"] = 4;
  EXPECT_EQ(pointer_of(spec), "/variant_seeds");
  spec = small_study();
  spec["window_s"] = 0;
  EXPECT_EQ(pointer_of(spec), "/window_s");
  spec = small_study();
  spec["metrics"] = json::array({"shear"});
  EXPECT_EQ(pointer_of(spec), "/metrics/0");
}

// A variant the job model refuses: the job spec's message, pointed at the variant's value. A
// cutoff of 4 diameters (+0.2 skin) needs an axial length of 0.42 mm; the small scene has 0.3.
TEST(StudySpec, JobModelRefusalPointsAtTheVariant) {
  json spec = small_study();
  spec["sweeps"]["cutoff_diameters"] = {2, 4};
  std::string message;
  EXPECT_EQ(pointer_of(spec, &message), "/sweeps/cutoff_diameters/1");
  EXPECT_NE(message.find("axial_length_m"), std::string::npos) << message;
  spec = small_study();
  spec["base"] = {{"carriers", {{"count", -5}}}};
  EXPECT_EQ(pointer_of(spec), "/base/carriers/count");
}

}  // namespace study_spec_test
}  // namespace magbrush

namespace magbrush {
namespace study_spec_test {

// The tiny study's jobs: one settle job (its final state kept), then the reference's two
// seeds, the convergence check and the five variants, each starting from the settle job's
// final state, named by its spec hash.
TEST(StudySpec, JobsStartFromTheirSceneSettleJobNamedByItsHash) {
  const StudySpec s = parse_study_spec(read_json_file(kExamples + "/study-tiny.json"), kExamples);
  const std::vector<StudyJob> jobs = study_jobs(s, 1);
  ASSERT_EQ(jobs.size(), 1u + 2u + 1u + 5u);
  EXPECT_EQ(jobs[0].run, nullptr);
  EXPECT_TRUE(jobs[0].spec["outputs"]["final_checkpoint"].get<bool>());
  EXPECT_EQ(jobs[0].spec["run"]["initial_state"]["settle_spec_hash"], "");
  EXPECT_EQ(jobs[1].run, &s.reference);
  EXPECT_EQ(jobs[2].run, &s.reference);
  EXPECT_EQ(jobs[2].seed, s.seeds[1]);
  for (std::size_t k = 1; k < jobs.size(); ++k) {
    EXPECT_EQ(jobs[k].spec["run"]["initial_state"]["settle_spec_hash"], jobs[0].spec_hash) << k;
    EXPECT_EQ(jobs[k].spec["run"]["initial_state"]["perturbation_relative"],
              s.perturbation_relative);
    EXPECT_FALSE(jobs[k].spec["outputs"]["final_checkpoint"].get<bool>());
    EXPECT_EQ(jobs[k].spec["run"]["threads"], 1);
  }
  // The variants, then the combination, last.
  EXPECT_EQ(jobs.back().run->kind, "combination");
}

// The sweep of a submitted study expands back into exactly the study's jobs, and its "study"
// field rebuilds the study.
TEST(StudySpec, SweepOfAStudyExpandsIntoItsJobs) {
  const json spec = read_json_file(kExamples + "/study-tiny.json");
  const StudySpec s = parse_study_spec(spec, kExamples);
  const json sweep_json = study_sweep_spec(s, spec, 1);
  const SweepSpec sweep = parse_sweep_spec(sweep_json);
  const std::vector<SweepJob> expanded = expand_sweep(sweep, canonical_job_spec);
  const std::vector<StudyJob> jobs = study_jobs(s, 1);
  ASSERT_EQ(expanded.size(), jobs.size());
  for (std::size_t k = 0; k < jobs.size(); ++k) EXPECT_EQ(expanded[k].spec, jobs[k].spec) << k;
  const auto back = sweep_study(sweep.study);
  ASSERT_EQ(back->jobs.size(), jobs.size());
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    EXPECT_EQ(back->jobs[k].spec_hash, jobs[k].spec_hash) << k;
  }
  json bad = sweep.study;
  bad["threads"] = "one";
  try {
    (void)sweep_study(bad);
    ADD_FAILURE() << "a bad study field was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().pointer, "/study");
  }
}

}  // namespace study_spec_test
}  // namespace magbrush
