#include "server/http/http_server.h"

#include <sys/socket.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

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
  // httplib calls this on the socket it binds (the last call: the one that bound); start()
  // then raises its backlog.
  server_.set_socket_options([this](socket_t sock) {
    httplib::default_socket_options(sock);
    listen_fd_ = sock;
  });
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
  // listen(2) again on the listening socket sets its backlog (Linux, and POSIX allows it);
  // httplib's own call used 5. Refused, the server still works with the small queue.
  if (listen_fd_ >= 0 && ::listen(listen_fd_, listen_.listen_backlog) != 0) {
    std::fprintf(stderr, "magbrush: cannot raise the listen backlog to %d: %s\n",
                 listen_.listen_backlog, std::strerror(errno));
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
