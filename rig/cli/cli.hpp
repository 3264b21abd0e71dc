// The `ypsrig` command line: one add_*_command per subcommand (one file each),
// wired together in main.cpp. Exit codes are DESIGN.md's contract.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <string>

namespace ypsrig::rig::journal {
class Journal;
}

namespace ypsrig::cli {

enum ExitCode : int {
  kExitPass = 0,      // pass / success
  kExitFail = 1,      // the unit failed its limits
  kExitBadInput = 2,  // bad input or usage
  kExitAborted = 3,   // the run aborted or errored (hardware, safety)
};

// The exit codes, as every --help states them.
inline constexpr const char* kExitCodesHelp =
    "Exit codes: 0 pass (or done), 1 the unit failed its limits, 2 bad input or usage (nothing "
    "is created), 3 the run aborted or errored (hardware, safety; a stop by SIGINT, SIGTERM, "
    "SIGHUP or SIGQUIT).";

// Runs a subcommand body; a ConfigError (bad input) prints its message and
// gives kExitBadInput, any other exception kExitAborted.
int guarded(const std::function<int()>& body);

// Each registers one subcommand; its callback stores the exit code.
void add_calibrate_command(CLI::App& app, int& exit_code);
void add_reconstruct_command(CLI::App& app, int& exit_code);
void add_pose_command(CLI::App& app, int& exit_code);
void add_track_command(CLI::App& app, int& exit_code);
void add_fov_command(CLI::App& app, int& exit_code);
void add_frames_command(CLI::App& app, int& exit_code);
void add_validate_command(CLI::App& app, int& exit_code);
void add_run_command(CLI::App& app, int& exit_code);
void add_report_command(CLI::App& app, int& exit_code);
void add_sim_command(CLI::App& app, int& exit_code);
void add_results_command(CLI::App& app, int& exit_code);
void add_station_command(CLI::App& app, int& exit_code);

// `ypsrig run --push URL` (cmd_results.cpp): the URL is checked before the
// run (nullopt: good; else the message, exit 2) and after the run every
// finished run the server has not acknowledged is pushed. A failed push is
// reported and never fails the run: the journal's outbox keeps the rest for
// the next push.
std::optional<std::string> check_push_url(const std::string& url);
void push_after_run(rig::journal::Journal& journal, const std::string& url);

}  // namespace ypsrig::cli
