#include "io/checkpoint.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <random>
#include <sstream>

#include "core/error.h"
#include "io/result_writer.h"

namespace magbrush {
namespace checkpoint_test {

namespace fs = std::filesystem;

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("magbrush-ckpt-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  static Checkpoint sample(std::size_t n, std::size_t contacts, std::int64_t step) {
    Checkpoint c;
    c.step = step;
    c.time_s = 1e-8 * static_cast<double>(step);
    for (std::size_t i = 0; i < n; ++i) {
      const double x = static_cast<double>(i) + 0.1 * static_cast<double>(step);
      c.id.push_back(static_cast<std::int64_t>(i));
      c.position_m.emplace_back(x, -x, 1e-4);
      c.velocity_m_per_s.emplace_back(0.24, 1.0 / 3.0, -x);
      c.angular_velocity_rad_per_s.emplace_back(0.0, 0.0, 1e3 * x);
      c.radius_m.push_back(2.5e-5);
    }
    for (std::size_t k = 0; k < contacts; ++k) {
      c.contact_pairs.push_back(static_cast<std::int64_t>(k));
      c.contact_pairs.push_back(k == 0 ? -1 : static_cast<std::int64_t>(k + 1));  // -1: a wall
      c.contact_tangential_m.emplace_back(1e-9 * static_cast<double>(k), 0.0, -1e-10);
    }
    std::mt19937_64 rng(42);
    rng.discard(static_cast<unsigned long long>(step));
    std::ostringstream s;
    s << rng;
    c.rng_state = s.str();
    c.extra["dipole_moments"] = std::vector<double>(3 * n, 1e-9);
    return c;
  }

  fs::path dir_;
};

TEST_F(CheckpointTest, RoundTripsEveryFieldExactly) {
  const Checkpoint c = sample(5, 3, 1000);
  {
    H5File f = H5File::create(path("c.h5"));
    write_checkpoint(f, c);
  }
  const H5File f = H5File::open_read_only(path("c.h5"));
  ASSERT_TRUE(has_checkpoint(f));
  const Checkpoint r = read_checkpoint(f);
  EXPECT_EQ(r, c);  // bit-exact: doubles stored as IEEE f64
  // The random engine continues where it stopped.
  std::mt19937_64 a, b(42);
  std::istringstream(r.rng_state) >> a;
  b.discard(1000);
  EXPECT_EQ(a(), b());
}

TEST_F(CheckpointTest, RewritingReplacesContentAndDoesNotGrowTheFile) {
  H5File f = H5File::create(path("c.h5"));
  write_checkpoint(f, sample(200, 50, 1));
  f.flush();
  const auto size_after_first = fs::file_size(path("c.h5"));
  for (std::int64_t s = 2; s < 12; ++s) write_checkpoint(f, sample(200, 40 + s, s));
  write_checkpoint(f, sample(200, 10, 12));  // fewer contacts: datasets shrink
  Checkpoint last = sample(200, 10, 12);
  last.extra.clear();
  write_checkpoint(f, last);  // dropped extras disappear
  f.flush();
  EXPECT_EQ(read_checkpoint(f), last);
  // In-place rewrites: the file stays within a small factor of one checkpoint.
  EXPECT_LT(fs::file_size(path("c.h5")), 2 * size_after_first);
}

TEST_F(CheckpointTest, InconsistentArraysAreRefused) {
  H5File f = H5File::create(path("c.h5"));
  Checkpoint c = sample(3, 2, 0);
  c.radius_m.pop_back();
  EXPECT_THROW(write_checkpoint(f, c), Error);
  c = sample(3, 2, 0);
  c.contact_pairs.push_back(1);
  EXPECT_THROW(write_checkpoint(f, c), Error);
  EXPECT_FALSE(has_checkpoint(f));
  EXPECT_THROW(read_checkpoint(f), Error);
}

// A run interrupted after a checkpoint resumes into a file equal to an uninterrupted run's.
TEST_F(CheckpointTest, ResumedResultEqualsUninterruptedResult) {
  ResultHeader h;
  h.creator_version = "test";
  h.box.hi = Vec3(1.0, 1.0, 1.0);
  h.canonical_spec = {{"seed", 1}};
  h.write_xdmf = false;
  auto state = [](std::int64_t step) {
    ParticleStore p;
    for (int i = 0; i < 4; ++i) p.add(Vec3(0.1 * i + 1e-3 * step, 0.5, 0.5), 0.01, 1000.0);
    for (int i = 0; i < 4; ++i) p.id[i] = i;
    return p;
  };
  // The "engine": snapshots every 10 steps, observables every 5, a checkpoint at step 30.
  auto run = [&](ResultWriter& w, std::int64_t from, std::int64_t to, bool checkpoint) {
    for (std::int64_t s = from; s <= to; ++s) {
      if (checkpoint && s == 30) {
        Checkpoint c;
        c.step = s;
        c.time_s = 1e-3 * s;
        const ParticleStore p = state(s);
        c.id = p.id;
        c.position_m = p.position;
        c.velocity_m_per_s = p.velocity;
        c.angular_velocity_rad_per_s = p.angular_velocity;
        c.radius_m = p.radius;
        w.write_checkpoint(c);
      }
      if (s % 10 == 0) w.append_snapshot(s, 1e-3 * s, state(s));
      if (s % 5 == 0) w.append_scalar("n", s, 1e-3 * s, static_cast<double>(s * s), "");
    }
  };
  const std::string whole = path("whole.h5"), resumed = path("resumed.h5");
  {
    ResultWriter w(whole, h);
    run(w, 0, 60, false);
    w.finish({{"done", 1}});
  }
  // First process: runs to step 47 (past the checkpoint at 30), then "dies" without cleanup.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ResultWriter w(resumed, h);
    run(w, 0, 47, true);
    w.file().flush();
    _exit(0);  // no destructors: the temporary file stays, as after a crash
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_EQ(AtomicFile::partial_files(resumed).size(), 1u);
  {
    std::unique_ptr<ResultWriter> w = ResultWriter::resume(resumed);
    ASSERT_NE(w, nullptr);
    ASSERT_TRUE(w->resumed_from().has_value());
    EXPECT_EQ(w->resumed_from()->step, 30);
    run(*w, w->resumed_from()->step, 60, false);
    w->finish({{"done", 1}});
  }
  EXPECT_TRUE(AtomicFile::partial_files(resumed).empty());
  const H5File a = H5File::open_read_only(whole), b = H5File::open_read_only(resumed);
  for (const char* ds : {"particles/carriers/position/value", "particles/carriers/position/time",
                         "observables/n/value", "observables/n/time"}) {
    SCOPED_TRACE(ds);
    EXPECT_EQ(a.read_doubles(ds), b.read_doubles(ds));
  }
  EXPECT_EQ(a.read_int64s("observables/n/step"), b.read_int64s("observables/n/step"));
  EXPECT_EQ(b.read_int64s("particles/carriers/position/step"),
            (std::vector<std::int64_t>{0, 10, 20, 30, 40, 50, 60}));
}

TEST_F(CheckpointTest, NothingToResumeWithoutAPartialCheckpoint) {
  EXPECT_EQ(ResultWriter::resume(path("none.h5")), nullptr);
}

}  // namespace checkpoint_test
}  // namespace magbrush
