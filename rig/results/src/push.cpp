#include "ypsrig/results/push.hpp"

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <thread>

#include "ypsrig/reports/record.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/results/pg.hpp"
#include "ypsrig/results/schema.hpp"
#include "ypsrig/rig/report_loader.hpp"

namespace ypsrig::results {

namespace {

namespace jr = rig::journal;

Param number(double v) {
  if (std::isnan(v)) return std::nullopt;
  return reports::format_double(v);
}
Param number(const std::optional<double>& v) {
  return v ? number(*v) : std::nullopt;
}
Param text_or_null(const std::string& s) {
  return s.empty() ? std::nullopt : Param(s);
}

template <std::size_t N>
std::string array_literal(const std::array<double, N>& v) {
  std::string s = "{";
  for (std::size_t i = 0; i < N; ++i) {
    if (i) s += ',';
    s += std::isnan(v[i]) ? "NaN" : reports::format_double(v[i]);
  }
  return s + "}";
}

void copy_row(std::string& out, std::initializer_list<Param> fields) {
  bool first = true;
  for (const auto& f : fields) {
    if (!first) out += '\t';
    first = false;
    out += copy_field(f);
  }
  out += '\n';
}

// One run as the server stores it: the runs row's parameters and the COPY
// text of its steps, measurements and poses.
struct RunRows {
  std::string uuid;
  std::vector<Param> run;
  std::string steps, measurements, poses;
};

// What the run measured with, as the record's JSON (reports::to_json) has
// it: the metadata, and its "ypsrig" part (run attachments, sensor models,
// placements, the record's format) without the plot data.
nlohmann::json traceability(const jr::RunSummary& s, const reports::Record& rec) {
  const auto full = nlohmann::json::parse(reports::to_json(rec));
  nlohmann::json t;
  t["metadata"] = full.value("metadata", nlohmann::json::object());
  auto extras = full.value("ypsrig", nlohmann::json::object());
  for (const char* plot_only : {"leds_world_mm", "sensor_units"}) extras.erase(plot_only);
  t["record"] = std::move(extras);
  const auto& i = s.identity;
  t["files"] = {{"procedure", {{"path", i.procedure_path}, {"sha256", i.procedure_sha256}}},
                {"rig", {{"path", i.rig_path}, {"sha256", i.rig_sha256}}},
                {"sensor", {{"path", i.sensor_path}, {"sha256", i.sensor_sha256}}}};
  return t;
}

Result<RunRows> rows_of(jr::Journal& j, jr::RunId id) {
  auto s = j.run(id);
  if (!s) return fail(s.error());
  rig::RecordLoadOptions lo;
  lo.with_files = false;  // the server gets what the journal holds, nothing looked up
  auto rec = rig::load_record(j, id, lo);
  if (!rec) return fail(rec.error());
  const auto& i = s->identity;
  RunRows r;
  r.uuid = s->uuid;
  r.run = {s->uuid,
           i.serial,
           i.station,
           i.procedure_name,
           i.procedure_version,
           i.operator_name,
           i.software_version,
           std::string(jr::to_string(s->outcome)),
           s->message,
           i.started_utc,
           text_or_null(s->finished_utc),
           i.procedure_sha256,
           i.rig_sha256,
           i.sensor_sha256,
           i.calibration_date,
           traceability(*s, *rec).dump()};
  for (const auto& ph : rec->phases) {
    const std::string attempt = std::to_string(ph.attempt);
    copy_row(r.steps, {s->uuid, ph.name, attempt, ph.kind, ph.group, reports::to_string(ph.outcome),
                       ph.message, std::to_string(ph.start_ns), std::to_string(ph.end_ns)});
    for (const auto& m : ph.measurements)
      copy_row(r.measurements,
               {s->uuid, ph.name, attempt, m.name, number(m.measured_value), m.units.suffix,
                number(m.limits.min), number(m.limits.max), number(m.limits.equals),
                number(m.limits.tolerance), number(m.limits.marginal), m.statistic,
                reports::to_string(m.outcome), m.marginal ? "t" : "f", i.station, i.started_utc,
                m.uncertainty ? number(m.uncertainty->expanded) : std::nullopt, m.decision.outcome,
                reports::conformity_json(m)});
    for (const auto& p : ph.poses)
      copy_row(r.poses,
               {s->uuid, ph.name, attempt, std::to_string(p.index), std::to_string(p.repeat),
                array_literal(p.commanded.values), array_literal(p.actual.values),
                array_literal(p.truth), array_literal(p.solved), p.status, std::to_string(p.t_ns),
                number(p.position_uncertainty_mm), number(p.rotation_uncertainty_rad)});
  }
  return r;
}

enum class Stored { kInserted, kAlreadyThere };

Result<Stored> send(Connection& c, const RunRows& r, const PushOptions& o) {
  if (auto b = c.exec("BEGIN"); !b) return fail(b.error());
  auto body = [&]() -> Result<Stored> {
    auto ins = c.exec(
        "INSERT INTO ypsrig.runs (run_uuid, serial, station, procedure, procedure_version, "
        "operator, software_version, outcome, message, started_utc, finished_utc, "
        "procedure_sha256, rig_sha256, sensor_sha256, calibration_date, traceability) VALUES "
        "($1,$2,$3,$4,$5,$6,$7,$8,$9,$10,$11,$12,$13,$14,$15,$16) "
        "ON CONFLICT (run_uuid) DO NOTHING RETURNING 1",
        r.run);
    if (!ins) return fail(ins.error());
    if (ins->rows.empty()) return Stored::kAlreadyThere;
    const std::pair<const char*, const std::string*> tables[] = {
        {"COPY ypsrig.steps (run_uuid, step, attempt, kind, grp, outcome, message, start_ns, "
         "end_ns) FROM STDIN",
         &r.steps},
        {"COPY ypsrig.measurements (run_uuid, step, attempt, name, value, unit, lim_min, lim_max, "
         "lim_equals, tolerance, marginal_band, statistic, outcome, marginal, station, "
         "started_utc, u_expanded, decision, conformity) FROM STDIN",
         &r.measurements},
        {"COPY ypsrig.poses (run_uuid, step, attempt, idx, rep, commanded, actual, truth, solved, "
         "status, t_ns, position_u_mm, rotation_u_rad) FROM STDIN",
         &r.poses}};
    for (const auto& [sql, data] : tables)
      if (!data->empty())
        if (auto cp = c.copy(sql, *data); !cp) return fail(cp.error());
    if (o.before_commit)
      if (auto h = o.before_commit(r.uuid); !h) return fail(h.error());
    return Stored::kInserted;
  };
  auto stored = body();
  if (!stored) {
    (void)c.exec("ROLLBACK");
    return stored;
  }
  if (auto cm = c.exec("COMMIT"); !cm) return fail(cm.error());
  return stored;
}

}  // namespace

PushSummary push(jr::Journal& journal, const ServerUrl& url, const PushOptions& o) {
  PushSummary sum;
  const std::string key = url.outbox_key();
  auto pending = journal.not_acknowledged(key);
  if (!pending) {
    sum.stopped = pending.error();
    return sum;
  }
  sum.pending = static_cast<int>(pending->size());

  std::optional<Connection> conn;
  auto connect = [&]() -> Result<void> {
    auto c = Connection::open(url);
    if (!c) return fail(c.error());
    auto v = migrate(*c);
    if (!v) return fail(v.error());
    sum.schema_version = *v;
    conn.emplace(std::move(*c));
    return {};
  };
  // `op` on a connected, migrated server; a lost connection: back off,
  // reconnect, `op` again.
  auto with_retries = [&](const std::function<Result<void>()>& op) -> Result<void> {
    for (int attempt = 1;; ++attempt) {
      Result<void> r = conn ? Result<void>{} : connect();
      if (r) r = op();
      if (r || !r.error().retryable || attempt >= o.attempts) return r;
      conn.reset();
      ++sum.retries;
      std::this_thread::sleep_for(o.backoff * attempt);
    }
  };

  // Connect and migrate even with nothing to push (the owner's first push).
  if (auto r = with_retries([] { return Result<void>{}; }); !r) {
    sum.stopped = r.error();
    return sum;
  }
  for (const jr::RunId id : *pending) {
    auto rows = rows_of(journal, id);
    if (!rows) {
      sum.stopped = rows.error();
      return sum;
    }
    auto sent = with_retries([&]() -> Result<void> {
      auto stored = send(*conn, *rows, o);
      if (!stored) return fail(stored.error());
      ++(*stored == Stored::kInserted ? sum.inserted : sum.already_there);
      return {};
    });
    if (!sent) {
      sum.stopped = sent.error();
      sum.stopped->message = fmt::format("run {} ({}): {}", id, rows->uuid, sent.error().message);
      return sum;
    }
    if (o.after_commit)
      if (auto h = o.after_commit(rows->uuid); !h) {
        sum.stopped = h.error();
        return sum;
      }
    if (auto a = journal.acknowledge(id, key); !a) {
      sum.stopped = a.error();
      return sum;
    }
  }
  return sum;
}

}  // namespace ypsrig::results
