// Reading the results server: runs by serial, station, procedure and start
// time, newest first, optionally with their measurements; and the samples of
// one measurand for SPC (spc.hpp), oldest first.
//
// Times: started_utc / finished_utc are ISO-8601 UTC with milliseconds
// ("2026-12-17T08:00:00.123Z"); a filter's `since` is Unix epoch ms (UTC).
// Values in the measurement's unit; NaN = not measured.
// Errors: Result from Connection (kDisconnected, kIo). parse_since gives
// kInvalidArgument naming the text and the accepted forms.
// Thread safety: uses the Connection given; the formatters are pure.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ypsrig/results/pg.hpp"

namespace ypsrig::results {

struct RunQuery {
  std::string serial, station, procedure;  // "" = any
  std::optional<std::int64_t> since_millis;
  bool with_measurements = false;
  int limit = 1000;  // newest runs returned at most
};

struct MeasurementRow {
  std::string step;
  int attempt = 1;
  std::string name;
  double value = 0;  // NaN: not measured
  std::string unit;
  std::optional<double> min, max;
  std::string outcome;
  bool marginal = false;
  // Conformity (schema 3): the expanded uncertainty U (nullopt: none or an
  // older push), the decision ("accept" | "reject" | "inconclusive" | ""),
  // and the record's {"uncertainty", "decision"} JSON ("" when not stored).
  std::optional<double> expanded_uncertainty{};
  std::string decision{};
  std::string conformity_json{};
};

struct RunRow {
  std::string run_uuid, serial, station, procedure, procedure_version, operator_name, outcome;
  std::string started_utc, finished_utc;     // finished "" while unknown
  std::vector<MeasurementRow> measurements;  // filled with RunQuery::with_measurements
};

Result<std::vector<RunRow>> query_runs(Connection& c, const RunQuery& q);

// `--since`: YYYY-MM-DD (midnight UTC) or YYYY-MM-DDTHH:MM:SS[.fff]Z.
Result<std::int64_t> parse_since(const std::string& text);

// Output forms of `ypsrig results query`: a JSON array of runs (each with
// serial, station, procedure, procedure_version, operator, outcome, run_uuid,
// started_utc, finished_utc, and `measurements` when requested); CSV with a
// header row (one row per run, or per measurement with measurements); a
// fixed-width table for a terminal.
std::string runs_json(const std::vector<RunRow>& runs, bool with_measurements);
std::string runs_csv(const std::vector<RunRow>& runs, bool with_measurements);
std::string runs_table(const std::vector<RunRow>& runs, bool with_measurements);

struct SpcQuery {
  std::string measurement;    // the measurement's name, e.g. "position_error_mm"
  std::string station, step;  // "" = any
  std::optional<std::int64_t> since_millis;
};

// One value of the measurand, with the limits it was judged against.
struct SpcSample {
  double value = 0;  // NaN: not measured
  std::optional<double> lsl, usl;
  bool pass = false;  // its outcome was PASS
  std::string run_uuid, station, started_utc;
};

// Oldest first (by the run's start, then UUID).
Result<std::vector<SpcSample>> spc_samples(Connection& c, const SpcQuery& q);

}  // namespace ypsrig::results
