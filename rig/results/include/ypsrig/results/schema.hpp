// The results server's schema (PostgreSQL schema `ypsrig`), versioned and
// migrated by `ypsrig results push` — never by hand. rig/results/SCHEMA.md
// documents the tables, the indexes and the roles.
//
// Migrations are additive (new tables, columns with defaults, indexes), so an
// older ypsrig keeps pushing to a newer server. Each runs in its own
// transaction under an advisory lock: stations that push at once migrate
// once. After migrating, the group roles `ypsrig_station` (SELECT, INSERT)
// and `ypsrig_reader` (SELECT) get their privileges on every table when they
// exist.
//
// Errors: Result from Connection; a role that may not create tables gets a
// kIo error saying to push once as the schema's owner.
// Thread safety: uses the Connection given.
#pragma once

#include "ypsrig/results/pg.hpp"

namespace ypsrig::results {

inline constexpr int kServerSchemaVersion = 3;

// The server's schema version (0: no ypsrig schema yet).
Result<int> server_schema_version(Connection& c);
// Brings the schema to `target` (default: this ypsrig's); returns the
// version now on the server (>= target; a newer server is left alone).
Result<int> migrate(Connection& c, int target = kServerSchemaVersion);

}  // namespace ypsrig::results
