// Runs the real `ypsrig` binary on temporary files: pose and fov.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "support/cli_fixture.hpp"
#include "support/paths.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "ypsrig/solver/fov.hpp"
#include "ypsrig/solver/pose.hpp"

namespace ypsrig {
namespace {

namespace fs = std::filesystem;
using namespace ypsrig::solver;

using CliPose = ypsrig::testing::CliFixture;

using ypsrig::test::kAsBuiltCalibrationFile;
using ypsrig::test::kPaperSensorFile;

const std::vector<Vec3> kLeds = {Vec3(250, 0, 2000), Vec3(-125, 216.5, 2010),
                                 Vec3(-125, -216.5, 1990), Vec3(0, 120, 2005)};

std::string leds_csv() {
  std::ostringstream o;
  o << "led,X,Y,Z\n";
  for (std::size_t k = 0; k < kLeds.size(); ++k)
    o << "L" << k << "," << rig::csv_number(kLeds[k].x()) << "," << rig::csv_number(kLeds[k].y())
      << "," << rig::csv_number(kLeds[k].z()) << "\n";
  return o.str();
}

// Noise-free rows `pose,led,u1,u2,u3` of the LEDs listed, for one pose.
std::string observation_rows(const Sensor& s, const std::string& pose, const Rigid& T_world_body,
                             const std::vector<std::size_t>& which) {
  std::ostringstream o;
  for (std::size_t k : which) {
    o << pose << ",L" << k;
    const Vec3 p = T_world_body.inverse().apply(kLeds[k]);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const auto y = s.reading_mm(i, p);
      o << "," << (y ? rig::csv_number(s.ccd.u_from_y(*y)) : "nan");
    }
    o << "\n";
  }
  return o.str();
}

// Pixel text round-trips exactly; the pose solve then stops at round-off.
constexpr double kPositionTolMm = 1e-6;
constexpr double kAngleTolDeg = 1e-7;

void expect_pose_row(const rig::CsvTable& t, std::size_t row, const Rigid& T) {
  EXPECT_EQ(t.text(row, "status"), "ok");
  EXPECT_NEAR(t.number(row, "x"), T.t.x(), kPositionTolMm);
  EXPECT_NEAR(t.number(row, "y"), T.t.y(), kPositionTolMm);
  EXPECT_NEAR(t.number(row, "z"), T.t.z(), kPositionTolMm);
  const EulerZyx e = euler_from_rotation(T.R);
  EXPECT_NEAR(t.number(row, "yaw_deg"), rad2deg(e.yaw_rad), kAngleTolDeg);
  EXPECT_NEAR(t.number(row, "pitch_deg"), rad2deg(e.pitch_rad), kAngleTolDeg);
  EXPECT_NEAR(t.number(row, "roll_deg"), rad2deg(e.roll_rad), kAngleTolDeg);
  EXPECT_GE(t.number(row, "qw"), 0.0);
}

TEST_F(CliPose, SolvesPosesFromACalibration) {
  const Sensor s = rig::load_calibration_file(kAsBuiltCalibrationFile).sensor;
  const Rigid T1 = rigid_from_xyz_rpy(Vec3(30, -20, 40), {deg2rad(120), deg2rad(3), deg2rad(-2)});
  const Rigid T2 = rigid_from_xyz_rpy(Vec3(-60, 10, 80), {deg2rad(-45), deg2rad(-5), deg2rad(4)});
  write("leds.csv", leds_csv());
  write("obs.csv", "pose,led,u1,u2,u3\n" + observation_rows(s, "p1", T1, {0, 1, 2, 3}) +
                       observation_rows(s, "p2", T2, {2, 0, 1}) +
                       observation_rows(s, "p3", T2, {1}));
  for (const std::string method : {"direct", "horn", "paper"}) {
    ASSERT_EQ(run("pose --calibration " + kAsBuiltCalibrationFile + " --leds " + path("leds.csv") +
                  " --observations " + path("obs.csv") + " --method " + method + " -o " +
                  path("out.csv")),
              0)
        << slurp("stderr");
    const auto t = rig::CsvTable::read_file(
        path("out.csv"), {"pose", "x", "y", "z", "qw", "qx", "qy", "qz", "yaw_deg", "pitch_deg",
                          "roll_deg", "n_leds", "rms_px", "status"});
    ASSERT_EQ(t.rows(), 3u);
    EXPECT_EQ(t.text(0, "pose"), "p1");
    expect_pose_row(t, 0, T1);
    EXPECT_EQ(t.integer(0, "n_leds"), method == "paper" ? 3 : 4);
    expect_pose_row(t, 1, T2);
    EXPECT_EQ(t.text(2, "status"), "too_few_leds");
    EXPECT_TRUE(std::isnan(t.number(2, "x", true)));
  }
}

TEST_F(CliPose, AcceptsASensorFileInsteadOfACalibration) {
  const Sensor s = rig::load_sensor_file(kPaperSensorFile);
  const Rigid T = rigid_from_xyz_rpy(Vec3(5, 5, 20), {deg2rad(10), 0, 0});
  write("leds.csv", leds_csv());
  write("obs.csv", "pose,led,u1,u2,u3\n" + observation_rows(s, "a", T, {0, 1, 2}));
  ASSERT_EQ(run("pose --sensor " + kPaperSensorFile + " --leds " + path("leds.csv") +
                " --observations " + path("obs.csv")),
            0)
      << slurp("stderr");
  const auto t = rig::CsvTable::read_string(slurp("stdout"), "stdout", {"pose", "status"});
  ASSERT_EQ(t.rows(), 1u);
  expect_pose_row(t, 0, T);
}

TEST_F(CliPose, MalformedInputIsExit2WithLineAndColumnAndNoOutput) {
  write("leds.csv", leds_csv());
  write("bad_u.csv", "pose,led,u1,u2,u3\np,L0,100,200,300\np,L1,100,abc,300\n");
  const std::string base = "pose --sensor " + kPaperSensorFile + " --leds " + path("leds.csv");
  EXPECT_EQ(run(base + " --observations " + path("bad_u.csv") + " -o " + path("out.csv")), 2);
  const std::string err = slurp("stderr");
  EXPECT_NE(err.find(":3"), std::string::npos) << err;
  EXPECT_NE(err.find("u2"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(path("out.csv")));

  write("bad_led.csv", "pose,led,u1,u2,u3\np,L9,100,200,300\n");
  EXPECT_EQ(run(base + " --observations " + path("bad_led.csv") + " -o " + path("out.csv")), 2);
  EXPECT_NE(slurp("stderr").find("L9"), std::string::npos) << slurp("stderr");
  EXPECT_FALSE(fs::exists(path("out.csv")));

  write("dup.csv", "led,X,Y,Z\nL0,0,0,2000\nL0,1,1,2000\n");
  write("obs.csv", "pose,led,u1,u2,u3\np,L0,100,200,300\n");
  EXPECT_EQ(run("pose --sensor " + kPaperSensorFile + " --leds " + path("dup.csv") +
                " --observations " + path("obs.csv") + " -o " + path("out.csv")),
            2);
  EXPECT_NE(slurp("stderr").find(":3"), std::string::npos) << slurp("stderr");
  EXPECT_FALSE(fs::exists(path("out.csv")));

  write("nocol.csv", "pose,led,u1,u2\np,L0,100,200\n");
  EXPECT_EQ(run(base + " --observations " + path("nocol.csv") + " -o " + path("out.csv")), 2);
  EXPECT_NE(slurp("stderr").find("u3"), std::string::npos) << slurp("stderr");
  // Neither --calibration nor --sensor.
  EXPECT_EQ(run("pose --leds " + path("leds.csv") + " --observations " + path("obs.csv")), 2);
  EXPECT_EQ(run(base + " --observations " + path("obs.csv") + " --method best"), 2);
}

TEST_F(CliPose, FovWritesTheRegionPerHeight) {
  ASSERT_EQ(run("fov --sensor " + kPaperSensorFile + " --heights 100:2100:500 -o " +
                path("fov.csv") + " --boundary " + path("corners.csv")),
            0)
      << slurp("stderr");
  const auto t =
      rig::CsvTable::read_file(path("fov.csv"), {"height_mm", "area_mm2", "n_vertices", "status"});
  ASSERT_EQ(t.rows(), 5u);
  EXPECT_EQ(t.text(0, "status"), "empty");
  const FieldOfView fov(rig::load_sensor_file(kPaperSensorFile));
  for (std::size_t r = 1; r < t.rows(); ++r) {
    EXPECT_EQ(t.text(r, "status"), "ok");
    const MeasurableRegion m = measurable_region_level(fov, t.number(r, "height_mm"));
    EXPECT_DOUBLE_EQ(t.number(r, "area_mm2"), m.area_mm2);  // shortest round-trip text
    EXPECT_GT(t.number(r, "area_mm2"), t.number(r - 1, "area_mm2"));
  }
  const auto c =
      rig::CsvTable::read_file(path("corners.csv"), {"height_mm", "vertex", "x_mm", "y_mm"});
  long corners = 0;
  for (std::size_t r = 0; r < t.rows(); ++r) corners += t.integer(r, "n_vertices");
  EXPECT_EQ(static_cast<long>(c.rows()), corners);

  EXPECT_EQ(
      run("fov --sensor " + kPaperSensorFile + " --heights 2000:1000:100 -o " + path("bad.csv")),
      2);
  EXPECT_NE(slurp("stderr").find("--heights"), std::string::npos);
  EXPECT_FALSE(fs::exists(path("bad.csv")));
  EXPECT_EQ(run("fov --sensor " + kPaperSensorFile + " --heights 1:2"), 2);
  EXPECT_EQ(run("fov --help"), 0);
  EXPECT_NE(slurp("stdout").find("inscribed_radius_mm"), std::string::npos);
}

}  // namespace
}  // namespace ypsrig
