#include "jobs/spec_hash.h"

#include <openssl/evp.h>

#include "core/build_info.h"
#include "core/error.h"
#include "jobs/job_spec.h"

namespace magbrush {
namespace {

// Lower-case hex SHA-256 of `text` (OpenSSL's EVP digest).
std::string sha256_hex(const std::string& text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_Digest(text.data(), text.size(), digest, &size, EVP_sha256(), nullptr) != 1) {
    throw Error(Code::kInternal, "spec hash: OpenSSL's SHA-256 digest failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex(2 * size, '0');
  for (unsigned int k = 0; k < size; ++k) {
    hex[2 * k] = kHex[digest[k] >> 4];
    hex[2 * k + 1] = kHex[digest[k] & 0xf];
  }
  return hex;
}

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
