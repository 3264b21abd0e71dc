// The run journal on real SQLite files in a temporary directory: WAL mode,
// round trips, durability when the writer is killed, the resume point.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "journal_dir_fixture.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace ypsrig::rig::journal {
namespace {

namespace fs = std::filesystem;

class JournalTest : public ypsrig::testing::JournalDirFixture {};

RunIdentity identity() {
  RunIdentity id;
  id.procedure_name = "acceptance";
  id.procedure_version = "1";
  id.serial = "YPS-000001";
  id.station = "st-2";
  id.operator_name = "ana";
  id.software_version = "0.1.0";
  id.procedure_sha256 = ypsrig::sha256_hex("procedure");
  return id;
}

// A pose with 3 units x `leds` observations; values derived from the index.
PoseRecord pose(std::int64_t i, int leds = 4) {
  PoseRecord p;
  p.step = "static";
  p.index = i;
  p.commanded = {double(i), 0, 60, 0, 0, 0};
  p.actual = {double(i) + 0.001, 0, 60, 0, 0, 0};
  p.truth = {double(i), 0, 145, 1, 0, 0, 0};
  p.solved = {double(i) + 0.01, 0, 145, 1, 0, 0, 0};
  p.status = "ok";
  for (int led = 0; led < leds; ++led)
    for (int u = 0; u < 3; ++u)
      p.observations.push_back({led, u, 1000.0 + double(i) + 0.25 * u, "ok"});
  return p;
}

TEST_F(JournalTest, OpensInWalMode) {
  auto j = Journal::open(db());
  ASSERT_TRUE(j) << j.error().describe();
  auto mode = j->journal_mode();
  ASSERT_TRUE(mode);
  EXPECT_EQ(*mode, "wal");
  EXPECT_TRUE(fs::exists(db() + "-wal")) << "WAL file beside the database";
}

TEST_F(JournalTest, RunIdentityRoundTrips) {
  RunId id;
  {
    auto j = Journal::open(db());
    ASSERT_TRUE(j);
    auto r = j->begin_run(identity());
    ASSERT_TRUE(r) << r.error().describe();
    id = *r;
    ASSERT_TRUE(j->finish_run(id, Outcome::kFail, "point_error_mm 3.4 > 3"));
  }
  auto j = Journal::open(db());
  auto run = j->run(id);
  ASSERT_TRUE(run) << run.error().describe();
  EXPECT_EQ(run->identity.serial, "YPS-000001");
  EXPECT_EQ(run->identity.operator_name, "ana");
  EXPECT_EQ(run->identity.procedure_sha256, ypsrig::sha256_hex("procedure"));
  EXPECT_EQ(run->outcome, Outcome::kFail);
  EXPECT_EQ(run->message, "point_error_mm 3.4 > 3");
  EXPECT_FALSE(run->identity.started_utc.empty());
  EXPECT_FALSE(j->run(id + 1)) << "an unknown run is an error";
}

TEST_F(JournalTest, StepsAndMeasurementsRoundTrip) {
  auto j = Journal::open(db());
  const RunId run = *j->begin_run(identity());
  StepRecord st{"static", "measure", 1, Outcome::kRunning, "", 10, 0, "main", "main", {}, {}};
  ASSERT_TRUE(j->begin_step(run, st));
  st.outcome = Outcome::kPass;
  st.finished_ns = 20;
  ASSERT_TRUE(j->finish_step(run, st));
  MeasurementRecord m;
  m.step = "static";
  m.name = "point_error_mm";
  m.value = 1.7;
  m.unit = "mm";
  m.limits.max = 3.0;
  m.limits.marginal = 1.5;
  m.statistic = "max";
  m.marginal = true;
  ASSERT_TRUE(j->add_measurement(run, m));
  m.name = "leds_seen";
  m.value = std::nan("");
  m.outcome = Outcome::kFail;
  m.marginal = false;
  ASSERT_TRUE(j->add_measurement(run, m));

  auto steps = j->steps(run);
  ASSERT_TRUE(steps);
  ASSERT_EQ(steps->size(), 1u);
  EXPECT_EQ((*steps)[0].outcome, Outcome::kPass);
  EXPECT_EQ((*steps)[0].finished_ns, 20);
  auto ms = j->measurements(run);
  ASSERT_TRUE(ms);
  ASSERT_EQ(ms->size(), 2u);
  EXPECT_EQ((*ms)[0].value, 1.7);
  EXPECT_EQ((*ms)[0].limits.max, 3.0);
  EXPECT_FALSE((*ms)[0].limits.min.has_value());
  EXPECT_TRUE((*ms)[0].marginal);
  EXPECT_TRUE(std::isnan((*ms)[1].value)) << "NaN survives as NULL";
  EXPECT_EQ((*ms)[1].outcome, Outcome::kFail);

  StepRecord never{"other", "home", 1, Outcome::kPass, "", 0, 1, "setup", "setup", {}, {}};
  EXPECT_FALSE(j->finish_step(run, never)) << "finishing a step never begun is an error";
}

TEST_F(JournalTest, PoseWithObservationsAndRawLinesRoundTrips) {
  auto j = Journal::open(db());
  const RunId run = *j->begin_run(identity());
  PoseRecord p = pose(3);
  p.observations[1].u_px = std::nan("");
  p.observations[1].status = "too_dim";
  p.raw_lines.push_back({-1, 0, {0, 1, 65535, 300}});
  p.raw_lines.push_back({2, 1, {7, 8}});
  const auto committed = j->commit_pose(run, p);
  ASSERT_TRUE(committed) << committed.error().describe();
  auto back = j->poses(run, "static", 1, /*with_raw=*/true);
  ASSERT_TRUE(back) << back.error().describe();
  ASSERT_EQ(back->size(), 1u);
  const auto& q = (*back)[0];
  EXPECT_EQ(q.commanded, p.commanded);
  EXPECT_EQ(q.actual, p.actual);
  EXPECT_EQ(q.solved, p.solved);
  ASSERT_EQ(q.observations.size(), p.observations.size());
  EXPECT_TRUE(std::isnan(q.observations[1].u_px));
  EXPECT_EQ(q.observations[1].status, "too_dim");
  EXPECT_EQ(q.observations[5].u_px, p.observations[5].u_px);
  ASSERT_EQ(q.raw_lines.size(), 2u);
  EXPECT_EQ(q.raw_lines[0].counts, (std::vector<std::uint16_t>{0, 1, 65535, 300}));
  EXPECT_EQ(q.raw_lines[1].led, 2);
}

TEST_F(JournalTest, APoseIsCommittedOnlyOnce) {
  auto j = Journal::open(db());
  const RunId run = *j->begin_run(identity());
  ASSERT_TRUE(j->commit_pose(run, pose(0)));
  auto again = j->commit_pose(run, pose(0));
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(*j->pose_count(run), 1) << "the refused pose left nothing behind";
  EXPECT_EQ(*j->observation_count(run), 12);
  EXPECT_TRUE(j->commit_pose(run, pose(1))) << "the journal is usable after a refusal";
}

TEST_F(JournalTest, ResumePointIsTheLastCommittedPose) {
  auto j = Journal::open(db());
  const RunId run = *j->begin_run(identity());
  auto none = j->resume_point(run);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_value());
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(j->commit_pose(run, pose(i)));
  PoseRecord other = pose(0);
  other.step = "repeatability";
  other.attempt = 2;
  ASSERT_TRUE(j->commit_pose(run, other));
  auto rp = j->resume_point(run);
  ASSERT_TRUE(rp && rp->has_value());
  EXPECT_EQ((*rp)->step, "repeatability");
  EXPECT_EQ((*rp)->attempt, 2);
  EXPECT_EQ((*rp)->last_index, 0);
}

