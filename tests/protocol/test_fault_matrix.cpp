// The fault matrix at protocol level (issue 9): the real Modbus drivers
// (libmodbus) against ModbusSimServer, the real UsbCcdArray (libusb) against
// the emulated board (umockdev), one shared SimWorld (protocol_rig.hpp). The
// run is tests/protocol/fault-matrix.yaml: home, four poses, lights off. Each
// row injects its fault MID-RUN, right after pose kFaultAfterPose of
// `accuracy` is committed, and checks
//   - the expected outcome (recovered and PASS, FAIL, or ERROR, with why);
//   - the safe state: every LED output off, the drive received a stop
//     command after the fault, the stage not moving;
//   - the record closed: the journal's run has its outcome and finish time,
//     no step left RUNNING;
//   - every pose measured before the fault still in the journal.
//
// clang-format off
// Row                      Expected  Injected after pose 2, and why that outcome
// NoFault                  PASS      nothing: the control row
// ModbusTimeout            ERROR     the server answers the next 4 requests 500 ms late (timeout
//                                    200 ms): the link re-sends twice, then kTimeout ends the
//                                    step; the drive still gets the stop once it answers
// ModbusLateReply          PASS      one reply 250 ms late: the link resynchronises (a fresh
//                                    connection) and re-sends the request
// ModbusDroppedConnection  PASS      the server drops every TCP connection: bounded reconnect,
//                                    a move in progress is re-issued once
// ModbusExceptionReply     ERROR     one exception reply (4, server device failure): the drive
//                                    refused a request; nothing is guessed around it
// StageAlarm               ERROR     drive alarm 0x30 on x, 30 ms into the next move: the
//                                    drive's verdict; the stage is stopped
// StageStall               ERROR     x stalls on the next move, the drive raises 0x10
//                                    (excessive deviation) after 300 ms; the stage is stopped
// UsbTimeout               ERROR     the board stops sending frames: a capture is retried once,
//                                    then kTimeout ends the step
// UsbOneFrameLost          PASS      the next frame is never sent: the capture is retried once
//                                    (PathOptions::capture_retries)
// UsbStall                 PASS      the frame endpoint STALLs once: the driver clears the halt
// UsbDisconnect            ERROR     the board disconnects: not retryable
// UsbBadCrc                PASS      the next frame has a wrong CRC: discarded (never a line
//                                    from it), a fresh exposure taken
// UsbShortFrame            PASS      the next frame is cut after 5000 bytes: as a bad CRC
// DeadLed                  FAIL      the centre LED stops emitting: its readings are flagged,
//                                    leds_seen < 9; the other LEDs are still measured right
// Saturation               FAIL      exposures 12 x too long, the line images clip: every
//                                    reading flagged saturated, no pose solved from them
// StrayLight               PASS      a broad hump of stray light on unit 0 (below saturation):
//                                    it is in the dark set too and subtracted
// Reflection               FAIL      a mirror ghost of the centre LED (two peaks): its readings
//                                    are flagged "multiple", leds_seen < 9; never the ghost's
//                                    position taken for the LED
// clang-format on
// procedures/README.md, "Faults", has the same table for operators.
//
// Fixes this matrix showed were needed (each row fails without its fix):
//   ModbusLateReply - ModbusLink resynchronises and re-sends a timed-out
//                     request (before: one late reply ended the run with ERROR);
//   UsbOneFrameLost - HardwareExecutor retries a retryable capture error once
//                     (before: one lost frame ended the run with ERROR);
//   UsbTimeout, UsbDisconnect - HardwareExecutor::safe_state() sends the stop
//                     whatever the stage's status says (before: an idle stage
//                     got no stop from the engine, only from the shutdown).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <set>
#include <thread>

