#include "ypsrig/results/pg.hpp"

#include <libpq-fe.h>

#include <fmt/format.h>

namespace ypsrig::results {

namespace {

struct ResultDeleter {
  void operator()(PGresult* r) const { PQclear(r); }
};
using PgResult = std::unique_ptr<PGresult, ResultDeleter>;

bool lost_connection_state(const char* sqlstate) {
  const std::string s = sqlstate ? sqlstate : "";
  // 08: connection exception; 57P01..57P03: admin/crash shutdown, cannot connect now.
  return s.rfind("08", 0) == 0 || s.rfind("57P", 0) == 0;
}

std::string one_line(const char* msg) {
  std::string s = msg ? msg : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n' || c == '\t') c = ' ';
  return s;
}

}  // namespace

struct Connection::Impl {
  ServerUrl url;
  PGconn* conn = nullptr;
  ~Impl() {
    if (conn) PQfinish(conn);
  }
  Error error(const PGresult* r, const std::string& what) const {
    const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
    const bool lost = PQstatus(conn) == CONNECTION_BAD || lost_connection_state(state);
    const std::string msg = one_line(r ? PQresultErrorMessage(r) : PQerrorMessage(conn));
    return Error{lost ? ErrorCode::kDisconnected : ErrorCode::kIo,
                 fmt::format("{}: {}{}{}", url.redacted(), msg.empty() ? "no answer" : msg,
                             state ? " (SQLSTATE " : "", state ? std::string(state) + ")" : ""),
                 lost, "results server", what};
  }
};

Connection::Connection(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Connection::~Connection() = default;
Connection::Connection(Connection&&) noexcept = default;
Connection& Connection::operator=(Connection&&) noexcept = default;
const ServerUrl& Connection::url() const {
  return impl_->url;
}

Result<Connection> Connection::open(const ServerUrl& url) {
  auto impl = std::make_unique<Impl>();
  impl->url = url;
  // Keywords, not a conninfo string: no quoting of user-supplied values.
  std::vector<std::pair<std::string, std::string>> kv = {
      {"user", url.user},       {"dbname", url.dbname},         {"port", std::to_string(url.port)},
      {"connect_timeout", "5"}, {"application_name", "ypsrig"},
  };
  if (!url.host.empty())
    kv.emplace_back("host",
                    url.host.front() == '[' ? url.host.substr(1, url.host.size() - 2) : url.host);
  if (!url.password.empty()) kv.emplace_back("password", url.password);
  for (const auto& [k, v] : url.params) kv.emplace_back(k, v);  // later keywords win
  std::vector<const char*> keys, values;
  for (const auto& [k, v] : kv) {
    keys.push_back(k.c_str());
    values.push_back(v.c_str());
  }
  keys.push_back(nullptr);
  values.push_back(nullptr);
  impl->conn = PQconnectdbParams(keys.data(), values.data(), 0);
  if (!impl->conn)
    return fail(Error{ErrorCode::kIo, "libpq: out of memory", false, "results server", ""});
  if (PQstatus(impl->conn) != CONNECTION_OK) {
    Error e = impl->error(nullptr, "connect");
    e.code = ErrorCode::kDisconnected;
    e.retryable = true;
    return fail(e);
  }
  return Connection(std::move(impl));
}

Result<Rows> Connection::exec(const std::string& sql, const std::vector<Param>& params) {
  std::vector<const char*> values;
  for (const auto& p : params) values.push_back(p ? p->c_str() : nullptr);
  // Without parameters: the simple protocol, which also takes several
  // statements at once (the migrations).
  PgResult r(params.empty()
                 ? PQexec(impl_->conn, sql.c_str())
                 : PQexecParams(impl_->conn, sql.c_str(), static_cast<int>(values.size()), nullptr,
                                values.data(), nullptr, nullptr, 0));
  const auto status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK)
    return fail(impl_->error(r.get(), sql.substr(0, 80)));
  Rows out;
  const int nc = PQnfields(r.get()), nr = PQntuples(r.get());
  for (int c = 0; c < nc; ++c) out.columns.emplace_back(PQfname(r.get(), c));
  out.rows.resize(static_cast<std::size_t>(nr));
  for (int i = 0; i < nr; ++i) {
    auto& row = out.rows[static_cast<std::size_t>(i)];
    row.reserve(static_cast<std::size_t>(nc));
    for (int c = 0; c < nc; ++c)
      row.push_back(PQgetisnull(r.get(), i, c)
                        ? std::nullopt
                        : std::optional<std::string>(PQgetvalue(r.get(), i, c)));
  }
  return out;
}

Result<void> Connection::copy(const std::string& copy_sql, const std::string& data) {
  PgResult start(PQexec(impl_->conn, copy_sql.c_str()));
  if (!start || PQresultStatus(start.get()) != PGRES_COPY_IN)
    return fail(impl_->error(start.get(), copy_sql.substr(0, 80)));
  if (PQputCopyData(impl_->conn, data.data(), static_cast<int>(data.size())) != 1 ||
      PQputCopyEnd(impl_->conn, nullptr) != 1)
    return fail(impl_->error(nullptr, copy_sql.substr(0, 80)));
  // The COPY's outcome, then drain (libpq wants every result read).
  Result<void> out;
  while (PGresult* raw = PQgetResult(impl_->conn)) {
    PgResult r(raw);
    if (PQresultStatus(r.get()) != PGRES_COMMAND_OK && out)
      out = fail(impl_->error(r.get(), copy_sql.substr(0, 80)));
  }
  return out;
}

std::string copy_field(const Param& value) {
  if (!value) return "\\N";
  std::string s;
  s.reserve(value->size());
  for (char c : *value) {
    switch (c) {
      case '\\':
        s += "\\\\";
        break;
      case '\t':
        s += "\\t";
        break;
      case '\n':
        s += "\\n";
        break;
      case '\r':
        s += "\\r";
        break;
      default:
        s += c;
    }
  }
  return s;
}

}  // namespace ypsrig::results
