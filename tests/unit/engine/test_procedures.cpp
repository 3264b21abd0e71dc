// Procedure-level tests: every shipped procedure runs on the simulated rig
// through `ypsrig run`. Calibration then acceptance (the demo's chain) PASSes;
// a sensor built badly (a tilted unit) measured with a good sensor's
// calibration FAILs acceptance on accuracy while it still sees every LED.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support/run_command.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kSrc = YPSRIG_SOURCE_DIR;
const std::string kSim = kSrc + "/fixtures/rigs/sim.yaml";

using Exec = ypsrig::testing::CommandRun;
using ypsrig::testing::slurp;

Exec shell(const std::string& cmd) {
  return ypsrig::testing::run_shell(cmd);
}

Exec ypsrig(const std::string& args) {
  return ypsrig::testing::run_ypsrig(args);
}

nlohmann::json record(const std::string& output) {
  const auto at = output.find("record=");
  if (at == std::string::npos) return {};
  std::string path = output.substr(at + 7);
  path = path.substr(0, path.find_first_of(" \n"));
  return nlohmann::json::parse(slurp(path));
}

// step.measurement -> PASS / FAIL
std::map<std::string, std::string> outcomes(const nlohmann::json& rec) {
  std::map<std::string, std::string> out;
  for (const auto& s : rec["steps"])
    for (const auto& m : s.value("measurements", nlohmann::json::array()))
      out[s["step"].get<std::string>() + "." + m["name"].get<std::string>()] = m["outcome"];
  return out;
}

class Procedures : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-proc-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Exec run(const std::string& procedure, const std::string& rig, const std::string& extra = "") {
    return ypsrig("run " + kSrc + "/procedures/" + procedure + " --rig " + rig +
                  " --serial YPS-000001 --batch --out " + (dir_ / "out").string() + " " + extra);
  }
  // sim.yaml with the as-built sensor's unit 0 tilted by `alpha_deg` more.
  std::string tilted_rig(const std::string& alpha_deg) {
    std::string rig = slurp(kSim);
    const std::string unit0 = "alpha_deg: 0.08";
    rig.replace(rig.find(unit0), unit0.size(), "alpha_deg: " + alpha_deg);
    const std::string leds = "positions: sim-ceiling-leds.csv";
    rig.replace(rig.find(leds), leds.size(),
                "positions: " + kSrc + "/fixtures/rigs/sim-ceiling-leds.csv");
    const std::string sensor = "sensor: ../sensors/yps-paper.yaml";
    rig.replace(rig.find(sensor), sensor.size(),
                "sensor: " + kSrc + "/fixtures/sensors/yps-paper.yaml");
    std::ofstream(dir_ / "tilted.yaml") << rig;
    return (dir_ / "tilted.yaml").string();
  }
  fs::path dir_;
};

TEST_F(Procedures, CalibrationThenAcceptancePasses) {
  const auto cal = run("calibration.yaml", kSim);
  ASSERT_EQ(cal.code, 0) << cal.output;
  const fs::path file = dir_ / "out" / "calibration.yaml";
  ASSERT_TRUE(fs::exists(file)) << "the calibrate step's output goes into --out";
  const auto crec = record(cal.output);
  EXPECT_EQ(crec["calibration"]["file"], file.string());
  EXPECT_EQ(crec["calibration"]["units"].size(), 3u);
  EXPECT_TRUE(crec["calibration"]["joint_mount_base"].get<bool>()) << "the plan has yaw diversity";

  const auto acc = run("acceptance.yaml", kSim, "--calibration " + file.string());
  ASSERT_EQ(acc.code, 0) << acc.output;
  const auto rec = record(acc.output);
  EXPECT_EQ(rec["outcome"], "PASS");
  EXPECT_FALSE(rec["identity"]["calibration_date"].get<std::string>().empty());
}

TEST_F(Procedures, ATiltedUnitFailsAcceptanceOnAccuracy) {
  // The good sensor's calibration, then a unit whose lens is tilted by 1 deg
  // more (a bad assembly): the model no longer describes the sensor.
  ASSERT_EQ(run("calibration.yaml", kSim).code, 0);
  const auto r = run("acceptance.yaml", tilted_rig("1.08"),
                     "--calibration " + (dir_ / "out" / "calibration.yaml").string());
  ASSERT_EQ(r.code, 1) << r.output;
  auto o = outcomes(record(r.output));
  EXPECT_EQ(o["accuracy-low.point_error_mm"], "FAIL");
  EXPECT_EQ(o["accuracy-high.point_error_mm"], "FAIL");
  EXPECT_EQ(o["accuracy-low.leds_seen"], "PASS") << "it still sees the LEDs";
  EXPECT_EQ(o["lights-and-dark.dark_level_counts"], "PASS");
}