#include "protocol_rig.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::protocol {
namespace {

namespace engine = rig::engine;
namespace journal = rig::journal;
using journal::Outcome;

constexpr std::int64_t kFaultAfterPose = 2;  // poses 0 and 1 are measured before the fault
// An alarm or a stall armed in the drive strikes the next move COMMANDED after
// it. When pose kFaultAfterPose - 1 is committed, the move to pose
// kFaultAfterPose is already under way (it overlaps the solve and the
// commit), so the fault strikes the move after: one pose more is measured.
constexpr std::int64_t kArmedStageFaultPoses = kFaultAfterPose + 1;
constexpr std::int64_t kPoses = 4;           // of fault-matrix.yaml's accuracy step
constexpr std::size_t kLeds = 9;             // the 3 x 3 centre of the ceiling
constexpr double kCentreRadiusMm = 720;      // keeps those nine (corners at ~707 mm)
// Time for the safe state to show at the drive after the run returned (the
// server may still be working off delayed requests of the timeout row).
constexpr auto kSettle = 3000ms;

struct RunOutcome {
  engine::RunReport report;
  journal::RunId id = 0;
  bool injected = false;
  std::uint64_t stops_at_fault = 0;   // stop commands the drive had when the fault came
  std::uint64_t stops_after_run = 0;  // ... when Sequencer::run returned (before shutdown)
};

class FaultMatrix : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rig_ = std::make_unique<rig::RigDescription>(
        rig::load_rig_file(kSourceDir + "/fixtures/rigs/sim.yaml"));
    auto parsed =
        rig::procedure::parse_procedure_file(kSourceDir + "/tests/protocol/fault-matrix.yaml");
    ASSERT_TRUE(parsed.errors.empty()) << parsed.errors.front().what();
    procedure_ = std::make_unique<rig::procedure::Procedure>(parsed.procedure);
  }
  static void TearDownTestSuite() {
    procedure_.reset();
    rig_.reset();
  }

  void SetUp() override {
    sims_ = std::make_unique<Simulators>(protocol_world(*rig_, kCentreRadiusMm));
    ASSERT_EQ(sims_->world.led_count(), kLeds);
    auto s = sims_->start();
    ASSERT_TRUE(s) << s.error().describe();
    stage_ = std::make_unique<mb::ModbusStage>(stage_config(*rig_, sims_->port()), sims_->clock);
    leds_ = std::make_unique<mb::ModbusLedBank>(led_config(kLeds, sims_->port()));
    drivers::UsbCcdArrayOptions ccd;
    ccd.geometry = rig_->sensor.ccd;
    ccd_ = std::make_unique<drivers::UsbCcdArray>(ccd, sims_->clock);
    dir_ = std::filesystem::temp_directory_path() /
           ("ypsrig-faults-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    auto j =
        journal::Journal::open((dir_ / "journal.db").string(), journal::Durability::kProcessCrash);
    ASSERT_TRUE(j) << j.error().describe();
    journal_ = std::make_unique<journal::Journal>(std::move(*j));
  }

  void TearDown() override {
    // Drivers before the bus and the server (libusb handles before umockdev).
    ccd_.reset();
    leds_.reset();
    stage_.reset();
    journal_.reset();
    sims_.reset();
    std::filesystem::remove_all(dir_);
  }

  // The run as a RunSession does it (session/run_session.cpp): bring up, begin the run,
  // sequence, finish the run, deactivate the devices. The rig model is the
  // simulated truth (sensor as built, true mount and base), so the accuracy
  // limits are tight and a wrong reading cannot hide in calibration error.
  RunOutcome run(const std::function<void()>& inject) {
    RunOutcome out;
    // No motion model: a fault lands on the same pose every time.
    engine::RigModel model = truth_model(*rig_, sims_->world.config());
    engine::PathOptions path;
    path.settle_timeout = 5s;
    path.home_timeout = 10s;
    path.capture_timeout = 300ms;
    engine::HardwareExecutor exec({*stage_, *leds_, *ccd_, sims_->clock}, model, path);
    auto up = exec.bring_up();
    EXPECT_TRUE(up) << up.error().describe();
    if (!up) return out;
    journal::RunIdentity id;
    id.procedure_name = procedure_->name;
    id.procedure_version = procedure_->version;
    id.serial = "FAULT-MATRIX";
    auto run_id = journal_->begin_run(id);
    EXPECT_TRUE(run_id) << run_id.error().describe();
    if (!run_id) return out;
    out.id = *run_id;
    engine::RunControl control;
    engine::Sequencer seq(*procedure_, exec, sims_->clock, control, journal_.get(), out.id);
    engine::SequencerOptions opt;
    opt.on_pose = [&](const std::string& step, std::int64_t done, std::int64_t) {
      if (step != "accuracy" || done != kFaultAfterPose || out.injected) return;
      out.injected = true;
      out.stops_at_fault = sims_->devices.stops();
      inject();
    };
    out.report = seq.run(opt);
    out.stops_after_run = sims_->devices.stops();
    EXPECT_TRUE(journal_->finish_run(out.id, out.report.outcome, out.report.message));
    for (drivers::Device* d :
         {static_cast<drivers::Device*>(ccd_.get()), static_cast<drivers::Device*>(leds_.get()),
          static_cast<drivers::Device*>(stage_.get())})
      if (d->state() == drivers::LifecycleState::kActive) (void)d->deactivate();
    return out;
  }

  // Outcome, safe state, record closed, poses kept: the four checks of a row.
  void expect_row(const RunOutcome& r, Outcome expected, std::int64_t poses_expected) {
    EXPECT_TRUE(r.injected) << "the fault was never injected (the run ended before pose "
                            << kFaultAfterPose << ")";
    EXPECT_EQ(r.report.outcome, expected)
        << "got " << to_string(r.report.outcome) << ": " << r.report.message;
    EXPECT_TRUE(r.report.teardown_ran);
    // Safe state, seen at the simulated drive and LED module.
    EXPECT_TRUE(eventually(
        [&] {
          const auto s = sims_->world.led_states();
          return std::none_of(s.begin(), s.end(), [](bool on) { return on; });
        },
        kSettle))
        << "an LED output is still on";
    EXPECT_GT(sims_->devices.stops(), r.stops_at_fault)
        << "the drive received no stop command after the fault";
    EXPECT_TRUE(eventually(
        [&] {
          const auto st = sims_->world.stage_status();
          return std::none_of(st.axes.begin(), st.axes.end(),
                              [](const drivers::AxisStatus& a) { return a.moving; });
        },
        kSettle))
        << "the stage is still moving";
    // The record is closed.
    auto summary = journal_->run(r.id);
    ASSERT_TRUE(summary) << summary.error().describe();
    EXPECT_EQ(summary->outcome, expected);
    EXPECT_FALSE(summary->finished_utc.empty()) << "the run has no finish time";
    auto steps = journal_->steps(r.id);
    ASSERT_TRUE(steps);
    for (const auto& st : *steps) {
      EXPECT_NE(st.outcome, Outcome::kRunning) << "step " << st.step << " left RUNNING";
      EXPECT_GT(st.finished_ns, 0) << "step " << st.step << " has no finish time";
    }
    // Every pose measured before the fault (and, when recovered, after it) is
    // in the journal with every unit's reading of every LED.
    auto poses = journal_->poses(r.id, "accuracy", 1);
    ASSERT_TRUE(poses) << poses.error().describe();
    EXPECT_EQ(static_cast<std::int64_t>(poses->size()), poses_expected);
    for (std::size_t i = 0; i < poses->size(); ++i) {
      EXPECT_EQ((*poses)[i].index, static_cast<std::int64_t>(i));
      EXPECT_EQ((*poses)[i].observations.size(), kLeds * 3) << "pose " << i;
    }
    for (std::size_t i = 0; i < std::min<std::size_t>(poses->size(), kFaultAfterPose); ++i)
      for (const auto& o : (*poses)[i].observations)
        EXPECT_EQ(o.status, "ok") << "pose " << i << " LED " << o.led << " unit " << o.unit
                                  << " (before the fault)";
  }

  // For rows that end the run: the stop came from the engine's own safe state
  // (before the shutdown that `ypsrig run` does after the sequencer).
  static void expect_engine_stopped(const RunOutcome& r) {
    EXPECT_GT(r.stops_after_run, r.stops_at_fault)
        << "Sequencer::run returned without a stop command sent to the drive";
  }

  const engine::MeasurementResult* measurement(const RunOutcome& r, const std::string& name) {
    for (const auto& s : r.report.steps)
      for (const auto& m : s.measurements)
        if (m.spec.name == name) return &m;
    return nullptr;
  }

  // Observations of poses after the fault, of `led` (every LED if < 0).
  std::vector<journal::Observation> after_fault(journal::RunId run, int led = -1) {
    std::vector<journal::Observation> out;
    auto poses = journal_->poses(run, "accuracy", 1);
    if (!poses) return out;
    for (const auto& p : *poses)
      if (p.index >= kFaultAfterPose)
        for (const auto& o : p.observations)
          if (led < 0 || o.led == led) out.push_back(o);
    return out;
  }

  int centre_led() const {
    const auto& leds = sims_->world.config().leds;
    int best = 0;
    for (std::size_t i = 1; i < leds.size(); ++i)
      if (leds[i].position_world_mm.head<2>().norm() <
          leds[static_cast<std::size_t>(best)].position_world_mm.head<2>().norm())
        best = static_cast<int>(i);
    return best;
  }

  static std::unique_ptr<rig::RigDescription> rig_;
  static std::unique_ptr<rig::procedure::Procedure> procedure_;
  std::unique_ptr<Simulators> sims_;
  std::unique_ptr<mb::ModbusStage> stage_;
  std::unique_ptr<mb::ModbusLedBank> leds_;
  std::unique_ptr<drivers::UsbCcdArray> ccd_;
  std::unique_ptr<journal::Journal> journal_;
  std::filesystem::path dir_;
};

