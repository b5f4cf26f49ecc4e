// The worker protocol: claim a lease, heartbeat, upload the result, complete or fail.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>

#include "server/http/route.h"

namespace magbrush::http {

namespace fs = std::filesystem;

namespace {

// The HDF5 signature (\x89 H D F \r \n \x1a \n) and the superblock version byte after it: an
// upload that does not start so is refused before it replaces anything.
const std::string kHdf5Head("\x89HDF\r\n\x1a\n\0", 9);

// The part file of an upload, written with write(2) so that a full disk is seen as ENOSPC
// (a stream would only say that it failed). close() returns the first errno, 0 if none.
class UploadFile {
 public:
  explicit UploadFile(const fs::path& path)
      : fd_(::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)) {
    if (fd_ < 0) errno_ = errno;
  }
  ~UploadFile() { close(); }
  UploadFile(const UploadFile&) = delete;
  UploadFile& operator=(const UploadFile&) = delete;
  void write(const char* data, std::size_t n) {
    while (errno_ == 0 && n > 0) {
      const ssize_t w = ::write(fd_, data, n);
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) {
        errno_ = errno;
        return;
      }
      data += w;
      n -= std::size_t(w);
    }
  }
  int close() {
    if (fd_ >= 0) {
      if (errno_ == 0 && ::fsync(fd_) != 0) errno_ = errno;
      if (::close(fd_) != 0 && errno_ == 0) errno_ = errno;
      fd_ = -1;
    }
    return errno_;
  }

 private:
  int fd_ = -1;
  int errno_ = 0;
};

// Removes the uploads of leases that ended without completing (a worker killed between its
// upload and its completion; the soak found them left for good). An upload of a live lease
// (a completion in flight) stays; one whose lease ended could never be completed.
void remove_orphan_uploads(Queue& q, const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (!q.lease_job(name.substr(0, name.find('.')))) fs::remove(e.path(), ec);
  }
}

}  // namespace

