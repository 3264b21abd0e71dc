// The survey step on the simulated rig, through `ypsrig run` of the shipped
// procedures/rig-qualification.yaml: a rig whose LED survey is the truth
// perturbed by a seeded 1 mm per axis (world.leds holds the truth) is
// re-surveyed with a golden sensor (calibrated on the rig with the true
// survey), and the written LED CSV is closer to the truth than the survey.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "support/paths.hpp"
#include "support/run_command.hpp"

namespace {

namespace fs = std::filesystem;
using ypsrig::test::kSourceDir;
using ypsrig::testing::slurp;

struct Led {
  std::string name;
  double x, y, z;
  double u_mm = 0;  // the CSV's u_mm (0 when absent)
};

std::vector<Led> read_leds(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header: led,X,Y,Z[,u_mm]
  std::vector<Led> out;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    Led l;
    std::string f;
    std::getline(ss, l.name, ',');
    std::getline(ss, f, ',');
    l.x = std::stod(f);
    std::getline(ss, f, ',');
    l.y = std::stod(f);
    std::getline(ss, f, ',');
    l.z = std::stod(f);
    if (std::getline(ss, f, ',')) l.u_mm = std::stod(f);
    out.push_back(l);
  }
  return out;
}

// RMS over the LEDs of the distance to the truth, matched by name.
double rms_to(const std::vector<Led>& leds, const std::vector<Led>& truth) {
  std::map<std::string, Led> t;
  for (const auto& l : truth) t[l.name] = l;
  double sq = 0;
  for (const auto& l : leds) {
    const Led& r = t.at(l.name);
    sq += (l.x - r.x) * (l.x - r.x) + (l.y - r.y) * (l.y - r.y) + (l.z - r.z) * (l.z - r.z);
  }
  return std::sqrt(sq / double(leds.size()));
}

void replace(std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
}

// The survey's error per axis, and how much closer the re-survey must get.
// The re-survey's own error is the world frame's gauge: the LEDs' priors fix
// it, so their mean error (1 mm / sqrt(25 LEDs) = 0.2 mm per axis, and a
// rotation of the same order over the grid) stays; a factor of 2 leaves room
// for that gauge, the golden sensor's calibration error and image noise.
constexpr double kSurveyErrorMm = 1.0;
constexpr double kMinImprovement = 2.0;

