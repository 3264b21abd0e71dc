#include "ypsrig/results/query.hpp"
#include "ypsrig/foundation/utc.hpp"

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "ypsrig/reports/record.hpp"

namespace ypsrig::results {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kUtc = R"(to_char({} AT TIME ZONE 'UTC', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'))";

std::string str(const std::optional<std::string>& v) {
  return v.value_or("");
}
double num(const std::optional<std::string>& v) {
  return v ? std::strtod(v->c_str(), nullptr) : kNaN;  // PostgreSQL writes NaN as "NaN"
}
std::optional<double> opt(const std::optional<std::string>& v) {
  if (!v) return std::nullopt;
  return num(v);
}

// WHERE clauses with their parameters, for only the filters given (so the
// planner sees plain equalities and uses the indexes of SCHEMA.md).
struct Filter {
  std::string where;
  std::vector<Param> params;
  void add(const std::string& column_op, const std::string& value) {
    params.emplace_back(value);
    where += fmt::format("{} {} ${}", where.empty() ? " WHERE" : " AND", column_op, params.size());
  }
};

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string opt_text(const std::optional<double>& v) {
  return v ? reports::format_double(*v) : "";
}

}  // namespace

Result<std::int64_t> parse_since(const std::string& text) {
  std::string iso = text;
  if (text.size() == 10) iso += "T00:00:00Z";
  auto ms = ypsrig::parse_iso_utc(iso);
  // parse_iso_utc accepts out-of-range fields (timegm normalizes): read it
  // back to refuse 2026-13-45.
  if (!ms || ypsrig::iso_utc(*ms).substr(0, 19) != iso.substr(0, 19))
    return fail(Error{ErrorCode::kInvalidArgument,
                      fmt::format("--since '{}' is not a date: expected YYYY-MM-DD or "
                                  "YYYY-MM-DDTHH:MM:SS[.fff]Z (UTC)",
                                  text.substr(0, 64)),
                      false, "", "--since"});
  return *ms;
}

Result<std::vector<RunRow>> query_runs(Connection& c, const RunQuery& q) {
  Filter f;
  if (!q.serial.empty()) f.add("serial =", q.serial);
  if (!q.station.empty()) f.add("station =", q.station);
  if (!q.procedure.empty()) f.add("procedure =", q.procedure);
  if (q.since_millis) f.add("started_utc >=", ypsrig::iso_utc(*q.since_millis));
  const std::string sql = fmt::format(
      "SELECT run_uuid, serial, station, procedure, procedure_version, operator, outcome, {}, {} "
      "FROM ypsrig.runs{} ORDER BY started_utc DESC, run_uuid LIMIT {}",
      fmt::format(kUtc, "started_utc"), fmt::format(kUtc, "finished_utc"), f.where, q.limit);
  auto rows = c.exec(sql, f.params);
  if (!rows) return fail(rows.error());
  std::vector<RunRow> out;
  std::map<std::string, std::size_t> by_uuid;
  for (const auto& r : rows->rows) {
    RunRow run{str(r[0]), str(r[1]), str(r[2]), str(r[3]), str(r[4]),
               str(r[5]), str(r[6]), str(r[7]), str(r[8]), {}};
    by_uuid[run.run_uuid] = out.size();
    out.push_back(std::move(run));
  }
  if (!q.with_measurements || out.empty()) return out;
  std::string uuids = "{";
  for (const auto& r : out) uuids += (uuids.size() > 1 ? "," : "") + r.run_uuid;
  uuids += "}";
  auto ms = c.exec(
      "SELECT run_uuid, step, attempt, name, value, unit, lim_min, lim_max, outcome, marginal, "
      "u_expanded, decision, conformity FROM ypsrig.measurements WHERE run_uuid = ANY($1::uuid[]) "
      "ORDER BY run_uuid, step, "
      "attempt, name",
      {uuids});
  if (!ms) return fail(ms.error());
  for (const auto& r : ms->rows) {
    MeasurementRow m{str(r[1]),        std::atoi(str(r[2]).c_str()),
                     str(r[3]),        num(r[4]),
                     str(r[5]),        opt(r[6]),
                     opt(r[7]),        str(r[8]),
                     str(r[9]) == "t", opt(r[10]),
                     str(r[11]),       str(r[12])};
    out[by_uuid.at(str(r[0]))].measurements.push_back(std::move(m));
  }
  return out;
}

