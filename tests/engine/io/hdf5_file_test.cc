#include "io/hdf5_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"

namespace magbrush {
namespace hdf5_file_test {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class Hdf5File : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("magbrush-io-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

TEST_F(Hdf5File, DoubleDatasetOfAnyShapeRoundTripsBitExactly) {
  std::vector<double> v(2 * 3 * 4);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = 0.1 * static_cast<double>(i) - 1e-300;
  {
    H5File f = H5File::create(path("a.h5"));
    f.write("cube", v, {2, 3, 4});
    f.write_scalar("pi", 3.14159);
  }
  H5File f = H5File::open_read_only(path("a.h5"));
  H5Dataset d = f.open_dataset("cube");
  EXPECT_EQ(d.shape(), (std::vector<hsize_t>{2, 3, 4}));
  EXPECT_EQ(d.read_doubles(), v);  // stored as IEEE f64: exact
  EXPECT_TRUE(f.open_dataset("pi").shape().empty());
  EXPECT_EQ(f.read_doubles("pi"), std::vector<double>{3.14159});
}

TEST_F(Hdf5File, Int64DatasetKeepsValuesBeyondDoublePrecision) {
  const std::vector<std::int64_t> v = {0, -1, (std::int64_t{1} << 62) + 1, 42};
  {
    H5File f = H5File::create(path("i.h5"));
    f.write("steps", v, {4});
  }
  H5File f = H5File::open_read_only(path("i.h5"));
  EXPECT_EQ(f.read_int64s("steps"), v);
}

TEST_F(Hdf5File, CompressedChunkedDatasetRoundTripsAndIsSmaller) {
  std::vector<double> zeros(100000, 0.0);
  {
    H5File f = H5File::create(path("plain.h5"));
    f.write("z", zeros, {100, 1000});
  }
  {
    H5File f = H5File::create(path("gz.h5"));
    f.write("z", zeros, {100, 1000}, {.chunk = {10, 1000}, .deflate_level = 6});
  }
  H5File f = H5File::open_read_only(path("gz.h5"));
  EXPECT_EQ(f.read_doubles("z"), zeros);
  // 800 kB of zeros compress to a few kB; the contiguous file holds them all.
  EXPECT_LT(fs::file_size(path("gz.h5")) * 20, fs::file_size(path("plain.h5")));
}

TEST_F(Hdf5File, StringDatasetAndAttributesRoundTrip) {
  const std::string json = R"({"run": {"dt_s": 1e-08}, "name": "ünïcode"})";
  {
    H5File f = H5File::create(path("s.h5"));
    H5Group g = f.create_group("parameters");
    H5Dataset d = g.write_string("job_spec", json);
    d.set_attribute("format", "json");
    g.set_attribute("count", 10000);
    g.set_attribute("ratio", 0.45);
    const std::vector<double> box = {1.0, 2.0, 3.0};
    g.set_attribute("box", std::span<const double>(box));
    H5Dataset x = g.write_scalar("gap", 3e-4);
    x.set_units("m");
    f.set_attribute("creator", "magbrush");
  }
  H5File f = H5File::open_read_only(path("s.h5"));
  H5Group g = f.open_group("parameters");
  EXPECT_EQ(g.read_string("job_spec"), json);
  EXPECT_EQ(g.open_dataset("job_spec").attribute_string("format"), "json");
  EXPECT_EQ(g.attribute_int64("count"), 10000);
  EXPECT_EQ(g.attribute_double("ratio"), 0.45);
  EXPECT_EQ(g.attribute_doubles("box"), (std::vector<double>{1.0, 2.0, 3.0}));
  EXPECT_EQ(g.open_dataset("gap").attribute_string("units"), "m");
  EXPECT_EQ(f.attribute_string("creator"), "magbrush");
  EXPECT_TRUE(g.has_attribute("ratio"));
  EXPECT_FALSE(g.has_attribute("missing"));
}

TEST_F(Hdf5File, AttributeIsReplacedWhenSetTwice) {
  H5File f = H5File::create(path("r.h5"));
  f.set_attribute("version", "1.0");
  f.set_attribute("version", 2.5);
  EXPECT_EQ(f.attribute_double("version"), 2.5);
}

TEST_F(Hdf5File, ExtendableDatasetGrowsByAppendedRows) {
  {
    H5File f = H5File::create(path("e.h5"));
    H5Dataset d = f.create_extendable("pos", H5Group::ElementType::kDouble, {2, 3}, 4);
    EXPECT_EQ(d.shape(), (std::vector<hsize_t>{0, 2, 3}));
    const std::vector<double> a = {1, 2, 3, 4, 5, 6},
                              b = {7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};
    d.append(a, 1);
    d.append(b, 2);
    H5Dataset s = f.create_extendable("step", H5Group::ElementType::kInt64, {});
    const std::vector<std::int64_t> steps = {0, 100, 200};
    s.append(steps, 3);
    EXPECT_THROW(d.append(a, 2), Error);  // 6 values are not 2 rows of 6
  }
  H5File f = H5File::open_read_only(path("e.h5"));
  EXPECT_EQ(f.open_dataset("pos").shape(), (std::vector<hsize_t>{3, 2, 3}));
  const auto all = f.read_doubles("pos");
  ASSERT_EQ(all.size(), 18u);
  EXPECT_EQ(all.front(), 1.0);
  EXPECT_EQ(all.back(), 18.0);
  EXPECT_EQ(f.read_int64s("step"), (std::vector<std::int64_t>{0, 100, 200}));
}

TEST_F(Hdf5File, RequireGroupCreatesParentsAndContainsWalksPaths) {
  H5File f = H5File::create(path("g.h5"));
  f.require_group("particles/carriers/position");
  EXPECT_TRUE(f.contains("particles"));
  EXPECT_TRUE(f.contains("particles/carriers/position"));
  EXPECT_FALSE(f.contains("particles/toner"));
  EXPECT_FALSE(f.contains("nothing/below"));
  H5Group c = f.require_group("particles/carriers");  // exists: opened, not recreated
  EXPECT_EQ(c.path(), "/particles/carriers");
  EXPECT_EQ(c.members(), std::vector<std::string>{"position"});
}

TEST_F(Hdf5File, ErrorsNameFileAndObject) {
  H5File f = H5File::create(path("err.h5"));
  f.write_scalar("x", 1.0);
  try {
    f.open_dataset("particles/missing");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kIo);
    const std::string what = e.what();
    EXPECT_NE(what.find("/particles/missing"), std::string::npos) << what;
    EXPECT_NE(what.find("err.h5"), std::string::npos) << what;
  }
  EXPECT_THROW(f.write_scalar("x", 2.0), Error);  // already exists
  EXPECT_THROW(f.attribute_double("absent"), Error);
  EXPECT_THROW(f.read_int64s("x"), Error);  // not integer data
  const std::vector<double> three = {1, 2, 3};
  EXPECT_THROW(f.write("bad", three, {2, 2}), Error);  // 3 values, shape of 4
}

TEST_F(Hdf5File, OpeningMissingOrNonHdf5FileFailsWithItsPath) {
  try {
    H5File::open_read_only(path("absent.h5"));
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), Code::kIo);
    EXPECT_NE(std::string(e.what()).find("absent.h5"), std::string::npos) << e.what();
  }
  std::ofstream(path("text.h5")) << "not hdf5\n";
  EXPECT_THROW(H5File::open_read_only(path("text.h5")), Error);
}