std::unique_ptr<rig::RigDescription> FaultMatrix::rig_;
std::unique_ptr<rig::procedure::Procedure> FaultMatrix::procedure_;

// The control row: without a fault the run passes (so every FAIL / ERROR
// below is the fault's doing).
TEST_F(FaultMatrix, NoFault) {
  const auto r = run([] {});
  expect_row(r, Outcome::kPass, kPoses);
  for (const auto& s : r.report.steps)
    for (const auto& m : s.measurements) {
      std::printf("  %s.%s = %g %s\n", s.step.c_str(), m.spec.name.c_str(), m.value,
                  m.spec.unit.c_str());
      RecordProperty(s.step + "." + m.spec.name, std::to_string(m.value));
    }
}

// ---- Modbus (stage and LED module) ----

TEST_F(FaultMatrix, ModbusTimeout) {
  const auto r = run([&] {
    sim::FaultPlan f;
    f.late_reply_ms = 500;
    f.late_reply_count = 4;
    sims_->server.inject(f);
  });
  expect_row(r, Outcome::kError, kFaultAfterPose);
  EXPECT_NE(r.report.message.find("no reply within"), std::string::npos) << r.report.message;
}

TEST_F(FaultMatrix, ModbusLateReply) {
  const auto r = run([&] {
    sim::FaultPlan f;
    // Later than the 200 ms response timeout, and early enough to land
    // during the retry's own 200 ms (the link then flushes it and asks again).
    f.late_reply_ms = 250;
    f.late_reply_count = 1;
    sims_->server.inject(f);
  });
  expect_row(r, Outcome::kPass, kPoses);
  EXPECT_EQ(stage_->link().stats().timeouts, 1u) << "the late reply was not seen";
}

