// An HTTP error answer: status plus the body {"error": {"code", "message", "pointer"}}.
// Handlers throw it; the server's one exception handler writes it (and maps magbrush::Error).
#pragma once

#include <stdexcept>
#include <string>

namespace magbrush {

class HttpError : public std::runtime_error {
 public:
  HttpError(int status, std::string code, const std::string& message, std::string pointer = "")
      : std::runtime_error(message),
        status_(status),
        code_(std::move(code)),
        pointer_(std::move(pointer)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& pointer() const { return pointer_; }

 private:
  int status_;
  std::string code_;
  std::string pointer_;
};

}  // namespace magbrush
