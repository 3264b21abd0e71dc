// Runs the real `ypsrig track` on a seeded moving scenario written to files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "support/cli_fixture.hpp"
#include "support/paths.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/tracking_study.hpp"

namespace ypsrig {
namespace {

namespace fs = std::filesystem;
using namespace ypsrig::solver;

using CliTrack = ypsrig::testing::CliFixture;

using ypsrig::test::kAsBuiltCalibrationFile;
const std::vector<std::string> kOutputColumns = {
    "t_s",     "x",         "y",        "z",     "qw",    "qx",    "qy",    "qz",
    "yaw_deg", "pitch_deg", "roll_deg", "sx_mm", "sy_mm", "sz_mm", "status"};

std::string leds_csv(const std::vector<Vec3>& leds) {
  std::ostringstream o;
  o << "led,X,Y,Z\n";
  for (std::size_t k = 0; k < leds.size(); ++k)
    o << "L" << k << "," << rig::csv_number(leds[k].x()) << "," << rig::csv_number(leds[k].y())
      << "," << rig::csv_number(leds[k].z()) << "\n";
  return o.str();
}

std::string observations_csv(const Sensor& s, const MotionScenario& sc) {
  std::ostringstream o;
  o << "t_s,led,u1,u2,u3\n";
  for (const Flash& f : sc.flashes) {
    o << rig::csv_number(f.t_s) << ",L" << f.led;
    for (const auto& y : f.y_mm) o << "," << (y ? rig::csv_number(s.ccd.u_from_y(*y)) : "nan");
    o << "\n";
  }
  return o.str();
}

// The goal on the command line: a yawing line at 190 mm/s, 0.5 rad/s.
constexpr double kCrbFactor = 1.5;
constexpr double kSettleS = 1.0;

TEST_F(CliTrack, OneRowPerFlashInOrderWithinTheStaticCrb) {
  const rig::CalibrationFile cal = rig::load_calibration_file(kAsBuiltCalibrationFile);
  const Sensor& s = cal.sensor;
  const auto leds = ceiling_led_grid();
  MotionScenarioOptions mo;
  mo.trajectory.direction = Vec3(1, 1, 0).normalized();
  mo.trajectory.start.t = Vec3(-150, -150, 50);
  mo.trajectory.yaw_rate_rad_s = 0.5;
  mo.sigma_y_mm = cal.sigma_px * s.ccd.pitch_mm;
  MotionScenario sc = simulate_motion(s, leds, mo);
  // One flash nobody saw, one only unit 2 saw.
  for (auto& y : sc.flashes[250].y_mm) y.reset();
  sc.flashes[260].y_mm[0].reset();
  sc.flashes[260].y_mm[2].reset();
  write("leds.csv", leds_csv(leds));
  write("obs.csv", observations_csv(s, sc));
  ASSERT_EQ(run("track --calibration " + kAsBuiltCalibrationFile + " --leds " + path("leds.csv") +
                " --observations " + path("obs.csv") + " -o " + path("out.csv")),
            0)
      << slurp("stderr");
  EXPECT_NE(slurp("stderr").find("0 lost"), std::string::npos) << slurp("stderr");
  const auto t = rig::CsvTable::read_file(path("out.csv"), kOutputColumns);
  ASSERT_EQ(t.rows(), sc.flashes.size());
  double se = 0;
  int n = 0;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    EXPECT_EQ(t.number(r, "t_s"), sc.flashes[r].t_s) << r;
    const std::string status = t.text(r, "status");
    if (r < 3) {
      EXPECT_EQ(status, "acquiring") << r;
      EXPECT_TRUE(std::isnan(t.number(r, "x", true))) << r;
      continue;
    }
    const std::string expected = r == 3 ? "init" : r == 250 ? "coasting" : "tracking";
    EXPECT_EQ(status, expected) << r;
    EXPECT_GE(t.number(r, "qw"), 0.0);
    EXPECT_GT(t.number(r, "sx_mm"), 0.0);
    if (sc.flashes[r].t_s < kSettleS) continue;
    const Vec3 p(t.number(r, "x"), t.number(r, "y"), t.number(r, "z"));
    se += (p - sc.truth[r].t).squaredNorm();
    ++n;
    const EulerZyx e = euler_from_rotation(sc.truth[r].R);
    const double kYawTolDeg = 0.05;  // ~0.3 mrad RMS in attitude, with margin
    EXPECT_NEAR(t.number(r, "yaw_deg"), rad2deg(e.yaw_rad), kYawTolDeg) << r;
  }
  std::vector<Vec3> last;
  for (std::size_t k = sc.flashes.size() - 4; k < sc.flashes.size(); ++k)
    last.push_back(leds[sc.flashes[k].led]);
  const auto crb = pose_crb(s, sc.truth.back(), last, mo.sigma_y_mm);
  ASSERT_TRUE(crb);
  const double rms = std::sqrt(se / n), bound = std::sqrt(crb->block<3, 3>(3, 3).trace());
  std::printf("track CLI: position RMS %.3f mm, static CRB %.3f mm (%.2fx)\n", rms, bound,
              rms / bound);
  EXPECT_LE(rms, kCrbFactor * bound);
}

TEST_F(CliTrack, BadInputIsExit2WithFileLineColumnAndNoOutput) {
  write("leds.csv", "led,X,Y,Z\nL0,0,0,2100\nL1,500,0,2100\n");
  const std::string base = "track --calibration " + kAsBuiltCalibrationFile + " --leds " +
                           path("leds.csv") + " --observations ";
  struct Case {
    std::string name, text, says;
  };
  const std::vector<Case> cases = {
      {"back.csv", "t_s,led,u1,u2,u3\n0.1,L0,100,200,300\n0.05,L1,100,200,300\n", ":3:1"},
      {"inf.csv", "t_s,led,u1,u2,u3\n0.1,L0,100,200,300\ninf,L1,100,200,300\n", ":3:1"},
      {"nan.csv", "t_s,led,u1,u2,u3\nnan,L0,100,200,300\n", ":2:1"},
      {"led.csv", "t_s,led,u1,u2,u3\n0.1,L7,100,200,300\n", ":2:2"},
      {"px.csv", "t_s,led,u1,u2,u3\n0.1,L0,100,5000,300\n", ":2:4"},
      {"col.csv", "t_s,led,u1,u2\n0.1,L0,100,200\n", ":1: 'u3'"},
  };
  for (const Case& c : cases) {
    write(c.name, c.text);
    EXPECT_EQ(run(base + path(c.name) + " -o " + path("out.csv")), 2) << c.name;
    const std::string err = slurp("stderr");
    EXPECT_NE(err.find(c.name + c.says), std::string::npos) << c.name << ": " << err;
    EXPECT_FALSE(fs::exists(path("out.csv"))) << c.name;
  }
  write("ok.csv", "t_s,led,u1,u2,u3\n0.1,L0,100,200,300\n");
  EXPECT_EQ(run(base + path("ok.csv") + " --gate-probability 1.5"), 2);
  EXPECT_NE(slurp("stderr").find("gate_probability"), std::string::npos) << slurp("stderr");
  EXPECT_EQ(run(base + path("ok.csv") + " --motion jerky"), 2);
  EXPECT_EQ(run("track --help"), 0);
  EXPECT_NE(slurp("stdout").find("partly_gated"), std::string::npos);
}

TEST_F(CliTrack, EmptyObservationsGiveAHeaderOnly) {
  write("leds.csv", "led,X,Y,Z\nL0,0,0,2100\n");
  write("obs.csv", "t_s,led,u1,u2,u3\n");
  ASSERT_EQ(run("track --calibration " + kAsBuiltCalibrationFile + " --leds " + path("leds.csv") +
                " --observations " + path("obs.csv")),
            0)
      << slurp("stderr");
  EXPECT_EQ(slurp("stdout"),
            "t_s,x,y,z,qw,qx,qy,qz,yaw_deg,pitch_deg,roll_deg,sx_mm,sy_mm,sz_mm,status\n");
}

}  // namespace
}  // namespace ypsrig
