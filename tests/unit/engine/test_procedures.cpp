// Procedure-level tests: every shipped procedure runs on the simulated rig
// through `ypsrig run`, read back from the canonical run record (OUT/run-N.json,
// reports/record.hpp). Calibration then acceptance (the demo's chain) PASSes;
// a sensor built badly (a tilted unit) measured with a good sensor's
// calibration FAILs acceptance on accuracy while it still sees every LED; a
// rig with a dead ceiling LED FAILs acceptance on its LED check only.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "support/child_process.hpp"
#include "support/paths.hpp"
#include "support/run_command.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace {

namespace fs = std::filesystem;
using ypsrig::test::kSourceDir;
const std::string kSim = kSourceDir + "/fixtures/rigs/sim.yaml";

using Exec = ypsrig::testing::CommandRun;
using ypsrig::testing::slurp;

Exec ypsrig_exec(const std::string& args) {
  return ypsrig::testing::run_ypsrig(args);
}

nlohmann::json record(const std::string& output) {
  const auto at = output.find("record=");
  if (at == std::string::npos) return {};
  std::string path = output.substr(at + 7);
  path = path.substr(0, path.find_first_of(" \n"));
  return nlohmann::json::parse(slurp(path));
}

// step.measurement -> PASS / FAIL (of the step's last attempt)
std::map<std::string, std::string> outcomes(const nlohmann::json& rec) {
  std::map<std::string, std::string> out;
  for (const auto& p : rec["phases"])
    for (const auto& m : p["measurements"])
      out[p["name"].get<std::string>() + "." + m["name"].get<std::string>()] = m["outcome"];
  return out;
}

// The sensor models of a record that a calibrate step produced.
std::vector<nlohmann::json> calibrate_results(const nlohmann::json& rec) {
  std::vector<nlohmann::json> out;
  for (const auto& m : rec["ypsrig"]["sensor_models"])
    if (m["source"] == "calibrate") out.push_back(m);
  return out;
}

// Image residual RMS of a calibrated sensor at its solved poses: the peak
// finder's noise is ~0.03 px on the sim rig; a wrong model gives pixels.
constexpr double kResidualRmsPx = 0.1;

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
    return ypsrig_exec("run " + kSourceDir + "/procedures/" + procedure + " --rig " + rig +
                       " --serial YPS-000001 --batch --out " + (dir_ / "out").string() + " " +
                       extra);
  }
  // sim.yaml (its relative paths made absolute) with `from` replaced by `to`.
  std::string sim_variant(const std::string& name, const std::string& from, const std::string& to) {
    std::string rig = slurp(kSim);
    rig.replace(rig.find(from), from.size(), to);
    const std::string leds = "positions: sim-ceiling-leds.csv";
    rig.replace(rig.find(leds), leds.size(),
                "positions: " + kSourceDir + "/fixtures/rigs/sim-ceiling-leds.csv");
    const std::string sensor = "sensor: ../sensors/yps-paper.yaml";
    rig.replace(rig.find(sensor), sensor.size(),
                "sensor: " + kSourceDir + "/fixtures/sensors/yps-paper.yaml");
    std::ofstream(dir_ / name) << rig;
    return (dir_ / name).string();
  }
  // sim.yaml with the as-built sensor's unit 0 tilted by `alpha_deg` more.
  std::string tilted_rig(const std::string& alpha_deg) {
    return sim_variant("tilted.yaml", "alpha_deg: 0.08", "alpha_deg: " + alpha_deg);
  }
  fs::path dir_;
};

