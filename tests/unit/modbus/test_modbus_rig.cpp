#include <gtest/gtest.h>

#include <string>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/modbus_devices.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace rig = ypsrig::rig;
using ypsrig::drivers::AxisKind;

namespace {

const std::string kFix = std::string(YPSRIG_SOURCE_DIR) + "/fixtures";

std::string rig_text(const std::string& stage_extra, const std::string& leds_extra) {
  return "rig: t\n"
         "stage: {driver: modbus, map: " +
         kFix + "/stages/oriental-az.yaml, host: 192.0.2.10," + stage_extra +
         " axes: [x, yaw], soft_limits: {x: [-200, 200], yaw_deg: [-180, 180]}}\n"
         "leds: {driver: modbus, host: 192.0.2.11, unit: 3," +
         leds_extra +
         " positions: [{name: L1, xyz: [0, 0, 2000]}, {name: L2, xyz: [500, 0, 2000]},"
         " {name: L3, xyz: [0, 500, 2000]}]}\n"
         "ccd: {driver: usb}\n"
         "sensor: " +
         kFix + "/sensors/yps-paper.yaml\n";
}

rig::RigDescription parse(const std::string& text) {
  return rig::parse_rig(rig::YamlNode::load_string(text, kFix + "/rigs/t.yaml"), kFix + "/rigs");
}

TEST(ModbusRig, StageAndLedsFromARigFile) {
  const auto r = parse(rig_text(" units: [4, 7],", " coils: {L1: 8, L2: 9, L3: 10},"));
  const auto s = rig::modbus_stage_config(r.stage);
  EXPECT_EQ(s.map.name, "oriental-az");
  EXPECT_EQ(s.axes, (std::vector<AxisKind>{AxisKind::kX, AxisKind::kYaw}));
  EXPECT_EQ(s.units, (std::vector<int>{4, 7}));
  EXPECT_EQ(s.link.endpoint_text(), "tcp 192.0.2.10:502");
  const auto l = rig::modbus_led_config(r.leds);
  EXPECT_EQ(l.coils, (std::vector<int>{8, 9, 10}));
  EXPECT_EQ(l.unit, 3);
  EXPECT_EQ(l.names, (std::vector<std::string>{"L1", "L2", "L3"}));
}

TEST(ModbusRig, MissingCoilNamesTheLed) {
  const auto r = parse(rig_text("", " coils: {L1: 8, L3: 10},"));
  try {
    (void)rig::modbus_led_config(r.leds);
    FAIL() << "accepted";
  } catch (const rig::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing: L2"), std::string::npos) << e.what();
    EXPECT_EQ(e.where().line, 3);
  }
}

TEST(ModbusRig, UnitListMustMatchTheAxes) {
  const auto r = parse(rig_text(" units: [4],", " coils: {L1: 8, L2: 9, L3: 10},"));
  EXPECT_THROW((void)rig::modbus_stage_config(r.stage), rig::ConfigError);
}

TEST(ModbusRig, HomePositionFromTheRigFileInMmAndRad) {
  const auto coils = std::string(" coils: {L1: 8, L2: 9, L3: 10},");
  const auto dflt = rig::modbus_stage_config(parse(rig_text("", coils)).stage);
  EXPECT_EQ(dflt.home[AxisKind::kX], 0.0) << "absent: the drives' zero";
  const auto set =
      rig::modbus_stage_config(parse(rig_text(" home: {x: 12.5, yaw_deg: 90},", coils)).stage);
  constexpr double kExact = 1e-12;  // a parsed literal, converted once
  EXPECT_NEAR(set.home[AxisKind::kX], 12.5, kExact);
  EXPECT_NEAR(set.home[AxisKind::kYaw], 3.14159265358979323846 / 2, kExact);
  try {
    (void)parse(rig_text(" home: {x: 250, yaw_deg: 0},", coils));
    FAIL() << "a home outside the soft limits was accepted";
  } catch (const rig::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("inside the soft limits"), std::string::npos) << e.what();
    EXPECT_EQ(e.where().line, 2);
  }
}

TEST(ModbusRig, TheToursMotionIsWhatTheMapCommands) {
  // oriental-az: speed 100, accel = decel = 1000 (per s, per s^2; deg for yaw).
  const auto r = parse(rig_text("", " coils: {L1: 8, L2: 9, L3: 10},"));
  const auto m = rig::stage_motion(r);
  ASSERT_EQ(m.axes.size(), 6u) << "one entry per procedure axis: poses get ordered";
  constexpr double kExact = 1e-12;  // closed-form arithmetic
  EXPECT_NEAR(m.axes[0].max_velocity, 100, kExact);
  EXPECT_NEAR(m.axes[3].max_velocity, 100 * 3.14159265358979323846 / 180, kExact) << "rad/s";
  std::vector<double> from(6, 0.0), to(6, 0.0);
  to[0] = 200;  // 200 mm: 2 s cruising + 0.1 s of ramps
  EXPECT_NEAR(m.move_time_s(from, to), 2.1, kExact);
}

TEST(ModbusRig, UnequalRampsGiveTheTrapezoidsExactTime) {
  ypsrig::drivers::modbus::ModbusStageConfig c;
  c.axes = {AxisKind::kX};
  c.map.motion.speed = 100;
  c.map.motion.accel = 1000;
  c.map.motion.decel = 250;
  const auto m = rig::modbus_stage_motion(c);
  std::vector<double> from(6, 0.0), to(6, 0.0);
  constexpr double kExact = 1e-12;
  to[0] = 100;  // cruise: 100/100 + 100/(2*1000) + 100/(2*250)
  EXPECT_NEAR(m.move_time_s(from, to), 1.25, kExact);
  to[0] = 4;  // triangle: sqrt(2 * 4 * (1/1000 + 1/250))
  EXPECT_NEAR(m.move_time_s(from, to), 0.2, kExact);
}

}  // namespace
