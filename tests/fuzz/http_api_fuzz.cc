// Fuzzes the HTTP API in process (Api::handle: the pre-routing checks, the routes, their
// handlers and the error mapping, without a socket) on a real SQLite queue in memory and the
// real job validator. An input is one request:
//
//   METHOD TARGET\n          e.g. "POST /api/v1/jobs?rerun=true"
//   Header: value\n ...     any number of headers
//   \n
//   body                    the rest, bytes as they are
//
// Findings besides the sanitizers': an escaped exception, a status outside 200..499 (a 500
// means the server blamed itself for a client's request), an error without a JSON body
// {"error": {"code", "message", "pointer"}}.
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "jobs/job_runner.h"
#include "jobs/queue.h"
#include "server/lib/api.h"

namespace {

struct Service {
  std::filesystem::path data_dir;
  std::unique_ptr<magbrush::Queue> queue;
  std::unique_ptr<magbrush::Api> api;
};

Service& service() {
  static Service* s = [] {
    auto* out = new Service;
    std::string dir = (std::filesystem::temp_directory_path() / "magbrush-fuzz-XXXXXX").string();
    FUZZ_CHECK(mkdtemp(dir.data()) != nullptr, "temp dir");
    out->data_dir = dir;
    out->queue = std::make_unique<magbrush::Queue>(":memory:");
    magbrush::ApiOptions o;
    o.data_dir = dir;
    o.schema_dir = MAGBRUSH_SOURCE_DIR "/schemas";
    o.max_body_bytes = 1 << 20;
    o.max_upload_bytes = 1 << 16;
    o.max_sweep_jobs = 16;  // keeps one input fast; the limit logic is the same
    o.validate = magbrush::canonical_job_spec;
    out->api = std::make_unique<magbrush::Api>(*out->queue, o);
    return out;
  }();
  return *s;
}

std::string decode(std::string_view s) {  // %XX and + of a query string
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += s[i] == '+' ? ' ' : s[i];
    }
  }
  return out;
}

std::string_view next_line(std::string_view& rest) {
  const auto nl = rest.find('\n');
  const std::string_view line = rest.substr(0, nl);
  rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
  return line;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  httplib::Request req;
  const std::string_view start = next_line(rest);
  const auto space = start.find(' ');
  req.method = std::string(start.substr(0, space));
  const std::string_view target = space == std::string_view::npos ? "/" : start.substr(space + 1);
  const auto q = target.find('?');
  req.path = decode(target.substr(0, q));
  if (q != std::string_view::npos) {
    std::string_view query = target.substr(q + 1);
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view pair = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
      const auto eq = pair.find('=');
      req.params.emplace(decode(pair.substr(0, eq)),
                         eq == std::string_view::npos ? "" : decode(pair.substr(eq + 1)));
    }
  }
  for (std::string_view line = next_line(rest); !line.empty(); line = next_line(rest)) {
    const auto colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    std::string_view value = line.substr(colon + 1);
    while (!value.empty() && value.front() == ' ') value.remove_prefix(1);
    req.headers.emplace(std::string(line.substr(0, colon)), std::string(value));
  }
  req.body = std::string(rest);

  httplib::Response res;
  service().api->handle(req, res);  // never throws (api.h); an escape aborts the fuzzer
  FUZZ_CHECK(res.status >= 200 && res.status < 500, "a client's request never gets a 5xx");
  if (res.status >= 400) {
    const auto body = nlohmann::json::parse(res.body, nullptr, false);
    FUZZ_CHECK(body.is_object() && body.contains("error") && body["error"].is_object() &&
                   body["error"].contains("code") && body["error"]["code"].is_string() &&
                   body["error"].contains("message") && body["error"]["message"].is_string(),
               "an error answers with a JSON error body");
  }
  return 0;
}
