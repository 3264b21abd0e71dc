// Runs the real `ypsrig` binary on temporary files: calibrate, then reconstruct.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "support/cli_fixture.hpp"
#include "support/paths.hpp"
#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/calibration.hpp"

namespace ypsrig {
namespace {

namespace fs = std::filesystem;
using namespace ypsrig::solver;

using CliCalibrate = ypsrig::testing::CliFixture;

using ypsrig::test::kPaperSensorFile;

std::string points_csv(const Sensor& truth, const std::vector<CalibrationPoint>& pts) {
  std::ostringstream o;
  o << "X,Y,Z,u1,u2,u3\n";
  for (const auto& p : pts) {
    o << rig::csv_number(p.p_body_mm.x()) << "," << rig::csv_number(p.p_body_mm.y()) << ","
      << rig::csv_number(p.p_body_mm.z());
    for (const auto& y : p.y_mm) o << "," << (y ? rig::csv_number(truth.ccd.u_from_y(*y)) : "nan");
    o << "\n";
  }
  return o.str();
}

std::vector<Vec3> layout(const std::vector<double>& heights) {
  std::vector<Vec3> pts;
  for (double z : heights)
    for (int k = 0; k < 7; ++k) {
      const double a = 0.9 * k + z / 1000.0, r = (k == 0 ? 0.0 : 250.0 + 50.0 * k) * z / 2000.0;
      pts.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  return pts;
}

TEST_F(CliCalibrate, CalibratesThenReconstructs) {
  const Sensor truth = as_built_sensor(paper_prototype_sensor(), {}, 3);
  write("points.csv",
        points_csv(truth, synthetic_points(truth, layout({1600, 2000, 2400}), 0.05, 4)));
  ASSERT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model physical -o " + path("cal.yaml")),
            0)
      << slurp("stderr");
  const std::string err = slurp("stderr");
  EXPECT_NE(err.find("unit 1: rms"), std::string::npos) << err;
  EXPECT_NE(err.find("design: ok"), std::string::npos) << err;
  const auto cal = rig::load_calibration_file(path("cal.yaml"));
  EXPECT_EQ(cal.model, UnitModelKind::kPhysical);
  EXPECT_EQ(cal.source_sha256, *ypsrig::sha256_file(path("points.csv")));
  EXPECT_EQ(cal.source_points, 21);

  // Noise-free observations of two points, one not seen by unit 2.
  const Vec3 p(150, -90, 2100);
  std::ostringstream obs;
  obs << "id,u1,u2,u3\na";
  for (std::size_t i = 0; i < 3; ++i)
    obs << "," << rig::csv_number(truth.ccd.u_from_y(*truth.reading_mm(i, p)));
  obs << "\nb,1800,,1700\n";
  write("obs.csv", obs.str());
  ASSERT_EQ(run("reconstruct --calibration " + path("cal.yaml") + " --observations " +
                path("obs.csv") + " -o " + path("out.csv")),
            0)
      << slurp("stderr");
  const auto out = rig::CsvTable::read_file(path("out.csv"), {"id", "X", "Y", "Z", "status"});
  ASSERT_EQ(out.rows(), 2u);
  EXPECT_EQ(out.text(0, "status"), "ok");
  // Noise-free observations: only the calibration error remains, ~0.2 mm at
  // 2 m from 0.05 px data; 2 mm catches a wrong model or pixel convention.
  constexpr double kTolMm = 2.0;
  EXPECT_NEAR(out.number(0, "X"), p.x(), kTolMm);
  EXPECT_NEAR(out.number(0, "Y"), p.y(), kTolMm);
  EXPECT_NEAR(out.number(0, "Z"), p.z(), kTolMm);
  EXPECT_EQ(out.text(1, "status"), "missing_reading");
  EXPECT_EQ(out.text(1, "X"), "nan");

  // Without -o the calibration goes to stdout.
  ASSERT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model dlt7"),
            0);
  EXPECT_NE(slurp("stdout").find("model: dlt7"), std::string::npos);
}

TEST_F(CliCalibrate, MalformedPointsNameLineAndColumnAndWriteNothing) {
  write("points.csv", "X,Y,Z,u1,u2,u3\n0,0,2000,1800,1800,1800\n10,20,2000,1700,abc,1750\n");
  EXPECT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model dlt7 -o " + path("cal.yaml")),
            2);
  const std::string err = slurp("stderr");
  EXPECT_NE(err.find("points.csv:3"), std::string::npos) << err;
  EXPECT_NE(err.find("'u2'"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(path("cal.yaml")));
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find("cal.yaml"), std::string::npos) << e.path();
}

TEST_F(CliCalibrate, MissingColumnAndTooFewPointsAreBadInput) {
  write("points.csv", "X,Y,Z,u1,u2\n0,0,2000,1800,1800\n");
  EXPECT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model lcoef4 -o " + path("cal.yaml")),
            2);
  EXPECT_NE(slurp("stderr").find("u3"), std::string::npos);
  write("points.csv", "X,Y,Z,u1,u2,u3\n0,0,2000,1800,1800,1800\n");
  EXPECT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model lcoef4 -o " + path("cal.yaml")),
            2);
  EXPECT_NE(slurp("stderr").find("readings"), std::string::npos) << slurp("stderr");
  EXPECT_FALSE(fs::exists(path("cal.yaml")));
}

TEST_F(CliCalibrate, PointsAtOneHeightAreRefusedWithTheDesignVerdict) {
  const Sensor truth = as_built_sensor(paper_prototype_sensor(), {}, 3);
  write("points.csv",
        points_csv(truth, synthetic_points(truth, layout({2000, 2000, 2000}), 0.05, 4)));
  EXPECT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model lcoef4 -o " + path("cal.yaml")),
            2);
  EXPECT_NE(slurp("stderr").find("design: insufficient"), std::string::npos) << slurp("stderr");
  EXPECT_FALSE(fs::exists(path("cal.yaml")));
}

TEST_F(CliCalibrate, MalformedObservationsNameLineAndColumnAndWriteNothing) {
  const Sensor truth = as_built_sensor(paper_prototype_sensor(), {}, 3);
  write("points.csv",
        points_csv(truth, synthetic_points(truth, layout({1600, 2000, 2400}), 0.05, 4)));
  ASSERT_EQ(run("calibrate --sensor " + kPaperSensorFile + " --points " + path("points.csv") +
                " --model dlt7 -o " + path("cal.yaml")),
            0);
  write("obs.csv", "id,u1,u2,u3\na,1800,1800,1800\nb,1800,1800,9999\n");
  EXPECT_EQ(run("reconstruct --calibration " + path("cal.yaml") + " --observations " +
                path("obs.csv") + " -o " + path("out.csv")),
            2);
  const std::string err = slurp("stderr");
  EXPECT_NE(err.find("obs.csv:3"), std::string::npos) << err;
  EXPECT_NE(err.find("'u3'"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(path("out.csv")));
}

TEST_F(CliCalibrate, HelpAndUsageErrors) {
  EXPECT_EQ(run("calibrate --help"), 0);
  EXPECT_NE(slurp("stdout").find("--points"), std::string::npos);
  EXPECT_EQ(run("reconstruct --help"), 0);
  EXPECT_EQ(run("calibrate --sensor x --points y --model cubic"), 2);
}

}  // namespace
}  // namespace ypsrig
