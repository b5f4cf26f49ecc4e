// The job page: state, attempts, errors, summary, downloads and the canonical spec
// (dashboard.h).
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>

#include "core/error.h"
#include "io/result_reader.h"
#include "io/xdmf.h"
#include "jobs/json_input.h"
#include "scene/scene_builder.h"
#include "server/http/dashboard_chart.h"
#include "server/http/dashboard_pages.h"
#include "server/http/file_body.h"
#include "server/http/html.h"
#include "server/http/http_error.h"
#include "server/http/result_pictures.h"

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

// One scalar time series of a result (/observables/NAME: value [T], time [T]).
struct Series {
  std::vector<double> time_s, value;
  std::string units;
};

std::optional<Series> read_series(const ResultReader& reader, const std::string& name) {
  const std::string at = "observables/" + name;
  if (!reader.file().contains(at + "/value") || !reader.file().contains(at + "/time"))
    return std::nullopt;
  Series s;
  const H5Dataset value = reader.file().open_dataset(at + "/value");
  s.value = value.read_doubles();
  s.time_s = reader.file().read_doubles(at + "/time");
  if (value.has_attribute("units")) s.units = value.attribute_string("units");
  if (s.value.size() != s.time_s.size()) return std::nullopt;  // a [T, K] profile
  return s;
}

constexpr const char* kSeriesNames[] = {"carriers_in_nip", "shear_per_contact",
                                        "development_roll_contacts", "development_roll_torque"};

// The succeeded job `id_text` and the path of its result file, or HttpError 404 / 409.
std::pair<JobRecord, fs::path> result_of(Queue& q, const std::string& data_dir,
                                         const std::string& id_text) {
  const std::int64_t id = id_or_404(id_text, "job");
  const auto job = q.job(id);
  if (!job) throw HttpError(404, "not_found", "no job " + std::to_string(id));
  const std::string why = no_result_reason(*job);
  if (!why.empty()) throw HttpError(409, "no_result", "job " + std::to_string(id) + ": " + why);
  const fs::path path = fs::path(data_dir) / job->result_path;
  if (job->result_path.empty() || !fs::exists(path))
    throw HttpError(404, "not_found",
                    "the result file of job " + std::to_string(id) +
                        " is missing from the server's data directory");
  return {*job, path};
}

// The time series and pictures of a succeeded job's page.
std::string result_sections(const JobRecord& j, const fs::path& result) {
  const std::string jid = std::to_string(j.id);
  std::string b;
  try {
    const ResultReader reader(result.string());
    const JobSpec spec = parse_job_spec(reader.job_spec());
    b += "<h2>Pictures</h2>\n<div class=\"charts\">";
    b += "<figure><img class=\"picture\" src=\"/jobs/" + jid +
         "/brush.png\" alt=\"the brush of the last snapshot coloured by speed\" width=\"640\">"
         "<figcaption>The brush at the last snapshot, each carrier coloured by |v| / v_s from "
         "0.5 to 1.5 (Mio et al. 2008, Fig. 5).</figcaption></figure>";
    b += "<figure><img class=\"picture\" src=\"/jobs/" + jid +
         "/field.png\" alt=\"the magnetic flux density around the nip\" width=\"640\">"
         "<figcaption>|B| of the magnets around the nip, without and with the counter magnet "
         "(Fig. 3).</figcaption></figure>";
    if (reader.file().contains("fields/potential")) {
      b += "<figure><img class=\"picture\" src=\"/jobs/" + jid +
           "/potential.png\" alt=\"the electric potential with equipotential lines\" "
           "width=\"640\"><figcaption>The potential between the rolls with equipotential lines "
           "every 100 V (Fig. 15).</figcaption></figure>";
    }
    b += "</div>\n<h2>Time series</h2>\n<div class=\"charts\">";
    for (const char* name : {"carriers_in_nip", "shear_per_contact"}) {
      const auto series = read_series(reader, name);
      if (!series) {
        b += "<p class=\"note\">The result holds no series " + std::string(name) + ".</p>";
        continue;
      }
      Chart c;
      c.title = std::string(name) + " against time";
      c.x_label = "simulated time (ms)";
      c.y_label = name + (series->units.empty() || series->units == "1"
                              ? std::string()
                              : " (" + html::escape(series->units) + ")");
      ChartSeries line;
      line.line = true;
      for (std::size_t k = 0; k < series->value.size(); ++k)
        line.points.push_back({1e3 * series->time_s[k], series->value[k], 0.0, j.id});
      c.series.push_back(std::move(line));
      c.window_x = std::make_pair(1e3 * spec.run.warmup_s, 1e3 * spec.run.duration_s);
      b += "<figure>" + chart_svg(c) +
           "<figcaption>Shaded: the statistics window after the warm-up (" +
           html::value_text(1e3 * spec.run.warmup_s) + " to " +
           html::value_text(1e3 * spec.run.duration_s) +
           " ms), over which the summary averages.</figcaption></figure>";
    }
    b += "</div>\n";
  } catch (const std::exception& e) {
    b +=
        "<p class=\"error\">The result file of this job cannot be read: " + html::escape(e.what()) +
        "</p>\n";
  }
  return b;
}

}  // namespace

