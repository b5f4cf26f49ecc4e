#include "io/result_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "io/checkpoint.h"
#include "io/xdmf.h"

namespace magbrush {
namespace result_writer_test {

namespace fs = std::filesystem;

class ResultWriterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("magbrush-result-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "run.h5").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  static ResultHeader header() {
    ResultHeader h;
    h.creator_version = "0.1.0";
    h.creator_git_revision = "abc123";
    h.box.lo = Vec3(-0.012, -0.012, 0.0);
    h.box.hi = Vec3(0.012, 0.012, 5e-4);
    h.box.periodic = {false, false, true};
    h.canonical_spec = {{"run", {{"dt_s", 1e-8}}}};
    h.deflate_level = 4;
    return h;
  }

  // Three particles whose state encodes the step, so rows can be told apart.
  static ParticleStore particles(std::int64_t step) {
    ParticleStore p;
    for (int i = 0; i < 3; ++i) p.add(Vec3(1e-3 * i, 0.0, 1e-4), 2.5e-5, 5000.0);
    for (int i = 0; i < 3; ++i) {
      const double s = static_cast<double>(step);
      p.velocity[i] = Vec3(s, i, 0.0);
      p.angular_velocity[i] = Vec3(0.0, 0.0, -s);
      p.magnetic_moment[i] = Vec3(1e-9 * s, 0.0, 0.0);
      p.id[i] = 10 + i;
    }
    return p;
  }