TEST(SurveyProcedure, ReSurveyedLedsAreCloserToTheTruthThanTheSurvey) {
  const fs::path dir = fs::temp_directory_path() / ("ypsrig-survey-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string truth_csv = kSourceDir + "/fixtures/rigs/sim-ceiling-leds.csv";
  const std::string sim = kSourceDir + "/fixtures/rigs/sim.yaml";

  // The golden sensor: calibrated on the rig whose survey is the truth.
  const auto cal = ypsrig::testing::run_ypsrig(
      "run " + kSourceDir + "/procedures/calibration.yaml --rig " + sim +
      " --serial YPS-000001 --batch --out " + (dir / "cal").string());
  ASSERT_EQ(cal.code, 0) << cal.output;

  // The survey: the truth + N(0, 1 mm) per axis, seeded.
  const auto truth = read_leds(truth_csv);
  ASSERT_EQ(truth.size(), 25u);
  std::mt19937_64 rng(20261217);
  std::normal_distribution<double> e(0.0, kSurveyErrorMm);
  std::vector<Led> surveyed = truth;
  {
    std::ofstream out(dir / "surveyed.csv");
    out.precision(10);
    out << "led,X,Y,Z\n";
    for (auto& l : surveyed) {
      l.x += e(rng);
      l.y += e(rng);
      l.z += e(rng);
      out << l.name << ',' << l.x << ',' << l.y << ',' << l.z << '\n';
    }
  }
  std::string rig = slurp(sim);
  replace(rig, "positions: sim-ceiling-leds.csv", "positions: " + (dir / "surveyed.csv").string());
  replace(rig, "sensor: ../sensors/yps-paper.yaml",
          "sensor: " + kSourceDir + "/fixtures/sensors/yps-paper.yaml\ncalibration: " +
              (dir / "cal" / "calibration.yaml").string());
  replace(rig, "world:   # the simulated truth (sim only)\n",
          "world:   # the simulated truth (sim only)\n  leds: " + truth_csv + "\n");
  std::ofstream(dir / "rig.yaml") << rig;

  const auto r = ypsrig::testing::run_ypsrig(
      "run " + kSourceDir + "/procedures/rig-qualification.yaml --rig " +
      (dir / "rig.yaml").string() + " --serial YPS-000001 --batch --out " + (dir / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const fs::path written = dir / "out" / "leds-resurveyed.csv";
  ASSERT_TRUE(fs::exists(written)) << r.output;
  EXPECT_EQ(slurp(written).substr(0, 15), "led,X,Y,Z,u_mm\n");
  const auto resurveyed = read_leds(written);
  ASSERT_EQ(resurveyed.size(), 25u);

  // The LEDs in view were re-surveyed (their u_mm is the fit's, below the
  // survey's 1 mm); the paper rig's four corner LEDs are out of view from
  // the whole volume and keep the survey.
  std::vector<Led> fitted, fitted_survey;
  for (std::size_t j = 0; j < resurveyed.size(); ++j)
    if (resurveyed[j].u_mm < kSurveyErrorMm) {
      fitted.push_back(resurveyed[j]);
      fitted_survey.push_back(surveyed[j]);
    }
  EXPECT_EQ(fitted.size(), 21u) << "every LED but the 4 corners";
  ASSERT_FALSE(fitted.empty());
  const double before = rms_to(fitted_survey, truth), after = rms_to(fitted, truth);
  const double all_before = rms_to(surveyed, truth), all_after = rms_to(resurveyed, truth);
  std::printf(
      "LED RMS error to the truth, %zu re-surveyed LEDs: survey %.3f mm, re-survey %.3f mm "
      "(%.1fx); all %zu: %.3f -> %.3f mm\n",
      fitted.size(), before, after, before / after, resurveyed.size(), all_before, all_after);
  EXPECT_GT(before, kSurveyErrorMm) << "the survey's error is ~sqrt(3) mm per LED";
  EXPECT_LE(after * kMinImprovement, before)
      << "survey " << before << " mm, re-survey " << after << " mm";
  EXPECT_LT(all_after, all_before) << "the kept corners change nothing";
  for (std::size_t j = 0; j < resurveyed.size(); ++j)
    if (resurveyed[j].u_mm >= kSurveyErrorMm) {
      EXPECT_NEAR(resurveyed[j].x, surveyed[j].x, 1e-6) << resurveyed[j].name << " kept";
      EXPECT_NEAR(resurveyed[j].z, surveyed[j].z, 1e-6) << resurveyed[j].name << " kept";
    }
  // The run's log (in the record) names the kept LEDs and the fit.
  const std::string rec = slurp(dir / "out" / "run-1.json");
  EXPECT_NE(rec.find("keep their survey: L01 (0 poses), L05 (0 poses), L21 (0 poses), L25"),
            std::string::npos);
  EXPECT_NE(rec.find("re-surveyed 21 of 25 LEDs"), std::string::npos);
  fs::remove_all(dir);
}

// One pose triangulates nothing (every LED needs 2 poses): the fit re-surveys
// no LED and the step ends ERROR with the solver's message; nothing is written.
TEST(SurveyProcedure, ASurveyThatReSurveysNoLedIsAnError) {
  const fs::path dir =
      fs::temp_directory_path() / ("ypsrig-survey-err-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string sim = kSourceDir + "/fixtures/rigs/sim.yaml";
  const auto cal = ypsrig::testing::run_ypsrig(
      "run " + kSourceDir + "/procedures/calibration.yaml --rig " + sim +
      " --serial YPS-000001 --batch --out " + (dir / "cal").string());
  ASSERT_EQ(cal.code, 0) << cal.output;
  std::ofstream(dir / "one-pose.yaml")
      << "procedure: one-pose\nversion: 1\nmain:\n  - home: all\n"
         "  - survey: {name: sv, poses: {list: [[0, 0, 60, 0]]}, output: leds.csv}\n";
  const auto r = ypsrig::testing::run_ypsrig(
      "run " + (dir / "one-pose.yaml").string() + " --rig " + sim + " --calibration " +
      (dir / "cal" / "calibration.yaml").string() + " --batch --out " + (dir / "out").string());
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("ill-conditioned"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the LED re-survey is not usable"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "leds.csv"));
  fs::remove_all(dir);
}

}  // namespace
