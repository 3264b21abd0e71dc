// The measurement path on the simulated rig (real sim devices, real peak
// finder, reconstruction and pose solver), through the sequencer and into
// the journal.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include "../drivers/sim_test_world.hpp"
#include "sim_rig.hpp"
#include "ypsrig/drivers/sim/sim_devices.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::engine {
namespace {

namespace fs = std::filesystem;
using drivers::sim::SimWorld;

// The paper claims ~1-3 mm point accuracy at 2 m; the measure steps below
// use its 3 mm bound. point_repeatability_mm is the max over 4 poses x 9 LEDs
// of a two-repeat spread (|d|/2 of a 3-D Gaussian difference): heavy-tailed,
// 0.27 mm and 0.50 mm on two noise realisations of the same physics (the
// renderer's per-unit streams of issue 19; line jitter unchanged, 0.026 px),
// so its bound sits at 0.6 mm.
const char* kProcedure =
    "procedure: sim-accuracy\nversion: 1\n"
    "setup:\n  - {name: home, home: all}\n"
    "main:\n"
    "  - measure:\n"
    "      name: static\n"
    "      poses: {grid: {x: [-50, 50], z: [20, 100]}}\n"
    "      repeat: 2\n"
    "      limits:\n"
    "        point_error_mm: {max: 3.0, marginal: 1.5}\n"
    "        position_error_mm: {max: 5.0}\n"
    "        attitude_error_deg: {max: 0.2}\n"
    "        leds_seen: {min: 3}\n"
    "        point_repeatability_mm: {max: 0.6}\n"
    "        valid_poses: {equals: 8}\n"
    "  - check: {name: dark, limits: {dark_level_counts: {max: 2000}, leds_seen: {min: 3}}}\n"
    "teardown:\n  - {name: off, leds: off}\n";

using testing::SimRig;
using testing::true_model;

// True when the bank reads back every LED off.
bool all_leds_off(drivers::LedBank& bank) {
  auto states = bank.read_states();
  if (!states) return false;
  return std::count(states->begin(), states->end(), true) == 0;
}

class MeasurementPath : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = fs::temp_directory_path() /
          ("ypsrig-path-" + std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db");
    fs::remove(db_);
  }
  void TearDown() override {
    for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db_.string() + ext);
  }
  fs::path db_;
};

TEST_F(MeasurementPath, AWellModelledSensorPassesAndEveryReadingIsJournaled) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kProcedure, "sim.yaml");
  const auto problems = procedure::check_against_rig(proc, exec.envelope());
  ASSERT_TRUE(problems.empty()) << problems.front().what();

  auto j = journal::Journal::open(db_.string());
  ASSERT_TRUE(j);
  const auto run = *j->begin_run({});
  RunControl control;
  Sequencer seq(proc, exec, rig.clock, control, &*j, run);
  const auto rep = seq.run();
  ASSERT_EQ(rep.outcome, Outcome::kPass) << rep.message;
  const auto& ms = rep.steps.at(1).measurements;
  ASSERT_EQ(ms.size(), 6u);
  for (const auto& m : ms) RecordProperty(m.spec.name, std::to_string(m.value));
  EXPECT_LT(ms[0].value, 3.0) << "point error, mm";

  EXPECT_EQ(*j->pose_count(run), 8) << "4 grid poses x 2 repeats";
  EXPECT_EQ(*j->observation_count(run), 8 * 9 * 3) << "9 LEDs x 3 units at every pose";
  const auto poses = *j->poses(run, "static", 1);
  EXPECT_EQ(poses[0].status, "ok");
  constexpr double kStoredMm = 1e-12;     // the plan's value, stored and read back
  constexpr double kInPositionMm = 0.01;  // the simulated stage settles this close
  EXPECT_NEAR(poses[0].commanded[AxisKind::kX], -50, kStoredMm);
  EXPECT_NEAR(poses[0].actual[AxisKind::kX], -50, kInPositionMm)
      << "settled within the in-position window";
  // LEDs off and stage stopped at the end.
  EXPECT_TRUE(all_leds_off(rig.leds));
  EXPECT_EQ(rig.stage.poll()->motion, drivers::MotionState::kIdle);
}

