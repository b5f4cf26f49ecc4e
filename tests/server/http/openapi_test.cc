// schemas/openapi.json documents exactly the routes the router registers, and the server
// serves that same document.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "jobs/canonical_spec.h"
#include "jobs/temp_dir.h"
#include "server/http/api.h"
#include "server/http/http_server.h"
#include "tests/server/http/test_api_options.h"

namespace magbrush {
namespace openapi_test {

using nlohmann::json;

json openapi() {
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/openapi.json");
  return json::parse(in);
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

TEST(OpenApi, EveryRouteIsDocumentedAndEveryDocumentedRouteExists) {
  std::set<std::string> routed, documented;
  for (const auto& r : Api::routes()) routed.insert(lower(r.method) + " " + r.path);
  const json doc = openapi();
  for (auto p = doc["paths"].begin(); p != doc["paths"].end(); ++p) {
    for (auto m = p.value().begin(); m != p.value().end(); ++m)
      documented.insert(m.key() + " " + p.key());
  }
  EXPECT_EQ(routed, documented);
  EXPECT_EQ(routed.size(), Api::routes().size());  // no route registered twice
}

TEST(OpenApi, MutatingRoutesDeclareBearerSecurity) {
  const json doc = openapi();
  for (const auto& r : Api::routes()) {
    const json& op = doc["paths"][r.path][lower(r.method)];
    EXPECT_EQ(op.contains("security"), r.mutating) << r.method << " " << r.path;
  }
}

TEST(OpenApi, ServerServesTheDocumentInTheRepository) {
  testing::TempDir dir;
  Queue q(dir.file("q.db"));
  ApiOptions o = testing::test_api_options(dir);
  ListenOptions l;
  l.port = 0;
  ApiServer server(q, o, l);
  server.start();
  httplib::Client c("127.0.0.1", server.port());
  auto r = c.Get("/api/v1/openapi.json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body), openapi());
  auto s = c.Get("/api/v1/schemas/sweep");
  ASSERT_EQ(s->status, 200);
  EXPECT_EQ(json::parse(s->body)["title"], "magbrush sweep spec");
}

}  // namespace openapi_test
}  // namespace magbrush