// Issue 13, item 18: at the shipped sim map's own response timeout (500 ms)
// one reply just over it (520, 900 ms: before, `reply does not match the
// request` ended the run) or well over it (3 s), while a busy neighbour
// client keeps the server loaded: the run passes, and the recovered fault is
// a WARNING in the run's log.
class ModbusLateReplyAtTheMapsTimeout : public FaultMatrix,
                                        public ::testing::WithParamInterface<int> {};

TEST_P(ModbusLateReplyAtTheMapsTimeout, RunPassesAndTheRecoveredFaultIsLogged) {
  auto stage = stage_config(*rig_, sims_->port());
  stage.link.response_timeout = stage.map.transport.response_timeout;
  ASSERT_EQ(stage.link.response_timeout, 500ms) << "the shipped map's timeout changed";
  stage_ = std::make_unique<mb::ModbusStage>(stage, sims_->clock);
  auto leds = led_config(kLeds, sims_->port());
  leds.link.response_timeout = stage.link.response_timeout;
  leds_ = std::make_unique<mb::ModbusLedBank>(leds);
  // The neighbour reads the truth registers (exempt from faults), so the late
  // reply is always the run's.
  std::atomic<bool> done{false};
  std::thread neighbour([&] {
    mb::ModbusLink n(stage.link);
    while (!done) (void)n.read_registers(mb::Table::kInputRegister, 1, 9100, 8);
  });
  const auto r = run([&] {
    sim::FaultPlan f;
    f.late_reply_ms = GetParam();
    f.late_reply_count = 1;
    sims_->server.inject(f);
  });
  done = true;
  neighbour.join();
  expect_row(r, Outcome::kPass, kPoses);
  const auto link_stats = stage_->link().stats();
  EXPECT_EQ(link_stats.timeouts + leds_->link().stats().timeouts, 1u)
      << "the late reply was not seen";
  auto logs = journal_->logs(r.id);
  ASSERT_TRUE(logs) << logs.error().describe();
  const auto recovered = std::count_if(logs->begin(), logs->end(), [](const journal::LogRecord& l) {
    return l.level == journal::LogLevel::kWarning &&
           l.message.find("recovered fault") != std::string::npos &&
           l.message.find("no reply within 500 ms") != std::string::npos;
  });
  EXPECT_EQ(recovered, 1) << "the recovered fault is not in the run's log";
}