TEST_F(Procedures, CalibrationThenAcceptancePasses) {
  const auto cal = run("calibration.yaml", kSim);
  ASSERT_EQ(cal.code, 0) << cal.output;
  const fs::path file = dir_ / "out" / "calibration.yaml";
  ASSERT_TRUE(fs::exists(file)) << "the calibrate step's output goes into --out";
  const auto crec = record(cal.output);
  const auto results = calibrate_results(crec);
  ASSERT_EQ(results.size(), 1u) << "the calibrate step's result is in the record";
  EXPECT_EQ(results[0]["path"], file.string());
  EXPECT_EQ(results[0]["units"].size(), 3u);
  EXPECT_TRUE(results[0]["joint_mount_base"].get<bool>()) << "the plan has yaw diversity";
  EXPECT_EQ(crec["ypsrig"]["sensor_models"][0]["source"], "rig")
      << "it started from the nominal sensor";

  const auto acc = run("acceptance.yaml", kSim, "--calibration " + file.string());
  ASSERT_EQ(acc.code, 0) << acc.output;
  const auto rec = record(acc.output);
  EXPECT_EQ(rec["outcome"], "PASS");
  EXPECT_FALSE(rec["metadata"]["calibration_date"].get<std::string>().empty());
  EXPECT_EQ(rec["ypsrig"]["sensor_models"][0]["source"], "calibration");
  EXPECT_EQ(rec["ypsrig"]["sensor_models"][0]["path"], file.string());
  // The image residuals are computed with the calibration the run measured
  // with (the nominal sensor would give 10-25 px on this as-built sensor).
  double sq = 0;
  std::size_t n = 0;
  for (const auto& p : rec["phases"])
    if (p["ypsrig"]["kind"] == "measure")
      for (const auto& pose : p["ypsrig"]["poses"])
        for (const auto& o : pose["observations"])
          if (!o["residual_px"].is_null()) {
            sq += o["residual_px"].get<double>() * o["residual_px"].get<double>();
            ++n;
          }
  ASSERT_GT(n, 100u);
  EXPECT_LT(std::sqrt(sq / double(n)), kResidualRmsPx);
}

TEST_F(Procedures, TheRigFilesCalibrationIsMeasuredWithAndValidated) {
  ASSERT_EQ(run("calibration.yaml", kSim).code, 0);
  const std::string cal = (dir_ / "out" / "calibration.yaml").string();
  const auto rig = sim_variant("calibrated.yaml", "mount: {xyz: [0, 0, 85]",
                               "calibration: " + cal + "\nmount: {xyz: [0, 0, 85]");
  EXPECT_EQ(ypsrig_exec("validate " + rig).code, 0);
  const auto r = run("acceptance.yaml", rig);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rec = record(r.output);
  EXPECT_EQ(rec["ypsrig"]["sensor_models"][0]["source"], "calibration");
  EXPECT_EQ(rec["ypsrig"]["sensor_models"][0]["path"], cal);
  EXPECT_EQ(rec["metadata"]["calibration_path"], cal);

  const auto bad = sim_variant("missing.yaml", "mount: {xyz: [0, 0, 85]",
                               "calibration: no-such-calibration.yaml\nmount: {xyz: [0, 0, 85]");
  const auto v = ypsrig_exec("validate " + bad);
  EXPECT_EQ(v.code, 2) << v.output;
  EXPECT_NE(v.output.find("missing.yaml:"), std::string::npos) << v.output;
  EXPECT_NE(v.output.find("calibration"), std::string::npos) << v.output;
}

