#include "server/lib/api.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <regex>
#include <sstream>

#include "core/build_info.h"
#include "core/error.h"
#include "jobs/json_input.h"
#include "jobs/spec_hash.h"
#include "server/lib/http_error.h"
#include "server/lib/metrics.h"

namespace magbrush {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kPrefix = "/api/v1";
constexpr const char* kJsonType = "application/json";

using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;
using ReaderHandler =
    std::function<void(const httplib::Request&, httplib::Response&, const httplib::ContentReader&)>;

struct Route {
  RouteInfo info;
  Handler handler;
  ReaderHandler reader;  // set instead of handler for streamed uploads
};

}  // namespace

// The route table with its compiled patterns and the request counter for server faults.
struct ApiRouting {
  struct Entry {
    Route route;
    std::regex pattern;
  };
  std::vector<Entry> entries;
  std::string id_prefix;  // start time of the server, so request ids differ across restarts
  std::atomic<std::uint64_t> faults{0};
};

namespace {

// "/api/v1/jobs/{id}" -> "/api/v1/jobs/(\d+)"
std::string to_regex(const std::string& path) {
  std::string out;
  for (std::size_t i = 0; i < path.size();) {
    if (path[i] == '{') {
      const std::size_t end = path.find('}', i);
      const std::string name = path.substr(i + 1, end - i - 1);
      out += name == "lease" ? "([0-9a-f]{1,64})" : "(\\d{1,18})";
      i = end + 1;
    } else {
      if (path[i] == '.') out += '\\';
      out += path[i++];
    }
  }
  return out;
}

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(dump_json(body) + "\n", kJsonType);
}

// application/json or application/<anything>+json, with or without parameters (charset).
bool is_json_media_type(const std::string& content_type) {
  std::string type = content_type.substr(0, content_type.find(';'));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) type.pop_back();
  std::transform(type.begin(), type.end(), type.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return type == kJsonType || (type.rfind("application/", 0) == 0 && type.size() > 5 &&
                               type.compare(type.size() - 5, 5, "+json") == 0);
}

// The body of a JSON endpoint: size (413), media type (415), then the checked parse
// (jobs/json_input.h: 400 when it is not JSON, 422 over a limit or ambiguous).
json parse_body(const httplib::Request& req, std::size_t max_bytes) {
  if (req.body.size() > max_bytes) {
    throw HttpError(413, "body_too_large",
                    "request body of " + std::to_string(req.body.size()) +
                        " bytes exceeds the limit of " + std::to_string(max_bytes) + " bytes");
  }
  const std::string type = req.get_header_value("Content-Type");
  if (!is_json_media_type(type)) {
    throw HttpError(415, "unsupported_media_type",
                    type.empty()
                        ? "this endpoint takes JSON: send Content-Type: application/json"
                        : "this endpoint takes JSON (Content-Type: application/json), got \"" +
                              printable(type, 100) + "\"");
  }
  JsonLimits limits;
  limits.max_bytes = max_bytes;
  return parse_json_text(req.body, limits, "request body");
}

std::int64_t parse_int(const std::string& text, const std::string& what) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), ::isdigit)) {
    throw HttpError(400, "bad_request",
                    what + " must be a non-negative integer, got \"" + printable(text, 40) + "\"");
  }
  return std::stoll(text);
}

std::int64_t path_id(const httplib::Request& req) { return parse_int(req.matches[1], "id"); }

bool query_flag(const httplib::Request& req, const char* name) {
  if (!req.has_param(name)) return false;
  const std::string v = req.get_param_value(name);
  if (v == "" || v == "1" || v == "true") return true;
  if (v == "0" || v == "false") return false;
  throw HttpError(400, "bad_request",
                  std::string("query parameter ") + name + " must be true or false, got \"" +
                      printable(v, 40) + "\"");
}

std::int64_t query_int(const httplib::Request& req, const char* name, std::int64_t fallback,
                       std::int64_t max) {
  if (!req.has_param(name)) return fallback;
  const std::int64_t v =
      parse_int(req.get_param_value(name), std::string("query parameter ") + name);
  if (v > max) {
    throw HttpError(400, "bad_request",
                    std::string("query parameter ") + name + " must be at most " +
                        std::to_string(max) + ", got " + std::to_string(v));
  }
  return v;
}

json null_if_zero(double v) { return v == 0.0 ? json() : json(v); }
json null_if_zero(std::int64_t v) { return v == 0 ? json() : json(v); }

