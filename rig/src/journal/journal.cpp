#include "ypsrig/rig/journal/journal.hpp"

#include "ypsrig/foundation/utc.hpp"

#include <sqlite3.h>

#include <fmt/format.h>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>

namespace ypsrig::rig::journal {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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
  outcome TEXT NOT NULL DEFAULT 'RUNNING', message TEXT NOT NULL DEFAULT '', uuid TEXT);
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
};

// A random (version 4) UUID, evaluated per row by SQLite (randomblob is seeded
// from the OS): a run's stable identity across stations and servers.
constexpr const char* kUuidSql =
    "lower(hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' ||"
    " substr(hex(randomblob(2)), 2) || '-' || substr('89ab', 1 + (abs(random()) % 4), 1) ||"
    " substr(hex(randomblob(2)), 2) || '-' || hex(randomblob(6)))";
// Runs of older files get their UUID on upgrade (after the added columns).
std::string after_columns_sql() {
  return fmt::format(
      "UPDATE runs SET uuid = {} WHERE uuid IS NULL;"
      "CREATE UNIQUE INDEX IF NOT EXISTS runs_uuid ON runs(uuid);",
      kUuidSql);
}

}  // namespace

// ---- statements -------------------------------------------------------------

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
  // Creates the tables or upgrades an older file, in one transaction. A file
  // already at kSchemaVersion is only read (a report beside a running run
  // takes no write lock).
  Result<void> upgrade() {
    {
      Stmt v(db, "SELECT value FROM meta WHERE key='schema_version'");
      if (v.ok() && v.step() == SQLITE_ROW && std::atoi(v.text(0).c_str()) == kSchemaVersion)
        return {};
    }
    if (auto r = exec("BEGIN IMMEDIATE;"); !r) return r;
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
    if (auto r = body(); !r) {
      (void)exec("ROLLBACK;");
      return r;
    }
    return exec("COMMIT;");
  }
};

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::kRunning:
      return "RUNNING";
    case Outcome::kPass:
      return "PASS";
    case Outcome::kFail:
      return "FAIL";
    case Outcome::kError:
      return "ERROR";
    case Outcome::kAborted:
      return "ABORTED";
  }
  return "?";
}

