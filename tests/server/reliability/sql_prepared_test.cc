// Issue 14, security: every SQL statement of the program is prepared text with bound values,
// never a value formatted into SQL. A check over the source tree (engine/, jobs/, server/):
// each place that hands SQL to SQLite (Db::exec, Db::cached, a Stmt, sqlite3_exec and
// sqlite3_prepare*) must pass it text built only from string literals, constants initialised
// with literals, quote_identifier() (a name, which SQL cannot bind), and local strings built
// the same way; a ternary may choose between such texts. Anything else (std::to_string, a
// parameter, a member, a call) fails the test with the file, line and expression. Only
// jobs/sqlite.cc, the one funnel to SQLite, calls sqlite3_* with the SQL it was given.
// The checker runs first on snippets that must fail, so a checker that sees nothing fails too.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace magbrush {
namespace sql_prepared_test {

namespace fs = std::filesystem;

struct Token {
  enum Kind { kString, kChar, kName, kNumber, kPunct } kind;
  std::string text;
  int line;
};

// C++ tokens without comments and preprocessor lines; adjacent literals stay separate tokens.
std::vector<Token> tokenize(const std::string& src) {
  std::vector<Token> out;
  int line = 1;
  std::size_t i = 0;
  const auto is_name = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  };
  bool line_start = true;
  while (i < src.size()) {
    const char c = src[i];
    if (c == '\n') {
      ++line;
      ++i;
      line_start = true;
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    if (line_start && c == '#') {  // a preprocessor line (with its continuations)
      while (i < src.size() && !(src[i] == '\n' && src[i - 1] != '\\')) ++i;
      continue;
    }
    line_start = false;
    if (src.compare(i, 2, "//") == 0) {
      while (i < src.size() && src[i] != '\n') ++i;
      continue;
    }
    if (src.compare(i, 2, "/*") == 0) {
      const std::size_t end = src.find("*/", i + 2);
      for (std::size_t k = i; k < std::min(end, src.size()); ++k) line += src[k] == '\n';
      i = end == std::string::npos ? src.size() : end + 2;
      continue;
    }
    const int at = line;
    // Raw string: [u8|u|U|L]R"delim( ... )delim"
    std::size_t r = i;
    while (r < src.size() && r < i + 2 &&
           (src[r] == 'u' || src[r] == '8' || src[r] == 'U' || src[r] == 'L'))
      ++r;
    if (src.compare(r, 2, "R\"") == 0) {
      const std::size_t open = src.find('(', r + 2);
      const std::string delim = ")" + src.substr(r + 2, open - r - 2) + "\"";
      const std::size_t end = src.find(delim, open);
      const std::size_t stop = end == std::string::npos ? src.size() : end + delim.size();
      for (std::size_t k = i; k < stop; ++k) line += src[k] == '\n';
      out.push_back({Token::kString, src.substr(i, stop - i), at});
      i = stop;
      continue;
    }
    if (c == '"' || c == '\'') {
      std::size_t k = i + 1;
      while (k < src.size() && src[k] != c) k += src[k] == '\\' ? 2 : 1;
      out.push_back({c == '"' ? Token::kString : Token::kChar, src.substr(i, k + 1 - i), at});
      i = k + 1;
      continue;
    }
    if (is_name(c)) {
      std::size_t k = i;
      while (k < src.size() && (is_name(src[k]) || (src[k] == '\'' && std::isdigit(c)))) ++k;
      // String literal prefixes (u8"...") belong to the literal.
      if (k < src.size() && src[k] == '"' && !std::isdigit(c) && k - i <= 2) {
        std::size_t e = k + 1;
        while (e < src.size() && src[e] != '"') e += src[e] == '\\' ? 2 : 1;
        out.push_back({Token::kString, src.substr(i, e + 1 - i), at});
        i = e + 1;
        continue;
      }
      out.push_back({std::isdigit(c) ? Token::kNumber : Token::kName, src.substr(i, k - i), at});
      i = k;
      continue;
    }
    for (const char* p : {"::", "->", "+=", "==", "!=", "<=", ">=", "&&", "||", "<<", ">>"}) {
      if (src.compare(i, 2, p) == 0) {
        out.push_back({Token::kPunct, p, at});
        i += 2;
        goto next;
      }
    }
    out.push_back({Token::kPunct, std::string(1, c), at});
    ++i;
  next:;
  }
  return out;
}

using Tokens = std::vector<Token>;

// The tokens from `open` (an opening bracket) to its match, exclusive; `end` the match's index.
Tokens inside(const Tokens& t, std::size_t open, std::size_t* end) {
  int depth = 0;
  for (std::size_t k = open; k < t.size(); ++k) {
    const std::string& s = t[k].text;
    if (t[k].kind == Token::kPunct && (s == "(" || s == "[" || s == "{")) ++depth;
    if (t[k].kind == Token::kPunct && (s == ")" || s == "]" || s == "}") && --depth == 0) {
      *end = k;
      return Tokens(t.begin() + long(open) + 1, t.begin() + long(k));
    }
  }
  *end = t.size();
  return {};
}

// Splits at `sep` outside brackets.
std::vector<Tokens> split(const Tokens& t, const std::string& sep) {
  std::vector<Tokens> parts(1);
  int depth = 0;
  for (const Token& x : t) {
    if (x.kind == Token::kPunct && (x.text == "(" || x.text == "[" || x.text == "{")) ++depth;
    if (x.kind == Token::kPunct && (x.text == ")" || x.text == "]" || x.text == "}")) --depth;
    if (depth == 0 && x.kind == Token::kPunct && x.text == sep) {
      parts.emplace_back();
    } else {
      parts.back().push_back(x);
    }
  }
  return parts;
}

std::string text_of(const Tokens& t) {
  std::string s;
  for (const Token& x : t) s += (s.empty() ? "" : " ") + x.text;
  return s.size() > 160 ? s.substr(0, 160) + " ..." : s;
}

class SqlChecker {
 public:
  explicit SqlChecker(std::string file, const std::string& src)
      : file_(std::move(file)), t_(tokenize(src)) {
    find_literal_constants();
    find_literal_loops();
  }

