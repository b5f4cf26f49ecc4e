#include "server/http/schema_dir.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

namespace magbrush {

std::string find_schema_dir(const std::string& flag) {
  namespace fs = std::filesystem;
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("MAGBRUSH_SCHEMAS"); env && *env) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    candidates.push_back(exe.parent_path().parent_path() / "schemas");
    candidates.push_back(exe.parent_path().parent_path() / "share" / "magbrush" / "schemas");
  }
  candidates.push_back("schemas");
  for (const auto& c : candidates) {
    if (fs::exists(c / "openapi.json", ec)) return c.string();
  }
  return "schemas";
}

}  // namespace magbrush
