// ModbusLink / ModbusStage / ModbusLedBank against the simulator server in
// the same process, over 127.0.0.1 (a free port chosen by the kernel).
#include <gtest/gtest.h>
#include <modbus/modbus.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "../support/kinematic_devices.hpp"
#include "ypsrig/drivers/modbus/codec.hpp"
#include "ypsrig/drivers/modbus/modbus_led_bank.hpp"
#include "ypsrig/drivers/modbus/modbus_link.hpp"
#include "ypsrig/drivers/modbus/modbus_stage.hpp"
#include "ypsrig/drivers/sim/modbus_sim_server.hpp"
#include "ypsrig/rig/config/register_map_file.hpp"

namespace mb = ypsrig::drivers::modbus;
namespace sim = ypsrig::drivers::sim;
using namespace std::chrono_literals;
using ypsrig::ErrorCode;
using ypsrig::drivers::AxisKind;
using ypsrig::drivers::AxisRange;
using ypsrig::drivers::MotionState;
using ypsrig::drivers::StagePose;

namespace {

constexpr double kPi = 3.14159265358979323846;

mb::RegisterMap load_map(const std::string& name) {
  return ypsrig::rig::load_register_map_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/stages/" +
                                             name + ".yaml");
}

// A server on a free loopback port with its own simulated drives.
struct Server {
  explicit Server(const std::string& map_name, int port = 0)
      : map(load_map(map_name)), devices(2, 8) {
    sim::ServerOptions o;
    o.port = port;
    server = std::make_unique<sim::ModbusSimServer>(map, devices, o);
    auto r = server->start();
    EXPECT_TRUE(r) << r.error().describe();
  }
  int port() const { return server->port(); }
  mb::RegisterMap map;
  sim::KinematicDevices devices;
  std::unique_ptr<sim::ModbusSimServer> server;
};

mb::LinkConfig link_to(int port, std::chrono::milliseconds timeout = 200ms) {
  mb::LinkConfig c;
  c.endpoint = mb::TcpEndpoint{"127.0.0.1", port};
  c.response_timeout = timeout;
  c.byte_timeout = timeout;
  c.reconnect.attempts = 3;
  c.reconnect.first_backoff = 20ms;
  c.reconnect.max_backoff = 80ms;
  c.device = "test link";
  return c;
}

// Writes fault-control registers (simulator only, see modbus_sim_server.hpp).
void write_fault(mb::ModbusLink& link, int address, std::vector<std::uint16_t> words) {
  auto r = link.write_registers(1, address, words);
  ASSERT_TRUE(r) << r.error().describe();
}

// ---------------------------------------------------------------- codecs

TEST(CodecVsLibmodbus, OurWordsDecodeRightWithLibmodbusGetters) {
  // libmodbus' getters are right on 3.1.6 (its setters are not): they are
  // the independent reference for every word/byte order.
  for (float v : {1.0f, -2.5f, 123.456f, 1e-3f}) {
    auto w = mb::encode_f32(v, {mb::WordOrder::kHighFirst, mb::ByteOrder::kBig});
    EXPECT_EQ(modbus_get_float_abcd(w.data()), v);
    w = mb::encode_f32(v, {mb::WordOrder::kLowFirst, mb::ByteOrder::kBig});
    EXPECT_EQ(modbus_get_float_cdab(w.data()), v);
    w = mb::encode_f32(v, {mb::WordOrder::kHighFirst, mb::ByteOrder::kSwapped});
    EXPECT_EQ(modbus_get_float_badc(w.data()), v);
    w = mb::encode_f32(v, {mb::WordOrder::kLowFirst, mb::ByteOrder::kSwapped});
    EXPECT_EQ(modbus_get_float_dcba(w.data()), v);
  }
}