  // Every SQL call site: "file:line: expression" for each one that is not constant text.
  std::vector<std::string> violations(int* calls) {
    std::vector<std::string> out;
    const bool funnel =
        file_.size() >= 14 && file_.compare(file_.size() - 14, 14, "jobs/sqlite.cc") == 0;
    for (std::size_t k = 0; k + 1 < t_.size(); ++k) {
      const Token& x = t_[k];
      if (x.kind != Token::kName) continue;
      Tokens sql;
      bool found = false;
      if (x.text.rfind("sqlite3_exec", 0) == 0 || x.text.rfind("sqlite3_prepare", 0) == 0 ||
          x.text.rfind("sqlite3_mprintf", 0) == 0) {
        if (funnel) continue;
        out.push_back(file_ + ":" + std::to_string(x.line) + ": " + x.text +
                      " outside jobs/sqlite.cc (use Db and Stmt)");
        ++*calls;
        continue;
      }
      const bool member = k > 0 && (t_[k - 1].text == "." || t_[k - 1].text == "->");
      if (member && (x.text == "exec" || x.text == "cached") && t_[k + 1].text == "(") {
        std::size_t end;
        sql = inside(t_, k + 1, &end);
        found = true;
      } else if (x.text == "Stmt" && !(k > 0 && t_[k - 1].text == "class")) {
        std::size_t open = k + 1;
        if (t_[open].kind == Token::kName) ++open;  // Stmt name(db, sql)
        if (open < t_.size() && t_[open].text == "(") {
          std::size_t end;
          const auto args = split(inside(t_, open, &end), ",");
          if (args.size() == 2) {
            sql = args[1];
            found = true;
          }
        }
      }
      if (!found) continue;
      // A declaration in a header or the wrapper's own definition takes `const std::string&`.
      if (!sql.empty() && sql[0].text == "const") continue;
      ++*calls;
      std::set<std::string> seen;
      if (!constant(sql, seen))
        out.push_back(file_ + ":" + std::to_string(x.line) +
                      ": SQL built from a value: " + text_of(sql));
    }
    return out;
  }

 private:
  // Names declared `const char* const NAME` / `constexpr ... NAME` whose initialiser holds
  // string literals only (a migration array, a column list).
  void find_literal_constants() {
    for (std::size_t k = 0; k + 2 < t_.size(); ++k) {
      if (t_[k].text != "const" && t_[k].text != "constexpr") continue;
      std::size_t n = k;
      bool text = false;  // a char pointer or array: text
      while (n < t_.size() &&
             (t_[n].text == "const" || t_[n].text == "constexpr" || t_[n].text == "char" ||
              t_[n].text == "*" || t_[n].text == "inline" || t_[n].text == "static")) {
        text |= t_[n].text == "char";
        ++n;
      }
      if (n >= t_.size() || !text || t_[n].kind != Token::kName) continue;
      const std::string name = t_[n].text;
      std::size_t e = n + 1;
      if (e < t_.size() && t_[e].text == "[") e = e + 1 + (t_[e + 1].text == "]" ? 1 : 2);
      if (e >= t_.size() || t_[e].text != "=") continue;
      bool literal = true;
      std::size_t f = e + 1;
      for (; f < t_.size() && t_[f].text != ";"; ++f) {
        const Token& y = t_[f];
        if (!(y.kind == Token::kString || y.text == "{" || y.text == "}" || y.text == ","))
          literal = false;
      }
      if (literal) constants_.insert(name);
    }
  }

