// `ypsrig sim serve`: the simulated world of a rig file behind a real Modbus
// server (TCP on 127.0.0.1, or RTU on a serial device / pty), speaking one
// register map, until SIGINT or SIGTERM.
#include <signal.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "ypsrig/drivers/sim/modbus_sim_server.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"

namespace ypsrig::cli {

namespace {

namespace sim = drivers::sim;

struct ServeArgs {
  std::string rig;
  std::string listen = "127.0.0.1:1502";
  std::string map = "sim";
  std::string faults;
  std::string rtu;
  std::string events;
  int baud = 19200;
  int unit = 1;
  double speedup = 1.0;
  int max_clients = sim::ServerOptions{}.max_clients;
  int partial_frame_timeout_ms =
      static_cast<int>(sim::ServerOptions{}.partial_frame_timeout.count());
  int idle_timeout_ms = static_cast<int>(sim::ServerOptions{}.idle_timeout.count());
};

int axis_index(const rig::YamlNode& n, const std::vector<drivers::AxisKind>& axes) {
  const auto a = drivers::axis_from_string(n.as_string());
  for (std::size_t i = 0; a && i < axes.size(); ++i)
    if (axes[i] == *a) return static_cast<int>(i);
  n.fail("an axis of the rig's stage");
}

sim::FaultPlan load_faults(const std::string& path, const std::vector<drivers::AxisKind>& axes) {
  const rig::YamlNode root = rig::YamlNode::load_file(path);
  root.expect_keys({"late_replies", "exceptions", "drop_connections", "alarm", "stall"});
  sim::FaultPlan f;
  if (auto n = root.find("late_replies")) {
    n->expect_keys({"delay_ms", "count"});
    f.late_reply_ms = static_cast<int>(n->get_int("delay_ms", 1000));
    f.late_reply_count = static_cast<int>(n->get_int("count", 1));
  }
  if (auto n = root.find("exceptions")) {
    n->expect_keys({"code", "count"});
    f.exception_code = static_cast<int>(n->get_int("code", 4));
    f.exception_count = static_cast<int>(n->get_int("count", 1));
    if (f.exception_code < 1 || f.exception_code > 11)
      n->at("code").fail("a Modbus exception code from 1 to 11");
  }
  if (auto n = root.find("drop_connections")) f.drop_connections = n->as_bool();
  if (auto n = root.find("alarm")) {
    n->expect_keys({"axis", "after_ms", "code"});
    f.alarm_axis = axis_index(n->at("axis"), axes);
    f.alarm_after_ms = static_cast<int>(n->get_int("after_ms", 0));
    f.alarm_code = static_cast<int>(n->get_int("code", 0x30));
  }
  if (auto n = root.find("stall")) {
    n->expect_keys({"axis"});
    f.stall_axis = axis_index(n->at("axis"), axes);
  }
  return f;
}

int serve(const ServeArgs& a) {
  const rig::RigDescription rig = rig::load_rig_file(a.rig);
  // A map name resolves against the fixtures folder the rig file lives in
  // (fixtures/rigs/x.yaml -> fixtures/stages/NAME.yaml).
  const std::string fixtures =
      std::filesystem::absolute(a.rig).parent_path().parent_path().string();
  const auto map = rig::load_register_map_file(rig::resolve_register_map_path(a.map, fixtures));
  if (static_cast<int>(rig.stage.axes.size()) > map.max_axes)
    throw rig::ConfigError(
        {a.map, 0, 0}, "axes.max", std::to_string(map.max_axes),
        "a map that serves the rig's " + std::to_string(rig.stage.axes.size()) + " axes");
  sim::ServerOptions options;
  if (a.rtu.empty()) {
    const auto colon = a.listen.rfind(':');
    const std::string port = colon == std::string::npos ? "" : a.listen.substr(colon + 1);
    int value = -1;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
    // Strict: digits only, all of them (no sign, no "1502junk", no spaces).
    const bool digits =
        !port.empty() && port.size() <= 5 &&
        std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (colon == std::string::npos || !digits || ec != std::errc{} ||
        end != port.data() + port.size() || a.listen.substr(0, colon) != "127.0.0.1" ||
        value > 65535)
      throw rig::ConfigError({"--listen", 0, 0}, "--listen", a.listen,
                             "127.0.0.1:PORT, PORT 0 to 65535 in digits only (the simulator "
                             "binds loopback only)");
    options.host = "127.0.0.1";
    options.port = value;
  } else {
    options.rtu_device = a.rtu;
    options.baud = a.baud;
  }
  options.first_unit = a.unit;
  options.max_clients = a.max_clients;
  options.partial_frame_timeout = std::chrono::milliseconds(a.partial_frame_timeout_ms);
  options.idle_timeout = std::chrono::milliseconds(a.idle_timeout_ms);
  // --events: one line per command received, flushed at once so that a test
  // can follow it while the server runs.
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> events(nullptr, &std::fclose);
  if (!a.events.empty()) {
    events.reset(std::fopen(a.events.c_str(), "w"));
    if (!events)
      throw rig::ConfigError({"--events", 0, 0}, "--events", a.events,
                             "a file that can be written");
    std::fprintf(events.get(),
                 "# t_ns kind value: t_ns on CLOCK_MONOTONIC when the request arrived; value = "
                 "axis (move, home, stop) or LEDs lit after the write (leds)\n");
    std::fflush(events.get());
    options.on_event = [f = events.get()](const sim::ServerEvent& e) {
      const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(e.at.time_since_epoch());
      std::fprintf(f, "%lld %s %d\n", static_cast<long long>(ns.count()), sim::to_string(e.kind),
                   e.kind == sim::ServerEvent::Kind::kLeds ? e.leds_on : e.axis);
      std::fflush(f);
    };
  }

  sim::ScaledRealClock clock(a.speedup);
  sim::SimWorld world(rig::sim_world_config(rig), clock);
  sim::SimWorldDevices devices(world);
  // Block the stop signals before the server thread starts, so that it
  // inherits the mask and only sigtimedwait() below sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  sim::ModbusSimServer server(map, devices, options);
  if (auto r = server.start(); !r) {
    std::cerr << "ypsrig: " << r.error().describe() << "\n";
    return kExitAborted;
  }
  if (!a.faults.empty()) server.inject(load_faults(a.faults, rig.stage.axes));
  if (a.rtu.empty())
    std::printf("ypsrig sim serve: listening on 127.0.0.1:%d (map %s, %zu axes, %zu LEDs)\n",
                server.port(), map.name.c_str(), rig.stage.axes.size(), rig.leds.leds.size());
  else
    std::printf("ypsrig sim serve: RTU on %s, unit %d (map %s, %zu axes, %zu LEDs)\n",
                a.rtu.c_str(), a.unit, map.name.c_str(), rig.stage.axes.size(),
                rig.leds.leds.size());
  std::fflush(stdout);
  for (;;) {
    timespec tick{0, 200'000'000};
    const int sig = sigtimedwait(&stop_signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) break;
  }
  server.stop();
  const sim::ServerStats st = server.stats();
  std::printf(
      "ypsrig sim serve: stopped after %llu requests (%llu connections; %llu refused at "
      "--max-clients, %llu closed by a timeout, %llu for a malformed frame)\n",
      static_cast<unsigned long long>(server.requests_served()),
      static_cast<unsigned long long>(st.accepted), static_cast<unsigned long long>(st.refused),
      static_cast<unsigned long long>(st.timed_out), static_cast<unsigned long long>(st.malformed));
  return kExitPass;
}

}  // namespace

void add_sim_command(CLI::App& app, int& exit_code) {
  auto* simc = app.add_subcommand("sim", "The simulated rig: a Modbus server in front of it");
  simc->require_subcommand(1);
  auto args = std::make_shared<ServeArgs>();
  auto* s = simc->add_subcommand(
      "serve",
      "Serve the rig's simulated stage (through a register map) and LEDs (coils) over Modbus; "
      "simulator-only registers give the truth and inject faults (listed below)");
  s->footer(
      "Simulator-only registers (never on real hardware; requests at 9000 and above are exempt "
      "from injected faults):\n"
      "  holding 9000, 9001  late replies: delay in ms for the next N requests\n"
      "  holding 9002, 9003  answer the next N requests with this exception code\n"
      "  holding 9004        write 1: drop every client connection after this reply\n"
      "  holding 9005-9007   alarm: axis + 1, after ms of the next move (0: at once), code\n"
      "  holding 9008        stall: axis + 1, the next move stops short\n"
      "  holding 9009        write 1: clear every pending fault (latched alarms stay)\n"
      "  input 9100 + 2i     truth: axis i's true position, float32 high word first (mm or deg)\n"
      "  input 9200-9213     truth: the sensor's true pose, 7 float32: x y z (mm), qw qx qy qz\n"
      "  coils 0..n-1        the rig's LEDs, in rig-file order\n"
      "--faults FILE: {late_replies: {delay_ms, count}, exceptions: {code, count}, "
      "drop_connections: true, alarm: {axis, after_ms, code}, stall: {axis}}");
  s->add_option("--rig", args->rig, "Rig file whose simulated world is served")->required();
  s->add_option("--listen", args->listen, "127.0.0.1:PORT (0 = any free port, printed)")
      ->capture_default_str();
  s->add_option("--map", args->map, "Register map: a name in the rig's fixtures/stages or a file")
      ->capture_default_str();
  s->add_option("--faults", args->faults, "YAML file of faults to inject at start");
  s->add_option("--rtu", args->rtu, "Serve Modbus RTU on this serial device or pty instead");
  s->add_option("--events", args->events,
                "Write every move/home/stop command and LED write received, with its "
                "CLOCK_MONOTONIC time, to this file (for timing tests)");
  s->add_option("--baud", args->baud, "RTU baud rate (8N1)")->capture_default_str();
  s->add_option("--unit", args->unit, "Unit id of axis 0 (and the RTU server's id)")
      ->capture_default_str();
  s->add_option("--speedup", args->speedup, "Simulated seconds per real second")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 100.0));
  s->add_option("--max-clients", args->max_clients,
                "TCP connections served at once; more are accepted and closed at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  s->add_option("--partial-frame-timeout-ms", args->partial_frame_timeout_ms,
                "A client that starts a request and does not finish it within this is closed")
      ->capture_default_str()
      ->check(CLI::Range(1, 3600000));
  s->add_option("--idle-timeout-ms", args->idle_timeout_ms,
                "A client silent for this long is closed (0 = never)")
      ->capture_default_str()
      ->check(CLI::Range(0, 86400000));
  s->callback([args, &exit_code] { exit_code = guarded([&] { return serve(*args); }); });
}

}  // namespace ypsrig::cli
