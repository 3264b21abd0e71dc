// Inside the journal (rig/src/journal/*.cpp only): the SQLite connection,
// prepared statements and the one transaction helper. Not installed.
#pragma once

#include "ypsrig/rig/journal/journal.hpp"

#include <sqlite3.h>

#include <fmt/format.h>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ypsrig::rig::journal {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A random (version 4) UUID, evaluated per row by SQLite (randomblob is seeded
// from the OS): a run's stable identity across stations and servers.
inline constexpr const char* kUuidSql =
    "lower(hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' ||"
    " substr(hex(randomblob(2)), 2) || '-' || substr('89ab', 1 + (abs(random()) % 4), 1) ||"
    " substr(hex(randomblob(2)), 2) || '-' || hex(randomblob(6)))";

// One prepared statement: bind by position (1-based), step, read columns.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db), sql_(sql) {
    rc_ = sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &s_, nullptr);
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  bool ok() const { return rc_ == SQLITE_OK; }  // prepared
  Stmt& reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
    i_ = 0;
    return *this;
  }
  Stmt& bind(std::int64_t v) {
    sqlite3_bind_int64(s_, ++i_, v);
    return *this;
  }
  Stmt& bind(int v) { return bind(static_cast<std::int64_t>(v)); }
  Stmt& bind(double v) {
    if (std::isnan(v))
      sqlite3_bind_null(s_, ++i_);
    else
      sqlite3_bind_double(s_, ++i_, v);
    return *this;
  }
  Stmt& bind(const std::optional<double>& v) { return bind(v ? *v : kNaN); }
  Stmt& bind(const std::string& v) {
    sqlite3_bind_text(s_, ++i_, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind_blob(const void* p, std::size_t n) {
    sqlite3_bind_blob(s_, ++i_, p, static_cast<int>(n), SQLITE_STATIC);
    return *this;
  }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int step() { return sqlite3_step(s_); }
  std::int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
  double real(int c) const {
    return sqlite3_column_type(s_, c) == SQLITE_NULL ? kNaN : sqlite3_column_double(s_, c);
  }
  std::optional<double> opt(int c) const {
    if (sqlite3_column_type(s_, c) == SQLITE_NULL) return std::nullopt;
    return sqlite3_column_double(s_, c);
  }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  std::vector<std::uint16_t> blob_u16(int c) const {
    const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(s_, c));
    const int n = sqlite3_column_bytes(s_, c);
    std::vector<std::uint16_t> out(static_cast<std::size_t>(n) / 2);
    for (std::size_t k = 0; k < out.size(); ++k)
      out[k] = static_cast<std::uint16_t>(p[2 * k] | (p[2 * k + 1] << 8));  // little-endian
    return out;
  }
  std::vector<std::uint8_t> blob_bytes(int c) const {
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(s_, c));
    return p ? std::vector<std::uint8_t>(p, p + sqlite3_column_bytes(s_, c))
             : std::vector<std::uint8_t>{};
  }
  Error error() const {
    return Error{ErrorCode::kIo, fmt::format("sqlite: {}", sqlite3_errmsg(db_)), false, "journal",
                 sql_};
  }

 private:
  sqlite3* db_;
  const char* sql_;
  sqlite3_stmt* s_ = nullptr;
  int rc_ = SQLITE_OK;  // of prepare
  int i_ = 0;
};

struct Journal::Impl {
  std::string path;
  sqlite3* db = nullptr;
  std::map<const char*, std::unique_ptr<Stmt>> cache;

  ~Impl() {
    cache.clear();
    if (db) sqlite3_close(db);
  }
  Error err(const std::string& what) const {
    return Error{ErrorCode::kIo, fmt::format("sqlite: {}: {}", what, sqlite3_errmsg(db)), false,
                 "journal", path};
  }
  Result<void> exec(const char* sql) {
    // A statement left on a row keeps a read open and would block COMMIT.
    for (auto& [k, st] : cache) st->reset();
    char* msg = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &msg) != SQLITE_OK) {
      Error e{ErrorCode::kIo, fmt::format("sqlite: {}", msg ? msg : "?"), false, "journal", sql};
      sqlite3_free(msg);
      return fail(e);
    }
    return {};
  }
  // Statements are prepared once and reused: the per-pose cost is binding only.
  // Every other cached statement is reset first: one left on a row (a
  // single-row read) would keep the connection's implicit transaction open,
  // so that later autocommit writes would not be committed (nor durable) and
  // would hold the write lock against other connections.
  Stmt& stmt(const char* sql) {
    auto& s = cache[sql];
    if (!s) s = std::make_unique<Stmt>(db, sql);
    for (auto& [k, other] : cache)
      if (other.get() != s.get()) other->reset();
    return s->reset();
  }
  Result<void> done(Stmt& s) {
    if (!s.ok()) return fail(s.error());
    if (s.step() != SQLITE_DONE) return fail(s.error());
    s.reset();
    return {};
  }
  // Creates the tables or upgrades an older file, in one transaction
  // (journal_schema.cpp). A file already at kSchemaVersion is only read (a
  // report beside a running run takes no write lock).
  Result<void> upgrade();
};

// BEGIN IMMEDIATE on begin(), ROLLBACK on destruction unless commit() was
// called: every early `return fail(...)` inside a transaction rolls it back.
// A template only because Journal::Impl is private to Journal: Db is always
// Journal::Impl, deduced by begin_transaction() inside Journal's members.
template <typename Db>
class Transaction {
 public:
  static Result<Transaction> begin(Db& db) {
    if (auto r = db.exec("BEGIN IMMEDIATE;"); !r) return fail(r.error());
    return Transaction(db);
  }
  ~Transaction() {
    if (db_) (void)db_->exec("ROLLBACK;");
  }
  Transaction(Transaction&& o) noexcept : db_(std::exchange(o.db_, nullptr)) {}
  Transaction& operator=(Transaction&&) = delete;
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  // COMMIT. On failure SQLite keeps the transaction open; the destructor then
  // rolls it back.
  Result<void> commit() {
    auto r = db_->exec("COMMIT;");
    if (r) db_ = nullptr;
    return r;
  }

 private:
  explicit Transaction(Db& db) : db_(&db) {}
  Db* db_;
};

template <typename Db>
Result<Transaction<Db>> begin_transaction(Db& db) {
  return Transaction<Db>::begin(db);
}

}  // namespace ypsrig::rig::journal
