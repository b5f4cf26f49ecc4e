#include "server/http/http_server.h"

#include "core/error.h"

namespace magbrush {

ApiServer::ApiServer(Queue& queue, ApiOptions api, ListenOptions listen)
    : api_(queue, api), dashboard_(queue, api.data_dir), listen_(std::move(listen)) {
  api_.attach(server_);
  dashboard_.attach(server_);
  server_.set_read_timeout(listen_.read_timeout_s, 0);
  server_.set_write_timeout(listen_.write_timeout_s, 0);
  // httplib's own limit covers result uploads; JSON bodies have the tighter one in the Api.
  server_.set_payload_max_length(api.max_upload_bytes);
}

ApiServer::~ApiServer() { stop(); }

int ApiServer::start() {
  if (listen_.port == 0) {
    port_ = server_.bind_to_any_port(listen_.host);
    if (port_ <= 0) throw Error(Code::kIo, "cannot bind to any port on " + listen_.host);
  } else {
    if (!server_.bind_to_port(listen_.host, listen_.port)) {
      throw Error(Code::kIo, "cannot bind to " + listen_.host + ":" + std::to_string(listen_.port) +
                                 " (in use? try --port 0 for any free port)");
    }
    port_ = listen_.port;
  }
  thread_ = std::thread([this] { server_.listen_after_bind(); });
  return port_;
}

void ApiServer::stop() {
  if (thread_.joinable()) {
    server_.stop();
    thread_.join();
  }
}

std::string ApiServer::url() const {
  return "http://" + listen_.host + ":" + std::to_string(port_);
}

}  // namespace magbrush
