// The parts of the route table shared by the files that add the routes of one resource
// (routes_meta.cc, routes_jobs.cc, routes_sweeps.cc, routes_leases.cc): the route type and the
// request helpers. Internal to server/http/; the Api (api.h) is the interface.
//
// A handler answers through send_json or throws: HttpError for an answer with a status, or
// what error_status.h maps (Error, JsonInputError, SweepTooLarge).
#pragma once

#include <httplib.h>

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/json_input.h"
#include "server/http/api.h"
#include "server/http/http_error.h"

namespace magbrush::http {

using json = nlohmann::json;

inline constexpr const char* kPrefix = "/api/v1";
inline constexpr const char* kJsonType = "application/json";

using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;
using ReaderHandler =
    std::function<void(const httplib::Request&, httplib::Response&, const httplib::ContentReader&)>;

struct Route {
  RouteInfo info;
  Handler handler;
  ReaderHandler reader;  // set instead of handler for streamed uploads
};

// Appends a route at kPrefix + path; every method but GET is mutating (needs the token).
void add_route(std::vector<Route>& routes, const char* method, const char* path, Handler h);
// Appends a route at `path` itself, outside kPrefix (the root /healthz and /metrics).
void add_root_route(std::vector<Route>& routes, const char* method, const char* path, Handler h);

// The routes of each resource, appended in the order openapi.json lists them. The handlers
// capture `q` and `o`; with nulls the table is only read (Api::routes()).
void add_meta_routes(std::vector<Route>& routes, Queue* q, const ApiOptions* o);
void add_job_routes(std::vector<Route>& routes, Queue* q, const ApiOptions* o);
void add_sweep_routes(std::vector<Route>& routes, Queue* q, const ApiOptions* o);
void add_lease_routes(std::vector<Route>& routes, Queue* q, const ApiOptions* o);

// "/api/v1/jobs/{id}" -> "/api/v1/jobs/(\d{1,18})"; {lease} matches a lease token.
std::string to_regex(const std::string& path);

void send_json(httplib::Response& res, int status, const nlohmann::json& body);
// The body of a JSON endpoint: size (413), media type (415), then the checked parse
// (jobs/json_input.h: 400 when it is not JSON, 422 over a limit or ambiguous).
nlohmann::json parse_body(const httplib::Request& req, std::size_t max_bytes);
// A non-negative decimal integer of at most 18 digits, else HttpError 400 naming `what`.
std::int64_t parse_int(const std::string& text, const std::string& what);
// The {id} of the path.
std::int64_t path_id(const httplib::Request& req);
// ?name, ?name=true|1 -> true; absent, ?name=false|0 -> false; else HttpError 400.
bool query_flag(const httplib::Request& req, const char* name);
// ?name=N with 0 <= N <= max, else `fallback` when absent; else HttpError 400.
std::int64_t query_int(const httplib::Request& req, const char* name, std::int64_t fallback,
                       std::int64_t max);

nlohmann::json null_if_zero(double v);
nlohmann::json null_if_zero(std::int64_t v);
// {"hit", "source_job", "note"} of a submission or a job.
nlohmann::json cache_json(bool hit, std::int64_t source, const std::string& note);

}  // namespace magbrush::http
