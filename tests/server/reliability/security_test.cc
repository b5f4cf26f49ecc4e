// Issue 14, security: the real `magbrush serve` binds loopback unless told otherwise; with a
// token, every mutating route of the route table (Api::routes(), not a list written here)
// refuses a request without it and accepts one with it; request paths and job ids never reach
// a file outside the data directory; the body, sweep and upload limits answer 413 with a
// message that names them; and an upload that is not an HDF5 file replaces nothing.
// The API runs on a real loopback socket over a real SQLite file; requests are raw bytes.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "jobs/canonical_spec.h"
#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/http/api.h"
#include "server/http/http_server.h"
#include "server/raw_http.h"
#include "server/serve_process.h"
#include "tests/server/http/test_api_options.h"

namespace magbrush {
namespace security_test {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::load_example;
using testing::raw_exchange;
using testing::RawReply;
using testing::TempDir;

constexpr const char* kToken = "s3cret-t0ken";
constexpr std::size_t kMaxBody = 16 * 1024;
constexpr std::size_t kMaxSweepJobs = 10;
constexpr std::size_t kMaxUpload = 64 * 1024;
// In files outside the data directory: no answer may ever contain them.
constexpr const char* kCanary = "canary-3f9c2a-outside-the-data-directory";
const std::string kHdf5Head("\x89HDF\r\n\x1a\n\0", 9);

std::string http_request(const std::string& method, const std::string& target,
                         const std::string& body, const std::string& token,
                         const std::string& content_type = "application/json") {
  std::string r = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!token.empty()) r += "Authorization: Bearer " + token + "\r\n";
  if (!content_type.empty()) r += "Content-Type: " + content_type + "\r\n";
  return r + "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

// The small scene over n run seeds: n distinct jobs.
json seed_sweep(int n) {
  return json{
      {"name", "seeds"},
      {"base", load_example("small.json")},
      {"axes", {{{"pointer", "/run/seed"}, {"range", {{"start", 1}, {"stop", n}, {"step", 1}}}}}}};
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    queue_ = std::make_unique<Queue>(dir_.file("magbrush.db"));
    ApiOptions o = testing::test_api_options(dir_);
    o.token = kToken;
    o.max_body_bytes = kMaxBody;
    o.max_sweep_jobs = kMaxSweepJobs;
    o.max_upload_bytes = kMaxUpload;
    ListenOptions l;
    l.port = 0;
    server_ = std::make_unique<ApiServer>(*queue_, o, l);
    port_ = server_->start();
    std::ofstream(dir_.file("secret.txt")) << kCanary << "\n";
    fs::create_directories(dir_.path() / "etc");
    std::ofstream(dir_.file("etc/passwd")) << kCanary << "\n";
  }
  void TearDown() override { server_->stop(); }

  RawReply send(const std::string& method, const std::string& target, const std::string& body,
                const std::string& token = kToken,
                const std::string& content_type = "application/json") {
    return raw_exchange(port_, http_request(method, target, body, token, content_type));
  }
  // A job claimed by a worker: its lease token.
  std::string claimed_lease() {
    const RawReply r = send("POST", "/api/v1/leases", R"({"worker": "w"})");
    EXPECT_EQ(r.status, 200) << r.body;
    return json::parse(r.body)["lease"].get<std::string>();
  }
  fs::path uploads() const { return dir_.path() / "data" / "uploads"; }

  TempDir dir_;
  std::unique_ptr<Queue> queue_;
  std::unique_ptr<ApiServer> server_;
  int port_ = 0;
};

// Every listening TCP socket of this machine on `port` with its local IPv4 address
// (/proc/net/tcp: local address as hex, state 0A = LISTEN).
std::vector<std::string> listening_addresses(int port) {
  std::vector<std::string> out;
  for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::istringstream f(line);
      std::string slot, local, remote, state;
      f >> slot >> local >> remote >> state;
      const auto colon = local.find(':');
      if (state != "0A" || colon == std::string::npos) continue;
      if (std::stoi(local.substr(colon + 1), nullptr, 16) == port)
        out.push_back(local.substr(0, colon));
    }
  }
  return out;
}

