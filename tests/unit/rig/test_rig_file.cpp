// Rig files: the shipped simulated rigs load and build, sim.yaml's LED grid
// covers its test volume, and bad rig files fail with file:line:column.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <string>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/rig_factory.hpp"

namespace ypsrig::rig {
namespace {

using drivers::AxisKind;
using solver::deg2rad;

const std::string kRigs = std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs";
// Parsed degrees become radians through deg2rad: round-off only.
constexpr double kConversionTol = 1e-12;

TEST(RigFile, SimRigLoadsCompletely) {
  const RigDescription r = load_rig_file(kRigs + "/sim.yaml");
  EXPECT_EQ(r.name, "sim-paper-prototype");
  EXPECT_STREQ(to_string(r.stage.kind), "sim");
  ASSERT_EQ(r.stage.axes.size(), 4u);
  EXPECT_EQ(r.stage.axes[3], AxisKind::kYaw);
  ASSERT_TRUE(r.stage.soft_limits.range[AxisKind::kYaw]);
  EXPECT_NEAR(r.stage.soft_limits.range[AxisKind::kYaw]->max, deg2rad(180), kConversionTol);
  ASSERT_TRUE(r.stage.sim);
  EXPECT_NEAR(r.stage.sim->dynamics[AxisKind::kYaw].max_velocity, deg2rad(60), kConversionTol);
  EXPECT_NEAR(r.stage.sim->true_kinematics.axis[AxisKind::kZ].tilt_a_rad, deg2rad(0.005),
              kConversionTol);
  EXPECT_EQ(r.leds.leds.size(), 25u);
  EXPECT_EQ(r.leds.leds.front().name, "L01");
  EXPECT_EQ(r.sensor.size(), 3u);
  ASSERT_TRUE(r.world);
  EXPECT_EQ(r.world->seed, 20200401u);
  EXPECT_NEAR(r.world->T_flange_body.t.z(), 85.40, kConversionTol);
  EXPECT_EQ(r.world->sensor_as_built.name, "yps-sim-as-built");
  ASSERT_TRUE(r.mount);
  EXPECT_NEAR(r.mount->t.z(), 85.0, kConversionTol);
}

TEST(RigFile, TiltRigHasAPitchAxis) {
  const RigDescription r = load_rig_file(kRigs + "/sim-tilt.yaml");
  ASSERT_EQ(r.stage.axes.size(), 5u);
  EXPECT_EQ(r.stage.axes[4], AxisKind::kPitch);
  EXPECT_NEAR(r.stage.soft_limits.range[AxisKind::kPitch]->min, deg2rad(-15), kConversionTol);
}

TEST(RigFactory, BuildsUnconfiguredSimDevices) {
  for (const char* file : {"/sim.yaml", "/sim-tilt.yaml"}) {
    const RigDescription r = load_rig_file(kRigs + file);
    RigDevices d = build_rig(r);
    ASSERT_TRUE(d.world && d.stage && d.leds && d.ccd && d.clock) << file;
    EXPECT_EQ(d.stage->state(), drivers::LifecycleState::kUnconfigured);
    EXPECT_EQ(d.stage->axes(), r.stage.axes);
    EXPECT_EQ(d.leds->size(), r.leds.leds.size());
    EXPECT_EQ(d.ccd->unit_count(), 3u);
    EXPECT_EQ(d.world->config().seed, r.world->seed);
  }
}

// DESIGN: "a ceiling grid ... so at least three are seen from everywhere in
// the test volume". The volume is the soft-limit box, sampled on a grid, at
// every 30 degrees of yaw; visibility by the AS-BUILT sensor at the TRUE pose.
TEST(RigFile, SimGridShowsAtLeastThreeLedsEverywhereInTheVolume) {
  const RigDescription r = load_rig_file(kRigs + "/sim.yaml");
  const auto& w = *r.world;
  const auto& kin = r.stage.sim->true_kinematics;
  std::size_t fewest = 1000;
  drivers::StagePose worst;
  for (double x = -300; x <= 300; x += 150)
    for (double y = -300; y <= 300; y += 150)
      for (double z : {0.0, 100.0, 200.0})
        for (double yaw = -180; yaw < 180; yaw += 30) {
          drivers::StagePose q{x, y, z, deg2rad(yaw), 0, 0};
          const solver::Rigid T_body_world =
              (w.T_world_base * kin.T_base_flange(q) * w.T_flange_body).inverse();
          std::size_t seen = 0;
          for (const auto& led : r.leds.leds)
            seen += w.sensor_as_built.visible_on_all(T_body_world.apply(led.position_world_mm));
          if (seen < fewest) {
            fewest = seen;
            worst = q;
          }
        }
  EXPECT_GE(fewest, 3u) << "at " << drivers::describe(worst, r.stage.axes);
}

// --- bad files ---------------------------------------------------------------

// A valid rig in text, one line per key so that errors have clear lines.
std::string base_rig() {
  return "rig: t\n"                                                                  // 1
         "stage:\n"                                                                  // 2
         "  driver: sim\n"                                                           // 3
         "  axes: [x, y, z, yaw]\n"                                                  // 4
         "  soft_limits: {x: [-1, 1], y: [-1, 1], z: [0, 1], yaw_deg: [-90, 90]}\n"  // 5
         "leds:\n"                                                                   // 6
         "  driver: sim\n"                                                           // 7
         "  positions:\n"                                                            // 8
         "    - {name: A, xyz: [0, 0, 2000]}\n"                                      // 9
         "    - {name: B, xyz: [500, 0, 2000]}\n"                                    // 10
         "    - {name: C, xyz: [0, 500, 2000]}\n"                                    // 11
         "ccd: {driver: sim}\n"                                                      // 12
         "sensor: ../sensors/yps-paper.yaml\n"                                       // 13
         "world:\n"                                                                  // 14
         "  seed: 3\n"                                                               // 15
         "  sensor_as_built: ../sensors/yps-as-built-example.yaml\n"                 // 16
         "  mount: {xyz: [0, 0, 85]}\n"                                              // 17
         "  base: {xyz: [0, 0, 0]}\n";                                               // 18
}

std::string replace_line(const std::string& text, int line, const std::string& with) {
  std::string out;
  int n = 1;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    const std::string l = text.substr(start, end - start);
    out += (n == line ? with : l) + "\n";
    ++n;
    start = end + 1;
  }
  return out;
}

RigDescription parse_text(const std::string& text) {
  return parse_rig(YamlNode::load_string(text, "bad.yaml"), kRigs);
}

TEST(RigFile, BaseTextIsValid) {
  const RigDescription r = parse_text(base_rig());
  EXPECT_EQ(r.leds.leds.size(), 3u);
  EXPECT_NO_THROW(build_rig(r));
}

struct BadCase {
  const char* what;
  int line;  // the line that is changed
  const char* replacement;
  int error_line;        // where the error must point
  const char* expected;  // a piece of the "expected" text
};

class BadRigFile : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadRigFile, NamesFileLineColumnAndExpectation) {
  const BadCase& c = GetParam();
  const std::string text =
      c.line > 0 ? replace_line(base_rig(), c.line, c.replacement) : base_rig() + c.replacement;
  try {
    (void)parse_text(text);
    FAIL() << c.what << ": accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().file, "bad.yaml") << e.what();
    EXPECT_EQ(e.where().line, c.error_line) << c.what << ": " << e.what();
    EXPECT_GT(e.where().column, 0) << e.what();
    EXPECT_NE(e.expected().find(c.expected), std::string::npos) << c.what << ": " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadRigFile,
    ::testing::Values(
        BadCase{"unknown top-level key", 0, "stagee: 1\n", 19, "one of"},
        BadCase{"unknown driver", 3, "  driver: fpga", 3, "'sim'"},
        BadCase{"axes out of order", 4, "  axes: [y, x]", 4, "kinematic order"},
        BadCase{"unknown axis", 4, "  axes: [x, w]", 4, "an axis name"},
        BadCase{"missing soft limit", 5,
                "  soft_limits: {x: [-1, 1], y: [-1, 1], yaw_deg: [-9, 9]}", 5, "missing: z"},
        BadCase{"reversed soft limit", 5,
                "  soft_limits: {x: [1, -1], y: [-1, 1], z: [0, 1], yaw_deg: [-90, 90]}", 5,
                "min < max"},
        BadCase{"limit on an absent axis", 5,
                "  soft_limits: {x: [-1, 1], y: [-1, 1], z: [0, 1], yaw_deg: [-9, 9], pitch_deg: "
                "[-1, 1]}",
                5, "no pitch axis"},
        BadCase{"yaw limit without _deg", 5,
                "  soft_limits: {x: [-1, 1], y: [-1, 1], z: [0, 1], yaw: [-90, 90]}", 5, "yaw_deg"},
        BadCase{"duplicate LED name", 10, "    - {name: A, xyz: [500, 0, 2000]}", 10, "unique"},
        BadCase{"LED with two coordinates", 11, "    - {name: C, xyz: [0, 500]}", 11, "[X, Y, Z]"},
        BadCase{"fault on an unknown LED", 12, "  faults: {Q: {kind: dead}}\nccd: {driver: sim}",
                12, "no LED 'Q'"},
        BadCase{"unknown fault kind", 12, "  faults: {A: {kind: broken}}\nccd: {driver: sim}", 12,
                "'dead'"},
        BadCase{"missing sensor file", 13, "sensor: nowhere.yaml", 13, "an existing sensor file"},
        BadCase{"bad seed", 15, "  seed: -4", 15, "seed >= 0"},
        BadCase{"mount with two numbers", 17, "  mount: {xyz: [0, 85]}", 17, "[x, y, z]"},
        BadCase{"negative velocity", 5,
                "  soft_limits: {x: [-1, 1], y: [-1, 1], z: [0, 1], yaw_deg: [-90, 90]}\n"
                "  dynamics: {x: {max_velocity: -5}}",
                6, "> 0"},
        BadCase{"pivot on a prismatic axis", 5,
                "  soft_limits: {x: [-1, 1], y: [-1, 1], z: [0, 1], yaw_deg: [-90, 90]}\n"
                "  kinematic_errors: {x: {pivot_offset_mm: [0, 0, 1]}}",
                6, "revolute only"},
        BadCase{"master clock out of range", 12,
                "ccd: {driver: sim, optics: {master_clock_hz: 9.0e6}}", 12, "master clock"},
        BadCase{"negative stage uncertainty", 0, "uncertainty: {stage: {x: -0.1}}\n", 19,
                "standard uncertainty >= 0"},
        BadCase{"stage uncertainty of an absent axis", 0,
                "uncertainty: {stage: {pitch_deg: 0.1}}\n", 19, "no pitch axis"},
        BadCase{"unknown uncertainty key", 0, "uncertainty: {temperature: 0.1}\n", 19, "one of"},
        BadCase{"extra term without a source", 0, "uncertainty: {extra: [{position_mm: 0.1}]}\n",
                19, "source"}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) {
      std::string n = param_info.param.what;
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

TEST(RigFile, UncertaintyTermsLoadInMmAndRadians) {
  const RigDescription r = parse_text(
      base_rig() +
      "uncertainty:\n  stage: {x: 0.04, yaw_deg: 0.002, angular_deg: 0.004}\n"
      "  led_survey_mm: 0.3\n  extra: [{source: temperature, position_mm: 0.01, attitude_deg: "
      "0.001}]\n");
  EXPECT_DOUBLE_EQ(r.uncertainty.stage_axis[AxisKind::kX], 0.04);
  EXPECT_NEAR(r.uncertainty.stage_axis[AxisKind::kYaw], deg2rad(0.002), kConversionTol);
  EXPECT_NEAR(r.uncertainty.stage_angular_rad, deg2rad(0.004), kConversionTol);
  EXPECT_DOUBLE_EQ(r.uncertainty.led_survey_mm, 0.3);
  ASSERT_EQ(r.uncertainty.extra.size(), 1u);
  EXPECT_EQ(r.uncertainty.extra[0].source, "temperature");
  EXPECT_NEAR(r.uncertainty.extra[0].attitude_rad, deg2rad(0.001), kConversionTol);
  EXPECT_EQ(parse_text(base_rig()).uncertainty.led_survey_mm, 0.0) << "absent: all zero";
}

TEST(RigFile, MissingWorldForASimRigIsAnError) {
  std::string text = base_rig();
  text = text.substr(0, text.find("world:"));
  try {
    (void)parse_text(text);
    FAIL() << "accepted a sim rig without a world";
  } catch (const ConfigError& e) {
    EXPECT_NE(e.expected().find("'world'"), std::string::npos) << e.what();
  }
}

TEST(RigFile, BadLedCsvNamesItsLineAndColumn) {
  const std::string dir = ::testing::TempDir();
  const std::string csv = dir + "/bad-leds.csv";
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("led,X,Y,Z\nA,0,0,2000\nB,500,zero,2000\nC,0,500,2000\n", f);
    std::fclose(f);
  }
  const std::string text =
      replace_line(replace_line(replace_line(replace_line(base_rig(), 9, ""), 10, ""), 11, ""), 8,
                   "  positions: " + csv);
  try {
    (void)parse_text(text);
    FAIL() << "accepted a non-numeric coordinate";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().file, csv);
    EXPECT_EQ(e.where().line, 3) << e.what();
    EXPECT_EQ(e.key(), "Y") << e.what();
  }
}

// world.leds: the simulation's true LED positions, by name; the `leds`
// section stays the survey the sequencer believes.
TEST(RigFile, WorldLedsAreTheSimulatedTruthByName) {
  const std::string dir = ::testing::TempDir();
  const std::string csv = dir + "/true-leds.csv";
  {
    std::FILE* f = std::fopen(csv.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("led,X,Y,Z\nC,1,501,2002\nA,0.5,-0.5,2001\nB,499,0,1999\n", f);
    std::fclose(f);
  }
  const RigDescription r = parse_text(base_rig() + "  leds: " + csv + "\n");
  ASSERT_TRUE(r.world);
  EXPECT_EQ(r.world->leds_file, csv);
  EXPECT_DOUBLE_EQ(r.leds.leds[0].position_world_mm.z(), 2000) << "the survey is unchanged";
  const auto c = sim_world_config(r);
  ASSERT_EQ(c.leds.size(), 3u);
  EXPECT_EQ(c.leds[0].name, "A");
  EXPECT_DOUBLE_EQ(c.leds[0].position_world_mm.x(), 0.5);
  EXPECT_DOUBLE_EQ(c.leds[0].position_world_mm.z(), 2001);
  EXPECT_DOUBLE_EQ(c.leds[2].position_world_mm.y(), 501);
  // Without world.leds the survey is the truth.
  EXPECT_DOUBLE_EQ(sim_world_config(parse_text(base_rig())).leds[0].position_world_mm.z(), 2000);

  // An LED of the rig missing from the truth names the key's line.
  const std::string partial = dir + "/partial-leds.csv";
  {
    std::FILE* f = std::fopen(partial.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("led,X,Y,Z\nA,0,0,2000\nB,500,0,2000\n", f);
    std::fclose(f);
  }
  try {
    (void)parse_text(base_rig() + "  leds: " + partial + "\n");
    FAIL() << "accepted a truth without LED C";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().line, 19) << e.what();
    EXPECT_NE(std::string(e.what()).find("C is not in"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)parse_text(base_rig() + "  leds: no-such-leds.csv\n"), ConfigError);
}

TEST(RigFactory, UnknownDriverIsAConfigErrorAtTheDriverKey) {
  const std::string text = replace_line(base_rig(), 12, "ccd: {driver: gige}");
  try {
    (void)build_rig(parse_text(text));
    FAIL() << "built a ccd board for a driver that does not exist";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where().line, 12) << e.what();
    EXPECT_NE(std::string(e.what()).find("'usb'"), std::string::npos) << e.what();
  }
}

TEST(RigFactory, UsbBoardIsBuiltWithoutTouchingTheBus) {
  // Construction does no I/O (STYLE.md lifecycle): a rig naming a USB board
  // builds on a machine without one; configure() is where the bus is opened.
  const std::string text =
      replace_line(base_rig(), 12, "ccd: {driver: usb, vid: 0x1d50, pid: 0x6130}");
  const RigDescription r = parse_text(text);
  auto devices = build_rig(r);
  ASSERT_NE(devices.ccd, nullptr);
  EXPECT_EQ(devices.ccd->geometry().effective_pixels, r.sensor.ccd.effective_pixels);
}

}  // namespace
}  // namespace ypsrig::rig

