// The uploads of leases that ended without completing (a worker killed between its upload and its
// completion) are removed by a claim; since issue 14 a claim lists the upload directory only at
// the server's first claim, after a lease ended, or a second after the last listing. A real
// server on a free loopback port, a real SQLite file, HTTP clients playing the workers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "jobs/canonical_spec.h"
#include "jobs/example_specs.h"
#include "jobs/temp_dir.h"
#include "server/http/http_server.h"
#include "tests/server/http/test_api_options.h"

namespace magbrush {
namespace lease_uploads_test {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::load_example;
using testing::TempDir;

const std::string kHdf5Bytes("\x89HDF\r\n\x1a\n\0placeholder", 20);

class LeaseUploads : public ::testing::Test {
 protected:
  void start(double lease_s) {
    QueueOptions qo;
    qo.lease_s = lease_s;
    queue_ = std::make_unique<Queue>(dir_.file("magbrush.db"), qo);
    ApiOptions o = testing::test_api_options(dir_);
    ListenOptions l;
    l.port = 0;
    server_ = std::make_unique<ApiServer>(*queue_, o, l);
    server_->start();
    client_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
  }
  void TearDown() override {
    if (server_) server_->stop();
  }
  void submit(int jobs) {
    const json sweep{
        {"name", "seeds"},
        {"base", load_example("small.json")},
        {"axes",
         {{{"pointer", "/run/seed"}, {"range", {{"start", 1}, {"stop", jobs}, {"step", 1}}}}}}};
    auto r = client_->Post("/api/v1/sweeps", sweep.dump(), "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
  // The lease token of a claim, "" when none was given.
  std::string claim() {
    auto r = client_->Post("/api/v1/leases", R"({"worker": "w"})", "application/json");
    if (!r || r->status != 200) return "";
    return json::parse(r->body)["lease"].get<std::string>();
  }
  fs::path uploads() const { return fs::path(dir_.file("data")) / "uploads"; }

  TempDir dir_;
  std::unique_ptr<Queue> queue_;
  std::unique_ptr<ApiServer> server_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(LeaseUploads, AnUploadOfAnExpiredLeaseIsRemovedByTheNextClaimAndALiveOneStays) {
  start(/*lease_s=*/0.5);
  submit(3);
  const std::string dead = claim();
  ASSERT_FALSE(dead.empty());
  auto put = client_->Put(("/api/v1/leases/" + dead + "/result").c_str(), kHdf5Bytes,
                          "application/octet-stream");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 200) << put->body;
  const fs::path file = uploads() / (dead + ".h5");
  ASSERT_TRUE(fs::exists(file));
  // Another claim while the lease lives: the upload of a completion in flight stays.
  ASSERT_FALSE(claim().empty());
  EXPECT_TRUE(fs::exists(file));
  // The worker "died": its lease expires, and the claim that ends it removes the upload.
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  claim();
  EXPECT_FALSE(fs::exists(file));
  EXPECT_GE(queue_->leases_ended(), 1u);
}

TEST_F(LeaseUploads, TheFirstClaimRemovesAnUploadThatAKilledServerLeft) {
  fs::create_directories(fs::path(dir_.file("data")) / "uploads");
  const fs::path left = fs::path(dir_.file("data")) / "uploads" / "0123456789abcdef.h5";
  std::ofstream(left) << kHdf5Bytes;
  start(/*lease_s=*/30.0);
  submit(1);
  ASSERT_TRUE(fs::exists(left));
  ASSERT_FALSE(claim().empty());
  EXPECT_FALSE(fs::exists(left));
  EXPECT_EQ(queue_->leases_ended(), 0u);  // no lease ended: the first claim looked anyway
}

}  // namespace lease_uploads_test
}  // namespace magbrush