// The writer is killed with SIGKILL at an arbitrary moment; every pose it
// reported as committed must be there, whole, and no pose may be partial.
TEST_F(JournalTest, CommittedPosesSurviveKillNine) {
  int acks[2];
  ASSERT_EQ(::pipe(acks), 0);
  RunId run = 0;
  {
    auto j = Journal::open(db());
    run = *j->begin_run(identity());
  }
  constexpr int kAcksBeforeKill = 25;
  constexpr int kChildPoseBound = 100000;  // the child never gets that far
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(acks[0]);
    auto j = Journal::open(db(), Durability::kProcessCrash);
    if (!j) ::_exit(2);
    for (int i = 0; i < kChildPoseBound; ++i) {
      if (!j->commit_pose(run, pose(i, 8))) ::_exit(3);
      const std::int32_t done = i;
      if (::write(acks[1], &done, sizeof done) != sizeof done) ::_exit(4);
    }
    ::_exit(0);
  }
  ::close(acks[1]);
  std::int32_t last = -1;
  for (int k = 0; k < kAcksBeforeKill; ++k) ASSERT_EQ(::read(acks[0], &last, sizeof last), 4);
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the writer was killed, it did not finish";
  ::close(acks[0]);

  auto j = Journal::open(db());
  ASSERT_TRUE(j);
  const auto n = *j->pose_count(run);
  EXPECT_GE(n, last + 1) << "every acknowledged pose is in the journal";
  EXPECT_EQ(*j->observation_count(run), n * 8 * 3) << "no pose is partial";
  auto rp = j->resume_point(run);
  ASSERT_TRUE(rp && rp->has_value());
  EXPECT_EQ((*rp)->last_index, n - 1);
  auto poses = j->poses(run, "static", 1);
  ASSERT_TRUE(poses);
  for (std::int64_t i = 0; i <= last; ++i) {
    ASSERT_EQ((*poses)[i].index, i);
    EXPECT_EQ((*poses)[i].commanded[AxisKind::kX], double(i));
  }
}

}  // namespace
}  // namespace ypsrig::rig::journal
