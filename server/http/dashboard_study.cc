// The study page (dashboard.h): a sweep submitted by `magbrush study --submit`, analysed by
// the server from its finished jobs with the same code as the local study
// (study_outputs.h): the chart (study.svg), the table, the recommendation, and the CSV files;
// a partial analysis while it runs (the variants whose jobs have finished), once the
// reference's seeds have.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>

#include "jobs/json_input.h"
#include "jobs/study_spec.h"
#include "server/http/dashboard_pages.h"
#include "server/http/html.h"
#include "server/http/http_error.h"
#include "server/http/study_outputs.h"

namespace magbrush::http {
namespace {

using json = nlohmann::json;

struct StudyState {
  SweepRecord sweep;
  std::shared_ptr<const SweepStudy> study;
  std::vector<JobRecord> jobs;  // by sweep index
  StudyOutputs outputs;
};

StudyState analyse_study(Queue& q, const std::string& data_dir, const std::string& id_text) {
  const std::int64_t id = id_or_404(id_text, "study");
  const auto sweep = q.sweep(id);
  if (!sweep) throw HttpError(404, "not_found", "no study: there is no sweep " + id_text);
  if (!sweep->spec.is_object() || !sweep->spec.contains("study")) {
    throw HttpError(404, "not_found",
                    "sweep " + id_text +
                        " is not a method study (those are submitted with magbrush study "
                        "--submit)");
  }
  StudyState st;
  st.sweep = *sweep;
  st.study = sweep_study(sweep->spec["study"]);
  const std::size_t n = st.study->jobs.size();
  std::vector<JobRecord> jobs = q.jobs(id, std::nullopt, static_cast<std::int64_t>(n) + 1, 0);
  st.jobs.resize(n);
  for (JobRecord& j : jobs) {
    if (j.sweep_index >= 0 && static_cast<std::size_t>(j.sweep_index) < n) {
      st.jobs[static_cast<std::size_t>(j.sweep_index)] = std::move(j);
    }
  }
  std::vector<StudyJobOutcome> outcomes(n);
  double first = 0, last = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const JobRecord& j = st.jobs[k];
    StudyJobOutcome& o = outcomes[k];
    o.state = state_name(j.state);
    if (j.started_at_s > 0 && j.finished_at_s > j.started_at_s) {
      o.wall_s = j.finished_at_s - j.started_at_s;
    }
    // The span of the runs this sweep ran; a cache hit ran nothing now (it is created
    // finished), and its run's wall time is that of the job it reuses (as --collect).
    if (j.started_at_s > 0) {
      first = first == 0 ? j.started_at_s : std::min(first, j.started_at_s);
      last = std::max(last, j.finished_at_s);
    }
    if (j.cache_source_job > 0) {
      // The job that ran (a hit names it; an older database may chain hits).
      std::optional<JobRecord> run = q.job(j.cache_source_job);
      for (int hop = 0; hop < 16 && run && run->cache_source_job > 0; ++hop) {
        run = q.job(run->cache_source_job);
      }
      if (run && run->started_at_s > 0 && run->finished_at_s > run->started_at_s) {
        o.wall_s = run->finished_at_s - run->started_at_s;
      }
    }
    if (j.state == JobState::kSucceeded) {
      o.summary = j.summary;
      o.result_path = (std::filesystem::path(data_dir) / j.result_path).string();
    } else {
      o.error_code = j.error_code;
      o.error_text = j.error_message;
    }
  }
  st.outputs =
      study_outputs(st.study->study, st.study->jobs, outcomes, last > first ? last - first : 0.0);
  return st;
}

std::string number_cell(const json& v, int digits) {
  if (!v.is_number()) return "<td></td>";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v.get<double>());
  return std::string("<td class=\"num\">") + buf + "</td>";
}

}  // namespace

