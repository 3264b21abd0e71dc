// The pieces of an exact resume: the sim world's state snapshot (complete,
// exact, refused when it does not fit, continued relative to the clock), the
// rig factory's state interface (sim rigs only; restores the clock too) and
// the journal's storage of it (one token per pose in the pose's transaction,
// the schema upgrade of an older file, the resume links between runs).
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>

#include "support/paths.hpp"
#include "unit/drivers/sim_test_world.hpp"
#include "ypsrig/drivers/sim/sim_world.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig {
namespace {

using namespace std::chrono_literals;
using drivers::AxisKind;
using drivers::SimClock;
using drivers::StagePose;
using drivers::sim::SimWorld;
namespace fs = std::filesystem;

using ypsrig::test::kSourceDir;

struct World {
  SimClock clock{0.0};
  SimWorld world;
  explicit World(std::uint64_t seed = 7)
      : world(drivers::sim::testing::test_world_config(seed), clock) {}
};

// Everything observable of the world after `steps` more operations: encoder
// positions and flags at every poll, true positions, rendered lines.
struct Trace {
  std::vector<double> numbers;
  std::vector<std::vector<std::uint16_t>> lines;
  bool operator==(const Trace&) const = default;
};

void poll_into(World& w, Trace& t) {
  const auto st = w.world.stage_status();
  t.numbers.push_back(static_cast<double>(st.motion));
  for (const auto& a : st.axes) {
    t.numbers.push_back(a.position);
    t.numbers.push_back(a.in_position ? 1 : 0);
    t.numbers.push_back(static_cast<double>(a.alarm_code));
  }
  const auto q = w.world.true_axis_positions();
  for (AxisKind a : {AxisKind::kX, AxisKind::kY, AxisKind::kZ, AxisKind::kYaw})
    t.numbers.push_back(q[a]);
}

// Settle, flash two LEDs, move on, poll through the move, render again.
Trace continue_run(World& w) {
  Trace t;
  for (int k = 0; k < 150; ++k) {  // the move of start_run() ends and settles
    w.clock.advance(10ms);
    poll_into(w, t);
  }
  for (std::size_t led : {4u, 1u}) {
    w.world.all_leds_off();
    w.world.set_led(led, true);
    w.clock.advance(5ms);
    const auto set = w.world.render_lines(5000us);
    t.lines.insert(t.lines.end(), set.lines.begin(), set.lines.end());
  }
  w.world.all_leds_off();
  EXPECT_TRUE(w.world.stage_move(StagePose{-30, 40, 20, 0.2, 0, 0}));
  for (int k = 0; k < 60; ++k) {
    w.clock.advance(25ms);
    poll_into(w, t);
  }
  const auto set = w.world.render_lines(5000us);
  t.lines.insert(t.lines.end(), set.lines.begin(), set.lines.end());
  return t;
}

// Powered, homed, in the middle of a move with ringing to come.
void start_run(World& w) {
  w.world.stage_enable(true);
  ASSERT_TRUE(w.world.stage_home());
  w.clock.advance(20s);
  w.world.set_led(4, true);
  (void)w.world.render_lines(5000us);
  w.world.all_leds_off();
  ASSERT_TRUE(w.world.stage_move(StagePose{50, -20, 60, -0.3, 0, 0}));
  w.clock.advance(700ms);
}

TEST(SimWorldState, ARestoredWorldContinuesBitForBitOnAClockAtTheSameTime) {
  World a;
  ASSERT_NO_FATAL_FAILURE(start_run(a));
  const auto saved_at = a.clock.now();
  const auto token = a.world.save_state();
  const Trace expected = continue_run(a);

  World b;  // fresh: counters, motion and LEDs from zero, as in a new process
  const Trace fresh = [&] {
    World c;  // powered and homed, but none of a's history
    c.world.stage_enable(true);
    EXPECT_TRUE(c.world.stage_home());
    c.clock.advance(saved_at);
    return continue_run(c);
  }();
  ASSERT_NE(fresh, expected) << "the state matters (else this test proves nothing)";
  b.clock.advance(saved_at);
  ASSERT_TRUE(b.world.restore_state(token));
  EXPECT_EQ(b.world.save_state(), token) << "the snapshot round-trips exactly";
  EXPECT_EQ(continue_run(b), expected);
}

TEST(SimWorldState, OnAClockAtAnotherTimeTheMotionContinuesRelativeToNow) {
  World a;
  ASSERT_NO_FATAL_FAILURE(start_run(a));
  const auto token = a.world.save_state();
  World b;
  b.clock.advance(1234567891ns);  // another process, another epoch
  ASSERT_TRUE(b.world.restore_state(token));
  // Same moment of the profile in both: the axes are where they were, still
  // moving, and settle after the same time (10 ms polls).
  auto settle_polls = [](World& w) {
    int n = 0;
    while (w.world.stage_status().motion != drivers::MotionState::kIdle && n < 1000) {
      w.clock.advance(10ms);
      ++n;
    }
    return n;
  };
  const auto sa = a.world.stage_status(), sb = b.world.stage_status();
  EXPECT_EQ(sa.motion, drivers::MotionState::kMoving);
  EXPECT_EQ(sb.motion, sa.motion);
  for (std::size_t i = 0; i < sa.axes.size(); ++i) {
    const double res = a.world.config().stage.dynamics[sa.axes[i].axis].encoder_resolution;
    // One encoder count: the same instant computed from another epoch may
    // round differently in the last bit.
    EXPECT_NEAR(sb.axes[i].position, sa.axes[i].position, res) << i;
  }
  const int na = settle_polls(a);
  EXPECT_GT(na, 0);
  EXPECT_EQ(settle_polls(b), na);
}

TEST(SimWorldState, FaultsLedsAlarmsAndPendingDropsAreInTheSnapshot) {
  World a;
  ASSERT_NO_FATAL_FAILURE(start_run(a));
  a.world.inject_alarm(AxisKind::kY, 0x42);
  a.world.inject_stall(AxisKind::kZ);
  a.world.set_led_fault(2, {drivers::sim::LedFaultKind::kWeak, 0.3, 0.5});
  a.world.set_led(6, true);
  a.world.drop_frames(2);
  a.world.set_ambient(4321);
  a.world.add_stray_light({1, 900, 200, 3e4});
  a.world.add_reflection({4, solver::Vec3(0, 0, 2100), solver::Vec3::UnitZ(), 0.25});
  a.world.set_lens_reflection(solver::Reflection{0.1, 40, 2});
  a.world.set_led_timeout(true);
  const auto token = a.world.save_state();

  World b;
  b.clock.advance(a.clock.now());
  ASSERT_TRUE(b.world.restore_state(token));
  EXPECT_EQ(b.world.save_state(), token);
  EXPECT_EQ(b.world.led_states(), a.world.led_states());
  EXPECT_TRUE(b.world.led_timeout());
  EXPECT_FALSE(b.world.stage_timeout());
  const auto st = b.world.stage_status();
  EXPECT_EQ(st.motion, drivers::MotionState::kAlarm);
  EXPECT_EQ(st.axes[1].alarm_code, 0x42u);
  EXPECT_FALSE(b.world.stage_reset_alarm()) << "the alarm's cause is restored too";
  EXPECT_TRUE(b.world.consume_dropped_frame());
  EXPECT_TRUE(b.world.consume_dropped_frame());
  EXPECT_FALSE(b.world.consume_dropped_frame());
  a.clock.advance(5ms);
  b.clock.advance(5ms);
  EXPECT_EQ(b.world.render_lines(5000us).lines, a.world.render_lines(5000us).lines);
}

TEST(SimWorldState, SavingDoesNotChangeTheWorld) {
  World a, b;
  ASSERT_NO_FATAL_FAILURE(start_run(a));
  ASSERT_NO_FATAL_FAILURE(start_run(b));
  (void)b.world.save_state();
  (void)b.world.save_state();
  EXPECT_EQ(continue_run(b), continue_run(a));
}

TEST(SimWorldState, ASnapshotThatDoesNotFitIsRefusedAndChangesNothing) {
  World a;
  ASSERT_NO_FATAL_FAILURE(start_run(a));
  const auto token = a.world.save_state();
  World b;
  const auto before = b.world.save_state();
  auto expect_refused = [&](std::vector<std::uint8_t> t, const std::string& why) {
    auto r = b.world.restore_state(t);
    ASSERT_FALSE(r) << why;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << why;
    EXPECT_NE(r.error().message.find(why), std::string::npos) << r.error().message;
    EXPECT_EQ(b.world.save_state(), before) << why;
  };
  expect_refused({token.begin(), token.end() - 1}, "truncated");
  auto longer = token;
  longer.push_back(0);
  expect_refused(longer, "trailing");
  auto version = token;
  version[4] = 99;  // the version follows the 4-byte magic
  expect_refused(version, "version 99");
  expect_refused({1, 2, 3}, "not a sim world snapshot");
  World other(8);  // another seed: another world
  expect_refused(other.world.save_state(), "another world");
}

// ---- the rig factory --------------------------------------------------------

TEST(RigState, OnlyAnAllSimulatedRigOffersSnapshots) {
  auto sim = rig::build_rig(rig::load_rig_file(kSourceDir + "/fixtures/rigs/sim.yaml"));
  EXPECT_NE(sim.state, nullptr);
  auto hw = rig::build_rig(rig::load_rig_file(kSourceDir + "/fixtures/rigs/example-hardware.yaml"));
  EXPECT_EQ(hw.state, nullptr) << "real drivers keep their state in the hardware";
}

TEST(RigState, ARestoredSimRigIsAtTheSavedTimeAndState) {
  const auto desc = rig::load_rig_file(kSourceDir + "/fixtures/rigs/sim.yaml");
  auto a = rig::build_rig(desc);
  a.world->stage_enable(true);
  ASSERT_TRUE(a.world->stage_home());
  static_cast<SimClock&>(*a.clock).advance(7s);
  ASSERT_TRUE(a.world->stage_move(StagePose{10, 20, 30, 0.1, 0, 0}));
  static_cast<SimClock&>(*a.clock).advance(250ms);
  const auto token = a.state->save_state();
  ASSERT_TRUE(token);

  auto b = rig::build_rig(desc);  // a new process: its clock at 0
  ASSERT_TRUE(b.state->restore_state(*token));
  EXPECT_EQ(b.clock->now(), a.clock->now());
  EXPECT_EQ(b.world->save_state(), a.world->save_state());
  EXPECT_EQ(*b.state->save_state(), *token);

  auto bad = *token;
  bad[0] ^= 0xff;
  EXPECT_FALSE(b.state->restore_state(bad));
  auto other = rig::build_rig(rig::load_rig_file(kSourceDir + "/fixtures/rigs/sim-tilt.yaml"));
  ASSERT_NE(other.state, nullptr);
  auto refused = other.state->restore_state(*token);
  EXPECT_FALSE(refused) << "a token of another rig";
  EXPECT_EQ(other.clock->now(), drivers::Nanoseconds(0)) << "a refused token moves no clock";
}

// ---- the journal ------------------------------------------------------------

class JournalState : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-resume-state-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string db() const { return (dir_ / "journal.db").string(); }
  static rig::journal::PoseRecord pose(std::int64_t i, std::vector<std::uint8_t> state = {}) {
    rig::journal::PoseRecord p;
    p.step = "s";
    p.index = i;
    p.status = "ok";
    p.observations.push_back({0, 0, 1000.5 + double(i), "ok"});
    p.rig_state = std::move(state);
    return p;
  }
  static void sql(const std::string& path, const char* statements) {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &h), SQLITE_OK);
    char* msg = nullptr;
    EXPECT_EQ(sqlite3_exec(h, statements, nullptr, nullptr, &msg), SQLITE_OK) << (msg ? msg : "");
    sqlite3_free(msg);
    sqlite3_close(h);
  }
  fs::path dir_;
};

