// Study spec parsing (jobs/study_spec.h): the study's own keys by hand, each variant's job spec
// checked by the job model itself (parse_job_spec), its refusals pointed back into the study.
#include "jobs/study_spec.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/number_text.h"
#include "jobs/job_spec.h"
#include "jobs/json_input.h"
#include "jobs/spec_hash.h"

namespace magbrush {
namespace {

using nlohmann::json;

[[noreturn]] void invalid(const std::string& pointer, const std::string& message) {
  throw Error(Code::kInvalidInput, message, Where{.pointer = pointer});
}

std::string shown(const json& v) {
  std::string s = dump_json(v);
  return s.size() > 60 ? printable(s, 57) : s;
}

// A method key: its type, allowed values and where it goes in the job spec.
struct MethodKey {
  std::string key;
  std::string type;                  // "number", "integer", "choice"
  double lo = 0, hi = 0;             // numbers: (lo, hi]; integers: [lo, hi]
  std::vector<std::string> choices;  // choice
  std::string job_pointer;           // where the job model's refusals point
  bool scene = false;                // changes the settled scene
};

const std::vector<MethodKey>& method_keys() {
  static const std::vector<MethodKey> keys = {
      {"dt_s", "number", 0, 1e-3, {}, "/run/dt_s", false},
      {"tangential_damping",
       "choice",
       0,
       0,
       {"explicit", "implicit"},
       "/run/tangential_damping",
       false},
      {"dipole_method", "choice", 0, 0, {"none", "external", "mutual"}, "/dipoles/method", false},
      {"cutoff_diameters", "number", 1, 1e6, {}, "/dipoles/cutoff_diameters", false},
      {"update_interval_steps", "integer", 1, 1e9, {}, "/dipoles/update_interval_steps", false},
      {"far_update_factor", "integer", 1, 1e6, {}, "/dipoles/far_update_factor", false},
      {"far_margin_deg", "number", 0, 180, {}, "/dipoles/far_margin_deg", false},
      {"force_interval_steps", "integer", 1, 100, {}, "/dipoles/force_interval_steps", false},
      {"solver", "choice", 0, 0, {"krylov", "fixed_point"}, "/dipoles/solver", false},
      {"tolerance", "number", 0, 0.5, {}, "/dipoles/tolerance", false},
      {"poisson_grid_spacing_m", "number", 0, 1e-3, {}, "/electric/grid_spacing_m", false},
      {"poisson_interval_s", "number", 0, 1, {}, "/electric/solve_every", false},
      {"supply_layer_thickness_m", "number", 0, 1, {}, "/supply/layer_thickness_m", true},
      {"sector_half_width_deg", "number", 0, 180, {}, "/geometry/sector_start_deg", true},
  };
  return keys;
}

const MethodKey* find_key(const std::string& key) {
  for (const MethodKey& k : method_keys()) {
    if (k.key == key) return &k;
  }
  return nullptr;
}

std::string key_list() {
  std::string list;
  for (const MethodKey& k : method_keys()) list += (list.empty() ? "" : ", ") + k.key;
  return list;
}

void check_value(const MethodKey& k, const json& v, const std::string& p) {
  if (k.type == "choice") {
    if (!v.is_string() ||
        std::find(k.choices.begin(), k.choices.end(), v.get<std::string>()) == k.choices.end()) {
      std::string list;
      for (const auto& c : k.choices) list += (list.empty() ? "\"" : ", \"") + c + "\"";
      invalid(p, k.key + " must be one of " + list + ", got " + shown(v));
    }
    return;
  }
  if (!v.is_number()) invalid(p, k.key + " must be a number, got " + shown(v));
  const double x = v.get<double>();
  if (k.type == "integer") {
    if (std::floor(x) != x || x < k.lo || x > k.hi) {
      invalid(p, k.key + " = " + shown(v) + " must be an integer in [" + number_text(k.lo) + ", " +
                     number_text(k.hi) + "]");
    }
  } else if (!(x > k.lo && x <= k.hi)) {
    invalid(p, k.key + " = " + number_text(x) + " is outside the allowed range (" +
                   number_text(k.lo) + ", " + number_text(k.hi) + "]");
  }
}

json read_method(const json& m, const std::string& p) {
  if (!m.is_object()) invalid(p, "a method must be an object, got " + shown(m));
  for (const auto& [key, value] : m.items()) {
    const MethodKey* k = find_key(key);
    const std::string kp = (json::json_pointer(p) / key).to_string();
    if (!k) invalid(kp, "unknown method key \"" + key + "\" (allowed: " + key_list() + ")");
    check_value(*k, value, kp);
  }
  return m;
}

// The job spec's value for a method key, for reference values the study does not set.
json job_value(const json& canonical, const std::string& key) {
  if (key == "dipole_method") {
    if (canonical["dipoles"]["relative_permeability"].get<double>() <= 1.0) return "none";
    return canonical["dipoles"]["method"];
  }
  if (key == "poisson_interval_s") {
    return canonical["electric"]["solve_every"].get<double>() *
           canonical["run"]["dt_s"].get<double>();
  }
  if (key == "sector_half_width_deg") {
    const double a = canonical["geometry"]["sector_start_deg"].get<double>();
    const double b = canonical["geometry"]["sector_end_deg"].get<double>();
    return a == -b ? json(b) : json();
  }
  return canonical.at(json::json_pointer(find_key(key)->job_pointer));
}

bool same_value(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) return a.get<double>() == b.get<double>();
  return a == b;
}

void apply_method(json& job, const json& method) {
  for (const auto& [key, v] : method.items()) {
    if (key == "dt_s") job["run"]["dt_s"] = v;
    if (key == "tangential_damping") job["run"]["tangential_damping"] = v;
    if (key == "dipole_method") {
      if (v == "none") {
        job["dipoles"]["relative_permeability"] = 1.0;
      } else {
        job["dipoles"]["method"] = v;
      }
    }
    if (key == "cutoff_diameters") job["dipoles"]["cutoff_diameters"] = v;
    if (key == "update_interval_steps") job["dipoles"]["update_interval_steps"] = v;
    if (key == "far_update_factor") job["dipoles"]["far_update_factor"] = v;
    if (key == "far_margin_deg") job["dipoles"]["far_margin_deg"] = v;
    if (key == "force_interval_steps") job["dipoles"]["force_interval_steps"] = v;
    if (key == "solver") job["dipoles"]["solver"] = v;
    if (key == "tolerance") job["dipoles"]["tolerance"] = v;
    if (key == "poisson_grid_spacing_m") job["electric"]["grid_spacing_m"] = v;
    if (key == "supply_layer_thickness_m") job["supply"]["layer_thickness_m"] = v;
    if (key == "sector_half_width_deg") {
      job["geometry"]["sector_start_deg"] = -v.get<double>();
      job["geometry"]["sector_end_deg"] = v.get<double>();
    }
  }
  if (method.contains("poisson_interval_s")) {
    const double dt = job["run"].value("dt_s", RunSpec{}.dt_s);
    job["electric"]["solve_every"] =
        std::max<std::int64_t>(1, std::llround(method["poisson_interval_s"].get<double>() / dt));
  }
}

double read_positive(const json& j, const std::string& key, const std::string& p, double def,
                     bool zero_ok = false) {
  if (!j.contains(key)) return def;
  const json& v = j[key];
  if (!v.is_number() || !(zero_ok ? v.get<double>() >= 0 : v.get<double>() > 0) ||
      !std::isfinite(v.get<double>())) {
    invalid(p + "/" + key, key + " must be a " + (zero_ok ? "non-negative" : "positive") +
                               " number, got " + shown(v));
  }
  return v.get<double>();
}

// A list of named variants: [{"name": ..., "method": {...}}].
std::vector<std::pair<std::string, json>> read_named(const json& list, const std::string& p) {
  if (!list.is_array()) invalid(p, "must be an array of {\"name\", \"method\"} objects");
  std::vector<std::pair<std::string, json>> out;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string ip = p + "/" + std::to_string(k);
    const json& v = list[k];
    if (!v.is_object()) invalid(ip, "must be an object {\"name\", \"method\"}, got " + shown(v));
    for (const auto& [key, value] : v.items()) {
      if (key != "name" && key != "method") {
        invalid(ip + "/" + key, "unknown key \"" + key + "\" (allowed: name, method)");
      }
    }
    if (!v.contains("method")) invalid(ip + "/method", "the required key \"method\" is missing");
    const json m = read_method(v["method"], ip + "/method");
    std::string name;
    if (v.contains("name")) {
      if (!v["name"].is_string() || v["name"].get<std::string>().empty()) {
        invalid(ip + "/name", "name must be a non-empty string, got " + shown(v["name"]));
      }
      name = v["name"].get<std::string>();
    } else {
      name = method_text(m);
    }
    out.emplace_back(name, m);
  }
  return out;
}

}  // namespace

