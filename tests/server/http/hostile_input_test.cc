// Issue 9: one bad request must never take the service down. The real `magbrush serve`
// process on a free loopback port gets hostile bodies, headers and paths over raw sockets
// (bytes exactly as written, no client library in between); each is answered with a 4xx and a
// JSON error, and the server answers a health check after every one. The same files go to
// `magbrush validate`, which exits 2 with the pointer instead of aborting.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "jobs/temp_dir.h"
#include "server/http/client.h"
#include "server/raw_http.h"
#include "server/serve_process.h"

namespace magbrush {
namespace hostile_input_test {

using nlohmann::json;
using testing::port_of;
using testing::raw_exchange;
using testing::RawReply;
using testing::request;
using testing::ServeProcess;
using testing::TempDir;

json load_example(const std::string& name) {
  std::ifstream in(std::string(MAGBRUSH_SOURCE_DIR) + "/schemas/examples/" + name);
  return json::parse(in);
}

std::string nested_arrays(std::size_t levels) {
  return std::string(levels, '[') + std::string(levels, ']');
}

// {"a": {"a": ... 1 ...}} with `levels` objects.
json nested_objects(std::size_t levels) {
  json v = 1;
  for (std::size_t i = 0; i < levels; ++i) v = json{{"a", v}};
  return v;
}

struct Case {
  std::string name;
  std::string raw;  // the whole HTTP request
  int status;
  std::string code;     // expected error code
  std::string pointer;  // expected pointer ("" = not checked)
};

std::vector<Case> hostile_cases() {
  const std::string small = load_example("small.json").dump();
  json deep_spec = load_example("small.json");
  deep_spec["run"]["extra"] = nested_objects(80);
  json big_sweep_value = load_example("small-sweep.json");
  std::string big_sweep = big_sweep_value.dump();
  big_sweep.replace(big_sweep.find("-5.0"), 4, "-1e999");
  std::string many_keys = "{";
  for (int i = 0; i < 1001; ++i) many_keys += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":0";
  many_keys += "}";
  std::string long_array = "[0";
  for (int i = 0; i < 100000; ++i) long_array += ",0";
  long_array += "]";
  return {
      // The three crashes of the issue.
      {"invalid UTF-8 in a value (jobs)",
       request("POST", "/api/v1/jobs", "{\"name\": \"\xff\xfe\"}"), 400, "malformed_json", "/name"},
      {"invalid UTF-8 in a value (sweeps)",
       request("POST", "/api/v1/sweeps", "{\"name\": \"\xff\xfe\"}"), 400, "malformed_json",
       "/name"},
      {"100,000 nested arrays", request("POST", "/api/v1/jobs", nested_arrays(100000)), 422,
       "json_limit", ""},
      {"number overflowing a double",
       request("POST", "/api/v1/jobs", "{\"run\": {\"dt_s\": 1e400}}"), 422, "json_limit",
       "/run/dt_s"},
      // More of the same kind.
      {"string of 100 kB",
       request("POST", "/api/v1/jobs", "{\"name\": \"" + std::string(100000, 'a') + "\"}"), 422,
       "json_limit", "/name"},
      {"80 nested objects inside a valid spec", request("POST", "/api/v1/jobs", deep_spec.dump()),
       422, "json_limit", ""},
      {"-1e999 in a sweep axis", request("POST", "/api/v1/sweeps", big_sweep), 422, "json_limit",
       "/axes/1/values/1"},
      {"invalid UTF-8 in a key", request("POST", "/api/v1/jobs", "{\"run\": {\"\xc3\x28\": 1}}"),
       400, "malformed_json", "/run"},
      {"overlong UTF-8 in a value", request("POST", "/api/v1/sweeps", "{\"name\": \"\xc0\xaf\"}"),
       400, "malformed_json", "/name"},
      {"UTF-16 surrogate as UTF-8", request("POST", "/api/v1/jobs", "{\"name\": \"\xed\xa0\x80\"}"),
       400, "malformed_json", "/name"},
      {"raw NUL byte in a string",
       request("POST", "/api/v1/jobs", std::string("{\"name\": \"a\0b\"}", 15)), 400,
       "malformed_json", "/name"},
      {"escaped NUL in a string", request("POST", "/api/v1/jobs", "{\"name\": \"a\\u0000b\"}"), 422,
       "refused_json", "/name"},
      {"duplicate key",
       request("POST", "/api/v1/jobs", "{\"run\": {\"dt_s\": 1e-6, \"dt_s\": 2e-6}}"), 422,
       "refused_json", "/run/dt_s"},
      {"1001 keys in one object", request("POST", "/api/v1/jobs", many_keys), 422, "json_limit",
       ""},
      {"100,001 array elements", request("POST", "/api/v1/jobs", long_array), 422, "json_limit",
       ""},
      {"empty body", request("POST", "/api/v1/jobs", ""), 400, "malformed_json", ""},
      {"non-JSON body", request("POST", "/api/v1/jobs", "hello, server"), 400, "malformed_json",
       ""},
      {"truncated JSON", request("POST", "/api/v1/sweeps", small.substr(0, small.size() / 2)), 400,
       "malformed_json", ""},
      {"wrong content type", request("POST", "/api/v1/jobs", small, "text/plain"), 415,
       "unsupported_media_type", ""},
      {"no content type", request("POST", "/api/v1/jobs", small, ""), 415, "unsupported_media_type",
       ""},
      {"form content type on the worker protocol",
       request("POST", "/api/v1/leases", "{\"worker\": \"w\"}",
               "application/x-www-form-urlencoded"),
       415, "unsupported_media_type", ""},
      {"invalid UTF-8 in a worker name",
       request("POST", "/api/v1/leases", "{\"worker\": \"\xff\"}"), 400, "malformed_json",
       "/worker"},
      {"duplicate metric in a completion",
       request("POST", "/api/v1/leases/abcd/complete", "{\"summary\": {\"m\": 1, \"m\": 2}}"), 422,
       "refused_json", "/summary/m"},
      {"invalid UTF-8 in the path", request("GET", "/api/v1/%ff%fe", "", ""), 404, "not_found", ""},
      {"invalid UTF-8 in a query parameter", request("GET", "/api/v1/jobs?state=%ff%c3", "", ""),
       400, "bad_request", ""},
      {"Content-Length not a number",
       "POST /api/v1/jobs HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: "
       "application/json\r\n"
       "Content-Length: 12abc\r\n\r\n{}",
       400, "", ""},
  };
}

bool healthy(ApiClient& client) {
  try {
    const HttpReply r = client.get("/healthz");
    return r.status == 200 && r.json().value("status", "") == "ok";
  } catch (const std::exception&) {
    return false;
  }
}

TEST(HostileInput, Issue9EveryRequestGetsA4xxJsonErrorAndTheServerStaysUp) {
  TempDir dir;
  ServeProcess serve(dir.path().string(), {"--workers", "0"});
  ApiClient client(serve.url(), "");
  const int port = port_of(serve.url());
  ASSERT_TRUE(healthy(client));
  for (const Case& c : hostile_cases()) {
    SCOPED_TRACE(c.name);
    const RawReply r = raw_exchange(port, c.raw);
    EXPECT_EQ(r.status, c.status) << r.body;
    const json e = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(e.is_object() && e.contains("error")) << r.body;
    if (!c.code.empty()) {
      EXPECT_EQ(e["error"]["code"], c.code) << r.body;
    }
    if (!c.pointer.empty()) {
      EXPECT_EQ(e["error"]["pointer"], c.pointer) << r.body;
    }
    EXPECT_FALSE(e["error"]["message"].get<std::string>().empty());
    ASSERT_TRUE(healthy(client)) << "the server stopped answering after: " << c.name;
  }
  // Nothing refused reached the database.
  EXPECT_EQ(client.get("/jobs").json()["jobs"].size(), 0u);
  EXPECT_EQ(client.get("/sweeps").json()["sweeps"].size(), 0u);
  EXPECT_EQ(waitpid(serve.process().pid(), nullptr, WNOHANG), 0) << "magbrush serve exited";
}

TEST(HostileInput, Issue9TruncatedChunkedUploadStoresNothing) {
  TempDir dir;
  ServeProcess serve(dir.path().string(), {"--workers", "0"});
  ApiClient client(serve.url(), "");
  ASSERT_EQ(client.post("/jobs", load_example("small.json")).status, 201);
  const HttpReply claim = client.post("/leases", {{"worker", "w"}});
  ASSERT_EQ(claim.status, 200) << claim.body;
  const std::string token = claim.json()["lease"];
  // A chunk of 0x100 bytes announced, 3 sent, then the client goes away.
  const RawReply r =
      raw_exchange(port_of(serve.url()),
                   "PUT /api/v1/leases/" + token +
                       "/result HTTP/1.1\r\nHost: x\r\nContent-Type: application/x-hdf5\r\n"
                       "Transfer-Encoding: chunked\r\n\r\n100\r\nabc",
                   true);
  // The client is gone, so it may get no answer at all (status 0); never a 2xx or a 5xx.
  EXPECT_TRUE(r.status == 0 || (r.status >= 400 && r.status < 500)) << r.status << " " << r.body;
  ASSERT_TRUE(healthy(client));
  const std::filesystem::path uploads = dir.path() / "data" / "uploads";
  EXPECT_FALSE(std::filesystem::exists(uploads / (token + ".h5")));
  EXPECT_FALSE(std::filesystem::exists(uploads / (token + ".h5.part")));
  // So the lease cannot complete on the truncated bytes.
  const HttpReply done =
      client.post("/leases/" + token + "/complete", {{"summary", json::object()}});
  EXPECT_EQ(done.status, 409) << done.body;
  EXPECT_EQ(done.json()["error"]["code"], "no_result");
}

// `magbrush validate` on the same kinds of files: exit status 2 and the pointer, never abort.
TEST(HostileInput, Issue9ValidateRefusesHostileFilesWithExitStatus2AndThePointer) {
  TempDir dir;
  struct File {
    std::string text, pointer;
  };
  const std::vector<File> files = {
      {"{\"run\": {\"dt_s\": 1e400}}", "at /run/dt_s"},
      {"{\"name\": \"\xff\xfe\"}", "at /name"},
      {nested_arrays(100000), "nesting deeper than 64"},
      {"{\"run\": {\"dt_s\": 1e-6, \"dt_s\": 2e-6}}", "at /run/dt_s"},
      {"", "empty"},
  };
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::string path = dir.file("spec" + std::to_string(i) + ".json");
    std::ofstream(path, std::ios::binary) << files[i].text;
    const std::string err = dir.file("err" + std::to_string(i));
    const std::string cmd = std::string("'") + MAGBRUSH_BINARY + "' validate '" + path +
                            "' > /dev/null 2> '" + err + "'";
    const int raw = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(raw)) << files[i].pointer;
    EXPECT_EQ(WEXITSTATUS(raw), 2) << files[i].pointer;
    std::ifstream in(err);
    const std::string message((std::istreambuf_iterator<char>(in)), {});
    EXPECT_NE(message.find(files[i].pointer), std::string::npos) << message;
    EXPECT_EQ(message.find("json.exception"), std::string::npos) << message;
  }
}

}  // namespace hostile_input_test
}  // namespace magbrush
