#include "io/text_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "core/error.h"
#include "io/hdf5_file.h"

namespace magbrush {

namespace fs = std::filesystem;

void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) {
      const int saved_errno = errno;
      std::error_code ec;
      fs::remove(tmp, ec);
      const bool full = saved_errno == ENOSPC || saved_errno == EDQUOT;
      throw Error(Code::kIo,
                  full ? std::string(kNoSpaceLeft) + " (the file system is full): cannot write '" +
                             tmp + "'"
                       : "cannot write '" + tmp + "': " + std::strerror(saved_errno),
                  Where{.model = "result_writer"});
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    throw Error(Code::kIo, "cannot rename '" + tmp + "' to '" + path + "': " + ec.message(),
                Where{.model = "result_writer"});
  }
}

}  // namespace magbrush
