#include "server/http/file_body.h"

#include <algorithm>
#include <fstream>
#include <memory>
#include <vector>

namespace magbrush {

std::optional<FileBody> open_file_body(const std::string& path) {
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  if (!*in) return std::nullopt;
  in->seekg(0, std::ios::end);
  FileBody body;
  body.size_bytes = std::size_t(in->tellg());
  in->seekg(0);
  body.provider = [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
    std::vector<char> buf(std::min<std::size_t>(length, 1 << 20));
    in->clear();
    in->seekg(std::streamoff(offset));
    in->read(buf.data(), std::streamsize(buf.size()));
    const auto n = std::size_t(in->gcount());
    if (n == 0) return false;
    sink.write(buf.data(), n);
    return true;
  };
  return body;
}

}  // namespace magbrush