TEST_F(JournalState, APosesStateTokenRoundTripsWithIt) {
  auto j = rig::journal::Journal::open(db());
  ASSERT_TRUE(j);
  const auto run = *j->begin_run({});
  std::vector<std::uint8_t> token(3000);
  for (std::size_t k = 0; k < token.size(); ++k) token[k] = static_cast<std::uint8_t>(k * 7);
  ASSERT_TRUE(j->commit_pose(run, pose(0, token)));
  ASSERT_TRUE(j->commit_pose(run, pose(1)));
  const auto poses = *j->poses(run, "s", 1);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].rig_state, token);
  EXPECT_TRUE(poses[1].rig_state.empty());
}

TEST_F(JournalState, AVersion1FileIsUpgradedInPlaceAndANewerOneRefused) {
  {
    auto j = rig::journal::Journal::open(db());
    ASSERT_TRUE(j);
    const auto run = *j->begin_run({});
    ASSERT_TRUE(j->commit_pose(run, pose(0)));
  }
  // What a version-1 ypsrig left: none of the newer tables.
  sql(db(),
      "DROP TABLE pose_rig_state; DROP TABLE resumes; "
      "UPDATE meta SET value='1' WHERE key='schema_version';");
  {
    auto j = rig::journal::Journal::open(db());
    ASSERT_TRUE(j) << j.error().describe();
    EXPECT_EQ(j->poses(1, "s", 1)->size(), 1u) << "the old poses are kept";
    ASSERT_TRUE(j->commit_pose(1, pose(1, {1, 2, 3})));
    EXPECT_EQ(j->poses(1, "s", 1)->back().rig_state, (std::vector<std::uint8_t>{1, 2, 3}));
    auto resumed = j->begin_resumed_run({}, 1);
    ASSERT_TRUE(resumed) << resumed.error().describe();
  }
  const std::string newer_version = std::to_string(rig::journal::kSchemaVersion + 1);
  sql(db(), ("UPDATE meta SET value='" + newer_version + "' WHERE key='schema_version';").c_str());
  auto newer = rig::journal::Journal::open(db());
  ASSERT_FALSE(newer);
  EXPECT_NE(newer.error().message.find("schema version " + newer_version), std::string::npos)
      << newer.error().message;
}

TEST_F(JournalState, ARunIsResumedAtMostOnceAndTheLinksReadBack) {
  auto j = rig::journal::Journal::open(db());
  ASSERT_TRUE(j);
  const auto first = *j->begin_run({});
  EXPECT_FALSE(*j->resumed_by(first));
  const auto second = j->begin_resumed_run({}, first);
  ASSERT_TRUE(second);
  EXPECT_EQ(*j->resumed_from(*second), first);
  EXPECT_EQ(*j->resumed_by(first), *second);
  EXPECT_FALSE(*j->resumed_from(first));
  auto twice = j->begin_resumed_run({}, first);
  ASSERT_FALSE(twice);
  EXPECT_EQ(twice.error().code, ErrorCode::kInvalidArgument);
  auto unknown = j->begin_resumed_run({}, 99);
  ASSERT_FALSE(unknown);
  EXPECT_EQ(j->runs()->size(), 2u) << "a refused resume leaves no run behind";
}

}  // namespace
}  // namespace ypsrig