  // Loop variables over a braced list of literals: for (const char* t : {"a", "b"}).
  void find_literal_loops() {
    for (std::size_t k = 0; k + 2 < t_.size(); ++k) {
      if (t_[k].kind != Token::kName || t_[k + 1].text != ":" || t_[k + 2].text != "{") continue;
      std::size_t f = k + 3;
      bool literal = true;
      for (; f < t_.size() && t_[f].text != "}"; ++f)
        literal &= t_[f].kind == Token::kString || t_[f].text == ",";
      if (literal && f + 1 < t_.size() && t_[f + 1].text == ")") constants_.insert(t_[k].text);
    }
  }

  // The right-hand sides of every `name = ...;` and `name += ...;` in the file.
  std::vector<Tokens> assignments(const std::string& name) {
    std::vector<Tokens> out;
    for (std::size_t k = 0; k + 1 < t_.size(); ++k) {
      if (t_[k].text != name || t_[k].kind != Token::kName) continue;
      if (k > 0 && (t_[k - 1].text == "." || t_[k - 1].text == "->")) continue;
      if (t_[k + 1].text != "=" && t_[k + 1].text != "+=") continue;
      Tokens rhs;
      for (std::size_t f = k + 2; f < t_.size() && t_[f].text != ";"; ++f) rhs.push_back(t_[f]);
      out.push_back(rhs);
    }
    return out;
  }

  bool constant(const Tokens& e, std::set<std::string>& seen) {
    if (e.empty()) return false;
    const auto q = split(e, "?");
    if (q.size() == 2) {  // cond ? a : b (the condition chooses; it is not SQL)
      const auto branches = split(q[1], ":");
      return branches.size() == 2 && constant(branches[0], seen) && constant(branches[1], seen);
    }
    for (const Tokens& operand : split(e, "+")) {
      if (!constant_operand(operand, seen)) return false;
    }
    return true;
  }

  bool constant_operand(Tokens o, std::set<std::string>& seen) {
    // x.c_str()
    if (o.size() > 4 && o[o.size() - 4].text == "." && o[o.size() - 3].text == "c_str" &&
        o[o.size() - 2].text == "(" && o.back().text == ")")
      o.resize(o.size() - 4);
    if (o.empty()) return false;
    if (o.size() >= 2 && o[0].text == "(" && o.back().text == ")") {
      std::size_t end;
      const Tokens in = inside(o, 0, &end);
      if (end == o.size() - 1) return constant(in, seen);
    }
    bool literals = true;
    for (const Token& x : o) literals &= x.kind == Token::kString;
    if (literals) return true;
    // std::string(...), quote_identifier(...)
    std::size_t call = 0;
    std::string callee;
    while (call < o.size() && (o[call].kind == Token::kName || o[call].text == "::"))
      callee += o[call++].text;
    if (call < o.size() && o[call].text == "(" && o.back().text == ")") {
      std::size_t end;
      const Tokens arg = inside(o, call, &end);
      if (end != o.size() - 1) return false;
      if (callee == "quote_identifier") return true;  // an identifier, which SQL cannot bind
      if (callee == "std::string") return constant(arg, seen);
      return false;
    }
    if (o[0].kind != Token::kName) return false;
    const std::string name = o[0].text;
    if (o.size() == 1 || (o.size() >= 3 && o[1].text == "[" && o.back().text == "]")) {
      if (constants_.count(name)) return true;
      if (o.size() != 1) return false;
      // A local string built from constant text: every assignment to it must be constant.
      if (seen.count(name)) return true;  // sql = sql + ... refers back to itself
      seen.insert(name);
      const auto rhs = assignments(name);
      if (rhs.empty()) return false;  // a parameter or member: could hold anything
      for (const Tokens& r : rhs) {
        if (!constant(r, seen)) return false;
      }
      return true;
    }
    return false;
  }