const std::vector<std::string>& study_metric_names() {
  static const std::vector<std::string> names = {
      "carriers_in_nip",
      "shear_per_contact_uN",
      "development_roll_contacts",
      "development_roll_torque_N_m",
      "development_roll_drag_per_contact_uN",
      "brush_speed_ratio_nip",
      "brush_speed_ratio_upstream",
      "field_fluctuation_relative_std",
  };
  return names;
}

std::string method_text(const json& changes) {
  std::string s;
  for (const auto& [key, v] : changes.items()) {
    s += (s.empty() ? "" : " ") + key + "=" +
         (v.is_number() ? number_text(v.get<double>()) : v.get<std::string>());
  }
  return s.empty() ? "reference" : s;
}

std::string scene_key(const StudySpec& study, const json& method) {
  std::string s;
  for (const MethodKey& k : method_keys()) {
    if (!k.scene || !method.contains(k.key)) continue;
    const json& ref = study.reference.method;
    if (ref.contains(k.key) && same_value(ref[k.key], method[k.key])) continue;
    s += (s.empty() ? "" : " ") + k.key + "=" + number_text(method[k.key].get<double>(), 10);
  }
  return s;
}

StudySpec parse_study_spec(const json& j, const std::string& base_dir) {
  if (!j.is_object()) invalid("", "a study spec must be an object, got " + shown(j));
  static const std::set<std::string> allowed = {"description",   "base",
                                                "settle_s",      "reequilibrate_s",
                                                "window_s",      "seeds",
                                                "variant_seeds", "perturbation_relative",
                                                "within_noise",  "tolerance_percent",
                                                "metrics",       "reference",
                                                "convergence",   "sweeps",
                                                "variants",      "combinations"};
  for (const auto& [key, value] : j.items()) {
    if (!allowed.count(key)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      invalid((json::json_pointer("") / key).to_string(),
              "unknown key \"" + key + "\" (allowed: " + list + ")");
    }
  }
  StudySpec s;
  if (!j.contains("base")) invalid("/base", "the required key \"base\" is missing");
  if (j["base"].is_string()) {
    std::filesystem::path path = j["base"].get<std::string>();
    if (path.is_relative()) path = std::filesystem::path(base_dir) / path;
    try {
      s.base = read_json_file(path.string());
    } catch (const Error& e) {
      throw Error(e.code(), "the base job spec '" + path.string() + "': " + e.message(),
                  Where{.pointer = "/base" + e.where().pointer});
    }
    s.base_source = path.string();
  } else if (j["base"].is_object()) {
    s.base = j["base"];
    s.base_source = "inline";
  } else {
    invalid("/base", "base must be a job spec object or the name of a job spec file, got " +
                         shown(j["base"]));
  }
  json canonical;
  try {
    canonical = canonical_job_spec(s.base);
  } catch (const Error& e) {
    invalid("/base" + e.where().pointer, "the base job spec: " + e.message());
  }
  s.settle_s = read_positive(j, "settle_s", "", s.settle_s);
  s.reequilibrate_s = read_positive(j, "reequilibrate_s", "", s.reequilibrate_s, true);
  s.window_s = read_positive(j, "window_s", "", s.window_s);
  s.perturbation_relative =
      read_positive(j, "perturbation_relative", "", s.perturbation_relative, true);
  if (s.perturbation_relative > 0.01) {
    invalid("/perturbation_relative",
            "perturbation_relative = " + number_text(s.perturbation_relative) +
                " must be at most 0.01 (a small nudge, not a new state)");
  }
  s.within_noise = read_positive(j, "within_noise", "", s.within_noise);
  s.tolerance_percent = read_positive(j, "tolerance_percent", "", s.tolerance_percent);
  if (s.tolerance_percent > 100) {
    invalid("/tolerance_percent", "tolerance_percent = " + number_text(s.tolerance_percent) +
                                      " is outside the allowed range (0, 100]");
  }
  if (j.contains("seeds")) {
    const json& v = j["seeds"];
    if (!v.is_array()) invalid("/seeds", "seeds must be an array of integers");
    s.seeds.clear();
    for (std::size_t k = 0; k < v.size(); ++k) {
      const std::string p = "/seeds/" + std::to_string(k);
      if (!v[k].is_number_integer() || v[k].get<std::int64_t>() < 0) {
        invalid(p, "a seed must be a non-negative integer, got " + shown(v[k]));
      }
      const std::int64_t seed = v[k].get<std::int64_t>();
      if (std::find(s.seeds.begin(), s.seeds.end(), seed) != s.seeds.end()) {
        invalid(p, "seed " + std::to_string(seed) + " is repeated: the seeds' spread is the noise");
      }
      s.seeds.push_back(seed);
    }
  }
  if (s.seeds.size() < 2) {
    invalid("/seeds", "at least two seeds are needed: their spread checks the standard errors");
  }
  if (j.contains("variant_seeds")) {
    const json& v = j["variant_seeds"];
    if (!v.is_number_integer() || v.get<std::int64_t>() < 1 ||
        v.get<std::int64_t>() > static_cast<std::int64_t>(s.seeds.size())) {
      invalid("/variant_seeds", "variant_seeds must be an integer in [1, " +
                                    std::to_string(s.seeds.size()) + "] (the seeds given), got " +
                                    shown(v));
    }
    s.variant_seeds = v.get<std::int64_t>();
  }
  if (j.contains("metrics")) {
    const json& v = j["metrics"];
    if (!v.is_array() || v.empty()) invalid("/metrics", "metrics must be a non-empty array");
    for (std::size_t k = 0; k < v.size(); ++k) {
      const auto& names = study_metric_names();
      if (!v[k].is_string() ||
          std::find(names.begin(), names.end(), v[k].get<std::string>()) == names.end()) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        invalid("/metrics/" + std::to_string(k),
                "unknown metric " + shown(v[k]) + " (allowed: " + list + ")");
      }
      s.metrics.push_back(v[k].get<std::string>());
    }
  } else {
    s.metrics = study_metric_names();
  }

  // The reference: its method completed with the base's values of the keys it leaves out.
  const json ref_given =
      j.contains("reference") ? read_method(j["reference"], "/reference") : json::object();
  json ref_job = s.base;
  apply_method(ref_job, ref_given);
  json ref_canonical;
  try {
    ref_canonical = canonical_job_spec(ref_job);
  } catch (const Error& e) {
    invalid("/reference",
            "the reference's job spec: " + e.message() + " (at " + e.where().pointer + ")");
  }
  json ref_method = ref_given;
  for (const MethodKey& k : method_keys()) {
    if (!ref_method.contains(k.key)) {
      const json v = job_value(ref_canonical, k.key);
      if (!v.is_null()) ref_method[k.key] = v;
    }
  }
  s.reference = StudyRun{"reference", "reference", json::object(), ref_method, "/reference"};

  std::set<std::string> names{"reference"};
  std::vector<json> methods{ref_method};
  // p: the pointer of the run's method object; with `at_value`, of the one value it changes
  // (a sweep's value), which every refusal then names.
  auto add = [&](std::vector<StudyRun>& to, const std::string& name, const std::string& kind,
                 const json& changes, const std::string& p, bool at_value) {
    auto key_ptr = [&](const std::string& key) {
      return at_value ? p : (json::json_pointer(p) / key).to_string();
    };
    if (!names.insert(name).second) {
      invalid(p, "the name \"" + name + "\" is used twice (or is \"reference\")");
    }
    json method = ref_method;
    json changed = json::object();
    for (const auto& [key, v] : changes.items()) {
      if (!same_value(ref_method.value(key, json()), v)) changed[key] = v;
      method[key] = v;
    }
    if (changed.empty()) {
      invalid(p, "variant \"" + name + "\" changes nothing from the reference (" +
                     method_text(changes) + ")");
    }
    if (kind == "combination" && changed.size() < 2) {
      invalid(p, "combination \"" + name + "\" changes " + std::to_string(changed.size()) +
                     " method key from the reference; a combination changes at least two (put "
                     "single changes in \"variants\" or \"sweeps\")");
    }
    const std::string dm = method.value("dipole_method", "mutual");
    for (const char* key : {"cutoff_diameters", "update_interval_steps", "far_update_factor",
                            "far_margin_deg", "solver", "tolerance"}) {
      if (dm != "mutual" && changed.contains(key)) {
        invalid(key_ptr(key), "variant \"" + name + "\" changes " + key +
                                  ", which does nothing with dipole_method \"" + dm +
                                  "\" (only with \"mutual\")");
      }
    }
    for (std::size_t m = 0; m < methods.size(); ++m) {
      if (methods[m] == method) {
        invalid(p, "variant \"" + name + "\" has the same method as an earlier run (" +
                       method_text(changed) + ")");
      }
    }
    methods.push_back(method);
    StudyRun run{name, kind, changed, method, p};
    // The job model checks the variant's spec; its refusal points at the variant's key.
    try {
      (void)canonical_job_spec(study_job_spec(s, method, s.seeds[0], 0));
    } catch (const Error& e) {
      std::string at = p;
      for (const auto& [key, v] : changed.items()) {
        const MethodKey* k = find_key(key);
        if (changed.size() == 1 || (k && e.where().pointer == k->job_pointer)) at = key_ptr(key);
      }
      invalid(at,
              "variant \"" + name + "\": " + e.message() + " (job spec " + e.where().pointer + ")");
    }
    to.push_back(std::move(run));
  };

  if (j.contains("convergence")) {
    const auto list = read_named(j["convergence"], "/convergence");
    for (std::size_t k = 0; k < list.size(); ++k) {
      add(s.convergence, list[k].first, "convergence", list[k].second,
          "/convergence/" + std::to_string(k) + "/method", false);
    }
  } else {
    const double dt = ref_method["dt_s"].get<double>();
    add(s.convergence, "dt/2", "convergence", json{{"dt_s", 0.5 * dt}}, "/reference/dt_s", true);
    if (ref_method.value("dipole_method", "") == "mutual") {
      add(s.convergence, "cutoff+1", "convergence",
          json{{"cutoff_diameters", ref_method["cutoff_diameters"].get<double>() + 1.0}},
          "/reference/cutoff_diameters", true);
    }
  }
  if (j.contains("sweeps")) {
    const json& sw = j["sweeps"];
    if (!sw.is_object()) invalid("/sweeps", "sweeps must be an object {method key: [values]}");
    for (const auto& [key, values] : sw.items()) {
      const std::string kp = (json::json_pointer("/sweeps") / key).to_string();
      const MethodKey* k = find_key(key);
      if (!k) invalid(kp, "unknown method key \"" + key + "\" (allowed: " + key_list() + ")");
      if (!values.is_array() || values.empty()) {
        invalid(kp, "the sweep of " + key + " must be a non-empty array of values");
      }
      for (std::size_t v = 0; v < values.size(); ++v) {
        const std::string vp = kp + "/" + std::to_string(v);
        check_value(*k, values[v], vp);
        if (same_value(ref_method.value(key, json()), values[v])) continue;  // the reference
        const json changes = {{key, values[v]}};
        add(s.variants, method_text(changes), "variant", changes, vp, true);
      }
    }
  }
  if (j.contains("variants")) {
    const auto list = read_named(j["variants"], "/variants");
    for (std::size_t k = 0; k < list.size(); ++k) {
      add(s.variants, list[k].first, "variant", list[k].second,
          "/variants/" + std::to_string(k) + "/method", false);
    }
  }
  if (j.contains("combinations")) {
    const auto list = read_named(j["combinations"], "/combinations");
    for (std::size_t k = 0; k < list.size(); ++k) {
      add(s.variants, list[k].first, "combination", list[k].second,
          "/combinations/" + std::to_string(k) + "/method", false);
    }
  }
  if (s.variants.empty()) {
    invalid(j.contains("variants") ? "/variants" : "/sweeps",
            "the study has no variant: give \"sweeps\", \"variants\" or \"combinations\" that "
            "change the reference's method");
  }
  return s;
}