json cache_json(bool hit, std::int64_t source, const std::string& note) {
  return json{{"hit", hit}, {"source_job", null_if_zero(source)}, {"note", note}};
}

json job_json(const JobRecord& j, bool with_spec) {
  json out{
      {"id", j.id},
      {"sweep_id", null_if_zero(j.sweep_id)},
      {"sweep_index", j.sweep_index},
      {"state", state_name(j.state)},
      {"spec_hash", j.spec_hash},
      {"params", j.params},
      {"attempts", j.attempts},
      {"max_attempts", j.max_attempts},
      {"lease_owner", j.state == JobState::kRunning ? json(j.lease_owner) : json()},
      {"progress", j.progress},
      {"progress_detail", j.progress_detail},
      {"cancel_requested", j.cancel_requested},
      {"error",
       j.error_code.empty() ? json() : json{{"code", j.error_code}, {"message", j.error_message}}},
      {"summary", j.summary},
      {"result", j.state == JobState::kSucceeded
                     ? json(std::string(kPrefix) + "/jobs/" + std::to_string(j.id) + "/result")
                     : json()},
      {"cache", cache_json(j.cache_source_job != 0, j.cache_source_job, j.cache_note)},
      {"created_at_s", j.created_at_s},
      {"started_at_s", null_if_zero(j.started_at_s)},
      {"finished_at_s", null_if_zero(j.finished_at_s)}};
  if (with_spec) out["spec"] = j.spec;
  return out;
}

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

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw HttpError(404, "not_found",
                    "file " + path.filename().string() + " is not available on this server");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= std::uint8_t(a[i] ^ b[i % (b.empty() ? 1 : b.size())]);
  return diff == 0 && !b.empty();
}

bool is_upload_path(const std::string& path) {
  static const std::regex re(std::string("^") + to_regex("/api/v1/leases/{lease}/result") + "$");
  return std::regex_match(path, re);
}

