#include "sqlite_db.hpp"

#include <fmt/format.h>
#include <cstdlib>
#include <string>

namespace ypsrig::rig::journal {

// Schema, upgrades of older files, opening.

namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
  id INTEGER PRIMARY KEY,
  procedure_name TEXT NOT NULL, procedure_version TEXT NOT NULL,
  serial TEXT NOT NULL, station TEXT NOT NULL, operator TEXT NOT NULL,
  software_version TEXT NOT NULL,
  procedure_path TEXT NOT NULL, procedure_sha256 TEXT NOT NULL,
  rig_path TEXT NOT NULL, rig_sha256 TEXT NOT NULL,
  sensor_path TEXT NOT NULL, sensor_sha256 TEXT NOT NULL,
  calibration_date TEXT NOT NULL, command_line TEXT NOT NULL,
  started_utc TEXT NOT NULL, finished_utc TEXT,
  outcome TEXT NOT NULL DEFAULT 'RUNNING', message TEXT NOT NULL DEFAULT '', uuid TEXT,
  qualification_path TEXT NOT NULL DEFAULT '', qualification_sha256 TEXT NOT NULL DEFAULT '',
  qualification_utc TEXT NOT NULL DEFAULT '', qualification_valid_until TEXT NOT NULL DEFAULT '',
  qualification_status TEXT NOT NULL DEFAULT '');
CREATE TABLE IF NOT EXISTS steps (
  run_id INTEGER NOT NULL REFERENCES runs(id), step TEXT NOT NULL, attempt INTEGER NOT NULL,
  kind TEXT NOT NULL, outcome TEXT NOT NULL, message TEXT NOT NULL,
  started_ns INTEGER NOT NULL, finished_ns INTEGER,
  section TEXT NOT NULL DEFAULT '', grp TEXT NOT NULL DEFAULT '',
  started_utc TEXT NOT NULL DEFAULT '', finished_utc TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (run_id, step, attempt));
CREATE TABLE IF NOT EXISTS measurements (
  id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id),
  step TEXT NOT NULL, attempt INTEGER NOT NULL, name TEXT NOT NULL, value REAL, unit TEXT NOT NULL,
  lim_min REAL, lim_max REAL, lim_equals REAL, tolerance REAL NOT NULL, marginal_band REAL NOT NULL,
  statistic TEXT NOT NULL, outcome TEXT NOT NULL, marginal INTEGER NOT NULL,
  u_standard REAL, u_expanded REAL, u_k REAL, rule TEXT NOT NULL DEFAULT 'simple',
  guard_band REAL NOT NULL DEFAULT 0, acc_min REAL, acc_max REAL, pfa REAL NOT NULL DEFAULT 0,
  decision TEXT NOT NULL DEFAULT '');
CREATE TABLE IF NOT EXISTS measurement_budget (
  measurement_id INTEGER NOT NULL REFERENCES measurements(id), line INTEGER NOT NULL,
  source TEXT NOT NULL, standard REAL, PRIMARY KEY (measurement_id, line)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS poses (
  id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id),
  step TEXT NOT NULL, attempt INTEGER NOT NULL, idx INTEGER NOT NULL, rep INTEGER NOT NULL,
  cmd_x REAL, cmd_y REAL, cmd_z REAL, cmd_yaw REAL, cmd_pitch REAL, cmd_roll REAL,
  act_x REAL, act_y REAL, act_z REAL, act_yaw REAL, act_pitch REAL, act_roll REAL,
  true_x REAL, true_y REAL, true_z REAL, true_qw REAL, true_qx REAL, true_qy REAL, true_qz REAL,
  sol_x REAL, sol_y REAL, sol_z REAL, sol_qw REAL, sol_qx REAL, sol_qy REAL, sol_qz REAL,
  status TEXT NOT NULL, t_ns INTEGER NOT NULL, pos_u_mm REAL, att_u_rad REAL,
  UNIQUE (run_id, step, attempt, idx));