namespace {

// The method whose settle job a run with `method` starts from: that of the first run of the
// study (reference, convergence checks, variants) on the same scene (scene_key), or `method`
// itself when there is none yet (a study being parsed).
const json& settle_method(const StudySpec& study, const json& method) {
  const std::string key = scene_key(study, method);
  if (!study.reference.method.is_null() && scene_key(study, study.reference.method) == key) {
    return study.reference.method;
  }
  for (const auto* list : {&study.convergence, &study.variants}) {
    for (const StudyRun& r : *list) {
      if (scene_key(study, r.method) == key) return r.method;
    }
  }
  return method;
}

}  // namespace

nlohmann::json study_job_spec(const StudySpec& study, const json& method, std::int64_t seed,
                              int threads) {
  json job = study.base;
  apply_method(job, method);
  json& run = job["run"];
  run["duration_s"] = study.settle_s + study.reequilibrate_s + study.window_s;
  run["warmup_s"] = study.settle_s + study.reequilibrate_s;
  run["seed"] = seed;
  run["stability_check"] = "monitor";
  if (threads > 0) run["threads"] = threads;
  run["initial_state"] = {{"settle_spec_hash", spec_hash(canonical_job_spec(study_settle_spec(
                                                   study, settle_method(study, method), threads)))},
                          {"perturbation_relative", study.perturbation_relative}};
  json& out = job["outputs"];
  out["field_map"]["enabled"] = false;
  out["snapshot_interval_s"] = study.window_s;
  out["checkpoint_interval_s"] = study.settle_s + study.reequilibrate_s + study.window_s;
  return job;
}

