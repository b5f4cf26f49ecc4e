// The home page: the queue at a glance (dashboard.h).
#include <cstdio>

#include "server/http/dashboard_pages.h"
#include "server/http/html.h"

namespace magbrush::http {
namespace {

std::string td_num(const std::string& text) { return "<td class=\"num\">" + text + "</td>"; }

// "1.20 / 3.00 ms" of simulated time, from the heartbeat's detail and the spec's duration.
std::string simulated_text(const JobRecord& j) {
  const nlohmann::json& d = j.progress_detail;
  if (!d.is_object() || !d.contains("simulated_time_s") || !d["simulated_time_s"].is_number())
    return "";
  const double t = d["simulated_time_s"].get<double>();
  char buf[64];
  const nlohmann::json* duration = nullptr;
  if (j.spec.is_object() && j.spec.contains("run") && j.spec["run"].contains("duration_s"))
    duration = &j.spec["run"]["duration_s"];
  if (duration && duration->is_number()) {
    std::snprintf(buf, sizeof buf, "%.3f / %.3f ms", 1e3 * t, 1e3 * duration->get<double>());
  } else {
    std::snprintf(buf, sizeof buf, "%.3f ms", 1e3 * t);
  }
  return buf;
}

std::string steps_per_s_text(const JobRecord& j) {
  const nlohmann::json& d = j.progress_detail;
  if (!d.is_object() || !d.contains("steps_per_s") || !d["steps_per_s"].is_number()) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f", d["steps_per_s"].get<double>());
  return buf;
}

std::string job_link(std::int64_t id) {
  return "<a href=\"/jobs/" + std::to_string(id) + "\">job " + std::to_string(id) + "</a>";
}

std::string sweep_link(std::int64_t id) {
  if (id == 0) return "<span class=\"muted\">none</span>";
  return "<a href=\"/sweeps/" + std::to_string(id) + "\">sweep " + std::to_string(id) + "</a>";
}

// What a finished or waiting job has to say: the error, the cancel, the cache note.
std::string job_note(const JobRecord& j) {
  if (j.state == JobState::kFailed)
    return "<span class=\"error-text\">" + html::escape(j.error_code + ": " + j.error_message) +
           "</span>";
  if (j.state == JobState::kCancelled) return "cancelled";
  if (j.state == JobState::kRunning && j.cancel_requested) return "cancel requested";
  if (j.state == JobState::kQueued) return "waiting for a worker";
  return html::escape(j.cache_note);
}

}  // namespace

PageReply home_page(Queue& q, const httplib::Request&) {
  const double now = now_s();
  const QueueStats stats = q.stats();
  std::string b = "<h1>Queue</h1>\n";
  b += "<p id=\"totals\" data-live>";
  for (int i = 0; i < kJobStateCount; ++i) {
    b += std::string(i ? ", " : "") + "<span class=\"count\">" +
         std::to_string(stats.jobs_by_state[i]) + "</span> " + state_html(JobState(i));
  }
  b += "; " + std::to_string(stats.workers_seen) + " worker" +
       (stats.workers_seen == 1 ? "" : "s") + " alive.</p>\n";

  // Running jobs with their progress.
  b += "<h2>Running jobs</h2>\n<div id=\"running\" data-live>";
  const auto running = q.jobs(0, JobState::kRunning, 200, 0);
  if (running.empty()) {
    b += "<p class=\"muted\">No job is running.</p>";
  } else {
    b += "<table class=\"running\"><thead><tr><th>job</th><th>sweep</th><th>progress</th>"
         "<th>simulated time</th><th>steps/s</th><th>ETA</th><th>phase</th><th>worker</th>"
         "</tr></thead><tbody>";
    for (const JobRecord& j : running) {
      std::string phase;
      if (j.progress_detail.is_object() && j.progress_detail.contains("phase") &&
          j.progress_detail["phase"].is_string())
        phase = j.progress_detail["phase"].get<std::string>();
      b += "<tr data-job=\"" + std::to_string(j.id) + "\"><td>" + job_link(j.id) + "</td><td>" +
           sweep_link(j.sweep_id) + "</td><td>" + html::progress_bar(j.progress) + "</td>" +
           td_num(simulated_text(j)) + td_num(steps_per_s_text(j)) + td_num(job_eta_text(j, now)) +
           "<td>" + html::escape(phase) + "</td><td>" + html::escape(j.lease_owner) + "</td></tr>";
    }
    b += "</tbody></table>";
  }
  b += "</div>\n";

  // Workers.
  b += "<h2>Workers</h2>\n<div id=\"workers\" data-live>";
  const auto workers = q.workers();
  if (workers.empty()) {
    b += "<p class=\"muted\">No worker has been seen in the last two lease lengths.</p>";
  } else {
    b += "<table><thead><tr><th>worker</th><th>current job</th><th>last seen</th>"
         "<th>jobs claimed</th></tr></thead><tbody>";
    for (const WorkerRecord& w : workers) {
      b += "<tr><td>" + html::escape(w.name) + "</td><td>" +
           (w.current_job ? job_link(w.current_job) : std::string("idle")) + "</td>" +
           td_num(html::duration_text(now - w.last_seen_s) + " ago") +
           td_num(std::to_string(w.jobs_claimed)) + "</tr>";
    }
    b += "</tbody></table>";
  }
  b += "</div>\n";

  // Sweeps.
  b += "<h2>Sweeps</h2>\n<div id=\"sweeps\" data-live>";
  const auto sweeps = q.sweeps(200, 0);
  if (sweeps.empty()) {
    b += "<p class=\"muted\">No sweep yet. Submit one with <code>magbrush submit "
         "schemas/examples/small-sweep.json</code>.</p>";
  } else {
    b += "<table class=\"sweeps\"><thead><tr><th>sweep</th><th>name</th><th>jobs</th>";
    for (int i = 0; i < kJobStateCount; ++i)
      b += std::string("<th>") + state_name(JobState(i)) + "</th>";
    b += "<th>progress</th><th>ETA</th></tr></thead><tbody>";
    for (const SweepRecord& s : sweeps) {
      const bool study = s.spec.is_object() && s.spec.contains("study");
      b += "<tr><td>" + sweep_link(s.id) + "</td><td>" + html::escape(s.name) +
           (study ? " (<a href=\"/studies/" + std::to_string(s.id) + "\">method study</a>)"
                  : std::string()) +
           "</td>" + td_num(std::to_string(s.job_count));
      for (int i = 0; i < kJobStateCount; ++i) b += td_num(std::to_string(s.counts[i]));
      const bool open = s.counts[int(JobState::kQueued)] + s.counts[int(JobState::kRunning)] > 0;
      b += "<td>" + html::progress_bar(s.progress) + "</td>" +
           td_num(open ? (s.eta_s ? html::duration_text(*s.eta_s) : "unknown") : "done") + "</tr>";
    }
    b += "</tbody></table>";
  }
  b += "</div>\n";

  // Recent jobs, newest first.
  b += "<h2>Recent jobs</h2>\n<div id=\"recent\" data-live>";
  const std::int64_t total = [&] {
    std::int64_t n = 0;
    for (int i = 0; i < kJobStateCount; ++i) n += stats.jobs_by_state[i];
    return n;
  }();
  const std::int64_t shown = 50;
  const auto recent = q.jobs(0, std::nullopt, shown, std::max<std::int64_t>(0, total - shown));
  if (recent.empty()) {
    b += "<p class=\"muted\">No job yet.</p>";
  } else {
    b += "<table class=\"jobs\"><thead><tr><th>job</th><th>sweep</th><th>state</th>"
         "<th>attempts</th><th>note</th></tr></thead><tbody>";
    for (auto it = recent.rbegin(); it != recent.rend(); ++it) {
      const JobRecord& j = *it;
      b += "<tr data-job=\"" + std::to_string(j.id) + "\"><td>" + job_link(j.id) + "</td><td>" +
           sweep_link(j.sweep_id) + "</td><td>" + state_html(j.state) + "</td>" +
           td_num(std::to_string(j.attempts) + " / " + std::to_string(j.max_attempts)) + "<td>" +
           job_note(j) + "</td></tr>";
    }
    b += "</tbody></table>";
  }
  b += "</div>\n";
  return {200, html::page({"Queue", true}, b)};
}

}  // namespace magbrush::http