TEST(SecurityServe, BindsLoopbackOnlyUnlessTold) {
  TempDir dir;
  testing::ServeProcess serve(dir.path().string(), {"--workers", "0"});  // no --host
  EXPECT_EQ(serve.url().rfind("http://127.0.0.1:", 0), 0u) << serve.url();
  const int port = testing::port_of(serve.url());
  const auto addresses = listening_addresses(port);
  ASSERT_EQ(addresses.size(), 1u) << "sockets listening on port " << port;
  EXPECT_EQ(addresses[0], "0100007F");  // 127.0.0.1, little-endian hex: not 0.0.0.0 (00000000)
  // Every non-loopback IPv4 address of this machine refuses the connection.
  ifaddrs* ifs = nullptr;
  ASSERT_EQ(getifaddrs(&ifs), 0);
  int tried = 0;
  for (ifaddrs* i = ifs; i; i = i->ifa_next) {
    if (!i->ifa_addr || i->ifa_addr->sa_family != AF_INET) continue;
    sockaddr_in addr = *reinterpret_cast<sockaddr_in*>(i->ifa_addr);
    if ((ntohl(addr.sin_addr.s_addr) >> 24) == 127) continue;
    addr.sin_port = htons(std::uint16_t(port));
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    EXPECT_NE(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0)
        << "the server answers on " << inet_ntoa(addr.sin_addr);
    close(fd);
    ++tried;
  }
  freeifaddrs(ifs);
  std::printf("loopback-only: port %d listens on 127.0.0.1 only; %d other addresses refused\n",
              port, tried);
}

TEST_F(Security, EveryMutatingRouteOfTheTableNeedsTheToken) {
  ASSERT_EQ(send("POST", "/api/v1/sweeps", seed_sweep(3).dump()).status, 201);
  const std::string lease = claimed_lease();
  int mutating = 0, reads = 0;
  for (const RouteInfo& r : Api::routes()) {
    // The table's own flag: every method but GET mutates.
    EXPECT_EQ(r.mutating, r.method != "GET") << r.method << " " << r.path;
    std::string target = std::regex_replace(r.path, std::regex("\\{id\\}"), "2");
    target = std::regex_replace(target, std::regex("\\{lease\\}"), lease);
    const bool upload = r.method == "PUT";
    const std::string body = upload ? kHdf5Head + "bytes" : "{}";
    const std::string type = upload ? "application/x-hdf5" : "application/json";
    const RawReply none = send(r.method, target, body, "", type);
    const RawReply wrong = send(r.method, target, body, "not-the-token", type);
    if (r.mutating) {
      ++mutating;
      EXPECT_EQ(none.status, 401) << r.method << " " << target << ": " << none.body;
      EXPECT_EQ(wrong.status, 401) << r.method << " " << target << ": " << wrong.body;
      EXPECT_NE(none.body.find("\"unauthorized\""), std::string::npos) << none.body;
    } else {
      ++reads;
      EXPECT_NE(none.status, 401) << r.method << " " << target;  // reads stay open
    }
    const RawReply with = send(r.method, target, body, kToken, type);
    EXPECT_NE(with.status, 401) << r.method << " " << target << ": " << with.body;
    EXPECT_NE(with.status, 0) << r.method << " " << target << ": no answer";
  }
  std::printf("route table: %d mutating routes refused without the token, %d reads open\n",
              mutating, reads);
  EXPECT_GE(mutating, 7);  // jobs, job cancel/retry, sweeps, sweep cancel, the 5 lease routes
  EXPECT_GE(reads, 8);
  // Methods the table does not have for a path are no way around it either.
  for (const RouteInfo& r : Api::routes()) {
    for (const char* m : {"DELETE", "PATCH"}) {
      const std::string target = std::regex_replace(r.path, std::regex("\\{[a-z]+\\}"), "1");
      const RawReply x = send(m, target, "{}", "");
      EXPECT_GE(x.status, 400) << m << " " << target;
    }
  }
}

