// The HTTP API under /api/v1 (docs/api.md, schemas/openapi.json): submission, queries, the
// summary table, the worker protocol, health and metrics. No physics here: jobs are reached
// through a JobValidator (canonical_job_spec in production) and run by workers elsewhere.
//
// Thread safety: handlers run on httplib's thread pool; the Queue is thread-safe and the Api
// keeps no other mutable state except the upload directory (names unique per lease).
#pragma once

#include <httplib.h>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "jobs/queue.h"
#include "jobs/sweep.h"

namespace magbrush {

struct ApiOptions {
  std::string data_dir = "magbrush-data";                // results/ and uploads/ live here
  std::string schema_dir;                                // job/sweep schemas and openapi.json
  std::string token;                                     // empty: no authentication
  std::size_t max_body_bytes = 8u << 20;                 // JSON request bodies (413 above)
  std::size_t max_upload_bytes = std::size_t(64) << 30;  // one result file
  std::size_t max_sweep_jobs = kDefaultMaxSweepJobs;
  double heartbeat_s = 2.0;  // told to workers with each lease
  double lease_s = 30.0;     // for the worker's information; the Queue enforces it
  JobValidator validate;     // canonical_job_spec in production
};

// One route, as the router registers it and as schemas/openapi.json must list it.
struct RouteInfo {
  std::string method;  // "GET", "POST", "PUT"
  std::string path;    // OpenAPI template, e.g. "/api/v1/jobs/{id}"
  bool mutating;       // needs the bearer token when one is set
};

struct ApiRouting;  // the route table (api.cc, routes_*.cc)

// Exception safety: every request is answered and nothing a request does escapes to the
// server's threads. A handler's exception becomes a 4xx for the client's faults (HttpError,
// Error(kInvalidInput), JsonInputError) and a 500 for the server's own, logged on stderr with a
// request id that the body repeats; formatting an error never throws (strings from the request
// are shown through printable() and dumped with invalid UTF-8 replaced).
class Api {
 public:
  Api(Queue& queue, ApiOptions options);
  ~Api();
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;
  // Registers every route, the pre-routing checks (token, body size) and the error and
  // exception handlers on `server`. The Api must outlive the server.
  void attach(httplib::Server& server);
  // Answers one request in process as the attached server does (pre-routing checks, the
  // route, its handler, the error and exception mapping), without a socket: for the fuzzer
  // and tests. `req` needs method, path, headers, params and body; a streamed upload reads
  // req.body. Never throws.
  void handle(httplib::Request& req, httplib::Response& res);
  // The routes attach() registers.
  static std::vector<RouteInfo> routes();

 private:
  Queue& queue_;
  ApiOptions options_;
  std::unique_ptr<ApiRouting> routing_;
};

// The error body {"error": {"code", "message", "pointer"}}, with "request_id" for a 500.
// Never fails on invalid UTF-8 in the message.
std::string error_body(const std::string& code, const std::string& message,
                       const std::string& pointer = "", const std::string& request_id = "");

}  // namespace magbrush
