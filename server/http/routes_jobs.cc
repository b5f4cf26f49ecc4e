// Routes of single jobs: submit, list, show, download the result, cancel, retry.
#include <filesystem>

#include "jobs/spec_hash.h"
#include "server/http/file_body.h"
#include "server/http/route.h"

namespace magbrush::http {
namespace {

namespace fs = std::filesystem;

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

}  // namespace

void add_job_routes(std::vector<Route>& r, Queue* q, const ApiOptions* o) {
  const auto job_or_404 = [q](std::int64_t id) {
    auto j = q->job(id);
    if (!j) throw HttpError(404, "not_found", "no job " + std::to_string(id));
    return *j;
  };
  const auto add = [&r](const char* method, const char* path, Handler h) {
    add_route(r, method, path, std::move(h));
  };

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
    const auto body = open_file_body((fs::path(o->data_dir) / j.result_path).string());
    if (!body)
      throw HttpError(
          404, "not_found",
          "the result file of job " + std::to_string(j.id) + " is missing from the data directory");
    res.status = 200;
    res.set_header("Content-Disposition",
                   "attachment; filename=\"job-" + std::to_string(j.id) + ".h5\"");
    res.set_content_provider(body->size_bytes, "application/x-hdf5", body->provider);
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
  // A failed or cancelled job runs again (once the cause, e.g. a full disk, is gone).
  add("POST", "/jobs/{id}/retry", [q](const auto& req, auto& res) {
    const std::int64_t id = path_id(req);
    const auto state = q->retry_job(id);
    if (!state) throw HttpError(404, "not_found", "no job " + std::to_string(id));
    if (*state != JobState::kFailed && *state != JobState::kCancelled) {
      throw HttpError(409, "not_retryable",
                      "job " + std::to_string(id) + " is " + state_name(*state) +
                          ": only a failed or cancelled job can be retried");
    }
    send_json(res, 200, {{"id", id}, {"state", "queued"}, {"was", state_name(*state)}});
  });
}

}  // namespace magbrush::http
