// One HTTP request from bytes, for the HTTP fuzzer and its regression test:
//
//   METHOD TARGET\n          e.g. "POST /api/v1/jobs?rerun=true"
//   Header: value\n ...     any number of headers
//   \n
//   body                    the rest, bytes as they are
//
// The path and query are percent-decoded as httplib decodes them.
#pragma once

#include <httplib.h>

#include <cctype>
#include <string>
#include <string_view>

namespace magbrush::fuzz {

inline std::string decode(std::string_view s) {  // %XX and + of a query string
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += s[i] == '+' ? ' ' : s[i];
    }
  }
  return out;
}

inline std::string_view next_line(std::string_view& rest) {
  const auto nl = rest.find('\n');
  const std::string_view line = rest.substr(0, nl);
  rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
  return line;
}

inline httplib::Request parse_fuzz_request(std::string_view bytes) {
  std::string_view rest = bytes;
  httplib::Request req;
  const std::string_view start = next_line(rest);
  const auto space = start.find(' ');
  req.method = std::string(start.substr(0, space));
  const std::string_view target = space == std::string_view::npos ? "/" : start.substr(space + 1);
  const auto q = target.find('?');
  req.path = decode(target.substr(0, q));
  if (q != std::string_view::npos) {
    std::string_view query = target.substr(q + 1);
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view pair = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
      const auto eq = pair.find('=');
      req.params.emplace(decode(pair.substr(0, eq)),
                         eq == std::string_view::npos ? "" : decode(pair.substr(eq + 1)));
    }
  }
  for (std::string_view line = next_line(rest); !line.empty(); line = next_line(rest)) {
    const auto colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    std::string_view value = line.substr(colon + 1);
    while (!value.empty() && value.front() == ' ') value.remove_prefix(1);
    req.headers.emplace(std::string(line.substr(0, colon)), std::string(value));
  }
  req.body = std::string(rest);

  return req;
}

}  // namespace magbrush::fuzz