TEST(CodecVsLibmodbus, LibmodbusSetterPitfallIsDetectable) {
  // HARDWARE.md pitfall 5: on Debian's 3.1.6 the ABCD setter writes words its
  // own ABCD getter does not read back. Our codec does not depend on it; this
  // test records whether the installed build has the bug, and checks that our
  // words differ from the setter's exactly when the setter is wrong.
  uint16_t lib[2] = {0, 0};
  modbus_set_float_abcd(123.456f, lib);
  const bool setter_ok = modbus_get_float_abcd(lib) == 123.456f;
  const auto ours = mb::encode_f32(123.456f, {mb::WordOrder::kHighFirst, mb::ByteOrder::kBig});
  EXPECT_EQ(setter_ok, lib[0] == ours[0] && lib[1] == ours[1]);
  if (!setter_ok) std::printf("libmodbus float setter is byte-swapped on this build\n");
}

// ---------------------------------------------------------------- link

TEST(ModbusLink, WritesAndReadsRegistersAndBits) {
  Server s("sim");
  mb::ModbusLink link(link_to(s.port()));
  ASSERT_TRUE(link.connect());
  const std::vector<std::uint16_t> words = {1, 2, 3, 0xFFFF};
  ASSERT_TRUE(link.write_registers(1, 500, words));
  auto back = link.read_registers(mb::Table::kHoldingRegister, 1, 500, 4);
  ASSERT_TRUE(back) << back.error().describe();
  EXPECT_EQ(*back, words);
  ASSERT_TRUE(link.write_bits(1, 2, {true}));
  auto bits = link.read_bits(mb::Table::kCoil, 1, 0, 4);
  ASSERT_TRUE(bits);
  EXPECT_EQ(*bits, (std::vector<bool>{false, false, true, false}));
  EXPECT_TRUE(s.devices.led(2)) << "a coil is the LED";
}

TEST(ModbusLink, LongReadsAreSplitAtTheLimit) {
  Server s("sim");
  auto cfg = link_to(s.port());
  cfg.limits.max_read_registers = 10;
  mb::ModbusLink link(cfg);
  std::vector<std::uint16_t> words(35);
  for (std::size_t i = 0; i < words.size(); ++i) words[i] = static_cast<std::uint16_t>(i * 7);
  ASSERT_TRUE(link.write_registers(1, 1000, words));
  const auto before = link.stats().requests;
  auto back = link.read_registers(mb::Table::kHoldingRegister, 1, 1000, 35);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, words);
  EXPECT_EQ(link.stats().requests - before, 4u) << "35 registers in requests of 10";
}

TEST(ModbusLink, InterFrameDelayIsKeptBetweenRequests) {
  Server s("sim");
  auto cfg = link_to(s.port());
  cfg.limits.inter_frame_delay = 20ms;
  mb::ModbusLink link(cfg);
  ASSERT_TRUE(link.connect());
  ASSERT_TRUE(link.read_registers(mb::Table::kHoldingRegister, 1, 0, 1));
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(link.read_registers(mb::Table::kHoldingRegister, 1, 0, 1));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 5 * 20ms)
      << "5 requests, each 20 ms after the last";
}

// Writes 1..n to holding 600 through `control` and reads each back through
// `link`, sleeping `pause` after the first: every answer must be the fresh
// value, never a stale reply of an earlier request.
void expect_fresh_answers(mb::ModbusLink& control, mb::ModbusLink& link, std::uint16_t n,
                          std::chrono::milliseconds pause = 0ms) {
  for (std::uint16_t k = 1; k <= n; ++k) {
    const std::uint16_t v[1] = {k};
    ASSERT_TRUE(control.write_registers(1, 600, v));
    auto back = link.read_registers(mb::Table::kHoldingRegister, 1, 600, 1);
    ASSERT_TRUE(back) << "request " << k << " after the late reply: " << back.error().describe();
    EXPECT_EQ((*back)[0], k) << "a stale reply was taken for a fresh one";
    if (k == 1) std::this_thread::sleep_for(pause);
  }
}