  fs::path dir_;
  std::string path_;
};

TEST_F(ResultWriterTest, WritesH5mdLayoutThatReadsBack) {
  {
    ResultWriter w(path_, header());
    EXPECT_FALSE(fs::exists(path_));  // nothing at the result path before finish
    for (std::int64_t step : {0, 100, 200}) {
      w.append_snapshot(step, 1e-8 * static_cast<double>(step), particles(step));
      w.append_scalar("carriers_in_nip", step, 1e-8 * static_cast<double>(step),
                      static_cast<double>(step) / 100.0, "");
      const std::vector<double> profile = {1.0, 2.0, static_cast<double>(step)};
      w.append_vector("brush_velocity_profile", step, 1e-8 * static_cast<double>(step), profile,
                      "m s-1");
    }
    w.write_engine({{"threads", 2}}, {{"total", 1.5}, {"forces", 1.0}});
    w.finish({{"carriers_in_nip_mean", 1.0}, {"steps", 200}, {"converged", true}});
  }
  ASSERT_TRUE(fs::exists(path_));
  const H5File f = H5File::open_read_only(path_);
  EXPECT_EQ(f.attribute_string("magbrush_status"), "complete");
  EXPECT_EQ(f.open_group("h5md").attribute_int64s("version"), (std::vector<std::int64_t>{1, 1}));
  EXPECT_EQ(f.open_group("h5md/creator").attribute_string("name"), "magbrush");
  EXPECT_EQ(f.open_group("h5md/creator").attribute_string("version"), "0.1.0");
  EXPECT_EQ(f.open_group("h5md/author").attribute_string("name"), "magbrush");

  const H5Group box = f.open_group("particles/carriers/box");
  EXPECT_EQ(box.attribute_int64("dimension"), 3);
  EXPECT_EQ(box.attribute_strings("boundary"),
            (std::vector<std::string>{"none", "none", "periodic"}));
  const std::vector<double> edges = box.read_doubles("edges");
  ASSERT_EQ(edges.size(), 3u);
  EXPECT_DOUBLE_EQ(edges[0], 0.024);
  EXPECT_DOUBLE_EQ(edges[2], 5e-4);

  const H5Group c = f.open_group("particles/carriers");
  EXPECT_EQ(c.open_dataset("position/value").shape(), (std::vector<hsize_t>{3, 3, 3}));
  EXPECT_EQ(c.read_int64s("position/step"), (std::vector<std::int64_t>{0, 100, 200}));
  EXPECT_EQ(c.read_doubles("position/time"), (std::vector<double>{0.0, 1e-6, 2e-6}));
  EXPECT_EQ(c.open_dataset("position/value").attribute_string("units"), "m");
  EXPECT_EQ(c.open_dataset("velocity/value").attribute_string("units"), "m s-1");
  EXPECT_EQ(c.open_dataset("position/time").attribute_string("units"), "s");
  const std::vector<double> v = c.read_doubles("velocity/value");  // [T][N][3]
  EXPECT_EQ(v[(2 * 3 + 1) * 3 + 0], 200.0);                        // snapshot 2, particle 1, x
  EXPECT_EQ(v[(2 * 3 + 1) * 3 + 1], 1.0);
  EXPECT_EQ(c.read_doubles("radius/value"), std::vector<double>(9, 2.5e-5));
  EXPECT_EQ(c.read_int64s("id/value"),
            (std::vector<std::int64_t>{10, 11, 12, 10, 11, 12, 10, 11, 12}));
  EXPECT_TRUE(c.contains("magnetic_moment/value"));
  EXPECT_FALSE(c.contains("force"));  // not asked for

  const H5Group o = f.open_group("observables");
  EXPECT_EQ(o.read_doubles("carriers_in_nip/value"), (std::vector<double>{0.0, 1.0, 2.0}));
  EXPECT_EQ(o.open_dataset("brush_velocity_profile/value").shape(), (std::vector<hsize_t>{3, 3}));

  EXPECT_EQ(nlohmann::json::parse(f.read_string("parameters/job_spec")), header().canonical_spec);
  const H5Group s = f.open_group("parameters/summary");
  EXPECT_EQ(s.attribute_double("carriers_in_nip_mean"), 1.0);
  EXPECT_EQ(s.attribute_int64("steps"), 200);
  EXPECT_EQ(s.attribute_int64("converged"), 1);
  EXPECT_EQ(nlohmann::json::parse(f.read_string("parameters/summary_json"))["steps"], 200);
  EXPECT_EQ(f.open_group("engine/timings").attribute_double("total"), 1.5);
}

TEST_F(ResultWriterTest, AbandonedWriterLeavesNoFile) {
  {
    ResultWriter w(path_, header());
    w.append_snapshot(0, 0.0, particles(0));
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

// The full-scene benchmark writes a checkpoint only to time it: discard() must take the partial
// file and the checkpoint's copy (`.resume`) with it, where the destructor alone leaves the copy.
TEST_F(ResultWriterTest, DiscardedWriterLeavesNeitherFileNorCheckpointCopy) {
  {
    ResultWriter w(path_, header());
    w.append_snapshot(0, 0.0, particles(0));
    Checkpoint c;
    c.step = 7;
    c.time_s = 7e-8;
    for (int i = 0; i < 3; ++i) {
      c.id.push_back(10 + i);
      c.position_m.emplace_back(1e-3 * i, 0.0, 1e-4);
      c.velocity_m_per_s.emplace_back(0.0, 0.0, 0.0);
      c.angular_velocity_rad_per_s.emplace_back(0.0, 0.0, 0.0);
      c.radius_m.push_back(2.5e-5);
    }
    w.write_checkpoint(c);
    EXPECT_TRUE(fs::exists(path_ + ".resume"));
    w.discard();
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(ResultWriterTest, FailedRunIsKeptUnderAFailedNameWithTheReason) {
  {
    ResultWriter w(path_, header());
    w.append_snapshot(0, 0.0, particles(0));
    w.fail(Error(Code::kNonFinite, "velocity is NaN", Where{.step = 1234, .particle = 7}));
  }
  EXPECT_FALSE(fs::exists(path_));
  const std::string failed = ResultWriter::failed_path(path_);
  EXPECT_EQ(failed, (dir_ / "run.failed.h5").string());
  const H5File f = H5File::open_read_only(failed);
  EXPECT_EQ(f.attribute_string("magbrush_status"), "failed");
  EXPECT_EQ(f.attribute_string("magbrush_error_code"), "non_finite");
  EXPECT_EQ(f.attribute_int64("magbrush_error_step"), 1234);
  EXPECT_NE(f.attribute_string("magbrush_error_message").find("NaN"), std::string::npos);
}

TEST_F(ResultWriterTest, ParticleCountMustNotChange) {
  ResultWriter w(path_, header());
  w.append_snapshot(0, 0.0, particles(0));
  ParticleStore more = particles(1);
  more.add(Vec3::Zero(), 2.5e-5, 5000.0);
  EXPECT_THROW(w.append_snapshot(1, 1e-8, more), Error);
}

TEST_F(ResultWriterTest, PotentialSnapshotsCarryTheirGrid) {
  Grid2DInfo g{.nx = 4, .ny = 2, .x_min_m = 0.01, .y_min_m = -1e-3, .dx_m = 1e-5, .dy_m = 2e-5};
  std::vector<double> phi(8);
  for (int i = 0; i < 8; ++i) phi[i] = 100.0 * i;
  {
    ResultWriter w(path_, header());
    w.append_potential(0, 0.0, g, phi);
    w.append_potential(10, 1e-7, g, phi);
    Grid2DInfo other = g;
    other.nx = 5;
    std::vector<double> phi5(10, 0.0);
    EXPECT_THROW(w.append_potential(20, 2e-7, other, phi5), Error);
    w.finish(nlohmann::json::object());
  }
  const H5File f = H5File::open_read_only(path_);
  const H5Group p = f.open_group("fields/potential");
  EXPECT_EQ(p.open_dataset("value").shape(), (std::vector<hsize_t>{2, 2, 4}));
  EXPECT_EQ(p.open_dataset("value").attribute_string("units"), "V");
  EXPECT_EQ(p.attribute_double("dy_m"), 2e-5);
  EXPECT_EQ(p.read_int64s("step"), (std::vector<std::int64_t>{0, 10}));
}

TEST_F(ResultWriterTest, XdmfSidecarDescribesEverySnapshot) {
  {
    ResultWriter w(path_, header());
    for (std::int64_t step : {0, 50}) w.append_snapshot(step, 1e-8 * step, particles(step));
    Grid2DInfo g{.nx = 3, .ny = 2, .x_min_m = 0.0, .y_min_m = 0.0, .dx_m = 1.0, .dy_m = 1.0};
    w.append_potential(0, 0.0, g, std::vector<double>(6, 1.0));
    w.finish(nlohmann::json::object());
  }
  const std::string xdmf_file = ResultWriter::xdmf_path(path_);
  EXPECT_EQ(xdmf_file, (dir_ / "run.xdmf").string());
  std::ifstream in(xdmf_file);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string x = ss.str();
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (auto pos = x.find(what); pos != std::string::npos; pos = x.find(what, pos + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("CollectionType=\"Temporal\""), 2u);  // carriers and potential
  EXPECT_EQ(count("TopologyType=\"Polyvertex\" NumberOfElements=\"3\""), 2u);
  EXPECT_EQ(count("<Time Value=\"5e-07\"/>"), 1u);
  EXPECT_EQ(count("run.h5:/particles/carriers/position/value"), 2u);
  EXPECT_EQ(count("Name=\"velocity\" AttributeType=\"Vector\""), 2u);
  EXPECT_EQ(count("Name=\"radius\" AttributeType=\"Scalar\""), 2u);
  // Hyperslab of snapshot 1: start (1 0 0), stride (1 1 1), count (1 3 3) of a 2 x 3 x 3 set.
  // position + velocity, angular_velocity, magnetic_moment (force is off)
  EXPECT_EQ(count(">1 0 0 1 1 1 1 3 3</DataItem>"), 4u);
  EXPECT_EQ(count("TopologyType=\"2DCoRectMesh\" Dimensions=\"2 3\""), 1u);
  EXPECT_EQ(x.find("tmp-"), std::string::npos);  // refers to the final name
}

TEST_F(ResultWriterTest, H5dumpReadsTheResult) {
  ASSERT_EQ(std::system("command -v h5dump > /dev/null 2>&1"), 0)
      << "h5dump (hdf5-tools) is installed by scripts/setup";
  {
    ResultWriter w(path_, header());
    w.append_snapshot(0, 0.0, particles(0));
    w.finish({{"x", 1.0}});
  }
  const std::string out = (dir_ / "dump.txt").string();
  ASSERT_EQ(std::system(("h5dump -H '" + path_ + "' > '" + out + "' 2>&1").c_str()), 0);
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_NE(ss.str().find("GROUP \"h5md\""), std::string::npos) << ss.str();
  EXPECT_NE(ss.str().find("DATASET \"value\""), std::string::npos);
}

}  // namespace result_writer_test
}  // namespace magbrush