std::vector<Route> route_table(Queue* queue_ptr, const ApiOptions* opt_ptr) {
  // The handlers capture the pointers; routes() builds the table with nulls only to read it.
  Queue* q = queue_ptr;
  const ApiOptions* o = opt_ptr;
  const auto job_or_404 = [q](std::int64_t id) {
    auto j = q->job(id);
    if (!j) throw HttpError(404, "not_found", "no job " + std::to_string(id));
    return *j;
  };
  const auto lease_or_409 = [q](const std::string& token) {
    auto id = q->lease_job(token);
    if (!id) {
      throw HttpError(409, "lease_lost",
                      "lease " + token.substr(0, 8) +
                          "... no longer holds a running job (it expired, or the job finished or "
                          "was cancelled)");
    }
    return *id;
  };
  const auto upload_path = [o](const std::string& token) {
    return fs::path(o->data_dir) / "uploads" / (token + ".h5");
  };
  std::vector<Route> r;
  const auto add = [&r](const char* method, const char* path, Handler h) {
    r.push_back(Route{RouteInfo{method, std::string(kPrefix) + path, std::string(method) != "GET"},
                      std::move(h), nullptr});
  };

  add("GET", "/healthz", [q](const auto&, auto& res) {
    send_json(res, 200,
              {{"status", "ok"}, {"version", version()}, {"schema_version", q->schema_version()}});
  });
  add("GET", "/metrics", [q](const auto&, auto& res) {
    res.status = 200;
    res.set_content(prometheus_metrics(q->stats()), "text/plain; version=0.0.4");
  });
  add("GET", "/openapi.json", [o](const auto&, auto& res) {
    res.status = 200;
    res.set_content(read_file(fs::path(o->schema_dir) / "openapi.json"), kJsonType);
  });
  add("GET", "/schemas/job", [o](const auto&, auto& res) {
    res.status = 200;
    res.set_content(read_file(fs::path(o->schema_dir) / "job.schema.json"),
                    "application/schema+json");
  });
  add("GET", "/schemas/sweep", [o](const auto&, auto& res) {
    res.status = 200;
    res.set_content(read_file(fs::path(o->schema_dir) / "sweep.schema.json"),
                    "application/schema+json");
  });

  add("POST", "/jobs", [q, o](const auto& req, auto& res) {
    const json spec = parse_body(req, o->max_body_bytes);
    const bool rerun = query_flag(req, "rerun");
    const json canonical = o->validate(spec);  // throws Error -> 422 with the pointer
    const SubmitOutcome out = q->submit_job(canonical, rerun);
    send_json(res, 201,
              {{"id", out.job_id},
               {"state", state_name(out.state)},
               {"spec_hash", spec_hash(canonical)},
               {"cache", cache_json(out.cache_hit, out.cache_source_job, out.cache_note)},
               {"url", std::string(kPrefix) + "/jobs/" + std::to_string(out.job_id)}});
  });
  add("GET", "/jobs", [q](const auto& req, auto& res) {
    std::optional<JobState> state;
    if (req.has_param("state")) {
      state = parse_state(req.get_param_value("state"));
      if (!state) {
        throw HttpError(
            400, "bad_request",
            "state must be one of queued, running, succeeded, failed, cancelled; got \"" +
                printable(req.get_param_value("state"), 40) + "\"");
      }
    }
    const std::int64_t sweep = query_int(req, "sweep", 0, INT64_MAX / 2);
    const std::int64_t limit = query_int(req, "limit", 1000, 10000);
    const std::int64_t offset = query_int(req, "offset", 0, INT64_MAX / 2);
    json list = json::array();
    for (const auto& j : q->jobs(sweep, state, limit, offset)) list.push_back(job_json(j, false));
    send_json(res, 200, {{"jobs", list}, {"limit", limit}, {"offset", offset}});
  });
  add("GET", "/jobs/{id}", [job_or_404](const auto& req, auto& res) {
    send_json(res, 200, job_json(job_or_404(path_id(req)), true));
  });
  add("GET", "/jobs/{id}/result", [job_or_404, o](const auto& req, auto& res) {
    const JobRecord j = job_or_404(path_id(req));
    if (j.state != JobState::kSucceeded) {
      throw HttpError(409, "no_result",
                      "job " + std::to_string(j.id) + " is " + state_name(j.state) +
                          ": only a succeeded job has a result");
    }
    const fs::path path = fs::path(o->data_dir) / j.result_path;
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec)
      throw HttpError(
          404, "not_found",
          "the result file of job " + std::to_string(j.id) + " is missing from the data directory");
    auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
    res.status = 200;
    res.set_header("Content-Disposition",
                   "attachment; filename=\"job-" + std::to_string(j.id) + ".h5\"");
    res.set_content_provider(size, "application/x-hdf5",
                             [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               std::vector<char> buf(std::min<std::size_t>(length, 1 << 20));
                               in->seekg(std::streamoff(offset));
                               in->read(buf.data(), std::streamsize(buf.size()));
                               const auto n = std::size_t(in->gcount());
                               if (n == 0) return false;
                               sink.write(buf.data(), n);
                               return true;
                             });
  });
  add("POST", "/jobs/{id}/cancel", [q](const auto& req, auto& res) {
    const std::int64_t id = path_id(req);
    const auto state = q->cancel_job(id);
    if (!state) throw HttpError(404, "not_found", "no job " + std::to_string(id));
    if (*state == JobState::kSucceeded || *state == JobState::kFailed) {
      throw HttpError(409, "already_finished",
                      "job " + std::to_string(id) + " already " + state_name(*state));
    }
    send_json(res, 200,
              {{"id", id},
               {"state", state_name(*state)},
               {"cancel_requested", *state == JobState::kRunning}});
  });

  add("POST", "/sweeps", [q, o](const auto& req, auto& res) {
    const json spec = parse_body(req, o->max_body_bytes);
    const bool rerun = query_flag(req, "rerun");
    const SweepSpec sweep = parse_sweep_spec(spec, o->max_sweep_jobs);
    const std::vector<SweepJob> jobs = expand_sweep(sweep, o->validate);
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
    if (!q->sweep(id)) throw HttpError(404, "not_found", "no sweep " + std::to_string(id));
    const SummaryTable t = q->summary_table(id);
    if (format == "csv") {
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
    send_json(res, 200, {{"sweep_id", id}, {"columns", t.columns}, {"rows", t.rows}});
  });

  add("POST", "/leases", [q, o](const auto& req, auto& res) {
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("worker") || !body["worker"].is_string() ||
        body["worker"].get<std::string>().empty() ||
        body["worker"].get<std::string>().size() > 200) {
      throw HttpError(422, "invalid_request",
                      "body must be {\"worker\": name} with a name of 1 to 200 characters",
                      "/worker");
    }
    const auto lease = q->claim(body["worker"].get<std::string>());
    if (!lease) {
      res.status = 204;
      return;
    }
    send_json(res, 200,
              {{"job_id", lease->job_id},
               {"lease", lease->token},
               {"attempt", lease->attempt},
               {"spec", lease->spec},
               {"lease_s", o->lease_s},
               {"heartbeat_s", o->heartbeat_s}});
  });
  add("POST", "/leases/{lease}/heartbeat", [q, o](const auto& req, auto& res) {
    const std::string token = req.matches[1];
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("fraction") || !body["fraction"].is_number()) {
      throw HttpError(422, "invalid_request", "body must be {\"fraction\": number, ...}",
                      "/fraction");
    }
    json detail = json::object();
    for (const char* k : {"simulated_time_s", "steps_per_s", "phase"}) {
      if (body.contains(k)) detail[k] = body[k];
    }
    const HeartbeatReply reply = q->heartbeat(token, body["fraction"].get<double>(), detail);
    if (reply == HeartbeatReply::kLost) {
      throw HttpError(409, "lease_lost",
                      "lease no longer holds a running job: stop and take the next");
    }
    send_json(res, 200, {{"cancel", reply == HeartbeatReply::kCancel}, {"lease_s", o->lease_s}});
  });
  r.push_back(Route{
      RouteInfo{"PUT", std::string(kPrefix) + "/leases/{lease}/result", true}, nullptr,
      [lease_or_409, upload_path, o](const auto& req, auto& res,
                                     const httplib::ContentReader& reader) {
        const std::string token = req.matches[1];
        const fs::path final_path = upload_path(token);
        const fs::path part = final_path.string() + ".part";
        std::ofstream out(part, std::ios::binary | std::ios::trunc);
        std::size_t bytes = 0;
        bool too_large = false;
        const bool complete = reader([&](const char* data, std::size_t n) {
          bytes += n;
          if (bytes > o->max_upload_bytes) too_large = true;
          if (!too_large) out.write(data, std::streamsize(n));
          return true;  // keep reading: the connection stays usable
        });
        out.close();
        if (!complete) {  // the client stopped mid-body (a truncated chunked upload): keep nothing
          fs::remove(part);
          throw HttpError(400, "truncated_upload",
                          "the result upload ended before its last byte; nothing was stored");
        }
        if (too_large) {
          fs::remove(part);
          throw HttpError(
              413, "body_too_large",
              "result upload exceeds " + std::to_string(o->max_upload_bytes) + " bytes");
        }
        if (!out) {
          fs::remove(part);
          throw HttpError(500, "io", "could not store the uploaded result");
        }
        lease_or_409(token);  // refuse an upload for a lease that is gone
        fs::rename(part, final_path);
        send_json(res, 200, {{"bytes", bytes}});
      }});
  add("POST", "/leases/{lease}/complete",
      [q, o, lease_or_409, upload_path](const auto& req, auto& res) {
        const std::string token = req.matches[1];
        const json body = parse_body(req, o->max_body_bytes);
        if (!body.is_object() || !body.contains("summary")) {
          throw HttpError(422, "invalid_request", "body must be {\"summary\": {...}}", "/summary");
        }
        const std::int64_t job_id = lease_or_409(token);
        const fs::path upload = upload_path(token);
        if (!fs::exists(upload)) {
          throw HttpError(409, "no_result",
                          "no result uploaded for this lease: PUT it to .../result first");
        }
        const std::string relative = "results/job-" + std::to_string(job_id) + ".h5";
        const fs::path final_path = fs::path(o->data_dir) / relative;
        fs::rename(upload, final_path);
        bool ok = false;
        try {
          ok = q->complete(token, relative, body["summary"]);
        } catch (...) {
          fs::remove(final_path);
          throw;
        }
        if (!ok) {
          fs::remove(final_path);
          throw HttpError(409, "lease_lost", "lease no longer holds a running job");
        }
        send_json(res, 200, {{"job_id", job_id}, {"state", "succeeded"}});
      });
  add("POST", "/leases/{lease}/fail", [q, o, upload_path](const auto& req, auto& res) {
    const std::string token = req.matches[1];
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("code") || !body["code"].is_string() ||
        !body.contains("message") || !body["message"].is_string()) {
      throw HttpError(422, "invalid_request",
                      "body must be {\"code\": string, \"message\": string}");
    }
    std::error_code ec;
    fs::remove(upload_path(token), ec);
    if (!q->fail(token, body["code"].get<std::string>(), body["message"].get<std::string>())) {
      throw HttpError(409, "lease_lost", "lease no longer holds a running job");
    }
    send_json(res, 200, {{"state", body["code"] == "cancelled" ? "cancelled" : "failed"}});
  });
  return r;
}

