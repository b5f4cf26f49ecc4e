// HTML text for the dashboard's pages (server/http/dashboard*.cc): escaping, numbers, and the
// page frame shared by every page. Everything a page shows that comes from a spec, a summary
// or an error goes through escape() (a sweep named <script> shows as text).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace magbrush::html {

// &, <, >, " and ' as character references; invalid UTF-8 and control characters (but line
// breaks) shown as \xNN (printable()), so the page stays valid UTF-8.
std::string escape(std::string_view text);
// A query-string component (RFC 3986 unreserved characters kept, the rest %XX).
std::string url_encode(std::string_view text);
// A JSON value as text for a table cell: strings without quotes, numbers with 6 significant
// digits, null as "".
std::string value_text(const nlohmann::json& v);
// A duration in s as "42 s", "3 min 5 s", "2 h 10 min".
std::string duration_text(double s);
// <progress> with its percentage beside it; `title` for the tooltip (escaped here).
std::string progress_bar(double fraction, const std::string& title = "");

struct PageOptions {
  std::string title;  // plain text (escaped here)
  bool live = false;  // the page refreshes its [data-live] parts (dashboard.js)
};

// The whole document: doctype, head (title, the embedded CSS and JS), the top navigation,
// `body_html` (already escaped markup) and the footer.
std::string page(const PageOptions& options, const std::string& body_html);

}  // namespace magbrush::html
