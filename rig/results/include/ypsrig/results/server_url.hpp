// The results server's address: `postgresql://USER[:PASSWORD]@HOST[:PORT]/DB[?KEY=VALUE&...]`
// (also `postgres://`), parsed before anything connects.
//
// Fields are percent-decoded. HOST is a name, an IPv4 address or a bracketed
// IPv6 address; a unix-socket directory is given as `?host=/path` (HOST then
// may be empty). PORT is 1..65535 (default 5432). Accepted parameters:
// sslmode, connect_timeout, application_name, host, passfile. A password
// belongs in ~/.pgpass or PGPASSWORD (libpq reads them); one in the URL is
// accepted but never appears in any text this module returns (redacted(),
// error messages).
//
// Errors: Result with kInvalidArgument; the message names the part that is
// wrong, the value when it cannot be a secret, and what was expected.
// Thread safety: pure functions on values.
#pragma once

#include <map>
#include <string>
#include <string_view>

#include "ypsrig/foundation/result.hpp"

namespace ypsrig::results {

struct ServerUrl {
  std::string user, password, host, dbname;
  int port = 5432;
  std::map<std::string, std::string> params;  // libpq keywords from the query string

  // `postgresql://USER@HOST:PORT/DB` with no password and no parameters
  // except host: for messages and logs.
  std::string redacted() const;
  // What identifies the server in the station's outbox: "HOST:PORT/DB"
  // (socket directory for HOST when given so). Not the user: a run pushed by
  // one role is on the server for every role.
  std::string outbox_key() const;
};

Result<ServerUrl> parse_server_url(std::string_view text);

}  // namespace ypsrig::results
