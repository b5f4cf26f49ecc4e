#include "jobs/sqlite.h"

#include <sqlite3.h>

#include "core/error.h"

namespace magbrush {
namespace {

[[noreturn]] void fail(sqlite3* db, const std::string& what, const std::string& sql) {
  throw Error(Code::kIo,
              what + ": " + (db ? sqlite3_errmsg(db) : "out of memory") +
                  (sql.empty() ? "" : " (in: " + sql.substr(0, 200) + ")"),
              Where{-1, -1, "sqlite", ""});
}

}  // namespace

Stmt::Stmt(Db& db, const std::string& sql) : db_(db), sql_(sql) {
  if (sqlite3_prepare_v2(db_.handle(), sql.c_str(), int(sql.size()), &stmt_, nullptr) !=
      SQLITE_OK) {
    fail(db_.handle(), "preparing a statement", sql);
  }
}

Stmt::~Stmt() { sqlite3_finalize(stmt_); }

Stmt& Stmt::bind(int index, std::int64_t value) {
  if (sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK) fail(db_.handle(), "binding", sql_);
  return *this;
}

Stmt& Stmt::bind(int index, double value) {
  if (sqlite3_bind_double(stmt_, index, value) != SQLITE_OK) fail(db_.handle(), "binding", sql_);
  return *this;
}

Stmt& Stmt::bind(int index, const std::string& value) {
  if (sqlite3_bind_text(stmt_, index, value.data(), int(value.size()), SQLITE_TRANSIENT) !=
      SQLITE_OK) {
    fail(db_.handle(), "binding", sql_);
  }
  return *this;
}

Stmt& Stmt::bind_null(int index) {
  if (sqlite3_bind_null(stmt_, index) != SQLITE_OK) fail(db_.handle(), "binding", sql_);
  return *this;
}

Stmt& Stmt::bind_optional(int index, const std::optional<std::string>& value) {
  return value ? bind(index, *value) : bind_null(index);
}

bool Stmt::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  fail(db_.handle(), "running a statement", sql_);
}

void Stmt::run() {
  while (step()) {
  }
}

void Stmt::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

int Stmt::columns() const { return sqlite3_column_count(stmt_); }
std::string Stmt::column_name(int index) const { return sqlite3_column_name(stmt_, index); }
bool Stmt::is_null(int index) const { return sqlite3_column_type(stmt_, index) == SQLITE_NULL; }
int Stmt::column_type(int index) const { return sqlite3_column_type(stmt_, index); }
std::int64_t Stmt::int64(int index) const { return sqlite3_column_int64(stmt_, index); }
double Stmt::real(int index) const { return sqlite3_column_double(stmt_, index); }

std::string Stmt::text(int index) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, index));
  return p ? std::string(p, std::size_t(sqlite3_column_bytes(stmt_, index))) : std::string();
}

Db::Db(const std::string& path, int busy_timeout_ms) : path_(path) {
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    std::string message = "opening database " + path;
    sqlite3* db = db_;
    db_ = nullptr;
    const std::string why = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw Error(Code::kIo, message + ": " + why, Where{-1, -1, "sqlite", ""});
  }
  sqlite3_busy_timeout(db_, busy_timeout_ms);
  exec("PRAGMA journal_mode=WAL");
  // NORMAL is durable in WAL mode against a crash of the process (what the server must
  // survive); only a power loss may lose the last transactions.
  exec("PRAGMA synchronous=NORMAL");
  exec("PRAGMA foreign_keys=ON");
}

Db::~Db() {
  cache_.clear();  // statements before the connection
  sqlite3_close(db_);
}

void Db::exec(const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string why = message ? message : sqlite3_errmsg(db_);
    sqlite3_free(message);
    throw Error(Code::kIo, "sqlite: " + why + " (in: " + sql.substr(0, 200) + ")",
                Where{-1, -1, "sqlite", ""});
  }
}

Stmt& Db::cached(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) it = cache_.emplace(sql, std::make_unique<Stmt>(*this, sql)).first;
  it->second->reset();
  return *it->second;
}

std::int64_t Db::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
int Db::changes() const { return sqlite3_changes(db_); }

Transaction::Transaction(Db& db, Kind kind) : db_(db) {
  db_.exec(kind == Kind::kImmediate ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
}

Transaction::~Transaction() {
  if (open_) {
    try {
      db_.exec("ROLLBACK");
    } catch (...) {  // a failed rollback leaves SQLite to roll back on close
    }
  }
}

void Transaction::commit() {
  db_.exec("COMMIT");
  open_ = false;
}

std::string quote_identifier(const std::string& name) {
  std::string out = "\"";
  for (char c : name) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace magbrush
