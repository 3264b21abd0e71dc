// `ypsrig run` end to end on the simulated rig: the shipped acceptance
// procedure PASSes for a calibrated sensor, FAILs (exit 1) with the right
// measurements failing when the sensor model is wrong, and refuses bad
// input (exit 2) before anything moves.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support/run_command.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kSrc = YPSRIG_SOURCE_DIR;

using Run = ypsrig::testing::CommandRun;
using ypsrig::testing::slurp;

Run ypsrig(const std::string& args) {
  return ypsrig::testing::run_ypsrig(args);
}

// A shell command line (for job control in a test).
Run ypsrig_sh(const std::string& line) {
  return ypsrig::testing::run_shell("sh -c '" + line + "' 2>&1");
}

class RunCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-run-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // sim.yaml with the sequencer's sensor model replaced by the world's
  // as-built sensor: what a calibration would have produced.
  std::string calibrated_rig() {
    std::string rig = slurp(kSrc + "/fixtures/rigs/sim.yaml");
    const auto at = rig.find("    sensor: yps-sim-as-built");
    std::istringstream block(rig.substr(at));
    std::ofstream sensor(dir_ / "as-built.yaml");
    for (std::string line; std::getline(block, line);) sensor << line.substr(4) << "\n";
    rig.replace(rig.find("sensor: ../sensors/yps-paper.yaml"),
                std::string("sensor: ../sensors/yps-paper.yaml").size(), "sensor: as-built.yaml");
    rig.replace(rig.find("positions: sim-ceiling-leds.csv"),
                std::string("positions: sim-ceiling-leds.csv").size(),
                "positions: " + kSrc + "/fixtures/rigs/sim-ceiling-leds.csv");
    std::ofstream(dir_ / "rig.yaml") << rig;
    return (dir_ / "rig.yaml").string();
  }
  nlohmann::json record(const std::string& output) {
    const auto at = output.find("record=");
    if (at == std::string::npos) return {};
    std::string path = output.substr(at + 7);
    path = path.substr(0, path.find_first_of(" \n"));
    return nlohmann::json::parse(slurp(path));
  }
  fs::path dir_;
};

const std::string kAcceptance = kSrc + "/procedures/acceptance.yaml";