CREATE TABLE IF NOT EXISTS observations (
  pose_id INTEGER NOT NULL REFERENCES poses(id), led INTEGER NOT NULL, unit INTEGER NOT NULL,
  u_px REAL, status TEXT NOT NULL, PRIMARY KEY (pose_id, led, unit)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS raw_lines (
  pose_id INTEGER NOT NULL REFERENCES poses(id), led INTEGER NOT NULL, unit INTEGER NOT NULL,
  counts BLOB NOT NULL, PRIMARY KEY (pose_id, led, unit)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS sensor_models (
  id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id),
  source TEXT NOT NULL, step TEXT NOT NULL, attempt INTEGER NOT NULL, after_pose INTEGER NOT NULL,
  path TEXT NOT NULL, sha256 TEXT NOT NULL, created_utc TEXT NOT NULL, model TEXT NOT NULL,
  points INTEGER NOT NULL, design_verdict TEXT NOT NULL, design_message TEXT NOT NULL,
  joint_mount_base INTEGER NOT NULL, sensor_text TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS placements (
  id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id),
  source TEXT NOT NULL, step TEXT NOT NULL, attempt INTEGER NOT NULL, after_pose INTEGER NOT NULL,
  mount_x REAL, mount_y REAL, mount_z REAL, mount_qw REAL, mount_qx REAL, mount_qy REAL,
  mount_qz REAL, base_x REAL, base_y REAL, base_z REAL, base_qw REAL, base_qx REAL, base_qy REAL,
  base_qz REAL, rms_mm REAL);
CREATE TABLE IF NOT EXISTS leds (
  run_id INTEGER NOT NULL REFERENCES runs(id), led INTEGER NOT NULL, name TEXT NOT NULL,
  x REAL, y REAL, z REAL, PRIMARY KEY (run_id, led)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS attachments (
  id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id), name TEXT NOT NULL,
  path TEXT NOT NULL, mimetype TEXT NOT NULL, sha256 TEXT NOT NULL, size INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS log_records (
  id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id), utc TEXT NOT NULL,
  t_ns INTEGER NOT NULL, level TEXT NOT NULL, step TEXT NOT NULL, attempt INTEGER NOT NULL,
  message TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS pose_rig_state (
  pose_id INTEGER PRIMARY KEY REFERENCES poses(id), state BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS outbox (
  run_id INTEGER NOT NULL REFERENCES runs(id), server TEXT NOT NULL, acked_utc TEXT NOT NULL,
  PRIMARY KEY (run_id, server)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS resumes (
  run_id INTEGER PRIMARY KEY REFERENCES runs(id),
  resumed_from INTEGER NOT NULL UNIQUE REFERENCES runs(id));
)sql";

// Older versions -> kSchemaVersion: columns added to existing tables (new tables come from
// kSchema's CREATE TABLE IF NOT EXISTS).
struct AddedColumn {
  const char* table;
  const char* column;
  const char* ddl;
};
constexpr AddedColumn kAddedColumns[] = {
    {"steps", "section", "ALTER TABLE steps ADD COLUMN section TEXT NOT NULL DEFAULT '';"},
    {"steps", "grp", "ALTER TABLE steps ADD COLUMN grp TEXT NOT NULL DEFAULT '';"},
    {"measurements", "u_standard", "ALTER TABLE measurements ADD COLUMN u_standard REAL;"},
    {"measurements", "u_expanded", "ALTER TABLE measurements ADD COLUMN u_expanded REAL;"},
    {"measurements", "u_k", "ALTER TABLE measurements ADD COLUMN u_k REAL;"},
    {"measurements", "rule",
     "ALTER TABLE measurements ADD COLUMN rule TEXT NOT NULL DEFAULT 'simple';"},
    {"measurements", "guard_band",
     "ALTER TABLE measurements ADD COLUMN guard_band REAL NOT NULL DEFAULT 0;"},
    {"measurements", "acc_min", "ALTER TABLE measurements ADD COLUMN acc_min REAL;"},
    {"measurements", "acc_max", "ALTER TABLE measurements ADD COLUMN acc_max REAL;"},
    {"measurements", "pfa", "ALTER TABLE measurements ADD COLUMN pfa REAL NOT NULL DEFAULT 0;"},
    {"measurements", "decision",
     "ALTER TABLE measurements ADD COLUMN decision TEXT NOT NULL DEFAULT '';"},
    {"poses", "pos_u_mm", "ALTER TABLE poses ADD COLUMN pos_u_mm REAL;"},
    {"poses", "att_u_rad", "ALTER TABLE poses ADD COLUMN att_u_rad REAL;"},
    {"steps", "started_utc", "ALTER TABLE steps ADD COLUMN started_utc TEXT NOT NULL DEFAULT '';"},
    {"steps", "finished_utc",
     "ALTER TABLE steps ADD COLUMN finished_utc TEXT NOT NULL DEFAULT '';"},
    {"runs", "uuid", "ALTER TABLE runs ADD COLUMN uuid TEXT;"},
    {"runs", "qualification_path",
     "ALTER TABLE runs ADD COLUMN qualification_path TEXT NOT NULL DEFAULT '';"},
    {"runs", "qualification_sha256",
     "ALTER TABLE runs ADD COLUMN qualification_sha256 TEXT NOT NULL DEFAULT '';"},
    {"runs", "qualification_utc",
     "ALTER TABLE runs ADD COLUMN qualification_utc TEXT NOT NULL DEFAULT '';"},
    {"runs", "qualification_valid_until",
     "ALTER TABLE runs ADD COLUMN qualification_valid_until TEXT NOT NULL DEFAULT '';"},
    {"runs", "qualification_status",
     "ALTER TABLE runs ADD COLUMN qualification_status TEXT NOT NULL DEFAULT '';"},
};

std::string after_columns_sql() {
  return fmt::format(
      "UPDATE runs SET uuid = {} WHERE uuid IS NULL;"
      "CREATE UNIQUE INDEX IF NOT EXISTS runs_uuid ON runs(uuid);",
      kUuidSql);
}

}  // namespace

Result<void> Journal::Impl::upgrade() {
  {
    Stmt v(db, "SELECT value FROM meta WHERE key='schema_version'");
    if (v.ok() && v.step() == SQLITE_ROW && std::atoi(v.text(0).c_str()) == kSchemaVersion)
      return {};
  }
  auto tx = begin_transaction(*this);
  if (!tx) return fail(tx.error());
  auto body = [&]() -> Result<void> {
    if (auto r = exec("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT "
                      "NULL);");
        !r)
      return r;
    int version = kSchemaVersion;
    {
      Stmt v(db, "SELECT value FROM meta WHERE key='schema_version'");
      if (!v.ok()) return fail(v.error());
      if (v.step() == SQLITE_ROW) version = std::atoi(v.text(0).c_str());
    }
    if (version > kSchemaVersion)
      return fail(Error{ErrorCode::kInvalidArgument,
                        fmt::format("the journal has schema version {}; this ypsrig reads up to "
                                    "{} (a newer ypsrig wrote it)",
                                    version, kSchemaVersion),
                        false, "journal", path});
    if (auto r = exec(kSchema); !r) return r;
    for (const auto& c : kAddedColumns) {
      const std::string q = fmt::format(
          "SELECT count(*) FROM pragma_table_info('{}') WHERE name='{}'", c.table, c.column);
      Stmt info(db, q.c_str());
      if (!info.ok() || info.step() != SQLITE_ROW) return fail(info.error());
      if (info.i64(0) == 0)
        if (auto r = exec(c.ddl); !r) return r;
    }
    if (auto r = exec(after_columns_sql().c_str()); !r) return r;
    Stmt set(db,
             "INSERT INTO meta VALUES ('schema_version', ?) ON CONFLICT(key) DO UPDATE SET "
             "value=excluded.value");
    set.bind(std::to_string(kSchemaVersion));
    return done(set);
  };
  if (auto r = body(); !r) return r;
  return tx->commit();
}

Journal::Journal(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Journal::~Journal() = default;
Journal::Journal(Journal&&) noexcept = default;
Journal& Journal::operator=(Journal&&) noexcept = default;
const std::string& Journal::path() const {
  return impl_->path;
}

Result<Journal> Journal::open(const std::string& path, Durability d) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  if (sqlite3_open_v2(path.c_str(), &impl->db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK)
    return fail(impl->err("cannot open " + path));
  sqlite3_busy_timeout(impl->db, 5000);
  for (const char* pragma : {"PRAGMA journal_mode=WAL;", "PRAGMA foreign_keys=ON;"})
    if (auto r = impl->exec(pragma); !r) return fail(r.error());
  if (auto r = impl->exec(d == Durability::kPowerLoss ? "PRAGMA synchronous=FULL;"
                                                      : "PRAGMA synchronous=NORMAL;");
      !r)
    return fail(r.error());
  if (auto r = impl->upgrade(); !r) return fail(r.error());
  Journal j(std::move(impl));
  auto mode = j.journal_mode();
  if (!mode) return fail(mode.error());
  if (*mode != "wal")
    return fail(Error{ErrorCode::kIo,
                      "the journal could not switch to WAL mode (got " + *mode +
                          "); is the file on a network file system?",
                      false, "journal", path});
  return j;
}

Result<Journal> Journal::open_read_only(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  if (sqlite3_open_v2(path.c_str(), &impl->db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK)
    return fail(impl->err("cannot open " + path));
  sqlite3_busy_timeout(impl->db, 5000);
  const auto not_ours = [&](const std::string& why) {
    return fail(Error{ErrorCode::kInvalidArgument,
                      path + " is not a ypsrig journal (" + why + "); it was left untouched", false,
                      "journal", path});
  };
  {
    // A file that is not SQLite at all fails to prepare ("file is not a database").
    Stmt v(impl->db, "SELECT value FROM meta WHERE key='schema_version'");
    if (!v.ok()) return not_ours(sqlite3_errmsg(impl->db));
    const int rc = v.step();
    if (rc != SQLITE_ROW) return not_ours("no schema_version in its meta table");
    const int version = std::atoi(v.text(0).c_str());
    if (version != kSchemaVersion)
      return fail(Error{ErrorCode::kInvalidArgument,
                        fmt::format("{} has journal schema version {}; this ypsrig reads {} (run "
                                    "`ypsrig run` with this --db once to upgrade an older one)",
                                    path, v.text(0), kSchemaVersion),
                        false, "journal", path});
  }
  {
    Stmt t(impl->db, "SELECT count(*) FROM sqlite_master WHERE type='table' AND name='runs'");
    if (!t.ok() || t.step() != SQLITE_ROW || t.i64(0) != 1) return not_ours("no runs table");
  }
  return Journal(std::move(impl));
}

Result<std::string> Journal::journal_mode() {
  auto& s = impl_->stmt("PRAGMA journal_mode;");
  if (!s.ok() || s.step() != SQLITE_ROW) return fail(s.error());
  return s.text(0);
}

Result<int> Journal::schema_version() {
  auto& s = impl_->stmt("SELECT value FROM meta WHERE key='schema_version'");
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return std::atoi(s.text(0).c_str());
}

}  // namespace ypsrig::rig::journal
