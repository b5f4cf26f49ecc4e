#include "io/result_reader.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "io/result_writer.h"

namespace magbrush {
namespace result_reader_test {

namespace fs = std::filesystem;

class ResultReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("magbrush-reader-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "r.h5").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A brush-like result: carriers on the magnet sleeve near the nip (the default spec's
  // geometry: sleeve radius 10 mm), two snapshots and three potential snapshots.
  void write_result(bool with_potential) {
    ResultHeader h;
    h.creator_version = "test";
    h.box.lo = Vec3(0.008, -0.005, 0.0);
    h.box.hi = Vec3(0.0115, 0.005, 5e-4);
    h.box.periodic = {false, false, true};
    h.canonical_spec = nlohmann::json::object();  // all defaults
    h.write_xdmf = false;
    ResultWriter w(path_, h);
    for (int k = 0; k < 2; ++k) {
      ParticleStore p;
      for (int i = 0; i < 60; ++i) {
        const double a = (-0.1 + 0.2 * i / 59.0), r = 0.010 + 2.5e-5 + 5e-5 * (i % 3);
        p.add(Vec3(r * std::cos(a), r * std::sin(a), 2.5e-4), 2.5e-5, 5000.0);
        p.velocity.back() = Vec3(0.0, 0.24 * (0.5 + i / 59.0), 0.0);  // 0.5 .. 1.5 v_s
        p.id.back() = i;
      }
      w.append_snapshot(100 * k, 1e-6 * k, p);
    }
    if (with_potential) {
      Grid2DInfo g{
          .nx = 40, .ny = 50, .x_min_m = 0.0099, .y_min_m = -0.002, .dx_m = 1e-5, .dy_m = 8e-5};
      std::vector<double> phi(40 * 50);
      for (int j = 0; j < 50; ++j) {
        for (int i = 0; i < 40; ++i) phi[j * 40 + i] = 1300.0 * i / 39.0;  // 0 V .. 1300 V
      }
      for (int k = 0; k < 3; ++k) w.append_potential(50 * k, 0.5e-6 * k, g, phi);
    }
    w.finish({{"carriers_in_nip_mean", 12.5}});
  }

  struct Run {
    int status;
    std::string err;
  };
  Run render(const std::string& args) {
    const std::string err = (dir_ / "err.txt").string();
    const std::string cmd = std::string("'") + MAGBRUSH_BINARY + "' render '" + path_ + "' " +
                            args + " > /dev/null 2> '" + err + "'";
    const int raw = std::system(cmd.c_str());
    std::ifstream in(err);
    std::stringstream s;
    s << in.rdbuf();
    return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, s.str()};
  }

  fs::path dir_;
  std::string path_;
};

TEST_F(ResultReaderTest, ReadsSnapshotsSummaryAndNearestPotential) {
  write_result(true);
  const ResultReader r(path_);
  EXPECT_EQ(r.status(), "complete");
  EXPECT_EQ(r.snapshot_count(), 2);
  EXPECT_EQ(r.summary()["carriers_in_nip_mean"], 12.5);
  EXPECT_EQ(r.job_spec(), nlohmann::json::object());
  const SnapshotView last = r.snapshot(-1);
  EXPECT_EQ(last.index, 1);
  EXPECT_EQ(last.step, 100);
  ASSERT_EQ(last.position_m.size(), 60u);
  EXPECT_EQ(last.velocity_m_per_s[59].y(), 0.24 * 1.5);
  EXPECT_EQ(last.radius_m[0], 2.5e-5);
  EXPECT_THROW(r.snapshot(2), Error);
  EXPECT_THROW(r.snapshot(-3), Error);
  // Potential snapshots at 0, 0.5 and 1 us: nearest to 0.7 us is the one at 0.5 us.
  const auto p = r.potential_near(0.7e-6);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->step, 50);
  EXPECT_EQ(p->grid.nx, 40);
  EXPECT_EQ(p->potential_V.size(), 2000u);
}

TEST_F(ResultReaderTest, RefusesHdf5FilesThatAreNotResults) {
  H5File::create(path_).write_scalar("x", 1.0);
  EXPECT_THROW(ResultReader{path_}, Error);
}

TEST_F(ResultReaderTest, RenderCommandDrawsVelocityPngAndPotentialSvg) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "the magbrush executable is built with the tests";
  write_result(true);
  const std::string png = (dir_ / "brush.png").string(), svg = (dir_ / "phi.svg").string();
  Run run = render("--snapshot 1 -o '" + png + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  std::ifstream in(png, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_GT(fs::file_size(png), 2000u);
  run = render("--view potential -o '" + svg + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  std::ifstream s(svg);
  std::stringstream text;
  text << s.rdbuf();
  EXPECT_NE(text.str().find("<svg"), std::string::npos);
}

TEST_F(ResultReaderTest, RenderCommandRefusesMissingSnapshotsAndPotentials) {
  ASSERT_TRUE(fs::exists(MAGBRUSH_BINARY)) << "the magbrush executable is built with the tests";
  write_result(false);
  Run run = render("--snapshot 5 -o '" + (dir_ / "x.png").string() + "'");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("2 snapshots"), std::string::npos) << run.err;
  run = render("--view potential -o '" + (dir_ / "x.png").string() + "'");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("no potential"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.png"));
}

}  // namespace result_reader_test
}  // namespace magbrush
