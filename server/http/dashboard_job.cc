// The job page: state, attempts, errors, summary, downloads and the canonical spec
// (dashboard.h).
#include <cstdio>
#include <filesystem>

#include "jobs/json_input.h"
#include "server/http/dashboard_pages.h"
#include "server/http/html.h"
#include "server/http/http_error.h"

namespace magbrush::http {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

std::string time_text(double at_s, double now) {
  if (at_s <= 0) return "";
  return html::duration_text(now - at_s) + " ago";
}

// Why a job has no result (yet), or "" when it has one.
std::string no_result_reason(const JobRecord& j) {
  switch (j.state) {
    case JobState::kQueued:
      return "No result yet: the job is queued, waiting for a worker.";
    case JobState::kRunning:
      return "No result yet: the job is running.";
    case JobState::kFailed:
      return "No result: the job failed (" + j.error_code + ").";
    case JobState::kCancelled:
      return "No result: the job was cancelled before it finished.";
    case JobState::kSucceeded:
      return "";
  }
  return "";
}

// The summary as a table: name = value, the means with their standard errors beside them.
std::string summary_html(const json& summary) {
  std::string b =
      "<table class=\"job-summary\"><thead><tr><th>metric</th><th>value</th>"
      "<th>standard error</th></tr></thead><tbody>";
  for (auto it = summary.begin(); it != summary.end(); ++it) {
    const std::string& name = it.key();
    if (name.size() > 7 && name.compare(name.size() - 7, 7, "_stderr") == 0 &&
        summary.contains(name.substr(0, name.size() - 7) + "_mean"))
      continue;  // shown beside its mean
    std::string err;
    if (name.size() > 5 && name.compare(name.size() - 5, 5, "_mean") == 0) {
      const std::string e = name.substr(0, name.size() - 5) + "_stderr";
      if (summary.contains(e)) err = html::value_text(summary[e]);
    }
    b += "<tr><td>" + html::escape(name) + "</td><td class=\"num\">" +
         html::escape(html::value_text(it.value())) + "</td><td class=\"num\">" +
         html::escape(err) + "</td></tr>";
  }
  return b + "</tbody></table>";
}

}  // namespace

PageReply job_page(Queue& q, const std::string& data_dir, const httplib::Request&,
                   const std::string& id_text) {
  const std::int64_t id = id_or_404(id_text, "job");
  const auto job = q.job(id);
  if (!job) throw HttpError(404, "not_found", "no job " + std::to_string(id));
  const JobRecord& j = *job;
  const double now = now_s();
  const std::string jid = std::to_string(id);
  const bool open = !is_finished(j.state);

  std::string b = "<h1>Job " + jid + "</h1>\n<p>";
  if (j.sweep_id) {
    b += "Job " + std::to_string(j.sweep_index) + " of <a href=\"/sweeps/" +
         std::to_string(j.sweep_id) + "\">sweep " + std::to_string(j.sweep_id) + "</a>";
    std::string params;
    for (auto it = j.params.begin(); it != j.params.end(); ++it)
      params += (params.empty() ? "" : ", ") + it.key() + " = " + html::value_text(it.value());
    if (!params.empty()) b += ": " + html::escape(params);
  } else {
    b += "A job submitted alone";
  }
  b += ". Spec hash <code>" + html::escape(j.spec_hash.substr(0, 16)) + "</code>.</p>\n";

  b += "<div id=\"job-state\" data-live><table class=\"job-state\"><tbody>";
  b += "<tr><th>state</th><td>" + state_html(j.state) +
       (j.cancel_requested && j.state == JobState::kRunning ? " (cancel requested)" : "") +
       "</td></tr>";
  b += "<tr><th>attempts</th><td>" + std::to_string(j.attempts) + " of at most " +
       std::to_string(j.max_attempts) + "</td></tr>";
  if (j.state == JobState::kRunning) {
    b += "<tr><th>progress</th><td>" + html::progress_bar(j.progress) + "</td></tr>";
    const json& d = j.progress_detail;
    if (d.is_object()) {
      char buf[128];
      if (d.contains("simulated_time_s") && d["simulated_time_s"].is_number()) {
        std::snprintf(buf, sizeof buf, "%.3f ms", 1e3 * d["simulated_time_s"].get<double>());
        b += std::string("<tr><th>simulated time</th><td>") + buf + "</td></tr>";
      }
      if (d.contains("steps_per_s") && d["steps_per_s"].is_number()) {
        std::snprintf(buf, sizeof buf, "%.0f", d["steps_per_s"].get<double>());
        b += std::string("<tr><th>steps per second</th><td>") + buf + "</td></tr>";
      }
      if (d.contains("phase") && d["phase"].is_string())
        b += "<tr><th>phase</th><td>" + html::escape(d["phase"].get<std::string>()) + "</td></tr>";
    }
    const std::string eta = job_eta_text(j, now);
    if (!eta.empty()) b += "<tr><th>ETA</th><td>" + eta + "</td></tr>";
    b += "<tr><th>worker</th><td>" + html::escape(j.lease_owner) + "</td></tr>";
  }
  b += "<tr><th>submitted</th><td>" + time_text(j.created_at_s, now) + "</td></tr>";
  if (j.started_at_s > 0)
    b += "<tr><th>started</th><td>" + time_text(j.started_at_s, now) + "</td></tr>";
  if (j.finished_at_s > 0)
    b += "<tr><th>finished</th><td>" + time_text(j.finished_at_s, now) + "</td></tr>";
  if (!j.cache_note.empty())
    b += "<tr><th>cache</th><td>" + html::escape(j.cache_note) + "</td></tr>";
  b += "</tbody></table>";
  if (!j.error_code.empty()) {
    b += "<p class=\"error job-error\"><strong>" + html::escape(j.error_code) +
         "</strong>: " + html::escape(j.error_message) + "</p>";
  }
  if (j.summary.is_object() && j.summary.contains("stability_warning") &&
      j.summary["stability_warning"].is_string()) {
    b += "<p class=\"error\">Warning: " +
         html::escape(j.summary["stability_warning"].get<std::string>()) + "</p>";
  }
  const std::string why = no_result_reason(j);
  if (!why.empty()) b += "<p class=\"note\">" + html::escape(why) + "</p>";
  b += "</div>\n";

  if (j.state == JobState::kSucceeded) {
    b += "<h2>Summary</h2>\n";
    b += j.summary.is_object() ? summary_html(j.summary)
                               : "<p class=\"note\">The job succeeded but stored no summary.</p>";
    b += "\n<h2>Downloads</h2>\n<ul>";
    const bool file = !j.result_path.empty() && fs::exists(fs::path(data_dir) / j.result_path);
    if (file) {
      b += "<li><a href=\"/api/v1/jobs/" + jid + "/result\" download=\"job-" + jid +
           ".h5\">the HDF5 result</a> (docs/results.md)</li>";
    } else {
      b += "<li class=\"note\">The result file of this job is missing from the server's data "
           "directory.</li>";
    }
    b += "</ul>\n";
  }
  b += "<h2>Spec</h2>\n<details open><summary>canonical, with every default</summary><pre>" +
       html::escape(dump_json(j.spec, 2)) + "</pre></details>\n";
  return {200, html::page({"Job " + jid, open}, b)};
}

}  // namespace magbrush::http
