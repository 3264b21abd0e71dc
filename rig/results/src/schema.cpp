#include "ypsrig/results/schema.hpp"

#include <fmt/format.h>

namespace ypsrig::results {

namespace {

struct Migration {
  int version;
  const char* description;
  const char* sql;
};

// Index choices: SCHEMA.md, "Indexes".
constexpr Migration kMigrations[] = {
    {1, "runs and measurements", R"sql(
CREATE SCHEMA IF NOT EXISTS ypsrig;
CREATE TABLE ypsrig.schema_migrations (
  version integer PRIMARY KEY, description text NOT NULL,
  applied_utc timestamptz NOT NULL DEFAULT now());
CREATE TABLE ypsrig.runs (
  run_uuid uuid PRIMARY KEY,
  serial text NOT NULL, station text NOT NULL, procedure text NOT NULL,
  procedure_version text NOT NULL, operator text NOT NULL, software_version text NOT NULL,
  outcome text NOT NULL, message text NOT NULL,
  started_utc timestamptz NOT NULL, finished_utc timestamptz,
  procedure_sha256 text NOT NULL, rig_sha256 text NOT NULL, sensor_sha256 text NOT NULL,
  calibration_date text NOT NULL,
  received_utc timestamptz NOT NULL DEFAULT now());
CREATE INDEX runs_by_serial ON ypsrig.runs (serial, started_utc DESC);
CREATE INDEX runs_by_station ON ypsrig.runs (station, started_utc DESC);
CREATE INDEX runs_by_start ON ypsrig.runs (started_utc DESC);
CREATE TABLE ypsrig.measurements (
  run_uuid uuid NOT NULL REFERENCES ypsrig.runs (run_uuid),
  step text NOT NULL, attempt integer NOT NULL, name text NOT NULL,
  value double precision, unit text NOT NULL,
  lim_min double precision, lim_max double precision, lim_equals double precision,
  tolerance double precision NOT NULL, marginal_band double precision NOT NULL,
  statistic text NOT NULL, outcome text NOT NULL, marginal boolean NOT NULL,
  station text NOT NULL, started_utc timestamptz NOT NULL,
  PRIMARY KEY (run_uuid, step, attempt, name));
CREATE INDEX measurements_by_name ON ypsrig.measurements (name, started_utc)
  INCLUDE (value, lim_min, lim_max, outcome, station, run_uuid, step, attempt);
)sql"},
    {2, "steps, poses, traceability; SPC per station", R"sql(
ALTER TABLE ypsrig.runs ADD COLUMN traceability jsonb NOT NULL DEFAULT '{}';
CREATE TABLE ypsrig.steps (
  run_uuid uuid NOT NULL REFERENCES ypsrig.runs (run_uuid),
  step text NOT NULL, attempt integer NOT NULL, kind text NOT NULL, grp text NOT NULL,
  outcome text NOT NULL, message text NOT NULL, start_ns bigint NOT NULL, end_ns bigint NOT NULL,
  PRIMARY KEY (run_uuid, step, attempt));
CREATE TABLE ypsrig.poses (
  run_uuid uuid NOT NULL REFERENCES ypsrig.runs (run_uuid),
  step text NOT NULL, attempt integer NOT NULL, idx bigint NOT NULL, rep integer NOT NULL,
  commanded double precision[] NOT NULL, actual double precision[] NOT NULL,
  truth double precision[] NOT NULL, solved double precision[] NOT NULL,
  status text NOT NULL, t_ns bigint NOT NULL,
  PRIMARY KEY (run_uuid, step, attempt, idx));
CREATE INDEX measurements_by_station_name ON ypsrig.measurements (station, name, started_utc)
  INCLUDE (value, lim_min, lim_max, outcome, run_uuid, step, attempt);
)sql"},
    {3, "conformity: measurement uncertainty and decision, pose uncertainty", R"sql(
ALTER TABLE ypsrig.measurements
  ADD COLUMN u_expanded double precision,
  ADD COLUMN decision text NOT NULL DEFAULT '',
  ADD COLUMN conformity jsonb;
ALTER TABLE ypsrig.poses
  ADD COLUMN position_u_mm double precision,
  ADD COLUMN rotation_u_rad double precision;
)sql"},
};

constexpr const char* kGrants = R"sql(
DO $$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'ypsrig_station') THEN
    GRANT USAGE ON SCHEMA ypsrig TO ypsrig_station;
    GRANT SELECT, INSERT ON ALL TABLES IN SCHEMA ypsrig TO ypsrig_station;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'ypsrig_reader') THEN
    GRANT USAGE ON SCHEMA ypsrig TO ypsrig_reader;
    GRANT SELECT ON ALL TABLES IN SCHEMA ypsrig TO ypsrig_reader;
  END IF;
END $$;
)sql";

int as_int(const Rows& r) {
  return r.rows.empty() || !r.rows[0][0] ? 0 : std::stoi(*r.rows[0][0]);
}

}  // namespace

Result<int> server_schema_version(Connection& c) {
  auto exists = c.exec("SELECT to_regclass('ypsrig.schema_migrations') IS NOT NULL");
  if (!exists) return fail(exists.error());
  if (exists->rows.at(0).at(0) != std::optional<std::string>("t")) return 0;
  auto v = c.exec("SELECT max(version) FROM ypsrig.schema_migrations");
  if (!v) return fail(v.error());
  return as_int(*v);
}

Result<int> migrate(Connection& c, int target) {
  auto now = server_schema_version(c);
  if (!now) return now;
  if (*now >= target) return now;
  for (const auto& m : kMigrations) {
    if (m.version > target) break;
    if (auto b = c.exec("BEGIN"); !b) return fail(b.error());
    auto step = [&]() -> Result<bool> {
      // Stations pushing at once: one migrates, the others wait and see it done.
      if (auto l = c.exec("SELECT pg_advisory_xact_lock(hashtext('ypsrig.schema'))"); !l)
        return fail(l.error());
      auto v = server_schema_version(c);
      if (!v) return fail(v.error());
      if (*v >= m.version) return false;
      if (auto r = c.exec(m.sql); !r) {
        Error e = r.error();
        if (e.message.find("SQLSTATE 42501") != std::string::npos)
          e.message = fmt::format(
              "the server's schema is at version {}, this ypsrig needs {}; role '{}' may not "
              "migrate it: push once as the schema's owner ({})",
              *v, target, c.url().user, e.message);
        return fail(e);
      }
      if (auto r =
              c.exec("INSERT INTO ypsrig.schema_migrations (version, description) VALUES ($1, $2)",
                     {std::to_string(m.version), std::string(m.description)});
          !r)
        return fail(r.error());
      if (auto r = c.exec(kGrants); !r) return fail(r.error());
      return true;
    };
    auto applied = step();
    if (!applied) {
      (void)c.exec("ROLLBACK");
      return fail(applied.error());
    }
    if (auto r = c.exec("COMMIT"); !r) return fail(r.error());
  }
  return server_schema_version(c);
}

}  // namespace ypsrig::results
