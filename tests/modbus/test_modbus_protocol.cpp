// Protocol-level tests: `ypsrig sim serve` as a separate process on a free
// loopback port, reached by the real Modbus drivers (the Stage and LedBank
// contract suites, for every shipped map) and by peers we did not write
// (mbpoll, a pymodbus server, RTU through a socat pty pair). A missing peer
// makes its test SKIP, never pass.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "../contract/led_bank_contract.hpp"
#include "../contract/stage_contract.hpp"
#include "sim_serve_process.hpp"
#include "ypsrig/drivers/modbus/modbus_led_bank.hpp"
#include "ypsrig/drivers/modbus/modbus_link.hpp"
#include "ypsrig/drivers/modbus/modbus_stage.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"

namespace mb = ypsrig::drivers::modbus;
using namespace std::chrono_literals;
using ypsrig::drivers::AxisKind;
using ypsrig::drivers::Nanoseconds;
using ypsrig::drivers::StagePose;

namespace {

using sim_serve::Child;
using sim_serve::control_link;
using sim_serve::have;
using sim_serve::kRig;
using sim_serve::kSource;
using sim_serve::kSpeedup;
using sim_serve::Serve;

// ---------------------------------------------------------------- contract harnesses

template <const char* Map>
class ServeStageHarness {
 public:
  ServeStageHarness()
      : serve_(Map), rig_(ypsrig::rig::load_rig_file(kRig)), control_(control_link(serve_.port)) {
    EXPECT_GT(serve_.port, 0) << "ypsrig sim serve did not start";
    const auto map = ypsrig::rig::load_register_map_file(
        ypsrig::rig::resolve_register_map_path(Map, kSource + "/fixtures"));
    mb::ModbusStageConfig c;
    c.map = map;
    c.link = mb::link_config_for(map, mb::TcpEndpoint{"127.0.0.1", serve_.port}, "stage");
    c.link.response_timeout = 200ms;  // below the injected 600 ms late reply
    c.axes = rig_.stage.axes;
    c.soft_limits = rig_.stage.soft_limits;
    c.name = std::string("modbus stage (") + Map + ")";
    stage_ = std::make_unique<mb::ModbusStage>(c, clock_);
    for (AxisKind a : c.axes) {
      // Quantisation of the map (0.01 mm or deg at worst) + the world's in-position window.
      constexpr double kMapCount = 0.01, kWindow = 0.003;
      tolerance_[ypsrig::drivers::index_of(a)] =
          ypsrig::drivers::is_prismatic(a) ? kMapCount + kWindow
                                           : (kMapCount + kWindow) * 3.14159265358979 / 180;
    }
  }
  ypsrig::drivers::Stage& stage() { return *stage_; }
  ypsrig::drivers::Clock& clock() { return clock_; }
  Nanoseconds move_timeout() const { return 10s; }
  double position_tolerance(AxisKind a) const { return tolerance_[ypsrig::drivers::index_of(a)]; }
  StagePose reachable_target() const {
    StagePose p;
    p[AxisKind::kX] = 60;
    p[AxisKind::kY] = -40;
    p[AxisKind::kZ] = 50;
    p[AxisKind::kYaw] = 0.5;
    return p;
  }
  bool inject_alarm(AxisKind a, std::uint32_t code) {
    return write(
        9005, {static_cast<std::uint16_t>(axis_index(a) + 1), 0, static_cast<std::uint16_t>(code)});
  }
  bool inject_stall(AxisKind a) {
    return write(9008, {static_cast<std::uint16_t>(axis_index(a) + 1)});
  }
  bool inject_timeout(bool on) { return on ? write(9000, {600, 60000}) : write(9009, {1}); }
  void clear_faults() { write(9009, {1}); }

 private:
  int axis_index(AxisKind a) const {
    for (std::size_t i = 0; i < rig_.stage.axes.size(); ++i)
      if (rig_.stage.axes[i] == a) return static_cast<int>(i);
    return -1;
  }
  bool write(int address, std::vector<std::uint16_t> words) {
    auto r = control_.write_registers(1, address, words);
    EXPECT_TRUE(r) << r.error().describe();
    return static_cast<bool>(r);
  }
  Serve serve_;
  ypsrig::rig::RigDescription rig_;
  mb::ModbusLink control_;
  ypsrig::drivers::SteadyClock clock_;
  std::unique_ptr<mb::ModbusStage> stage_;
  std::array<double, 6> tolerance_{};
};

constexpr char kSim[] = "sim";
constexpr char kAz[] = "oriental-az";
constexpr char kLeadshine[] = "leadshine-path";
constexpr char kMoons[] = "moons-opcode";

}  // namespace

