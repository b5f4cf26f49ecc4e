// Routes about the service itself: health, metrics, the OpenAPI document and the JSON schemas.
// Health and metrics answer at the root too (/healthz, /metrics), where Kubernetes probes
// and Prometheus look by default; the /api/v1 paths stay.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/build_info.h"
#include "server/http/metrics.h"
#include "server/http/route.h"

namespace magbrush::http {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw HttpError(404, "not_found",
                    "file " + path.filename().string() + " is not available on this server");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

void add_meta_routes(std::vector<Route>& r, Queue* q, const ApiOptions* o) {
  const auto add = [&r](const char* method, const char* path, Handler h) {
    add_route(r, method, path, std::move(h));
  };

  const Handler healthz = [q](const auto&, auto& res) {
    send_json(res, 200,
              {{"status", "ok"}, {"version", version()}, {"schema_version", q->schema_version()}});
  };
  const Handler metrics = [q](const auto&, auto& res) {
    res.status = 200;
    res.set_content(prometheus_metrics(q->stats()), "text/plain; version=0.0.4");
  };
  add_root_route(r, "GET", "/healthz", healthz);
  add_root_route(r, "GET", "/metrics", metrics);
  add("GET", "/healthz", healthz);
  add("GET", "/metrics", metrics);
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
}

}  // namespace magbrush::http
