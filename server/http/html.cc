#include "server/http/html.h"

#include <cmath>
#include <cstdio>

#include "jobs/json_input.h"

namespace magbrush::html {

std::string escape(std::string_view text) {
  // Line breaks kept (a <pre> of JSON); every other control byte as \xNN.
  std::string clean;
  for (std::size_t at = 0; at <= text.size();) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    clean += printable(text.substr(at, end - at), end - at + 1);
    if (end < text.size()) clean += '\n';
    at = end + 1;
  }
  std::string out;
  out.reserve(clean.size());
  for (char c : clean) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string url_encode(std::string_view text) {
  static const char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : text) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += char(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

std::string value_text(const nlohmann::json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
    return buf;
  }
  return dump_json(v);
}

std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "unknown";
  const auto whole = static_cast<long long>(std::llround(s));
  char buf[64];
  if (whole < 60) {
    std::snprintf(buf, sizeof buf, "%lld s", whole);
  } else if (whole < 3600) {
    std::snprintf(buf, sizeof buf, "%lld min %lld s", whole / 60, whole % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lld h %lld min", whole / 3600, (whole % 3600) / 60);
  }
  return buf;
}

std::string progress_bar(double fraction, const std::string& title) {
  if (!std::isfinite(fraction)) fraction = 0.0;
  fraction = std::min(1.0, std::max(0.0, fraction));
  char pct[32];
  std::snprintf(pct, sizeof pct, "%.1f %%", 100.0 * fraction);
  char value[32];
  std::snprintf(value, sizeof value, "%.4f", fraction);
  return std::string("<progress max=\"1\" value=\"") + value + "\"" +
         (title.empty() ? "" : " title=\"" + escape(title) + "\"") + ">" + pct +
         "</progress> <span class=\"pct\">" + pct + "</span>";
}

namespace {

// The escaped title cut to at most 56 bytes of markup at a character boundary (a long sweep
// name; validators and browser tabs want short titles).
std::string short_title(const std::string& title) {
  const std::string clean = printable(title, title.size() + 1);
  std::string out;
  for (std::size_t i = 0; i < clean.size();) {
    std::size_t len = 1;
    while (i + len < clean.size() && (static_cast<unsigned char>(clean[i + len]) & 0xC0) == 0x80)
      ++len;
    const std::string piece = escape(clean.substr(i, len));
    if (out.size() + piece.size() > 53) return out + "...";
    out += piece;
    i += len;
  }
  return out;
}

}  // namespace

std::string page(const PageOptions& o, const std::string& body_html) {
  std::string out =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
      short_title(o.title) +
      " - magbrush</title>\n"
      "<link rel=\"stylesheet\" href=\"/static/dashboard.css\">\n"
      "<script src=\"/static/dashboard.js\" defer></script>\n</head>\n<body" +
      std::string(o.live ? " data-refresh-ms=\"2000\"" : "") +
      ">\n<header><nav><a href=\"/\">magbrush</a> <a href=\"/\">queue</a> "
      "<a href=\"/api/v1/openapi.json\">API</a> <a href=\"/healthz\">health</a> "
      "<a href=\"/metrics\">metrics</a></nav></header>\n"
      "<div id=\"refresh-error\" class=\"error\" hidden></div>\n<main>\n";
  out += body_html;
  out += "</main>\n</body>\n</html>\n";
  return out;
}

}  // namespace magbrush::html
