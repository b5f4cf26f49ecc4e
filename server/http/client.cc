#include "server/http/client.h"

#include <cstdlib>
#include <fstream>

#include "core/error.h"
#include "jobs/json_input.h"
#include "server/http/file_body.h"

namespace magbrush {

nlohmann::json HttpReply::json() const {
  // Replies are bigger than requests (job lists, summary tables) but as deep as they.
  JsonLimits limits;
  limits.max_bytes = std::size_t(1) << 30;
  limits.max_object_keys = 100000;
  limits.max_array_elements = 10000000;
  try {
    return parse_json_text(body, limits, "server reply");
  } catch (const JsonInputError&) {
    return nullptr;
  }
}

std::string HttpReply::error_message() const {
  const auto j = json();
  if (j.is_object() && j.contains("error") && j["error"].is_object()) {
    const nlohmann::json& e = j["error"];
    const std::string m =
        e.contains("message") && e["message"].is_string() ? e["message"].get<std::string>() : "";
    const std::string p =
        e.contains("pointer") && e["pointer"].is_string() ? e["pointer"].get<std::string>() : "";
    return p.empty() ? m : m + " (at " + p + ")";
  }
  return printable(body, 500);
}

ApiClient::ApiClient(const std::string& url, const std::string& token) : token_(token) {
  std::string u = url;
  while (!u.empty() && u.back() == '/') u.pop_back();
  if (u.size() >= 7 && u.compare(u.size() - 7, 7, "/api/v1") == 0) u.resize(u.size() - 7);
  if (u.rfind("http://", 0) != 0) {
    throw Error(Code::kInvalidInput, "server URL must start with http://, got \"" + url + "\"");
  }
  url_ = u;
  client_ = std::make_unique<httplib::Client>(url_);
  client_->set_connection_timeout(5, 0);
  client_->set_read_timeout(120, 0);
  client_->set_write_timeout(120, 0);
}

httplib::Headers ApiClient::headers() const {
  httplib::Headers h;
  if (!token_.empty()) h.emplace("Authorization", "Bearer " + token_);
  return h;
}

namespace {
HttpReply reply_of(const httplib::Result& r, const std::string& url, const std::string& path) {
  if (!r) {
    throw Error(Code::kIo, "cannot reach the magbrush server at " + url + " (" + path +
                               "): " + httplib::to_string(r.error()));
  }
  return HttpReply{r->status, r->body};
}
}  // namespace

HttpReply ApiClient::get(const std::string& path) {
  return reply_of(client_->Get(("/api/v1" + path).c_str(), headers()), url_, path);
}

HttpReply ApiClient::post(const std::string& path, const nlohmann::json& body) {
  return reply_of(
      client_->Post(("/api/v1" + path).c_str(), headers(), dump_json(body), "application/json"),
      url_, path);
}

HttpReply ApiClient::put_file(const std::string& path, const std::string& file) {
  const auto body = open_file_body(file);
  if (!body) throw Error(Code::kIo, "cannot read " + file);
  auto r = client_->Put(("/api/v1" + path).c_str(), headers(), body->size_bytes, body->provider,
                        "application/x-hdf5");
  return reply_of(r, url_, path);
}

int ApiClient::download(const std::string& path, const std::string& file) {
  const std::string part = file + ".part";
  std::ofstream out(part, std::ios::binary | std::ios::trunc);
  int status = 0;
  auto r = client_->Get(("/api/v1" + path).c_str(), headers(),
                        [&](const httplib::Response& res) {
                          status = res.status;
                          return true;
                        },
                        [&](const char* data, std::size_t n) {
                          if (status == 200) out.write(data, std::streamsize(n));
                          return true;
                        });
  out.close();
  if (!r) {
    std::remove(part.c_str());
    throw Error(Code::kIo, "cannot reach the magbrush server at " + url_ + ": " +
                               httplib::to_string(r.error()));
  }
  if (status == 200) {
    std::rename(part.c_str(), file.c_str());
  } else {
    std::remove(part.c_str());
  }
  return status;
}

}  // namespace magbrush