nlohmann::json study_settle_spec(const StudySpec& study, const json& method, int threads) {
  json m = method;
  m.erase("dt_s");  // settled at the base's own step
  json job = study.base;
  apply_method(job, m);
  json& run = job["run"];
  run["duration_s"] = study.settle_s;
  run["warmup_s"] = 0.5 * study.settle_s;
  if (threads > 0) run["threads"] = threads;
  job["outputs"]["field_map"]["enabled"] = false;
  job["outputs"]["snapshot_interval_s"] = study.settle_s;
  job["outputs"]["checkpoint_interval_s"] = study.settle_s;
  job["outputs"]["final_checkpoint"] = true;
  return job;
}

std::vector<StudyJob> study_jobs(const StudySpec& study, int threads) {
  std::vector<const StudyRun*> runs{&study.reference};
  for (const auto& r : study.convergence) runs.push_back(&r);
  for (const auto& r : study.variants) runs.push_back(&r);
  std::vector<StudyJob> jobs;
  std::set<std::string> scenes;
  for (const StudyRun* run : runs) {
    const std::string key = scene_key(study, run->method);
    if (!scenes.insert(key).second) continue;
    StudyJob j;
    j.scene = key;
    j.spec = canonical_job_spec(study_settle_spec(study, run->method, threads));
    j.spec_hash = spec_hash(j.spec);
    jobs.push_back(std::move(j));
  }
  for (const StudyRun* run : runs) {
    const std::size_t seeds = run == &study.reference
                                  ? study.seeds.size()
                                  : static_cast<std::size_t>(study.variant_seeds);
    for (std::size_t k = 0; k < seeds; ++k) {
      StudyJob j;
      j.run = run;
      j.scene = scene_key(study, run->method);
      j.seed = study.seeds[k];
      j.spec = canonical_job_spec(study_job_spec(study, run->method, j.seed, threads));
      j.spec_hash = spec_hash(j.spec);
      jobs.push_back(std::move(j));
    }
  }
  return jobs;
}

}  // namespace magbrush

