// A small HTTP client of the API, for the worker and the CLI commands.
//
// A transport failure (server down, refused, timed out) throws Error(kIo) naming the URL; an
// HTTP error status is returned to the caller, who knows what it means for its request.
#pragma once

#include <httplib.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace magbrush {

struct HttpReply {
  int status = 0;
  std::string body;
  // The body as JSON (null when it is not JSON).
  nlohmann::json json() const;
  // "message" of an error body {"error": {...}}, else the body.
  std::string error_message() const;
};

class ApiClient {
 public:
  // url: "http://host:port" (a trailing slash or /api/v1 is accepted); token may be empty.
  ApiClient(const std::string& url, const std::string& token);
  // path below /api/v1, e.g. "/jobs/3".
  HttpReply get(const std::string& path);
  HttpReply post(const std::string& path, const nlohmann::json& body);
  // Streams a file as the body of a PUT.
  HttpReply put_file(const std::string& path, const std::string& file);
  // GETs into a file; returns the status (the file is written only for 200).
  int download(const std::string& path, const std::string& file);
  const std::string& url() const { return url_; }

 private:
  httplib::Headers headers() const;
  std::string url_;
  std::string token_;
  std::unique_ptr<httplib::Client> client_;
};

}  // namespace magbrush
