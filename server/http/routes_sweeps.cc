// Routes of sweeps: submit, list, show, cancel, and the summary table of a sweep (JSON or CSV).
#include "jobs/spec_hash.h"
#include "jobs/study_spec.h"
#include "server/http/route.h"

namespace magbrush::http {
namespace {

json sweep_json(const SweepRecord& s, bool with_spec) {
  json counts = json::object();
  for (int i = 0; i < kJobStateCount; ++i) counts[state_name(JobState(i))] = s.counts[i];
  const bool finished = s.counts[int(JobState::kQueued)] + s.counts[int(JobState::kRunning)] == 0;
  json out{{"id", s.id},
           {"name", s.name},
           {"description", s.description},
           {"mode", s.mode},
           {"axes", s.axes},
           {"job_count", s.job_count},
           {"counts", counts},
           {"finished", finished},
           {"progress", s.progress},
           {"eta_s", s.eta_s ? json(*s.eta_s) : json()},
           {"created_at_s", s.created_at_s}};
  if (with_spec) out["spec"] = s.spec;
  return out;
}

// RFC 4180 field: quoted when it holds a comma, quote or line break.
std::string csv_field(const json& v) {
  if (v.is_null()) return "";
  std::string text = v.is_string() ? v.get<std::string>() : dump_json(v);
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

// A method study's sweep (jobs/study_spec.h): its jobs must be the study's, in order, so that
// the study page and `magbrush study --collect` know each job's role.
void check_study_sweep(const SweepSpec& sweep, const std::vector<SweepJob>& jobs) {
  const std::shared_ptr<const SweepStudy> study = sweep_study(sweep.study);
  if (study->jobs.size() != jobs.size()) {
    throw HttpError(422, "invalid_spec",
                    "the study has " + std::to_string(study->jobs.size()) +
                        " jobs, the sweep's axes give " + std::to_string(jobs.size()),
                    "/study");
  }
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    if (spec_hash(jobs[k].spec) != study->jobs[k].spec_hash) {
      throw HttpError(422, "invalid_spec",
                      "job " + std::to_string(k) + " of the sweep is not the study's job " +
                          std::to_string(k) +
                          " (its spec hash differs; submit studies with magbrush study --submit "
                          "of the same magbrush version)",
                      "/study");
    }
  }
}

}  // namespace

void add_sweep_routes(std::vector<Route>& r, Queue* q, const ApiOptions* o) {
  const auto add = [&r](const char* method, const char* path, Handler h) {
    add_route(r, method, path, std::move(h));
  };

  add("POST", "/sweeps", [q, o](const auto& req, auto& res) {
    const json spec = parse_body(req, o->max_body_bytes);
    const bool rerun = query_flag(req, "rerun");
    const SweepSpec sweep = parse_sweep_spec(spec, o->max_sweep_jobs);
    const std::vector<SweepJob> jobs = expand_sweep(sweep, o->validate);
    if (!sweep.study.is_null()) check_study_sweep(sweep, jobs);
    std::vector<SubmitOutcome> outcomes;
    const std::int64_t id = q->submit_sweep(sweep, spec, jobs, rerun, &outcomes);
    json list = json::array();
    std::int64_t hits = 0;
    for (const auto& x : outcomes) {
      hits += x.cache_hit ? 1 : 0;
      list.push_back({{"id", x.job_id},
                      {"state", state_name(x.state)},
                      {"cache", cache_json(x.cache_hit, x.cache_source_job, x.cache_note)}});
    }
    send_json(res, 201,
              {{"id", id},
               {"job_count", jobs.size()},
               {"cache_hits", hits},
               {"jobs", list},
               {"url", std::string(kPrefix) + "/sweeps/" + std::to_string(id)}});
  });
  add("GET", "/sweeps", [q](const auto& req, auto& res) {
    const std::int64_t limit = query_int(req, "limit", 1000, 10000);
    const std::int64_t offset = query_int(req, "offset", 0, INT64_MAX / 2);
    json list = json::array();
    for (const auto& s : q->sweeps(limit, offset)) list.push_back(sweep_json(s, false));
    send_json(res, 200, {{"sweeps", list}, {"limit", limit}, {"offset", offset}});
  });
  add("GET", "/sweeps/{id}", [q](const auto& req, auto& res) {
    const std::int64_t id = path_id(req);
    const auto s = q->sweep(id);
    if (!s) throw HttpError(404, "not_found", "no sweep " + std::to_string(id));
    send_json(res, 200, sweep_json(*s, true));
  });
  add("POST", "/sweeps/{id}/cancel", [q](const auto& req, auto& res) {
    const std::int64_t id = path_id(req);
    const auto n = q->cancel_sweep(id);
    if (!n) throw HttpError(404, "not_found", "no sweep " + std::to_string(id));
    send_json(res, 200, {{"id", id}, {"jobs_cancelled", *n}});
  });

  add("GET", "/summary", [q](const auto& req, auto& res) {
    if (!req.has_param("sweep"))
      throw HttpError(400, "bad_request", "query parameter sweep (a sweep id) is required");
    const std::int64_t id = parse_int(req.get_param_value("sweep"), "query parameter sweep");
    const std::string format = req.has_param("format") ? req.get_param_value("format") : "json";
    if (format != "json" && format != "csv") {
      throw HttpError(400, "bad_request",
                      "format must be json or csv, got \"" + printable(format, 40) + "\"");
    }
    if (!q->sweep_exists(id)) throw HttpError(404, "not_found", "no sweep " + std::to_string(id));
    // JSON comes in pages (limit rows after the job id `after`; `next_after` names the next
    // page, null on the last), CSV as the whole table: it is the export for spreadsheets.
    const bool csv = format == "csv";
    const std::int64_t limit = csv ? -1 : query_int(req, "limit", 1000, 10000);
    if (!csv && limit < 1) {
      throw HttpError(400, "bad_request",
                      "query parameter limit must be at least 1, got " + std::to_string(limit));
    }
    const std::int64_t after = query_int(req, "after", 0, INT64_MAX / 2);
    const SummaryTable t = q->summary_table(id, after, limit);
    if (csv) {
      std::string out;
      const auto append_row = [&out](const std::vector<json>& row) {
        for (std::size_t c = 0; c < row.size(); ++c) {
          if (c) out += ',';
          out += csv_field(row[c]);
        }
        out += "\r\n";
      };
      append_row(std::vector<json>(t.columns.begin(), t.columns.end()));
      for (const auto& row : t.rows) append_row(row);
      res.status = 200;
      res.set_content(out, "text/csv; header=present");
      return;
    }
    send_json(res, 200,
              {{"sweep_id", id},
               {"columns", t.columns},
               {"rows", t.rows},
               {"limit", limit},
               {"after", after},
               {"next_after", t.next_after ? json(t.next_after) : json()}});
  });
}

}  // namespace magbrush::http
