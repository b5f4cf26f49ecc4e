// The one map from exceptions and error statuses to HTTP answers (docs/api.md, errors).
#include "server/http/error_status.h"

#include <cstdio>
#include <new>

#include "core/error.h"
#include "jobs/json_input.h"
#include "jobs/sweep.h"
#include "server/http/http_error.h"
#include "server/http/route.h"

namespace magbrush {

using nlohmann::json;

std::string error_body(const std::string& code, const std::string& message,
                       const std::string& pointer, const std::string& request_id) {
  json e{{"code", code}, {"message", message}, {"pointer", pointer}};
  if (!request_id.empty()) e["request_id"] = request_id;
  return dump_json(json{{"error", e}}) + "\n";
}

namespace http {
namespace {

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

}  // namespace

// Every answer to an exception of a handler: never throws (a fixed 500 body when even that
// fails, e.g. out of memory). 4xx for the client's faults; 500, logged with a request id, for
// the server's own.
void answer_exception(const httplib::Request& req, httplib::Response& res, std::exception_ptr ep,
                      FaultLog& faults) noexcept {
  const auto server_fault = [&](const std::string& code, const std::string& message) {
    const std::string id = faults.id_prefix + "-" + std::to_string(++faults.count);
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

}  // namespace http
}  // namespace magbrush
