// The Api: the route table (routes_*.cc, one file per resource), the checks before routing
// and the one error mapping (error_status.cc), attached to an httplib server or run in process.
#include "server/http/api.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <regex>

#include "core/error.h"
#include "jobs/json_input.h"
#include "server/http/error_status.h"
#include "server/http/route.h"

namespace magbrush {

using http::kJsonType;
using http::Route;
using http::to_regex;
namespace fs = std::filesystem;

// The route table with its compiled patterns and the request counter for server faults.
struct ApiRouting {
  struct Entry {
    Route route;
    std::regex pattern;
  };
  std::vector<Entry> entries;
  http::FaultLog faults;
};

namespace {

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

// The routes in the order attach() registers them and openapi.json lists them, by resource.
std::vector<Route> route_table(Queue* queue_ptr, const ApiOptions* opt_ptr) {
  // The handlers capture the pointers; routes() builds the table with nulls only to read it.
  std::vector<Route> r;
  http::add_meta_routes(r, queue_ptr, opt_ptr);
  http::add_job_routes(r, queue_ptr, opt_ptr);
  http::add_sweep_routes(r, queue_ptr, opt_ptr);
  http::add_lease_routes(r, queue_ptr, opt_ptr);
  return r;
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

}  // namespace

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
  routing_->faults.id_prefix = prefix;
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
      http::answer_exception(req, res, std::current_exception(), routing->faults);
      return httplib::Server::HandlerResponse::Handled;
    }
  });
  server.set_exception_handler(
      [routing](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        http::answer_exception(req, res, ep, routing->faults);
      });
  server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    http::answer_error_status(req, res);
  });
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
    http::answer_exception(req, res, std::current_exception(), routing_->faults);
  }
  if (res.status == -1) res.status = 200;
  if (res.status >= 400) http::answer_error_status(req, res);
}

}  // namespace magbrush