void job_picture(Queue& q, const std::string& data_dir, const std::string& id_text,
                 const std::string& kind, httplib::Response& res) {
  const auto [job, result] = result_of(q, data_dir, id_text);
  const fs::path dir = fs::path(data_dir) / "pictures";
  const fs::path path = dir / ("job-" + std::to_string(job.id) + "-" + kind + ".png");
  {
    // One picture drawn at a time (cairo and the field map take a core for a while); a
    // picture drawn once is served from the file.
    static std::mutex drawing;
    std::lock_guard lock(drawing);
    if (!fs::exists(path)) {
      fs::create_directories(dir);
      const fs::path partial = path.string() + ".partial.png";
      const ResultReader reader(result.string());
      if (kind == "field") {
        const JobSpec spec = parse_job_spec(reader.job_spec());
        std::vector<SpecFieldMap> maps;
        std::vector<FieldPictureCase> cases;
        if (spec.magnets.counter_magnet.installed) maps.push_back(spec_field_map(spec, false));
        maps.push_back(spec_field_map(spec, true));
        for (std::size_t k = 0; k < maps.size(); ++k) {
          const bool with = spec.magnets.counter_magnet.installed && k == 1;
          cases.push_back({with ? "with counter magnet" : "without counter magnet",
                           &maps[k].magnets, &maps[k].field});
        }
        render_field_picture(spec, cases, partial.string());
      } else {
        ResultPictureOptions o;
        o.view = kind == "brush" ? "velocity" : "potential";
        o.width_px = 640;
        render_result_picture(reader, o, partial.string());
      }
      fs::rename(partial, path);
    }
  }
  const auto body = open_file_body(path.string());
  if (!body) throw HttpError(500, "io", "cannot read the picture " + path.filename().string());
  res.status = 200;
  res.set_header("Cache-Control", "max-age=3600");
  res.set_content_provider(body->size_bytes, "image/png", body->provider);
}

void job_series_csv(Queue& q, const std::string& data_dir, const std::string& id_text,
                    httplib::Response& res) {
  const auto [job, result] = result_of(q, data_dir, id_text);
  const ResultReader reader(result.string());
  std::vector<std::pair<std::string, Series>> all;
  for (const char* name : kSeriesNames) {
    auto s = read_series(reader, name);
    if (s) all.emplace_back(name, std::move(*s));
  }
  if (all.empty()) throw HttpError(404, "not_found", "the result holds no scalar time series");
  // One row per observation time; the series share their times (one observer writes them).
  std::string out = "time_s";
  for (const auto& [name, s] : all)
    out += "," + name + (s.units.empty() || s.units == "1" ? "" : "_" + s.units);
  out += "\r\n";
  const std::size_t rows = all.front().second.time_s.size();
  char buf[40];
  for (std::size_t k = 0; k < rows; ++k) {
    std::snprintf(buf, sizeof buf, "%.9g", all.front().second.time_s[k]);
    out += buf;
    for (const auto& [name, s] : all) {
      out += ",";
      if (k < s.value.size()) {
        std::snprintf(buf, sizeof buf, "%.9g", s.value[k]);
        out += buf;
      }
    }
    out += "\r\n";
  }
  res.status = 200;
  res.set_header("Content-Disposition",
                 "attachment; filename=\"job-" + std::to_string(job.id) + "-series.csv\"");
  res.set_content(out, "text/csv; header=present");
}

void job_xdmf(Queue& q, const std::string& data_dir, const std::string& id_text,
              httplib::Response& res) {
  const auto [job, result] = result_of(q, data_dir, id_text);
  const ResultReader reader(result.string());
  const std::string stem = "job-" + std::to_string(job.id);
  res.status = 200;
  res.set_header("Content-Disposition", "attachment; filename=\"" + stem + ".xdmf\"");
  res.set_content(result_xdmf(reader.file(), stem + ".h5"), "application/xml");
}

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
    if (file) {
      b += "<li><a href=\"/jobs/" + jid +
           "/result.xdmf\">the XDMF sidecar</a> (save it beside "
           "job-" +
           jid + ".h5 and open it in ParaView)</li>";
      b += "<li><a href=\"/jobs/" + jid + "/series.csv\">the time series as CSV</a></li>";
    }
    b += "</ul>\n";
    if (file) b += result_sections(j, fs::path(data_dir) / j.result_path);
  }
  b += "<h2>Spec</h2>\n<details open><summary>canonical, with every default</summary><pre>" +
       html::escape(dump_json(j.spec, 2)) + "</pre></details>\n";
  return {200, html::page({"Job " + jid, open}, b)};
}

}  // namespace magbrush::http
