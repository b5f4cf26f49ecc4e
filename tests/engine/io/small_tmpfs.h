// A size-limited tmpfs mounted on a fresh temporary directory, for tests of a full disk; it is
// unmounted and removed at scope exit. Mounting needs root (CAP_SYS_ADMIN): where the mount
// fails, mounted() is false and why() says why, for a GTEST_SKIP.
#pragma once

#include <sys/mount.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

#include "jobs/temp_dir.h"

namespace magbrush::testing {

class SmallTmpfs {
 public:
  explicit SmallTmpfs(std::int64_t size_bytes) {
    const std::string options = "size=" + std::to_string(size_bytes);
    if (::mount("tmpfs", dir_.path().c_str(), "tmpfs", MS_NOSUID | MS_NODEV, options.c_str()) ==
        0) {
      mounted_ = true;
    } else {
      why_ = "cannot mount a " + std::to_string(size_bytes) + "-byte tmpfs on " +
             dir_.path().string() + ": " + std::strerror(errno) + " (euid " +
             std::to_string(::geteuid()) + "; a full-disk test needs root)";
    }
  }
  ~SmallTmpfs() {
    if (mounted_) ::umount2(dir_.path().c_str(), MNT_DETACH);
  }
  SmallTmpfs(const SmallTmpfs&) = delete;
  SmallTmpfs& operator=(const SmallTmpfs&) = delete;

  bool mounted() const { return mounted_; }
  const std::string& why() const { return why_; }
  std::string file(const std::string& name) const { return dir_.file(name); }
  std::string path() const { return dir_.path().string(); }
  // Grows or shrinks the file system (space coming back). False on failure.
  bool resize(std::int64_t size_bytes) {
    const std::string options = "size=" + std::to_string(size_bytes);
    return ::mount("tmpfs", dir_.path().c_str(), "tmpfs", MS_REMOUNT | MS_NOSUID | MS_NODEV,
                   options.c_str()) == 0;
  }
  // Bytes in use on the file system.
  std::int64_t used_bytes() const {
    struct statvfs s {};
    if (::statvfs(dir_.path().c_str(), &s) != 0) return -1;
    return static_cast<std::int64_t>((s.f_blocks - s.f_bfree) * s.f_frsize);
  }

 private:
  TempDir dir_;
  bool mounted_ = false;
  std::string why_;
};

}  // namespace magbrush::testing
