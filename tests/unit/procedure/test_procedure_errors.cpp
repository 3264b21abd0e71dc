// One test per kind of error in a procedure file; each asserts the line and
// column the message names (1-based, as an editor shows them).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ypsrig/rig/procedure/loader.hpp"

namespace ypsrig::rig::procedure {
namespace {

// The first error of a text that must not load.
ConfigError first_error(const std::string& text) {
  ParseResult r;
  try {
    r = parse_procedure(YamlNode::load_string(text, "p.yaml"));
  } catch (const ConfigError& e) {  // a YAML syntax error comes from the parser itself
    return e;
  }
  EXPECT_FALSE(r.errors.empty()) << "the text loaded, but must not";
  if (r.errors.empty()) return ConfigError({}, "", "", "an error");
  return r.errors.front();
}

void expect_at(const ConfigError& e, int line, int column) {
  EXPECT_EQ(e.where().file, "p.yaml") << e.what();
  EXPECT_EQ(e.where().line, line) << e.what();
  EXPECT_EQ(e.where().column, column) << e.what();
  const std::string tag = "p.yaml:" + std::to_string(line) + ":" + std::to_string(column) + ":";
  EXPECT_NE(std::string(e.what()).find(tag), std::string::npos) << e.what();
}

constexpr const char* kHead = "procedure: t\nversion: 1\n";

TEST(ProcedureErrors, YamlSyntax) {
  const auto e = first_error(std::string(kHead) + "main:\n  - home: [x\n");
  EXPECT_GT(e.where().line, 0) << e.what();
  EXPECT_NE(std::string(e.what()).find("valid YAML"), std::string::npos);
}

TEST(ProcedureErrors, UnknownTopLevelKey) {
  const auto e = first_error(std::string(kHead) + "mian:\n  - home: all\n");
  expect_at(e, 3, 1);
  EXPECT_EQ(e.value(), "mian");
}

TEST(ProcedureErrors, UnknownKeyInAStep) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      repeats: 2\n");
  expect_at(e, 6, 7);
  EXPECT_EQ(e.value(), "repeats");
}

TEST(ProcedureErrors, UnknownStepKind) {
  const auto e = first_error(std::string(kHead) + "main:\n  - hoem: all\n");
  expect_at(e, 4, 5);
}

TEST(ProcedureErrors, MissingRequiredKey) {
  const auto e = first_error("version: 1\nmain:\n  - home: all\n");
  EXPECT_EQ(e.key(), "procedure");
  expect_at(e, 1, 1);
}

TEST(ProcedureErrors, MissingMain) {
  const auto e = first_error(std::string(kHead) + "setup:\n  - home: all\n");
  EXPECT_EQ(e.key(), "main");
}

TEST(ProcedureErrors, WrongTypeOfAValue) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure: {poses: {list: [[0, 0, 60, 0]]}, repeat: two}\n");
  expect_at(e, 4, 55);
  EXPECT_EQ(e.value(), "two");
}

TEST(ProcedureErrors, WrongTypeOfASection) {
  const auto e = first_error(std::string(kHead) + "main: home\n");
  expect_at(e, 3, 7);
}

TEST(ProcedureErrors, UnknownMeasurement) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      limits:\n"
                             "        point_eror_mm: {max: 3}\n");
  expect_at(e, 7, 9);
  EXPECT_EQ(e.value(), "point_eror_mm");
}

TEST(ProcedureErrors, LimitWithMinAboveMax) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      limits:\n"
                             "        point_error_mm: {range: [3, 1]}\n");
  expect_at(e, 7, 33);
}

TEST(ProcedureErrors, LimitWithoutBound) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      limits:\n"
                             "        point_error_mm: {marginal: 1}\n");
  expect_at(e, 7, 25);
}

TEST(ProcedureErrors, MarginalBandNegative) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      limits:\n"
                             "        point_error_mm: {max: 3, marginal: -1}\n");
  expect_at(e, 7, 44);
}

TEST(ProcedureErrors, UnitThatContradictsTheCatalogue) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      limits:\n"
                             "        point_error_mm: {max: 3, unit: px}\n");
  expect_at(e, 7, 40);
}

TEST(ProcedureErrors, MeasurementTheStepCannotProduce) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - check: {limits: {point_error_mm: {max: 3}}}\n");
  expect_at(e, 4, 22);
}

TEST(ProcedureErrors, RepeatabilityWithoutRepeats) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]]}\n"
                             "      limits: {point_repeatability_mm: {max: 0.2}}\n");
  expect_at(e, 6, 16);
}