TEST(ModbusLink, LateReplyTimesOutAndDoesNotDesyncLaterRequests) {
  Server s("sim");
  mb::ModbusLink control(link_to(s.port(), 2000ms));
  mb::LinkConfig no_retry = link_to(s.port(), 100ms);
  no_retry.retries = 0;  // the timeout itself is under test here
  mb::ModbusLink link(no_retry);
  ASSERT_TRUE(link.connect());
  write_fault(control, 9000, {250, 1});  // the next request is answered after 250 ms
  auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 600, 1);
  ASSERT_FALSE(r) << "a late reply was accepted";
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_TRUE(r.error().retryable);
  EXPECT_NE(r.error().where.find("fc03"), std::string::npos) << r.error().where;
  std::this_thread::sleep_for(200ms);  // the late reply lands in our socket now
  expect_fresh_answers(control, link, 20);
  EXPECT_EQ(link.stats().timeouts, 1u);
}

// Issue 13, item 18: one late reply must not end a run. At the shipped sim
// map's own response timeout (500 ms), a reply just over it and well over it
// is resynchronised and re-sent; the answer is the fresh one, never the stale
// one, and the recovered fault is reported for the run's log.
mb::LinkConfig sim_map_link(int port) {
  return mb::link_config_for(load_map("sim"), mb::TcpEndpoint{"127.0.0.1", port}, "stage");
}

class LateReplyAtTheRealTimeout : public ::testing::TestWithParam<int> {};

TEST_P(LateReplyAtTheRealTimeout, IsRetriedAndTheFreshAnswerTaken) {
  const int delay_ms = GetParam();
  Server s("sim");
  mb::ModbusLink control(link_to(s.port(), 5000ms));
  mb::ModbusLink link(sim_map_link(s.port()));
  ASSERT_EQ(link.config().response_timeout, 500ms) << "the shipped map's timeout changed";
  ASSERT_TRUE(link.connect());
  const std::uint16_t first[1] = {111};
  ASSERT_TRUE(control.write_registers(1, 600, first));
  write_fault(control, 9000, {static_cast<std::uint16_t>(delay_ms), 1});
  auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 600, 1);
  ASSERT_TRUE(r) << "a " << delay_ms
                 << " ms late reply ended the request: " << r.error().describe();
  EXPECT_EQ((*r)[0], 111);
  EXPECT_EQ(link.stats().timeouts, 1u);
  EXPECT_EQ(link.stats().recovered, 1u);
  EXPECT_EQ(link.stats().reconnects, 0u) << "a resynchronisation is not a lost connection";
  const auto notes = link.take_recovered();
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("no reply within 500 ms"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find("fc03"), std::string::npos) << notes[0];
  EXPECT_TRUE(link.take_recovered().empty()) << "taken once";
  // The stale reply arrives meanwhile (or would): never taken for a later answer.
  expect_fresh_answers(control, link, 10, std::chrono::milliseconds(delay_ms));
  EXPECT_EQ(link.stats().recovered, 1u);
}

// Just over the timeout (the 520-900 ms), and well over it.
INSTANTIATE_TEST_SUITE_P(Delays, LateReplyAtTheRealTimeout, ::testing::Values(520, 900, 3000));