namespace ypsrig::rig {
namespace {

// The driver kind is parsed once; its spelling stays the file's.
TEST(RigFile, DriverKindsAreParsedOnce) {
  const auto hw =
      load_rig_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/example-hardware.yaml");
  EXPECT_EQ(hw.stage.kind, DriverKind::kModbus);
  EXPECT_EQ(hw.leds.kind, DriverKind::kModbus);
  EXPECT_EQ(hw.ccd.kind, DriverKind::kUsb);
  const auto sim = load_rig_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/sim.yaml");
  EXPECT_EQ(sim.stage.kind, DriverKind::kSim);
  EXPECT_EQ(sim.leds.kind, DriverKind::kSim);
  EXPECT_EQ(sim.ccd.kind, DriverKind::kSim);
  for (DriverKind k : {DriverKind::kSim, DriverKind::kModbus, DriverKind::kUsb})
    EXPECT_STRNE(to_string(k), "?");
}

TEST(RigFactory, ShippedHardwareExampleBuildsWithoutIo) {
  const auto rig =
      load_rig_file(std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/example-hardware.yaml");
  EXPECT_STREQ(to_string(rig.stage.kind), "modbus");
  EXPECT_STREQ(to_string(rig.leds.kind), "modbus");
  EXPECT_STREQ(to_string(rig.ccd.kind), "usb");
  EXPECT_FALSE(rig.any_sim());
  auto devices = build_rig(rig);
  EXPECT_NE(devices.stage, nullptr);
  EXPECT_NE(devices.leds, nullptr);
  EXPECT_NE(devices.ccd, nullptr);
}

}  // namespace
}  // namespace ypsrig::rig