namespace ypsrig::drivers::contract {
using ServedStages = ::testing::Types<ServeStageHarness<kSim>, ServeStageHarness<kAz>,
                                      ServeStageHarness<kLeadshine>, ServeStageHarness<kMoons>>;
INSTANTIATE_TYPED_TEST_SUITE_P(ModbusServe, StageContract, ServedStages);
}  // namespace ypsrig::drivers::contract

namespace {

class ServeLedHarness {
 public:
  ServeLedHarness()
      : serve_("sim"), rig_(ypsrig::rig::load_rig_file(kRig)), control_(control_link(serve_.port)) {
    EXPECT_GT(serve_.port, 0);
    mb::ModbusLedBankConfig c;
    c.link.endpoint = mb::TcpEndpoint{"127.0.0.1", serve_.port};
    c.link.response_timeout = 200ms;
    c.link.device = "leds";
    for (std::size_t i = 0; i < rig_.leds.leds.size(); ++i) {
      c.coils.push_back(static_cast<int>(i));
      c.names.push_back(rig_.leds.leds[i].name);
    }
    bank_ = std::make_unique<mb::ModbusLedBank>(c);
  }
  ypsrig::drivers::LedBank& leds() { return *bank_; }
  bool inject_timeout(bool on) {
    const std::vector<std::uint16_t> w =
        on ? std::vector<std::uint16_t>{600, 60000} : std::vector<std::uint16_t>{1};
    auto r = control_.write_registers(1, on ? 9000 : 9009, w);
    return static_cast<bool>(r);
  }

 private:
  Serve serve_;
  ypsrig::rig::RigDescription rig_;
  mb::ModbusLink control_;
  std::unique_ptr<mb::ModbusLedBank> bank_;
};

}  // namespace

namespace ypsrig::drivers::contract {
INSTANTIATE_TYPED_TEST_SUITE_P(ModbusServe, LedBankContract, ::testing::Types<ServeLedHarness>);
}  // namespace ypsrig::drivers::contract

namespace {

// Runs a command with a time bound; returns its stdout.
std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(("timeout 10 " + cmd + " 2>&1").c_str(), "r");
  if (!p) return out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return out;
}

int free_port() {
  Serve probe("sim");  // the kernel's choice, freed when the probe server stops
  return probe.port;
}

mb::ModbusStageConfig sim_stage_config(std::variant<mb::TcpEndpoint, mb::RtuEndpoint> endpoint,
                                       std::vector<AxisKind> axes) {
  const auto map = ypsrig::rig::load_register_map_file(kSource + "/fixtures/stages/sim.yaml");
  const auto rig = ypsrig::rig::load_rig_file(kRig);
  mb::ModbusStageConfig c;
  c.map = map;
  c.link = mb::link_config_for(map, std::move(endpoint), "stage");
  c.link.reconnect.attempts = 12;
  c.link.reconnect.first_backoff = 50ms;
  c.link.reconnect.max_backoff = 400ms;
  c.axes = std::move(axes);
  c.soft_limits = rig.stage.soft_limits;
  return c;
}

ypsrig::Result<ypsrig::drivers::StageStatus> home_and_move(mb::ModbusStage& stage,
                                                           ypsrig::drivers::Clock& clock,
                                                           const StagePose& target) {
  if (auto r = stage.configure(); !r) return ypsrig::fail(r.error());
  if (auto r = stage.activate(); !r) return ypsrig::fail(r.error());
  if (auto r = stage.home(); !r) return ypsrig::fail(r.error());
  if (auto r = ypsrig::drivers::wait_until_settled(stage, clock, 10s); !r) return r;
  if (auto r = stage.move_to(target); !r) return ypsrig::fail(r.error());
  return ypsrig::drivers::wait_until_settled(stage, clock, 10s);
}

TEST(SimServe, StopsCleanlyOnSigterm) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  EXPECT_EQ(s.child->stop(), 0) << "exit status after SIGTERM";
}

