#include "server/http/dashboard.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "core/error.h"
#include "jobs/json_input.h"
#include "server/http/dashboard_pages.h"
#include "server/http/html.h"
#include "server/http/http_error.h"
#include "server/http/web_assets.h"

namespace magbrush {
namespace {

using http::PageReply;

constexpr const char* kHtmlType = "text/html; charset=utf-8";

// The page of an error: the status, what went wrong, and a way back.
std::string error_page(int status, const std::string& message) {
  const std::string title = status == 404   ? "Not found"
                            : status == 400 ? "Bad request"
                                            : "Server error";
  return html::page({title, false}, "<h1>" + title + "</h1>\n<p class=\"error\">" +
                                        html::escape(message) +
                                        "</p>\n<p><a href=\"/\">Back to the queue</a></p>\n");
}

// Runs a page function; an exception becomes an error page (never a blank page).
template <class F>
void answer(httplib::Response& res, F make_page) {
  PageReply reply;
  try {
    reply = make_page();
  } catch (const HttpError& e) {
    reply = {e.status(), error_page(e.status(), e.what())};
  } catch (const Error& e) {
    const int status = e.code() == Code::kInvalidInput ? 400 : 500;
    reply = {status, error_page(status, e.message())};
  } catch (const std::exception& e) {
    std::cerr << "magbrush dashboard: " << e.what() << "\n";
    reply = {500, error_page(500, std::string("the server failed to draw this page: ") + e.what())};
  }
  res.status = reply.status;
  res.set_header("Cache-Control", "no-store");
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; img-src 'self' data:; style-src 'self'; "
                 "script-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'");
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_content(reply.html, kHtmlType);
}

// A picture or download that cannot be made: its status and the reason as plain text (an
// <img> shows its alt text; a person who opens the link reads why).
void answer_picture_error(httplib::Response& res, std::exception_ptr ep) {
  int status = 500;
  std::string message = "unknown error";
  try {
    std::rethrow_exception(ep);
  } catch (const HttpError& e) {
    status = e.status(), message = e.what();
  } catch (const Error& e) {
    status = e.code() == Code::kInvalidInput ? 409 : 500, message = e.message();
  } catch (const std::exception& e) {
    message = e.what();
  }
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(message + "\n", "text/plain; charset=utf-8");
}

}  // namespace

namespace http {

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::int64_t id_or_404(const std::string& text, const char* what) {
  if (text.empty() || text.size() > 18 ||
      !std::all_of(text.begin(), text.end(), [](unsigned char c) { return std::isdigit(c); })) {
    throw HttpError(
        404, "not_found",
        std::string("no ") + what + " \"" + printable(text, 80) + "\": ids are numbers");
  }
  return std::stoll(text);
}

std::string state_html(JobState state) {
  const std::string name = state_name(state);
  return "<span class=\"state-" + name + "\">" + name + "</span>";
}

std::string job_eta_text(const JobRecord& j, double now) {
  if (j.state != JobState::kRunning || !(j.progress > 0) || j.started_at_s <= 0) return "";
  const double elapsed = std::max(0.0, now - j.started_at_s);
  return html::duration_text(elapsed * (1.0 - std::min(1.0, j.progress)) / j.progress);
}

}  // namespace http

Dashboard::Dashboard(Queue& queue, std::string data_dir)
    : queue_(queue), data_dir_(std::move(data_dir)) {}

void Dashboard::attach(httplib::Server& server) {
  Queue* q = &queue_;
  const std::string* data = &data_dir_;
  server.Get("/", [q](const httplib::Request& req, httplib::Response& res) {
    answer(res, [&] { return http::home_page(*q, req); });
  });
  server.Get("/sweeps/([^/]*)", [q](const httplib::Request& req, httplib::Response& res) {
    answer(res, [&] { return http::sweep_page(*q, req, req.matches[1]); });
  });
  server.Get("/studies/([^/]*)", [q, data](const httplib::Request& req, httplib::Response& res) {
    answer(res, [&] { return http::study_page(*q, *data, req.matches[1]); });
  });
  server.Get("/studies/([^/]*)/(study\\.svg|study\\.csv|noise\\.csv|report\\.md)",
             [q, data](const httplib::Request& req, httplib::Response& res) {
               try {
                 http::study_file(*q, *data, req.matches[1], req.matches[2], res);
               } catch (...) {
                 answer_picture_error(res, std::current_exception());
               }
             });
  server.Get("/jobs/([^/]*)", [q, data](const httplib::Request& req, httplib::Response& res) {
    answer(res, [&] { return http::job_page(*q, *data, req, req.matches[1]); });
  });
  server.Get("/jobs/([^/]*)/(brush|potential|field)\\.png",
             [q, data](const httplib::Request& req, httplib::Response& res) {
               try {
                 http::job_picture(*q, *data, req.matches[1], req.matches[2], res);
               } catch (...) {
                 answer_picture_error(res, std::current_exception());
               }
             });
  server.Get("/jobs/([^/]*)/result\\.xdmf",
             [q, data](const httplib::Request& req, httplib::Response& res) {
               try {
                 http::job_xdmf(*q, *data, req.matches[1], res);
               } catch (...) {
                 answer_picture_error(res, std::current_exception());
               }
             });
  server.Get("/jobs/([^/]*)/series\\.csv",
             [q, data](const httplib::Request& req, httplib::Response& res) {
               try {
                 http::job_series_csv(*q, *data, req.matches[1], res);
               } catch (...) {
                 answer_picture_error(res, std::current_exception());
               }
             });
  server.Get("/static/([^/]*)", [](const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.matches[1];
    const auto bytes = http::web_asset(name);
    if (!bytes) {
      answer(res, [&]() -> PageReply {
        throw HttpError(404, "not_found", "no static file \"" + name + "\" on this server");
      });
      return;
    }
    const bool css = name.size() > 4 && name.compare(name.size() - 4, 4, ".css") == 0;
    res.status = 200;
    res.set_header("Cache-Control", "no-cache");
    res.set_content(std::string(*bytes),
                    css ? "text/css; charset=utf-8" : "text/javascript; charset=utf-8");
  });
}

}  // namespace magbrush