namespace magbrush {
namespace {

// The leaves (through objects; arrays as a whole) in which `spec` differs from `base`.
void differing_fields(const json& base, const json& spec, const std::string& at,
                      std::set<std::string>& out) {
  if (base.is_object() && spec.is_object()) {
    for (const auto& [key, v] : spec.items()) {
      const std::string p = (json::json_pointer(at.empty() ? "" : at) / key).to_string();
      if (base.contains(key)) {
        differing_fields(base[key], v, p, out);
      } else {
        out.insert(p);
      }
    }
    return;
  }
  if (base != spec) out.insert(at);
}

}  // namespace

nlohmann::json study_sweep_spec(const StudySpec& study, const json& study_spec, int threads) {
  const std::vector<StudyJob> jobs = study_jobs(study, threads);
  std::set<std::string> fields;
  for (const StudyJob& j : jobs) differing_fields(jobs.front().spec, j.spec, "", fields);
  json axes = json::array();
  for (const std::string& p : fields) {
    json values = json::array();
    for (const StudyJob& j : jobs) values.push_back(j.spec.at(json::json_pointer(p)));
    axes.push_back({{"pointer", p}, {"values", values}});
  }
  json inline_spec = study_spec;
  inline_spec["base"] = study.base;
  const std::string description = study_spec.is_object() && study_spec.contains("description") &&
                                          study_spec["description"].is_string()
                                      ? study_spec["description"].get<std::string>()
                                      : "";
  return {
      {"name", "method study of " + study.base_source},
      {"description", description},
      {"mode", "zip"},
      {"base", jobs.front().spec},
      {"axes", axes},
      {"study", {{"spec", inline_spec}, {"threads", threads}, {"base_source", study.base_source}}}};
}

std::shared_ptr<const SweepStudy> sweep_study(const json& field) {
  if (!field.is_object() || !field.contains("spec") || !field.contains("threads") ||
      !field["threads"].is_number_integer() || field["threads"].get<std::int64_t>() < 0 ||
      field["threads"].get<std::int64_t>() > 1024 ||
      (field.contains("base_source") && !field["base_source"].is_string())) {
    invalid("/study",
            "study must be {\"spec\": a study spec with its base inline, \"threads\": 0..1024, "
            "\"base_source\": text}, got " +
                shown(field));
  }
  auto out = std::make_shared<SweepStudy>();
  if (!field["spec"].is_object() || !field["spec"].contains("base") ||
      !field["spec"]["base"].is_object()) {
    invalid("/study/spec/base", "the study spec's base must be inline (a job spec object)");
  }
  try {
    out->study = parse_study_spec(field["spec"], "");
  } catch (const Error& e) {
    if (e.code() != Code::kInvalidInput) throw;
    invalid("/study/spec" + e.where().pointer, e.message());
  }
  out->study.base_source = field.value("base_source", std::string("inline"));
  out->threads = field["threads"].get<int>();
  out->jobs = study_jobs(out->study, out->threads);
  return out;
}

}  // namespace magbrush