// A board without overlap: begin_capture() is the default (the whole
// capture inside finish_capture()), everything else the sim's board.
class SerialCcd final : public drivers::LinearCcdArray {
 public:
  explicit SerialCcd(drivers::LinearCcdArray& in) : in_(in) {}
  std::string name() const override { return in_.name(); }
  std::size_t unit_count() const override { return in_.unit_count(); }
  const solver::CcdGeometry& geometry() const override { return in_.geometry(); }
  drivers::IntegrationLimits integration_limits() const override {
    return in_.integration_limits();
  }
  std::uint16_t full_scale() const override { return in_.full_scale(); }
  Result<void> set_integration_time(drivers::Microseconds t) override {
    return in_.set_integration_time(t);
  }
  drivers::Microseconds integration_time() const override { return in_.integration_time(); }
  Result<drivers::LineSet> capture(drivers::Nanoseconds timeout) override {
    return in_.capture(timeout);
  }

 private:
  Result<void> on_configure() override { return in_.configure(); }
  Result<void> on_activate() override { return in_.activate(); }
  Result<void> on_deactivate() override { return in_.deactivate(); }
  Result<void> on_cleanup() override { return in_.cleanup(); }
  drivers::LinearCcdArray& in_;
};

// The pipelined path (LED k+1's set rendering while LED k's lines are
// searched) reads the same lines as one LED at a time: every pose, reading
// and solved pose of the journal is the same, bit for bit.
TEST_F(MeasurementPath, PipelinedCapturesReadWhatSerialCapturesRead) {
  const auto cfg = drivers::sim::testing::test_world_config();
  const auto proc = procedure::load_procedure_string(kProcedure, "sim.yaml");
  auto run_with = [&](bool serial, const std::string& db) {
    SimRig rig(cfg);
    SerialCcd slow(rig.ccd);
    drivers::LinearCcdArray& ccd = serial ? static_cast<drivers::LinearCcdArray&>(slow) : rig.ccd;
    HardwareExecutor exec({rig.stage, rig.leds, ccd, rig.clock}, true_model(cfg));
    EXPECT_TRUE(exec.bring_up());
    auto j = journal::Journal::open(db);
    EXPECT_TRUE(j);
    const auto run = *j->begin_run({});
    RunControl control;
    Sequencer seq(proc, exec, rig.clock, control, &*j, run);
    EXPECT_EQ(seq.run().outcome, Outcome::kPass);
    return std::pair{*j->poses(run, "static", 1), rig.clock.now()};
  };
  const auto [pipelined, t_pipelined] = run_with(false, db_.string());
  const auto [serial, t_serial] = run_with(true, db_.string() + "-serial");
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db_.string() + "-serial" + ext);
  ASSERT_EQ(pipelined.size(), 8u);
  ASSERT_EQ(serial.size(), pipelined.size());
  EXPECT_EQ(t_serial, t_pipelined) << "the same time on the rig's clock";
  for (std::size_t i = 0; i < serial.size(); ++i) {
    EXPECT_EQ(serial[i].t_ns, pipelined[i].t_ns) << "pose " << i;
    EXPECT_EQ(serial[i].solved, pipelined[i].solved) << "pose " << i;
    ASSERT_EQ(serial[i].observations.size(), pipelined[i].observations.size()) << "pose " << i;
    for (std::size_t k = 0; k < serial[i].observations.size(); ++k) {
      const auto& a = serial[i].observations[k];
      const auto& b = pipelined[i].observations[k];
      EXPECT_EQ(a.led, b.led);
      EXPECT_EQ(a.unit, b.unit);
      EXPECT_EQ(a.status, b.status);
      EXPECT_EQ(std::isnan(a.u_px), std::isnan(b.u_px));
      if (!std::isnan(a.u_px)) {
        EXPECT_EQ(a.u_px, b.u_px) << "pose " << i << " reading " << k;
      }
    }
  }
}

