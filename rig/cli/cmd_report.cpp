// `ypsrig report RUN|last|RECORD --format json|junit|html|csv|certificate [-o FILE] [--db DB]`
// — renders one run's record: RUN is a run id in the journal database (by
// default runs/journal.db: where `ypsrig run` and `scripts/demo` write),
// `last` its newest run, RECORD a JSON record written by `ypsrig report
// --format json`. Output is a
// pure function of the record (same record, same bytes); -o writes
// atomically, otherwise stdout.
// Exit codes: 0 rendered, 2 bad input (unknown run, unreadable record).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/report_loader.hpp"

namespace ypsrig::cli {

namespace {

namespace fs = std::filesystem;

struct ReportArgs {
  std::string target, format = "json", out, db = "runs/journal.db";
  bool no_files = false;
};

bool is_run_id(const std::string& s) {
  return !s.empty() && s.size() < 19 &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

reports::Record load(const ReportArgs& a) {
  if (fs::is_regular_file(a.target)) {
    std::ifstream in(a.target, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    try {
      return reports::from_json(ss.str());
    } catch (const std::invalid_argument& e) {
      throw rig::ConfigError(
          {a.target, 0, 0}, "RECORD", a.target,
          std::string("a ypsrig record (ypsrig report --format json): ") + e.what());
    }
  }
  const bool last = a.target == "last";
  if (!last && !is_run_id(a.target))
    throw rig::ConfigError({"command line", 0, 0}, "RUN|RECORD", a.target,
                           "a run id of " + a.db + ", 'last' or an existing record file");
  if (!fs::exists(a.db))
    throw rig::ConfigError({"command line", 0, 0}, "--db", a.db, "an existing journal database");
  auto journal = rig::journal::Journal::open_read_only(a.db);
  if (!journal && journal.error().code == ErrorCode::kInvalidArgument)
    throw rig::ConfigError({a.db, 0, 0}, "--db", a.db,
                           "a ypsrig journal: " + journal.error().message);
  if (!journal) throw std::runtime_error(journal.error().describe());
  rig::journal::RunId run = 0;
  if (last) {
    auto runs = journal->runs();
    if (!runs) throw std::runtime_error(runs.error().describe());
    if (runs->empty())
      throw rig::ConfigError({a.db, 0, 0}, "RUN", "last", "a journal with at least one run");
    run = runs->back().id;
  } else {
    run = std::stoll(a.target);
  }
  auto rec = rig::load_record(*journal, run, {.with_files = !a.no_files});
  if (!rec) {
    if (rec.error().code == ErrorCode::kInvalidArgument)
      throw rig::ConfigError({a.db, 0, 0}, "RUN", a.target,
                             "a run of the journal (" + rec.error().message + ")");
    throw std::runtime_error(rec.error().describe());
  }
  return *rec;
}

int report_command(const ReportArgs& a) {
  const reports::Record r = load(a);
  std::string text;
  if (a.format == "json")
    text = reports::to_json(r);
  else if (a.format == "junit")
    text = reports::to_junit(r);
  else if (a.format == "html")
    text = reports::to_html(r);
  else if (a.format == "certificate")
    text = reports::to_certificate_pdf(r);
  else
    text = reports::to_csv(r);
  if (a.format == "certificate" && (a.out.empty() || a.out == "-"))
    throw rig::ConfigError({"", 0, 0}, "-o", a.out, "an output file for the PDF certificate");
  if (a.out.empty() || a.out == "-") {
    std::cout << text;
  } else {
    rig::AtomicOutput out(a.out);
    out.stream() << text;
    out.commit();
  }
  return kExitPass;
}

}  // namespace

void add_report_command(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand(
      "report", "Render a run's record as JSON, JUnit XML, HTML, CSV or a PDF certificate");
  auto a = std::make_shared<ReportArgs>();
  cmd->add_option("RUN|RECORD", a->target,
                  "run id in the journal, 'last' (its newest run), or a JSON record file")
      ->required();
  cmd->add_option("--format", a->format, "output format")
      ->check(CLI::IsMember({"json", "junit", "html", "csv", "certificate"}))
      ->capture_default_str();
  cmd->add_option("-o,--output", a->out, "output file (default stdout)");
  cmd->add_option("--db", a->db,
                  "journal database (where ypsrig run and scripts/demo write by default)")
      ->capture_default_str();
  cmd->add_flag("--no-files", a->no_files,
                "journals of version 1 only (before ypsrig 0.2 kept groups, LEDs and sensor "
                "models): do not look them up in the procedure and rig files the run names");
  cmd->callback([a, &exit_code] { exit_code = guarded([&] { return report_command(*a); }); });
}

}  // namespace ypsrig::cli
