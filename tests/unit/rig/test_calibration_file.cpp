#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::rig {
namespace {

using namespace ypsrig::solver;

std::vector<Vec3> layout() {
  std::vector<Vec3> pts;
  for (double z : {1600.0, 2000.0, 2400.0})
    for (int k = 0; k < 7; ++k) {
      const double a = 0.9 * k + z / 1000.0, r = (k == 0 ? 0.0 : 200.0 + 50.0 * k) * z / 2000.0;
      pts.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  return pts;
}

SensorCalibration calibrated(UnitModelKind kind) {
  const Sensor nominal = paper_prototype_sensor();
  const Sensor truth = as_built_sensor(nominal, {}, 21);
  auto cal = calibrate_sensor(nominal, synthetic_points(truth, layout(), 0.05, 22), kind);
  EXPECT_TRUE(cal) << cal.error().describe();
  return *cal;
}

CalibrationFile file_of(const SensorCalibration& cal) {
  return make_calibration_file(cal, "points.csv", std::string(64, 'a'), "2026-12-12T07:30:00Z");
}

// Angles pass through degrees in the file; a round trip changes a coordinate
// by round-off only.
constexpr double kRoundTripMm = 1e-9;

TEST(CalibrationFile, RoundTripGivesTheSameSensorAndTheSameText) {
  for (auto kind : {UnitModelKind::kPhysical, UnitModelKind::kDlt7, UnitModelKind::kLcoef4}) {
    const SensorCalibration cal = calibrated(kind);
    const std::string text = calibration_file_text(file_of(cal));
    const CalibrationFile back = parse_calibration_file(YamlNode::load_string(text, "cal.yaml"));
    EXPECT_EQ(back.model, kind);
    ASSERT_EQ(back.sensor.size(), cal.sensor.size());
    EXPECT_EQ(back.sensor.name, cal.sensor.name);
    EXPECT_EQ(back.source_sha256, std::string(64, 'a'));
    EXPECT_EQ(back.created, "2026-12-12T07:30:00Z");
    EXPECT_EQ(back.design.verdict, cal.design.verdict);
    EXPECT_EQ(calibration_file_text(back), text) << to_string(kind);  // deterministic, lossless
    for (std::size_t i = 0; i < cal.units.size(); ++i) {
      EXPECT_EQ(back.units[i].model.kind(), kind);
      EXPECT_DOUBLE_EQ(back.units[i].rms_px, cal.units[i].rms_px);
      ASSERT_EQ(back.units[i].parameters.size(), cal.units[i].parameters.size());
      for (std::size_t j = 0; j < cal.units[i].parameters.size(); ++j)
        EXPECT_DOUBLE_EQ(back.units[i].parameters[j].sigma, cal.units[i].parameters[j].sigma);
      // The parameter covariance is kept (the uncertainty budget's source).
      ASSERT_GT(cal.units[i].covariance.size(), 0) << to_string(kind);
      ASSERT_EQ(back.units[i].covariance.rows(), cal.units[i].covariance.rows());
      EXPECT_TRUE(back.units[i].covariance.isApprox(cal.units[i].covariance, 1e-15))
          << to_string(kind) << " unit " << i;
    }
    // The loaded sensor reconstructs like the calibrated one.
    const Vec3 p(120, -80, 1900);
    std::vector<std::optional<double>> y;
    for (std::size_t i = 0; i < cal.sensor.size(); ++i) y.push_back(cal.sensor.reading_mm(i, p));
    const auto a = reconstruct(cal.sensor, y), b = reconstruct(back.sensor, y);
    ASSERT_EQ(b.status, ReconstructionStatus::kOk);
    EXPECT_LT((a.p_body - b.p_body).norm(), kRoundTripMm) << to_string(kind);
  }
}

TEST(CalibrationFile, UnboundedSigmaRoundTrips) {
  SensorCalibration cal = calibrated(UnitModelKind::kDlt7);
  cal.units[1].parameters[2].sigma = std::numeric_limits<double>::infinity();
  cal.units[1].not_identifiable = {"L3"};
  const std::string text = calibration_file_text(file_of(cal));
  EXPECT_NE(text.find(".inf"), std::string::npos);
  const auto back = parse_calibration_file(YamlNode::load_string(text, "cal.yaml"));
  EXPECT_TRUE(std::isinf(back.units[1].parameters[2].sigma));
  EXPECT_EQ(back.units[1].not_identifiable, std::vector<std::string>{"L3"});
}

TEST(CalibrationFile, BadValueNamesLineAndKey) {
  std::string text = calibration_file_text(file_of(calibrated(UnitModelKind::kDlt7)));
  const auto pos = text.find("L5: ");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 4, "L5: abc, X");  // "abc" is not a number
  try {
    (void)parse_calibration_file(YamlNode::load_string(text, "cal.yaml"));
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().file, "cal.yaml");
    EXPECT_GT(e.where().line, 1);
    EXPECT_NE(std::string(e.what()).find("L5"), std::string::npos) << e.what();
  }
}

TEST(CalibrationFile, MixedModelIsRejected) {
  std::string text = calibration_file_text(file_of(calibrated(UnitModelKind::kDlt7)));
  const auto pos = text.find("model: dlt7");  // the top-level one
  text.replace(pos, 11, "model: lcoef4");
  EXPECT_THROW((void)parse_calibration_file(YamlNode::load_string(text, "cal.yaml")), ConfigError);
}

}  // namespace
}  // namespace ypsrig::rig
