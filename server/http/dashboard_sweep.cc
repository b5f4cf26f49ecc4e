// The sweep page: state, the summary table, the paper's charts and a chart picked by the
// user (dashboard.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

#include "jobs/json_input.h"
#include "server/http/dashboard_chart.h"
#include "server/http/dashboard_pages.h"
#include "server/http/html.h"
#include "server/http/http_error.h"
#include "server/http/sweep_charts.h"

namespace magbrush::http {
namespace {

using json = nlohmann::json;

constexpr const char* kNip = "carriers_in_nip_mean";

std::string figure(const std::string& id, const Chart& c, const std::string& caption) {
  return "<figure id=\"" + id + "\" class=\"chart-figure\">" + chart_svg(c) + "<figcaption>" +
         caption + "</figcaption></figure>\n";
}

// The query string of this page with `key` set to `value` (others kept), escaped for href.
std::string with_param(const httplib::Request& req, const std::string& key,
                       const std::string& value, const std::string& key2 = "",
                       const std::string& value2 = "") {
  std::map<std::string, std::string> params;
  for (const auto& [k, v] : req.params) params[k] = v;
  params[key] = value;
  if (!key2.empty()) params[key2] = value2;
  std::string q;
  for (const auto& [k, v] : params)
    q += (q.empty() ? "?" : "&") + html::url_encode(k) + "=" + html::url_encode(v);
  return html::escape(q);
}

// The summary table, sorted by ?sort= (a column) and ?order= (asc, desc). A bad name or
// order is reported in `problems` and the table is left in job order.
std::string summary_table_html(const SweepTable& s, const httplib::Request& req,
                               std::vector<std::string>& problems) {
  std::vector<const std::vector<json>*> rows;
  for (const auto& r : s.table.rows) rows.push_back(&r);
  std::string sort = req.has_param("sort") ? req.get_param_value("sort") : "";
  const std::string order = req.has_param("order") ? req.get_param_value("order") : "asc";
  if (order != "asc" && order != "desc") {
    problems.push_back("order must be asc or desc, got \"" + printable(order, 40) + "\"");
  } else if (!sort.empty() && s.column(sort) < 0) {
    problems.push_back("cannot sort by \"" + printable(sort, 80) +
                       "\": the summary table has no such column; its columns are " +
                       list_text(s.table.columns));
    sort.clear();
  } else if (!sort.empty()) {
    const int c = s.column(sort);
    std::stable_sort(rows.begin(), rows.end(), [c, &order](const auto* a, const auto* b) {
      return order == "desc" ? (*b)[c] < (*a)[c] : (*a)[c] < (*b)[c];
    });
  }
  std::string b = "<div class=\"scroll\"><table class=\"summary\"><thead><tr>";
  for (const auto& name : s.table.columns) {
    const bool here = name == sort;
    const std::string next = here && order == "asc" ? "desc" : "asc";
    b += "<th" +
         std::string(here ? " aria-sort=\"" +
                                std::string(order == "asc" ? "ascending" : "descending") + "\""
                          : "") +
         "><a href=\"" + with_param(req, "sort", name, "order", next) + "#summary\">" +
         html::escape(name) + (here ? (order == "asc" ? " &#9650;" : " &#9660;") : "") +
         "</a></th>";
  }
  b += "</tr></thead><tbody>";
  for (const auto* r : rows) {
    b += "<tr>";
    for (std::size_t c = 0; c < r->size(); ++c) {
      const json& v = (*r)[c];
      if (c == 0 && v.is_number_integer()) {
        b += "<td class=\"num\"><a href=\"/jobs/" + std::to_string(v.get<std::int64_t>()) + "\">" +
             std::to_string(v.get<std::int64_t>()) + "</a></td>";
      } else {
        b += std::string(v.is_number() ? "<td class=\"num\">" : "<td>") +
             html::escape(html::value_text(v)) + "</td>";
      }
    }
    b += "</tr>";
  }
  b += "</tbody></table></div>";
  return b;
}

// The charts of the paper that this sweep's axes allow (sweep_charts.h), with their captions.
std::string paper_charts(const SweepTable& s) {
  std::string b;
  for (const PaperFigure& f : paper_figures(s)) {
    std::string caption = html::escape(f.caption);
    for (auto at = caption.find("R^2"); at != std::string::npos; at = caption.find("R^2", at))
      caption.replace(at, 3, "R<sup>2</sup>");
    b += figure(f.id, f.chart, caption);
  }
  return b;
}

std::string select_html(const char* name, const char* label,
                        const std::vector<std::string>& options, const std::string& chosen) {
  std::string b = std::string("<label>") + label + " <select name=\"" + name + "\">";
  for (const auto& o : options)
    b += "<option" + std::string(o == chosen ? " selected" : "") + " value=\"" + html::escape(o) +
         "\">" + html::escape(o) + "</option>";
  return b + "</select></label> ";
}

}  // namespace

PageReply sweep_page(Queue& q, const httplib::Request& req, const std::string& id_text) {
  const std::int64_t id = id_or_404(id_text, "sweep");
  const auto sweep = q.sweep(id);
  if (!sweep) throw HttpError(404, "not_found", "no sweep " + std::to_string(id));
  const double now = now_s();
  const SweepRecord& sw = *sweep;
  const bool open = sw.counts[int(JobState::kQueued)] + sw.counts[int(JobState::kRunning)] > 0;
  std::vector<std::string> problems;
  int status = 200;

  const SweepTable s = sweep_table(q.summary_table(id), sw.axes);

  const std::string sid = std::to_string(id);
  std::string b = "<h1>Sweep " + sid + ": " + html::escape(sw.name) + "</h1>\n";
  if (!sw.description.empty()) b += "<p>" + html::escape(sw.description) + "</p>\n";
  b += "<p class=\"muted\">" + html::escape(sw.mode) + " sweep over " +
       html::escape(list_text(sw.axes)) + "; " + std::to_string(sw.job_count) + " jobs.</p>\n";
  if (sw.spec.is_object() && sw.spec.contains("study")) {
    b += "<p>A method study: its chart, table and recommendation on <a href=\"/studies/" + sid +
         "\">study " + sid + "</a>.</p>\n";
  }

  // State: counts, progress, jobs.
  b += "<div id=\"sweep-state\" data-live><p>";
  for (int i = 0; i < kJobStateCount; ++i)
    b += std::string(i ? ", " : "") + std::to_string(sw.counts[i]) + " " + state_html(JobState(i));
  b += "</p><p>" + html::progress_bar(sw.progress) + " " +
       (open ? "ETA " + (sw.eta_s ? html::duration_text(*sw.eta_s) : std::string("unknown"))
             : std::string("finished")) +
       "</p>";
  b += "<details" + std::string(open || sw.counts[int(JobState::kFailed)] ? " open" : "") +
       "><summary>Jobs</summary><table class=\"jobs\"><thead><tr><th>job</th><th>parameters</th>"
       "<th>state</th><th>progress</th><th>note</th></tr></thead><tbody>";
  for (const JobRecord& j : q.jobs(id, std::nullopt, 10000, 0)) {
    std::string params;
    for (auto it = j.params.begin(); it != j.params.end(); ++it)
      params += (params.empty() ? "" : ", ") + last_token(it.key()) + " = " +
                html::value_text(it.value());
    std::string note;
    if (j.state == JobState::kFailed) note = j.error_code + ": " + j.error_message;
    if (j.state == JobState::kQueued) note = "waiting for a worker";
    if (j.state == JobState::kRunning) note = "ETA " + job_eta_text(j, now);
    b += "<tr data-job=\"" + std::to_string(j.id) + "\"><td><a href=\"/jobs/" +
         std::to_string(j.id) + "\">" + std::to_string(j.id) + "</a></td><td>" +
         html::escape(params) + "</td><td>" + state_html(j.state) + "</td><td>" +
         (j.state == JobState::kRunning ? html::progress_bar(j.progress) : "") + "</td><td" +
         (j.state == JobState::kFailed ? " class=\"error-text\"" : "") + ">" + html::escape(note) +
         "</td></tr>";
  }
  b += "</tbody></table></details></div>\n";

  // The summary table.
  b += "<h2 id=\"summary\">Summary table</h2>\n<p><a href=\"/api/v1/summary?sweep=" + sid +
       "&amp;format=csv\" download=\"sweep-" + sid +
       "-summary.csv\">CSV</a> | <a href=\"/api/v1/summary?sweep=" + sid +
       "&amp;format=json\">JSON</a></p>\n<div id=\"summary-table\" data-live>";
  if (s.table.rows.empty()) {
    if (req.has_param("sort") && s.column(req.get_param_value("sort")) < 0)
      problems.push_back("cannot sort by \"" + printable(req.get_param_value("sort"), 80) +
                         "\": the summary table has no such column");
    b += "<p class=\"note\">No results yet: a row appears here for every job that succeeds (" +
         std::to_string(sw.counts[int(JobState::kQueued)]) + " queued, " +
         std::to_string(sw.counts[int(JobState::kRunning)]) + " running, " +
         std::to_string(sw.counts[int(JobState::kFailed)]) + " failed, " +
         std::to_string(sw.counts[int(JobState::kCancelled)]) + " cancelled).</p>";
  } else {
    b += summary_table_html(s, req, problems);
  }
  b += "</div>\n";

  // The charts.
  b += "<h2>Charts</h2>\n<div id=\"charts\" class=\"charts\" data-live>";
  if (s.table.rows.empty()) {
    b += "<p class=\"note\">The charts need at least one succeeded job.</p>";
  } else {
    const std::string paper = paper_charts(s);
    b += paper.empty() ? "<p class=\"note\">This sweep varies none of the paper's parameters "
                         "(counter magnet angle, coercivity ratio, installed); pick a chart "
                         "below.</p>"
                       : paper;
  }
  b += "</div>\n";

  // Any parameter against any metric.
  b += "<h2 id=\"pick\">Any parameter against any metric</h2>\n";
  std::string x = s.axes.empty() ? "" : s.axes.front();
  std::string y = contains(s.metrics, kNip) ? kNip : (s.metrics.empty() ? "" : s.metrics.front());
  std::string pick_error;
  // ?x= or ?y= when it names one of `names`, else the message for pick_error.
  const auto pick = [&](const char* key, const std::vector<std::string>& names, const char* what,
                        const char* plural, std::string& chosen) {
    if (!req.has_param(key) || !pick_error.empty()) return;
    const std::string want = req.get_param_value(key);
    if (contains(names, want)) {
      chosen = want;
      return;
    }
    pick_error = std::string("no ") + what + " \"" + printable(want, 120) + "\" in this sweep" +
                 (names.empty() ? std::string(" (it has no results yet)")
                                : std::string("; its ") + plural + " are " + list_text(names));
  };
  pick("x", s.axes, "swept parameter", "parameters", x);
  pick("y", s.metrics, "summary metric", "metrics", y);
  if (!pick_error.empty()) problems.push_back(pick_error);
  if (!s.axes.empty() && !s.metrics.empty()) {
    b += "<form class=\"pick\" method=\"get\" action=\"/sweeps/" + sid + "#pick\">" +
         select_html("x", "parameter", s.axes, x) + select_html("y", "metric", s.metrics, y) +
         "<button type=\"submit\">draw</button></form>\n";
  }
  b += "<div id=\"picked\" class=\"charts\" data-live>";
  if (!pick_error.empty()) {
    b += "<p class=\"error\">" + html::escape(pick_error) + "</p>";
  } else if (!s.axes.empty() && !s.metrics.empty()) {
    b += figure("fig-picked", sweep_chart(s, x, y, last_token(y) + " against " + last_token(x)),
                html::escape(y) + " against " + html::escape(x) +
                    "; one series per value of the other varying parameters.");
  } else {
    b += "<p class=\"note\">Nothing to draw yet.</p>";
  }
  b += "</div>\n";

  b += "<h2>Spec</h2>\n<details><summary>the sweep spec as submitted</summary><pre>" +
       html::escape(dump_json(sw.spec, 2)) + "</pre></details>\n";

  std::string head;
  if (!problems.empty()) {
    status = 400;
    for (const auto& p : problems) head += "<p class=\"error\">" + html::escape(p) + "</p>\n";
  }
  return {status, html::page({"Sweep " + sid + ": " + sw.name, open}, head + b)};
}

}  // namespace magbrush::http
