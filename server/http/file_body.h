// A file as an HTTP body streamed in chunks (a result file is up to tens of GB, so it is never
// read whole): the server's GET of a result and the client's PUT of one use the same reader.
#pragma once

#include <httplib.h>

#include <cstddef>
#include <optional>
#include <string>

namespace magbrush {

struct FileBody {
  std::size_t size_bytes = 0;
  httplib::ContentProvider provider;  // reads at most 1 MiB per call; false at the end
};

// Opens `path` for streaming; nullopt when it cannot be opened.
std::optional<FileBody> open_file_body(const std::string& path);

}  // namespace magbrush