TEST_F(MeasurementPath, ABadlyBuiltSensorFailsOnPointError) {
  auto cfg = drivers::sim::testing::test_world_config();
  const RigModel model = true_model(cfg);  // what the rig believes: the good sensor
  std::vector<solver::PhysicalUnit> units = solver::nominal_y_units(solver::YLayout{});
  units[0].f_mm += 1.5;  // a lens mounted 1.5 mm too high
  units[2].y0_mm = 0.3;  // and a CCD glued 0.3 mm off
  cfg.sensor_as_built = solver::sensor_from_physical("bad", solver::CcdGeometry::tcd1304(), units);
  SimRig rig(cfg);
  HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, model);
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kProcedure, "sim.yaml");
  RunControl control;
  Sequencer seq(proc, exec, rig.clock, control);
  const auto rep = seq.run();
  EXPECT_EQ(rep.outcome, Outcome::kFail) << rep.message;
  const auto& ms = rep.steps.at(1).measurements;
  ASSERT_EQ(ms.size(), 6u);
  EXPECT_EQ(ms[0].spec.metric, "point_error_mm");
  EXPECT_FALSE(ms[0].verdict.pass) << "point error " << ms[0].value << " mm";
  EXPECT_TRUE(ms[3].verdict.pass) << "it still sees every LED";
}

TEST_F(MeasurementPath, AbortMidStepEndsWithLedsOffAndStageStopped) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kProcedure, "sim.yaml");
  RunControl control;
  SequencerOptions o;
  o.on_step = [&](const StepReport& s) {
    if (s.step == "home") control.request_abort();
  };
  Sequencer seq(proc, exec, rig.clock, control);
  const auto rep = seq.run(o);
  EXPECT_EQ(rep.outcome, Outcome::kAborted);
  EXPECT_FALSE(rep.teardown_ran);
  EXPECT_TRUE(all_leds_off(rig.leds));
  EXPECT_EQ(rig.stage.poll()->motion, drivers::MotionState::kIdle);
}

TEST_F(MeasurementPath, StageErrorIsAnErrorOutcome) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kProcedure, "sim.yaml");
  RunControl control;
  SequencerOptions o;
  o.on_step = [&](const StepReport& s) {
    if (s.step == "home") rig.world.inject_alarm(drivers::AxisKind::kX, 0x42);
  };
  Sequencer seq(proc, exec, rig.clock, control);
  const auto rep = seq.run(o);
  EXPECT_EQ(rep.outcome, Outcome::kError);
  EXPECT_TRUE(rep.teardown_ran);
  EXPECT_TRUE(all_leds_off(rig.leds));
}

// The sim LED bank; the moment it lights an LED the sim's CCD board stops
// answering (SimWorld::set_ccd_timeout), so the dark set is captured and the
// first capture with an LED on fails.
class CcdTimeoutOnceLit final : public drivers::LedBank {
 public:
  CcdTimeoutOnceLit(drivers::LedBank& in, SimWorld& world) : in_(in), world_(world) {}
  std::string name() const override { return in_.name(); }
  Result<void> on_configure() override { return in_.configure(); }
  Result<void> on_activate() override { return in_.activate(); }
  Result<void> on_deactivate() override { return in_.deactivate(); }
  Result<void> on_cleanup() override { return in_.cleanup(); }
  std::size_t size() const override { return in_.size(); }
  const std::vector<std::string>& led_names() const override { return in_.led_names(); }
  Result<void> set_only(std::size_t index) override {
    auto r = in_.set_only(index);
    if (r) {
      ++lit;
      world_.set_ccd_timeout(true);
    }
    return r;
  }
  Result<void> all_off() override { return in_.all_off(); }
  Result<std::vector<bool>> read_states() override { return in_.read_states(); }
  int lit = 0;

