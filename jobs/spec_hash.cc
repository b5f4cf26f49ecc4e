#include "jobs/spec_hash.h"

#include "core/build_info.h"
#include "jobs/job_spec.h"
#include "jobs/sha256.h"

namespace magbrush {
namespace {

// Copy with every -0.0 turned into 0.0 (the one double whose shortest text differs from an
// equal double's).
nlohmann::json normalised(const nlohmann::json& v) {
  switch (v.type()) {
    case nlohmann::json::value_t::object: {
      nlohmann::json out = nlohmann::json::object();
      for (auto it = v.begin(); it != v.end(); ++it) out[it.key()] = normalised(it.value());
      return out;
    }
    case nlohmann::json::value_t::array: {
      nlohmann::json out = nlohmann::json::array();
      for (const auto& e : v) out.push_back(normalised(e));
      return out;
    }
    case nlohmann::json::value_t::number_float: {
      const double d = v.get<double>();
      return d == 0.0 ? nlohmann::json(0.0) : v;
    }
    default:
      return v;
  }
}

}  // namespace

std::string canonical_dump(const nlohmann::json& value) {
  // dump(): no indent, keys already sorted, shortest round-trip doubles; replace invalid UTF-8
  // rather than throw in the middle of a hash.
  return normalised(value).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string spec_hash(const nlohmann::json& canonical_spec, const std::string& engine_version) {
  return sha256_hex(canonical_dump(spec_hash_form(canonical_spec)) + "\nmagbrush " +
                    engine_version);
}

std::string spec_hash(const nlohmann::json& canonical_spec) {
  return spec_hash(canonical_spec, version());
}

}  // namespace magbrush
