#include "server/http/study_outputs.h"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/error.h"
#include "io/hdf5_file.h"
#include "server/http/study_report.h"

namespace magbrush {
namespace {

using nlohmann::json;

bool finished(const std::string& state) {
  return state == "succeeded" || state == "failed" || state == "cancelled";
}

// Error::what() is "code[ at POINTER][ in MODEL][ at step N][ (particle P)]: message"
// (core/error.cc); another text (a service failure such as an expired lease) is the message
// of `code`.
void parse_error_text(const std::string& code, const std::string& text, StudyRunResult& r) {
  static const std::regex prefix(
      R"(^([a-z_]+)(?: at (/[^ ]*))?(?: in (.+?))?(?: at step (-?[0-9]+))?(?: \(particle [0-9]+\))?$)");
  const auto colon = text.find(": ");
  std::smatch m;
  const std::string head = colon == std::string::npos ? "" : text.substr(0, colon);
  if (colon != std::string::npos && std::regex_match(head, m, prefix)) {
    r.error_code = m[1];
    r.error_check = m[3];
    r.error_step = m[4].matched ? std::stoll(m[4]) : -1;
    r.error_message = text.substr(colon + 2);
  } else {
    r.error_code = code.empty() ? "failed" : code;
    r.error_message = text;
  }
}

StudyRunResult run_result(const StudySpec& s, const StudyJob& job, const StudyJobOutcome& o) {
  StudyRunResult r;
  r.seed = job.seed;
  r.threads = job.spec["run"]["threads"].get<int>();
  r.dt_s = job.spec["run"]["dt_s"].get<double>();
  r.simulated_s = s.reequilibrate_s + s.window_s;
  r.result_path = o.result_path;
  r.wall_s = o.wall_s;
  if (o.state == "succeeded") {
    r.ok = true;
    r.summary = o.summary;
    const H5File f = H5File::open_read_only(o.result_path);
    r.statistics = read_statistics_series(f);
  } else {
    r.ok = false;
    parse_error_text(o.state == "cancelled" ? "cancelled" : o.error_code, o.error_text, r);
    if (r.error_step >= 0) r.simulated_s = static_cast<double>(r.error_step) * r.dt_s - s.settle_s;
  }
  return r;
}

std::string svg_text(const StudyResults& res) {
  static std::atomic<int> counter{0};
  const std::filesystem::path tmp =
      std::filesystem::temp_directory_path() /
      ("magbrush-study-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + ".svg");
  write_study_chart(res, tmp.string());
  std::ifstream in(tmp, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  in.close();
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  return text.str();
}

json row_json(const StudyEntry& e, const StudyResults& res) {
  const bool ref = &e == &res.reference;
  json row = {{"name", e.run->name},
              {"kind", e.run->kind},
              {"changes", ref ? "" : method_text(e.run->changes)},
              {"seeds", e.seeds.size()},
              {"outcome", e.ok ? "ok" : "failed"},
              {"dt_s", e.seeds.front().dt_s},
              {"threads", e.threads},
              {"wall_s_per_simulated_ms", e.wall_s_per_simulated_ms},
              {"max_abs_deviation_percent", e.ok ? json(e.max_deviation_percent) : json()},
              {"on_front", e.on_front},
              {"recommended", &e == res.recommended}};
  if (e.failure) {
    row["failure"] =
        e.failure->error_code +
        (e.failure->error_check.empty() ? "" : " in " + e.failure->error_check) +
        (e.failure->error_step >= 0 ? " at step " + std::to_string(e.failure->error_step) : "") +
        ": " + e.failure->error_message;
  }
  return row;
}

}  // namespace

StudyOutputs study_outputs(const StudySpec& s, const std::vector<StudyJob>& jobs,
                           const std::vector<StudyJobOutcome>& outcomes, double study_wall_s,
                           const std::string& png_path) {
  if (jobs.size() != outcomes.size()) {
    throw Error(Code::kInternal, "the study has " + std::to_string(jobs.size()) + " jobs, " +
                                     std::to_string(outcomes.size()) + " outcomes");
  }
  StudyOutputs out;
  out.complete = true;
  for (const StudyJobOutcome& o : outcomes) out.complete = out.complete && finished(o.state);

  StudyResults results;
  results.study = &s;
  results.wall_s = study_wall_s;
  // The entries in study order; an entry whose jobs have not all finished is left out.
  std::vector<StudyEntry> entries;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    if (!jobs[k].run) continue;
    if (entries.empty() || entries.back().run != jobs[k].run) {
      StudyEntry e;
      e.run = jobs[k].run;
      entries.push_back(std::move(e));
    }
    entries.back().seeds.push_back(StudyRunResult{});
    entries.back().seeds.back().seed = -1;  // marks an unfinished job until filled
    if (finished(outcomes[k].state)) {
      entries.back().seeds.back() = run_result(s, jobs[k], outcomes[k]);
    }
  }
  for (StudyEntry& e : entries) {
    bool all = true;
    for (const StudyRunResult& r : e.seeds) all = all && r.seed != -1;
    if (e.run == &s.reference) {
      if (!all) {
        out.why_not = "the reference's seeds have not all finished";
        return out;
      }
      for (const StudyRunResult& r : e.seeds) {
        if (!r.ok) {
          out.why_not = "the reference failed with seed " + std::to_string(r.seed) + " (" +
                        r.error_code + (r.error_check.empty() ? "" : " in " + r.error_check) +
                        (r.error_step >= 0 ? " at step " + std::to_string(r.error_step) : "") +
                        "): " + r.error_message + "; choose a reference that runs";
          return out;
        }
      }
      results.reference = std::move(e);
    } else if (all) {
      (e.run->kind == "convergence" ? results.convergence : results.variants)
          .push_back(std::move(e));
    }
  }
  analyse(results);
  out.analysed = true;
  out.study_csv = study_csv_text(results);
  out.noise_csv = noise_csv_text(results);
  out.report_md = study_report_text(results);
  out.svg = svg_text(results);
  if (!png_path.empty()) write_study_chart(results, png_path);
  out.rows.push_back(row_json(results.reference, results));
  for (const StudyEntry& e : results.convergence) out.rows.push_back(row_json(e, results));
  for (const StudyEntry& e : results.variants) out.rows.push_back(row_json(e, results));
  out.recommendation = results.recommendation;
  return out;
}

}  // namespace magbrush
