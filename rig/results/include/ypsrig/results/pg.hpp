// A PostgreSQL connection (libpq) for the fleet results: RAII over PGconn,
// parameterized statements (text parameters, never spliced into SQL) and
// COPY FROM STDIN for bulk rows.
//
// Errors: Result with
//  - kDisconnected, retryable: the connection is lost or the server is
//    unreachable, shutting down, or in recovery (SQLSTATE classes 08, 57P,
//    and a connection that libpq reports bad) — reconnect and try again;
//  - kIo, not retryable: the server refused the statement (the SQLSTATE and
//    the server's message, e.g. 42501 insufficient privilege).
// Messages name the server by ServerUrl::redacted(), never the password.
// Lifecycle: open() connects (bounded by the URL's connect_timeout, default
// 5 s); the destructor closes. Thread safety: one Connection per thread.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/results/server_url.hpp"
#include "ypsrig/foundation/result.hpp"

namespace ypsrig::results {

// A statement's parameter: text in PostgreSQL's input syntax, nullopt = NULL.
using Param = std::optional<std::string>;

// A result set as text (PostgreSQL's output syntax), nullopt = NULL.
struct Rows {
  std::vector<std::string> columns;
  std::vector<std::vector<std::optional<std::string>>> rows;
};

class Connection {
 public:
  static Result<Connection> open(const ServerUrl& url);
  ~Connection();
  Connection(Connection&&) noexcept;
  Connection& operator=(Connection&&) noexcept;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // One statement with params ($1, $2, ...), or without params one or more
  // statements separated by ';' (the last one's rows). Rows for a query,
  // none otherwise.
  Result<Rows> exec(const std::string& sql, const std::vector<Param>& params = {});
  // `COPY table (columns) FROM STDIN` with `data` in COPY's text format
  // (copy_field() escapes a field).
  Result<void> copy(const std::string& copy_sql, const std::string& data);
  const ServerUrl& url() const;

 private:
  struct Impl;
  explicit Connection(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A field for COPY's text format: backslash, tab, newline, CR escaped;
// nullopt -> \N.
std::string copy_field(const Param& value);

}  // namespace ypsrig::results