 private:
  drivers::LedBank& in_;
  SimWorld& world_;
};

// Issue 14: check() lit an LED, and a failed capture returned with it still
// on (until the run's safe state). The step itself must leave every LED off.
TEST_F(MeasurementPath, ACheckWhoseCaptureFailsLeavesEveryLedOff) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  CcdTimeoutOnceLit leds(rig.leds, rig.world);
  HardwareExecutor exec({rig.stage, leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(
      "procedure: lit\nversion: 1\nsetup:\n  - {name: home, home: all}\nmain:\n"
      "  - check: {name: lights, limits: {leds_seen: {min: 3}}}\n",
      "lit.yaml");
  RunControl control;
  SequencerOptions o;
  std::optional<std::vector<bool>> after_check;
  o.on_step = [&](const StepReport& s) {
    if (s.step == "lights") after_check = rig.world.led_states();  // before the run's safe state
  };
  Sequencer seq(proc, exec, rig.clock, control);
  const auto rep = seq.run(o);
  EXPECT_EQ(rep.outcome, Outcome::kError) << rep.message;
  EXPECT_EQ(leds.lit, 1) << "the check lit one LED, and its capture failed";
  ASSERT_TRUE(after_check);
  EXPECT_EQ(std::count(after_check->begin(), after_check->end(), true), 0)
      << "an LED was left lit by the failed check step";
}

// The sim stage, with a terminate request at the fifth status poll of its
// second move (50 ms of simulated travel: under way at speed, not just
// started), and a note of whether the quick stop that follows found the
// stage moving.
class TerminateOnSecondMove final : public drivers::Stage {
 public:
  TerminateOnSecondMove(drivers::Stage& in, RunControl& control) : in_(in), control_(control) {}
  std::string name() const override { return in_.name(); }
  Result<void> on_configure() override { return in_.configure(); }
  Result<void> on_activate() override { return in_.activate(); }
  Result<void> on_deactivate() override { return in_.deactivate(); }
  Result<void> on_cleanup() override { return in_.cleanup(); }
  const std::vector<drivers::AxisKind>& axes() const override { return in_.axes(); }
  const drivers::SoftLimits& soft_limits() const override { return in_.soft_limits(); }
  Result<drivers::StageStatus> poll() override {
    if (moves_ == 2 && ++polls_after_second_move_ == 5) control_.request_terminate();
    return in_.poll();
  }
  Result<void> home() override { return in_.home(); }
  Result<void> move_to(const drivers::StagePose& t) override {
    ++moves_;
    return in_.move_to(t);
  }
  Result<void> stop() override { return in_.stop(); }
  Result<void> quick_stop() override {
    if (auto st = in_.poll(); st && st->motion != drivers::MotionState::kIdle)
      moving_at_quick_stop = true;
    return in_.quick_stop();
  }
  Result<void> reset_alarm() override { return in_.reset_alarm(); }
  bool moving_at_quick_stop = false;

 private:
  drivers::Stage& in_;
  RunControl& control_;
  int moves_ = 0;
  int polls_after_second_move_ = 0;
};

// Two poses and a park: the runs that are stopped while the stage moves.
const char* kStopProcedure =
    "procedure: stop\nversion: 1\nsetup:\n  - {name: home, home: all}\nmain:\n"
    "  - measure: {name: m, poses: {list: [{x: -50, z: 20}, {x: 50, z: 100}]}, limits: "
    "{leds_seen: {min: 3}}}\n"
    "teardown:\n  - {name: off, leds: off}\n  - {name: park, home: all}\n";

// A stopped kStopProcedure run: its teardown ran, the park passed, LEDs off.
void expect_parked(const RunReport& rep, SimRig& rig) {
  ASSERT_TRUE(rep.teardown_ran);
  const auto& park = rep.steps.back();
  EXPECT_EQ(park.step, "park");
  EXPECT_EQ(park.outcome, Outcome::kPass) << park.message;
  EXPECT_TRUE(all_leds_off(rig.leds));
}

// A stop (terminate) that arrives while the stage moves: safe_state() sends
// the quick stop with the axes still decelerating, and the teardown's home
// must wait for them to rest instead of being refused as busy.
TEST_F(MeasurementPath, TerminateMidMoveThenTeardownHomesOnceTheStageRests) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  RunControl control;
  TerminateOnSecondMove stage(rig.stage, control);
  HardwareExecutor exec({stage, rig.leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kStopProcedure, "stop.yaml");
  Sequencer seq(proc, exec, rig.clock, control);
  const auto rep = seq.run();
  EXPECT_EQ(rep.outcome, Outcome::kAborted) << rep.message;
  EXPECT_TRUE(stage.moving_at_quick_stop)
      << "the stop found the stage moving (the case under test)";
  expect_parked(rep, rig);
  EXPECT_EQ(rig.stage.poll()->motion, drivers::MotionState::kIdle);
}

// Issue 19's overlap: once a pose's lines are in, the stage is sent on to the
// next pose; the solve and the journal commit run while it travels. At each
// commit (on_pose) the sim stage is already moving, except after the last.
TEST_F(MeasurementPath, TheMoveToTheNextPoseStartsBeforeThisOneIsCommitted) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kProcedure, "sim.yaml");
  auto j = journal::Journal::open(db_.string());
  ASSERT_TRUE(j);
  const auto run = *j->begin_run({});
  std::vector<drivers::MotionState> at_commit;
  SequencerOptions o;
  o.on_pose = [&](const std::string&, std::int64_t, std::int64_t) {
    at_commit.push_back(rig.stage.poll()->motion);
  };
  RunControl control;
  Sequencer seq(proc, exec, rig.clock, control, &*j, run);
  ASSERT_EQ(seq.run(o).outcome, Outcome::kPass);
  ASSERT_EQ(at_commit.size(), 8u);
  for (std::size_t i = 0; i + 1 < at_commit.size(); ++i)
    EXPECT_EQ(at_commit[i], drivers::MotionState::kMoving) << "commit of pose " << i;
  EXPECT_EQ(at_commit.back(), drivers::MotionState::kIdle) << "no move after the step's last pose";
}

