// `ypsrig validate` end to end: exit codes and the file:line:column messages.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "support/run_command.hpp"

namespace {

namespace fs = std::filesystem;

using Run = ypsrig::testing::CommandRun;

Run ypsrig(const std::string& args) {
  return ypsrig::testing::run_ypsrig(args);
}

class ValidateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ypsrig-validate-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  fs::path dir_;
};

TEST_F(ValidateCli, ShippedProceduresAndSensorsAreValid) {
  const std::string src = YPSRIG_SOURCE_DIR;
  std::string files;
  for (const auto& e : fs::directory_iterator(src + "/procedures"))
    if (e.path().extension() == ".yaml") files += " " + e.path().string();
  files += " " + src + "/fixtures/sensors/yps-paper.yaml";
  const auto r = ypsrig("validate" + files);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("acceptance.yaml: ok (procedure"), std::string::npos) << r.output;
}

TEST_F(ValidateCli, EveryBadFileIsReportedWithLineAndColumn) {
  const auto good = write("good.yaml", "procedure: g\nversion: 1\nmain:\n  - home: all\n");
  const auto bad =
      write("bad.yaml", "procedure: b\nversion: 1\nmain:\n  - hoem: all\n  - wait: x\n");
  const auto r = ypsrig("validate " + good + " " + bad);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(good + ": ok"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(bad + ":4:5:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(bad + ":5:11:"), std::string::npos) << r.output;
}

TEST_F(ValidateCli, UnknownKindOfFile) {
  const auto other = write("other.yaml", "something: else\n");
  const auto r = ypsrig("validate " + other);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("a procedure, rig, sensor, calibration, register-map or qualification file"),
            std::string::npos)
      << r.output;
}

TEST_F(ValidateCli, ShippedRigsAndRegisterMapsAreValid) {
  const std::string src = YPSRIG_SOURCE_DIR;
  std::string files;
  for (const char* dir : {"/fixtures/rigs", "/fixtures/stages"})
    for (const auto& e : fs::directory_iterator(src + dir))
      if (e.path().extension() == ".yaml") files += " " + e.path().string();
  const auto r = ypsrig("validate" + files);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("example-hardware.yaml: ok (rig"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("oriental-az.yaml: ok (register map"), std::string::npos) << r.output;
}

TEST_F(ValidateCli, BadRigFileNamesLineAndColumn) {
  const auto bad = write("bad-rig.yaml", "rig: r\nstage: {driver: sim, axes: [x, q]}\n");
  const auto r = ypsrig("validate " + bad);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(bad + ":2:"), std::string::npos) << r.output;
}

TEST_F(ValidateCli, CalibrationFilesAreRecognisedByTheirContent) {
  const std::string src = YPSRIG_SOURCE_DIR;
  const auto r = ypsrig("validate " + src + "/fixtures/calibration/yps-as-built-physical.yaml");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("ok (calibration of sensor"), std::string::npos) << r.output;
}

TEST_F(ValidateCli, ARigWhoseCalibrationIsASensorFileSaysSo) {
  const std::string src = YPSRIG_SOURCE_DIR;
  std::ifstream in(src + "/fixtures/rigs/sim.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  const auto rig =
      write("rig.yaml", ss.str() + "calibration: " + src + "/fixtures/sensors/yps-paper.yaml\n");
  fs::copy_file(src + "/fixtures/rigs/sim-ceiling-leds.csv", dir_ / "sim-ceiling-leds.csv");
  const auto r = ypsrig("validate " + rig);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("this is a sensor file, not a calibration file"), std::string::npos)
      << r.output;
}

TEST_F(ValidateCli, RigValidationReportsEveryBrokenSection) {
  const auto rig = write("rig.yaml",
                         "rig: r\n"
                         "stage: {driver: sim, axes: [x], soft_limits: {x: [0, 1]}}\n"
                         "leds: {driver: sim, positions: missing-leds.csv}\n"
                         "ccd: {driver: sim}\n"
                         "sensor: missing-sensor.yaml\n"
                         "world: {sensor_as_built: missing-sensor.yaml, mount: {xyz: [0, 0, 0]},\n"
                         "        base: {xyz: [0, 0, 0]}}\n");
  const auto r = ypsrig("validate " + rig);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(rig + ":3:"), std::string::npos) << r.output;  // the LED CSV
  EXPECT_NE(r.output.find(rig + ":5:"), std::string::npos) << r.output;  // the sensor
  EXPECT_NE(r.output.find(rig + ":6:"), std::string::npos) << r.output;  // the world's sensor
}

TEST_F(ValidateCli, DuplicateKeysInEveryFileKindAreErrors) {
  const std::string src = YPSRIG_SOURCE_DIR;
  for (const char* f :
       {"/procedures/acceptance.yaml", "/fixtures/sensors/yps-paper.yaml",
        "/fixtures/calibration/yps-as-built-physical.yaml", "/fixtures/stages/moons-opcode.yaml"}) {
    std::ifstream in(src + f);
    std::stringstream ss;
    ss << in.rdbuf();
    // The file's first top-level key, given again at the end.
    std::string text = ss.str(), first;
    std::istringstream lines(text);
    for (std::string l; std::getline(lines, l);)
      if (!l.empty() && l[0] != '#' && l[0] != ' ' && l.find(':') != std::string::npos) {
        first = l;
        break;
      }
    const auto path = write("dup.yaml", text + "\n" + first + "\n");
    const auto r = ypsrig("validate " + path);
    EXPECT_EQ(r.code, 2) << f << r.output;
    EXPECT_NE(r.output.find("each key once in a mapping (also given at"), std::string::npos)
        << f << r.output;
  }
}

TEST_F(ValidateCli, AProcedureWritingOutsideItsRunDirectoryIsFlagged) {
  const auto p = write("p.yaml",
                       "procedure: p\nversion: 1\nmain:\n  - calibrate: {poses: {list: "
                       "[[0, 0, 60, 0]]}, output: ../../x.yaml}\n");
  const auto r = ypsrig("validate " + p);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(p + ":4:"), std::string::npos) << r.output;
}

}  // namespace