TEST_F(Hdf5File, AtomicFileAppearsOnlyAfterCommit) {
  const std::string final_path = path("result.h5");
  {
    AtomicFile a(final_path);
    EXPECT_EQ(a.temp_path(), final_path + ".tmp-" + std::to_string(::getpid()));
    H5Group g = a.file().create_group("h5md");  // a handle still open at commit
    g.set_attribute("version", 1);
    EXPECT_TRUE(fs::exists(a.temp_path()));
    EXPECT_FALSE(fs::exists(final_path));
    a.commit();
    EXPECT_FALSE(fs::exists(a.temp_path()));
  }
  ASSERT_TRUE(fs::exists(final_path));
  H5File f = H5File::open_read_only(final_path);
  EXPECT_EQ(f.open_group("h5md").attribute_int64("version"), 1);
}

TEST_F(Hdf5File, AtomicFileWithoutCommitLeavesNothing) {
  const std::string final_path = path("failed.h5");
  std::string temp;
  {
    AtomicFile a(final_path);
    temp = a.temp_path();
    a.file().write_scalar("partial", 1.0);
  }
  EXPECT_FALSE(fs::exists(temp));
  EXPECT_FALSE(fs::exists(final_path));
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(Hdf5File, AtomicFileCommitReplacesOldResult) {
  const std::string final_path = path("r.h5");
  std::ofstream(final_path) << "old";
  AtomicFile a(final_path);
  a.file().write_scalar("new", 2.0);
  a.commit();
  EXPECT_EQ(H5File::open_read_only(final_path).read_doubles("new"), std::vector<double>{2.0});
}

}  // namespace hdf5_file_test
}  // namespace magbrush
