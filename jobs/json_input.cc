#include "jobs/json_input.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <vector>

namespace magbrush {
namespace {

using nlohmann::json;

// Length of the valid UTF-8 sequence at s[i], 0 when it is not one (RFC 3629, table 3-7 of
// the Unicode standard: the second byte's range depends on the first).
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;  // no UTF-16 surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;  // nothing above U+10FFFF
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k) {
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  }
  return n;
}

// RFC 6901 escaping of one reference token (nlohmann's pointer does it; drop the leading "/").
std::string escape_token(std::string_view key) {
  return (nlohmann::json::json_pointer() / std::string(key)).to_string().substr(1);
}

// Builds the value from SAX events, checking every limit as it goes. On the first refusal it
// records the error and returns false, which stops the parser.
class CheckedBuilder {
 public:
  CheckedBuilder(std::string_view text, const JsonLimits& limits, const std::string& source)
      : text_(text), limits_(limits), source_(source) {}

  bool null() { return place(json(nullptr)) != nullptr; }
  bool boolean(bool v) { return place(json(v)) != nullptr; }
  bool number_integer(json::number_integer_t v) { return place(json(v)) != nullptr; }
  bool number_unsigned(json::number_unsigned_t v) { return place(json(v)) != nullptr; }
  // An overflowing number (1e400) never gets here: the parser reports it through parse_error.
  bool number_float(json::number_float_t v, const json::string_t&) {
    return place(json(v)) != nullptr;
  }
  bool string(json::string_t& v) {
    if (!check_text(v, limits_.max_string_bytes, "string", pending_pointer())) return false;
    return place(json(std::move(v))) != nullptr;
  }
  bool binary(json::binary_t&) {  // not produced by JSON text
    return fail(JsonFault::kMalformed, "binary values are not JSON", pending_pointer());
  }
  bool start_object(std::size_t) { return enter(json::object()); }
  bool start_array(std::size_t) { return enter(json::array()); }
  bool end_object() { return leave(); }
  bool end_array() { return leave(); }
  bool key(json::string_t& k) {
    Frame& f = frames_.back();
    const std::string object = pointer(frames_.size(), false);
    if (!check_text(k, limits_.max_key_bytes, "key", object)) return false;
    if (f.count >= limits_.max_object_keys) {
      return fail(JsonFault::kLimit,
                  "object has more than " + std::to_string(limits_.max_object_keys) + " keys",
                  object);
    }
    if (f.value->contains(k)) {
      return fail(JsonFault::kRefused,
                  "duplicate key \"" + printable(k) +
                      "\": it occurs twice in one object (which "
                      "one is meant is ambiguous)",
                  object + "/" + escape_token(k));
    }
    f.key = std::move(k);
    f.has_key = true;
    ++f.count;
    return true;
  }
  bool parse_error(std::size_t position, const std::string& last_token, const json::exception& ex) {
    const std::string where = pending_pointer();
    if (ex.id == 406) {  // out_of_range.406: number overflow
      return fail(JsonFault::kLimit,
                  "number " + printable(last_token) +
                      " is outside the range of a double (magnitude at most 1.8e308)",
                  where);
    }
    const std::size_t bad =
        first_invalid_utf8(text_.substr(0, std::min(text_.size(), position + 4)));
    if (bad != std::string_view::npos) {
      char byte[8];
      std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text_[bad]));
      return fail(JsonFault::kMalformed,
                  "invalid UTF-8 (byte " + std::string(byte) + " at offset " + std::to_string(bad) +
                      "): JSON text must be UTF-8",
                  where);
    }
    if (position > 0 && position <= text_.size() && text_[position - 1] == '\0') {
      return fail(JsonFault::kMalformed,
                  "NUL byte at offset " + std::to_string(position - 1) +
                      " (control characters must be escaped inside strings and are not "
                      "allowed outside them)",
                  where);
    }
    // nlohmann's description without its prefix; its "last read" part may hold raw bytes.
    std::string what = ex.what();
    const auto dash = what.find("while parsing");
    if (dash != std::string::npos) what = what.substr(dash);
    return fail(JsonFault::kMalformed,
                "not valid JSON at byte " + std::to_string(position) + ": " + printable(what, 200),
                where);
  }

  // The parsed value; REQUIRES: the parse succeeded.
  json take() { return std::move(root_); }
  const std::optional<JsonInputError>& error() const { return error_; }

 private:
  struct Frame {
    json* value;
    std::size_t count = 0;  // elements (array) or keys (object) so far
    std::string key;        // object: the last key read
    bool has_key = false;   // object: a key waits for its value
  };

  bool fail(JsonFault fault, const std::string& message, const std::string& where) {
    if (!error_) error_.emplace(fault, source_ + ": " + message, where);
    return false;
  }

  bool check_text(const std::string& s, std::size_t max_bytes, const char* what,
                  const std::string& where) {
    if (s.size() > max_bytes) {
      return fail(JsonFault::kLimit,
                  std::string(what) + " of " + std::to_string(s.size()) +
                      " bytes is longer than the limit of " + std::to_string(max_bytes),
                  where);
    }
    if (s.find('\0') != std::string::npos) {
      return fail(JsonFault::kRefused,
                  std::string(what) + " \"" + printable(s) + "\" holds a NUL character (\\u0000)",
                  where);
    }
    return true;
  }

  // JSON pointer through the first `depth` frames; `pending`: the innermost frame adds the
  // token of the value it waits for (array: the next index; object: the key just read).
  std::string pointer(std::size_t depth, bool pending) const {
    std::string out;
    for (std::size_t i = 0; i < depth; ++i) {
      const Frame& f = frames_[i];
      const bool inner = i + 1 < frames_.size();  // its child is the frame above it
      if (i + 1 == depth && !pending) break;
      if (f.value->is_array()) {
        // The child of an inner frame is the last element placed; the pending one is next.
        out.push_back('/');  // appended, not "/" + ...: GCC 12 warns falsely (-Wrestrict)
        out.append(std::to_string(inner ? f.count - 1 : f.count));
      } else if (inner || f.has_key) {
        out.push_back('/');
        out.append(escape_token(f.key));
      }
    }
    return out;
  }
  std::string pending_pointer() const { return pointer(frames_.size(), true); }

  // Puts v where the parser is (root, next array element, value of the last key).
  json* place(json&& v) {
    if (frames_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = frames_.back();
    if (f.value->is_array()) {
      if (f.count >= limits_.max_array_elements) {
        fail(JsonFault::kLimit,
             "array has more than " + std::to_string(limits_.max_array_elements) + " elements",
             pointer(frames_.size(), false));
        return nullptr;
      }
      f.value->push_back(std::move(v));
      ++f.count;
      return &f.value->back();
    }
    f.has_key = false;
    auto& object = f.value->get_ref<json::object_t&>();
    return &object.emplace(f.key, std::move(v)).first->second;
  }

  bool enter(json&& container) {
    if (frames_.size() >= limits_.max_depth) {
      return fail(JsonFault::kLimit,
                  "nesting deeper than " + std::to_string(limits_.max_depth) + " levels",
                  pending_pointer());
    }
    json* at = place(std::move(container));
    if (!at) return false;
    frames_.push_back(Frame{at});
    return true;
  }
  bool leave() {
    frames_.pop_back();
    return true;
  }

  std::string_view text_;
  const JsonLimits& limits_;
  const std::string& source_;
  json root_;
  std::vector<Frame> frames_;
  std::optional<JsonInputError> error_;
};

}  // namespace