std::string runs_json(const std::vector<RunRow>& runs, bool with_measurements) {
  auto j = nlohmann::json::array();
  for (const auto& r : runs) {
    nlohmann::json o = {{"run_uuid", r.run_uuid},
                        {"serial", r.serial},
                        {"station", r.station},
                        {"procedure", r.procedure},
                        {"procedure_version", r.procedure_version},
                        {"operator", r.operator_name},
                        {"outcome", r.outcome},
                        {"started_utc", r.started_utc},
                        {"finished_utc", r.finished_utc.empty() ? nlohmann::json()
                                                                : nlohmann::json(r.finished_utc)}};
    if (with_measurements) {
      o["measurements"] = nlohmann::json::array();
      for (const auto& m : r.measurements) {
        auto lim = [](const std::optional<double>& v) {
          return v ? nlohmann::json(*v) : nlohmann::json();
        };
        nlohmann::json row = {
            {"step", m.step},
            {"attempt", m.attempt},
            {"name", m.name},
            {"value", std::isfinite(m.value) ? nlohmann::json(m.value) : nlohmann::json()},
            {"unit", m.unit},
            {"min", lim(m.min)},
            {"max", lim(m.max)},
            {"outcome", m.outcome},
            {"marginal", m.marginal}};
        // The record's own conformity keys, as pushed (absent before schema 3).
        if (!m.conformity_json.empty()) {
          const auto c = nlohmann::json::parse(m.conformity_json, nullptr, false);
          if (c.is_object())
            for (const auto& [k, v] : c.items()) row[k] = v;
        }
        o["measurements"].push_back(std::move(row));
      }
    }
    j.push_back(std::move(o));
  }
  return j.dump(2) + "\n";
}

std::string runs_csv(const std::vector<RunRow>& runs, bool with_measurements) {
  std::ostringstream o;
  o << "run_uuid,serial,station,procedure,procedure_version,operator,outcome,started_utc,"
       "finished_utc";
  if (with_measurements)
    o << ",step,attempt,name,value,unit,min,max,measurement_outcome,marginal,expanded_uncertainty,"
         "decision";
  o << "\n";
  for (const auto& r : runs) {
    const std::string run =
        fmt::format("{},{},{},{},{},{},{},{},{}", r.run_uuid, csv_cell(r.serial),
                    csv_cell(r.station), csv_cell(r.procedure), csv_cell(r.procedure_version),
                    csv_cell(r.operator_name), r.outcome, r.started_utc, r.finished_utc);
    if (!with_measurements) {
      o << run << "\n";
      continue;
    }
    for (const auto& m : r.measurements)
      o << run << "," << csv_cell(m.step) << "," << m.attempt << "," << csv_cell(m.name) << ","
        << (std::isfinite(m.value) ? reports::format_double(m.value) : "nan") << ","
        << csv_cell(m.unit) << "," << opt_text(m.min) << "," << opt_text(m.max) << "," << m.outcome
        << "," << (m.marginal ? "true" : "false") << "," << opt_text(m.expanded_uncertainty) << ","
        << csv_cell(m.decision) << "\n";
  }
  return o.str();
}

std::string runs_table(const std::vector<RunRow>& runs, bool with_measurements) {
  std::ostringstream o;
  o << fmt::format("{:<24}  {:<14}  {:<12}  {:<20}  {:<7}  {}\n", "started (UTC)", "serial",
                   "station", "procedure", "outcome", "run");
  for (const auto& r : runs) {
    o << fmt::format("{:<24}  {:<14}  {:<12}  {:<20}  {:<7}  {}\n", r.started_utc, r.serial,
                     r.station, r.procedure, r.outcome, r.run_uuid);
    if (with_measurements)
      for (const auto& m : r.measurements)
        o << fmt::format("    {:<44} {:>12} {:<6} {:<7}{}\n", m.step + "/" + m.name,
                         std::isfinite(m.value) ? fmt::format("{:.6g}", m.value) : "-", m.unit,
                         m.outcome, m.marginal ? " marginal" : "");
  }
  o << fmt::format("{} run{}\n", runs.size(), runs.size() == 1 ? "" : "s");
  return o.str();
}

Result<std::vector<SpcSample>> spc_samples(Connection& c, const SpcQuery& q) {
  Filter f;
  f.add("name =", q.measurement);
  if (!q.station.empty()) f.add("station =", q.station);
  if (!q.step.empty()) f.add("step =", q.step);
  if (q.since_millis) f.add("started_utc >=", ypsrig::iso_utc(*q.since_millis));
  // Epoch ms, formatted here: to_char on every sample costs more than the scan.
  const std::string sql = fmt::format(
      "SELECT value, lim_min, lim_max, outcome, run_uuid, station, "
      "(extract(epoch FROM started_utc) * 1000)::bigint FROM ypsrig.measurements{} "
      "ORDER BY started_utc, run_uuid, step, attempt",
      f.where);
  auto rows = c.exec(sql, f.params);
  if (!rows) return fail(rows.error());
  std::vector<SpcSample> out;
  out.reserve(rows->rows.size());
  for (const auto& r : rows->rows)
    out.push_back(
        {num(r[0]), opt(r[1]), opt(r[2]), str(r[3]) == "PASS", str(r[4]), str(r[5]), str(r[6])});
  return out;
}

}  // namespace ypsrig::results
