// A full disk on a real, size-limited tmpfs: every write path says "no space left on device",
// names the file, closes without leaving an HDF5 id open (an open id of a file that failed to
// close crashed the process at exit) and leaves no partial file. Skips without root.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "engine/io/small_tmpfs.h"
#include "io/checkpoint.h"
#include "io/hdf5_file.h"
#include "io/result_writer.h"

namespace magbrush {
namespace disk_full_test {

namespace fs = std::filesystem;
using testing::SmallTmpfs;

constexpr std::int64_t kFsBytes = 256 * 1024;

#define SKIP_WITHOUT_MOUNT(fs_)                        \
  do {                                                 \
    if (!(fs_).mounted()) GTEST_SKIP() << (fs_).why(); \
  } while (0)

std::vector<std::string> files_in(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

// HDF5 objects still open in the library, of any file.
ssize_t open_hdf5_objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

// Datasets of 64 KiB each until the file system refuses; returns the error.
Error fill(H5File& f) {
  const std::vector<double> block(8192, 1.5);
  for (int i = 0; i < 1000; ++i) {
    try {
      f.write("d" + std::to_string(i), block, {block.size()});
    } catch (const Error& e) {
      return e;
    }
  }
  ADD_FAILURE() << "1000 datasets of 64 KiB fitted in a " << kFsBytes << "-byte file system";
  return Error(Code::kInternal, "no error");
}

Checkpoint big_checkpoint(std::size_t n) {
  Checkpoint c;
  c.step = 100;
  c.time_s = 1e-6;
  for (std::size_t i = 0; i < n; ++i) {
    c.id.push_back(static_cast<std::int64_t>(i));
    c.position_m.emplace_back(1e-3 * i, 2e-3, 3e-3);
    c.velocity_m_per_s.emplace_back(0.1, 0.2, 0.3 + i);
    c.angular_velocity_rad_per_s.emplace_back(1.0, 2.0, 3.0 * i);
    c.radius_m.push_back(4e-5);
  }
  c.rng_state = "1 2 3";
  return c;
}

ResultHeader small_header() {
  ResultHeader h;
  h.creator_version = "test";
  h.box.hi = Vec3(1e-3, 1e-3, 1e-3);
  h.canonical_spec = {{"run", {{"dt_s", 1e-8}}}};
  h.write_xdmf = false;
  return h;
}

TEST(DiskFull, DatasetWriteSaysNoSpaceNamesTheFileAndTheCloseReleasesEverything) {
  SmallTmpfs tmp(kFsBytes);
  SKIP_WITHOUT_MOUNT(tmp);
  const std::string path = tmp.file("full.h5");
  const ssize_t objects_before = open_hdf5_objects();
  {
    H5File f = H5File::create(path);
    const Error e = fill(f);
    EXPECT_EQ(e.code(), Code::kIo);
    EXPECT_TRUE(is_no_space_left(e)) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    // Closing flushes the rest, which cannot be written either: it fails, and closes.
    try {
      f.close();
    } catch (const Error& close_error) {
      EXPECT_TRUE(is_no_space_left(close_error)) << close_error.what();
    }
  }
  EXPECT_EQ(open_hdf5_objects(), objects_before);
  fs::remove(path);
  EXPECT_LT(tmp.used_bytes(), 16 * 1024) << "the space of the removed file is free again";
}

TEST(DiskFull, AtomicFileThatCannotBeFlushedAtCommitLeavesNoFile) {
  SmallTmpfs tmp(kFsBytes);
  SKIP_WITHOUT_MOUNT(tmp);
  const std::string path = tmp.file("result.h5");
  const ssize_t objects_before = open_hdf5_objects();
  bool failed = false;
  {
    AtomicFile a(path);
    try {
      // Chunks that fit HDF5's 1 MiB chunk cache: the writes may succeed, the commit cannot.
      const std::vector<double> data(64 * 1024, 2.5);
      a.file().write("big", data, {data.size()}, {.chunk = {4096}});
      a.commit();
    } catch (const Error& e) {
      failed = true;
      EXPECT_TRUE(is_no_space_left(e)) << e.what();
      EXPECT_NE(std::string(e.what()).find(a.temp_path()), std::string::npos) << e.what();
    }
    EXPECT_FALSE(a.committed());
  }
  EXPECT_TRUE(failed) << "512 KiB were committed to a " << kFsBytes << "-byte file system";
  EXPECT_TRUE(files_in(tmp.path()).empty());
  EXPECT_EQ(open_hdf5_objects(), objects_before);
}

TEST(DiskFull, CheckpointWriteSaysNoSpaceAndFailLeavesNothing) {
  SmallTmpfs tmp(kFsBytes);
  SKIP_WITHOUT_MOUNT(tmp);
  const std::string path = tmp.file("run.h5");
  const ssize_t objects_before = open_hdf5_objects();
  {
    ResultWriter w(path, small_header());
    try {
      w.write_checkpoint(big_checkpoint(20000));  // about 2 MB
      ADD_FAILURE() << "a 2 MB checkpoint fitted in " << kFsBytes << " bytes";
    } catch (const Error& e) {
      EXPECT_TRUE(is_no_space_left(e)) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NO_THROW(w.fail(e));  // no room for a .failed.h5: nothing is kept
    }
  }
  EXPECT_TRUE(files_in(tmp.path()).empty());
  EXPECT_EQ(open_hdf5_objects(), objects_before);
}

TEST(DiskFull, SpaceBackAfterAFailureTheNextFileIsWrittenAndReadBack) {
  SmallTmpfs tmp(kFsBytes);
  SKIP_WITHOUT_MOUNT(tmp);
  {
    ResultWriter w(tmp.file("first.h5"), small_header());
    try {
      w.write_checkpoint(big_checkpoint(20000));
    } catch (const Error& e) {
      w.fail(e);
    }
  }
  // The same process, the same file system: the failed file's space is back for the next run.
  const Checkpoint small = big_checkpoint(100);
  {
    ResultWriter w(tmp.file("second.h5"), small_header());
    w.write_checkpoint(small);
    w.finish({{"ok", 1}});
  }
  EXPECT_EQ(files_in(tmp.path()), std::vector<std::string>{"second.h5"});
  const H5File f = H5File::open_read_only(tmp.file("second.h5"));
  EXPECT_EQ(read_checkpoint(f), small);
}

}  // namespace disk_full_test
}  // namespace magbrush
