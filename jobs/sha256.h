// SHA-256 (FIPS 180-4), for the spec-hash key of the job cache. Not for secrets: no attempt
// is made at constant time or at wiping state.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace magbrush {

class Sha256 {
 public:
  Sha256();
  // Appends bytes to the message. REQUIRES: finish() not yet called.
  void update(const void* data, std::size_t size);
  void update(std::string_view text) { update(text.data(), text.size()); }
  // Pads, processes the last block and returns the 32-byte digest. Call once.
  std::array<std::uint8_t, 32> finish();

 private:
  void process_block(const std::uint8_t* block);

  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t total_bytes_ = 0;
};

// Lower-case hex digest of `text`.
std::string sha256_hex(std::string_view text);

}  // namespace magbrush