TEST(ModbusLink, LateRepliesUnderLoadAreRecoveredAndNoneIsMisattributed) {
  Server s("sim");
  mb::ModbusLink control(link_to(s.port(), 5000ms));
  // A busy neighbour: its own connection, reads and writes as fast as it can.
  std::atomic<bool> done{false};
  std::atomic<int> neighbour_errors{0};
  std::atomic<std::uint64_t> neighbour_timeouts{0};
  std::thread busy([&] {
    mb::ModbusLink n(sim_map_link(s.port()));
    for (std::uint16_t k = 0; !done; ++k) {
      const std::uint16_t v[1] = {k};
      if (!n.write_registers(1, 700, v)) ++neighbour_errors;
      auto b = n.read_registers(mb::Table::kHoldingRegister, 1, 700, 1);
      if (!b || (*b)[0] != k) ++neighbour_errors;
    }
    neighbour_timeouts = n.stats().timeouts;
  });
  // One link shared by three threads (requests queue on its mutex), each
  // with its own register; three late replies land among their requests.
  mb::ModbusLink shared(sim_map_link(s.port()));
  write_fault(control, 9000, {700, 3});
  std::atomic<int> wrong{0}, failed{0};
  std::vector<std::thread> users;
  for (int t = 0; t < 3; ++t)
    users.emplace_back([&, t] {
      for (std::uint16_t k = 1; k <= 15; ++k) {
        const std::uint16_t v[1] = {static_cast<std::uint16_t>(1000 * t + k)};
        if (!shared.write_registers(1, 610 + t, v)) ++failed;
        auto b = shared.read_registers(mb::Table::kHoldingRegister, 1, 610 + t, 1);
        if (!b)
          ++failed;
        else if ((*b)[0] != v[0])
          ++wrong;
      }
    });
  for (auto& u : users) u.join();
  done = true;
  busy.join();
  EXPECT_EQ(failed.load(), 0) << "a late reply ended a request";
  EXPECT_EQ(wrong.load(), 0) << "an answer was taken for another request's";
  EXPECT_EQ(neighbour_errors.load(), 0);
  // Every late reply was met (by whichever client it hit) and recovered from.
  EXPECT_EQ(shared.stats().timeouts + neighbour_timeouts.load(), 3u);
  EXPECT_EQ(shared.take_recovered().size(), shared.stats().recovered);
}

TEST(ModbusLink, APersistentLateReplyStillEndsTheRequestInBoundedTime) {
  Server s("sim");
  mb::ModbusLink control(link_to(s.port(), 5000ms));
  mb::ModbusLink link(sim_map_link(s.port()));
  write_fault(control, 9000, {900, 1000});
  const auto t0 = std::chrono::steady_clock::now();
  auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 600, 1);
  const auto took = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout) << r.error().describe();
  EXPECT_NE(r.error().message.find("3 attempt(s)"), std::string::npos) << r.error().message;
  // 3 attempts x 500 ms, plus reconnects on loopback; a loaded machine adds some.
  constexpr auto kBound = 3 * 500ms + 1s;
  EXPECT_LT(took, kBound);
  EXPECT_TRUE(link.take_recovered().empty()) << "nothing was recovered";
  write_fault(control, 9009, {1});
}

TEST(ModbusLink, ExceptionReplyIsATypedDeviceErrorWithContext) {
  Server s("sim");
  mb::ModbusLink control(link_to(s.port()));
  mb::ModbusLink link(link_to(s.port()));
  write_fault(control, 9002, {MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS, 1});
  auto r = link.read_registers(mb::Table::kInputRegister, 7, 0x0123, 2);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDevice);
  EXPECT_FALSE(r.error().retryable);
  EXPECT_EQ(r.error().device, "test link");
  for (const char* part : {"unit 7", "fc04", "0x0123", "count 2", "127.0.0.1"})
    EXPECT_NE(r.error().where.find(part), std::string::npos) << part << " in " << r.error().where;
  EXPECT_NE(r.error().message.find("Illegal data address"), std::string::npos)
      << "libmodbus' message: " << r.error().message;
  EXPECT_TRUE(link.read_registers(mb::Table::kInputRegister, 7, 0x0123, 2)) << "one-shot fault";
}

TEST(ModbusLink, DroppedConnectionIsReopened) {
  Server s("sim");
  mb::ModbusLink link(link_to(s.port()));
  ASSERT_TRUE(link.connect());
  write_fault(link, 9004, {1});  // the server drops every client after this reply
  std::this_thread::sleep_for(100ms);
  auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 0, 2);
  ASSERT_TRUE(r) << r.error().describe();
  EXPECT_EQ(link.stats().reconnects, 1u);
}

TEST(ModbusLink, ReconnectToAServerThatIsGoneIsBounded) {
  int port = 0;
  mb::LinkConfig cfg;
  {
    Server s("sim");
    port = s.port();
    cfg = link_to(port);
  }
  mb::ModbusLink link(cfg);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = link.read_registers(mb::Table::kHoldingRegister, 1, 0, 1);
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDisconnected) << r.error().describe();
  EXPECT_NE(r.error().message.find("3 attempt"), std::string::npos) << r.error().message;
  // 3 attempts with 20 + 40 ms back-off; refused connects on loopback are instant.
  EXPECT_LT(elapsed, 1s);
}