// Status and code of a JsonInputError (jobs/json_input.h).
void answer_json_input(const JsonInputError& e, httplib::Response& res) {
  int status = 422;
  const char* code = "json_limit";
  if (e.fault() == JsonFault::kMalformed) {
    status = 400;
    code = "malformed_json";
  } else if (e.fault() == JsonFault::kRefused) {
    code = "refused_json";
  }
  res.status = status;
  res.set_content(error_body(code, e.message(), e.where().pointer), kJsonType);
}

// Every answer to an exception of a handler: never throws (a fixed 500 body when even that
// fails, e.g. out of memory). 4xx for the client's faults; 500, logged with a request id, for
// the server's own.
void answer_exception(const httplib::Request& req, httplib::Response& res, std::exception_ptr ep,
                      ApiRouting& routing) noexcept {
  const auto server_fault = [&](const std::string& code, const std::string& message) {
    const std::string id = routing.id_prefix + "-" + std::to_string(++routing.faults);
    std::fprintf(stderr, "magbrush serve: request %s: %s %s -> 500 %s: %s\n", id.c_str(),
                 printable(req.method, 16).c_str(), printable(req.path, 200).c_str(), code.c_str(),
                 printable(message, 500).c_str());
    res.status = 500;
    res.set_content(error_body(code, message, "", id), kJsonType);
  };
  try {
    try {
      std::rethrow_exception(ep);
    } catch (const HttpError& e) {
      res.status = e.status();
      res.set_content(error_body(e.code(), e.what(), e.pointer()), kJsonType);
    } catch (const SweepTooLarge& e) {
      res.status = 413;
      res.set_content(error_body("sweep_too_large", e.message(), e.where().pointer), kJsonType);
    } catch (const JsonInputError& e) {
      answer_json_input(e, res);
    } catch (const Error& e) {
      if (e.code() == Code::kInvalidInput) {
        res.status = 422;
        res.set_content(error_body("invalid_spec", e.message(), e.where().pointer), kJsonType);
      } else {
        server_fault(code_name(e.code()), e.message());
      }
    } catch (const std::bad_alloc&) {
      server_fault("out_of_memory", "the server ran out of memory answering this request");
    } catch (const std::exception& e) {
      server_fault("internal", e.what());
    } catch (...) {
      server_fault("internal", "unknown exception");
    }
  } catch (...) {
    try {
      res.status = 500;
      res.body =
          "{\"error\":{\"code\":\"internal\",\"message\":\"error while answering an "
          "error\",\"pointer\":\"\"}}\n";
      res.set_header("Content-Type", kJsonType);
    } catch (...) {
    }
  }
}

