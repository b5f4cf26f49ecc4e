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

namespace magbrush::http {
namespace {

using json = nlohmann::json;

constexpr const char* kAnglePointer = "/magnets/counter_magnet/angle_deg";
constexpr const char* kCoercivityPointer = "/magnets/counter_magnet/coercivity_ratio";
constexpr const char* kInstalledPointer = "/magnets/counter_magnet/installed";
constexpr const char* kNip = "carriers_in_nip_mean";
constexpr const char* kShear = "shear_per_contact_uN_mean";

// The summary table with its columns sorted into the sweep's axes and the metrics.
struct Summary {
  SummaryTable table;
  std::vector<std::string> axes;     // swept pointers that are columns, in the sweep's order
  std::vector<std::string> metrics;  // the other columns but job_id
  int column(const std::string& name) const {
    for (std::size_t c = 0; c < table.columns.size(); ++c)
      if (table.columns[c] == name) return int(c);
    return -1;
  }
};

std::string last_token(const std::string& pointer) {
  const auto at = pointer.rfind('/');
  return at == std::string::npos ? pointer : pointer.substr(at + 1);
}

std::string list_text(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

// "angle_deg = 5"; the installed flag (0 / 1 in the summary table) as without / with.
std::string axis_value_text(const std::string& pointer, const json& v) {
  if (pointer == kInstalledPointer && (v.is_boolean() || v.is_number()))
    return (v.is_boolean() ? v.get<bool>() : v.get<double>() != 0) ? "with counter magnet"
                                                                   : "without counter magnet";
  return last_token(pointer) + " = " + html::value_text(v);
}

// The chart of metric `y` against axis `x`: one series per combination of the other axes
// that vary, error bars from the metric's _stderr column, named x ticks for an axis whose
// values are not all numbers (the counter magnet's installed flag: without / with).
Chart sweep_chart(const Summary& s, const std::string& x, const std::string& y,
                  const std::string& title) {
  Chart c;
  c.title = title;
  c.x_label = x;
  c.y_label = y;
  const int xc = s.column(x), yc = s.column(y), job = s.column("job_id");
  std::string err_name;
  if (y.size() > 5 && y.compare(y.size() - 5, 5, "_mean") == 0)
    err_name = y.substr(0, y.size() - 5) + "_stderr";
  const int ec = err_name.empty() ? -1 : s.column(err_name);
  const auto& rows = s.table.rows;
  // The x axis: numeric, or named values in order.
  const bool numeric = std::all_of(rows.begin(), rows.end(), [xc](const auto& r) {
    return r[xc].is_number() || r[xc].is_null();
  });
  std::map<std::string, double> named;
  if (x == kInstalledPointer) {  // stored as 0 / 1 in the summary table
    c.x_names = {{0.0, "without counter magnet"}, {1.0, "with counter magnet"}};
  }
  if (!numeric) {
    c.x_names.clear();
    std::vector<json> values;
    for (const auto& r : rows)
      if (std::find(values.begin(), values.end(), r[xc]) == values.end()) values.push_back(r[xc]);
    std::sort(values.begin(), values.end());
    for (const json& v : values) {
      const double at = double(named.size());
      named[dump_json(v)] = at;
      std::string name = html::value_text(v);
      if (x == kInstalledPointer && v.is_boolean())
        name = v.get<bool>() ? "with counter magnet" : "without counter magnet";
      c.x_names.emplace_back(at, name);
    }
  }
  // The other axes that vary split the points into series.
  std::vector<int> split;
  for (const auto& a : s.axes) {
    const int ac = s.column(a);
    if (ac == xc) continue;
    const bool varies = std::any_of(rows.begin(), rows.end(),
                                    [&](const auto& r) { return r[ac] != rows.front()[ac]; });
    if (varies) split.push_back(ac);
  }
  std::map<std::string, ChartSeries> series;
  for (const auto& r : rows) {
    if (!r[yc].is_number() || r[xc].is_null()) continue;
    std::string label;
    for (int ac : split)
      label += (label.empty() ? "" : ", ") + axis_value_text(s.table.columns[ac], r[ac]);
    ChartPoint p;
    p.x = numeric ? r[xc].get<double>() : named[dump_json(r[xc])];
    p.y = r[yc].get<double>();
    p.y_err = ec >= 0 && r[ec].is_number() ? std::abs(r[ec].get<double>()) : 0.0;
    p.job_id = r[job].is_number_integer() ? r[job].get<std::int64_t>() : 0;
    ChartSeries& out = series[label];
    out.label = label;
    out.points.push_back(p);
  }
  for (auto& [label, one] : series) c.series.push_back(std::move(one));
  return c;
}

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

bool contains(const std::vector<std::string>& v, const std::string& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// The summary table, sorted by ?sort= (a column) and ?order= (asc, desc). A bad name or
// order is reported in `problems` and the table is left in job order.
std::string summary_table_html(const Summary& s, const httplib::Request& req,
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

// The charts of the paper that this sweep's axes allow.
std::string paper_charts(const Summary& s) {
  std::string b;
  const bool nip = contains(s.metrics, kNip), shear = contains(s.metrics, kShear);
  if (contains(s.axes, kAnglePointer)) {
    if (nip)
      b += figure("fig-nip-angle",
                  sweep_chart(s, kAnglePointer, kNip, "Carriers in the nip against angle"),
                  "Mean carriers in the nip against the counter magnet's installation angle "
                  "theta_c (Mio et al. 2008, Fig. 10); bars: standard errors of the mean.");
    if (shear)
      b += figure("fig-shear-angle",
                  sweep_chart(s, kAnglePointer, kShear, "Shear per contact against angle"),
                  "Mean shear force per brush contact on the development roll against theta_c "
                  "(Fig. 11); bars: standard errors.");
  }
  if (contains(s.axes, kCoercivityPointer) && shear) {
    Chart c = sweep_chart(s, kCoercivityPointer, kShear, "Shear per contact against coercivity");
    std::vector<ChartPoint> all;
    for (const auto& series : c.series)
      all.insert(all.end(), series.points.begin(), series.points.end());
    c.fit = fit_line(all);
    std::string caption =
        "Shear per contact against the coercivity ratio of the counter magnet (Fig. 14), with "
        "the least-squares line";
    if (c.fit) {
      char text[160];
      std::snprintf(text, sizeof text,
                    ": slope %.4g uN per unit ratio, intercept %.4g uN, R<sup>2</sup> = %.3f "
                    "(%zu points).",
                    c.fit->slope, c.fit->intercept, c.fit->r2, c.fit->n);
      caption += text;
    } else {
      caption += " (needs two points at different ratios).";
    }
    b += figure("fig-shear-coercivity", c, caption);
  }
  if (contains(s.axes, kInstalledPointer)) {
    if (nip)
      b += figure("table1-nip",
                  sweep_chart(s, kInstalledPointer, kNip, "Carriers in the nip, without / with"),
                  "Carriers in the nip without and with the counter magnet (Table I).");
    if (shear)
      b += figure("table1-shear",
                  sweep_chart(s, kInstalledPointer, kShear, "Shear per contact, without / with"),
                  "Shear per contact without and with the counter magnet (Table I).");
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

  Summary s;
  s.table = q.summary_table(id);
  for (const auto& a : sw.axes)
    if (s.column(a) >= 0) s.axes.push_back(a);
  for (const auto& c : s.table.columns)
    if (c != "job_id" && !contains(s.axes, c)) s.metrics.push_back(c);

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
