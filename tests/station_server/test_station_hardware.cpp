// `ypsrig station serve` as a process, on a rig whose stage and LEDs are
// Modbus devices served by `ypsrig sim serve` (a second process, real
// libmodbus on both sides of loopback): a unit started over HTTP, Stop
// pressed during a long move, and the safe state checked at the hardware
// side — the stop command reached the drive (sim serve's --events), every
// LED coil reads 0 and the axis reads not busy (libmodbus, as any peer
// would). The recipe station-ui's browser test follows (station-api.md).
#include <gtest/gtest.h>
#include <modbus.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "station_client.hpp"
#include "support/child_process.hpp"
#include "support/run_command.hpp"
#include "support/served_modbus_rig.hpp"

namespace ypsrig::station::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

const std::string kFixtures = std::string(YPSRIG_SOURCE_DIR) + "/fixtures";
constexpr int kLeds = ypsrig::testing::kServedLeds;
// The stage at standstill after Stop: 10x the drive's 0.1 s ramp-down, for a
// loaded machine.
constexpr auto kStandstillBound = 1s;

// Home, then a near pose and one at the end of a 280 mm travel (2.8 s at the
// simulated drive's speed): Stop comes during that move. The CCD is the
// in-process sim (it does not see the served world's LEDs), so the limit
// only counts.
constexpr const char* kProcedure = R"(procedure: station-stop
version: 1
setup:
  - {name: home, home: all}
main:
  - measure:
      name: sweep
      poses: {list: [[10, 0, 0, 0], [290, 0, 0, 5], [290, 10, 0, 5]]}
      limits:
        leds_seen: {min: 0}
teardown:
  - {name: lights-out, leds: off}
)";

std::string rig_text(int port) {
  return ypsrig::testing::served_modbus_rig_text("station-modbus", port);
}

// The first `re` group in the file, once it appears (0 after kPatience).
int wait_for_port(const fs::path& file, const std::regex& re) {
  return ypsrig::testing::wait_for_number(file, re, kPatience);
}

// How many `kind` lines (with `value`) sim serve's --events file has.
int count_events(const fs::path& file, const std::string& kind, int value) {
  std::ifstream in(file);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    long long t;
    std::string k;
    int v;
    if (line[0] != '#' && s >> t >> k >> v && k == kind && v == value) ++n;
  }
  return n;
}

TEST(StationHardware, StopMidMoveLeavesLedsOffAndTheStageStopped) {
  const fs::path dir =
      fs::temp_directory_path() / ("ypsrig-station-hw-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  ypsrig::testing::ChildProcess sim(
      {YPSRIG_EXE, "sim", "serve", "--rig", kFixtures + "/rigs/sim.yaml", "--map", "sim",
       "--listen", "127.0.0.1:0", "--events", (dir / "events").string()},
      dir / "sim.out");
  const int mb =
      wait_for_port(dir / "sim.out", std::regex("listening on 127\\.0\\.0\\.1:([0-9]+)"));
  ASSERT_GT(mb, 0) << ypsrig::testing::slurp(dir / "sim.out");
  std::ofstream(dir / "rig.yaml") << rig_text(mb);
  std::ofstream(dir / "procedure.yaml") << kProcedure;
  ypsrig::testing::ChildProcess station(
      {YPSRIG_EXE, "station", "serve", "--rig", (dir / "rig.yaml").string(), "--procedure",
       (dir / "procedure.yaml").string(), "--out", (dir / "out").string(), "--listen",
       "127.0.0.1:0", "--sim-speed", "0"},
      dir / "station.out");
  const int port =
      wait_for_port(dir / "station.out", std::regex("on http://127\\.0\\.0\\.1:([0-9]+)/"));
  ASSERT_GT(port, 0) << ypsrig::testing::slurp(dir / "station.out");
  const std::string host = "127.0.0.1:" + std::to_string(port);
  auto get_state = [&] {
    return send_request(
               static_cast<unsigned short>(port),
               "GET /api/state HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n")
        .json();
  };
  const json s0 = get_state();
  ASSERT_TRUE(s0.is_object()) << ypsrig::testing::slurp(dir / "station.out");
  for (const auto& d : s0["devices"]) EXPECT_EQ(d["state"], "up") << d.dump();
  auto post = [&](const std::string& path, const std::string& body) {
    return send_request(static_cast<unsigned short>(port),
                        "POST " + path + " HTTP/1.1\r\nHost: " + host +
                            "\r\nX-Ypsrig-Csrf: " + s0["csrf"].get<std::string>() +
                            "\r\nContent-Type: application/json\r\nContent-Length: " +
                            std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body);
  };
  ASSERT_EQ(post("/api/start", R"({"serial": "YPS-000001", "operator": "ana"})").status, 202);

  // The long move: the drive got the second x move (home and pose 1 came first).
  const auto end = Clock::now() + kPatience * 2;
  while (count_events(dir / "events", "move", 0) < 2 && Clock::now() < end)
    std::this_thread::sleep_for(2ms);
  ASSERT_GE(count_events(dir / "events", "move", 0), 2)
      << ypsrig::testing::slurp(dir / "station.out");
  std::this_thread::sleep_for(300ms);  // mid-way through the 2.8 s move
  const int stops_before = count_events(dir / "events", "stop", 0);
  ASSERT_EQ(post("/api/stop", "{}").status, 202);

  json s;
  const auto until = Clock::now() + kPatience * 2;
  while (Clock::now() < until) {
    s = get_state();
    if (s.is_object() && !s["verdict"].is_null()) break;
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_FALSE(s["verdict"].is_null()) << ypsrig::testing::slurp(dir / "station.out");
  EXPECT_EQ(s["verdict"]["outcome"], "ABORTED");
  EXPECT_EQ(s["run"]["steps"].back()["state"], "pass") << "teardown ran: " << s["run"].dump();

  // The hardware side.
  EXPECT_GT(count_events(dir / "events", "stop", 0), stops_before) << "no stop reached the drive";
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", mb);
  ASSERT_NE(ctx, nullptr);
  modbus_set_slave(ctx, 1);
  ASSERT_EQ(modbus_connect(ctx), 0) << modbus_strerror(errno);
  std::uint8_t coils[kLeds] = {};
  ASSERT_EQ(modbus_read_bits(ctx, 0, kLeds, coils), kLeds) << modbus_strerror(errno);
  for (int i = 0; i < kLeds; ++i) EXPECT_EQ(coils[i], 0) << "LED coil " << i << " is on";
  // The drive ramps down after the stop command (sim map: 200 mm/s at
  // 2000 mm/s^2, 0.1 s): it must read not busy within kStandstillBound.
  std::uint16_t status = 1;
  const auto t_read = Clock::now();
  while ((status & 1u) && Clock::now() - t_read < kStandstillBound) {
    ASSERT_EQ(modbus_read_input_registers(ctx, 2, 1, &status), 1) << modbus_strerror(errno);
    if (status & 1u) std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(status & 1u, 0u) << "axis x still busy (status " << status << ") "
                             << std::chrono::duration<double>(Clock::now() - t_read).count()
                             << " s after the verdict";
  modbus_close(ctx);
  modbus_free(ctx);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ypsrig::station::testing
