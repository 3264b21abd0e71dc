// What a run measured with, in the journal (schema version 3): sensor models
// and X/Y stamped with the pose they apply after, LEDs, attachments, log
// records, step sections and groups — and the in-place upgrade of a version-1
// file, which loses nothing.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "journal_dir_fixture.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/journal/run_models.hpp"

namespace ypsrig::rig::journal {
namespace {

namespace fs = std::filesystem;

class JournalModels : public ypsrig::testing::JournalDirFixture {
 protected:
  // Raw SQL on the file, bypassing Journal (to build older files).
  void sql(const std::string& text) {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db().c_str(), &h), SQLITE_OK);
    char* msg = nullptr;
    const int rc = sqlite3_exec(h, text.c_str(), nullptr, nullptr, &msg);
    const std::string err = msg ? msg : "";
    sqlite3_free(msg);
    sqlite3_close(h);
    ASSERT_EQ(rc, SQLITE_OK) << err;
  }
};

RunIdentity minimal_identity() {
  RunIdentity id;
  id.procedure_name = "acceptance";
  id.serial = "YPS-000001";
  return id;
}

PoseRecord pose(const std::string& step, std::int64_t index) {
  PoseRecord p;
  p.step = step;
  p.index = index;
  p.observations = {{0, 0, 1800.25, "ok"}};
  return p;
}

TEST_F(JournalModels, ModelsAndPlacementsApplyAfterThePoseCommittedBeforeThem) {
  auto j = Journal::open(db());
  ASSERT_TRUE(j);
  const RunId run = *j->begin_run(minimal_identity());
  const auto nominal = solver::paper_prototype_sensor();
  ASSERT_TRUE(j->add_sensor_model(run, rig_sensor_record(nominal, "yps-paper.yaml", "abc")));
  ASSERT_TRUE(j->add_placement(
      run, placement_record("rig", "", 0, solver::Rigid{}, solver::Rigid{}, std::nan(""))));
  ASSERT_TRUE(j->commit_pose(run, pose("cal", 0)));
  ASSERT_TRUE(j->commit_pose(run, pose("cal", 1)));
  SensorModelRecord cal = rig_sensor_record(nominal, "", "");
  cal.source = "calibrate";
  cal.step = "cal";
  cal.attempt = 1;
  cal.points = 42;
  cal.design_verdict = "ok";
  cal.joint_mount_base = true;
  ASSERT_TRUE(j->add_sensor_model(run, cal));
  solver::Rigid X;
  X.t = {0.5, -0.25, 85};
  ASSERT_TRUE(j->add_placement(run, placement_record("register", "reg", 2, X, {}, 0.125)));
  ASSERT_TRUE(j->commit_pose(run, pose("acc", 0)));

  auto poses = j->poses(run, "cal", 1);
  auto later = j->poses(run, "acc", 1);
  ASSERT_TRUE(poses && later);
  ASSERT_EQ(poses->size(), 2u);
  EXPECT_LT((*poses)[0].row_id, (*poses)[1].row_id) << "row ids increase in commit order";
  auto models = j->sensor_models(run);
  ASSERT_TRUE(models);
  ASSERT_EQ(models->size(), 2u);
  EXPECT_EQ((*models)[0].after_pose, 0) << "before any pose";
  EXPECT_EQ((*models)[1].after_pose, (*poses)[1].row_id);
  EXPECT_LT((*models)[1].after_pose, (*later)[0].row_id);
  EXPECT_EQ((*models)[0].source, "rig");
  EXPECT_EQ((*models)[0].sha256, "abc");
  EXPECT_EQ((*models)[1].step, "cal");
  EXPECT_EQ((*models)[1].points, 42);
  EXPECT_TRUE((*models)[1].joint_mount_base);
  auto places = j->placements(run);
  ASSERT_TRUE(places);
  ASSERT_EQ(places->size(), 2u);
  EXPECT_TRUE(std::isnan((*places)[0].rms_mm));
  EXPECT_EQ((*places)[1].source, "register");
  EXPECT_EQ((*places)[1].attempt, 2);
  EXPECT_EQ((*places)[1].mount[0], 0.5);
  EXPECT_EQ((*places)[1].mount[2], 85.0);
  EXPECT_EQ((*places)[1].rms_mm, 0.125);
}

// Reading a journaled sensor back must predict the same image as the sensor
// written (degrees in the text: a few ulps of the angles).
constexpr double kSensorTextTolerancePx = 1e-9;

TEST_F(JournalModels, JournaledSensorReadsBackToTheSameModel) {
  const auto s = solver::paper_prototype_sensor();
  const auto back = parse_sensor_text(rig_sensor_record(s, "", "").sensor_text).sensor;
  ASSERT_EQ(back.size(), s.size());
  const solver::Vec3 p(120, -340, 2000);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto a = s.reading_mm(i, p), b = back.reading_mm(i, p);
    ASSERT_TRUE(a && b);
    EXPECT_NEAR(s.ccd.u_from_y(*a), back.ccd.u_from_y(*b), kSensorTextTolerancePx) << "unit " << i;
  }
}