TEST_F(RunCli, AcceptanceOfACalibratedSensorPasses) {
  const auto r = ypsrig("run " + kAcceptance + " --rig " + calibrated_rig() +
                        " --serial YPS-000001 --batch --out " + (dir_ / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("outcome=PASS"), std::string::npos) << r.output;
  const auto rec = record(r.output);
  EXPECT_EQ(rec["dut_id"], "YPS-000001");
  EXPECT_EQ(rec["metadata"]["procedure_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(rec["metadata"]["rig_sha256"].get<std::string>().size(), 64u);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "journal.db"));
}

TEST_F(RunCli, AnUncalibratedSensorFailsOnRegistrationAndAccuracy) {
  // sim.yaml measures with the nominal sensor; the world's is built with
  // ~0.1 mm / 0.1 deg errors, which the procedure must catch.
  const auto r = ypsrig("run " + kAcceptance + " --rig " + kSrc +
                        "/fixtures/rigs/sim.yaml --serial YPS-000002 --batch --out " +
                        (dir_ / "out").string());
  ASSERT_EQ(r.code, 1) << r.output;
  const auto rec = record(r.output);
  std::map<std::string, std::string> outcome;
  for (const auto& p : rec["phases"])
    for (const auto& m : p["measurements"])
      outcome[p["name"].get<std::string>() + "." + m["name"].get<std::string>()] = m["outcome"];
  EXPECT_EQ(outcome["registration.registration_rms_mm"], "FAIL");
  EXPECT_EQ(outcome["accuracy-low.point_error_mm"], "FAIL");
  EXPECT_EQ(outcome["accuracy-low.leds_seen"], "PASS") << "it still sees the LEDs";
  EXPECT_EQ(outcome["lights-and-dark.dark_level_counts"], "PASS");
}

TEST_F(RunCli, BadInputIsRefusedBeforeAnythingMoves) {
  std::ofstream(dir_ / "far.yaml") << "procedure: far\nversion: 1\nmain:\n"
                                      "  - measure: {poses: {list: [[0, 0, 500, 0]]}}\n";
  const auto r = ypsrig("run " + (dir_ / "far.yaml").string() + " --rig " + kSrc +
                        "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("far.yaml:4:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("soft limits [0, 200]"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out" / "journal.db")) << "no run was started";
}

TEST_F(RunCli, JournalSyncTakesFullOrNormalAndRefusesOtherValues) {
  std::ofstream(dir_ / "one.yaml") << "procedure: one\nversion: 1\nsetup:\n  - home: all\n"
                                      "main:\n  - measure: {poses: {list: [[0, 0, 60, 0]]}}\n";
  const std::string base = "run " + (dir_ / "one.yaml").string() + " --rig " + kSrc +
                           "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string();
  for (const char* mode : {"full", "normal"}) {
    const auto r = ypsrig(base + " --journal-sync " + mode);
    EXPECT_EQ(r.code, 0) << mode << "\n" << r.output;
  }
  const auto bad = ypsrig(base + " --journal-sync sometimes");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--journal-sync"), std::string::npos) << bad.output;
}

TEST_F(RunCli, BatchPromptWithoutAnswerIsAnError) {
  const auto r = ypsrig("run " + kAcceptance + " --rig " + kSrc +
                        "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("outcome=ERROR"), std::string::npos) << r.output;
}

TEST_F(RunCli, StopSignalTerminatesWithTeardownAndKeepsEveryPose) {
  // SIGTERM once the run is under way (SIGINT would do the same, but a shell
  // without job control starts background jobs with SIGINT ignored).
  // A long measure step (the sim rig measures a pose in ~2 ms: acceptance.yaml
  // would end before the signal), so the signal lands in main, never in the
  // teardown whose outcome is checked.
  const auto proc = dir_ / "long.yaml";
  std::ofstream(proc) << "procedure: long\nversion: 1\nsetup:\n  - home: all\nmain:\n"
                         "  - measure: {name: m, poses: {random: {count: 20000, seed: 3, inside: "
                         "field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], yaw_deg: "
                         "[-170, 170]}}, limits: {point_error_mm: {stat: p95, max: 1000}}}\n"
                         "teardown:\n  - name: lights-off\n    leds: off\n  - name: park\n"
                         "    home: all\n";
  const std::string db = (dir_ / "out" / "journal.db").string();
  const auto r =
      ypsrig_sh("( " + std::string(YPSRIG_EXE) + " run " + proc.string() + " --rig " +
                calibrated_rig() + " --serial YPS-000004 --batch --out " + (dir_ / "out").string() +
                " & p=$!; "
                // Until a few poses are in the WAL (bounded: 200 x 50 ms).
                "for i in $(seq 200); do [ $(stat -c %s " +
                db +
                "-wal 2>/dev/null || "
                "echo 0) -gt 200000 ] && break; sleep 0.05; done; "
                "kill -TERM $p; wait $p )");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("outcome=ABORTED"), std::string::npos) << r.output;
  auto j = ypsrig::rig::journal::Journal::open(db);
  ASSERT_TRUE(j);
  const auto steps = j->steps(1);
  ASSERT_TRUE(steps);
  ASSERT_FALSE(steps->empty());
  EXPECT_EQ(steps->back().step, "park") << "teardown ran";
  EXPECT_EQ(steps->back().outcome, ypsrig::rig::journal::Outcome::kPass)
      << steps->back().message << "\n"
      << r.output;
  EXPECT_GT(*j->pose_count(1), 0) << "what was measured before the stop is kept";
}

}  // namespace