  std::string file_;
  Tokens t_;
  std::set<std::string> constants_;
};

std::vector<std::string> check_snippet(const std::string& code, int* calls = nullptr) {
  int n = 0;
  auto v = SqlChecker("snippet.cc", code).violations(&n);
  if (calls) *calls = n;
  return v;
}

TEST(SqlPrepared, TheCheckRefusesValuesFormattedIntoSql) {
  const std::vector<std::string> bad = {
      R"c(void f(Db& db, int id) { db.exec("DELETE FROM jobs WHERE id = " + std::to_string(id)); })c",
      R"c(void f(const std::string& name) { Stmt s(*db_, "SELECT * FROM jobs WHERE owner = '" + name + "'"); })c",
      R"c(void f(std::string v) { std::string sql = "SELECT 1"; sql += v; db_->cached(sql); })c",
      R"c(void f(const std::string& q) { db_->exec(q); })c",
      R"c(void f(const char* x) { Stmt(*db_, x).run(); })c",
      R"c(void f(int id) { auto& s = db_->cached(std::string("SELECT ") + std::to_string(id)); })c",
      R"c(void f(bool b, int id) { db_->exec(b ? "BEGIN" : "DELETE FROM jobs WHERE id = " + std::to_string(id)); })c",
      R"c(void f(sqlite3* db, const std::string& q) { sqlite3_exec(db, q.c_str(), 0, 0, 0); })c",
      R"c(void f(const json& j) { db_->exec("INSERT INTO t VALUES ('" + j.dump() + "')"); })c",
      R"c(std::string kCols = make_columns(); void f() { db_->cached("SELECT " + kCols); })c",
      R"c(void f(const std::vector<std::string>& names) { for (const auto& t : names) { Stmt s(*db_, std::string("SELECT COUNT(*) FROM ") + t); } })c",
  };
  for (const std::string& code : bad) {
    int calls = 0;
    EXPECT_EQ(check_snippet(code, &calls).size(), 1u) << code;
    EXPECT_EQ(calls, 1) << code;
  }
  const std::vector<std::string> good = {
      R"c(void f() { db_->exec("PRAGMA journal_mode=WAL"); })c",
      R"c(void f(bool b) { db_.exec(b ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED"); })c",
      R"c(const char* const kCols = "id, name"; void f() { db_->cached(std::string("SELECT ") + kCols + " FROM t"); })c",
      R"c(const char* const kM[] = {R"sql(CREATE TABLE t (x);)sql", "CREATE INDEX i ON t(x);"}; void f(int v) { db_->exec(kM[v]); })c",
      R"c(void f(const std::string& n) { std::string sql = "INSERT INTO t ("; sql += quote_identifier(n); sql += ") VALUES (?)"; Stmt& s = db_->cached(sql); s.bind(1, n); })c",
      R"c(void f(int id) { Stmt s(*db_, "SELECT a FROM t WHERE id = ?" " AND x = 1"); s.bind(1, id); })c",
      R"c(void f() { for (const char* t : {"sweeps", "jobs"}) { Stmt s(*db_, std::string("SELECT COUNT(*) FROM ") + t); } })c",
  };
  for (const std::string& code : good) {
    int calls = 0;
    EXPECT_EQ(check_snippet(code, &calls), std::vector<std::string>{}) << code;
    EXPECT_EQ(calls, 1) << code;
  }
}

TEST(SqlPrepared, EveryStatementInTheSourceTreeIsConstantTextWithBoundValues) {
  std::vector<std::string> violations;
  int calls = 0, files = 0;
  for (const char* dir : {"engine", "jobs", "server"}) {
    for (const auto& e : fs::recursive_directory_iterator(fs::path(MAGBRUSH_SOURCE_DIR) / dir)) {
      const std::string ext = e.path().extension().string();
      if (!e.is_regular_file() || (ext != ".cc" && ext != ".h")) continue;
      std::ifstream in(e.path());
      std::stringstream src;
      src << in.rdbuf();
      const std::string rel = fs::relative(e.path(), MAGBRUSH_SOURCE_DIR).string();
      int n = 0;
      for (auto& v : SqlChecker(rel, src.str()).violations(&n)) violations.push_back(v);
      calls += n;
      files += n > 0;
    }
  }
  std::string report;
  for (const auto& v : violations) report += v + "\n";
  EXPECT_TRUE(violations.empty()) << report;
  // The queue has dozens of statements: a scan that finds few has stopped seeing them.
  EXPECT_GE(calls, 30) << "SQL call sites found in " << files << " files";
  std::printf("SQL check: %d call sites in %d files, every one constant text with bound values\n",
              calls, files);
}

}  // namespace sql_prepared_test
}  // namespace magbrush