PageReply study_page(Queue& q, const std::string& data_dir, const std::string& id_text) {
  const StudyState st = analyse_study(q, data_dir, id_text);
  const SweepRecord& sw = st.sweep;
  const std::string sid = std::to_string(sw.id);
  const bool open = sw.counts[int(JobState::kQueued)] + sw.counts[int(JobState::kRunning)] > 0;
  const StudySpec& s = st.study->study;
  std::string b = "<h1>Study " + sid + ": " + html::escape(sw.name) + "</h1>\n";
  if (!sw.description.empty()) b += "<p>" + html::escape(sw.description) + "</p>\n";
  b += "<p class=\"muted\">" + std::to_string(sw.job_count) + " jobs: " +
       std::to_string(st.study->jobs.size() - s.seeds.size() -
                      (s.convergence.size() + s.variants.size()) *
                          static_cast<std::size_t>(s.variant_seeds)) +
       " settle, " + std::to_string(s.seeds.size()) + " reference seeds, " +
       std::to_string(s.convergence.size()) + " convergence check" +
       (s.convergence.size() == 1 ? "" : "s") + ", " + std::to_string(s.variants.size()) +
       " variant" + (s.variants.size() == 1 ? "" : "s") +
       "; the jobs and the summary table on <a " + "href=\"/sweeps/" + sid + "\">sweep " + sid +
       "</a>.</p>\n";

  b += "<div id=\"study-state\" data-live><p>";
  for (int i = 0; i < kJobStateCount; ++i)
    b += std::string(i ? ", " : "") + std::to_string(sw.counts[i]) + " " + state_html(JobState(i));
  b += "</p><p>" + html::progress_bar(sw.progress) + " " +
       (open ? std::string("running: the chart and table show the finished runs")
             : std::string("finished")) +
       "</p></div>\n";

  b += "<h2>Error against cost</h2>\n<div id=\"study-chart\" data-live>";
  if (!st.outputs.analysed) {
    b += "<p class=\"note\">No chart yet: " + html::escape(st.outputs.why_not) + ".</p>";
  } else {
    b += "<figure id=\"fig-study\" class=\"chart-figure\"><img src=\"/studies/" + sid +
         "/study.svg?done=" + std::to_string(sw.counts[int(JobState::kSucceeded)]) + "-" +
         std::to_string(sw.counts[int(JobState::kFailed)]) +
         "\" alt=\"error against cost of the study's runs\" width=\"900\" height=\"560\">"
         "<figcaption>The largest deviation from the reference over the metrics against wall "
         "seconds per simulated millisecond; the Pareto front; failed runs on the top edge (as "
         "study.svg of <code>magbrush study</code>).</figcaption></figure>"
         "<p><a href=\"/studies/" +
         sid + "/study.csv\" download=\"study-" + sid +
         ".csv\">study.csv</a> | <a href=\"/studies/" + sid + "/noise.csv\" download=\"noise-" +
         sid + ".csv\">noise.csv</a> | <a href=\"/studies/" + sid +
         "/report.md\" download=\"report-" + sid + ".md\">report.md</a></p>";
  }
  b += "</div>\n";

  b += "<h2>Runs</h2>\n<div id=\"study-table\" data-live>";
  if (st.outputs.analysed) {
    b += "<table class=\"study\"><thead><tr><th>run</th><th>kind</th><th>changes</th>"
         "<th>outcome</th><th>dt (s)</th><th>wall s per simulated ms</th>"
         "<th>max |deviation| (%)</th><th>on the front</th><th>recommended</th></tr></thead>"
         "<tbody>";
    for (const json& r : st.outputs.rows) {
      const bool failed = r["outcome"] == "failed";
      b += "<tr><td>" + html::escape(r["name"].get<std::string>()) + "</td><td>" +
           html::escape(r["kind"].get<std::string>()) + "</td><td>" +
           html::escape(r["changes"].get<std::string>()) + "</td><td" +
           (failed ? " class=\"error-text\"" : "") + ">" +
           html::escape(failed ? "failed: " + r.value("failure", std::string()) : "ok") + "</td>" +
           number_cell(r["dt_s"], 3) + number_cell(r["wall_s_per_simulated_ms"], 3) +
           number_cell(r["max_abs_deviation_percent"], 3) + "<td>" +
           (r["on_front"].get<bool>() ? "yes" : "") + "</td><td>" +
           (r["recommended"].get<bool>() ? "yes" : "") + "</td></tr>";
    }
    b += "</tbody></table>";
    if (!st.outputs.recommendation.empty()) {
      std::string text = st.outputs.recommendation;  // Markdown of report.md: no emphasis here
      for (auto at = text.find("**"); at != std::string::npos; at = text.find("**", at)) {
        text.erase(at, 2);
      }
      b += "<p id=\"recommendation\">" + html::escape(text) + "</p>";
    }
  } else {
    b += "<p class=\"note\">The table appears when the reference's seeds have finished.</p>";
  }
  b += "</div>\n";
  return {200, html::page({"Study " + sid + ": " + sw.name, open}, b)};
}

void study_file(Queue& q, const std::string& data_dir, const std::string& id_text,
                const std::string& name, httplib::Response& res) {
  const StudyState st = analyse_study(q, data_dir, id_text);
  if (!st.outputs.analysed) {
    throw HttpError(409, "not_ready", "the study cannot be analysed yet: " + st.outputs.why_not);
  }
  res.status = 200;
  res.set_header("Cache-Control", "no-store");
  if (name == "study.svg") {
    res.set_content(st.outputs.svg, "image/svg+xml");
  } else if (name == "study.csv") {
    res.set_content(st.outputs.study_csv, "text/csv; header=present");
  } else if (name == "noise.csv") {
    res.set_content(st.outputs.noise_csv, "text/csv; header=present");
  } else {
    res.set_content(st.outputs.report_md, "text/markdown; charset=utf-8");
  }
}

}  // namespace magbrush::http
