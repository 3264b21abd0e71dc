// Exact resume, in-process: a run cut at any point (before the first pose,
// inside and between pose steps, on the last pose, in teardown; left RUNNING
// as after kill -9, or closed ABORTED as after a stop) and resumed on a
// FRESH simulated rig (new world, new clock: a new process) ends with the
// same canonical record as an uninterrupted run, bit for bit; so does a
// resume of a resumed run cut during its replay.
#include <gtest/gtest.h>

#include <bit>
#include <filesystem>
#include <map>

#include "test_resume_util.hpp"

namespace ypsrig::rig::testing {
namespace {

namespace fs = std::filesystem;

class ExactResume : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-resume-exact-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  journal::Journal journal(const std::string& name) {
    auto j = journal::Journal::open((dir_ / name).string(), journal::Durability::kProcessCrash);
    EXPECT_TRUE(j) << j.error().describe();
    return std::move(*j);
  }

  // The uninterrupted run's canonical record and measurement values.
  void reference() {
    auto j = journal("reference.db");
    const auto r = run_in_process(j, kCrashProcedure);
    ASSERT_EQ(r.report.outcome, journal::Outcome::kPass) << r.report.message;
    ref_record_ = canonical_record(j, r.run);
    ref_values_ = values(j, r.run);
    ref_poses_ = *j.pose_count(r.run);
    ASSERT_GT(ref_poses_, 0);
  }

  // step.name -> the value's bits (NaN compares by its bits too).
  static std::map<std::string, std::uint64_t> values(journal::Journal& j, journal::RunId run) {
    std::map<std::string, std::uint64_t> v;
    const auto ms = j.measurements(run);
    EXPECT_TRUE(ms);
    if (!ms) return v;
    for (const auto& m : *ms)
      v[m.step + "#" + std::to_string(m.attempt) + "." + m.name] =
          std::bit_cast<std::uint64_t>(m.value);
    return v;
  }

  void expect_equal_to_reference(journal::Journal& j, journal::RunId run) {
    EXPECT_EQ(*j.pose_count(run), ref_poses_);
    EXPECT_EQ(values(j, run), ref_values_) << "measurement values bit for bit";
    EXPECT_EQ(canonical_record(j, run), ref_record_);
  }

  fs::path dir_;
  std::string ref_record_;
  std::map<std::string, std::uint64_t> ref_values_;
  std::int64_t ref_poses_ = 0;
};

// Stops the run (abort: no teardown, as a crash) after pose `k` of the run.
Cut after_pose(std::int64_t k, bool close_run) {
  Cut c;
  c.on_pose = [k](engine::RunControl& rc, const std::string&, std::int64_t n) {
    if (n == k) rc.request_abort();
  };
  c.close_run = close_run;
  return c;
}

Cut after_step(const std::string& step, bool close_run) {
  Cut c;
  c.on_step = [step](engine::RunControl& rc, const engine::StepReport& s) {
    if (s.step == step) rc.request_abort();
  };
  c.close_run = close_run;
  return c;
}

TEST_F(ExactResume, AtEveryKindOfCutEqualsTheUninterruptedRunBitForBit) {
  ASSERT_NO_FATAL_FAILURE(reference());
  // crash-trial.yaml: registration 8 poses (setup), then accuracy 2 x 2 poses (main).
  struct Case {
    const char* what;
    Cut cut;
    std::int64_t expect_replayed;
  };
  const std::vector<Case> cases = {
      {"setup, before the first pose (nothing to replay)", after_step("home", false), 0},
      {"on the first pose", after_pose(1, false), 1},
      {"between setup and main (registration done; closed ABORTED)", after_pose(8, true), 8},
      {"inside a measure step, between repeats", after_pose(10, false), 10},
      {"on the last pose", after_pose(ref_poses_, false), ref_poses_},
      {"in teardown", after_step("teardown-check", false), ref_poses_},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string name = "cut-" + std::to_string(&c - cases.data()) + ".db";
    auto j = journal(name);
    const auto cut = run_in_process(j, kCrashProcedure, "", c.cut);
    ASSERT_NE(cut.report.outcome, journal::Outcome::kPass) << "the cut stopped the run";
    EXPECT_EQ(*j.pose_count(cut.run), c.expect_replayed);
    const auto resumed = run_in_process(j, kCrashProcedure, std::to_string(cut.run));
    EXPECT_EQ(resumed.report.outcome, journal::Outcome::kPass) << resumed.report.message;
    EXPECT_EQ(resumed.replayed, c.expect_replayed);
    // One restore per step attempt whose poses were replayed.
    EXPECT_EQ(resumed.restored, c.expect_replayed == 0 ? 0 : c.expect_replayed <= 8 ? 1 : 2);
    expect_equal_to_reference(j, resumed.run);
  }
}

TEST_F(ExactResume, AResumedRunCutDuringItsReplayResumesFromBothRuns) {
  ASSERT_NO_FATAL_FAILURE(reference());
  auto j = journal("chain.db");
  const auto first = run_in_process(j, kCrashProcedure, "", after_pose(10, false));
  ASSERT_EQ(*j.pose_count(first.run), 10);
  // The resumed run is cut while it is still replaying (after 2 of the 10).
  const auto second =
      run_in_process(j, kCrashProcedure, std::to_string(first.run), after_pose(2, false));
  ASSERT_EQ(*j.pose_count(second.run), 2);
  // Resuming the first run again is refused: the chain has one end.
  auto again =
      engine::plan_resume(j, std::to_string(first.run), identity(kCrashProcedure, kSimRig));
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("already resumed as run " + std::to_string(second.run)),
            std::string::npos)
      << again.error().message;
  const auto third = run_in_process(j, kCrashProcedure, "last");
  EXPECT_EQ(third.replayed, 10) << "run 2's two poses and run 1's other eight";
  EXPECT_EQ(*j.resumed_from(third.run), second.run);
  expect_equal_to_reference(j, third.run);
}