TEST_F(Procedures, ADeadCeilingLedFailsAcceptanceOnTheLedCheckOnly) {
  // A good sensor, calibrated, on a rig whose centre LED (L13, straight above
  // home) is dead. The led-bank check at home flashes every LED the model
  // predicts visible: L13 gives no line image, so its peak SNR (min over LEDs
  // and units) FAILs. The sensor is fine: every pose still sees >= 3 other
  // LEDs, so registration, accuracy and repeatability PASS — the failure
  // points at the rig's lights, not at the sensor.
  ASSERT_EQ(run("calibration.yaml", kSim).code, 0);
  const auto r = run("acceptance.yaml",
                     sim_variant("dead-led.yaml", "positions: sim-ceiling-leds.csv",
                                 "positions: sim-ceiling-leds.csv\n  faults: {L13: {kind: dead}}"),
                     "--calibration " + (dir_ / "out" / "calibration.yaml").string());
  ASSERT_EQ(r.code, 1) << r.output;
  const auto o = outcomes(record(r.output));
  EXPECT_EQ(o.at("led-bank.peak_snr"), "FAIL");
  std::size_t passing = 0;
  for (const auto& [name, outcome] : o) {
    if (name == "led-bank.peak_snr") continue;
    EXPECT_EQ(outcome, "PASS") << name;
    ++passing;
  }
  EXPECT_GE(passing, 12u) << "the other measurements were made";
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

// The dynamic procedure (a track step on a Lissajous path after a joint
// calibration) passes on the sim rig, and fails a unit whose line-set
// timestamps are 2 ms late — on the timestamp offset, which the fit recovers
// (measured: -0.12 ms on the sim rig, 1.88 ms with the skew; the fit's
// spread on this path is ~0.1 ms).
constexpr double kOffsetToleranceMs = 0.4;
// The run's poses against `ypsrig track` replaying its flashes after 1 s.
constexpr double kReplayToleranceMm = 0.1;

TEST_F(Procedures, DynamicPassesAndFailsAUnitWithSkewedTimestamps) {
  auto r = run("dynamic.yaml", kSim);
  ASSERT_EQ(r.code, 0) << r.output;
  auto rec = record(r.output);
  auto o = outcomes(rec);
  for (const char* m : {"dynamic_position_error_mm", "dynamic_attitude_error_deg", "latency_ms",
                        "timestamp_offset_ms", "track_rejected_flashes"})
    EXPECT_EQ(o[std::string("lissajous.") + m], "PASS") << m;
  auto value = [](const nlohmann::json& rc, const std::string& name) {
    for (const auto& p : rc["phases"])
      if (p["name"] == "lissajous")
        for (const auto& m : p["measurements"])
          if (m["name"] == name) return m["measured_value"].get<double>();
    return std::nan("");
  };
  EXPECT_NEAR(value(rec, "timestamp_offset_ms"), 0.0, kOffsetToleranceMs);
  // The per-flash file is attached and has one row per flash.
  bool attached = false;
  for (const auto& p : rec["phases"])
    if (p["name"] == "lissajous")
      attached = p["attachments"].contains("lissajous-1.track.csv");
  EXPECT_TRUE(attached) << "the per-flash file is the track phase's attachment";
  std::ifstream csv(dir_ / "out" / "lissajous-1.track.csv");
  std::string line;
  int rows = -1;
  while (std::getline(csv, line)) ++rows;
  EXPECT_GT(rows, 500) << "10.5 s at 50 flashes/s";
  // Its first columns replay offline through `ypsrig track` with the run's
  // calibration: the same poses once both filters have settled (they start
  // from different priors; measured 0.013 mm apart after 1 s).
  const fs::path replay = dir_ / "replay.csv";
  const auto tr = ypsrig_exec("track --calibration " + (dir_ / "out" / "calibration.yaml").string() +
                              " --leds " + kSourceDir + "/fixtures/rigs/sim-ceiling-leds.csv" +
                              " --observations " + (dir_ / "out" / "lissajous-1.track.csv").string() +
                              " -o " + replay.string());
  ASSERT_EQ(tr.code, 0) << tr.output;
  {
    std::ifstream a(dir_ / "out" / "lissajous-1.track.csv"), b(replay);
    std::string la, lb;
    std::getline(a, la);
    std::getline(b, lb);
    auto fields = [](const std::string& l) {
      std::vector<std::string> f;
      std::stringstream ss(l);
      for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
      return f;
    };
    // run: t_s,led,u1,u2,u3,x,y,z,...; replay: t_s,x,y,z,...
    double worst = 0;
    int compared = 0;
    while (std::getline(a, la) && std::getline(b, lb)) {
      const auto fa = fields(la), fb = fields(lb);
      if (std::stod(fa[0]) < 1.0 || fa[5] == "nan" || fb[1] == "nan") continue;
      double d2 = 0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(std::stod(fa[5 + k]) - std::stod(fb[1 + k]), 2);
      worst = std::max(worst, std::sqrt(d2));
      ++compared;
    }
    EXPECT_GT(compared, 400);
    EXPECT_LT(worst, kReplayToleranceMm);
  }

  // The JUnit carries the track step's measurements.
  const auto junit = ypsrig_exec("report 1 --db " + (dir_ / "out" / "journal.db").string() +
                                 " --format junit -o " + (dir_ / "junit.xml").string());
  ASSERT_EQ(junit.code, 0) << junit.output;
  const std::string xml = slurp((dir_ / "junit.xml").string());
  for (const char* m : {"dynamic_position_error_mm", "latency_ms", "timestamp_offset_ms"})
    EXPECT_NE(xml.find(m), std::string::npos) << m;

  const std::string skewed = sim_variant("skewed.yaml", "master_clock_hz: 2.0e6}",
                                         "master_clock_hz: 2.0e6, timestamp_skew_ms: 2}");
  fs::remove_all(dir_ / "out");
  r = run("dynamic.yaml", skewed);
  ASSERT_EQ(r.code, 1) << r.output;
  rec = record(r.output);
  o = outcomes(rec);
  EXPECT_EQ(o["lissajous.timestamp_offset_ms"], "FAIL");
  EXPECT_NEAR(value(rec, "timestamp_offset_ms"), 2.0, kOffsetToleranceMs);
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
  const auto results = calibrate_results(rec);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_TRUE(results[0]["path"].get<std::string>().empty()) << "kept in the run only";
  EXPECT_EQ(outcomes(rec)["accuracy.point_error_mm"], "PASS");
}

// Relative agreement of a resumed run's values with an uninterrupted run's:
// the poses before the resume point come from the journal (identical), those
// after it see fresh simulated noise (the sim world's noise streams count
// captures per process), so the maxima agree to the noise level, not bitwise.
constexpr double kResumeRelTolerance = 0.3;
constexpr double kResumeAbsTolerance = 0.05;  // mm / px / deg near zero

TEST_F(Procedures, ResumeContinuesAndMatchesAnUninterruptedRun) {
  const std::string proc = kSourceDir + "/procedures/nightly-regression.yaml";
  const auto full =
      ypsrig_exec("run " + proc + " --rig " + kSim + " --batch --out " + (dir_ / "full").string());
  ASSERT_EQ(full.code, 0) << full.output;
  const std::string out = (dir_ / "cut").string();
  const std::string db = out + "/journal.db";
  // Stop (SIGTERM: teardown runs) once some poses are in the journal. The
  // whole run takes ~0.2 s, so the journal is polled from here every
  // millisecond (read-only) rather than through a `ypsrig report` process.
  const auto cut_log = dir_ / "cut.out";
  ypsrig::testing::ChildProcess run(
      {YPSRIG_EXE, "run", proc, "--rig", kSim, "--batch", "--out", out}, cut_log);
  constexpr auto kPoseWait = std::chrono::seconds(20);  // bounded; the run's first pose comes in ms
  const auto give_up = std::chrono::steady_clock::now() + kPoseWait;
  while (std::chrono::steady_clock::now() < give_up) {
    if (std::filesystem::exists(db)) {
      auto r = ypsrig::rig::journal::Journal::open_read_only(db);
      if (r) {
        const auto n = r->pose_count(1);
        if (n && *n > 0) break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ::kill(run.pid(), SIGTERM);
  ASSERT_TRUE(run.wait(std::chrono::seconds(30)).has_value()) << "the run did not end";
  const std::string cut_output = ypsrig::testing::slurp(cut_log);
  std::int64_t cut_poses = 0;
  {
    auto j = ypsrig::rig::journal::Journal::open(db);
    ASSERT_TRUE(j);
    cut_poses = *j->pose_count(1);
  }
  ASSERT_GT(cut_poses, 0) << cut_output;
  ASSERT_NE(cut_output.find("outcome=ABORTED"), std::string::npos)
      << "stopped before its end: " << cut_output;
  const auto resumed =
      ypsrig_exec("run " + proc + " --rig " + kSim + " --batch --out " + out + " --resume 1");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("poses from the journal"), std::string::npos) << resumed.output;

  auto j = ypsrig::rig::journal::Journal::open(db);
  auto jf = ypsrig::rig::journal::Journal::open((dir_ / "full" / "journal.db").string());
  ASSERT_TRUE(j && jf);
  EXPECT_EQ(*j->pose_count(2), *jf->pose_count(1)) << "the resumed run's record is complete";

  const auto a = record(full.output), b = record(resumed.output);
  std::map<std::string, double> va, vb;
  for (const auto& [rec, v] : {std::pair{&a, &va}, std::pair{&b, &vb}})
    for (const auto& p : (*rec)["phases"])
      for (const auto& m : p["measurements"])
        (*v)[p["name"].get<std::string>() + "." + m["name"].get<std::string>()] =
            m["measured_value"].is_null() ? -1.0 : m["measured_value"].get<double>();
  EXPECT_EQ(outcomes(a), outcomes(b));
  ASSERT_EQ(va.size(), vb.size());
  for (const auto& [k, x] : va)
    EXPECT_NEAR(vb[k], x, kResumeAbsTolerance + kResumeRelTolerance * std::abs(x)) << k;
}

}  // namespace
