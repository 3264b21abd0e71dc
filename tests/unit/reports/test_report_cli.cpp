// `ypsrig report` end to end: a failing acceptance run on the simulated rig
// (the nominal sensor model against the as-built world) is rendered from the
// journal in every format; the run's own record is the canonical one; the
// JSON record re-renders identically; JUnit validates; bad input exits 2.
#include <gtest/gtest.h>
#include <unistd.h>

#include <sqlite3.h>
#include <map>
#include <nlohmann/json.hpp>

#include "report_test_util.hpp"
#include "support/paths.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {
namespace {

namespace fs = std::filesystem;
using ypsrig::test::kSourceDir;

testing::CommandResult ypsrig(const std::string& args) {
  return testing::run_command(std::string(YPSRIG_EXE) + " " + args);
}

class ReportCli : public ::testing::Test {
 protected:
  // One failing run for the whole suite (the sim run is the slow part).
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("ypsrig-report-cli-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    run_ = ypsrig("run " + kSourceDir + "/procedures/acceptance.yaml --rig " + kSourceDir +
                  "/fixtures/rigs/sim.yaml --serial YPS-000002 --station bench-7 --batch --out " +
                  (dir_ / "out").string());
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { ASSERT_EQ(run_.code, 1) << "expected a FAIL run: " << run_.output; }
  static std::string db() { return " --db " + (dir_ / "out" / "journal.db").string(); }
  static fs::path dir_;
  static testing::CommandResult run_;
};
fs::path ReportCli::dir_;
testing::CommandResult ReportCli::run_;

TEST_F(ReportCli, JsonFromTheJournalDescribesTheRun) {
  const auto r = ypsrig("report 1 --format json -o " + (dir_ / "a.json").string() + db());
  ASSERT_EQ(r.code, 0) << r.output;
  const Record rec = from_json(testing::slurp(dir_ / "a.json"));
  EXPECT_EQ(rec.dut_id, "YPS-000002");
  EXPECT_EQ(rec.station_id, "bench-7");
  EXPECT_EQ(rec.outcome, Outcome::kFail);
  EXPECT_EQ(rec.metadata.at("procedure_sha256").size(), 64u);
  EXPECT_GE(rec.end_time_millis, rec.start_time_millis);
  std::size_t poses = 0, failed = 0, residuals = 0;
  for (const auto& p : rec.phases) {
    poses += p.poses.size();
    for (const auto& m : p.measurements) failed += m.outcome == Outcome::kFail;
    for (const auto& s : p.poses)
      for (const auto& o : s.observations) residuals += std::isfinite(o.residual_px);
  }
  EXPECT_GT(poses, 0u);
  EXPECT_GT(failed, 0u);
  EXPECT_GT(residuals, 0u) << "residuals with the run's sensor model at the solved poses";
  EXPECT_EQ(rec.leds_world_mm.size(), 25u);
  EXPECT_EQ(rec.sensor_units.size(), 3u);
  ASSERT_EQ(rec.sensor_models.size(), 1u);
  EXPECT_EQ(rec.sensor_models[0].source, "rig") << "no calibration: the nominal sensor";
  EXPECT_EQ(rec.sensor_models[0].sha256, rec.metadata.at("sensor_sha256"));
  EXPECT_EQ(rec.metadata.at("calibration_source"), "rig");
  ASSERT_GE(rec.placements.size(), 2u);
  EXPECT_EQ(rec.placements[0].source, "rig");
  EXPECT_EQ(rec.placements[1].source, "register");
  EXPECT_EQ(rec.attachments.size(), 3u) << "procedure, rig, sensor";
}

TEST_F(ReportCli, TheRunsRecordIsTheCanonicalRecord) {
  const auto r = ypsrig("report 1 --format json --no-files" + db());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(testing::slurp(dir_ / "out" / "run-1.json"), r.output)
      << "ypsrig run writes what ypsrig report renders, from the journal alone";
}

TEST_F(ReportCli, GroupsAndLogRecordsComeFromTheJournal) {
  const auto r = ypsrig("report 1 --format json --no-files" + db());
  ASSERT_EQ(r.code, 0) << r.output;
  const Record rec = from_json(r.output);
  std::map<std::string, std::string> group;
  for (const auto& p : rec.phases) group[p.name] = p.group;
  EXPECT_EQ(group["home"], "setup");
  EXPECT_EQ(group["registration"], "main");
  EXPECT_EQ(group["repeatability"], "main.repeatability-group");
  EXPECT_EQ(group["park"], "teardown");
  bool prompt = false, failed = false;
  for (const auto& l : rec.log_records) {
    prompt |= l.level == reports::LogLevel::kInfo &&
              l.message.find("answer 'YPS-000002'") != std::string::npos;
    failed |= l.level == reports::LogLevel::kWarning &&
              l.message.find("accuracy-low") != std::string::npos;
  }
  EXPECT_TRUE(prompt) << "the serial prompt and its answer are logged";
  EXPECT_TRUE(failed) << "the failing step is logged";
  const auto j = nlohmann::json::parse(r.output);
  // OpenHTF's numeric levels: the first record is acceptance.yaml's WARNING
  // (30) of a rig without a qualification, then INFO (20) ones.
  EXPECT_EQ(j["log_records"][0]["level"], 30) << j["log_records"][0].dump();
  EXPECT_NE(j["log_records"][0]["message"].get<std::string>().find("no qualification"),
            std::string::npos);
  EXPECT_EQ(j["log_records"][1]["level"], 20);
}

TEST_F(ReportCli, RecordFileRendersTheSameAsTheJournal) {
  ASSERT_EQ(ypsrig("report 1 -o " + (dir_ / "b.json").string() + db()).code, 0);
  const auto again =
      ypsrig("report " + (dir_ / "b.json").string() + " -o " + (dir_ / "c.json").string());
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(testing::slurp(dir_ / "b.json"), testing::slurp(dir_ / "c.json"));
  for (const char* f : {"html", "junit", "csv"}) {
    const auto a = ypsrig(std::string("report 1 --format ") + f + db());
    const auto b = ypsrig(std::string("report ") + (dir_ / "b.json").string() + " --format " + f);
    ASSERT_EQ(a.code, 0) << a.output;
    EXPECT_EQ(a.output, b.output) << f;
  }
}

TEST_F(ReportCli, RenderingTwiceGivesTheSameBytes) {
  const auto a = ypsrig("report 1 --format html" + db());
  const auto b = ypsrig("report 1 --format html" + db());
  ASSERT_EQ(a.code, 0) << a.output;
  EXPECT_EQ(a.output, b.output);
}

TEST_F(ReportCli, JunitOfTheFailingRunValidates) {
  if (testing::run_command("xmllint --version").code != 0) GTEST_SKIP() << "xmllint missing";
  const fs::path xml = dir_ / "run.xml";
  ASSERT_EQ(ypsrig("report 1 --format junit -o " + xml.string() + db()).code, 0);
  const auto v = testing::run_command("xmllint --noout --schema " + kSourceDir +
                                      "/tests/data/junit-10.xsd " + xml.string());
  EXPECT_EQ(v.code, 0) << v.output;
  EXPECT_NE(testing::slurp(xml).find("<failure "), std::string::npos);
}

TEST_F(ReportCli, BadInputExitsTwoWithAClearMessage) {
  const auto unknown = ypsrig("report 99" + db());
  EXPECT_EQ(unknown.code, 2) << unknown.output;
  EXPECT_NE(unknown.output.find("99"), std::string::npos) << unknown.output;
  testing::write_file(dir_ / "junk.json", "{\"run\": 1}");
  const auto junk = ypsrig("report " + (dir_ / "junk.json").string());
  EXPECT_EQ(junk.code, 2) << junk.output;
  EXPECT_NE(junk.output.find("format"), std::string::npos) << junk.output;
  const auto neither = ypsrig("report no-such-thing" + db());
  EXPECT_EQ(neither.code, 2) << neither.output;
}

// A step that overran its timeout and the steps the run never reached, from
// a real journal: TIMEOUT (OpenHTF's test outcome, a null phase result),
// SKIP phases, JUnit <skipped>; the input files by absolute path with the
// SHA-1 OpenHTF wants.
TEST(ReportCliTimeout, TimedOutAndNeverRunStepsFromTheJournal) {
  const fs::path dir =
      fs::temp_directory_path() / ("ypsrig-report-timeout-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path proc = dir / "slow.yaml";
  testing::write_file(proc,
                      "procedure: slow\nversion: 1\n"
                      "main:\n"
                      "  - name: slow\n    wait: 2\n    timeout_s: 0.5\n"
                      "  - measure: {name: never, poses: {list: [[10, -10, 80, 30]]},\n"
                      "              limits: {leds_seen: {min: 3}}}\n"
                      "teardown:\n  - leds: off\n");
  const auto run =
      ypsrig("run " + proc.string() + " --rig " + kSourceDir +
             "/fixtures/rigs/sim.yaml --serial YPS-000009 --batch --out " + (dir / "out").string());
  ASSERT_EQ(run.code, 3) << "a timeout is an error: " << run.output;
  const std::string db = " --db " + (dir / "out" / "journal.db").string();
  const auto report = ypsrig("report 1 --format json" + db);
  ASSERT_EQ(report.code, 0) << report.output;
  const Record rec = from_json(report.output);
  EXPECT_EQ(rec.outcome, Outcome::kTimeout);
  std::map<std::string, const Phase*> by_name;
  for (const auto& p : rec.phases) by_name[p.name] = &p;
  ASSERT_TRUE(by_name.contains("slow") && by_name.contains("never"))
      << report.output.substr(0, 2000);
  EXPECT_EQ(by_name["slow"]->outcome, Outcome::kTimeout);
  EXPECT_EQ(by_name["never"]->outcome, Outcome::kSkip);
  EXPECT_TRUE(by_name["never"]->never_ran());
  const auto j = nlohmann::json::parse(report.output);
  EXPECT_EQ(j["outcome"], "TIMEOUT");
  for (const auto& p : j["phases"])
    if (p["name"] == "slow") {
      EXPECT_TRUE(p["result"]["phase_result"].is_null()) << p["result"];
    }

  // The inputs by absolute path, with the SHA-1 of the file as it is.
  EXPECT_EQ(rec.metadata.at("procedure_path"), proc.string());
  const auto sha1 = testing::run_command("sha1sum " + proc.string());
  for (const auto& a : rec.attachments) {
    if (a.name != "procedure") continue;
    EXPECT_EQ(a.path, proc.string());
    EXPECT_EQ(a.sha1, sha1.output.substr(0, 40));
  }

  const auto junit = ypsrig("report 1 --format junit" + db);
  ASSERT_EQ(junit.code, 0) << junit.output;
  EXPECT_NE(junit.output.find("<error type=\"TIMEOUT\""), std::string::npos) << junit.output;
  EXPECT_NE(junit.output.find("name=\"never\" time=\"0.000\">\n      <skipped"), std::string::npos)
      << junit.output;
  fs::remove_all(dir);
}

// A foreign SQLite file given as --db is refused and left byte for byte as it
// was: no ypsrig tables, no schema upgrade, no switch to WAL (issue 13 item 16).
TEST(ReportForeignDatabase, IsRefusedAndLeftUntouched) {
  const fs::path dir =
      fs::temp_directory_path() / ("ypsrig-report-foreign-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path db = dir / "other.sqlite";
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h,
                         "CREATE TABLE accounts (id INTEGER, name TEXT);"
                         "INSERT INTO accounts VALUES (1, 'someone else');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  const std::string before = testing::slurp(db);

  const auto r = ypsrig("report 1 --db " + db.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("is not a ypsrig journal"), std::string::npos) << r.output;
  EXPECT_EQ(testing::slurp(db), before) << "the foreign database was modified";
  EXPECT_FALSE(fs::exists(dir / "other.sqlite-wal"));

  ASSERT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(h, "PRAGMA journal_mode;", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "delete");
  sqlite3_finalize(st);
  sqlite3_close(h);

  // Not SQLite at all: the same refusal, the same bytes.
  testing::write_file(dir / "notes.db", "just some text, not a database\n");
  const auto t = ypsrig("report 1 --db " + (dir / "notes.db").string());
  EXPECT_EQ(t.code, 2) << t.output;
  EXPECT_EQ(testing::slurp(dir / "notes.db"), "just some text, not a database\n");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ypsrig::reports
