// Hostile and malformed input to the shared readers (issue 13 items 9–11,
// issue 20): duplicate YAML keys, alias bombs, did-you-mean, CSV byte-order
// marks, duplicate columns, ragged rows, file kinds in the wrong place.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/file_kind.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "ypsrig/rig/config/yaml_reader.hpp"

namespace ypsrig::rig {
namespace {

using ::testing::HasSubstr;

ConfigError error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return ConfigError({}, "", "", "an error");
}

// ---- YAML: handles ------------------------------------------------------------

TEST(YamlNodeHandle, AssignmentRebindsAndLeavesTheDocumentAlone) {
  // yaml-cpp's Node::operator= writes through to the node it refers to; a
  // YamlNode handle reassigned to a child must not rewrite its parent.
  const YamlNode doc = YamlNode::load_string("home: {axes: all, reference: always}\n", "h.yaml");
  const YamlNode body = doc.at("home");
  YamlNode cursor = body;
  cursor = body.at("axes");
  EXPECT_EQ(cursor.scalar_text(), "all");
  EXPECT_EQ(cursor.path(), "home.axes");
  ASSERT_TRUE(body.is_map()) << "the parent mapping is intact";
  EXPECT_EQ(body.at("reference").scalar_text(), "always");
}

// ---- YAML: duplicate keys -----------------------------------------------------

TEST(YamlDuplicateKeys, AreRefusedNamingBothLines) {
  const auto e = error_of([] { YamlNode::load_string("a: 1\nb: 2\na: 3\n", "d.yaml"); });
  EXPECT_EQ(e.where().line, 3) << e.what();
  EXPECT_EQ(e.where().column, 1) << e.what();
  EXPECT_THAT(e.what(), HasSubstr("'a'"));
  EXPECT_THAT(e.what(), HasSubstr("also given at d.yaml:1:1"));
}

TEST(YamlDuplicateKeys, NestedAndInListsWithTheirPath) {
  const auto e = error_of([] {
    YamlNode::load_string("stage:\n  soft_limits:\n    x: [0, 1]\n    y: [0, 1]\n    x: [0, 9]\n",
                          "r.yaml");
  });
  EXPECT_EQ(e.where().line, 5) << e.what();
  EXPECT_THAT(e.what(), HasSubstr("stage.soft_limits.x"));
  EXPECT_THAT(e.what(), HasSubstr("r.yaml:3:5"));
  const auto f = error_of([] { YamlNode::load_string("l:\n  - {k: 1, k: 2}\n", "l.yaml"); });
  EXPECT_THAT(f.what(), HasSubstr("l[0].k"));
  // The same key in two different mappings is fine.
  EXPECT_NO_THROW(YamlNode::load_string("a: {k: 1}\nb: {k: 2}\nc: [{k: 1}, {k: 2}]\n", "ok.yaml"));
}

TEST(YamlDuplicateKeys, ARigFileWithADuplicatedSoftLimitDoesNotLoad) {
  const std::string src = YPSRIG_SOURCE_DIR;
  std::ifstream in(src + "/fixtures/rigs/sim.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string limit = "soft_limits: {x: [-300, 300],";
  const auto at = text.find(limit);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + limit.size(), " x: [0, 1],");
  const auto e =
      error_of([&] { parse_rig(YamlNode::load_string(text, "rig.yaml"), src + "/fixtures/rigs"); });
  EXPECT_THAT(e.what(), HasSubstr("each key once"));
  EXPECT_THAT(e.what(), HasSubstr("stage.soft_limits"));
}

// ---- YAML: bounded documents ------------------------------------------------

TEST(YamlBounds, AnAliasBombIsRefusedFast) {
  // Nine levels of ten aliases: 10^9 nodes once expanded.
  std::string text = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 9; ++i) {
    const std::string p = "*a" + std::to_string(i - 1);
    text += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [" + p;
    for (int k = 1; k < 10; ++k) text += ", " + p;
    text += "]\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto e = error_of([&] { YamlNode::load_string(text, "bomb.yaml"); });
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_THAT(e.what(), HasSubstr("aliases expanded"));
  EXPECT_GT(e.where().line, 1) << e.what();
  EXPECT_GT(e.where().column, 0) << e.what();
  // Generous: the screen counts an alias in O(1); building 10^9 nodes would take minutes.
  constexpr auto kFast = std::chrono::seconds(5);
  EXPECT_LT(elapsed, kFast);
}

TEST(YamlBounds, AliasesBelowTheLimitStillWork) {
  const auto n = YamlNode::load_string("base: &b {x: 1}\nuse: *b\n", "a.yaml");
  EXPECT_DOUBLE_EQ(n.at("use").get_double("x"), 1.0);
}

TEST(YamlBounds, AListOfMoreNodesThanTheLimitIsRefused) {
  std::string text = "l: [";
  text.reserve(2 * kMaxYamlNodes + 16);
  for (std::size_t i = 0; i < kMaxYamlNodes; ++i) text += "0,";
  text += "0]\n";
  const auto e = error_of([&] { YamlNode::load_string(text, "big.yaml"); });
  EXPECT_THAT(e.what(), HasSubstr(std::to_string(kMaxYamlNodes)));
}

// ---- YAML: did you mean -------------------------------------------------------

TEST(YamlUnknownKeys, SuggestTheClosestKnownKey) {
  const auto n = YamlNode::load_string("stgae: 1\n", "k.yaml");
  const auto e = error_of([&] { n.expect_keys({"rig", "stage", "leds"}); });
  EXPECT_THAT(e.what(), HasSubstr("did you mean 'stage'?"));
  const auto far = YamlNode::load_string("zzzz: 1\n", "k.yaml");
  const auto f = error_of([&] { far.expect_keys({"rig", "stage", "leds"}); });
  EXPECT_THAT(f.what(), ::testing::Not(HasSubstr("did you mean")));
}

TEST(YamlUnknownKeys, ClosestKey) {
  EXPECT_EQ(closest_key("mesure", {"home", "measure", "wait"}), "measure");
  EXPECT_EQ(closest_key("pitch_mn", {"pitch_mm", "pixels"}), "pitch_mm");
  EXPECT_EQ(closest_key("x", {"y", "z"}), "");  // one letter off a one-letter key is no hint
  EXPECT_EQ(closest_key("banana", {"stage", "leds"}), "");
}

// ---- file kinds ------------------------------------------------------------------

TEST(FileKinds, AreRecognisedByContent) {
  const std::string src = YPSRIG_SOURCE_DIR;
  EXPECT_EQ(detect_file_kind(YamlNode::load_file(src + "/procedures/acceptance.yaml")),
            FileKind::kProcedure);
  EXPECT_EQ(detect_file_kind(YamlNode::load_file(src + "/fixtures/rigs/sim.yaml")), FileKind::kRig);
  EXPECT_EQ(detect_file_kind(YamlNode::load_file(src + "/fixtures/sensors/yps-paper.yaml")),
            FileKind::kSensor);
  EXPECT_EQ(detect_file_kind(
                YamlNode::load_file(src + "/fixtures/calibration/yps-as-built-physical.yaml")),
            FileKind::kCalibration);
  EXPECT_EQ(detect_file_kind(YamlNode::load_file(src + "/fixtures/stages/moons-opcode.yaml")),
            FileKind::kRegisterMap);
}

TEST(FileKinds, ASensorFileWhereACalibrationIsExpectedSaysSo) {
  const std::string src = YPSRIG_SOURCE_DIR;
  const auto e = error_of([&] { load_calibration_file(src + "/fixtures/sensors/yps-paper.yaml"); });
  EXPECT_THAT(e.what(), HasSubstr("this is a sensor file, not a calibration file"));
  const auto f =
      error_of([&] { load_sensor_file(src + "/fixtures/calibration/yps-as-built-physical.yaml"); });
  EXPECT_THAT(f.what(), HasSubstr("this is a calibration file, not a sensor file"));
}

// ---- CSV: one reader, one set of rules -------------------------------------------

TEST(CsvRules, AByteOrderMarkIsStripped) {
  const auto t = CsvTable::read_string("\xEF\xBB\xBFx,y\n5,6\n", "bom.csv", {"x", "y"});
  EXPECT_TRUE(t.has_column("x"));
  EXPECT_DOUBLE_EQ(t.number(0, "x"), 5.0);
}

TEST(CsvRules, ADuplicateColumnIsRefused) {
  const auto e = error_of([] { CsvTable::read_string("x,y,x\n1,2,3\n", "d.csv", {}); });
  EXPECT_EQ(e.where().line, 1);
  EXPECT_EQ(e.where().column, 3);
  EXPECT_THAT(e.what(), HasSubstr("also column 1"));
}

TEST(CsvRules, RowsWithFewerOrMoreCellsThanTheHeaderNameTheLine) {
  const auto s = error_of([] { CsvTable::read_string("x,y,z\n1,2,3\n4,5\n", "s.csv", {}); });
  EXPECT_EQ(s.where().line, 3) << s.what();
  EXPECT_THAT(s.what(), HasSubstr("got '2 cells', expected 3 cells"));
  const auto l = error_of([] { CsvTable::read_string("# c\nx,y\n1,2\n\n3,4,5\n", "l.csv", {}); });
  EXPECT_EQ(l.where().line, 5) << l.what();
  EXPECT_THAT(l.what(), HasSubstr("header (line 2)"));
}

TEST(CsvRules, QuotedCells) {
  const auto t = CsvTable::read_string("led,note\n\"A,1\",\"say \"\"hi\"\"\"\n", "q.csv", {});
  EXPECT_EQ(t.text(0, "led"), "A,1");
  EXPECT_EQ(t.text(0, "note"), "say \"hi\"");
  EXPECT_THROW(CsvTable::read_string("a\n\"open\n", "q.csv", {}), ConfigError);
  EXPECT_THROW(CsvTable::read_string("a,b\n\"x\"y,1\n", "q.csv", {}), ConfigError);
}

TEST(CsvRules, RowsBeyondTheBoundAreRefused) {
  const auto e = error_of([] { CsvTable::read_string("x\n1\n2\n3\n", "b.csv", {}, 2); });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_THAT(e.what(), HasSubstr("at most 2 data rows"));
}

TEST(CsvRules, AnLedTableWithAnIdColumnSaysWhatToRename) {
  const auto dir = std::filesystem::temp_directory_path() / "ypsrig_led_csv_test";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "leds.csv").string();
  std::ofstream(path) << "id,X,Y,Z\nL1,0,0,2000\n";
  const auto e = error_of([&] { read_led_csv(path); });
  EXPECT_THAT(e.what(), HasSubstr("rename the column 'id' to 'led'"));
  std::ofstream(path) << "led,X,Y,Z\nL1,0,0,2000\n";
  EXPECT_EQ(read_led_csv(path).rows(), 1u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ypsrig::rig
