// Plain-text tables and progress bars for the CLI commands.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace magbrush {

// Columns padded to their widest cell, a rule under the header. Integers print exactly,
// reals to 6 significant digits, null as "-".
std::string text_table(const std::vector<std::string>& header,
                       const std::vector<std::vector<nlohmann::json>>& rows);

// "[#########.........]  45%" of the given width.
std::string progress_bar(double fraction, int width = 30);

}  // namespace magbrush