json parse_json_text(std::string_view text, const JsonLimits& limits, const std::string& source) {
  if (text.size() > limits.max_bytes) {
    throw JsonInputError(JsonFault::kLimit,
                         source + ": " + std::to_string(text.size()) +
                             " bytes is more than the limit of " +
                             std::to_string(limits.max_bytes) + " bytes",
                         "");
  }
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    throw JsonInputError(JsonFault::kMalformed, source + " is empty: a JSON document is required",
                         "");
  }
  CheckedBuilder builder(text, limits, source);
  bool ok = false;
  try {
    ok = json::sax_parse(text.begin(), text.end(), &builder);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {  // not expected: the parser reports through the builder
    throw JsonInputError(JsonFault::kMalformed, source + ": " + printable(e.what(), 200), "");
  }
  if (builder.error()) throw *builder.error();
  if (!ok) throw JsonInputError(JsonFault::kMalformed, source + " is not valid JSON", "");
  return builder.take();
}

json read_json_file(const std::string& path, const JsonLimits& limits) {
  std::string text;
  const std::string source = path == "-" ? "standard input" : "'" + printable(path, 200) + "'";
  if (path == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), {});
  } else {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(Code::kIo, "cannot open " + source);
    in.seekg(0, std::ios::end);
    const auto size = in.tellg();
    if (size > 0 && static_cast<std::size_t>(size) > limits.max_bytes) {
      throw JsonInputError(JsonFault::kLimit,
                           source + ": " + std::to_string(static_cast<long long>(size)) +
                               " bytes is more than the limit of " +
                               std::to_string(limits.max_bytes) + " bytes",
                           "");
    }
    in.seekg(0);
    text.assign(std::istreambuf_iterator<char>(in), {});
    if (in.bad()) throw Error(Code::kIo, "reading " + source + " failed");
  }
  return parse_json_text(text, limits, source);
}

std::string dump_json(const json& value, int indent) {
  return value.dump(indent, ' ', false, json::error_handler_t::replace);
}

std::string printable(std::string_view bytes, std::size_t max_bytes) {
  std::string out;
  const std::size_t n = std::min(bytes.size(), max_bytes);
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = static_cast<unsigned char>(bytes[i]);
    const std::size_t len = utf8_length(bytes, i);
    if (len > 1 && i + len <= n) {
      out.append(bytes.substr(i, len));
      i += len;
      continue;
    }
    if (len == 1 && c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else if (len > 1) {
      break;  // a sequence cut by max_bytes
    } else {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\x%02X", c);
      out += esc;
    }
    ++i;
  }
  if (bytes.size() > n) out += "...";
  return out;
}

std::size_t first_invalid_utf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t len = utf8_length(text, i);
    if (len == 0) return i;
    i += len;
  }
  return std::string_view::npos;
}

}  // namespace magbrush
