// The options every command that talks to a server shares, set up in one place:
// --server (else $MAGBRUSH_SERVER, else http://127.0.0.1:8080) and --token (else
// $MAGBRUSH_TOKEN).
#pragma once

#include <string>

#include "server/cli/command_line.h"
#include "server/http/client.h"

namespace magbrush {

struct ClientOptions {
  std::string server;  // as given on the command line; empty: not given
  std::string token;

  // Adds --server and --token to `command`; the options write into this object, which must
  // outlive the parse (commands keep it in their shared flags).
  void add_to(cli::App& command);
  // A client of the server these options name. Throws Error(kInvalidInput) for a bad URL.
  ApiClient connect() const;
  std::string server_url() const;
  std::string bearer_token() const;
};

// The server URL from `flag`, else $MAGBRUSH_SERVER, else http://127.0.0.1:8080.
std::string default_server_url(const std::string& flag);
// The token from `flag`, else $MAGBRUSH_TOKEN, else empty (no authentication).
std::string default_token(const std::string& flag);

}  // namespace magbrush
