// `ypsrig run PROCEDURE --rig RIG ...`: the options into a rig::RunRequest, one
// RunSession (session/run_session.hpp) with the console as its display and operator,
// stops by signal, the outcome printed: results on stdout, progress and prompts on
// stderr. Exit codes: 0 PASS, 1 FAIL, 2 bad input, 3 ERROR or ABORTED.
#include <unistd.h>

#include <csignal>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "console.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/operator_text.hpp"
#include "ypsrig/rig/session/run_session.hpp"
#include "ypsrig/rig/session/stop_signals.hpp"

namespace ypsrig::cli {

namespace {

using rig::engine::Outcome;

// The options: most go straight into the request.
struct RunArgs {
  rig::RunRequest req;
  std::string serial, operator_name;
  std::vector<std::string> answers;   // KEY=VALUE
  std::string journal_sync = "full";  // full: power-loss durable; normal: process crash only
  std::string push;                   // results server to forward to after the run ("" = none)
};

int exit_for(Outcome o) {
  return o == Outcome::kPass ? kExitPass : o == Outcome::kFail ? kExitFail : kExitAborted;
}

rig::RunRequest request_of(const RunArgs& a) {
  rig::RunRequest r = a.req;
  if (!a.serial.empty()) r.answers["serial"] = a.serial;
  if (!a.operator_name.empty()) r.answers["operator"] = a.operator_name;
  for (const auto& kv : a.answers) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw rig::ConfigError({"command line", 0, 0}, "--answer", rig::printable(kv), "KEY=VALUE");
    r.answers[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  r.durability = a.journal_sync == "normal" ? rig::journal::Durability::kProcessCrash
                                            : rig::journal::Durability::kPowerLoss;
  return r;
}

// Each line of a refusal, as every ypsrig error: "ypsrig: ...".
int refused(const Error& e) {
  std::istringstream lines(e.message);
  const char* prefix = e.code == ErrorCode::kInvalidArgument ? "ypsrig: " : "ypsrig: error: ";
  for (std::string line; std::getline(lines, line);) std::cerr << prefix << line << "\n";
  return e.code == ErrorCode::kInvalidArgument ? kExitBadInput : kExitAborted;
}

int run_command(const RunArgs& a) {
  // From the start, so that a stop at any moment is honoured: at once before
  // the run is recorded, with the safe state after.
  rig::engine::RunControl control;
  rig::StopSignals stop(control, kExitAborted);
  // A closed stdout or stderr (`ypsrig run ... | head -1`) must not stop a
  // run half-way: writes to it fail quietly and the run goes on.
  ::signal(SIGPIPE, SIG_IGN);
  if (!a.push.empty())
    if (auto bad = check_push_url(a.push)) {
      std::cerr << "ypsrig: " << *bad << "\n";
      return kExitBadInput;
    }
  const bool terminal = ::isatty(STDIN_FILENO) != 0;
  rig::ConsoleOperator person(std::cin, &std::cerr,
                              terminal ? rig::ConsoleOperator::kTerminalAsks : 1);
  RunConsole console(!a.req.batch);
  auto session = rig::RunSession::open(
      request_of(a), {&person, &console, &control, [&stop] { stop.recording(); }});
  if (!session) return refused(session.error());
  const auto res = (*session)->run();
  if (!res.journal_problem.empty()) std::cerr << "ypsrig: journal: " << res.journal_problem << "\n";
  if (!res.brought_up) {
    std::cerr << "ypsrig: " << res.report.message << "\n";
    return kExitAborted;
  }
  if (!res.record_problem.empty())
    std::cerr << "ypsrig: cannot write the record: " << res.record_problem << "\n";
  const auto& rep = res.report;
  // Why a run did not pass, for a batch run's log too.
  if (rep.outcome != Outcome::kPass && !rep.message.empty())
    std::cerr << "ypsrig: " << rep.message << "\n";
  if (a.req.batch) {
    std::cout << "outcome=" << to_string(rep.outcome) << " marginal=" << (rep.marginal() ? 1 : 0)
              << " run=" << res.run << " journal=" << res.journal_path
              << " record=" << res.record_path << "\n";
  } else {
    const bool colour = colour_for(STDOUT_FILENO);
    std::cout << "\n"
              << (*session)->procedure().name << " on " << (*session)->rig().name << ": "
              << paint(std::string(to_string(rep.outcome)) + (rep.marginal() ? " (marginal)" : ""),
                       rep.outcome, rep.marginal(), colour)
              << "  (" << console.elapsed() << ")"
              << (rep.message.empty() ? "" : "  -- " + rep.message) << "\n"
              << "record:  " << res.record_path << "\njournal: " << res.journal_path << " (run "
              << res.run << ")\n";
  }
  std::cout.flush();
  if (!a.push.empty()) push_after_run((*session)->journal(), a.push);
  return exit_for(rep.outcome);
}

}  // namespace

void add_run_command(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("run", "Run a procedure on a rig");
  auto a = std::make_shared<RunArgs>();
  cmd->add_option("PROCEDURE", a->req.procedure, "procedure file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--rig", a->req.rig, "rig file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--serial", a->serial, "serial number of the unit (answers the serial prompt)");
  cmd->add_option("--out", a->req.out, "directory for the journal and the run record")
      ->capture_default_str();
  cmd->add_option("--db", a->req.db, "journal database (default OUT/journal.db)");
  cmd->add_option("--station", a->req.station, "station name for the record")
      ->capture_default_str();
  cmd->add_option("--operator", a->operator_name, "operator for the record");
  cmd->add_option("--answer", a->answers, "answer a prompt: KEY=VALUE (repeatable)");
  cmd->add_flag("--batch", a->req.batch, "no progress output; prompts only from --serial/--answer");
  cmd->add_option("--calibration", a->req.calibration,
                  "calibration file: measure with this sensor model instead of the rig's nominal")
      ->check(CLI::ExistingFile);
  cmd->add_option("--qualification", a->req.qualification,
                  "rig qualification file (a rig-qualification run's): measure with its LEDs and "
                  "stage term instead of the rig file's `qualification:`")
      ->check(CLI::ExistingFile);
  cmd->add_option("--resume", a->req.resume,
                  "continue run RUN of the journal, or the last one ('last'), after a crash or a "
                  "stop (same procedure and rig): its poses are taken from the journal, the "
                  "stage moves only for the rest; recorded as a new run. Refused for a run that "
                  "finished PASS or FAIL or was already resumed")
      ->type_name("RUN|last");
  cmd->add_option("--journal-sync", a->journal_sync,
                  "journal durability of each committed pose: full (survives a power cut, "
                  "fsync per pose) or normal (survives a crash of ypsrig only, faster)")
      ->check(CLI::IsMember({"full", "normal"}))
      ->capture_default_str();
  cmd->add_option("--push", a->push,
                  "after the run, forward the journal's finished runs to this results server "
                  "(postgresql://USER@HOST:PORT/DB); a failed push never fails the run");
  cmd->callback([a, &exit_code] { exit_code = guarded([&] { return run_command(*a); }); });
}

}  // namespace ypsrig::cli