TEST_F(Security, PathsAndJobIdsNeverReachFilesOutsideTheDataDirectory) {
  ASSERT_EQ(send("POST", "/api/v1/jobs", load_example("small.json").dump()).status, 201);
  const std::string lease = claimed_lease();
  const std::vector<std::string> targets = {
      "/api/v1/jobs/../../secret.txt",
      "/api/v1/jobs/1/../../../secret.txt",
      "/api/v1/jobs/%2e%2e/%2e%2e/secret.txt",
      "/api/v1/jobs/%2E%2E%2F%2E%2E%2Fsecret.txt",
      "/api/v1/jobs/..%2f..%2fmagbrush.db/result",
      "/api/v1/jobs/1/result/../../../magbrush.db",
      "/../secret.txt",
      "/%2e%2e/secret.txt",
      "/static/..%2fsecret.txt",
      "/static/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
      "/etc/passwd",
      "//etc/passwd",
      "/api/v1//etc/passwd",
      "/jobs/..%2f..%2fsecret.txt/result.xdmf",
      "/jobs/%2e%2e/brush.png",
      "/jobs/../../secret.txt/series.csv",
      dir_.file("secret.txt"),  // an absolute path as the target
      "/api/v1/jobs/" + dir_.file("secret.txt"),
      "/api/v1/jobs/99999999999999999999999999/result",  // beyond 18 digits
      "/api/v1/jobs/999999999999999999/result",          // 18 digits: no such job
      "/api/v1/jobs/9223372036854775807/result",
      "/api/v1/jobs/-1/result",
      "/api/v1/jobs/-1",
      "/api/v1/jobs/1e3/result",
      "/api/v1/jobs/0x1/result",
      "/jobs/-1",
      "/jobs/99999999999999999999999999/field.png",
      "/api/v1/summary?sweep=../../secret.txt",
      "/api/v1/jobs/1/result",  // running: no result yet
  };
  for (const std::string& t : targets) {
    const RawReply r = send("GET", t, "", "");
    EXPECT_GE(r.status, 400) << t;
    EXPECT_LT(r.status, 500) << t << ": " << r.body;
    EXPECT_EQ(r.body.find(kCanary), std::string::npos) << t;
    EXPECT_EQ(r.body.find("SQLite format"), std::string::npos) << t;
  }
  // An upload whose lease names a path: the token pattern has no room for one.
  for (const std::string& t : std::vector<std::string>{
           "/api/v1/leases/..%2f..%2fsecret.txt/result", "/api/v1/leases/../../secret.txt/result",
           "/api/v1/leases/" + lease + "%2f..%2f..%2f..%2fsecret.txt/result"}) {
    const RawReply r = send("PUT", t, kHdf5Head + "overwrite", kToken, "application/x-hdf5");
    EXPECT_GE(r.status, 400) << t;
    EXPECT_LT(r.status, 500) << t << ": " << r.body;
  }
  std::ifstream in(dir_.file("secret.txt"));
  std::string kept;
  std::getline(in, kept);
  EXPECT_EQ(kept, kCanary);  // not overwritten
  std::printf("%zu hostile paths and ids: 4xx each, nothing outside the data directory\n",
              targets.size() + 3);
}