TEST_F(JournalModels, LedsAttachmentsLogsAndStepGroupsRoundTrip) {
  auto j = Journal::open(db());
  const RunId run = *j->begin_run(minimal_identity());
  ASSERT_TRUE(j->set_leds(run, {{0, "L1", {-500, -500, 2000}}, {1, "L2", {0, -500, 2010.5}}}));
  ASSERT_TRUE(j->add_attachment(run, {"rig", "rigs/sim.yaml", "application/yaml", "ff", 123}));
  ASSERT_TRUE(j->add_log(
      run, {"", 5, journal::LogLevel::kWarning, "accuracy", 2, "retrying accuracy in 1 s"}));
  StepRecord st;
  st.step = "repeatability";
  st.kind = "measure";
  st.section = "main";
  st.group = "main.repeatability-group";
  ASSERT_TRUE(j->begin_step(run, st));

  auto leds = j->leds(run);
  ASSERT_TRUE(leds);
  ASSERT_EQ(leds->size(), 2u);
  EXPECT_EQ((*leds)[1].name, "L2");
  EXPECT_EQ((*leds)[1].position_world_mm[2], 2010.5);
  auto at = j->attachments(run);
  ASSERT_TRUE(at);
  ASSERT_EQ(at->size(), 1u);
  EXPECT_EQ((*at)[0].size, 123);
  auto logs = j->logs(run);
  ASSERT_TRUE(logs);
  ASSERT_EQ(logs->size(), 1u);
  EXPECT_EQ((*logs)[0].level, journal::LogLevel::kWarning);
  EXPECT_EQ((*logs)[0].attempt, 2);
  EXPECT_FALSE((*logs)[0].utc.empty()) << "stamped when empty";
  auto steps = j->steps(run);
  ASSERT_TRUE(steps);
  EXPECT_EQ((*steps)[0].section, "main");
  EXPECT_EQ((*steps)[0].group, "main.repeatability-group");
}

TEST_F(JournalModels, AVersionOneFileIsUpgradedInPlace) {
  // The version-1 schema's runs and steps, with one run and one step.
  sql(R"sql(
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (
  id INTEGER PRIMARY KEY,
  procedure_name TEXT NOT NULL, procedure_version TEXT NOT NULL,
  serial TEXT NOT NULL, station TEXT NOT NULL, operator TEXT NOT NULL,
  software_version TEXT NOT NULL,
  procedure_path TEXT NOT NULL, procedure_sha256 TEXT NOT NULL,
  rig_path TEXT NOT NULL, rig_sha256 TEXT NOT NULL,
  sensor_path TEXT NOT NULL, sensor_sha256 TEXT NOT NULL,
  calibration_date TEXT NOT NULL, command_line TEXT NOT NULL,
  started_utc TEXT NOT NULL, finished_utc TEXT,
  outcome TEXT NOT NULL DEFAULT 'RUNNING', message TEXT NOT NULL DEFAULT '');
CREATE TABLE steps (
  run_id INTEGER NOT NULL REFERENCES runs(id), step TEXT NOT NULL, attempt INTEGER NOT NULL,
  kind TEXT NOT NULL, outcome TEXT NOT NULL, message TEXT NOT NULL,
  started_ns INTEGER NOT NULL, finished_ns INTEGER,
  PRIMARY KEY (run_id, step, attempt));
INSERT INTO meta VALUES ('schema_version', '1');
INSERT INTO runs VALUES (1, 'old', '1', 'YPS-000009', 'st', 'op', '0.1.0', 'p.yaml', 'aa', 'r.yaml',
  'bb', 's.yaml', 'cc', '', 'ypsrig run', '2026-12-01T08:00:00.000Z', '2026-12-01T08:01:00.000Z',
  'PASS', '');
INSERT INTO steps VALUES (1, 'home', 1, 'home', 'PASS', '', 0, 10);
)sql");
  auto j = Journal::open(db());
  ASSERT_TRUE(j) << j.error().describe();
  EXPECT_EQ(*j->schema_version(), kSchemaVersion);
  auto run = j->run(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->identity.serial, "YPS-000009") << "the old run is still there";
  auto steps = j->steps(1);
  ASSERT_TRUE(steps);
  ASSERT_EQ(steps->size(), 1u);
  EXPECT_EQ((*steps)[0].step, "home");
  EXPECT_EQ((*steps)[0].section, "") << "unknown in version 1";
  // The new tables and columns work on the upgraded file; reopening is a no-op.
  StepRecord st;
  st.step = "acc";
  st.kind = "measure";
  st.section = "main";
  st.group = "main";
  ASSERT_TRUE(j->begin_step(1, st));
  ASSERT_TRUE(j->add_log(1, {"", 0, journal::LogLevel::kInfo, "acc", 1, "x"}));
  auto again = Journal::open(db());
  ASSERT_TRUE(again) << again.error().describe();
  EXPECT_EQ((*again->steps(1))[1].group, "main");
}

TEST_F(JournalModels, ANewerFileIsRefused) {
  { ASSERT_TRUE(Journal::open(db())); }
  sql("UPDATE meta SET value='" + std::to_string(kSchemaVersion + 1) +
      "' WHERE key='schema_version';");
  auto j = Journal::open(db());
  ASSERT_FALSE(j);
  EXPECT_EQ(j.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(j.error().message.find("newer"), std::string::npos) << j.error().message;
}

}  // namespace
}  // namespace ypsrig::rig::journal