TEST_F(MeasurementPath, TerminateWhileTheNextMoveIsUnderWayParksSafely) {
  const auto cfg = drivers::sim::testing::test_world_config();
  SimRig rig(cfg);
  HardwareExecutor exec({rig.stage, rig.leds, rig.ccd, rig.clock}, true_model(cfg));
  ASSERT_TRUE(exec.bring_up());
  const auto proc = procedure::load_procedure_string(kStopProcedure, "stop.yaml");
  RunControl control;
  bool moving_at_terminate = false;
  SequencerOptions o;
  o.on_pose = [&](const std::string&, std::int64_t done, std::int64_t) {
    if (done != 1) return;
    moving_at_terminate = rig.stage.poll()->motion == drivers::MotionState::kMoving;
    control.request_terminate();
  };
  Sequencer seq(proc, exec, rig.clock, control);
  const auto rep = seq.run(o);
  EXPECT_EQ(rep.outcome, Outcome::kAborted) << rep.message;
  EXPECT_TRUE(moving_at_terminate) << "the case under test: a move in flight";
  expect_parked(rep, rig);
  const auto end = rig.stage.poll();
  EXPECT_TRUE(end->settled());
  constexpr double kSettledMm = 0.01;  // the sim's in-position window with its repeatability
  EXPECT_NEAR(end->actual[AxisKind::kX], cfg.stage.home[AxisKind::kX], kSettledMm);
}

}  // namespace
}  // namespace ypsrig::rig::engine