TEST_F(Procedures, FovSurveyRuns) {
  const auto r = run("fov-survey.yaml", kSim);
  ASSERT_EQ(r.code, 0) << r.output;
  auto o = outcomes(record(r.output));
  EXPECT_EQ(o["survey.leds_seen"], "PASS");
  EXPECT_EQ(o["survey.valid_poses"], "PASS");
}

TEST_F(Procedures, NightlyRegressionCalibratesInSetupAndPasses) {
  const auto r = run("nightly-regression.yaml", kSim);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rec = record(r.output);
  EXPECT_TRUE(rec["calibration"]["file"].get<std::string>().empty()) << "kept in the run only";
  EXPECT_EQ(outcomes(rec)["accuracy.point_error_mm"], "PASS");
}

// Relative agreement of a resumed run's values with an uninterrupted run's:
// the poses before the resume point come from the journal (identical), those
// after it see fresh simulated noise (the sim world's noise streams count
// captures per process), so the maxima agree to the noise level, not bitwise.
constexpr double kResumeRelTolerance = 0.3;
constexpr double kResumeAbsTolerance = 0.05;  // mm / px / deg near zero

TEST_F(Procedures, ResumeContinuesAndMatchesAnUninterruptedRun) {
  const std::string proc = kSrc + "/procedures/nightly-regression.yaml";
  const auto full =
      ypsrig("run " + proc + " --rig " + kSim + " --batch --out " + (dir_ / "full").string());
  ASSERT_EQ(full.code, 0) << full.output;
  const std::string out = (dir_ / "cut").string();
  const std::string db = out + "/journal.db";
  // Stop (SIGTERM: teardown runs) once some poses are in the WAL (bounded).
  const std::string line = "( " + std::string(YPSRIG_EXE) + " run " + proc + " --rig " + kSim +
                           " --batch --out " + out +
                           " & p=$!; for i in $(seq 200); do [ $(stat -c %s " + db +
                           "-wal 2>/dev/null || echo 0) -gt 100000 ] && break; sleep 0.05; done; "
                           "kill -TERM $p; wait $p )";
  const auto cut = shell("sh -c '" + line + "' 2>&1");
  std::int64_t cut_poses = 0;
  {
    auto j = ypsrig::rig::journal::Journal::open(db);
    ASSERT_TRUE(j);
    cut_poses = *j->pose_count(1);
  }
  ASSERT_GT(cut_poses, 0) << cut.output;
  ASSERT_NE(cut.output.find("outcome=ABORTED"), std::string::npos)
      << "stopped before its end: " << cut.output;
  const auto resumed =
      ypsrig("run " + proc + " --rig " + kSim + " --batch --out " + out + " --resume 1");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("poses from the journal"), std::string::npos) << resumed.output;

  auto j = ypsrig::rig::journal::Journal::open(db);
  auto jf = ypsrig::rig::journal::Journal::open((dir_ / "full" / "journal.db").string());
  ASSERT_TRUE(j && jf);
  EXPECT_EQ(*j->pose_count(2), *jf->pose_count(1)) << "the resumed run's record is complete";

  const auto a = record(full.output), b = record(resumed.output);
  std::map<std::string, double> va, vb;
  for (const auto& [rec, v] : {std::pair{&a, &va}, std::pair{&b, &vb}})
    for (const auto& s : (*rec)["steps"])
      for (const auto& m : s.value("measurements", nlohmann::json::array()))
        (*v)[s["step"].get<std::string>() + "." + m["name"].get<std::string>()] =
            m["value"].is_null() ? -1.0 : m["value"].get<double>();
  EXPECT_EQ(outcomes(a), outcomes(b));
  ASSERT_EQ(va.size(), vb.size());
  for (const auto& [k, x] : va)
    EXPECT_NEAR(vb[k], x, kResumeAbsTolerance + kResumeRelTolerance * std::abs(x)) << k;
}

}  // namespace
