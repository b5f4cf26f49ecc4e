#include "server/cli/sweep_summary.h"

#include "core/error.h"

namespace magbrush {

using nlohmann::json;

HttpReply get_or_throw(ApiClient& c, const std::string& path) {
  HttpReply r = c.get(path);
  if (r.status == 200) return r;
  throw Error(r.status == 404 || r.status == 400 ? Code::kInvalidInput : Code::kIo,
              "GET " + path + ": HTTP " + std::to_string(r.status) + ": " + r.error_message());
}

SummaryTable fetch_summary(ApiClient& c, const std::string& sweep_id) {
  SummaryTable table;
  json after = 0;
  while (!after.is_null()) {
    const json t = get_or_throw(c, "/summary?sweep=" + sweep_id + "&limit=10000&after=" +
                                       std::to_string(after.get<std::int64_t>()))
                       .json();
    table.columns = t["columns"].get<std::vector<std::string>>();
    for (const auto& row : t["rows"])
      table.rows.push_back(std::vector<json>(row.begin(), row.end()));
    after = t.value("next_after", json());
  }
  return table;
}

std::vector<std::string> fetch_sweep_axes(ApiClient& c, const std::string& sweep_id) {
  const json s = get_or_throw(c, "/sweeps/" + sweep_id).json();
  std::vector<std::string> axes;
  if (s.contains("axes") && s["axes"].is_array()) {
    for (const auto& a : s["axes"])
      if (a.is_string()) axes.push_back(a.get<std::string>());
  }
  return axes;
}

}  // namespace magbrush
