#include "server/cli/text_table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/number_text.h"
#include "jobs/json_input.h"

namespace magbrush {

namespace {
// Reals to 6 significant digits (for reading; CSV and JSON keep every digit).
std::string cell(const nlohmann::json& v) {
  if (v.is_null()) return "-";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return number_text(v.get<double>(), 6);
  return dump_json(v);
}
}  // namespace

std::string text_table(const std::vector<std::string>& header,
                       const std::vector<std::vector<nlohmann::json>>& rows) {
  std::vector<std::size_t> width(header.size());
  for (std::size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < r.size() && c < width.size(); ++c)
      width[c] = std::max(width[c], cell(r[c]).size());
  }
  std::string out;
  const auto line = [&](const std::vector<std::string>& cells) {
    for (std::size_t c = 0; c < cells.size(); ++c) {
      out += cells[c];
      if (c + 1 < cells.size()) out += std::string(width[c] - cells[c].size() + 2, ' ');
    }
    out += "\n";
  };
  line(header);
  std::vector<std::string> rule;
  for (auto w : width) rule.push_back(std::string(w, '-'));
  line(rule);
  for (const auto& r : rows) {
    std::vector<std::string> cells;
    for (std::size_t c = 0; c < header.size(); ++c) cells.push_back(c < r.size() ? cell(r[c]) : "");
    line(cells);
  }
  return out;
}

std::string progress_bar(double fraction, int width) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  const int filled = int(std::lround(fraction * width));
  char pct[8];
  std::snprintf(pct, sizeof pct, "%3d%%", int(std::floor(fraction * 100)));
  std::string out = "[";
  out.append(std::size_t(filled), '#');
  out.append(std::size_t(width - filled), '.');
  out += "] ";
  out += pct;
  return out;
}

}  // namespace magbrush