INSTANTIATE_TEST_SUITE_P(Delays, ModbusLateReplyAtTheMapsTimeout,
                         ::testing::Values(520, 900, 3000));

TEST_F(FaultMatrix, ModbusDroppedConnection) {
  const auto r = run([&] {
    sim::FaultPlan f;
    f.drop_connections = true;
    sims_->server.inject(f);
  });
  expect_row(r, Outcome::kPass, kPoses);
  EXPECT_GE(stage_->link().stats().reconnects, 1u) << "the connection was not dropped";
}

TEST_F(FaultMatrix, ModbusExceptionReply) {
  const auto r = run([&] {
    sim::FaultPlan f;
    f.exception_code = 4;  // server device failure
    f.exception_count = 1;
    sims_->server.inject(f);
  });
  expect_row(r, Outcome::kError, kFaultAfterPose);
  expect_engine_stopped(r);
  EXPECT_NE(r.report.message.find("exception"), std::string::npos) << r.report.message;
}

TEST_F(FaultMatrix, StageAlarm) {
  const auto r = run([&] {
    sim::FaultPlan f;
    f.alarm_axis = 0;  // x
    f.alarm_after_ms = 30;
    f.alarm_code = 0x30;
    sims_->server.inject(f);
  });
  expect_row(r, Outcome::kError, kArmedStageFaultPoses);
  expect_engine_stopped(r);
  EXPECT_NE(r.report.message.find("0x30"), std::string::npos) << r.report.message;
}

TEST_F(FaultMatrix, StageStall) {
  const auto r = run([&] {
    sim::FaultPlan f;
    f.stall_axis = 0;  // x
    sims_->server.inject(f);
  });
  expect_row(r, Outcome::kError, kArmedStageFaultPoses);
  expect_engine_stopped(r);
  EXPECT_NE(r.report.message.find("0x10"), std::string::npos)
      << "the drive's stall alarm: " << r.report.message;
}

// ---- USB capture board ----

TEST_F(FaultMatrix, UsbTimeout) {
  const auto r = run([&] { sims_->board.set_unresponsive(true); });
  expect_row(r, Outcome::kError, kFaultAfterPose);
  expect_engine_stopped(r);
  EXPECT_EQ(ccd_->stats().timeouts, 2u) << "one capture and its retry";
}

TEST_F(FaultMatrix, UsbOneFrameLost) {
  const auto r = run([&] { sims_->board.withhold_next_frame(); });
  expect_row(r, Outcome::kPass, kPoses);
  EXPECT_EQ(ccd_->stats().timeouts, 1u) << "the withheld frame was not noticed";
}

TEST_F(FaultMatrix, UsbStall) {
  const auto r = run([&] { sims_->board.stall_next_read(); });
  expect_row(r, Outcome::kPass, kPoses);
  EXPECT_EQ(ccd_->stats().stalls_cleared, 1u);
}

TEST_F(FaultMatrix, UsbDisconnect) {
  const auto r = run([&] { sims_->board.disconnect_after(0); });
  expect_row(r, Outcome::kError, kFaultAfterPose);
  expect_engine_stopped(r);
  EXPECT_NE(r.report.message.find("disconnect"), std::string::npos) << r.report.message;
}

TEST_F(FaultMatrix, UsbBadCrc) {
  const auto r = run([&] { sims_->board.corrupt_next_crc(1); });
  expect_row(r, Outcome::kPass, kPoses);
  EXPECT_EQ(ccd_->stats().crc_errors, 1u);
  EXPECT_EQ(ccd_->stats().frames_discarded, 1u);
}