TEST(SimServe, ServesSeveralClientsAtOnce) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  std::vector<std::unique_ptr<mb::ModbusLink>> links;
  for (int i = 0; i < 4; ++i) {
    links.push_back(std::make_unique<mb::ModbusLink>(control_link(s.port)));
    ASSERT_TRUE(links.back()->connect());
  }
  for (int round = 0; round < 3; ++round) {
    for (std::size_t i = 0; i < links.size(); ++i) {
      const std::uint16_t v[1] = {static_cast<std::uint16_t>(100 * round + i)};
      ASSERT_TRUE(links[i]->write_registers(1, 800 + static_cast<int>(i), v));
    }
    for (std::size_t i = 0; i < links.size(); ++i) {
      auto r = links[(i + 1) % links.size()]->read_registers(mb::Table::kHoldingRegister, 1,
                                                             800 + static_cast<int>(i), 1);
      ASSERT_TRUE(r) << r.error().describe();
      EXPECT_EQ((*r)[0], 100 * round + i) << "one client sees another's write";
    }
  }
}

TEST(SimServe, FaultsFileInjectsExceptionReplies) {
  const std::string file = testing::TempDir() + "/ypsrig_faults.yaml";
  {
    FILE* f = std::fopen(file.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("exceptions: {code: 4, count: 2}\n", f);
    std::fclose(f);
  }
  Serve s("sim", 0, {"--faults", file});
  ASSERT_GT(s.port, 0);
  mb::ModbusLink link(control_link(s.port));
  for (int i = 0; i < 2; ++i) {
    auto r = link.read_registers(mb::Table::kInputRegister, 1, 0, 2);
    ASSERT_FALSE(r) << "request " << i;
    EXPECT_EQ(r.error().code, ypsrig::ErrorCode::kDevice) << r.error().describe();
  }
  EXPECT_TRUE(link.read_registers(mb::Table::kInputRegister, 1, 0, 2)) << "two faults only";
}

TEST(SimServe, TruthRegistersGiveTheSensorPose) {
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  mb::ModbusLink link(control_link(s.port));
  auto r = link.read_registers(mb::Table::kInputRegister, 1, 9200, 14);
  ASSERT_TRUE(r) << r.error().describe();
  const mb::WireFormat f{};
  const double z = mb::decode_f32(std::span<const std::uint16_t, 2>(r->data() + 4, 2), f);
  const double qw = mb::decode_f32(std::span<const std::uint16_t, 2>(r->data() + 6, 2), f);
  // sim.yaml: power-on z = 40 mm, true mount 85.4 mm up, base 0.6 mm up.
  constexpr double kStageAndMountTolMm = 1.0;
  EXPECT_NEAR(z, 40 + 85.4 + 0.6, kStageAndMountTolMm);
  EXPECT_GT(qw, 0.99) << "nearly level";
}

TEST(Interop, MbpollReadsAndWritesOurServer) {
  if (!have("mbpoll")) GTEST_SKIP() << "mbpoll is not installed";
  Serve s("sim");
  ASSERT_GT(s.port, 0);
  const std::string base = "mbpoll -m tcp -p " + std::to_string(s.port) + " -a 1 -0 -1 ";
  // mbpoll writes a coil (an LED) and a holding register; our link reads them.
  run(base + "-t 0 -r 3 127.0.0.1 1");
  run(base + "-t 4 -r 701 127.0.0.1 777");
  mb::ModbusLink link(control_link(s.port));
  auto coils = link.read_bits(mb::Table::kCoil, 1, 0, 5);
  ASSERT_TRUE(coils) << coils.error().describe();
  EXPECT_EQ(*coils, (std::vector<bool>{false, false, false, true, false}));
  auto reg = link.read_registers(mb::Table::kHoldingRegister, 1, 701, 1);
  ASSERT_TRUE(reg);
  EXPECT_EQ((*reg)[0], 777);
  // Our link writes; mbpoll reads (a 32-bit value, high word first: -B).
  const auto words = mb::encode_u32(123456789u, {});
  ASSERT_TRUE(link.write_registers(1, 710, words));
  const std::string out = run(base + "-t 4:int -B -r 710 127.0.0.1");
  EXPECT_NE(out.find("[710]: \t123456789"), std::string::npos) << out;
}

TEST(Interop, ModbusStageDrivesAPymodbusServer) {
  if (!std::filesystem::exists("/usr/bin/python3") ||
      run("/usr/bin/python3 -c 'import pymodbus.server'").find("Error") != std::string::npos)
    GTEST_SKIP() << "python3-pymodbus (with python3-serial, python3-serial-asyncio) is missing";
  const int port = free_port();
  ASSERT_GT(port, 0);
  Child py({"/usr/bin/python3", kSource + "/tests/modbus/pymodbus_sim_map_server.py",
            std::to_string(port)});
  ASSERT_NE(py.read_line(5000ms).find("pymodbus"), std::string::npos);
  ypsrig::drivers::SteadyClock clock;
  mb::ModbusStage stage(sim_stage_config(mb::TcpEndpoint{"127.0.0.1", port}, {AxisKind::kX}),
                        clock);
  StagePose target;
  target[AxisKind::kX] = 25.125;
  auto st = home_and_move(stage, clock, target);
  ASSERT_TRUE(st) << st.error().describe();
  constexpr double kOneCountMm = 0.001;  // the sim map's position resolution
  EXPECT_NEAR(st->actual[AxisKind::kX], 25.125, kOneCountMm);
}

TEST(Interop, RtuThroughASocatPtyPair) {
  if (!have("socat")) GTEST_SKIP() << "socat is not installed";
  const std::string dir = testing::TempDir() + "/ypsrig_rtu_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string a = dir + "/server", b = dir + "/client";
  Child pair({"socat", "pty,raw,echo=0,link=" + a, "pty,raw,echo=0,link=" + b});
  for (int i = 0; i < 100 && !(std::filesystem::exists(a) && std::filesystem::exists(b)); ++i)
    std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(std::filesystem::exists(a) && std::filesystem::exists(b)) << "socat made no ptys";
  Child server({YPSRIG_EXE, "sim", "serve", "--rig", kRig, "--map", "sim", "--rtu", a, "--baud",
                "38400", "--speedup", std::to_string(kSpeedup)});
  ASSERT_NE(server.read_line(5000ms).find("RTU on"), std::string::npos);
  ypsrig::drivers::SteadyClock clock;
  mb::RtuEndpoint rtu;
  rtu.device = b;
  rtu.baud = 38400;
  rtu.parity = 'N';
  const auto rig = ypsrig::rig::load_rig_file(kRig);
  mb::ModbusStage stage(sim_stage_config(rtu, rig.stage.axes), clock);
  StagePose target;
  target[AxisKind::kX] = 10;
  target[AxisKind::kYaw] = -0.2;
  auto st = home_and_move(stage, clock, target);
  ASSERT_TRUE(st) << st.error().describe();
  // One count of the sim map (0.01 mm); the yaw through degrees: 0.01 deg = 1.7e-4 rad.
  constexpr double kRtuMmTol = 0.01, kRtuRadTol = 1e-3;
  EXPECT_NEAR(st->actual[AxisKind::kX], 10, kRtuMmTol);
  EXPECT_NEAR(st->actual[AxisKind::kYaw], -0.2, kRtuRadTol);
  server.stop();
  pair.stop();
  std::filesystem::remove_all(dir);
}

TEST(SimServe, KilledAndRestartedMidMoveTheStageResumes) {
  auto s = std::make_unique<Serve>("sim");
  const int port = s->port;
  ASSERT_GT(port, 0);
  const auto rig = ypsrig::rig::load_rig_file(kRig);
  ypsrig::drivers::SteadyClock clock;
  mb::ModbusStage stage(sim_stage_config(mb::TcpEndpoint{"127.0.0.1", port}, rig.stage.axes),
                        clock);
  ASSERT_TRUE(stage.configure());
  ASSERT_TRUE(stage.activate());
  ASSERT_TRUE(stage.home());
  ASSERT_TRUE(ypsrig::drivers::wait_until_settled(stage, clock, 10s));
  StagePose target;
  target[AxisKind::kX] = 150;
  target[AxisKind::kZ] = 20;
  ASSERT_TRUE(stage.move_to(target));
  ASSERT_TRUE(stage.poll());
  s->child->kill_hard();                     // the drive dies mid-move...
  s = std::make_unique<Serve>("sim", port);  // ...and comes back on the same port
  ASSERT_EQ(s->port, port);
  const auto t0 = std::chrono::steady_clock::now();
  auto st = ypsrig::drivers::wait_until_settled(stage, clock, 15s);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 15s) << "bounded";
  ASSERT_TRUE(st) << "no resume: " << st.error().describe();
  constexpr double kCountTol = 0.01;  // mm: one count of the sim map
  EXPECT_NEAR(st->actual[AxisKind::kX], 150, kCountTol)
      << "the move was re-issued after reconnecting";
  EXPECT_GE(stage.link().stats().reconnects, 1u);
}

}  // namespace
