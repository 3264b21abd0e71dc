// `ypsrig validate` end to end: exit codes and the file:line:column messages.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>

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
  EXPECT_NE(r.output.find("a procedure, sensor, rig or register-map file"), std::string::npos)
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

}  // namespace