TEST_F(ExactResume, AFinishedRunIsNotResumed) {
  auto j = journal("finished.db");
  const auto done = run_in_process(j, kCrashProcedure);
  ASSERT_EQ(done.report.outcome, journal::Outcome::kPass);
  auto plan = engine::plan_resume(j, "last", identity(kCrashProcedure, kSimRig));
  ASSERT_FALSE(plan);
  EXPECT_EQ(plan.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(plan.error().message.find("already finished (PASS)"), std::string::npos)
      << plan.error().message;
}

TEST_F(ExactResume, ResumeOfAnotherProcedureOrAnEmptyJournalIsRefused) {
  auto j = journal("refused.db");
  auto empty = engine::plan_resume(j, "last", identity(kCrashProcedure, kSimRig));
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("no run to resume"), std::string::npos);
  auto bad = engine::plan_resume(j, "3x", identity(kCrashProcedure, kSimRig));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("expected a run number or 'last'"), std::string::npos);
  const auto cut = run_in_process(j, kCrashProcedure, "", after_pose(2, false));
  auto other =
      engine::plan_resume(j, std::to_string(cut.run),
                          identity(kSource + "/procedures/nightly-regression.yaml", kSimRig));
  ASSERT_FALSE(other);
  EXPECT_NE(other.error().message.find("differs from the run's"), std::string::npos);
}

// Without the rig's state (a journal of a rig that offers none) the replay
// still completes the run; the values after the resume point are then
// measured on the rig as it is (here: fresh simulated noise), not restored.
TEST_F(ExactResume, PosesWithoutAStateTokenAreReplayedWithoutRestore) {
  auto j = journal("tokenless.db");
  const auto cut = run_in_process(j, kCrashProcedure, "", after_pose(9, false));
  auto plan = engine::plan_resume(j, std::to_string(cut.run), identity(kCrashProcedure, kSimRig));
  ASSERT_TRUE(plan);
  EXPECT_TRUE(plan->tokens);
  for (auto& [key, poses] : plan->replay)
    for (auto& p : poses) p.rig_state.clear();
  const RigDescription desc = load_rig_file(kSimRig);
  RigDevices dev = build_rig(desc);
  const engine::RigModel model = calibrated_model(desc);
  engine::HardwareExecutor exec({*dev.stage, *dev.leds, *dev.ccd, *dev.clock}, model);
  exec.set_rig_state(dev.state.get());
  exec.set_replay(std::move(plan->replay));
  ASSERT_TRUE(exec.bring_up());
  auto parsed = procedure::parse_procedure_file(kCrashProcedure);
  engine::RunControl control;
  engine::Sequencer seq(parsed.procedure, exec, *dev.clock, control);
  const auto rep = seq.run();
  EXPECT_EQ(rep.outcome, journal::Outcome::kPass) << rep.message;
  EXPECT_EQ(exec.replayed_poses(), 9);
  EXPECT_EQ(exec.restored_states(), 0);
  EXPECT_EQ(exec.restore_skipped(), 2) << "one per replayed step attempt";
}

}  // namespace
}  // namespace ypsrig::rig::testing
