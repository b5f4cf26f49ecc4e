// The API on a listening socket: an httplib::Server with the Api and the dashboard (its pages
// at the root, dashboard.h) attached, its limits and timeouts set, serving on a thread of its
// own.
#pragma once

#include <httplib.h>

#include <memory>
#include <string>
#include <thread>

#include "server/http/api.h"
#include "server/http/dashboard.h"

namespace magbrush {

struct ListenOptions {
  std::string host = "127.0.0.1";  // loopback unless told otherwise
  int port = 8080;                 // 0: any free port
  int read_timeout_s = 30;         // a client that stops sending mid-request is dropped
  int write_timeout_s = 30;
  // Connections the kernel queues before the server accepts them. Debian's compiled httplib
  // listens with a backlog of 5: 8 workers connecting at once overflowed it, and each dropped
  // connection waited a second for its SYN to be sent again (the 1.1 s claims of the bench).
  int listen_backlog = 1024;
};

class ApiServer {
 public:
  ApiServer(Queue& queue, ApiOptions api, ListenOptions listen);
  ~ApiServer();  // stops
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  // Binds and starts serving on a thread. Returns the port. Throws Error(kIo) if it cannot bind.
  int start();
  void stop();
  int port() const { return port_; }
  std::string url() const;

 private:
  httplib::Server server_;
  Api api_;
  Dashboard dashboard_;
  ListenOptions listen_;
  int port_ = 0;
  int listen_fd_ = -1;  // the bound socket, seen by the socket-options hook
  std::thread thread_;
};

}  // namespace magbrush