TEST_F(FaultMatrix, UsbShortFrame) {
  const auto r = run([&] { sims_->board.truncate_next_frame(5000); });
  expect_row(r, Outcome::kPass, kPoses);
  EXPECT_EQ(ccd_->stats().short_frames, 1u);
}

// ---- optics ----

TEST_F(FaultMatrix, DeadLed) {
  const int led = centre_led();
  const auto r = run([&] {
    sims_->world.set_led_fault(static_cast<std::size_t>(led), {sim::LedFaultKind::kDead});
  });
  expect_row(r, Outcome::kFail, kPoses);
  const auto* seen = measurement(r, "leds_seen");
  ASSERT_NE(seen, nullptr);
  EXPECT_FALSE(seen->verdict.pass);
  EXPECT_EQ(seen->value, double(kLeds - 1));
  const auto obs = after_fault(r.id, led);
  ASSERT_EQ(obs.size(), 2 * 3u) << "two poses after the fault, three units";
  for (const auto& o : obs) {
    std::printf("  dead LED, unit %d: %s\n", o.unit, o.status.c_str());
    EXPECT_NE(o.status, "ok") << "a dead LED was read on unit " << o.unit;
    EXPECT_TRUE(std::isnan(o.u_px));
  }
  const auto* pe = measurement(r, "point_error_mm");
  ASSERT_NE(pe, nullptr);
  EXPECT_TRUE(pe->verdict.pass) << "the other LEDs are still measured right: " << pe->value;
}

TEST_F(FaultMatrix, Saturation) {
  // Exposures 12 x longer than the LEDs are set up for (a station with the
  // wrong integration time, or LEDs far brighter than specified): the line
  // images clip at full well while the dark lines stay in range.
  const auto r = run([&] {
    auto s = ccd_->set_integration_time(std::chrono::milliseconds(60));
    ASSERT_TRUE(s) << s.error().describe();
  });
  expect_row(r, Outcome::kFail, kPoses);
  std::set<std::string> statuses;
  for (const auto& o : after_fault(r.id)) {
    statuses.insert(o.status);
    EXPECT_TRUE(std::isnan(o.u_px)) << "a reading from a saturated line (" << o.status << ")";
  }
  for (const auto& st : statuses) std::printf("  after the fault: %s\n", st.c_str());
  EXPECT_TRUE(statuses.count("saturated")) << "no reading flagged saturated";
  const auto* valid = measurement(r, "valid_poses");
  ASSERT_NE(valid, nullptr);
  EXPECT_EQ(valid->value, double(kFaultAfterPose)) << "a pose solved from saturated lines";
}

TEST_F(FaultMatrix, StrayLight) {
  const auto r = run([&] { sims_->world.add_stray_light(sim::StrayLight{0, 1824, 400, 1e5}); });
  expect_row(r, Outcome::kPass, kPoses);
  for (const auto& o : after_fault(r.id)) EXPECT_EQ(o.status, "ok") << "unit " << o.unit;
}

TEST_F(FaultMatrix, Reflection) {
  const int led = centre_led();
  const auto r = run([&] {
    sim::MirrorReflection m;
    m.led = static_cast<std::size_t>(led);
    // A vertical mirror at 45 deg through (150, 150): the ghost is at (300,
    // 300), displaced along every unit's measuring direction.
    m.plane_point_world_mm = solver::Vec3(150, 150, 0);
    m.plane_normal_world = solver::Vec3(1, 1, 0).normalized();
    m.relative_intensity = 0.6;
    sims_->world.add_reflection(m);
  });
  expect_row(r, Outcome::kFail, kPoses);
  const auto obs = after_fault(r.id, led);
  ASSERT_FALSE(obs.empty());
  for (const auto& o : obs) {
    EXPECT_EQ(o.status, "multiple") << "unit " << o.unit << ": two peaks not flagged";
    EXPECT_TRUE(std::isnan(o.u_px));
  }
  const auto* pe = measurement(r, "point_error_mm");
  ASSERT_NE(pe, nullptr);
  EXPECT_TRUE(pe->verdict.pass) << "the ghost's position was taken for the LED: " << pe->value;
}

}  // namespace
}  // namespace ypsrig::protocol
