// Raw HTTP over a loopback socket for the integration tests: the request's bytes exactly as
// written (no client library to normalise a path or fix a header), the status and body of the
// answer.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace magbrush::testing {

inline int port_of(const std::string& url) { return std::stoi(url.substr(url.rfind(':') + 1)); }

struct RawReply {
  int status = 0;  // 0: no HTTP answer (connection closed or timed out)
  std::string body;
};

// Sends `request` as bytes on a new connection, closes the sending side when `half_close`
// (a client that goes away mid-request), reads until the server closes or 20 s pass.
inline RawReply raw_exchange(int port, const std::string& request, bool half_close = false) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("socket");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return {};
  }
  for (std::size_t sent = 0; sent < request.size();) {
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += std::size_t(n);
  }
  if (half_close) shutdown(fd, SHUT_WR);
  std::string in;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 200) <= 0) continue;
    char buf[65536];
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    in.append(buf, std::size_t(n));
  }
  close(fd);
  RawReply r;
  if (in.rfind("HTTP/1.1 ", 0) != 0 || in.size() < 12) return r;
  r.status = std::stoi(in.substr(9, 3));
  const auto end = in.find("\r\n\r\n");
  if (end != std::string::npos) r.body = in.substr(end + 4);
  return r;
}

inline std::string request(const std::string& method, const std::string& path,
                           const std::string& body,
                           const std::string& content_type = "application/json") {
  std::string r = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!content_type.empty()) r += "Content-Type: " + content_type + "\r\n";
  return r + "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace magbrush::testing
