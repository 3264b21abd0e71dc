// The `ypsrig` command line: one add_*_command per subcommand (one file each),
// wired together in main.cpp. Exit codes are DESIGN.md's contract.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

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

}  // namespace ypsrig::cli
