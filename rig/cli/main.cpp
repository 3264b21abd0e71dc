#include <iostream>

#include "cli.hpp"
#include "ypsrig/rig/config/config_error.hpp"

namespace ypsrig::cli {

int guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const rig::ConfigError& e) {
    std::cerr << "ypsrig: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "ypsrig: error: " << e.what() << "\n";
    return kExitAborted;
  }
}

}  // namespace ypsrig::cli

int main(int argc, char** argv) {
  using namespace ypsrig::cli;
  CLI::App app{
      "ypsrig — controller for hardware-in-the-loop test rigs of linear-CCD positioning "
      "sensors"};
  app.set_version_flag("--version", std::string("ypsrig ") + YPSRIG_VERSION);
  app.require_subcommand(1);
  int exit_code = kExitPass;
  // Subcommands (one file each in rig/cli/).
  add_validate_command(app, exit_code);
  add_run_command(app, exit_code);
  add_calibrate_command(app, exit_code);
  add_reconstruct_command(app, exit_code);
  add_pose_command(app, exit_code);
  add_track_command(app, exit_code);
  add_fov_command(app, exit_code);
  add_frames_command(app, exit_code);
  add_report_command(app, exit_code);
  add_sim_command(app, exit_code);
  add_results_command(app, exit_code);
  add_station_command(app, exit_code);
  (void)exit_code;
  // Every --help states the exit codes (cli.hpp), after its own footer.
  std::function<void(CLI::App&)> state_exit_codes = [&](CLI::App& a) {
    const std::string own = a.get_footer();
    a.footer(own.empty() ? kExitCodesHelp : own + "\n\n" + kExitCodesHelp);
    for (CLI::App* sub : a.get_subcommands({})) state_exit_codes(*sub);
  };
  state_exit_codes(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  return exit_code;
}