TEST(ProcedureErrors, PoseRowOfTheWrongLength) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses:\n"
                             "        list:\n"
                             "          - [0, 0, 60, 0]\n"
                             "          - [0, 0, 60]\n");
  expect_at(e, 8, 13);
}

TEST(ProcedureErrors, PlanWithTwoKinds) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure:\n"
                             "      poses: {list: [[0, 0, 60, 0]], grid: {x: [0, 1]}}\n");
  expect_at(e, 5, 14);
}

TEST(ProcedureErrors, GridWithUnknownAxis) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure: {poses: {grid: {x: [0, 1], w: [0, 1]}}}\n");
  expect_at(e, 4, 41);
}

TEST(ProcedureErrors, GridWithCountAndStep) {
  const auto e =
      first_error(std::string(kHead) +
                  "main:\n"
                  "  - measure: {poses: {grid: {x: {from: 0, to: 10, count: 3, step: 5}}}}\n");
  expect_at(e, 4, 33);
}

TEST(ProcedureErrors, RandomWithoutSeed) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure: {poses: {random: {count: 10, z: [0, 100]}}}\n");
  EXPECT_EQ(e.key(), "main[0].measure.poses.random.seed");
  expect_at(e, 4, 31);
}

TEST(ProcedureErrors, RandomRangeReversed) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure: {poses: {random: {count: 10, seed: 1, z: [100, 0]}}}\n");
  expect_at(e, 4, 55);
}

TEST(ProcedureErrors, CsvPlanFileMissing) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure: {poses: {csv: no-such-file.csv}}\n");
  expect_at(e, 4, 28);
}

TEST(ProcedureErrors, CsvPlanWithABadNumber) {
  const auto dir = std::filesystem::temp_directory_path() / "ypsrig-proc-csv";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "poses.csv") << "x,y,z,yaw_deg\n0,0,60,0\n0,zero,60,0\n";
    std::ofstream(dir / "p.yaml") << kHead << "main:\n  - measure: {poses: {csv: poses.csv}}\n";
  }
  auto r = parse_procedure_file((dir / "p.yaml").string());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].where().file, (dir / "poses.csv").string()) << r.errors[0].what();
  EXPECT_EQ(r.errors[0].where().line, 3) << r.errors[0].what();
  EXPECT_EQ(r.errors[0].key(), "y") << r.errors[0].what();
  std::filesystem::remove_all(dir);
}

TEST(ProcedureErrors, RetryWithoutLimit) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - home: all\n"
                             "    retry: {delay_s: 1}\n");
  expect_at(e, 5, 12);
  EXPECT_EQ(e.key(), "main[0].retry.limit");
}

TEST(ProcedureErrors, RetryWithUnknownExhaustionAction) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - home: all\n"
                             "    retry: {limit: 2, on_exhausted: ignore}\n");
  expect_at(e, 5, 37);
}

TEST(ProcedureErrors, NonPositiveTimeout) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - home: all\n"
                             "    timeout_s: 0\n");
  expect_at(e, 5, 16);
}

TEST(ProcedureErrors, DuplicateStepName) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - measure: {name: a, poses: {list: [[0, 0, 60, 0]]}}\n"
                             "  - measure: {name: a, poses: {list: [[0, 0, 70, 0]]}}\n");
  expect_at(e, 5, 5);
  EXPECT_NE(std::string(e.what()).find("p.yaml:4:5"), std::string::npos) << e.what();
}

TEST(ProcedureErrors, BadPromptPattern) {
  const auto e = first_error(std::string(kHead) +
                             "main:\n"
                             "  - prompt: {text: scan, pattern: \"^YPS-[0-9\"}\n");
  expect_at(e, 4, 35);
}

TEST(ProcedureErrors, TwoStepKindsInOneStep) {
  const auto e = first_error(std::string(kHead) + "main:\n  - home: all\n    wait: 1\n");
  expect_at(e, 5, 11);
}

TEST(ProcedureErrors, EveryBrokenStepIsReported) {
  auto r = parse_procedure(YamlNode::load_string(std::string(kHead) + "main:\n"
                                                                      "  - hoem: all\n"
                                                                      "  - home: all\n"
                                                                      "  - wait: -1\n",
                                                 "p.yaml"));
  ASSERT_EQ(r.errors.size(), 2u);
  EXPECT_EQ(r.errors[0].where().line, 4);
  EXPECT_EQ(r.errors[1].where().line, 6);
}

}  // namespace
}  // namespace ypsrig::rig::procedure
