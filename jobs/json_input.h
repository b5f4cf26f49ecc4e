// Untrusted JSON text to a JSON value, checked while it is read and before anything is built
// from it: request bodies, spec and sweep files, worker messages, server replies.
//
// parse_json_text runs nlohmann's SAX parser with a handler that builds the value itself and
// refuses, with the JSON pointer of the offending value:
//   - text that is not JSON (syntax, invalid UTF-8, raw control characters such as NUL bytes,
//     truncation, an empty document)                                   JsonFault::kMalformed
//   - text over a limit of JsonLimits (size, nesting depth, string and key length, keys of one
//     object, elements of one array), and numbers that overflow a double (1e400)
//                                                                       JsonFault::kLimit
//   - well-formed JSON that is ambiguous: a key that occurs twice in one object (which of two
//     dt_s is meant?), a NUL character (\u0000) in a string or key     JsonFault::kRefused
// Every refusal is a JsonInputError, an Error(kInvalidInput) whose Where::pointer names the
// value (for a duplicate key: the pointer of its second occurrence) and whose message says
// which limit, the byte offset, and never echoes raw bytes (printable() below).
//
// Nesting is bounded before any recursive code (dump, the spec parser, destructors) sees the
// value, so a deep document cannot overflow a stack. docs/reliability.md lists the limits.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "core/error.h"

namespace magbrush {

struct JsonLimits {
  std::size_t max_bytes = std::size_t(8) << 20;          // the whole text (8 MiB)
  std::size_t max_depth = 64;                            // nested objects and arrays
  std::size_t max_string_bytes = std::size_t(64) << 10;  // one string value (64 KiB)
  std::size_t max_key_bytes = 1024;                      // one object key
  std::size_t max_object_keys = 1000;                    // keys of one object
  std::size_t max_array_elements = 100000;               // elements of one array
};

// What kind of refusal; the server answers 400 for kMalformed and 422 for the others.
enum class JsonFault { kMalformed, kLimit, kRefused };

class JsonInputError : public Error {
 public:
  JsonInputError(JsonFault fault, const std::string& message, const std::string& pointer)
      : Error(Code::kInvalidInput, message, Where{.pointer = pointer}), fault_(fault) {}
  JsonFault fault() const { return fault_; }

 private:
  JsonFault fault_;
};

// Parses `text` under `limits`; `source` names the text in messages ("request body",
// "'spec.json'"). Throws JsonInputError.
nlohmann::json parse_json_text(std::string_view text, const JsonLimits& limits,
                               const std::string& source);

// Reads and parses a JSON file ("-": standard input). Throws Error(kIo) when the file cannot
// be read, JsonInputError when it is not acceptable JSON (a file over limits.max_bytes is
// refused before it is read whole).
nlohmann::json read_json_file(const std::string& path, const JsonLimits& limits = {});

// value.dump(indent) that never throws on invalid UTF-8 in strings (such bytes become U+FFFD).
// Use it for every dump of a value that came from outside.
std::string dump_json(const nlohmann::json& value, int indent = -1);

// `bytes` for a message: valid UTF-8 and printable ASCII kept, every other byte as \xNN,
// cut after max_bytes input bytes (with "..."). The result is always valid UTF-8.
std::string printable(std::string_view bytes, std::size_t max_bytes = 80);

// Byte offset of the first invalid UTF-8 sequence in `text` (RFC 3629: no overlong forms, no
// surrogates, nothing above U+10FFFF), or std::string_view::npos when it is all valid.
std::size_t first_invalid_utf8(std::string_view text);

}  // namespace magbrush