// The token and body-size checks before a body is read; Handled when the request is refused.
httplib::Server::HandlerResponse pre_route(const ApiOptions& o, const httplib::Request& req,
                                           httplib::Response& res) {
  const auto reject = [&res](int status, const std::string& code, const std::string& message) {
    res.status = status;
    res.set_header("Connection", "close");
    res.set_content(error_body(code, message), kJsonType);
    return httplib::Server::HandlerResponse::Handled;
  };
  if (req.method != "GET" && req.method != "HEAD" && !o.token.empty()) {
    const std::string auth = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (auth.rfind(prefix, 0) != 0 || !constant_time_equal(auth.substr(prefix.size()), o.token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      return reject(401, "unauthorized",
                    auth.empty()
                        ? "this server requires Authorization: Bearer <token> for this request"
                        : "wrong token in the Authorization header");
    }
  }
  if (req.has_header("Content-Length") && !is_upload_path(req.path)) {
    const std::string len = req.get_header_value("Content-Length");
    if (len.empty() || len.size() > 18 || !std::all_of(len.begin(), len.end(), ::isdigit)) {
      return reject(
          400, "bad_request",
          "Content-Length must be a decimal number of bytes, got \"" + printable(len, 40) + "\"");
    }
    if (std::stoull(len) > o.max_body_bytes) {
      return reject(413, "body_too_large",
                    "request body of " + len + " bytes exceeds the limit of " +
                        std::to_string(o.max_body_bytes) + " bytes");
    }
  }
  return httplib::Server::HandlerResponse::Unhandled;
}

// The body of an error status that has none yet (no route, httplib's own 400 and 413).
// Never throws.
void answer_error_status(const httplib::Request& req, httplib::Response& res) noexcept {
  try {
    if (!res.body.empty()) return;
    std::string code = "http_" + std::to_string(res.status), message = "request failed";
    if (res.status == 404) {
      code = "not_found";
      message = "no route " + printable(req.method, 16) + " " + printable(req.path, 200) +
                " (see /api/v1/openapi.json)";
    } else if (res.status == 413) {
      code = "body_too_large";
      message = "request body too large";
    } else if (res.status == 400) {
      code = "bad_request";
      message = "malformed HTTP request";
    }
    res.set_content(error_body(code, message), kJsonType);
  } catch (...) {
  }
}

}  // namespace