std::optional<Outcome> outcome_from_string(const std::string& s) {
  for (Outcome o :
       {Outcome::kRunning, Outcome::kPass, Outcome::kFail, Outcome::kError, Outcome::kAborted})
    if (s == to_string(o)) return o;
  return std::nullopt;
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

Result<RunId> Journal::begin_run(const RunIdentity& id) {
  static const std::string sql = fmt::format(
      "INSERT INTO runs (procedure_name, procedure_version, serial, station, operator, "
      "software_version, procedure_path, procedure_sha256, rig_path, rig_sha256, sensor_path, "
      "sensor_sha256, calibration_date, command_line, started_utc, uuid) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,{})",
      kUuidSql);
  auto& s = impl_->stmt(sql.c_str());
  s.bind(id.procedure_name).bind(id.procedure_version).bind(id.serial).bind(id.station);
  s.bind(id.operator_name).bind(id.software_version).bind(id.procedure_path);
  s.bind(id.procedure_sha256).bind(id.rig_path).bind(id.rig_sha256).bind(id.sensor_path);
  s.bind(id.sensor_sha256).bind(id.calibration_date).bind(id.command_line);
  s.bind(id.started_utc.empty() ? utc_now() : id.started_utc);
  if (auto r = impl_->done(s); !r) return fail(r.error());
  return static_cast<RunId>(sqlite3_last_insert_rowid(impl_->db));
}

Result<RunId> Journal::begin_resumed_run(const RunIdentity& id, RunId from) {
  if (auto r = impl_->exec("BEGIN IMMEDIATE;"); !r) return fail(r.error());
  auto body = [&]() -> Result<RunId> {
    if (auto old = run(from); !old) return fail(old.error());
    auto run_id = begin_run(id);
    if (!run_id) return run_id;
    auto& s = impl_->stmt("INSERT INTO resumes (run_id, resumed_from) VALUES (?,?)");
    s.bind(*run_id).bind(from);
    if (!s.ok() || s.step() != SQLITE_DONE) {
      if (sqlite3_extended_errcode(impl_->db) == SQLITE_CONSTRAINT_UNIQUE)
        return fail(ErrorCode::kInvalidArgument,
                    fmt::format("run {} was already resumed by another run", from));
      return fail(s.error());
    }
    s.reset();
    return run_id;
  };
  auto r = body();
  if (!r) {
    (void)impl_->exec("ROLLBACK;");
    return r;
  }
  if (auto c = impl_->exec("COMMIT;"); !c) return fail(c.error());
  return r;
}

namespace {
Result<std::optional<RunId>> one_run(Stmt& s, RunId run) {
  s.bind(run);
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<RunId>{};
  if (rc != SQLITE_ROW) return fail(s.error());
  const RunId other = s.i64(0);
  s.reset();
  return std::optional<RunId>{other};
}
}  // namespace

Result<std::optional<RunId>> Journal::resumed_from(RunId run) {
  return one_run(impl_->stmt("SELECT resumed_from FROM resumes WHERE run_id=?"), run);
}

Result<std::optional<RunId>> Journal::resumed_by(RunId run) {
  return one_run(impl_->stmt("SELECT run_id FROM resumes WHERE resumed_from=?"), run);
}

Result<void> Journal::finish_run(RunId run, Outcome outcome, const std::string& message) {
  auto& s = impl_->stmt("UPDATE runs SET outcome=?, message=?, finished_utc=? WHERE id=?");
  s.bind(std::string(to_string(outcome))).bind(message).bind(utc_now()).bind(run);
  if (auto r = impl_->done(s); !r) return r;
  if (sqlite3_changes(impl_->db) != 1)
    return fail(ErrorCode::kInvalidArgument, fmt::format("run {} is not in the journal", run));
  return {};
}

namespace {
constexpr const char* kRunColumns =
    "SELECT id, procedure_name, procedure_version, serial, station, operator, software_version, "
    "procedure_path, procedure_sha256, rig_path, rig_sha256, sensor_path, sensor_sha256, "
    "calibration_date, command_line, started_utc, finished_utc, outcome, message, uuid FROM runs";

RunSummary read_run(const Stmt& s) {
  RunSummary r;
  r.id = s.i64(0);
  auto& i = r.identity;
  i.procedure_name = s.text(1);
  i.procedure_version = s.text(2);
  i.serial = s.text(3);
  i.station = s.text(4);
  i.operator_name = s.text(5);
  i.software_version = s.text(6);
  i.procedure_path = s.text(7);
  i.procedure_sha256 = s.text(8);
  i.rig_path = s.text(9);
  i.rig_sha256 = s.text(10);
  i.sensor_path = s.text(11);
  i.sensor_sha256 = s.text(12);
  i.calibration_date = s.text(13);
  i.command_line = s.text(14);
  i.started_utc = s.text(15);
  r.finished_utc = s.text(16);
  r.outcome = outcome_from_string(s.text(17)).value_or(Outcome::kError);
  r.message = s.text(18);
  r.uuid = s.text(19);
  return r;
}
}  // namespace

Result<RunSummary> Journal::run(RunId run) {
  static const std::string sql = std::string(kRunColumns) + " WHERE id=?";
  auto& s = impl_->stmt(sql.c_str());
  s.bind(run);
  const int rc = s.step();
  if (rc == SQLITE_DONE)
    return fail(ErrorCode::kInvalidArgument, fmt::format("run {} is not in the journal", run));
  if (rc != SQLITE_ROW) return fail(s.error());
  return read_run(s);
}

Result<std::vector<RunSummary>> Journal::runs() {
  static const std::string sql = std::string(kRunColumns) + " ORDER BY id";
  auto& s = impl_->stmt(sql.c_str());
  std::vector<RunSummary> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) out.push_back(read_run(s));
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::begin_step(RunId run, const StepRecord& st) {
  auto& s = impl_->stmt(
      "INSERT INTO steps (run_id, step, attempt, kind, outcome, message, started_ns, section, grp, "
      "started_utc) VALUES (?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(st.step).bind(st.attempt).bind(st.kind);
  s.bind(std::string(to_string(Outcome::kRunning))).bind(st.message).bind(st.started_ns);
  s.bind(st.section).bind(st.group).bind(utc_now());
  return impl_->done(s);
}

Result<void> Journal::finish_step(RunId run, const StepRecord& st) {
  auto& s = impl_->stmt(
      "UPDATE steps SET outcome=?, message=?, finished_ns=?, finished_utc=? WHERE run_id=? AND "
      "step=? AND attempt=?");
  s.bind(std::string(to_string(st.outcome))).bind(st.message).bind(st.finished_ns);
  s.bind(utc_now());
  s.bind(run).bind(st.step).bind(st.attempt);
  if (auto r = impl_->done(s); !r) return r;
  if (sqlite3_changes(impl_->db) != 1)
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("step '{}' attempt {} of run {} was never begun", st.step, st.attempt, run));
  return {};
}

Result<std::vector<StepRecord>> Journal::steps(RunId run) {
  auto& s = impl_->stmt(
      "SELECT step, kind, attempt, outcome, message, started_ns, finished_ns, section, grp, "
      "started_utc, finished_utc FROM steps WHERE run_id=? ORDER BY started_ns, rowid");
  s.bind(run);
  std::vector<StepRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    StepRecord r;
    r.step = s.text(0);
    r.kind = s.text(1);
    r.attempt = static_cast<int>(s.i64(2));
    r.outcome = outcome_from_string(s.text(3)).value_or(Outcome::kError);
    r.message = s.text(4);
    r.started_ns = s.i64(5);
    r.finished_ns = s.i64(6);
    r.section = s.text(7);
    r.group = s.text(8);
    r.started_utc = s.text(9);
    r.finished_utc = s.text(10);
    out.push_back(r);
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::add_measurement(RunId run, const MeasurementRecord& m) {
  auto& s = impl_->stmt(
      "INSERT INTO measurements (run_id, step, attempt, name, value, unit, lim_min, lim_max, "
      "lim_equals, tolerance, marginal_band, statistic, outcome, marginal, u_standard, "
      "u_expanded, u_k, rule, guard_band, acc_min, acc_max, pfa, decision) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(m.step).bind(m.attempt).bind(m.name).bind(m.value).bind(m.unit);
  s.bind(m.min).bind(m.max).bind(m.equals).bind(m.tolerance).bind(m.marginal_band);
  s.bind(m.statistic).bind(std::string(to_string(m.outcome))).bind(int(m.marginal));
  const auto& u = m.uncertainty;
  s.bind(u ? u->standard : kNaN).bind(u ? u->expanded : kNaN).bind(u ? u->coverage_factor : kNaN);
  s.bind(m.rule).bind(m.guard_band).bind(m.acceptance_min).bind(m.acceptance_max).bind(m.pfa);
  s.bind(m.decision);
  if (auto r = impl_->done(s); !r) return r;
  if (!u) return {};
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);
  for (std::size_t k = 0; k < u->budget.size(); ++k) {
    auto& b = impl_->stmt(
        "INSERT INTO measurement_budget (measurement_id, line, source, standard) VALUES "
        "(?,?,?,?)");
    b.bind(id).bind(static_cast<std::int64_t>(k)).bind(u->budget[k].source);
    b.bind(u->budget[k].standard);
    if (auto r = impl_->done(b); !r) return r;
  }
  return {};
}

Result<std::vector<MeasurementRecord>> Journal::measurements(RunId run) {
  auto& s = impl_->stmt(
      "SELECT step, attempt, name, value, unit, lim_min, lim_max, lim_equals, tolerance, "
      "marginal_band, statistic, outcome, marginal, u_standard, u_expanded, u_k, rule, "
      "guard_band, acc_min, acc_max, pfa, decision, id FROM measurements WHERE run_id=? ORDER BY "
      "id");
  s.bind(run);
  std::vector<MeasurementRecord> out;
  std::vector<std::int64_t> ids;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    MeasurementRecord m;
    m.step = s.text(0);
    m.attempt = static_cast<int>(s.i64(1));
    m.name = s.text(2);
    m.value = s.real(3);
    m.unit = s.text(4);
    m.min = s.opt(5);
    m.max = s.opt(6);
    m.equals = s.opt(7);
    m.tolerance = s.real(8);
    m.marginal_band = s.real(9);
    m.statistic = s.text(10);
    m.outcome = outcome_from_string(s.text(11)).value_or(Outcome::kError);
    m.marginal = s.i64(12) != 0;
    if (const auto u = s.opt(13))
      m.uncertainty = MeasurementRecord::Uncertainty{*u, s.real(14), s.real(15), {}};
    m.rule = s.text(16);
    m.guard_band = s.real(17);
    m.acceptance_min = s.opt(18);
    m.acceptance_max = s.opt(19);
    m.pfa = s.real(20);
    m.decision = s.text(21);
    ids.push_back(s.i64(22));
    out.push_back(m);
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (!out[k].uncertainty) continue;
    auto& b = impl_->stmt(
        "SELECT source, standard FROM measurement_budget WHERE measurement_id=? ORDER BY line");
    b.bind(ids[k]);
    while ((rc = b.step()) == SQLITE_ROW)
      out[k].uncertainty->budget.push_back({b.text(0), b.real(1)});
    if (rc != SQLITE_DONE) return fail(b.error());
  }
  return out;
}

Result<void> Journal::commit_pose(RunId run, const PoseRecord& p) {
  if (auto r = impl_->exec("BEGIN IMMEDIATE;"); !r) return r;
  auto body = [&]() -> Result<void> {
    auto& s = impl_->stmt(
        "INSERT INTO poses (run_id, step, attempt, idx, rep, cmd_x, cmd_y, cmd_z, cmd_yaw, "
        "cmd_pitch, cmd_roll, act_x, act_y, act_z, act_yaw, act_pitch, act_roll, true_x, true_y, "
        "true_z, true_qw, true_qx, true_qy, true_qz, sol_x, sol_y, sol_z, sol_qw, sol_qx, sol_qy, "
        "sol_qz, status, t_ns, pos_u_mm, att_u_rad) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,"
        "?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    s.bind(run).bind(p.step).bind(p.attempt).bind(p.index).bind(p.repeat);
    for (double v : p.commanded) s.bind(v);
    for (double v : p.actual) s.bind(v);
    for (double v : p.truth) s.bind(v);
    for (double v : p.solved) s.bind(v);
    s.bind(p.status).bind(p.t_ns).bind(p.position_uncertainty_mm).bind(p.attitude_uncertainty_rad);
    if (!s.ok() || s.step() != SQLITE_DONE) {
      if (sqlite3_extended_errcode(impl_->db) == SQLITE_CONSTRAINT_UNIQUE)
        return fail(ErrorCode::kInvalidArgument,
                    fmt::format("pose {} of step '{}' attempt {} of run {} is already committed",
                                p.index, p.step, p.attempt, run));
      return fail(s.error());
    }
    const std::int64_t pose_id = sqlite3_last_insert_rowid(impl_->db);
    for (const auto& o : p.observations) {
      auto& so = impl_->stmt(
          "INSERT INTO observations (pose_id, led, unit, u_px, status) VALUES (?,?,?,?,?)");
      so.bind(pose_id).bind(o.led).bind(o.unit).bind(o.u_px).bind(o.status);
      if (auto r = impl_->done(so); !r) return r;
    }
    for (const auto& l : p.raw_lines) {
      std::vector<unsigned char> bytes(l.counts.size() * 2);
      for (std::size_t k = 0; k < l.counts.size(); ++k) {
        bytes[2 * k] = static_cast<unsigned char>(l.counts[k] & 0xff);
        bytes[2 * k + 1] = static_cast<unsigned char>(l.counts[k] >> 8);
      }
      auto& sr = impl_->stmt("INSERT INTO raw_lines (pose_id, led, unit, counts) VALUES (?,?,?,?)");
      sr.bind(pose_id).bind(l.led).bind(l.unit).bind_blob(bytes.data(), bytes.size());
      if (auto r = impl_->done(sr); !r) return r;
    }
    if (!p.rig_state.empty()) {
      auto& st = impl_->stmt("INSERT INTO pose_rig_state (pose_id, state) VALUES (?,?)");
      st.bind(pose_id).bind_blob(p.rig_state.data(), p.rig_state.size());
      if (auto r = impl_->done(st); !r) return r;
    }
    return {};
  };
  if (auto r = body(); !r) {
    (void)impl_->exec("ROLLBACK;");
    return r;
  }
  return impl_->exec("COMMIT;");
}

Result<std::vector<PoseRecord>> Journal::poses(RunId run, const std::string& step, int attempt,
                                               bool with_raw) {
  std::vector<PoseRecord> out;
  std::vector<std::int64_t> ids;
  {
    auto& s = impl_->stmt(
        "SELECT id, idx, rep, cmd_x, cmd_y, cmd_z, cmd_yaw, cmd_pitch, cmd_roll, act_x, act_y, "
        "act_z, act_yaw, act_pitch, act_roll, true_x, true_y, true_z, true_qw, true_qx, true_qy, "
        "true_qz, sol_x, sol_y, sol_z, sol_qw, sol_qx, sol_qy, sol_qz, status, t_ns, pos_u_mm, "
        "att_u_rad FROM poses WHERE run_id=? AND step=? AND attempt=? ORDER BY idx");
    s.bind(run).bind(step).bind(attempt);
    int rc;
    while ((rc = s.step()) == SQLITE_ROW) {
      PoseRecord p;
      p.step = step;
      p.attempt = attempt;
      ids.push_back(s.i64(0));
      p.index = s.i64(1);
      p.repeat = static_cast<int>(s.i64(2));
      int c = 3;
      for (double& v : p.commanded) v = s.real(c++);
      for (double& v : p.actual) v = s.real(c++);
      for (double& v : p.truth) v = s.real(c++);
      for (double& v : p.solved) v = s.real(c++);
      p.status = s.text(c++);
      p.t_ns = s.i64(c++);
      p.position_uncertainty_mm = s.real(c++);
      p.attitude_uncertainty_rad = s.real(c);
      p.row_id = ids.back();
      out.push_back(std::move(p));
    }
    if (rc != SQLITE_DONE) return fail(s.error());
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    auto& s = impl_->stmt(
        "SELECT led, unit, u_px, status FROM observations WHERE pose_id=? ORDER BY led, unit");
    s.bind(ids[k]);
    int rc;
    while ((rc = s.step()) == SQLITE_ROW)
      out[k].observations.push_back(
          {static_cast<int>(s.i64(0)), static_cast<int>(s.i64(1)), s.real(2), s.text(3)});
    if (rc != SQLITE_DONE) return fail(s.error());
    auto& st = impl_->stmt("SELECT state FROM pose_rig_state WHERE pose_id=?");
    st.bind(ids[k]);
    if ((rc = st.step()) == SQLITE_ROW) out[k].rig_state = st.blob_bytes(0);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) return fail(st.error());
    st.reset();
    if (!with_raw) continue;
    auto& r =
        impl_->stmt("SELECT led, unit, counts FROM raw_lines WHERE pose_id=? ORDER BY led, unit");
    r.bind(ids[k]);
    while ((rc = r.step()) == SQLITE_ROW)
      out[k].raw_lines.push_back(
          {static_cast<int>(r.i64(0)), static_cast<int>(r.i64(1)), r.blob_u16(2)});
    if (rc != SQLITE_DONE) return fail(r.error());
  }
  return out;
}

Result<std::int64_t> Journal::pose_count(RunId run) {
  auto& s = impl_->stmt("SELECT count(*) FROM poses WHERE run_id=?");
  s.bind(run);
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return s.i64(0);
}

Result<std::int64_t> Journal::observation_count(RunId run) {
  auto& s = impl_->stmt(
      "SELECT count(*) FROM observations o JOIN poses p ON o.pose_id = p.id WHERE p.run_id=?");
  s.bind(run);
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return s.i64(0);
}

Result<std::optional<ResumePoint>> Journal::resume_point(RunId run) {
  auto& s =
      impl_->stmt("SELECT step, attempt, idx FROM poses WHERE run_id=? ORDER BY id DESC LIMIT 1");
  s.bind(run);
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<ResumePoint>{};
  if (rc != SQLITE_ROW) return fail(s.error());
  return std::optional<ResumePoint>{ResumePoint{s.text(0), static_cast<int>(s.i64(1)), s.i64(2)}};
}

Result<std::int64_t> Journal::last_pose_row(RunId run) {
  auto& s = impl_->stmt("SELECT coalesce(max(id), 0) FROM poses WHERE run_id=?");
  s.bind(run);
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return s.i64(0);
}

Result<void> Journal::add_sensor_model(RunId run, const SensorModelRecord& m) {
  auto after = last_pose_row(run);
  if (!after) return fail(after.error());
  auto& s = impl_->stmt(
      "INSERT INTO sensor_models (run_id, source, step, attempt, after_pose, path, sha256, "
      "created_utc, model, points, design_verdict, design_message, joint_mount_base, sensor_text) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(m.source).bind(m.step).bind(m.attempt).bind(*after).bind(m.path).bind(m.sha256);
  s.bind(m.created_utc).bind(m.model).bind(m.points).bind(m.design_verdict).bind(m.design_message);
  s.bind(int(m.joint_mount_base)).bind(m.sensor_text);
  return impl_->done(s);
}

Result<std::vector<SensorModelRecord>> Journal::sensor_models(RunId run) {
  auto& s = impl_->stmt(
      "SELECT source, step, attempt, after_pose, path, sha256, created_utc, model, points, "
      "design_verdict, design_message, joint_mount_base, sensor_text FROM sensor_models WHERE "
      "run_id=? ORDER BY id");
  s.bind(run);
  std::vector<SensorModelRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    SensorModelRecord m;
    m.source = s.text(0);
    m.step = s.text(1);
    m.attempt = static_cast<int>(s.i64(2));
    m.after_pose = s.i64(3);
    m.path = s.text(4);
    m.sha256 = s.text(5);
    m.created_utc = s.text(6);
    m.model = s.text(7);
    m.points = static_cast<int>(s.i64(8));
    m.design_verdict = s.text(9);
    m.design_message = s.text(10);
    m.joint_mount_base = s.i64(11) != 0;
    m.sensor_text = s.text(12);
    out.push_back(std::move(m));
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::add_placement(RunId run, const PlacementRecord& p) {
  auto after = last_pose_row(run);
  if (!after) return fail(after.error());
  auto& s = impl_->stmt(
      "INSERT INTO placements (run_id, source, step, attempt, after_pose, mount_x, mount_y, "
      "mount_z, mount_qw, mount_qx, mount_qy, mount_qz, base_x, base_y, base_z, base_qw, base_qx, "
      "base_qy, base_qz, rms_mm) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(run).bind(p.source).bind(p.step).bind(p.attempt).bind(*after);
  for (double v : p.mount) s.bind(v);
  for (double v : p.base) s.bind(v);
  s.bind(p.rms_mm);
  return impl_->done(s);
}

Result<std::vector<PlacementRecord>> Journal::placements(RunId run) {
  auto& s = impl_->stmt(
      "SELECT source, step, attempt, after_pose, mount_x, mount_y, mount_z, mount_qw, mount_qx, "
      "mount_qy, mount_qz, base_x, base_y, base_z, base_qw, base_qx, base_qy, base_qz, rms_mm "
      "FROM placements WHERE run_id=? ORDER BY id");
  s.bind(run);
  std::vector<PlacementRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) {
    PlacementRecord p;
    p.source = s.text(0);
    p.step = s.text(1);
    p.attempt = static_cast<int>(s.i64(2));
    p.after_pose = s.i64(3);
    int c = 4;
    for (double& v : p.mount) v = s.real(c++);
    for (double& v : p.base) v = s.real(c++);
    p.rms_mm = s.real(c);
    out.push_back(std::move(p));
  }
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::set_leds(RunId run, const std::vector<LedRecord>& leds) {
  if (auto r = impl_->exec("BEGIN IMMEDIATE;"); !r) return r;
  auto body = [&]() -> Result<void> {
    for (const auto& l : leds) {
      auto& s = impl_->stmt(
          "INSERT OR REPLACE INTO leds (run_id, led, name, x, y, z) VALUES (?,?,?,?,?,?)");
      s.bind(run).bind(l.led).bind(l.name);
      for (double v : l.position_world_mm) s.bind(v);
      if (auto r = impl_->done(s); !r) return r;
    }
    return {};
  };
  if (auto r = body(); !r) {
    (void)impl_->exec("ROLLBACK;");
    return r;
  }
  return impl_->exec("COMMIT;");
}

Result<std::vector<LedRecord>> Journal::leds(RunId run) {
  auto& s = impl_->stmt("SELECT led, name, x, y, z FROM leds WHERE run_id=? ORDER BY led");
  s.bind(run);
  std::vector<LedRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW)
    out.push_back({static_cast<int>(s.i64(0)), s.text(1), {s.real(2), s.real(3), s.real(4)}});
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::add_attachment(RunId run, const AttachmentRecord& a) {
  auto& s = impl_->stmt(
      "INSERT INTO attachments (run_id, name, path, mimetype, sha256, size) VALUES (?,?,?,?,?,?)");
  s.bind(run).bind(a.name).bind(a.path).bind(a.mimetype).bind(a.sha256).bind(a.size);
  return impl_->done(s);
}

Result<std::vector<AttachmentRecord>> Journal::attachments(RunId run) {
  auto& s = impl_->stmt(
      "SELECT name, path, mimetype, sha256, size FROM attachments WHERE run_id=? ORDER BY id");
  s.bind(run);
  std::vector<AttachmentRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW)
    out.push_back({s.text(0), s.text(1), s.text(2), s.text(3), s.i64(4)});
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::add_log(RunId run, const LogRecord& l) {
  auto& s = impl_->stmt(
      "INSERT INTO log_records (run_id, utc, t_ns, level, step, attempt, message) VALUES "
      "(?,?,?,?,?,?,?)");
  s.bind(run).bind(l.utc.empty() ? utc_now() : l.utc).bind(l.t_ns).bind(l.level).bind(l.step);
  s.bind(l.attempt).bind(l.message);
  return impl_->done(s);
}

Result<std::vector<LogRecord>> Journal::logs(RunId run) {
  auto& s = impl_->stmt(
      "SELECT utc, t_ns, level, step, attempt, message FROM log_records WHERE run_id=? ORDER BY "
      "id");
  s.bind(run);
  std::vector<LogRecord> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW)
    out.push_back(
        {s.text(0), s.i64(1), s.text(2), s.text(3), static_cast<int>(s.i64(4)), s.text(5)});
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<std::vector<RunId>> Journal::not_acknowledged(const std::string& server) {
  auto& s = impl_->stmt(
      "SELECT id FROM runs WHERE outcome <> 'RUNNING' AND id NOT IN (SELECT run_id FROM outbox "
      "WHERE server=?) ORDER BY id");
  s.bind(server);
  std::vector<RunId> out;
  int rc;
  while ((rc = s.step()) == SQLITE_ROW) out.push_back(s.i64(0));
  if (rc != SQLITE_DONE) return fail(s.error());
  return out;
}

Result<void> Journal::acknowledge(RunId run, const std::string& server) {
  auto& s = impl_->stmt(
      "INSERT INTO outbox (run_id, server, acked_utc) VALUES (?,?,?) ON CONFLICT DO NOTHING");
  s.bind(run).bind(server).bind(utc_now());
  return impl_->done(s);
}

Result<int> Journal::schema_version() {
  auto& s = impl_->stmt("SELECT value FROM meta WHERE key='schema_version'");
  if (s.step() != SQLITE_ROW) return fail(s.error());
  return std::atoi(s.text(0).c_str());
}

}  // namespace ypsrig::rig::journal