// ---------------------------------------------------------------- stage

mb::ModbusStageConfig stage_config(const mb::RegisterMap& map, int port) {
  mb::ModbusStageConfig c;
  c.map = map;
  c.link = mb::link_config_for(map, mb::TcpEndpoint{"127.0.0.1", port}, "stage");
  c.link.reconnect.first_backoff = 20ms;
  c.link.reconnect.max_backoff = 200ms;
  c.link.reconnect.attempts = 8;
  c.axes = {AxisKind::kX, AxisKind::kYaw};
  c.soft_limits.range[AxisKind::kX] = AxisRange{-100, 100};
  c.soft_limits.range[AxisKind::kYaw] = AxisRange{-kPi, kPi};
  return c;
}

struct StageRig {
  explicit StageRig(const std::string& map_name) : server(map_name) {
    stage = std::make_unique<mb::ModbusStage>(stage_config(server.map, server.port()), clock);
  }
  void bring_up() {
    ASSERT_TRUE(stage->configure());
    ASSERT_TRUE(stage->activate());
    ASSERT_TRUE(stage->home());
    auto st = ypsrig::drivers::wait_until_settled(*stage, clock, 5s);
    ASSERT_TRUE(st) << st.error().describe();
  }
  ypsrig::drivers::SteadyClock clock;
  Server server;
  std::unique_ptr<mb::ModbusStage> stage;
};

class StageOnEveryMap : public ::testing::TestWithParam<const char*> {};

TEST_P(StageOnEveryMap, MovesToTargetInMmAndRad) {
  StageRig rig(GetParam());
  rig.bring_up();
  if (HasFatalFailure()) return;
  StagePose target;
  target[AxisKind::kX] = 12.5;
  target[AxisKind::kYaw] = 0.25;
  ASSERT_TRUE(rig.stage->move_to(target));
  auto st = ypsrig::drivers::wait_until_settled(*rig.stage, rig.clock, 5s);
  ASSERT_TRUE(st) << st.error().describe();
  // One count of the coarsest shipped map (0.01 mm / 0.01 deg).
  constexpr double kCountMm = 0.01, kCountRad = 0.01 * kPi / 180;
  EXPECT_NEAR(st->actual[AxisKind::kX], 12.5, kCountMm);
  EXPECT_NEAR(st->actual[AxisKind::kYaw], 0.25, kCountRad);
  constexpr double kCountDeg = 0.01;  // the same count, in the drive's degrees
  EXPECT_NEAR(rig.server.devices.axis(1).position, 0.25 * 180 / kPi, kCountDeg)
      << "the drive in deg";
}

TEST_P(StageOnEveryMap, MoveOutsideSoftLimitsIsRefusedBeforeAnythingIsWritten) {
  StageRig rig(GetParam());
  rig.bring_up();
  if (HasFatalFailure()) return;
  const auto served = rig.server.server->requests_served();
  StagePose target;
  target[AxisKind::kX] = 100.5;
  auto r = rig.stage->move_to(target);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << r.error().describe();
  EXPECT_EQ(rig.server.server->requests_served(), served) << "a refused move reached the drive";
}

TEST_P(StageOnEveryMap, AlarmMidMoveStopsWithItsCode) {
  StageRig rig(GetParam());
  rig.bring_up();
  if (HasFatalFailure()) return;
  rig.server.devices.arm_alarm(0, 60ms, 0x42);
  StagePose target;
  target[AxisKind::kX] = 60;
  ASSERT_TRUE(rig.stage->move_to(target));
  auto st = ypsrig::drivers::wait_until_settled(*rig.stage, rig.clock, 5s);
  ASSERT_FALSE(st) << "settled through an alarm";
  EXPECT_EQ(st.error().code, ErrorCode::kDevice) << st.error().describe();
  auto now = rig.stage->poll();
  ASSERT_TRUE(now);
  EXPECT_EQ(now->motion, MotionState::kAlarm);
  ASSERT_TRUE(now->alarm());
  EXPECT_EQ(now->alarm()->axis, AxisKind::kX);
  EXPECT_EQ(now->alarm()->code, 0x42u);
  EXPECT_LT(now->actual[AxisKind::kX], 59.0) << "stopped mid-move";
}

