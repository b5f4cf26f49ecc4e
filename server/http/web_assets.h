// The dashboard's static files (server/web/: dashboard.css, dashboard.js), embedded into the
// binary at build time (server/web/embed.cmake), served under /static/.
#pragma once

#include <optional>
#include <string_view>

namespace magbrush::http {

// The bytes of the file `name` ("dashboard.css"), nullopt for a name that is not embedded.
std::optional<std::string_view> web_asset(std::string_view name);

}  // namespace magbrush::http
