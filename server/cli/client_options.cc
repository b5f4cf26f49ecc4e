#include "server/cli/client_options.h"

#include <cstdlib>

namespace magbrush {

void ClientOptions::add_to(cli::App& command) {
  command.add_option("--server", server,
                     "Server URL (default $MAGBRUSH_SERVER or http://127.0.0.1:8080)");
  command.add_option("--token", token, "Bearer token (default $MAGBRUSH_TOKEN)");
}

ApiClient ClientOptions::connect() const { return ApiClient(server_url(), bearer_token()); }

std::string ClientOptions::server_url() const { return default_server_url(server); }

std::string ClientOptions::bearer_token() const { return default_token(token); }

std::string default_server_url(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("MAGBRUSH_SERVER"); env && *env) return env;
  return "http://127.0.0.1:8080";
}

std::string default_token(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("MAGBRUSH_TOKEN"); env) return env;
  return "";
}

}  // namespace magbrush