std::string error_body(const std::string& code, const std::string& message,
                       const std::string& pointer, const std::string& request_id) {
  json e{{"code", code}, {"message", message}, {"pointer", pointer}};
  if (!request_id.empty()) e["request_id"] = request_id;
  return dump_json(json{{"error", e}}) + "\n";
}

Api::Api(Queue& queue, ApiOptions options)
    : queue_(queue), options_(std::move(options)), routing_(std::make_unique<ApiRouting>()) {
  if (!options_.validate) throw Error(Code::kInternal, "Api needs a job validator");
  fs::create_directories(fs::path(options_.data_dir) / "results");
  fs::create_directories(fs::path(options_.data_dir) / "uploads");
  for (auto& r : route_table(&queue_, &options_)) {
    std::regex pattern(to_regex(r.info.path));
    routing_->entries.push_back(ApiRouting::Entry{std::move(r), std::move(pattern)});
  }
  const auto start_s = std::chrono::duration_cast<std::chrono::seconds>(
      std::chrono::system_clock::now().time_since_epoch());
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "%llx", static_cast<unsigned long long>(start_s.count()));
  routing_->id_prefix = prefix;
}

Api::~Api() = default;

std::vector<RouteInfo> Api::routes() {
  std::vector<RouteInfo> out;
  for (const auto& r : route_table(nullptr, nullptr)) out.push_back(r.info);
  return out;
}

void Api::attach(httplib::Server& server) {
  for (const auto& e : routing_->entries) {
    const Route& r = e.route;
    const std::string pattern = to_regex(r.info.path);
    if (r.reader) {
      server.Put(pattern, r.reader);
    } else if (r.info.method == "GET") {
      server.Get(pattern, r.handler);
    } else if (r.info.method == "POST") {
      server.Post(pattern, r.handler);
    } else {
      server.Put(pattern, r.handler);
    }
  }
  const ApiOptions* o = &options_;
  ApiRouting* routing = routing_.get();
  server.set_pre_routing_handler([o, routing](const httplib::Request& req, httplib::Response& res) {
    try {
      return pre_route(*o, req, res);
    } catch (...) {
      answer_exception(req, res, std::current_exception(), *routing);
      return httplib::Server::HandlerResponse::Handled;
    }
  });
  server.set_exception_handler(
      [routing](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        answer_exception(req, res, ep, *routing);
      });
  server.set_error_handler(
      [](const httplib::Request& req, httplib::Response& res) { answer_error_status(req, res); });
}

void Api::handle(httplib::Request& req, httplib::Response& res) {
  try {
    if (pre_route(options_, req, res) == httplib::Server::HandlerResponse::Unhandled) {
      const std::string method = req.method == "HEAD" ? "GET" : req.method;
      bool routed = false;
      for (const auto& e : routing_->entries) {
        if (e.route.info.method != method || !std::regex_match(req.path, req.matches, e.pattern))
          continue;
        routed = true;
        if (e.route.reader) {
          const httplib::ContentReader reader(
              [&req](httplib::ContentReceiver receive) {
                return receive(req.body.data(), req.body.size());
              },
              [](httplib::MultipartContentHeader, httplib::ContentReceiver) { return false; });
          e.route.reader(req, res, reader);
        } else {
          e.route.handler(req, res);
        }
        break;
      }
      if (!routed) res.status = 404;
    }
  } catch (...) {
    answer_exception(req, res, std::current_exception(), *routing_);
  }
  if (res.status == -1) res.status = 200;
  if (res.status >= 400) answer_error_status(req, res);
}

}  // namespace magbrush
