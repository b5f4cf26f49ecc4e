// Every input under tests/fuzz/regressions (crashes of issue 9 and whatever the fuzzers of
// tests/fuzz find) through the same code and the same checks as its harness, in the normal
// suite: job_spec/ and sweep/ files through the checked parse and the spec or sweep parser
// (only Error may come out), http/ requests through Api::handle (a 4xx or 2xx with a JSON
// error body, never an exception or a 5xx).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jobs/canonical_spec.h"
#include "jobs/json_input.h"
#include "jobs/sweep.h"
#include "jobs/temp_dir.h"
#include "server/http/api.h"
#include "tests/fuzz/fuzz_request.h"
#include "tests/server/http/test_api_options.h"

namespace magbrush {
namespace fuzz_regressions_test {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kRegressions = fs::path(MAGBRUSH_SOURCE_DIR) / "tests/fuzz/regressions";

std::vector<std::pair<std::string, std::string>> inputs(const std::string& kind) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& e : fs::directory_iterator(kRegressions / kind)) {
    std::ifstream in(e.path(), std::ios::binary);
    out.emplace_back(e.path().filename().string(),
                     std::string(std::istreambuf_iterator<char>(in), {}));
  }
  return out;
}

// Runs `f`; true unless something other than magbrush::Error escaped.
template <class F>
bool only_error_escapes(F f, std::string* what) {
  try {
    f();
  } catch (const Error&) {
  } catch (const std::exception& e) {
    *what = e.what();
    return false;
  }
  return true;
}

TEST(FuzzRegressions, JobSpecInputsAreRefusedOrCanonical) {
  const auto files = inputs("job_spec");
  ASSERT_FALSE(files.empty());
  for (const auto& [name, text] : files) {
    json canonical;
    try {
      canonical = canonical_job_spec(parse_json_text(text, {}, name));
    } catch (const Error&) {
      continue;  // refused: fine
    } catch (const std::exception& e) {
      ADD_FAILURE() << name << ": " << e.what();
      continue;
    }
    // As the harness: an accepted spec's canonical text parses back to itself (an automatic
    // step once came out as -inf, dumped as null, refused on the way back).
    try {
      const json reread = parse_json_text(dump_json(canonical), {}, name + " (canonical)");
      EXPECT_EQ(canonical_job_spec(reread), canonical) << name;
    } catch (const std::exception& e) {
      ADD_FAILURE() << name << ": the canonical form is refused: " << e.what();
    }
  }
}

TEST(FuzzRegressions, SweepInputsAreRefusedOrExpanded) {
  const auto files = inputs("sweep");
  ASSERT_FALSE(files.empty());
  for (const auto& [name, text] : files) {
    std::string what;
    EXPECT_TRUE(only_error_escapes(
        [&] {
          expand_sweep(parse_sweep_spec(parse_json_text(text, {}, name), 64), canonical_job_spec);
        },
        &what))
        << name << ": " << what;
  }
}

// The API as the HTTP harness sets it up: a queue in memory, the real validator.
ApiOptions harness_options(const testing::TempDir& dir) {
  ApiOptions o = testing::test_api_options(dir);
  o.max_sweep_jobs = 16;
  return o;
}

TEST(FuzzRegressions, HttpRequestsAreAnsweredWithoutA5xx) {
  testing::TempDir dir;
  Queue queue(":memory:");
  Api api(queue, harness_options(dir));
  const auto files = inputs("http");
  ASSERT_FALSE(files.empty());
  for (const auto& [name, bytes] : files) {
    httplib::Request req = fuzz::parse_fuzz_request(bytes);
    httplib::Response res;
    api.handle(req, res);
    EXPECT_GE(res.status, 200) << name;
    EXPECT_LT(res.status, 500) << name << ": " << res.body;
    if (res.status >= 400) {
      const json body = json::parse(res.body, nullptr, false);
      EXPECT_TRUE(body.is_object() && body.contains("error") && body["error"]["code"].is_string())
          << name << ": " << res.body;
    }
  }
}

// Api::handle answers as the attached server does, so the fuzzer's findings hold for serve.
TEST(FuzzRegressions, InProcessHandlingMatchesTheRoutes) {
  testing::TempDir dir;
  Queue queue(":memory:");
  Api api(queue, harness_options(dir));
  const auto answer = [&](const std::string& bytes) {
    httplib::Request req = fuzz::parse_fuzz_request(bytes);
    httplib::Response res;
    api.handle(req, res);
    return res;
  };
  EXPECT_EQ(answer("GET /api/v1/healthz\n\n").status, 200);
  EXPECT_EQ(answer("GET /api/v1/nothing\n\n").status, 404);
  EXPECT_EQ(answer("POST /api/v1/jobs\nContent-Type: text/plain\n\n{}").status, 415);
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/small.json");
  const std::string small((std::istreambuf_iterator<char>(in)), {});
  const httplib::Response created =
      answer("POST /api/v1/jobs\nContent-Type: application/json\n\n" + small);
  EXPECT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(answer("GET /api/v1/jobs/1\n\n").status, 200);
  EXPECT_EQ(answer("GET /api/v1/jobs?state=nope\n\n").status, 400);
}

}  // namespace fuzz_regressions_test
}  // namespace magbrush