TEST_P(StageOnEveryMap, StallTimesOutAndSendsStop) {
  StageRig rig(GetParam());
  rig.bring_up();
  if (HasFatalFailure()) return;
  rig.server.devices.arm_stall(0);
  StagePose target;
  target[AxisKind::kX] = 20;
  ASSERT_TRUE(rig.stage->move_to(target));
  // The stage's own deadline (done_timeout + 2 x travel / speed) is longer than
  // a unit test should wait; poll until the wait gives up, then check the
  // stage's deadline path separately below by polling past a short wait.
  auto st = ypsrig::drivers::wait_until_settled(*rig.stage, rig.clock, 600ms);
  ASSERT_FALSE(st) << "a stalled axis settled";
  EXPECT_EQ(st.error().code, ErrorCode::kTimeout);
  EXPECT_TRUE(rig.server.devices.axis(0).moving) << "stall: the drive still says busy";
}

INSTANTIATE_TEST_SUITE_P(Maps, StageOnEveryMap,
                         ::testing::Values("sim", "oriental-az", "leadshine-path", "moons-opcode"));

// What a home step's "homing not needed" rests on: the next unit's process
// (a new driver on the same drives) sees the reference the drives kept when
// the map reads their homed bit; without one it cannot know, and homes.
class ReferenceAcrossDrivers : public ::testing::TestWithParam<std::pair<const char*, bool>> {};

TEST_P(ReferenceAcrossDrivers, AFreshDriverReportsHomedOnlyFromTheDrivesBit) {
  const auto [map_name, has_homed_bit] = GetParam();
  StageRig rig(map_name);
  rig.bring_up();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(rig.stage->poll()->homed()) << "the driver that homed knows";
  mb::ModbusStage next(stage_config(rig.server.map, rig.server.port()), rig.clock);
  ASSERT_TRUE(next.configure());
  ASSERT_TRUE(next.activate());
  auto st = next.poll();
  ASSERT_TRUE(st) << st.error().describe();
  EXPECT_EQ(st->homed(), has_homed_bit);
  ASSERT_TRUE(next.home_position());
  EXPECT_EQ((*next.home_position())[AxisKind::kX], 0.0) << "the config's home: 0 by default";
}

INSTANTIATE_TEST_SUITE_P(Maps, ReferenceAcrossDrivers,
                         ::testing::Values(std::pair{"sim", true}, std::pair{"leadshine-path", true},
                                           std::pair{"oriental-az", false},
                                           std::pair{"moons-opcode", false}));

TEST(ModbusStage, StallPastTheDeadlineSendsStopAndReportsTimeout) {
  auto map = load_map("sim");
  map.completion.done_timeout =
      400ms;  // short (homing takes 200 ms), so the test does not wait 20 s
  Server s("sim");
  ypsrig::drivers::SteadyClock clock;
  mb::ModbusStage stage(stage_config(map, s.port()), clock);
  ASSERT_TRUE(stage.configure());
  ASSERT_TRUE(stage.activate());
  ASSERT_TRUE(stage.home());
  ASSERT_TRUE(ypsrig::drivers::wait_until_settled(stage, clock, 5s));
  s.devices.arm_stall(0);
  StagePose target;
  target[AxisKind::kX] = 10;
  ASSERT_TRUE(stage.move_to(target));
  ypsrig::Result<ypsrig::drivers::StageStatus> st = stage.poll();
  const auto t0 = std::chrono::steady_clock::now();
  while (st && std::chrono::steady_clock::now() - t0 < 3s) {
    std::this_thread::sleep_for(10ms);
    st = stage.poll();
  }
  ASSERT_FALSE(st) << "no deadline";
  EXPECT_EQ(st.error().code, ErrorCode::kTimeout) << st.error().describe();
  EXPECT_NE(st.error().message.find("stop sent"), std::string::npos);
  EXPECT_FALSE(s.devices.axis(0).moving) << "the stop command reached the drive";
}

