// Sensor files and the YAML helper every loader shares: what loads, and that
// each kind of bad input names file:line:column, the key, the value and what
// was expected.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ypsrig/rig/config/sensor_file.hpp"

namespace ypsrig::rig {
namespace {

using ::testing::HasSubstr;

solver::Sensor sensor_from_text(const std::string& text) {
  return parse_sensor(YamlNode::load_string(text, "s.yaml"));
}

// Returns the ConfigError message for text that must not load.
std::string error_of(const std::string& text) {
  try {
    sensor_from_text(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return "";
}

TEST(SensorFile, ShippedPaperPrototypeMatchesTheNominalY) {
  const auto s =
      load_sensor_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/sensors/yps-paper.yaml");
  const auto ref = solver::paper_prototype_sensor();
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.name, "yps-paper");
  EXPECT_EQ(s.ccd.margin_px, 16);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& a = *s.units[i].physical();
    const auto& b = *ref.units[i].physical();
    EXPECT_DOUBLE_EQ(a.c_mm, 55.4);
    constexpr double kDegToRadTol = 1e-15;  // the file's degrees converted once: round-off
    EXPECT_NEAR(a.theta_rad, b.theta_rad, kDegToRadTol);
    EXPECT_DOUBLE_EQ(a.f_mm, b.f_mm);
  }
}

TEST(SensorFile, ShippedAsBuiltExampleLoadsEveryParameter) {
  const auto s = load_sensor_file(std::string(YPSRIG_SOURCE_DIR) +
                                  "/fixtures/sensors/yps-as-built-example.yaml");
  ASSERT_EQ(s.size(), 3u);
  const auto& u = *s.units[1].physical();
  EXPECT_DOUBLE_EQ(u.f_mm, 38.38);
  EXPECT_DOUBLE_EQ(u.h_mm, 38.10);
  EXPECT_DOUBLE_EQ(u.y0_mm, 0.20);
  constexpr double kDegToRadTol = 1e-15;  // the file's degrees converted once: round-off
  EXPECT_NEAR(u.beta_rad, solver::deg2rad(-0.3), kDegToRadTol);
  EXPECT_DOUBLE_EQ(u.k3_per_mm2, 3.2e-6);
}

TEST(SensorFile, UnknownKeyNamesLineColumnAndTheAllowedKeys) {
  const auto msg = error_of("sensor: a\nlayout: {type: y}\nfocal: 38\n");
  EXPECT_THAT(msg, HasSubstr("s.yaml:3:1"));
  EXPECT_THAT(msg, HasSubstr("'focal'"));
  EXPECT_THAT(msg, HasSubstr("one of the keys"));
}

TEST(SensorFile, WrongTypeNamesTheValueAndTheUnit) {
  const auto msg = error_of("layout:\n  type: y\n  f_mm: thirty-eight\n");
  EXPECT_THAT(msg, HasSubstr("s.yaml:3:9"));
  EXPECT_THAT(msg, HasSubstr("layout.f_mm"));
  EXPECT_THAT(msg, HasSubstr("got 'thirty-eight'"));
  EXPECT_THAT(msg, HasSubstr("mm"));
}

TEST(SensorFile, MissingRequiredUnitKey) {
  const auto msg = error_of(
      "units:\n  - {theta_deg: 270, c_mm: 55.4, f_mm: 38}\n  - {theta_deg: 30, f_mm: 38}\n"
      "  - {theta_deg: 150, c_mm: 55.4, f_mm: 38}\n");
  EXPECT_THAT(msg, HasSubstr("s.yaml:3:5"));
  EXPECT_THAT(msg, HasSubstr("units[1].c_mm"));
}

TEST(SensorFile, OutOfRangeValues) {
  EXPECT_THAT(error_of("layout: {type: y, f_mm: -3}\n"), HasSubstr("positive"));
  EXPECT_THAT(error_of("margin_px: 5000\nlayout: {type: y}\n"), HasSubstr("margin"));
  EXPECT_THAT(error_of("units:\n  - {theta_deg: 0, c_mm: 50, f_mm: 38}\n"),
              HasSubstr("at least 3 units"));
}

TEST(SensorFile, LayoutAndUnitsAreExclusive) {
  EXPECT_THAT(error_of("sensor: x\n"), HasSubstr("exactly one of 'layout' or 'units'"));
}

TEST(SensorFile, SyntaxErrorAndNonScalarKeyAreConfigErrors) {
  EXPECT_THAT(error_of("layout: {type: y\n"), HasSubstr("valid YAML"));
  EXPECT_THAT(error_of("{[1, 2]: 3}\n"), HasSubstr("plain key"));
}

TEST(SensorFile, MissingFileIsAConfigError) {
  EXPECT_THROW(load_sensor_file("/nonexistent/sensor.yaml"), ConfigError);
}

}  // namespace
}  // namespace ypsrig::rig
