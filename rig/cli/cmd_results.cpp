// `ypsrig results push|query|spc` — the fleet results server (rig/results):
// a station's finished runs uploaded from its journal (idempotent, outbox),
// runs read back, SPC of one measurand.
// Exit codes: 0 done; 2 bad input (a bad URL, date or option: the message
// never shows a password); 3 the server is unreachable or refused.
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "cli.hpp"
#include "ypsrig/results/pg.hpp"
#include "ypsrig/results/push.hpp"
#include "ypsrig/results/query.hpp"
#include "ypsrig/results/spc.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::cli {

namespace {

namespace fs = std::filesystem;

// Bad input ends here with exit 2: the error's message (never the URL's text).
struct BadInput {
  std::string message;
};

results::ServerUrl server_url(const std::string& option, const std::string& text) {
  auto u = results::parse_server_url(text);
  if (!u) throw BadInput{option + ": " + u.error().message};
  return *u;
}

std::optional<std::int64_t> since(const std::string& text) {
  if (text.empty()) return std::nullopt;
  auto ms = results::parse_since(text);
  if (!ms) throw BadInput{ms.error().message};
  return *ms;
}

results::Connection connect(const results::ServerUrl& url) {
  auto c = results::Connection::open(url);
  if (!c) throw std::runtime_error(c.error().message);
  return std::move(*c);
}

void write_out(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::cout << text;
    return;
  }
  rig::AtomicOutput out(path);
  out.stream() << text;
  out.commit();
}

int with_bad_input(const std::function<int()>& body) {
  return guarded([&] {
    try {
      return body();
    } catch (const BadInput& e) {
      std::cerr << "ypsrig: " << e.message << "\n";
      return static_cast<int>(kExitBadInput);
    }
  });
}

struct PushArgs {
  std::string db, to;
};

int push_command(const PushArgs& a) {
  const auto url = server_url("--to", a.to);
  if (!fs::exists(a.db))
    throw rig::ConfigError({"command line", 0, 0}, "--db", a.db, "an existing journal database");
  auto journal = rig::journal::Journal::open(a.db);
  if (!journal) throw std::runtime_error(journal.error().describe());
  const auto s = results::push(*journal, url);
  std::cout << fmt::format(
      "results: {} of {} run(s) pushed to {} ({} already there, {} reconnection(s), schema "
      "version {})\n",
      s.inserted + s.already_there, s.pending, url.redacted(), s.already_there, s.retries,
      s.schema_version);
  if (s.complete()) return kExitPass;
  std::cerr << "ypsrig: results push stopped: " << s.stopped->message
            << "\nypsrig: the runs not pushed stay in the journal's outbox; push again later\n";
  return kExitAborted;
}

struct QueryArgs {
  std::string from, serial, station, since, procedure, format = "json", out;
  bool measurements = false;
  int limit = 1000;
};

int query_command(const QueryArgs& a) {
  const auto url = server_url("--from", a.from);
  results::RunQuery q{a.serial, a.station, a.procedure, since(a.since), a.measurements, a.limit};
  auto c = connect(url);
  auto runs = results::query_runs(c, q);
  if (!runs) throw std::runtime_error(runs.error().message);
  write_out(a.out, a.format == "json"  ? results::runs_json(*runs, a.measurements)
                   : a.format == "csv" ? results::runs_csv(*runs, a.measurements)
                                       : results::runs_table(*runs, a.measurements));
  return kExitPass;
}

struct SpcArgs {
  std::string from, measurement, station, step, since, format = "json", out;
  std::size_t baseline = 0;
};

int spc_command(const SpcArgs& a) {
  const auto url = server_url("--from", a.from);
  results::SpcQuery q{a.measurement, a.station, a.step, since(a.since)};
  auto c = connect(url);
  auto samples = results::spc_samples(c, q);
  if (!samples) throw std::runtime_error(samples.error().message);
  const auto s = results::spc_summary(*samples, a.baseline);
  write_out(a.out, a.format == "html" ? results::spc_html(q, *samples, s)
                                      : results::spc_json(q, *samples, s));
  return kExitPass;
}

}  // namespace

