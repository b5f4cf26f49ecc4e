#include "server/http/route.h"

#include <algorithm>

#include "jobs/json_input.h"
#include "server/http/http_error.h"

namespace magbrush::http {

namespace {

// application/json or application/<anything>+json, with or without parameters (charset).
bool is_json_media_type(const std::string& content_type) {
  std::string type = content_type.substr(0, content_type.find(';'));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) type.pop_back();
  std::transform(type.begin(), type.end(), type.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return type == kJsonType || (type.rfind("application/", 0) == 0 && type.size() > 5 &&
                               type.compare(type.size() - 5, 5, "+json") == 0);
}

}  // namespace

void add_route(std::vector<Route>& r, const char* method, const char* path, Handler h) {
  r.push_back(Route{RouteInfo{method, std::string(kPrefix) + path, std::string(method) != "GET"},
                    std::move(h), nullptr});
}

void add_root_route(std::vector<Route>& r, const char* method, const char* path, Handler h) {
  r.push_back(Route{RouteInfo{method, path, std::string(method) != "GET"}, std::move(h), nullptr});
}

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

}  // namespace magbrush::http
