// A thin RAII layer over SQLite: a connection, prepared statements with bound values (values
// are never spliced into SQL text), and transactions.
//
// Every failure throws Error(kIo) naming the SQL and SQLite's message. Not thread-safe: one
// Db per thread, or a lock around it (the Queue holds one).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

struct sqlite3;
struct sqlite3_stmt;

namespace magbrush {

class Db;

// A prepared statement. Bind by 1-based index, then step() until it returns false.
class Stmt {
 public:
  Stmt(Db& db, const std::string& sql);
  ~Stmt();
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int index, std::int64_t value);
  Stmt& bind(int index, int value) { return bind(index, std::int64_t(value)); }
  Stmt& bind(int index, double value);
  Stmt& bind(int index, const std::string& value);
  Stmt& bind(int index, const char* value) { return bind(index, std::string(value)); }
  Stmt& bind_null(int index);
  // Binds value, or NULL when empty.
  Stmt& bind_optional(int index, const std::optional<std::string>& value);

  // Runs one step: true when a row is available, false when done.
  [[nodiscard]] bool step();
  // Steps to completion (for statements without result rows).
  void run();
  // Clears bindings and rewinds, ready for reuse.
  void reset();

  int columns() const;
  std::string column_name(int index) const;
  bool is_null(int index) const;
  // SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB or SQLITE_NULL.
  int column_type(int index) const;
  std::int64_t int64(int index) const;
  double real(int index) const;
  std::string text(int index) const;

 private:
  Db& db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

class Db {
 public:
  // Opens (creating) the database at `path` (":memory:" for a private in-memory one), in WAL
  // mode with the given busy timeout and foreign keys on.
  Db(const std::string& path, int busy_timeout_ms);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  // Runs SQL without parameters (schema statements, BEGIN/COMMIT).
  void exec(const std::string& sql);
  // A statement prepared once and kept for the life of the connection, reset for reuse.
  Stmt& cached(const std::string& sql);
  std::int64_t last_insert_rowid() const;
  int changes() const;
  sqlite3* handle() { return db_; }
  const std::string& path() const { return path_; }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
  std::map<std::string, std::unique_ptr<Stmt>> cache_;
};

// A transaction: BEGIN IMMEDIATE (takes the write lock at once, so a read-then-write never
// fails half-way with a busy snapshot) or BEGIN DEFERRED for read-only work. Rolls back in
// the destructor unless commit() was called.
class Transaction {
 public:
  enum class Kind { kImmediate, kDeferred };
  explicit Transaction(Db& db, Kind kind = Kind::kImmediate);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Db& db_;
  bool open_ = true;
};

// A double-quoted SQL identifier (quotes inside doubled), for names that cannot be bound.
std::string quote_identifier(const std::string& name);

}  // namespace magbrush