std::optional<std::string> check_push_url(const std::string& url) {
  auto u = results::parse_server_url(url);
  if (u) return std::nullopt;
  return "--push: " + u.error().message;
}

void push_after_run(rig::journal::Journal& journal, const std::string& url) {
  try {
    const auto u = results::parse_server_url(url);
    if (!u) return;  // checked before the run
    results::PushOptions o;
    o.attempts = 2;  // the station must not wait long for an absent server
    const auto s = results::push(journal, *u, o);
    std::cerr << fmt::format("results: {} of {} run(s) pushed to {}", s.inserted + s.already_there,
                             s.pending, u->redacted())
              << (s.complete() ? "\n"
                               : "; stopped: " + s.stopped->message +
                                     " (kept in the outbox for the next push)\n");
  } catch (const std::exception& e) {
    std::cerr << "ypsrig: results push: " << e.what() << " (kept in the outbox)\n";
  }
}

void add_results_command(CLI::App& app, int& exit_code) {
  auto* results = app.add_subcommand(
      "results", "Fleet results on a PostgreSQL server: push a journal's runs, query, SPC");
  results->require_subcommand(1);
  const char* url_help =
      "server: postgresql://USER@HOST:PORT/DB (password: ~/.pgpass or PGPASSWORD)";

  auto* push = results->add_subcommand(
      "push", "Upload every finished run the server has not acknowledged (idempotent)");
  auto p = std::make_shared<PushArgs>();
  push->add_option("--db", p->db, "journal database")->required();
  push->add_option("--to", p->to, url_help)->required();
  push->callback([p, &exit_code] { exit_code = with_bad_input([&] { return push_command(*p); }); });

  auto* query = results->add_subcommand("query", "Runs on the server, newest first");
  auto q = std::make_shared<QueryArgs>();
  query->add_option("--from", q->from, url_help)->required();
  query->add_option("--serial", q->serial, "only this unit");
  query->add_option("--station", q->station, "only this station");
  query->add_option("--since", q->since, "runs started at or after: YYYY-MM-DD or ISO-8601 UTC");
  query->add_option("--procedure", q->procedure, "only this procedure (its name)");
  query->add_flag("--measurements", q->measurements, "each run's measurements too");
  query->add_option("--limit", q->limit, "newest runs at most")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  query->add_option("--format", q->format, "output format")
      ->check(CLI::IsMember({"json", "csv", "table"}))
      ->capture_default_str();
  query->add_option("-o,--output", q->out, "output file (default stdout)");
  query->callback(
      [q, &exit_code] { exit_code = with_bad_input([&] { return query_command(*q); }); });

  auto* spc = results->add_subcommand(
      "spc", "Mean, sigma, Cp/Cpk, yield and Western Electric run rules of one measurand");
  auto s = std::make_shared<SpcArgs>();
  spc->add_option("--from", s->from, url_help)->required();
  spc->add_option("--measurement", s->measurement, "measurement name, e.g. position_error_mm")
      ->required();
  spc->add_option("--station", s->station, "only this station");
  spc->add_option("--step", s->step, "only this procedure step");
  spc->add_option("--since", s->since,
                  "samples of runs started at or after: YYYY-MM-DD or ISO-8601 UTC");
  spc->add_option("--baseline", s->baseline,
                  "centre line, control limits and run rules from the first N samples (a period "
                  "in control); 0 = all")
      ->capture_default_str();
  spc->add_option("--format", s->format, "output format")
      ->check(CLI::IsMember({"json", "html"}))
      ->capture_default_str();
  spc->add_option("-o,--output", s->out, "output file (default stdout)");
  spc->callback([s, &exit_code] { exit_code = with_bad_input([&] { return spc_command(*s); }); });
}

}  // namespace ypsrig::cli