TEST_F(Security, BodySweepAndUploadLimitsAnswer413NamingTheLimit) {
  json big = load_example("small.json");
  big["description"] = std::string(kMaxBody, 'x');
  const RawReply body = send("POST", "/api/v1/jobs", big.dump());
  EXPECT_EQ(body.status, 413) << body.body;
  EXPECT_NE(body.body.find("body_too_large"), std::string::npos) << body.body;
  EXPECT_NE(body.body.find(std::to_string(kMaxBody)), std::string::npos) << body.body;

  const RawReply sweep = send("POST", "/api/v1/sweeps", seed_sweep(kMaxSweepJobs + 1).dump());
  EXPECT_EQ(sweep.status, 413) << sweep.body;
  EXPECT_NE(sweep.body.find("sweep_too_large"), std::string::npos) << sweep.body;
  EXPECT_NE(sweep.body.find(std::to_string(kMaxSweepJobs + 1)), std::string::npos) << sweep.body;
  EXPECT_EQ(send("POST", "/api/v1/sweeps", seed_sweep(kMaxSweepJobs).dump()).status, 201);

  const std::string lease = claimed_lease();
  const std::string over = kHdf5Head + std::string(kMaxUpload, 'x');
  const RawReply up =
      send("PUT", "/api/v1/leases/" + lease + "/result", over, kToken, "application/x-hdf5");
  EXPECT_EQ(up.status, 413) << up.body;
  EXPECT_NE(up.body.find(std::to_string(kMaxUpload)), std::string::npos) << up.body;
  EXPECT_TRUE(fs::is_empty(uploads()));  // nothing kept of it
  // The rows: one sweep of 10 jobs; the refused ones added nothing.
  EXPECT_EQ(queue_->row_counts()[0], 1);
  EXPECT_EQ(queue_->row_counts()[1], std::int64_t(kMaxSweepJobs));
}

TEST_F(Security, UploadsThatAreNotHdf5ReplaceNothing) {
  ASSERT_EQ(send("POST", "/api/v1/sweeps", seed_sweep(2).dump()).status, 201);
  const std::string lease = claimed_lease();
  const std::string url = "/api/v1/leases/" + lease + "/result";
  const auto put = [&](const std::string& bytes) {
    return send("PUT", url, bytes, kToken, "application/x-hdf5");
  };
  // Garbage, an empty body, a signature cut short, a bad superblock version, HDF5 text later
  // in the file: refused, and no upload is stored for the lease.
  const std::vector<std::string> garbage = {"not an HDF5 file", "", std::string("\x89HDF\r\n", 6),
                                            kHdf5Head.substr(0, 8) + "\x07...",
                                            "garbage" + kHdf5Head};
  for (const std::string& g : garbage) {
    const RawReply r = put(g);
    EXPECT_EQ(r.status, 422) << r.body;
    EXPECT_NE(r.body.find("invalid_result"), std::string::npos) << r.body;
    EXPECT_NE(r.body.find("not an HDF5 file"), std::string::npos) << r.body;
  }
  EXPECT_TRUE(fs::is_empty(uploads()));
  EXPECT_EQ(send("POST", url.substr(0, url.size() - 6) + "complete", R"({"summary": {}})").status,
            409);  // no result for the lease
  // A valid upload, then garbage and an oversized file for the same lease: the first stays.
  const std::string good = kHdf5Head + "the first, valid upload";
  ASSERT_EQ(put(good).status, 200);
  EXPECT_EQ(put("garbage").status, 422);
  EXPECT_EQ(put(kHdf5Head + std::string(kMaxUpload, 'y')).status, 413);
  const std::string base = "/api/v1/leases/" + lease;
  const RawReply done = send("POST", base + "/complete", R"({"summary": {"m": 1}})");
  ASSERT_EQ(done.status, 200) << done.body;
  const std::int64_t job = json::parse(done.body)["job_id"].get<std::int64_t>();
  const std::string result = "/api/v1/jobs/" + std::to_string(job) + "/result";
  EXPECT_EQ(send("GET", result, "", "").body, good);
  // The lease is over: an upload to it is refused and the stored result stays.
  EXPECT_GE(put(kHdf5Head + "late overwrite").status, 400);
  EXPECT_GE(put("late garbage").status, 400);
  EXPECT_EQ(send("GET", result, "", "").body, good);
  EXPECT_TRUE(fs::is_empty(uploads()));
}

}  // namespace security_test
}  // namespace magbrush