void add_lease_routes(std::vector<Route>& r, Queue* q, const ApiOptions* o) {
  const auto lease_or_409 = [q](const std::string& token) {
    auto id = q->lease_job(token);
    if (!id) {
      throw HttpError(409, "lease_lost",
                      "lease " + token.substr(0, 8) +
                          "... no longer holds a running job (it expired, or the job finished or "
                          "was cancelled)");
    }
    return *id;
  };
  const auto upload_path = [o](const std::string& token) {
    return fs::path(o->data_dir) / "uploads" / (token + ".h5");
  };
  const auto add = [&r](const char* method, const char* path, Handler h) {
    add_route(r, method, path, std::move(h));
  };

  // Leases ended (Queue::leases_ended) when the upload directory was last listed; the first
  // claim lists it (uploads left by a server that was killed), later ones only when a lease
  // ended since, or a second after the last listing (an upload renamed into place just after
  // its lease expired). A claim no longer lists the directory each time.
  struct UploadSweep {
    std::mutex mutex;
    bool done = false;
    std::uint64_t ended = 0;
    std::chrono::steady_clock::time_point at;
  };
  const auto sweep = std::make_shared<UploadSweep>();
  add("POST", "/leases", [q, o, sweep](const auto& req, auto& res) {
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("worker") || !body["worker"].is_string() ||
        body["worker"].get<std::string>().empty() ||
        body["worker"].get<std::string>().size() > 200) {
      throw HttpError(422, "invalid_request",
                      "body must be {\"worker\": name} with a name of 1 to 200 characters",
                      "/worker");
    }
    const auto lease = q->claim(body["worker"].get<std::string>());
    // The claim has just ended the expired leases: their uploads go at once, before the job
    // runs again.
    {
      const std::lock_guard lock(sweep->mutex);
      const std::uint64_t ended = q->leases_ended();
      const auto now = std::chrono::steady_clock::now();
      if (!sweep->done || ended != sweep->ended || now - sweep->at > std::chrono::seconds(1)) {
        remove_orphan_uploads(*q, fs::path(o->data_dir) / "uploads");
        sweep->done = true;
        sweep->ended = ended;
        sweep->at = now;
      }
    }
    if (!lease) {
      res.status = 204;
      return;
    }
    json reply = {{"job_id", lease->job_id},
                  {"lease", lease->token},
                  {"attempt", lease->attempt},
                  {"lease_s", o->lease_s},
                  {"heartbeat_s", o->heartbeat_s}};
    // A job that starts from another's final state: the job whose result holds it.
    if (lease->initial_state_job != 0) reply["initial_state_job"] = lease->initial_state_job;
    // The spec goes in as it is stored (JSON text the queue wrote with dump_json): parsing and
    // dumping it again was a tenth of a claim's time.
    std::string text = dump_json(reply);
    text.back() = ',';
    text += "\"spec\":" + (lease->spec_json.empty() ? std::string("null") : lease->spec_json);
    text += "}\n";
    res.status = 200;
    res.set_content(text, kJsonType);
  });
  add("POST", "/leases/{lease}/heartbeat", [q, o](const auto& req, auto& res) {
    const std::string token = req.matches[1];
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("fraction") || !body["fraction"].is_number()) {
      throw HttpError(422, "invalid_request", "body must be {\"fraction\": number, ...}",
                      "/fraction");
    }
    json detail = json::object();
    for (const char* k : {"simulated_time_s", "steps_per_s", "phase"}) {
      if (body.contains(k)) detail[k] = body[k];
    }
    const HeartbeatReply reply = q->heartbeat(token, body["fraction"].get<double>(), detail);
    if (reply == HeartbeatReply::kLost) {
      throw HttpError(409, "lease_lost",
                      "lease no longer holds a running job: stop and take the next");
    }
    send_json(res, 200, {{"cancel", reply == HeartbeatReply::kCancel}, {"lease_s", o->lease_s}});
  });
  r.push_back(Route{
      RouteInfo{"PUT", std::string(kPrefix) + "/leases/{lease}/result", true}, nullptr,
      [lease_or_409, upload_path, o](const auto& req, auto& res,
                                     const httplib::ContentReader& reader) {
        const std::string token = req.matches[1];
        const std::string limit_message = "result upload exceeds the limit of " +
                                          std::to_string(o->max_upload_bytes) +
                                          " bytes; nothing was stored";
        // Declared too large: refused before a byte is read (httplib would stop reading at the
        // limit, which looked like a truncated upload).
        const std::string length = req.get_header_value("Content-Length");
        if (!length.empty() && length.size() <= 18 &&
            std::all_of(length.begin(), length.end(), ::isdigit) &&
            std::stoull(length) > o->max_upload_bytes) {
          res.set_header("Connection", "close");
          throw HttpError(413, "body_too_large", limit_message);
        }
        const fs::path final_path = upload_path(token);
        const fs::path part = final_path.string() + ".part";
        UploadFile out(part);
        std::size_t bytes = 0;
        bool too_large = false;
        std::string head;  // the first bytes, for the HDF5 signature
        const bool complete = reader([&](const char* data, std::size_t n) {
          bytes += n;
          if (bytes > o->max_upload_bytes) too_large = true;
          if (head.size() < kHdf5Head.size())
            head.append(data, std::min(n, kHdf5Head.size() - head.size()));
          if (!too_large) out.write(data, n);
          return true;  // keep reading: the connection stays usable
        });
        const int write_errno = out.close();
        const auto refuse = [&part](int status, const char* code, const std::string& message) {
          std::error_code ec;
          fs::remove(part, ec);
          throw HttpError(status, code, message);
        };
        if (!complete) {  // the client stopped mid-body (a truncated chunked upload): keep nothing
          refuse(400, "truncated_upload",
                 "the result upload ended before its last byte; nothing was stored");
        }
        if (too_large) refuse(413, "body_too_large", limit_message);  // chunked, past the limit
        if (head.size() < kHdf5Head.size() || head.compare(0, 8, kHdf5Head, 0, 8) != 0 ||
            std::uint8_t(head[8]) > 3) {
          refuse(422, "invalid_result",
                 "the uploaded result (" + std::to_string(bytes) +
                     " bytes) is not an HDF5 file: it does not start with the HDF5 signature "
                     "and a superblock version 0-3; nothing was stored");
        }
        if (write_errno == ENOSPC || write_errno == EDQUOT) {
          refuse(507, "no_space",
                 "no space left on device: the server's data directory (" + o->data_dir +
                     ") is full; the result was not stored");
        }
        if (write_errno != 0) {
          refuse(500, "io",
                 "could not store the uploaded result: " + std::string(std::strerror(write_errno)));
        }
        lease_or_409(token);  // refuse an upload for a lease that is gone
        fs::rename(part, final_path);
        send_json(res, 200, {{"bytes", bytes}});
      }});
  add("POST", "/leases/{lease}/complete",
      [q, o, lease_or_409, upload_path](const auto& req, auto& res) {
        const std::string token = req.matches[1];
        const json body = parse_body(req, o->max_body_bytes);
        if (!body.is_object() || !body.contains("summary")) {
          throw HttpError(422, "invalid_request", "body must be {\"summary\": {...}}", "/summary");
        }
        const std::int64_t job_id = lease_or_409(token);
        const fs::path upload = upload_path(token);
        if (!fs::exists(upload)) {
          throw HttpError(409, "no_result",
                          "no result uploaded for this lease: PUT it to .../result first");
        }
        const std::string relative = "results/job-" + std::to_string(job_id) + ".h5";
        const fs::path final_path = fs::path(o->data_dir) / relative;
        fs::rename(upload, final_path);
        bool ok = false;
        try {
          ok = q->complete(token, relative, body["summary"]);
        } catch (...) {
          fs::remove(final_path);
          throw;
        }
        if (!ok) {
          fs::remove(final_path);
          throw HttpError(409, "lease_lost", "lease no longer holds a running job");
        }
        send_json(res, 200, {{"job_id", job_id}, {"state", "succeeded"}});
      });
  add("POST", "/leases/{lease}/fail", [q, o, upload_path](const auto& req, auto& res) {
    const std::string token = req.matches[1];
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("code") || !body["code"].is_string() ||
        !body.contains("message") || !body["message"].is_string()) {
      throw HttpError(422, "invalid_request",
                      "body must be {\"code\": string, \"message\": string}");
    }
    std::error_code ec;
    fs::remove(upload_path(token), ec);
    if (!q->fail(token, body["code"].get<std::string>(), body["message"].get<std::string>())) {
      throw HttpError(409, "lease_lost", "lease no longer holds a running job");
    }
    send_json(res, 200, {{"state", body["code"] == "cancelled" ? "cancelled" : "failed"}});
  });
  // The worker was stopped (SIGTERM: Slurm's scancel, preemption or time limit) and gives the
  // job back: queued again at once rather than at the lease's expiry (docs/reliability.md).
  add("POST", "/leases/{lease}/release", [q, o, upload_path](const auto& req, auto& res) {
    const std::string token = req.matches[1];
    const json body = parse_body(req, o->max_body_bytes);
    if (!body.is_object() || !body.contains("reason") || !body["reason"].is_string()) {
      throw HttpError(422, "invalid_request", "body must be {\"reason\": string}", "/reason");
    }
    std::error_code ec;
    fs::remove(upload_path(token), ec);
    const std::optional<std::int64_t> job_id = q->lease_job(token);
    if (!job_id || !q->release(token, "released: " + body["reason"].get<std::string>())) {
      throw HttpError(409, "lease_lost", "lease no longer holds a running job");
    }
    const std::optional<JobRecord> job = q->job(*job_id);
    send_json(res, 200, {{"job_id", *job_id}, {"state", job ? state_name(job->state) : "queued"}});
  });
}

}  // namespace magbrush::http