TEST(ModbusStage, FirstPollAfterTheTriggerReportsMotionThenSettlesAtTarget) {
  // Right after the trigger the stage is in its "await the busy edge" phase
  // and must report motion, not the idle state left from homing.
  StageRig rig("sim");
  rig.bring_up();
  if (HasFatalFailure()) return;
  StagePose target;
  target[AxisKind::kX] = 30;
  ASSERT_TRUE(rig.stage->move_to(target));
  auto first = rig.stage->poll();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->motion, MotionState::kMoving);
  auto st = ypsrig::drivers::wait_until_settled(*rig.stage, rig.clock, 5s);
  ASSERT_TRUE(st);
  constexpr double kCountTol = 0.01;  // mm: one count of the map
  EXPECT_NEAR(st->actual[AxisKind::kX], 30, kCountTol);
}

TEST(ModbusStage, ServerRestartMidMoveReconnectsAndResumes) {
  auto s = std::make_unique<Server>("sim");
  const int port = s->port();
  ypsrig::drivers::SteadyClock clock;
  mb::ModbusStage stage(stage_config(s->map, port), clock);
  ASSERT_TRUE(stage.configure());
  ASSERT_TRUE(stage.activate());
  ASSERT_TRUE(stage.home());
  ASSERT_TRUE(ypsrig::drivers::wait_until_settled(stage, clock, 5s));
  StagePose target;
  target[AxisKind::kX] = 50;
  ASSERT_TRUE(stage.move_to(target));
  std::this_thread::sleep_for(50ms);
  s.reset();  // the drive goes away mid-move...
  std::this_thread::sleep_for(100ms);
  s = std::make_unique<Server>("sim", port);  // ...and comes back, powered up afresh
  s->devices.home(0);
  s->devices.home(1);
  const auto t0 = std::chrono::steady_clock::now();
  auto st = ypsrig::drivers::wait_until_settled(stage, clock, 5s);
  ASSERT_TRUE(st) << st.error().describe();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  constexpr double kCountTol = 0.01;  // mm: one count of the map
  EXPECT_NEAR(st->actual[AxisKind::kX], 50, kCountTol)
      << "the move was re-issued after the reconnect";
  EXPECT_GE(stage.link().stats().reconnects, 1u);
}

TEST(ModbusStage, ServerGoneForGoodGivesACleanErrorNotAHang) {
  auto s = std::make_unique<Server>("sim");
  ypsrig::drivers::SteadyClock clock;
  mb::ModbusStage stage(stage_config(s->map, s->port()), clock);
  ASSERT_TRUE(stage.configure());
  s.reset();
  const auto t0 = std::chrono::steady_clock::now();
  auto st = stage.poll();
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kDisconnected) << st.error().describe();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
}

// ---------------------------------------------------------------- LEDs

TEST(ModbusLedBank, NonContiguousCoilsSwitchOneAtATime) {
  Server s("sim");
  mb::ModbusLedBankConfig c;
  c.link = link_to(s.port());
  c.coils = {5, 1, 3};
  c.names = {"L1", "L2", "L3"};
  mb::ModbusLedBank bank(c);
  ASSERT_TRUE(bank.configure());
  ASSERT_TRUE(bank.activate());
  ASSERT_TRUE(bank.set_only(1));
  EXPECT_TRUE(s.devices.led(1));
  EXPECT_FALSE(s.devices.led(5));
  auto st = bank.read_states();
  ASSERT_TRUE(st);
  EXPECT_EQ(*st, (std::vector<bool>{false, true, false}));
}

}  // namespace
